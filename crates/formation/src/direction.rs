//! Direction decision (§3.3): eq. (3-4), (3-5) and the local parts of
//! Alg. 3.1.
//!
//! Every robot turns its own point cloud into an angle–distance table
//! `d_θ` over a discrete set of headings Θ ([`ranges`]), prices every heading
//! with eq. (3-4) ([`obstacle_costs`], [`angle_costs`]), and after the
//! max-consensus of Alg. 3.1 (element-wise [`cost_max`]) the team sums the
//! rows (eq. 3-5, [`cost_sum`]) and takes `θ* = argmin c_sum` ([`best_heading`]).
//! The next waypoint is `centre + step_length · (cos θ*, sin θ*, 0)`
//! ([`waypoint`]).
//!
//! Angles are in radians, measured in the XY plane from +x towards +y. Eq.
//! (3-4) writes the deviation from the nominal angle as `|α − θ|`; with
//! headings over the whole circle (0 … 2π) this is taken **on the circle**,
//! i.e. as the wrapped distance in `[0, π]` ([`angular_distance`]), so that
//! 359° is 2° away from 1°.
//!
//! Eq. (3-4) splits into a part that depends on the robot's own scan (the
//! obstacle part, `∞`, `0` or `(R_det − d_θ)·w_d`) and a part that every
//! member can compute itself (`|α − θ|·w_a`). Only the obstacle part travels
//! on the bus; [`angle_costs`] adds the rest.

use std::f64::consts::{PI, TAU};

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Relative tolerance for "equal or nearly equal to the detection range"
/// (§3.3): `d ≥ R_det·(1 − 1e-9)` adds no distance cost.
const NEARLY_EQUAL: f64 = 1e-9;

/// Relative tolerance under which two summed costs count as a tie in
/// [`best_heading`].
const TIE: f64 = 1e-12;

/// Points closer than this horizontally (m) have no azimuth and are ignored.
const MIN_RANGE: f64 = 1e-6;

/// Parameters of the direction decision (eq. 3-4 and the scan slab).
/// `Default` is Table 4.1 (scenario 1) with the thesis's behaviour
/// (`inflate = 0`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DirectionParams {
    /// `w_a`: weight of the deviation from the nominal angle (1/rad).
    pub w_a: f64,
    /// `w_d`: weight of the distance factor (1/m).
    pub w_d: f64,
    /// `w_h`: weight of the turning term `|θ − θ_prev|` (1/rad) that every
    /// member adds to its row after consensus ([`turning_costs`]); `0` is
    /// the thesis (no memory of the previous heading).
    pub w_h: f64,
    /// `R_det`: detection radius (m); a heading with no point within it has
    /// `d_θ = R_det`.
    pub r_det: f64,
    /// `d_s`: step length of the planner (m); headings with `d_θ < d_s` cost `∞`.
    pub step_length: f64,
    /// Half height of the horizontal slab around the robot's altitude (m):
    /// only points with `|z − z_robot| ≤ slab_half_height` are obstacles for
    /// the heading decision.
    pub slab_half_height: f64,
    /// Body inflation (m). A point at horizontal range `r` counts for every
    /// heading bin within the angular half-width `asin(min(1, inflate / r))`
    /// of its azimuth, so that a body of radius `inflate` cannot be sent
    /// between two bins past a thin trunk. `0` is the thesis's behaviour
    /// (a point counts only for its own bin).
    pub inflate: f64,
}

impl Default for DirectionParams {
    fn default() -> Self {
        Self {
            w_a: 3.0,
            w_d: 4.0,
            w_h: 0.0,
            r_det: 4.0,
            step_length: 1.1,
            slab_half_height: 0.5,
            inflate: 0.0,
        }
    }
}

/// The uniform heading set of §3.3: `θ_j = 2πj / m`, `j = 0 … m−1` (rad).
/// The thesis uses `m = 360`. `m = 0` gives no headings.
pub fn uniform_headings(m: usize) -> Vec<f64> {
    (0..m).map(|j| TAU * j as f64 / m as f64).collect()
}

/// The signed wrapped angle `x` in `(−π, π]` (rad).
pub fn wrap_angle(x: f64) -> f64 {
    let d = x.rem_euclid(TAU);
    if d > PI { d - TAU } else { d }
}

