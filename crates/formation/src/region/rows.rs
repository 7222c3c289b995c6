//! Row-set utilities for the region of Alg. 3.4: canonical order,
//! redundancy removal after the union (eq. 3-12), the safety margin, and the
//! wire form [`Row3`].

use std::cmp::Ordering;

use clarabel::solver::SolverStatus;
use clarabel::solver::SupportedConeT::NonnegativeConeT;
use nalgebra::SVector;

use super::conic::{self, Accuracy, Triplets};
use super::seidel;
use super::{Polytope, Row3};

/// Lexicographic order on `[a₀, …, a_{D−1}, b]` (`f64::total_cmp`), the
/// canonical row order shared with [`super::union_rows`].
fn cmp_row<const D: usize>(p: (&SVector<f64, D>, f64), q: (&SVector<f64, D>, f64)) -> Ordering {
    p.0.iter()
        .zip(q.0.iter())
        .map(|(x, y)| x.total_cmp(y))
        .find(|o| o.is_ne())
        .unwrap_or_else(|| p.1.total_cmp(&q.1))
}

/// The rows of `p` sorted into the canonical order (bit-identical output
/// for any permutation of the same rows).
pub fn canonical<const D: usize>(p: &Polytope<D>) -> Polytope<D> {
    let mut rows: Vec<(SVector<f64, D>, f64)> =
        p.a.iter().copied().zip(p.b.iter().copied()).collect();
    rows.sort_by(|x, y| cmp_row((&x.0, x.1), (&y.0, y.1)));
    Polytope {
        a: rows.iter().map(|r| r.0).collect(),
        b: rows.iter().map(|r| r.1).collect(),
    }
}

/// `{x : aᵢᵀ x ≤ bᵢ − margin}`: with unit normals this erodes the region by
/// `margin` metres (the body radius + safety margin of DESIGN §4; negative
/// grows it). A non-finite `margin` returns `p` unchanged.
pub fn shrink<const D: usize>(p: &Polytope<D>, margin: f64) -> Polytope<D> {
    if !margin.is_finite() {
        return p.clone();
    }
    Polytope {
        a: p.a.clone(),
        b: p.b.iter().map(|b| b - margin).collect(),
    }
}

/// Accuracy of the redundancy LPs.
const LP_ACCURACY: Accuracy = Accuracy {
    tol: 1e-9,
    max_iter: 100,
    equilibrate: true,
};

/// Drops the rows of `p` implied by the others, within `tol` (m), so the
/// SQP of §3.6 sees fewer constraints after the union of Alg. 3.4:
///
/// 1. rows with a non-finite entry or a normal that is not unit (±1e-6) are
///    dropped;
/// 2. of rows whose normals agree within `tol` (max-norm), only the
///    tightest (smallest `b`) is kept, which also removes duplicates;
/// 3. row `i` is dropped when the LP `max aᵢᵀ x  s.t.  aⱼᵀ x ≤ bⱼ (j ≠ i kept),
///    aᵢᵀ x ≤ bᵢ + 1` attains at most `bᵢ + tol` (clarabel).
///
/// Most rows of a merged region are facets (≈ 19 of 21 in the forest), so
/// step 3 first looks for a witness that needs no LP: from the Chebyshev
/// centre `x₀` of the rows (one LP for all), the ray `x₀ + t aᵢ` meets
/// the other kept rows first at `t* = min_{j: aⱼᵀaᵢ > 0} (bⱼ − aⱼᵀx₀) /
/// aⱼᵀaᵢ`; when `aᵢᵀx₀ + t* > bᵢ + tol`, points of the ray just before
/// `t*` satisfy every other kept row and violate row `i` by more than
/// `tol`, so the LP's maximum is above `bᵢ + tol` and the row is kept
/// without solving it. Rows without such a witness get the LP.
///
/// The result is in the canonical order (input order does not matter).
/// An empty (infeasible) polytope is returned after steps 1-2 only.
/// A non-finite or negative `tol` is treated as 0.
pub fn remove_redundant<const D: usize>(p: &Polytope<D>, tol: f64) -> Polytope<D> {
    remove_redundant_with(p, tol, true).0
}

