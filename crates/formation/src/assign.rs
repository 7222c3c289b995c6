//! Assignment to target positions (§3.7): the linear bottleneck assignment
//! problem (LBAP), with ties broken by the minimum total cost.
//!
//! Given the `n × n` cost matrix `c_ij` (the distance from UAV `i` to target
//! `j`), find the permutation `π` that minimizes
//!
//! ```text
//! b(π) = max_i c_{i π(i)}                        (bottleneck, the longest path)
//! ```
//!
//! and, among all permutations with the optimal bottleneck `b*`, the one
//! that minimizes the total `Σ_i c_{i π(i)}`.
//!
//! Method (exact, `O(n³)` worst case):
//! 1. `b*` by minimum-bottleneck augmenting paths from a greedy matching
//!    on the entries `≤ max(max_i min_j c_ij, max_j min_i c_ij)` (a lower
//!    bound of `b*`): each free row is matched along the alternating path
//!    whose largest entry is smallest, and the threshold rises to it.
//! 2. Min-sum assignment (shortest augmenting paths with potentials, the
//!    Hungarian / Jonker–Volgenant scheme) on the entries `≤ b*`; the others
//!    are forbidden.
//!
//! Deterministic: same matrix, same assignment, bit for bit.

use crate::segment::point_segment_distance;
use nalgebra::Vector3;
use thiserror::Error;

/// The result of [`bottleneck_assignment`].
#[derive(Clone, Debug, PartialEq)]
pub struct Assignment {
    /// `target_of[i]`: the target (column) of UAV (row) `i`; a permutation.
    pub target_of: Vec<usize>,
    /// `b* = max_i c_{i, target_of[i]}` (`0` for an empty problem).
    pub bottleneck: f64,
    /// `Σ_i c_{i, target_of[i]}`, minimal among the bottleneck-optimal
    /// assignments.
    pub total: f64,
}

/// Why [`bottleneck_assignment`] has no answer.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum AssignError {
    /// Row `row` has `len` entries but the matrix has `n` rows.
    #[error("cost matrix is not square: row {row} has {len} entries, expected {n}")]
    NotSquare {
        /// Offending row.
        row: usize,
        /// Its length.
        len: usize,
        /// Number of rows.
        n: usize,
    },
    /// Entry `(row, col)` is NaN or `−∞` (`+∞` is allowed: a forbidden pair).
    #[error("cost ({row}, {col}) is NaN or -inf")]
    InvalidCost {
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
    },
    /// Every assignment uses a forbidden (`+∞`) pair.
    #[error("no assignment with finite cost exists")]
    Infeasible,
}

/// The cost matrix of §3.7: `c_ij = ‖from_i − to_j‖` (m).
pub fn distance_matrix(from: &[Vector3<f64>], to: &[Vector3<f64>]) -> Vec<Vec<f64>> {
    from.iter()
        .map(|a| to.iter().map(|b| (a - b).norm()).collect())
        .collect()
}

/// §3.7: the exact linear bottleneck assignment of the square matrix
/// `cost` (rows = UAVs, columns = targets), ties broken by minimum total
/// cost (see the module docs). `+∞` entries are forbidden pairs. A `0 × 0`
/// matrix gives the empty assignment.
///
/// # Errors
/// [`AssignError::NotSquare`], [`AssignError::InvalidCost`] (NaN, `−∞`),
/// [`AssignError::Infeasible`] (no permutation avoids the `+∞` entries).
pub fn bottleneck_assignment(cost: &[Vec<f64>]) -> Result<Assignment, AssignError> {
    let n = cost.len();
    let mut c = Vec::with_capacity(n * n);
    for (row, r) in cost.iter().enumerate() {
        if r.len() != n {
            return Err(AssignError::NotSquare {
                row,
                len: r.len(),
                n,
            });
        }
        for (col, &x) in r.iter().enumerate() {
            if x.is_nan() || x == f64::NEG_INFINITY {
                return Err(AssignError::InvalidCost { row, col });
            }
        }
        c.extend_from_slice(r);
    }
    if n == 0 {
        return Ok(Assignment {
            target_of: Vec::new(),
            bottleneck: 0.0,
            total: 0.0,
        });
    }
    let b_star = bottleneck_value(&c, n).ok_or(AssignError::Infeasible)?;
    let target_of = min_sum(&c, n, b_star).ok_or(AssignError::Infeasible)?;
    let mut bottleneck = f64::NEG_INFINITY;
    let mut total = 0.0;
    for (i, &j) in target_of.iter().enumerate() {
        bottleneck = bottleneck.max(c[i * n + j]);
        total += c[i * n + j];
    }
    Ok(Assignment {
        target_of,
        bottleneck,
        total,
    })
}