/// The distance between two angles on the circle, in `[0, π]` (rad): the
/// `|α − θ|` of eq. (3-4).
pub fn angular_distance(a: f64, b: f64) -> f64 {
    wrap_angle(a - b).abs()
}

/// The angle–distance table `d_θ` of §3.3 from a world-frame point cloud.
///
/// For each heading `θ_j`, `d_θ` is the smallest horizontal range
/// `r = ‖(p − position)_xy‖` of the points in the slab
/// `|p_z − position_z| ≤ slab_half_height` whose azimuth falls in the bin of
/// `θ_j` (capped at `R_det`), and `R_det` when the bin holds no point.
///
/// Bins: for a uniform set (`θ_j = θ₀ + 2πj/m` within 1e-9 rad) the bins are
/// centred on the headings with width `2π/m`. For any other set a point goes
/// to its nearest heading on the circle; a gap wider than π between two
/// consecutive headings (a set that does not cover the circle, like the 45°…
/// 135° of Table 3.1) is not split: the end heading's bin extends outwards by
/// half of its inner gap, and the rest of the circle belongs to no heading.
/// With `inflate > 0` a point also counts for every bin within
/// `asin(min(1, inflate / r))` of its azimuth (see [`DirectionParams`]).
/// A point exactly on a bin boundary counts for both bins.
///
/// Non-finite points and points at horizontal range below 1e-6 m are
/// ignored. A non-finite `position` gives `0` for every heading (nothing is
/// known, so [`obstacle_costs`] blocks every heading).
pub fn ranges(
    points_world: &[Vector3<f64>],
    position: &Vector3<f64>,
    headings: &[f64],
    p: &DirectionParams,
) -> Vec<f64> {
    let m = headings.len();
    if !position.iter().all(|v| v.is_finite()) {
        return vec![0.0; m];
    }
    let mut d = vec![p.r_det; m];
    if m == 0 {
        return d;
    }
    let bins = Bins::new(headings);
    let inflate = if p.inflate.is_finite() {
        p.inflate.max(0.0)
    } else {
        0.0
    };
    for q in points_world {
        if !q.iter().all(|v| v.is_finite()) {
            continue;
        }
        let rel = q - position;
        let in_slab = rel.z.abs() <= p.slab_half_height;
        if !in_slab {
            continue;
        }
        let r = rel.x.hypot(rel.y);
        if r < MIN_RANGE {
            continue;
        }
        let az = rel.y.atan2(rel.x);
        let w = (inflate / r).min(1.0).asin();
        bins.for_each(az, w, |j| {
            if r < d[j] {
                d[j] = r;
            }
        });
    }
    d
}

/// Heading bins of [`ranges`].
enum Bins<'a> {
    /// `θ_j = θ₀ + jΔ`, bins `[θ_j − Δ/2, θ_j + Δ/2]`.
    Uniform { h0: f64, delta: f64, m: usize },
    /// General set: bin `j` is `[θ_j − lo_j, θ_j + hi_j]`.
    General {
        headings: &'a [f64],
        lo: Vec<f64>,
        hi: Vec<f64>,
    },
}

impl<'a> Bins<'a> {
    fn new(headings: &'a [f64]) -> Self {
        let m = headings.len();
        let delta = TAU / m as f64;
        let h0 = headings[0];
        let uniform = headings
            .iter()
            .enumerate()
            .all(|(j, h)| h.is_finite() && angular_distance(*h, h0 + j as f64 * delta) <= 1e-9);
        if uniform {
            return Bins::Uniform { h0, delta, m };
        }
        // Sort by the angle in [0, 2π); non-finite headings get no bin.
        let mut order: Vec<usize> = (0..m).filter(|&j| headings[j].is_finite()).collect();
        let norm = |j: usize| headings[j].rem_euclid(TAU);
        order.sort_by(|&a, &b| norm(a).total_cmp(&norm(b)).then(a.cmp(&b)));
        let mut lo = vec![-1.0; m];
        let mut hi = vec![-1.0; m];
        let k = order.len();
        for (q, &j) in order.iter().enumerate() {
            let next = order[(q + 1) % k];
            let prev = order[(q + k - 1) % k];
            let mut up = (norm(next) - norm(j)).rem_euclid(TAU);
            let mut down = (norm(j) - norm(prev)).rem_euclid(TAU);
            if k == 1 {
                up = TAU;
                down = TAU;
            }
            if up > PI && down <= PI {
                up = down;
            }
            if down > PI && up <= PI {
                down = up;
            }
            lo[j] = down / 2.0;
            hi[j] = up / 2.0;
        }
        Bins::General { headings, lo, hi }
    }