fn remove_redundant_with<const D: usize>(
    p: &Polytope<D>,
    tol: f64,
    witnesses: bool,
) -> (Polytope<D>, usize) {
    let tol = if tol.is_finite() && tol > 0.0 {
        tol
    } else {
        0.0
    };
    let valid = Polytope {
        a: Vec::new(),
        b: Vec::new(),
    };
    let mut valid = p.a.iter().zip(&p.b).fold(valid, |mut acc, (a, b)| {
        if a.iter().all(|v| v.is_finite()) && b.is_finite() && (a.norm() - 1.0).abs() <= 1e-6 {
            acc.a.push(*a);
            acc.b.push(*b);
        }
        acc
    });
    valid = canonical(&valid);
    // Step 2: parallel copies, keep the tightest.
    let m = valid.len();
    let mut keep = vec![true; m];
    for i in 0..m {
        for j in 0..m {
            if i != j && keep[j] && (valid.a[i] - valid.a[j]).amax() <= tol {
                let looser = valid.b[i] > valid.b[j] || (valid.b[i] == valid.b[j] && i > j);
                if looser {
                    keep[i] = false;
                    break;
                }
            }
        }
    }
    // Step 3: LP per row, in canonical order, unless a ray witness keeps it.
    let mut lps = 0;
    let centre = if witnesses {
        chebyshev_centre(&valid, &keep)
    } else {
        None
    };
    for i in 0..m {
        if !keep[i] {
            continue;
        }
        if let Some(x0) = &centre
            && ray_witness(&valid, &keep, i, x0, tol)
        {
            continue;
        }
        lps += 1;
        let outcome = match &centre {
            Some(x0) if D <= 3 => match implied_max_seidel(&valid, &keep, i, x0) {
                Some(v) => LpOutcome::Max(v),
                // Infeasible by Seidel's test: let clarabel decide.
                None => implied_max(&valid, &keep, i),
            },
            _ => implied_max(&valid, &keep, i),
        };
        match outcome {
            LpOutcome::Max(v) if v <= valid.b[i] + tol => keep[i] = false,
            LpOutcome::Max(_) => {}
            LpOutcome::Infeasible => break,
        }
    }
    let mut out = Polytope::new();
    for i in (0..m).filter(|&i| keep[i]) {
        out.a.push(valid.a[i]);
        out.b.push(valid.b[i]);
    }
    (out, lps)
}

enum LpOutcome {
    Max(f64),
    Infeasible,
}

/// The Chebyshev centre of the kept rows (unit normals): `max r  s.t.
/// aⱼᵀ x + r ≤ bⱼ, 0 ≤ r ≤ 1` (Seidel's LP in `D + 1 ≤ 4` variables,
/// clarabel when that fails). `None` when the rows leave no interior
/// (`r ≤ 1e-9`), the LP fails, or the point misses a row by more than
/// 1e-9 (then every row goes to its own LP, as without witnesses).
fn chebyshev_centre<const D: usize>(p: &Polytope<D>, keep: &[bool]) -> Option<SVector<f64, D>> {
    let inside = |x: &SVector<f64, D>, r: f64| {
        r > 1e-9
            && x.iter().all(|v| v.is_finite())
            && (0..p.len())
                .filter(|&j| keep[j])
                .all(|j| p.a[j].dot(x) <= p.b[j] + 1e-9)
    };
    // Seidel's LP in D + 1 variables (x, r) first; clarabel when it fails.
    if D < seidel::MAX_D {
        let mut rows: Vec<seidel::Row> = (0..p.len())
            .filter(|&j| keep[j])
            .map(|j| seidel::row(p.a[j].iter().copied().chain([1.0]), p.b[j]))
            .collect();
        let unit_r =
            |sign: f64| seidel::row((0..=D).map(|k| if k == D { sign } else { 0.0 }), 0.0).0;
        rows.push((unit_r(1.0), 1.0));
        rows.push((unit_r(-1.0), 0.0));
        if let Some(z) = seidel::maximize(D + 1, &unit_r(1.0), &rows) {
            let x = SVector::<f64, D>::from_fn(|k, _| z[k]);
            if inside(&x, z[D]) {
                return Some(x);
            }
        }
    }
    let mut a = Triplets::default();
    let mut b = Vec::new();
    for j in (0..p.len()).filter(|&j| keep[j]) {
        for k in 0..D {
            a.push(b.len(), k, p.a[j][k]);
        }
        a.push(b.len(), D, 1.0);
        b.push(p.b[j]);
    }
    if b.is_empty() {
        return None;
    }
    a.push(b.len(), D, 1.0);
    b.push(1.0);
    a.push(b.len(), D, -1.0);
    b.push(0.0);
    let mut q = vec![0.0; D + 1];
    q[D] = -1.0;
    let cones = [NonnegativeConeT(b.len())];
    let sol = conic::solve(D + 1, Triplets::default(), &q, a, &b, &cones, LP_ACCURACY).ok()?;
    if !matches!(
        sol.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    ) {
        return None;
    }
    let x = SVector::<f64, D>::from_fn(|k, _| sol.x[k]);
    inside(&x, sol.x[D]).then_some(x)
}

