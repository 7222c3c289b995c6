//! A small exact LP for the redundancy test of [`super::rows`]: Seidel's
//! incremental algorithm in a few variables (3 for the redundancy LPs, 4
//! for the Chebyshev centre).
//!
//! `max cᵀz  s.t.  aⱼᵀ z ≤ bⱼ,  |z_k| ≤ M` (the box keeps it bounded; the
//! callers centre `z` on a point of the region and `M` is far larger than
//! any region). Rows are added one at a time; while the current optimum
//! `v` satisfies the new row it stays optimal, otherwise some optimum of
//! the rows so far lies on the new row's plane (the segment from any new
//! optimum to `v` crosses it without losing objective), so the LP is
//! solved again on that plane: one variable `z_p` (the largest `|aₖ[p]|`)
//! is eliminated, `z_p = (bₖ − Σ_{q≠p} aₖ[q] z_q) / aₖ[p]`, which keeps
//! the box of the other variables and turns `|z_p| ≤ M` into two rows.
//! In one variable the feasible set is an interval. Deterministic: the
//! rows are taken in a fixed scrambled order (Seidel's expected
//! `O(d! n)` needs an order unrelated to the geometry; the canonical
//! order sorts by normal).

/// Half-width of the box around the centre (m).
pub(super) const BOX: f64 = 1e3;
/// Feasibility slack of a row test.
const EPS: f64 = 1e-11;
/// Most variables.
pub(super) const MAX_D: usize = 4;

/// A row `aᵀz ≤ b` in at most [`MAX_D`] variables (unused entries 0).
pub(super) type Row = ([f64; MAX_D], f64);

/// The row `aᵀz ≤ b` (`a.len() ≤ MAX_D`; longer `a` is cut).
pub(super) fn row(a: impl IntoIterator<Item = f64>, b: f64) -> Row {
    let mut r = [0.0; MAX_D];
    for (x, v) in r.iter_mut().zip(a) {
        *x = v;
    }
    (r, b)
}

/// `max cᵀz` over `rows` and the box in the first `d ≤ MAX_D` variables
/// (the other entries of `c` and the rows are ignored), `None` when
/// infeasible or `d > MAX_D`.
pub(super) fn maximize(d: usize, c: &[f64; MAX_D], rows: &[Row]) -> Option<[f64; MAX_D]> {
    if d > MAX_D {
        return None;
    }
    // Scrambled once here; the subproblems keep the order they inherit.
    let rows: Vec<Row> = scrambled(rows.len()).into_iter().map(|i| rows[i]).collect();
    let mut scratch: Vec<Vec<Row>> = (0..d).map(|_| Vec::with_capacity(rows.len() + 2)).collect();
    solve(d, c, &rows, &mut scratch)
}

/// Seidel's LP in `d` variables, rows taken in the given order;
/// `scratch[k]` holds the rows of the `k`-variable subproblems (one
/// buffer per level, reused).
fn solve(
    d: usize,
    c: &[f64; MAX_D],
    rows: &[Row],
    scratch: &mut [Vec<Row>],
) -> Option<[f64; MAX_D]> {
    if d == 0 {
        return rows.iter().all(|r| r.1 >= -EPS).then_some([0.0; MAX_D]);
    }
    if d == 1 {
        let (mut lo, mut hi) = (-BOX, BOX);
        for (a, b) in rows {
            if a[0] > EPS {
                hi = hi.min(b / a[0]);
            } else if a[0] < -EPS {
                lo = lo.max(b / a[0]);
            } else if *b < -EPS {
                return None;
            }
        }
        if lo > hi + EPS {
            return None;
        }
        let mut z = [0.0; MAX_D];
        z[0] = if c[0] >= 0.0 { hi.max(lo) } else { lo.min(hi) };
        return Some(z);
    }
    let mut v = [0.0; MAX_D];
    for k in 0..d {
        v[k] = if c[k] >= 0.0 { BOX } else { -BOX };
    }
    let (sub, deeper) = scratch.split_last_mut()?;
    for (pos, &(a, b)) in rows.iter().enumerate() {
        let lhs: f64 = (0..d).map(|q| a[q] * v[q]).sum();
        if lhs <= b + EPS * (1.0 + b.abs()) {
            continue;
        }
        // The optimum moves onto aᵀz = b: eliminate z_p.
        let p = (0..d)
            .max_by(|&i, &j| a[i].abs().total_cmp(&a[j].abs()))
            .unwrap_or(0);
        if a[p].abs() < EPS {
            // 0ᵀz ≤ b with b < 0 (up to EPS): infeasible.
            return None;
        }
        let reduce = |u: &[f64; MAX_D]| {
            let mut r = [0.0; MAX_D];
            for (i, q) in (0..d).filter(|&q| q != p).enumerate() {
                r[i] = u[q] - u[p] * a[q] / a[p];
            }
            r
        };
        let c2 = reduce(c);
        sub.clear();
        for (aj, bj) in &rows[..pos] {
            sub.push((reduce(aj), bj - aj[p] * b / a[p]));
        }
        // |z_p| ≤ BOX as rows in the other variables.
        let mut unit = [0.0; MAX_D];
        unit[p] = 1.0;
        sub.push((reduce(&unit), BOX - b / a[p]));
        unit[p] = -1.0;
        sub.push((reduce(&unit), BOX + b / a[p]));
        let y = solve(d - 1, &c2, sub, deeper)?;
        let mut rest = 0.0;
        for (i, q) in (0..d).filter(|&q| q != p).enumerate() {
            v[q] = y[i];
            rest += a[q] * y[i];
        }
        v[p] = (b - rest) / a[p];
    }
    Some(v)
}