    /// Calls `f(j)` for every bin within half-width `w` of azimuth `az`.
    fn for_each(&self, az: f64, w: f64, mut f: impl FnMut(usize)) {
        match self {
            Bins::Uniform { h0, delta, m } => {
                let u = wrap_angle(az - h0) / delta;
                let reach = w / delta + 0.5;
                let k_min = (u - reach).ceil() as i64;
                let k_max = (u + reach).floor() as i64;
                let count = (k_max - k_min + 1).clamp(0, *m as i64);
                for k in k_min..k_min + count {
                    f(k.rem_euclid(*m as i64) as usize);
                }
            }
            Bins::General { headings, lo, hi } => {
                for (j, h) in headings.iter().enumerate() {
                    if lo[j] < 0.0 {
                        continue;
                    }
                    let s = wrap_angle(az - h);
                    if s >= -(lo[j] + w) && s <= hi[j] + w {
                        f(j);
                    }
                }
            }
        }
    }
}

/// The obstacle part of eq. (3-4) for each heading, the compact row that
/// travels on the bus:
///
/// ```text
/// ∞                     if d_θ < d_s            (NaN d_θ counts as blocked)
/// 0                     if d_θ ≥ R_det          (relative tolerance 1e-9)
/// (R_det − d_θ)·w_d     otherwise
/// ```
pub fn obstacle_costs(ranges: &[f64], p: &DirectionParams) -> Vec<f64> {
    ranges
        .iter()
        .map(|&d| {
            if d.is_nan() || d < p.step_length {
                f64::INFINITY
            } else if d >= p.r_det * (1.0 - NEARLY_EQUAL) {
                0.0
            } else {
                (p.r_det - d) * p.w_d
            }
        })
        .collect()
}

/// The full eq. (3-4): `c_i(θ) = |α − θ|·w_a + obstacle part`, with
/// `|α − θ|` the wrapped distance on the circle in `[0, π]`. The result has
/// the length of the shorter of `obstacle` and `headings`; `∞` stays `∞`.
pub fn angle_costs(obstacle: &[f64], headings: &[f64], alpha: f64, w_a: f64) -> Vec<f64> {
    obstacle
        .iter()
        .zip(headings)
        .map(|(&o, &h)| angular_distance(alpha, h) * w_a + o)
        .collect()
}

/// Heading continuity (a departure from the thesis, docs/design-notes.md):
/// `row_j + w_h · δ(θ_j)`, where `δ` is the distance on the circle from
/// `θ_j` to the arc that runs from the group's previous agreed heading
/// `θ_prev` to the goal angle `α` (the shorter way): turning back towards
/// the goal costs nothing, turning further away, or across the goal to the
/// other side, costs `w_h` per radian. `θ_prev` is agreed, so every member
/// adds the same term to every agreed row and the sum (eq. 3-5) is the same
/// on all of them. With no previous heading, or `w_h = 0` (the thesis), the
/// row is unchanged; `∞` stays `∞`.
pub fn turning_costs(
    row: &[f64],
    headings: &[f64],
    prev: Option<f64>,
    alpha: f64,
    w_h: f64,
) -> Vec<f64> {
    match prev {
        Some(q) if w_h != 0.0 && w_h.is_finite() && q.is_finite() && alpha.is_finite() => {
            let span = wrap_angle(alpha - q);
            row.iter()
                .zip(headings)
                .map(|(&c, &h)| {
                    let t = wrap_angle(h - q);
                    let on_arc = t * span >= 0.0 && t.abs() <= span.abs();
                    let d = if on_arc {
                        0.0
                    } else {
                        angular_distance(h, q).min(angular_distance(h, alpha))
                    };
                    c + w_h * d
                })
                .collect()
        }
        _ => row.to_vec(),
    }
}