/// Whether the ray from `x0` along `aᵢ` gets past `bᵢ + tol` before the
/// other kept rows stop it (see [`remove_redundant`]): a proof that row
/// `i` is not implied by them. A conservative margin of 1e-12 (relative)
/// keeps borderline rows for the LP.
fn ray_witness<const D: usize>(
    p: &Polytope<D>,
    keep: &[bool],
    i: usize,
    x0: &SVector<f64, D>,
    tol: f64,
) -> bool {
    let ai = &p.a[i];
    let need = p.b[i] + tol - ai.dot(x0);
    if need.is_nan() || need <= 0.0 {
        return false;
    }
    let mut reach = f64::INFINITY;
    for j in (0..p.len()).filter(|&j| keep[j] && j != i) {
        let c = p.a[j].dot(ai);
        if c > 1e-12 {
            reach = reach.min((p.b[j] - p.a[j].dot(x0)) / c);
        }
    }
    reach > need + 1e-12 * (1.0 + need.abs())
}

/// [`implied_max`] by [`super::seidel`] in coordinates centred on `x0`
/// (a point of the region): `Some(max)`, or `None` when Seidel's LP finds
/// the rows infeasible.
fn implied_max_seidel<const D: usize>(
    p: &Polytope<D>,
    keep: &[bool],
    i: usize,
    x0: &SVector<f64, D>,
) -> Option<f64> {
    let shifted = |j: usize| seidel::row(p.a[j].iter().copied(), p.b[j] - p.a[j].dot(x0));
    let mut rows: Vec<seidel::Row> = (0..p.len())
        .filter(|&j| keep[j] && j != i)
        .map(shifted)
        .collect();
    let (ai, bi) = shifted(i);
    rows.push((ai, bi + 1.0));
    let z = seidel::maximize(D, &ai, &rows)?;
    Some(ai.iter().zip(&z).map(|(a, z)| a * z).sum::<f64>() + p.a[i].dot(x0))
}

/// `max aᵢᵀ x` over the kept rows other than `i`, capped by `aᵢᵀ x ≤ bᵢ + 1`.
/// A solver failure is reported as `Max(+∞)` (the row is kept).
fn implied_max<const D: usize>(p: &Polytope<D>, keep: &[bool], i: usize) -> LpOutcome {
    let mut a = Triplets::default();
    let mut b = Vec::new();
    for j in (0..p.len()).filter(|&j| keep[j] && j != i) {
        for k in 0..D {
            a.push(b.len(), k, p.a[j][k]);
        }
        b.push(p.b[j]);
    }
    for k in 0..D {
        a.push(b.len(), k, p.a[i][k]);
    }
    b.push(p.b[i] + 1.0);
    let q: Vec<f64> = p.a[i].iter().map(|v| -v).collect();
    let cones = [NonnegativeConeT(b.len())];
    match conic::solve(D, Triplets::default(), &q, a, &b, &cones, LP_ACCURACY) {
        Ok(sol) => match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                LpOutcome::Max(p.a[i].iter().zip(&sol.x).map(|(a, x)| a * x).sum())
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                LpOutcome::Infeasible
            }
            _ => LpOutcome::Max(f64::INFINITY),
        },
        Err(_) => LpOutcome::Max(f64::INFINITY),
    }
}

/// The wire form of a 3-D region: one `[a_x, a_y, a_z, b]` per row, in the
/// row order of `p`.
pub fn to_rows(p: &Polytope<3>) -> Vec<Row3> {
    p.a.iter()
        .zip(&p.b)
        .map(|(a, b)| [a.x, a.y, a.z, *b])
        .collect()
}