/// An unmatched row or column in the matchings below.
const FREE: usize = usize::MAX;

/// Step 1: the optimal bottleneck `b*`, or `None` when no perfect matching
/// of finite entries exists.
///
/// Minimum-bottleneck augmenting paths: start from a greedy matching on
/// the entries `≤ t₀ = max(max_i min_j c_ij, max_j min_i c_ij)`, then for each
/// free row find the augmenting path whose largest new entry `λ` is smallest
/// (a minimax Dijkstra over alternating paths), set `t = max(t, λ)` and
/// augment. Exact: if a perfect matching `M*` with all entries `< λ`
/// existed, `M ⊕ M*` would contain an augmenting path from that row with
/// bottleneck `< λ` (the matched entries are `≤ t < λ`).
fn bottleneck_value(c: &[f64], n: usize) -> Option<f64> {
    let mut t = f64::NEG_INFINITY;
    for i in 0..n {
        let row_min = c[i * n..(i + 1) * n]
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let col_min = (0..n).map(|k| c[k * n + i]).fold(f64::INFINITY, f64::min);
        t = t.max(row_min).max(col_min);
    }
    if !t.is_finite() {
        return None;
    }
    let mut col_of = vec![FREE; n];
    let mut row_of = vec![FREE; n];
    for i in 0..n {
        if let Some(j) = (0..n).find(|&j| row_of[j] == FREE && c[i * n + j] <= t) {
            col_of[i] = j;
            row_of[j] = i;
        }
    }
    // label[j]: smallest bottleneck (clamped below at t) of an alternating
    // path from the root to column j; pred[j]: the row before j.
    let mut label = vec![f64::INFINITY; n];
    let mut pred = vec![FREE; n];
    let mut done = vec![false; n];
    for root in 0..n {
        if col_of[root] != FREE {
            continue;
        }
        label.iter_mut().for_each(|l| *l = f64::INFINITY);
        done.iter_mut().for_each(|d| *d = false);
        let (mut row, mut reach) = (root, t);
        let end = 'search: loop {
            // Relax from `row` and pick the unfinished column of smallest
            // label (smallest index on ties) in one pass. Labels never fall
            // below `reach`, so a free column reached at `reach` is optimal.
            let mut best = FREE;
            let mut best_label = f64::INFINITY;
            for j in 0..n {
                if done[j] {
                    continue;
                }
                let cand = reach.max(c[row * n + j]);
                if cand < label[j] {
                    label[j] = cand;
                    pred[j] = row;
                    if cand <= reach && row_of[j] == FREE {
                        break 'search j;
                    }
                }
                if label[j] < best_label {
                    best_label = label[j];
                    best = j;
                }
            }
            if best == FREE {
                return None;
            }
            done[best] = true;
            if row_of[best] == FREE {
                break best;
            }
            row = row_of[best];
            reach = best_label;
        };
        t = t.max(label[end]);
        augment(end, &pred, &mut col_of, &mut row_of);
    }
    Some(t)
}

/// Flips the augmenting path that ends at column `end` (its columns'
/// predecessor rows in `pred`, back to a free row): each row on it takes
/// the column the path reached it by.
fn augment(end: usize, pred: &[usize], col_of: &mut [usize], row_of: &mut [usize]) {
    let mut j = end;
    while j != FREE {
        let i = pred[j];
        let prev = col_of[i];
        col_of[i] = j;
        row_of[j] = i;
        j = prev;
    }
}