/// Alg. 3.1, step 7: the element-wise maximum of two cost rows (the
/// max-consensus merge). `∞` survives; a NaN entry counts as `∞` (unknown
/// is blocked). The result has the length of the longer row; a missing
/// entry is taken from the other row.
pub fn cost_max(a: &[f64], b: &[f64]) -> Vec<f64> {
    let fix = |x: f64| if x.is_nan() { f64::INFINITY } else { x };
    (0..a.len().max(b.len()))
        .map(|j| match (a.get(j), b.get(j)) {
            (Some(&x), Some(&y)) => fix(x).max(fix(y)),
            (Some(&x), None) | (None, Some(&x)) => fix(x),
            (None, None) => f64::INFINITY,
        })
        .collect()
}

/// Eq. (3-5): `c_sum(θ_j) = c_1(θ_j) + … + c_n(θ_j)`. `∞` survives. The
/// result has the length of the shortest row (no rows: empty).
pub fn cost_sum(rows: &[Vec<f64>]) -> Vec<f64> {
    let m = rows.iter().map(Vec::len).min().unwrap_or(0);
    (0..m).map(|j| rows.iter().map(|r| r[j]).sum()).collect()
}

/// The fallback of eq. (3-5) when [`cost_sum`] is `∞` at every heading
/// (a departure from the thesis, which holds; docs/design-notes.md): the
/// sum of the finite entries at the headings that the fewest rows block,
/// `∞` elsewhere, and `∞` everywhere when every row blocks every heading.
///
/// Why: a member blocks a heading when it sees an obstacle within one step
/// along it. A group that has two fallen UAVs among its members, or a
/// trunk between them, can have every heading blocked by some member, and
/// the thesis's hold then repeats the same step for good (two of 33 double
/// kills in the forest deadlocked so). The heading only places the
/// waypoint; the targets still lie in the obstacle-free region (eq. 3-11)
/// and the separation filter still guards the bodies, so a heading that
/// some member finds blocked is safe to try. Every member sums the same
/// agreed rows, so the fallback is the same on all of them.
pub fn least_blocked_sum(rows: &[Vec<f64>]) -> Vec<f64> {
    let m = rows.iter().map(Vec::len).min().unwrap_or(0);
    let blocked = |j: usize| rows.iter().filter(|r| !r[j].is_finite()).count();
    let fewest = (0..m).map(blocked).min().unwrap_or(0);
    (0..m)
        .map(|j| {
            if fewest < rows.len() && blocked(j) == fewest {
                rows.iter().map(|r| r[j]).filter(|c| c.is_finite()).sum()
            } else {
                f64::INFINITY
            }
        })
        .collect()
}

/// Alg. 3.1, step 11 (and eq. 3-6 for one row): the index of
/// `θ* = argmin_θ costs(θ)` over the finite entries (`∞` and NaN are never
/// chosen). Costs within a relative 1e-12 of the minimum tie; ties go to the
/// heading closest to `alpha` on the circle, then to the smallest index.
/// `None` when no entry is finite (the caller holds). Only the first
/// `min(costs.len(), headings.len())` entries are considered.
pub fn best_heading(costs: &[f64], headings: &[f64], alpha: f64) -> Option<usize> {
    let m = costs.len().min(headings.len());
    let c_min = costs[..m]
        .iter()
        .copied()
        .filter(|c| c.is_finite())
        .min_by(f64::total_cmp)?;
    let limit = c_min + TIE * c_min.abs().max(1.0);
    let mut best: Option<(f64, usize)> = None;
    for j in 0..m {
        if costs[j].is_finite() && costs[j] <= limit {
            let dist = angular_distance(alpha, headings[j]);
            let dist = if dist.is_nan() { f64::INFINITY } else { dist };
            if best.is_none_or(|(bd, _)| dist < bd) {
                best = Some((dist, j));
            }
        }
    }
    best.map(|(_, j)| j)
}

/// The intermediate waypoint `centre + step_length · (cos θ, sin θ, 0)`
/// (§3.3); `z` is unchanged.
pub fn waypoint(center: &Vector3<f64>, heading: f64, step_length: f64) -> Vector3<f64> {
    center + Vector3::new(heading.cos(), heading.sin(), 0.0) * step_length
}

