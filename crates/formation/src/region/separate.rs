//! Separating hyperplanes of IRIS (Deits & Tedrake 2014, §3.5 of the
//! thesis): for every obstacle the tangent plane of the scaled ellipsoid
//! `{x : ‖L⁻¹ (x − d)‖ ≤ r}` at the obstacle's closest point in that metric,
//! taken greedily in order of ellipsoid distance, skipping obstacles that a
//! previous plane already excludes.

use clarabel::solver::SolverStatus;
use clarabel::solver::SupportedConeT::{NonnegativeConeT, ZeroConeT};
use nalgebra::SVector;

use super::conic::{self, Accuracy, Triplets};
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
/// metric, by the QP `min ½ ‖V' λ‖²  s.t.  Σ λ = 1, λ ≥ 0` over the unit-space
/// vertices `V' = L⁻¹ (V − d)`. Returns the metric distance and the plane
/// `a ∝ L⁻ᵀ u*`, `b = minⱼ aᵀ vⱼ` (shifted onto the nearest vertex, so every
/// vertex, hence the whole obstacle, satisfies `aᵀ x ≥ b` exactly).
/// `None` when the obstacle contains the centre.
pub(crate) fn polytope_plane<const D: usize>(
    e: &Ellipsoid<D>,
    vertices: &[SVector<f64, D>],
    acc: Accuracy,
) -> Result<Option<(f64, Plane<D>)>, RegionError> {
    let vs: Vec<SVector<f64, D>> = vertices
        .iter()
        .map(|v| e.to_unit(v).ok_or(RegionError::Solver("singular ellipsoid".into())))
        .collect::<Result<_, _>>()?;
    let ustar = if vs.len() == 1 {
        vs[0]
    } else {
        let m = vs.len();
        let mut p = Triplets::default();
        for i in 0..m {
            for j in i..m {
                p.push(i, j, vs[i].dot(&vs[j]));
            }
        }
        let mut a = Triplets::default();
        let mut b = vec![0.0; m + 1];
        for j in 0..m {
            a.push(0, j, 1.0);
            a.push(1 + j, j, -1.0);
        }
        b[0] = 1.0;
        let cones = [ZeroConeT(1), NonnegativeConeT(m)];
        let sol = conic::solve(m, p, &vec![0.0; m], a, &b, &cones, acc)?;
        if !matches!(
            sol.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved | SolverStatus::MaxIterations
        ) {
            return Err(RegionError::Solver(format!("closest point: {:?}", sol.status)));
        }
        vs.iter()
            .zip(&sol.x)
            .fold(SVector::<f64, D>::zeros(), |s, (v, l)| s + v * l.max(0.0))
    };
    let Some(a) = unit(back_substitute(e, &ustar)) else {
        return Ok(None);
    };
    let b = vertices
        .iter()
        .map(|v| a.dot(v))
        .fold(f64::INFINITY, f64::min);
    Ok(Some((ustar.norm(), (a, b))))
}

/// IRIS's greedy separation. `points` are the candidate obstacle points,
/// `polytopes` the vertex lists. Returns the planes in the order they were
/// made; every point and every vertex of every polytope satisfies
/// `aᵀ x ≥ b` for at least one of them (is not strictly inside).
pub(crate) fn separate<const D: usize>(
    e: &Ellipsoid<D>,
    points: &[SVector<f64, D>],
    polytopes: &[Vec<SVector<f64, D>>],
    acc: Accuracy,
) -> Result<Vec<Plane<D>>, RegionError> {
    // (metric², index, unit-space image) of every point still to exclude.
    let mut rest: Vec<(f64, usize, SVector<f64, D>)> = Vec::with_capacity(points.len());
    for (k, p) in points.iter().enumerate() {
        let u = e.to_unit(p).ok_or(RegionError::Solver("singular ellipsoid".into()))?;
        rest.push((u.norm_squared(), k, u));
    }
    let mut polys: Vec<(f64, usize, Plane<D>)> = Vec::new();
    for (k, vs) in polytopes.iter().enumerate() {
        if vs.is_empty() {
            continue;
        }
        match polytope_plane(e, vs, acc)? {
            Some((dist, plane)) => polys.push((dist * dist, k, plane)),
            None => return Err(RegionError::SeedInObstacle),
        }
    }
    let mut planes = Vec::new();
    loop {
        let best_point = rest
            .iter()
            .enumerate()
            .min_by(|x, y| x.1.0.total_cmp(&y.1.0).then(x.1.1.cmp(&y.1.1)))
            .map(|(i, r)| (i, r.0));
        let best_poly = polys
            .iter()
            .enumerate()
            .min_by(|x, y| x.1.0.total_cmp(&y.1.0).then(x.1.1.cmp(&y.1.1)))
            .map(|(i, r)| (i, r.0));
        let plane = match (best_point, best_poly) {
            (None, None) => break,
            (Some((_, dp)), Some((j, dq))) if dq < dp => polys.swap_remove(j).2,
            (None, Some((j, _))) => polys.swap_remove(j).2,
            (Some((i, _)), _) => {
                let (_, k, u) = rest[i];
                match point_plane(e, &points[k], &u) {
                    Some(pl) => pl,
                    None => return Err(RegionError::SeedInObstacle),
                }
            }
        };
        let (a, b) = plane;
        rest.retain(|r| a.dot(&points[r.1]) < b);
        polys.retain(|q| polytopes[q.1].iter().any(|v| a.dot(v) < b));
        // keep the ordering of `polys` deterministic after swap_remove
        polys.sort_by_key(|q| q.1);
        planes.push(plane);
    }
    Ok(planes)
}