/// A fixed permutation of `0..n` unrelated to the row order (sorted by a
/// multiplicative hash of the index).
fn scrambled(n: usize) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by_key(|&i| ((i as u64).wrapping_add(1)).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    idx
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Vector3};

    /// [`maximize`] on `Vec` rows, the optimum's first `c.len()` entries.
    fn max_vec(c: &[f64], rows: &[(Vec<f64>, f64)]) -> Option<Vec<f64>> {
        let rows: Vec<Row> = rows
            .iter()
            .map(|(a, b)| row(a.iter().copied(), *b))
            .collect();
        let (cr, _) = row(c.iter().copied(), 0.0);
        maximize(c.len(), &cr, &rows).map(|z| z[..c.len()].to_vec())
    }
    use rand::{Rng, SeedableRng};

    /// Brute force in 3-D: every vertex from three planes (rows and box
    /// faces) that satisfies all rows; the best objective among them.
    fn brute(c: &[f64], rows: &[(Vec<f64>, f64)]) -> Option<f64> {
        let mut planes: Vec<(Vector3<f64>, f64)> = rows
            .iter()
            .map(|(a, b)| (Vector3::new(a[0], a[1], a[2]), *b))
            .collect();
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = 1.0;
            planes.push((e, BOX));
            planes.push((-e, BOX));
        }
        let feasible = |x: &Vector3<f64>| planes.iter().all(|(a, b)| a.dot(x) <= b + 1e-7);
        let c = Vector3::new(c[0], c[1], c[2]);
        let mut best: Option<f64> = None;
        for i in 0..planes.len() {
            for j in i + 1..planes.len() {
                for k in j + 1..planes.len() {
                    let m = Matrix3::from_rows(&[
                        planes[i].0.transpose(),
                        planes[j].0.transpose(),
                        planes[k].0.transpose(),
                    ]);
                    let Some(inv) = m.try_inverse() else { continue };
                    let x = inv * Vector3::new(planes[i].1, planes[j].1, planes[k].1);
                    if x.iter().all(|v| v.is_finite()) && feasible(&x) {
                        let v = c.dot(&x);
                        best = Some(best.map_or(v, |b: f64| b.max(v)));
                    }
                }
            }
        }
        best
    }

    #[test]
    fn matches_brute_force_vertex_enumeration() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (mut feasible, mut infeasible) = (0, 0);
        for _ in 0..300 {
            let mut dir = || -> Vector3<f64> {
                Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                )
                .normalize()
            };
            let c = dir();
            let n = 3 + (c.x.abs() * 20.0) as usize;
            let mut rows = Vec::new();
            for _ in 0..n {
                let a = dir();
                // Mostly around the origin; sometimes a row that cuts it off.
                let b = if a.x > 0.9 {
                    -2.0
                } else {
                    0.5 + 3.0 * a.y.abs()
                };
                rows.push((vec![a.x, a.y, a.z], b));
            }
            let c = [c.x, c.y, c.z];
            match (max_vec(&c, &rows), brute(&c, &rows)) {
                (Some(z), Some(v)) => {
                    let got: f64 = c.iter().zip(&z).map(|(a, b)| a * b).sum();
                    assert!((got - v).abs() <= 1e-7 * (1.0 + v.abs()), "{got} vs {v}");
                    for (a, b) in &rows {
                        let lhs: f64 = a.iter().zip(&z).map(|(x, y)| x * y).sum();
                        assert!(lhs <= b + 1e-7);
                    }
                    feasible += 1;
                }
                (None, None) => infeasible += 1,
                (got, want) => panic!("{got:?} vs {want:?} on {rows:?}"),
            }
        }
        assert!(
            feasible > 50 && infeasible > 10,
            "{feasible} / {infeasible}"
        );
    }

    #[test]
    fn one_and_two_variables() {
        // max x s.t. x ≤ 2, −x ≤ 1.
        assert_eq!(
            max_vec(&[1.0], &[(vec![1.0], 2.0), (vec![-1.0], 1.0)]),
            Some(vec![2.0])
        );
        // x ≤ −1 and x ≥ 1: infeasible.
        assert_eq!(
            max_vec(&[1.0], &[(vec![1.0], -1.0), (vec![-1.0], -1.0)]),
            None
        );
        // max x + y s.t. x + 2y ≤ 4, 3x + y ≤ 6: vertex (1.6, 1.2), value 2.8.
        let z = max_vec(&[1.0, 1.0], &[(vec![1.0, 2.0], 4.0), (vec![3.0, 1.0], 6.0)]).unwrap();
        assert!(
            (z[0] - 1.6).abs() < 1e-9 && (z[1] - 1.2).abs() < 1e-9,
            "{z:?}"
        );
    }
}