/// `α`: the heading from `center` to `goal` in the XY plane (rad, in
/// `(−π, π]`, Fig. 3.14); `0` when the two coincide horizontally.
pub fn angle_to_goal(center: &Vector3<f64>, goal: &Vector3<f64>) -> f64 {
    (goal.y - center.y).atan2(goal.x - center.x)
}

#[cfg(test)]
mod tests {
    use super::*;

    const INF: f64 = f64::INFINITY;

    fn deg(x: f64) -> f64 {
        x.to_radians()
    }

    #[test]
    fn the_fallback_sums_the_headings_the_fewest_rows_block() {
        let rows = vec![
            vec![INF, 1.0, INF, 2.0],
            vec![3.0, INF, INF, INF],
            vec![INF, 0.5, 4.0, INF],
        ];
        assert!(cost_sum(&rows).iter().all(|c| c.is_infinite()));
        // Blocked by 2, 1, 2, 2 rows: only heading 1, with 1.0 + 0.5.
        assert_eq!(least_blocked_sum(&rows), vec![INF, 1.5, INF, INF]);
        // Every row blocks every heading: nothing.
        let caged = vec![vec![INF; 3], vec![INF; 3]];
        assert_eq!(least_blocked_sum(&caged), vec![INF; 3]);
        // A free heading is the plain sum's.
        let free = vec![vec![1.0, INF], vec![2.0, 0.0]];
        assert_eq!(least_blocked_sum(&free), vec![3.0, INF]);
    }

    /// Table 3.1 / Fig. 3.15: Θ = 45° … 135° in 9° steps (the printed third
    /// value 1.010 is 1.100 = 63°), α = 90°, R_det = 3, w_a = w_d = 1.
    fn table_3_1_data() -> (Vec<f64>, f64, [Vec<f64>; 3], Vector3<f64>) {
        let theta: Vec<f64> = (0..11).map(|k| deg(45.0 + 9.0 * k as f64)).collect();
        let d1 = vec![
            3.0, 1.57, 1.43, 1.34, 1.28, 1.27, 1.29, 1.34, 1.43, 1.57, 1.80,
        ];
        let d2 = vec![3.0; 11];
        let d3 = vec![3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 2.20, 1.70, 1.41];
        (theta, deg(90.0), [d1, d2, d3], Vector3::new(5.0, 2.0, 0.0))
    }

    /// Eq. (3-4) written out for the test, independently of the code.
    fn eq_3_4(theta: f64, alpha: f64, d: f64, d_s: f64, r_det: f64) -> f64 {
        if d < d_s {
            INF
        } else if d >= r_det {
            (alpha - theta).abs()
        } else {
            (alpha - theta).abs() + (r_det - d)
        }
    }

    fn params(step: f64) -> DirectionParams {
        DirectionParams {
            w_a: 1.0,
            w_d: 1.0,
            r_det: 3.0,
            step_length: step,
            ..DirectionParams::default()
        }
    }

    fn team_costs(step: f64) -> (Vec<Vec<f64>>, Vec<f64>) {
        let (theta, alpha, d, _) = table_3_1_data();
        let p = params(step);
        let rows: Vec<Vec<f64>> = d
            .iter()
            .map(|di| angle_costs(&obstacle_costs(di, &p), &theta, alpha, p.w_a))
            .collect();
        for (di, row) in d.iter().zip(&rows) {
            for j in 0..11 {
                let want = eq_3_4(theta[j], alpha, di[j], step, 3.0);
                if want.is_infinite() {
                    assert_eq!(row[j], INF, "heading {j}");
                } else {
                    assert!(
                        (row[j] - want).abs() < 1e-12,
                        "heading {j}: {} vs {want}",
                        row[j]
                    );
                }
            }
        }
        (rows, theta)
    }

