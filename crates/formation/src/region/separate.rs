//! Separating hyperplanes of IRIS (Deits & Tedrake 2014, §3.5 of the
//! thesis): for every obstacle the tangent plane of the scaled ellipsoid
//! `{x : ‖L⁻¹ (x − d)‖ ≤ r}` at the obstacle's closest point in that metric,
//! taken greedily in order of ellipsoid distance, skipping obstacles that a
//! previous plane already excludes.
// `!(x > 0.0)` is deliberate: NaN must fail these checks.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use nalgebra::SVector;

use super::{Ellipsoid, RegionError};

/// One row `aᵀ x ≤ b` with `‖a‖ = 1`.
pub(crate) type Plane<const D: usize> = (SVector<f64, D>, f64);

/// Solves `Lᵀ a = u` (back substitution, `L` lower-triangular, non-zero
/// diagonal): the normal `(L Lᵀ)⁻¹ (x − d) = L⁻ᵀ u` of the scaled ellipsoid at
/// the point `x = L u + d`.
fn back_substitute<const D: usize>(e: &Ellipsoid<D>, u: &SVector<f64, D>) -> SVector<f64, D> {
    let mut a = *u;
    for i in (0..D).rev() {
        let mut s = a[i];
        for j in i + 1..D {
            s -= e.l[(j, i)] * a[j];
        }
        a[i] = s / e.l[(i, i)];
    }
    a
}

/// Unit normal from an unnormalized one; `None` if zero or not finite.
fn unit<const D: usize>(a: SVector<f64, D>) -> Option<SVector<f64, D>> {
    let n = a.norm();
    (n > 0.0 && n.is_finite()).then(|| a / n)
}

/// Tangent plane through the point obstacle `p` whose unit-space image is
/// `u = L⁻¹ (p − d)`: `a ∝ L⁻ᵀ u`, `b = aᵀ p`, so `p` lies exactly on it.
pub(crate) fn point_plane<const D: usize>(
    e: &Ellipsoid<D>,
    p: &SVector<f64, D>,
    u: &SVector<f64, D>,
) -> Option<Plane<D>> {
    let a = unit(back_substitute(e, u))?;
    Some((a, a.dot(p)))
}

/// Closest point of `conv(vertices)` to the centre of `e` in the ellipsoid
/// metric: the min-norm point of the unit-space vertices
/// `V' = L⁻¹ (V − d)` ([`min_norm_point`]). Returns the metric distance and
/// the plane `a ∝ L⁻ᵀ u*`, `b = minⱼ aᵀ vⱼ` (shifted onto the nearest vertex,
/// so every vertex, hence the whole obstacle, satisfies `aᵀ x ≥ b` exactly).
/// `None` when the obstacle contains the centre.
pub(crate) fn polytope_plane<const D: usize>(
    e: &Ellipsoid<D>,
    vertices: &[SVector<f64, D>],
) -> Result<Option<(f64, Plane<D>)>, RegionError> {
    let vs: Vec<SVector<f64, D>> = vertices
        .iter()
        .map(|v| {
            e.to_unit(v)
                .ok_or(RegionError::Solver("singular ellipsoid".into()))
        })
        .collect::<Result<_, _>>()?;
    let ustar = min_norm_point(&vs);
    let scale = vs.iter().map(|v| v.norm()).fold(0.0, f64::max);
    if !(ustar.norm() > 1e-12 * scale) {
        return Ok(None);
    }
    let Some(a) = unit(back_substitute(e, &ustar)) else {
        return Ok(None);
    };
    let b = vertices
        .iter()
        .map(|v| a.dot(v))
        .fold(f64::INFINITY, f64::min);
    Ok(Some((ustar.norm(), (a, b))))
}