/// Step 2: min-sum perfect matching using only entries `≤ limit`, by
/// shortest augmenting paths on reduced costs `r_ij = c_ij − u_i − v_j ≥ 0`.
///
/// Duals start from column then row reduction and the matching from the
/// tight entries, so only the remaining rows are augmented. For a free root
/// a Dijkstra over columns gives distances `dist_j`; with `d` the distance
/// of the free column reached, every finished column gets
/// `v_j −= d − dist_j`, the row it is matched to `u_i += d − dist_j` and the
/// root `u += d`: this keeps `r ≥ 0` everywhere and makes the path tight.
/// `None` when no perfect matching exists on those entries.
fn min_sum(c: &[f64], n: usize, limit: f64) -> Option<Vec<usize>> {
    let masked: Vec<f64> = c
        .iter()
        .map(|&x| if x <= limit { x } else { f64::INFINITY })
        .collect();
    let mut v: Vec<f64> = (0..n)
        .map(|j| {
            (0..n)
                .map(|i| masked[i * n + j])
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    if v.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let mut u = vec![0.0; n];
    let mut row_of = vec![FREE; n];
    let mut col_of = vec![FREE; n];
    for i in 0..n {
        let row = &masked[i * n..(i + 1) * n];
        u[i] = (0..n).map(|j| row[j] - v[j]).fold(f64::INFINITY, f64::min);
        if !u[i].is_finite() {
            return None;
        }
        if let Some(j) = (0..n).find(|&j| row_of[j] == FREE && row[j] - v[j] - u[i] == 0.0) {
            row_of[j] = i;
            col_of[i] = j;
        }
    }
    let mut dist = vec![f64::INFINITY; n];
    let mut pred = vec![FREE; n];
    let mut todo: Vec<usize> = Vec::with_capacity(n);
    let mut finished: Vec<usize> = Vec::with_capacity(n);
    for root in 0..n {
        if col_of[root] != FREE {
            continue;
        }
        dist.iter_mut().for_each(|d| *d = f64::INFINITY);
        todo.clear();
        todo.extend(0..n);
        finished.clear();
        let (mut row, mut reach) = (root, 0.0);
        let sink = 'search: loop {
            let r = &masked[row * n..(row + 1) * n];
            let ur = u[row];
            let mut best = FREE; // position in `todo`
            let mut best_d = f64::INFINITY;
            for (k, &j) in todo.iter().enumerate() {
                let nd = reach + (r[j] - v[j] - ur);
                if nd < dist[j] {
                    dist[j] = nd;
                    pred[j] = row;
                    if nd <= reach && row_of[j] == FREE {
                        break 'search j;
                    }
                }
                if dist[j] < best_d || (best != FREE && dist[j] == best_d && j < todo[best]) {
                    best_d = dist[j];
                    best = k;
                }
            }
            if best == FREE || !best_d.is_finite() {
                return None;
            }
            let j = todo.swap_remove(best);
            if row_of[j] == FREE {
                break j;
            }
            finished.push(j);
            row = row_of[j];
            reach = best_d;
        };
        let d = dist[sink];
        u[root] += d;
        for &j in &finished {
            let shift = d - dist[j];
            v[j] -= shift;
            u[row_of[j]] += shift;
        }
        augment(sink, &pred, &mut col_of, &mut row_of);
    }
    Some(col_of)
}

/// The smallest distance between two UAVs that start together and fly
/// straight at the same speed, from `p₁` to `q₁` and from `p₂` to `q₂`,
/// each stopping at its target: with `uᵢ` the unit direction and `Lᵢ` the
/// length of path `i`, `xᵢ(σ) = pᵢ + uᵢ min(σ, Lᵢ)` and the result is
/// `min_{σ ≥ 0} ‖x₁(σ) − x₂(σ)‖`. The relative position is linear on
/// `[0, min Lᵢ]` and on `[min Lᵢ, max Lᵢ]`, so this is the smaller of two
/// point–segment distances. (Same speed: the lockstep planner sends both
/// at v_pref; a UAV with the shorter path waits at its target.)
pub fn closest_approach(
    p1: &Vector3<f64>,
    q1: &Vector3<f64>,
    p2: &Vector3<f64>,
    q2: &Vector3<f64>,
) -> f64 {
    let (l1, l2) = ((q1 - p1).norm(), (q2 - p2).norm());
    let unit = |d: Vector3<f64>, l: f64| if l > 0.0 { d / l } else { Vector3::zeros() };
    let (u1, u2) = (unit(q1 - p1, l1), unit(q2 - p2, l2));
    let x = |s: f64| (p1 + u1 * s.min(l1)) - (p2 + u2 * s.min(l2));
    // Distance from the origin to the segment [x(a), x(b)] (x is linear there).
    let piece = |a: f64, b: f64| point_segment_distance(&Vector3::zeros(), &x(a), &x(b));
    let (short, long) = (l1.min(l2), l1.max(l2));
    piece(0.0, short).min(piece(short, long))
}

/// Improves an assignment `target_of` (UAV `i` → target `target_of[i]`)
/// so that no two UAVs pass closer than `min_separation` on the way, as far
/// as swapping pairs can do it while every path stays within `bound` (the
/// caller passes the LBAP's bottleneck plus the slack it allows: with a
/// slack, a swap may lengthen the longest path up to `bound`; with none,
/// the longest path never grows).
///
/// The LBAP (§3.7) minimizes the longest path, then the total; neither
/// says anything about paths that cross, and straight flights to crossed
/// targets at the same time bring two bodies together (observed after a
/// split: 0.45 m between centres for 0.4 m of bodies). Repeatedly, the pair
/// with the smallest [`closest_approach`] below `min_separation` swaps its
/// targets when both paths stay within `bound` and every pair involving
/// either UAV then keeps farther apart than that smallest approach (so the
/// assignment's smallest approach never decreases); it stops when no pair
/// below `min_separation` is left untried (at most `n²` attempts).
/// Deterministic: ties go to the lowest indices.
pub fn separate_paths(
    from: &[Vector3<f64>],
    to: &[Vector3<f64>],
    target_of: &mut [usize],
    bound: f64,
    min_separation: f64,
) {
    let n = target_of.len().min(from.len());
    if target_of.iter().any(|&j| j >= to.len()) {
        return;
    }
    let approach = |t: &[usize], i: usize, k: usize| {
        closest_approach(&from[i], &to[t[i]], &from[k], &to[t[k]])
    };
    let tol = bound * 1e-9;
    let mut tried = std::collections::BTreeSet::new();
    for _ in 0..n * n {
        let mut worst: Option<(f64, usize, usize)> = None;
        for i in 0..n {
            for k in i + 1..n {
                let d = approach(target_of, i, k);
                if d < min_separation
                    && !tried.contains(&(i, k, target_of[i], target_of[k]))
                    && worst.is_none_or(|(w, _, _)| d < w)
                {
                    worst = Some((d, i, k));
                }
            }
        }
        let Some((d, i, k)) = worst else { return };
        tried.insert((i, k, target_of[i], target_of[k]));
        let (a, b) = (target_of[i], target_of[k]);
        let fits =
            (from[i] - to[b]).norm() <= bound + tol && (from[k] - to[a]).norm() <= bound + tol;
        if !fits {
            continue;
        }
        // Accept when every pair involving i or k ends farther apart than
        // `d`, the smallest approach so far (the others are unchanged): the
        // smallest approach of the assignment then strictly grows.
        let mut swapped = target_of.to_vec();
        swapped.swap(i, k);
        let after = (0..n)
            .flat_map(|m| [(i, m), (k, m)])
            .filter(|&(x, m)| x != m)
            .map(|(x, m)| approach(&swapped, x, m))
            .fold(f64::INFINITY, f64::min);
        if after > d {
            target_of.swap(i, k);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Tables 3.8 and 3.9: UAVs sit on T₃, T₁, T₄, T₂; new targets T'₁ … T'₄.
    fn table_3_8_data() -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let p = |x, y| Vector3::new(x, y, 0.0);
        let t = [p(10.0, 1.0), p(5.0, 1.0), p(5.0, 6.0), p(10.0, 6.0)];
        let uavs = vec![t[2], t[0], t[3], t[1]];
        let next = vec![p(9.0, 7.0), p(6.0, 7.0), p(6.0, 10.0), p(9.0, 10.0)];
        (uavs, next)
    }

    #[test]
    fn table_3_8_assignment() {
        let (uavs, targets) = table_3_8_data();
        let c = distance_matrix(&uavs, &targets);
        let printed = [
            [4.12, 1.41, 4.12, 5.66],
            [6.08, 7.21, 9.85, 9.06],
            [1.41, 4.12, 5.66, 4.12],
            [7.21, 6.08, 9.06, 9.85],
        ];
        for i in 0..4 {
            for j in 0..4 {
                assert!(
                    (c[i][j] - printed[i][j]).abs() < 0.01,
                    "({i}, {j}) = {}",
                    c[i][j]
                );
            }
        }
        let a = bottleneck_assignment(&c).unwrap();
        assert!((a.bottleneck - 6.08).abs() < 0.005);
        assert!((a.bottleneck - 37f64.sqrt()).abs() < 1e-12);
        // Table 3.10: UAV1 → T'3, UAV2 → T'1, UAV3 → T'4, UAV4 → T'2.
        assert_eq!(a.target_of, vec![2, 0, 3, 1]);
        assert!((a.total - (2.0 * 17f64.sqrt() + 2.0 * 37f64.sqrt())).abs() < 1e-12);
    }

    /// Brute force: the optimal bottleneck and the minimal total among the
    /// bottleneck-optimal permutations (`None` if every one hits `∞`).
    fn brute_force(c: &[Vec<f64>]) -> Option<(f64, f64)> {
        fn rec(
            c: &[Vec<f64>],
            i: usize,
            used: &mut [bool],
            mx: f64,
            sum: f64,
            best: &mut Option<(f64, f64)>,
        ) {
            let n = c.len();
            if i == n {
                let better = match *best {
                    None => true,
                    Some((b, s)) => mx < b || (mx == b && sum < s),
                };
                if better && mx.is_finite() {
                    *best = Some((mx, sum));
                }
                return;
            }
            for j in 0..n {
                if !used[j] {
                    used[j] = true;
                    rec(c, i + 1, used, mx.max(c[i][j]), sum + c[i][j], best);
                    used[j] = false;
                }
            }
        }
        let mut best = None;
        rec(
            c,
            0,
            &mut vec![false; c.len()],
            f64::NEG_INFINITY,
            0.0,
            &mut best,
        );
        best
    }

    fn check(c: &[Vec<f64>], case: &str) {
        let n = c.len();
        match (bottleneck_assignment(c), brute_force(c)) {
            (Ok(a), Some((b, s))) => {
                let mut seen = vec![false; n];
                for &j in &a.target_of {
                    assert!(!seen[j], "{case}: not a permutation");
                    seen[j] = true;
                }
                let mx = (0..n)
                    .map(|i| c[i][a.target_of[i]])
                    .fold(f64::NEG_INFINITY, f64::max);
                let sum: f64 = (0..n).map(|i| c[i][a.target_of[i]]).sum();
                assert_eq!(mx, b, "{case}: bottleneck");
                assert_eq!(a.bottleneck, b, "{case}");
                assert!(
                    (sum - s).abs() <= 1e-9 * s.abs().max(1.0),
                    "{case}: total {sum} vs {s}"
                );
                assert!((a.total - sum).abs() <= 1e-9 * s.abs().max(1.0), "{case}");
            }
            (Err(AssignError::Infeasible), None) => {}
            (got, want) => panic!("{case}: {got:?} vs brute force {want:?}"),
        }
    }

    #[test]
    fn brute_force_agrees() {
        let mut rng = ChaCha8Rng::seed_from_u64(38);
        for case in 0..600 {
            let n = 1 + case % 7;
            let kind = case % 4;
            let c: Vec<Vec<f64>> = (0..n)
                .map(|_| {
                    (0..n)
                        .map(|_| match kind {
                            // Many ties: small integers.
                            0 => rng.random_range(0..4) as f64,
                            1 => rng.random_range(0..10) as f64,
                            // Continuous, with some forbidden pairs.
                            2 => {
                                if rng.random_bool(0.15) {
                                    f64::INFINITY
                                } else {
                                    rng.random_range(-5.0..5.0)
                                }
                            }
                            _ => rng.random_range(0.0..20.0),
                        })
                        .collect()
                })
                .collect();
            check(&c, &format!("case {case} n {n} kind {kind}"));
        }
        // Distances between random points, as in flight.
        for case in 0..100 {
            let n = 2 + case % 6;
            let mut pt =
                || Vector3::new(rng.random_range(0.0..5.0), rng.random_range(0.0..5.0), 1.5);
            let a: Vec<_> = (0..n).map(|_| pt()).collect();
            let b: Vec<_> = (0..n).map(|_| pt()).collect();
            check(&distance_matrix(&a, &b), &format!("points {case}"));
        }
    }

    #[test]
    fn all_equal_costs_are_deterministic() {
        let c = vec![vec![1.0; 5]; 5];
        let a = bottleneck_assignment(&c).unwrap();
        assert_eq!(a.bottleneck, 1.0);
        assert_eq!(a.total, 5.0);
        assert_eq!(bottleneck_assignment(&c).unwrap(), a);
    }

    #[test]
    fn bottleneck_beats_min_sum() {
        // Min-sum takes (0,0)+(1,1) = 0 + 10 = 10; LBAP takes 6 + 6 = 12.
        let c = vec![vec![0.0, 6.0], vec![6.0, 10.0]];
        let a = bottleneck_assignment(&c).unwrap();
        assert_eq!(a.target_of, vec![1, 0]);
        assert_eq!((a.bottleneck, a.total), (6.0, 12.0));
    }

    #[test]
    fn bad_input_is_an_error() {
        assert_eq!(
            bottleneck_assignment(&[]).unwrap(),
            Assignment {
                target_of: vec![],
                bottleneck: 0.0,
                total: 0.0
            }
        );
        assert_eq!(
            bottleneck_assignment(&[vec![]]),
            Err(AssignError::NotSquare {
                row: 0,
                len: 0,
                n: 1
            })
        );
        assert_eq!(
            bottleneck_assignment(&[vec![1.0, 2.0], vec![3.0]]),
            Err(AssignError::NotSquare {
                row: 1,
                len: 1,
                n: 2
            })
        );
        assert_eq!(
            bottleneck_assignment(&[vec![1.0, f64::NAN], vec![3.0, 4.0]]),
            Err(AssignError::InvalidCost { row: 0, col: 1 })
        );
        assert_eq!(
            bottleneck_assignment(&[vec![f64::NEG_INFINITY]]),
            Err(AssignError::InvalidCost { row: 0, col: 0 })
        );
        let inf = f64::INFINITY;
        assert_eq!(
            bottleneck_assignment(&[vec![1.0, 2.0], vec![inf, inf]]),
            Err(AssignError::Infeasible)
        );
        // Only the diagonal is allowed.
        let a = bottleneck_assignment(&[vec![5.0, inf], vec![inf, 1.0]]).unwrap();
        assert_eq!(a.target_of, vec![0, 1]);
    }

    #[test]
    fn larger_instances_satisfy_the_bottleneck_certificate() {
        // For n = 60, b* is a lower bound: no perfect matching exists on the
        // entries < b* (checked by an independent Kuhn matching).
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..5 {
            let n = 60;
            let c: Vec<Vec<f64>> = (0..n)
                .map(|_| (0..n).map(|_| rng.random_range(0..200) as f64).collect())
                .collect();
            let a = bottleneck_assignment(&c).unwrap();
            let mx = (0..n).map(|i| c[i][a.target_of[i]]).fold(0.0, f64::max);
            assert_eq!(mx, a.bottleneck);
            assert!(kuhn_size(&c, |x| x < a.bottleneck) < n);
            assert_eq!(kuhn_size(&c, |x| x <= a.bottleneck), n);
        }
    }

    fn kuhn_size(c: &[Vec<f64>], ok: impl Fn(f64) -> bool + Copy) -> usize {
        fn try_row(
            c: &[Vec<f64>],
            i: usize,
            seen: &mut [bool],
            m: &mut [Option<usize>],
            ok: impl Fn(f64) -> bool + Copy,
        ) -> bool {
            for j in 0..c.len() {
                if ok(c[i][j]) && !seen[j] {
                    seen[j] = true;
                    if m[j].is_none_or(|r| try_row(c, r, seen, m, ok)) {
                        m[j] = Some(i);
                        return true;
                    }
                }
            }
            false
        }
        let n = c.len();
        let mut m = vec![None; n];
        (0..n)
            .filter(|&i| try_row(c, i, &mut vec![false; n], &mut m, ok))
            .count()
    }

    #[test]
    fn closest_approach_matches_sampling() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut v = || {
            Vector3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                0.0,
            )
        };
        for _ in 0..500 {
            let (p1, q1, p2, q2) = (v(), v(), v(), v());
            let (l1, l2): (f64, f64) = ((q1 - p1).norm(), (q2 - p2).norm());
            let at =
                |p: Vector3<f64>, q: Vector3<f64>, l: f64, s: f64| p + (q - p) * (s.min(l) / l);
            let longest = l1.max(l2);
            let sampled = (0..=20_000)
                .map(|k| {
                    let s = longest * k as f64 / 20_000.0;
                    (at(p1, q1, l1, s) - at(p2, q2, l2, s)).norm()
                })
                .fold(f64::INFINITY, f64::min);
            let exact = closest_approach(&p1, &q1, &p2, &q2);
            assert!(exact <= sampled + 1e-12, "{exact} > {sampled}");
            assert!(sampled - exact < 1e-3, "{exact} vs {sampled}");
        }
    }

    #[test]
    fn crossed_targets_are_uncrossed() {
        // UAVs at (0,0) and (1,0), targets (1,1) and (0,1) assigned crossed:
        // they meet at (0.5, 0.5) halfway. Swapped, they fly 1 m apart.
        let from = [Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0)];
        let to = [Vector3::new(1.0, 1.0, 0.0), Vector3::new(0.0, 1.0, 0.0)];
        let mut t = vec![0, 1];
        assert!(closest_approach(&from[0], &to[0], &from[1], &to[1]) < 1e-12);
        separate_paths(&from, &to, &mut t, 2f64.sqrt(), 0.6);
        assert_eq!(t, vec![1, 0]);
        // The swap is refused when it would lengthen the longest path.
        let far = [Vector3::new(1.0, 1.0, 0.0), Vector3::new(-5.0, 1.0, 0.0)];
        let mut t = vec![0, 1];
        let bound = (from[1] - far[1]).norm();
        separate_paths(&from, &far, &mut t, bound * 0.5, 0.6);
        assert_eq!(t, vec![0, 1]);
    }

    /// Two UAVs 1 m apart; the LBAP's assignment (longest path 2.82 m)
    /// brings them within 0.45 m of each other, the swapped one keeps them
    /// 0.87 m apart but its longest path is 3.09 m. The swap is taken with
    /// a slack of 0.35 m over the bottleneck and refused with 0.25 m.
    #[test]
    fn the_slack_bounds_how_much_a_swap_may_lengthen_the_longest_path() {
        let from = [Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0)];
        let to = [Vector3::new(1.7, 1.6, 0.0), Vector3::new(1.3, 2.8, 0.0)];
        let longest = |t: &[usize]| {
            (0..2)
                .map(|i| (from[i] - to[t[i]]).norm())
                .fold(0.0, f64::max)
        };
        let bottleneck = longest(&[0, 1]);
        assert!(longest(&[1, 0]) > bottleneck + 0.25);
        assert!(closest_approach(&from[0], &to[0], &from[1], &to[1]) < 0.6);
        let mut t = vec![0, 1];
        separate_paths(&from, &to, &mut t, bottleneck + 0.25, 0.6);
        assert_eq!(t, vec![0, 1]);
        let mut t = vec![0, 1];
        separate_paths(&from, &to, &mut t, bottleneck + 0.35, 0.6);
        assert_eq!(t, vec![1, 0]);
        assert!(closest_approach(&from[0], &to[1], &from[1], &to[0]) >= 0.6);
    }

    #[test]
    fn separation_never_gets_worse_nor_the_bottleneck() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut improved = 0;
        for _ in 0..300 {
            let n = rng.random_range(2..9);
            let from: Vec<Vector3<f64>> = (0..n)
                .map(|_| Vector3::new(rng.random_range(0.0..4.0), rng.random_range(0.0..4.0), 0.0))
                .collect();
            let to: Vec<Vector3<f64>> = (0..n)
                .map(|_| Vector3::new(rng.random_range(0.0..4.0), rng.random_range(0.0..4.0), 0.0))
                .collect();
            let a = bottleneck_assignment(&distance_matrix(&from, &to)).unwrap();
            let min_pair = |t: &[usize]| {
                let mut m = f64::INFINITY;
                for i in 0..n {
                    for k in i + 1..n {
                        m = m.min(closest_approach(&from[i], &to[t[i]], &from[k], &to[t[k]]));
                    }
                }
                m
            };
            let mut t = a.target_of.clone();
            separate_paths(&from, &to, &mut t, a.bottleneck, 0.6);
            let mut sorted = t.clone();
            sorted.sort();
            assert_eq!(sorted, (0..n).collect::<Vec<_>>(), "not a permutation");
            let longest = (0..n)
                .map(|i| (from[i] - to[t[i]]).norm())
                .fold(0.0, f64::max);
            assert!(longest <= a.bottleneck * (1.0 + 1e-9));
            assert!(min_pair(&t) >= min_pair(&a.target_of) - 1e-12);
            if min_pair(&t) > min_pair(&a.target_of) + 1e-9 {
                improved += 1;
            }
        }
        assert!(
            improved > 0,
            "no instance needed a swap: the test tests nothing"
        );
    }
}