    #[test]
    fn table_3_1_direction() {
        let (_, alpha, _, center) = table_3_1_data();
        // Step 1.5: c₂ = |α − θ|; c₁ blocked at 63° … 117°; c₃ blocked at 135°.
        let (rows, theta) = team_costs(1.5);
        assert!((rows[1][0] - deg(45.0)).abs() < 1e-12);
        assert!((rows[0][1] - (deg(36.0) + 1.43)).abs() < 1e-12);
        assert!((rows[2][8] - (deg(27.0) + 0.8)).abs() < 1e-12); // printed 1.36 is a typo
        let sum = cost_sum(&rows);
        assert!((sum[0] - 3.0 * deg(45.0)).abs() < 1e-12);
        assert!(sum[2..9].iter().all(|c| c.is_infinite()));
        assert_eq!(sum[10], INF);
        let j = best_heading(&sum, &theta, alpha).unwrap();
        assert_eq!(j, 0);
        let w = waypoint(&center, theta[j], 1.5);
        assert!(
            (w.x - 6.06).abs() < 0.005 && (w.y - 3.06).abs() < 0.005,
            "{w}"
        );
        assert_eq!(w.z, center.z);

        // Step 1.0: every heading is finite, 90° wins with c_sum = 3 − 1.27.
        let (rows, theta) = team_costs(1.0);
        let sum = cost_sum(&rows);
        assert!(sum.iter().all(|c| c.is_finite()));
        assert!((sum[5] - 1.73).abs() < 1e-12);
        assert_eq!(best_heading(&sum, &theta, alpha), Some(5));
    }

    #[test]
    fn uniform_headings_are_degrees() {
        let h = uniform_headings(360);
        assert_eq!(h.len(), 360);
        assert_eq!(h[0], 0.0);
        assert!((h[90] - PI / 2.0).abs() < 1e-12);
        assert!((h[359] - deg(359.0)).abs() < 1e-12);
        assert!(uniform_headings(0).is_empty());
    }