/// A 3-D region from its wire form, in row order. Rows whose normal is unit
/// within 1e-9 are copied bit for bit; others are normalized
/// ([`Polytope::push`]); rows with a non-finite entry or zero normal are
/// dropped.
pub fn from_rows(rows: &[Row3]) -> Polytope<3> {
    let mut p = Polytope::new();
    for r in rows {
        if !r.iter().all(|v| v.is_finite()) {
            continue;
        }
        let a = SVector::<f64, 3>::new(r[0], r[1], r[2]);
        if (a.norm() - 1.0).abs() <= 1e-9 {
            p.a.push(a);
            p.b.push(r[3]);
        } else {
            p.push(a, r[3]);
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::region::union_rows;
    use nalgebra::Vector3;

    fn unit_box() -> Polytope<3> {
        Polytope::from_box(&Vector3::new(0.0, 0.0, 0.0), &Vector3::new(1.0, 2.0, 3.0))
    }

    #[test]
    fn union_then_remove_redundant() {
        let mine = to_rows(&unit_box());
        // a duplicate, a looser parallel copy of x ≤ 1, an implied oblique row
        // (x + y ≤ 3.5 / √2 · √2: max x + y over the box is 3), and one real cut
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let theirs = vec![
            mine[0],
            [1.0, 0.0, 0.0, 1.5],
            [s, s, 0.0, 3.5 * s],
            [0.0, 0.0, 1.0, 2.0],
        ];
        let mut known = mine.clone();
        let added = union_rows(&mut known, &theirs, 1e-9);
        assert_eq!(added, 3);
        let out = remove_redundant(&from_rows(&known), 1e-9);
        // z ≤ 3 is implied by z ≤ 2; x ≤ 1.5 and the oblique row by the box
        let want = canonical(&{
            let mut p = Polytope::from_box(&Vector3::zeros(), &Vector3::new(1.0, 2.0, 2.0));
            p.a.truncate(6);
            p
        });
        assert_eq!(out, want);
        // input order does not matter
        let mut rev = known.clone();
        rev.reverse();
        let p = Polytope {
            a: rev.iter().map(|r| Vector3::new(r[0], r[1], r[2])).collect(),
            b: rev.iter().map(|r| r[3]).collect(),
        };
        assert_eq!(remove_redundant(&p, 1e-9), out);
    }

    #[test]
    fn non_redundant_oblique_row_is_kept() {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let mut p = unit_box();
        p.a.push(Vector3::new(s, s, 0.0));
        p.b.push(2.5 * s); // x + y ≤ 2.5 cuts the corner (1, 2), implies nothing
        let out = remove_redundant(&p, 1e-9);
        assert_eq!(out.len(), 7);
        assert!(out.b.contains(&(2.5 * s)));
        // x + y ≤ 2 makes y ≤ 2 redundant (with x ≥ 0)
        p.b[6] = 2.0 * s;
        let out = remove_redundant(&p, 1e-9);
        assert_eq!(out.len(), 6);
        assert!(!out.a.contains(&Vector3::new(0.0, 1.0, 0.0)));
    }

    #[test]
    fn shrink_and_wire_round_trip() {
        let p = unit_box();
        let q = shrink(&p, 0.25);
        assert!(q.contains(&Vector3::new(0.25, 0.25, 0.25), 1e-12));
        assert!(!q.contains(&Vector3::new(0.2, 1.0, 1.0), 1e-12));
        assert_eq!(shrink(&p, f64::NAN), p);
        assert_eq!(from_rows(&to_rows(&p)), p);
        let odd = from_rows(&[[2.0, 0.0, 0.0, 4.0], [f64::NAN, 0.0, 0.0, 1.0], [0.0; 4]]);
        assert_eq!(odd.a, vec![Vector3::new(1.0, 0.0, 0.0)]);
        assert_eq!(odd.b, vec![2.0]);
    }

    /// The ray witnesses only skip LPs: on random polytopes (facets
    /// tangent to the unit sphere, rows tangent to larger spheres that
    /// may or may not cut, near-parallel copies, a box) the kept rows are
    /// exactly those of the LP for every row, and some rows go each way.
    #[test]
    fn witnesses_keep_exactly_what_the_lps_keep() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (mut kept, mut dropped) = (0, 0);
        let mut lps = (0, 0);
        for _ in 0..200 {
            let mut p = Polytope::from_box(&Vector3::repeat(-3.0), &Vector3::repeat(3.0));
            let unit = |rng: &mut rand_chacha::ChaCha8Rng| loop {
                let v = Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                if v.norm() > 0.1 && v.norm() < 1.0 {
                    return v.normalize();
                }
            };
            let facets = rng.random_range(4..30);
            for _ in 0..facets {
                let a = unit(&mut rng);
                let r = rng.random_range(0.8..2.5);
                p.push(a, r);
                if rng.random_bool(0.2) {
                    // A near-parallel copy, looser by more than tol.
                    let b = (a + unit(&mut rng) * 1e-3).normalize();
                    p.push(b, r + rng.random_range(0.0..1e-3));
                }
            }
            let (fast, fast_lps) = remove_redundant_with(&p, 1e-9, true);
            let (slow, slow_lps) = remove_redundant_with(&p, 1e-9, false);
            assert_eq!(fast, slow);
            kept += fast.len();
            dropped += p.len() - fast.len();
            lps.0 += fast_lps;
            lps.1 += slow_lps;
        }
        assert!(
            kept > 1000 && dropped > 1000,
            "kept {kept}, dropped {dropped}"
        );
        // The witnesses settle over half of the kept rows here (a facet far
        // from the centre can hide behind a nearer one along its normal),
        // so at least a quarter of the LPs go.
        assert!(
            4 * lps.0 < 3 * lps.1,
            "{lps:?}, kept {kept}, dropped {dropped}"
        );
    }
}
