//! Row-set utilities for the region of Alg. 3.4: canonical order,
//! redundancy removal after the union (eq. 3-12), the safety margin, and the
//! wire form [`Row3`].

use std::cmp::Ordering;

use clarabel::solver::SolverStatus;
use clarabel::solver::SupportedConeT::NonnegativeConeT;
use nalgebra::SVector;

use super::conic::{self, Accuracy, Triplets};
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
/// The result is in the canonical order (input order does not matter).
/// An empty (infeasible) polytope is returned after steps 1-2 only.
/// A non-finite or negative `tol` is treated as 0.
pub fn remove_redundant<const D: usize>(p: &Polytope<D>, tol: f64) -> Polytope<D> {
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
    // Step 3: LP per row, in canonical order.
    for i in 0..m {
        if !keep[i] {
            continue;
        }
        match implied_max(&valid, &keep, i) {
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
    out
}

enum LpOutcome {
    Max(f64),
    Infeasible,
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
}