    #[test]
    fn angles_wrap_on_the_circle() {
        assert!((angular_distance(deg(1.0), deg(359.0)) - deg(2.0)).abs() < 1e-12);
        assert!((angular_distance(-PI / 2.0, deg(270.0))).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(deg(190.0)) - deg(-170.0)).abs() < 1e-12);
        // α = 1° and θ = 359°: the angle part is 2°·w_a, not 358°·w_a.
        let c = angle_costs(&[0.0], &[deg(359.0)], deg(1.0), 3.0);
        assert!((c[0] - 3.0 * deg(2.0)).abs() < 1e-12);
    }

    /// A vertical trunk (a column of points) at range 2.5, azimuth 30°.
    fn trunk(center: &Vector3<f64>, az_deg: f64, r: f64) -> Vec<Vector3<f64>> {
        (0..21)
            .map(|k| {
                let z = -1.0 + 0.1 * k as f64;
                center + Vector3::new(r * deg(az_deg).cos(), r * deg(az_deg).sin(), z)
            })
            .collect()
    }

    #[test]
    fn ranges_from_a_trunk() {
        let pos = Vector3::new(10.0, 5.0, 1.5);
        let h = uniform_headings(360);
        let p = DirectionParams::default();
        let d = ranges(&trunk(&pos, 30.2, 2.5), &pos, &h, &p);
        assert!((d[30] - 2.5).abs() < 1e-12, "{}", d[30]);
        for (j, dj) in d.iter().enumerate() {
            if j != 30 {
                assert_eq!(*dj, 4.0, "bin {j}");
            }
        }
        // Bin 0 is centred on 0°: −0.4° and 359.6° fall in it.
        let d = ranges(&trunk(&pos, -0.4, 2.0), &pos, &h, &p);
        assert!((d[0] - 2.0).abs() < 1e-12);
        assert_eq!(d[359], 4.0);
        // Costs: 2.5 → (4 − 2.5)·4 = 6; elsewhere 0.
        let d = ranges(&trunk(&pos, 30.2, 2.5), &pos, &h, &p);
        let o = obstacle_costs(&d, &p);
        assert!((o[30] - 6.0).abs() < 1e-12);
        assert_eq!(o[31], 0.0);
    }

    #[test]
    fn ranges_ignore_points_outside_the_slab_and_garbage() {
        let pos = Vector3::new(0.0, 0.0, 2.0);
        let h = uniform_headings(36);
        let p = DirectionParams::default();
        let pts = vec![
            Vector3::new(1.0, 0.0, 2.6),           // above the slab
            Vector3::new(0.0, 1.0, 1.4),           // below
            Vector3::new(f64::NAN, 1.0, 2.0),      // garbage
            Vector3::new(f64::INFINITY, 0.0, 2.0), // garbage
            Vector3::new(0.0, 0.0, 2.1),           // on the robot
            Vector3::new(-3.0, 0.0, 2.5),          // inside the slab, 180°
            Vector3::new(0.0, -10.0, 2.0),         // beyond R_det, 270°
        ];
        let d = ranges(&pts, &pos, &h, &p);
        assert!((d[18] - 3.0).abs() < 1e-12);
        assert_eq!(d[27], 4.0);
        assert_eq!(d.iter().filter(|x| **x < 4.0).count(), 1);
        assert_eq!(ranges(&[], &pos, &h, &p), vec![4.0; 36]);
        let nan = Vector3::new(f64::NAN, 0.0, 0.0);
        assert_eq!(ranges(&pts, &nan, &h, &p), vec![0.0; 36]);
        assert!(ranges(&pts, &pos, &[], &p).is_empty());
    }

    #[test]
    fn inflation_covers_neighbouring_bins() {
        let pos = Vector3::zeros();
        let h = uniform_headings(360);
        let p = DirectionParams {
            inflate: 0.3,
            ..DirectionParams::default()
        };
        // r = 2: half-width asin(0.15) = 8.63°; bins of ±0.5°: centres 81 … 99
        // are within 8.63° + 0.5° of 90°.
        let d = ranges(&[Vector3::new(0.0, 2.0, 0.0)], &pos, &h, &p);
        let hit: Vec<usize> = (0..360).filter(|&j| d[j] < 4.0).collect();
        let half = (0.15f64).asin().to_degrees() + 0.5;
        let want: Vec<usize> = (0..360)
            .filter(|&j| (j as f64 - 90.0).abs() <= half)
            .collect();
        assert_eq!(hit, want);
        assert_eq!(hit.first(), Some(&81));
        assert_eq!(hit.last(), Some(&99));
        // A point inside the body covers a half circle (±90°).
        let d = ranges(&[Vector3::new(0.2, 0.0, 0.0)], &pos, &h, &p);
        assert_eq!(d.iter().filter(|x| **x < 4.0).count(), 181);
    }

    #[test]
    fn general_heading_sets_use_the_nearest_heading() {
        let (theta, _, _, _) = table_3_1_data();
        let pos = Vector3::zeros();
        let p = params(1.5);
        let at = |a: f64, r: f64| Vector3::new(r * deg(a).cos(), r * deg(a).sin(), 0.0);
        // 49° is nearest to 45° (bin 0), 50° to 54° (bin 1); 40° is within
        // half a gap outside 45°; 200° is nowhere near the set.
        let d = ranges(
            &[at(49.0, 2.0), at(50.0, 2.5), at(40.9, 1.0), at(200.0, 0.5)],
            &pos,
            &theta,
            &p,
        );
        assert!((d[0] - 1.0).abs() < 1e-12);
        assert!((d[1] - 2.5).abs() < 1e-12);
        assert!(d[2..].iter().all(|x| *x == 3.0));
        let d = ranges(&[at(39.0, 1.0)], &pos, &theta, &p);
        assert!(d.iter().all(|x| *x == 3.0));
    }

    #[test]
    fn nearly_equal_to_r_det_costs_nothing() {
        let p = DirectionParams::default();
        let o = obstacle_costs(&[4.0 * (1.0 - 1e-12), 3.999, 1.0999, 1.1, f64::NAN], &p);
        assert_eq!(o[0], 0.0);
        assert!((o[1] - 0.004).abs() < 1e-9);
        assert_eq!(o[2], INF);
        assert!((o[3] - 2.9 * 4.0).abs() < 1e-12);
        assert_eq!(o[4], INF);
    }

    #[test]
    fn all_blocked_holds() {
        let h = uniform_headings(8);
        assert_eq!(best_heading(&[INF; 8], &h, 0.0), None);
        let mut c = vec![f64::NAN; 8];
        assert_eq!(best_heading(&c, &h, 0.0), None);
        c[3] = 7.0;
        assert_eq!(best_heading(&c, &h, 0.0), Some(3));
        assert_eq!(best_heading(&[], &[], 0.0), None);
    }

    #[test]
    fn ties_go_to_alpha_then_smallest_index() {
        let h = uniform_headings(8); // 0°, 45°, …, 315°
        // Equal costs at 45° and 315°, α = 0: same distance → index 1.
        let c = [5.0, 1.0, 5.0, 5.0, 5.0, 5.0, 5.0, 1.0];
        assert_eq!(best_heading(&c, &h, 0.0), Some(1));
        // α = 350°: 315° is closer.
        assert_eq!(best_heading(&c, &h, deg(350.0)), Some(7));
        // Rounding-level differences are ties too.
        let c = [5.0, 1.0, 5.0, 5.0, 5.0, 5.0, 5.0, 1.0 + 1e-15];
        assert_eq!(best_heading(&c, &h, deg(350.0)), Some(7));
    }

    #[test]
    fn infinity_survives_max_and_sum() {
        let a = [0.0, INF, 2.0, f64::NAN];
        let b = [1.0, 3.0, INF, 0.0];
        assert_eq!(cost_max(&a, &b), vec![1.0, INF, INF, INF]);
        assert_eq!(cost_max(&[0.0; 4], &b), b.to_vec());
        let s = cost_sum(&[vec![1.0, INF, 2.0], vec![1.0, 1.0, 3.0]]);
        assert_eq!(s, vec![2.0, INF, 5.0]);
        assert!(cost_sum(&[]).is_empty());
        let c = angle_costs(&[INF, 0.0], &[0.0, 1.0], 0.5, 3.0);
        assert_eq!(c[0], INF);
        assert!((c[1] - 1.5).abs() < 1e-12);
    }

    #[test]
    fn the_turning_term_prices_the_turn_away_from_the_way_back() {
        let h = uniform_headings(8); // 0°, 45°, …, 315°
        let row = [0.0, 1.0, INF, 0.0, 0.0, 0.0, 0.0, 2.0];
        // Previous heading 350°, goal at 80°: the arc 350° → 80° (through
        // 0° and 45°) is free; 90° is 10° past the goal, 180° is 100°,
        // 315° is 35° before the previous heading, 270° is 80°.
        let c = turning_costs(&row, &h, Some(deg(350.0)), deg(80.0), 2.0);
        assert_eq!(c[0], 0.0);
        assert_eq!(c[1], 1.0);
        assert_eq!(c[2], INF);
        assert!((c[4] - 2.0 * deg(100.0)).abs() < 1e-12);
        assert!((c[6] - 2.0 * deg(80.0)).abs() < 1e-12);
        assert!((c[7] - (2.0 + 2.0 * deg(35.0))).abs() < 1e-12);
        let c = turning_costs(&[0.0; 8], &h, Some(deg(350.0)), deg(80.0), 2.0);
        assert!((c[2] - 2.0 * deg(10.0)).abs() < 1e-12);
        // The other way round (goal at 300°): 315° is on the arc, 0° not.
        let c = turning_costs(&[0.0; 8], &h, Some(deg(350.0)), deg(300.0), 1.0);
        assert_eq!(c[7], 0.0);
        assert!((c[0] - deg(10.0)).abs() < 1e-12);
        // The thesis: no previous heading, or w_h = 0.
        assert_eq!(turning_costs(&row, &h, None, 0.0, 2.0), row.to_vec());
        assert_eq!(turning_costs(&row, &h, Some(1.0), 0.0, 0.0), row.to_vec());
        assert_eq!(
            turning_costs(&row, &h, Some(f64::NAN), 0.0, 2.0),
            row.to_vec()
        );
    }

    #[test]
    fn goal_angle_and_waypoint() {
        let c = Vector3::new(5.0, 2.0, 1.0);
        assert!((angle_to_goal(&c, &Vector3::new(5.0, 8.0, 3.0)) - PI / 2.0).abs() < 1e-12);
        assert!((angle_to_goal(&c, &Vector3::new(4.0, 1.0, 1.0)) + 0.75 * PI).abs() < 1e-12);
        assert_eq!(angle_to_goal(&c, &c), 0.0);
        let w = waypoint(&c, PI, 2.0);
        assert!((w - Vector3::new(3.0, 2.0, 1.0)).norm() < 1e-12);
    }
}