/// Wolfe's (1976) min-norm-point algorithm: the point of `conv(pts)`
/// closest to the origin, exact up to rounding after finitely many steps.
/// The corral `S` (at most `D + 1` affinely independent points) carries
/// convex weights `λ`; a major step adds the point minimizing `xᵀ p`, minor
/// steps move towards the affine minimizer of `S` and drop points whose
/// weight reaches 0. `pts` must be non-empty.
pub(crate) fn min_norm_point<const D: usize>(pts: &[SVector<f64, D>]) -> SVector<f64, D> {
    let first = (0..pts.len())
        .min_by(|&i, &j| pts[i].norm_squared().total_cmp(&pts[j].norm_squared()))
        .unwrap_or(0);
    let Some(&p0) = pts.get(first) else {
        return SVector::zeros();
    };
    let big = pts.iter().map(|p| p.norm_squared()).fold(0.0, f64::max);
    let eps = 1e-13 * big.max(f64::MIN_POSITIVE);
    let mut s: Vec<usize> = vec![first];
    let mut lam: Vec<f64> = vec![1.0];
    let mut x = p0;
    for _major in 0..100 {
        // major: the most promising point
        let j = (0..pts.len())
            .min_by(|&i, &k| x.dot(&pts[i]).total_cmp(&x.dot(&pts[k])))
            .unwrap_or(0);
        if x.norm_squared() - x.dot(&pts[j]) <= eps || s.contains(&j) || s.len() > D {
            break;
        }
        s.push(j);
        lam.push(0.0);
        for _minor in 0..=D + 1 {
            let Some(mu) = affine_minimizer(pts, &s) else {
                return x;
            };
            if mu.iter().all(|&m| m > 1e-15) {
                lam = mu;
                break;
            }
            let theta = lam
                .iter()
                .zip(&mu)
                .filter(|(_, m)| **m <= 1e-15)
                .map(|(l, m)| l / (l - m))
                .fold(1.0, f64::min);
            for (l, m) in lam.iter_mut().zip(&mu) {
                *l = (1.0 - theta) * *l + theta * m;
            }
            let mut k = 0;
            while k < s.len() {
                if lam[k] <= 1e-15 {
                    s.remove(k);
                    lam.remove(k);
                } else {
                    k += 1;
                }
            }
            let total: f64 = lam.iter().sum();
            lam.iter_mut().for_each(|l| *l /= total);
        }
        x = s
            .iter()
            .zip(&lam)
            .fold(SVector::zeros(), |acc, (&i, l)| acc + pts[i] * *l);
    }
    x
}

/// Weights `μ` (Σ μ = 1) of the point of minimum norm on the affine hull of
/// `pts[s]`: `[G 1; 1ᵀ 0] [μ; ν] = [0; 1]` with `G` the Gram matrix.
/// `None` when the system is singular (affinely dependent corral).
fn affine_minimizer<const D: usize>(pts: &[SVector<f64, D>], s: &[usize]) -> Option<Vec<f64>> {
    let n = s.len();
    let mut m = nalgebra::DMatrix::<f64>::zeros(n + 1, n + 1);
    let mut rhs = nalgebra::DVector::<f64>::zeros(n + 1);
    for (r, &i) in s.iter().enumerate() {
        for (c, &j) in s.iter().enumerate() {
            m[(r, c)] = pts[i].dot(&pts[j]);
        }
        m[(r, n)] = 1.0;
        m[(n, r)] = 1.0;
    }
    rhs[n] = 1.0;
    let sol = m.lu().solve(&rhs)?;
    let mu: Vec<f64> = sol.iter().take(n).copied().collect();
    mu.iter().all(|v| v.is_finite()).then_some(mu)
}

/// IRIS's greedy separation. `points` are the candidate obstacle points,
/// `polytopes` the vertex lists. Obstacles are visited in increasing
/// ellipsoid distance (ties by index); one whose points already satisfy
/// `aᵀ x ≥ b` for an earlier plane is skipped, otherwise its tangent plane is
/// added. Returns the planes in the order they were made; every point and
/// every vertex of every polytope satisfies `aᵀ x ≥ b` for at least one of
/// them (is not strictly inside).
pub(crate) fn separate<const D: usize>(
    e: &Ellipsoid<D>,
    points: &[SVector<f64, D>],
    polytopes: &[Vec<SVector<f64, D>>],
) -> Result<Vec<Plane<D>>, RegionError> {
    // (metric², index) of every point not yet excluded.
    let linv =
        e.l.solve_lower_triangular(&nalgebra::SMatrix::<f64, D, D>::identity())
            .ok_or(RegionError::Solver("singular ellipsoid".into()))?;
    let alive_init = points
        .iter()
        .enumerate()
        .map(|(k, p)| ((linv * (p - e.center)).norm_squared(), k));
    let mut alive: Vec<(f64, usize)> = alive_init.collect();
    let mut polys: Vec<(f64, usize, Plane<D>)> = Vec::new();
    for (k, vs) in polytopes.iter().enumerate() {
        if vs.is_empty() {
            continue;
        }
        match polytope_plane(e, vs)? {
            Some((dist, plane)) => polys.push((dist * dist, k, plane)),
            None => return Err(RegionError::SeedInObstacle),
        }
    }
    polys.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));

    // One pass per plane: drop the points it excludes and find the
    // closest survivor (ties by index), which is the next greedy candidate.
    let closest = |alive: &[(f64, usize)]| {
        alive
            .iter()
            .copied()
            .min_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)))
    };
    let mut planes: Vec<Plane<D>> = Vec::new();
    let mut next_poly = 0;
    let mut best = closest(&alive);
    loop {
        let point_dist = best.map_or(f64::INFINITY, |b| b.0);
        let plane = if next_poly < polys.len() && polys[next_poly].0 <= point_dist {
            let (_, k, plane) = polys[next_poly];
            next_poly += 1;
            let vs = &polytopes[k];
            let done = planes
                .iter()
                .any(|(a, b)| vs.iter().all(|v| a.dot(v) >= *b));
            if done {
                continue;
            }
            plane
        } else if let Some((_, k)) = best {
            let p = &points[k];
            let u = e
                .to_unit(p)
                .ok_or(RegionError::Solver("singular ellipsoid".into()))?;
            point_plane(e, p, &u).ok_or(RegionError::SeedInObstacle)?
        } else {
            break;
        };
        let (a, b) = plane;
        alive.retain(|r| a.dot(&points[r.1]) < b);
        best = closest(&alive);
        planes.push(plane);
    }
    Ok(planes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector3};

    #[test]
    fn min_norm_point_known_cases() {
        // segment (1, −1)–(1, 2): closest point (1, 0)
        let x = min_norm_point(&[Vector2::new(1.0, -1.0), Vector2::new(1.0, 2.0)]);
        assert!((x - Vector2::new(1.0, 0.0)).norm() < 1e-12);
        // triangle containing the origin
        let x = min_norm_point(&[
            Vector2::new(1.0, -1.0),
            Vector2::new(-1.0, -1.0),
            Vector2::new(0.0, 1.0),
        ]);
        assert!(x.norm() < 1e-12);
        // unit cube shifted to [1, 2]³: vertex (1, 1, 1)
        let cube: Vec<Vector3<f64>> = (0..8)
            .map(|m| {
                Vector3::new(
                    1.0 + (m & 1) as f64,
                    1.0 + (m >> 1 & 1) as f64,
                    1.0 + (m >> 2 & 1) as f64,
                )
            })
            .collect();
        assert!((min_norm_point(&cube) - Vector3::repeat(1.0)).norm() < 1e-12);
        // face [1, 2]² × {z} of a box straddling the axes: (0, 0, 1) on z = 1
        let slab: Vec<Vector3<f64>> = (0..8)
            .map(|m| {
                Vector3::new(
                    -1.0 + 2.0 * (m & 1) as f64,
                    -1.0 + 3.0 * (m >> 1 & 1) as f64,
                    1.0 + (m >> 2 & 1) as f64,
                )
            })
            .collect();
        assert!((min_norm_point(&slab) - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
    }

    #[test]
    fn tangent_plane_of_axis_ellipse() {
        // E: half-axes 2 (x), 1 (y). The point (0, 3) gives the plane y ≤ 3;
        // (4, 0) gives x ≤ 4.
        let e = Ellipsoid {
            center: Vector2::zeros(),
            l: nalgebra::Matrix2::new(2.0, 0.0, 0.0, 1.0),
        };
        let pts = [Vector2::new(0.0, 3.0), Vector2::new(4.0, 0.0)];
        let planes = separate(&e, &pts, &[]).unwrap();
        // (0, 3) has metric 3, (4, 0) metric 2: (4, 0) first
        assert_eq!(planes.len(), 2);
        assert!((planes[0].0 - Vector2::new(1.0, 0.0)).norm() < 1e-12 && planes[0].1 == 4.0);
        assert!((planes[1].0 - Vector2::new(0.0, 1.0)).norm() < 1e-12 && planes[1].1 == 3.0);
    }
}
