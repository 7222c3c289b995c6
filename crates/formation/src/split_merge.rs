//! Splitting and merging conditions (§3.4): eq. (3-6) … (3-10), Alg. 3.2
//! and Alg. 3.3.
//!
//! Everything here is in the XY plane (the caller projects 3-D positions).
//! Angles are in radians from +x towards +y and are compared **on the
//! circle**: "θ > α" in eq. (3-8)/(3-10) means that the signed wrapped
//! difference `θ − α ∈ (−π, π]` is positive, i.e. θ turns left
//! (counter-clockwise) of the goal direction.
//!
//! Merge distance. Eq. (3-10) asks `d_G < s_pref` for the distance between
//! the two group centres. Two triangles of side `s_pref` side by side have
//! their facing vertices at `d_G − s_pref`, so `d_G < s_pref` means
//! interpenetrating groups, which groups that see each other as obstacles
//! never reach. Here the threshold is [`merge_distance`]
//! `= s_pref + ρ₁ + ρ₂`, with `ρ_k` the circumradius of group `k`'s shape at
//! its size: the circles that enclose the two groups are less than `s_pref`
//! apart. At that distance every UAV of one group is at least `s_pref`
//! (`≥ s_lower`) from every UAV of the other (triangle inequality).
//!
//! Passing the obstacle. That threshold alone never merged the urban
//! groups: two triangles around a 4 m building fly 6.7 m apart, and their
//! headings to a goal 50 m away close that gap by 4 cm a step, so they flew
//! past the cross street split. The first condition of §3.4 ("teams should
//! not be separated too much") is therefore read as "within sensing range
//! and in sight of each other": the groups may merge when `d_G` is below
//! [`merge_range`] `= max(merge_distance, R_det)` *and* each group sees the
//! other through free space ([`sees_group`], from the obstacle rows the
//! group agreed on in Alg. 3.1). Beside the building the rays towards the
//! other group hit the building, so nobody merges there; past its end the
//! cross street is in sight and the groups merge, as in Fig. 4.15.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::direction::{DirectionParams, angular_distance, wrap_angle};
use crate::shape::{ShapeKind, offsets};

/// `|σ| ≤ ZERO` counts as `σ = 0` (robot on the centre–goal line), m².
const ZERO: f64 = 1e-9;

/// Eq. (3-7): `σ = X̄_cX̄_G × X̄_cX̄_i`, the 2-D cross product of the
/// centre → goal and centre → robot vectors (m²). `σ > 0`: the robot is on
/// the left of the centre → goal line; `σ < 0`: on the right.
pub fn sigma(center: &Vector2<f64>, goal: &Vector2<f64>, p: &Vector2<f64>) -> f64 {
    let g = goal - center;
    let r = p - center;
    g.x * r.y - g.y * r.x
}

/// Eq. (3-8): `split_i` is true when a robot on the left wants to turn left
/// (`σ > 0` and `θ* > α`), a robot on the right wants to turn right
/// (`σ < 0` and `θ* < α`), or the robot is on the line (`|σ| ≤ 1e-9`).
/// `θ* − α` is the signed wrapped difference in `(−π, π]`; NaN is false.
pub fn split_condition(sigma: f64, theta_star: f64, alpha: f64) -> bool {
    if sigma.abs() <= ZERO {
        return true;
    }
    let turn = wrap_angle(theta_star - alpha);
    (sigma > 0.0 && turn > 0.0) || (sigma < 0.0 && turn < 0.0)
}

/// The two groups of a split, by index into the positions given to
/// [`split_decision`], each increasing.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Split {
    /// Robots on the left of the centre → goal line (`σ > 0`).
    pub left: Vec<usize>,
    /// Robots on the right of the centre → goal line (`σ < 0`).
    pub right: Vec<usize>,
}

/// Alg. 3.2: whether the team splits, and into which groups.
///
/// `positions` are the members' XY positions; the formation centre `X̄_c`
/// is their mean and `α` the angle from it to `goal`. `best[i]` is robot
/// `i`'s own best heading `θ*_i` (eq. 3-6; `None` when all its headings are
/// `∞`). The team splits when eq. (3-8) holds for every robot. Robots with
/// `σ = 0` go, in index order, to the currently smaller side (ties → right),
/// so for a polygon the sides differ by at most one.
///
/// `None` (no split) when `n < 2`, `best.len() ≠ n`, some `best[i]` is
/// `None` or the condition fails for some robot, the goal coincides with the
/// centre (within 1e-9 m), an input is not finite, or a side would be empty.
///
/// Every robot is taken to have an obstacle in view; see
/// [`split_decision_in_view`] for robots that have none.
pub fn split_decision(
    positions: &[Vector2<f64>],
    goal: &Vector2<f64>,
    best: &[Option<f64>],
) -> Option<Split> {
    split_decision_in_view(positions, goal, best, &vec![true; positions.len()])
}

/// Alg. 3.2 for a team some of whose robots have their own way to the goal
/// free (`in_view[i]` false: no obstacle within `R_det` along `α`, so that
/// `θ*_i = α` says nothing of a side). Such a robot abstains: eq. (3-8) is
/// asked of the robots with an obstacle in view only, and an abstaining
/// robot goes to the side of its `σ` (to the smaller side on the line, as
/// above). At least one robot in view on each side must satisfy eq. (3-8),
/// so that a single robot's obstacle never splits a team whose other side
/// sees nothing.
///
/// A departure from the thesis (docs/design-notes.md, "Members whose way is
/// free abstain from a split"): its hexagon is small beside `R_det`, so
/// every member sees the trunk the team meets; a block of 24 is 5–7 m long
/// and its rear rungs see nothing of a tree its front rung is at, so the
/// thesis's unanimity would never split it. With every robot in view this
/// is exactly [`split_decision`].
pub fn split_decision_in_view(
    positions: &[Vector2<f64>],
    goal: &Vector2<f64>,
    best: &[Option<f64>],
    in_view: &[bool],
) -> Option<Split> {
    let n = positions.len();
    if n < 2 || best.len() != n || in_view.len() != n {
        return None;
    }
    let center = positions.iter().sum::<Vector2<f64>>() / n as f64;
    if !center.iter().chain(goal.iter()).all(|v| v.is_finite()) || (goal - center).norm() <= 1e-9 {
        return None;
    }
    let alpha = (goal.y - center.y).atan2(goal.x - center.x);
    let mut left = Vec::new();
    let mut right = Vec::new();
    let mut on_line = Vec::new();
    // Robots in view on each side (all of which satisfy eq. 3-8 here).
    let (mut left_in_view, mut right_in_view) = (false, false);
    for (i, ((p, b), &seen)) in positions.iter().zip(best).zip(in_view).enumerate() {
        let s = sigma(&center, goal, p);
        if !s.is_finite() {
            return None;
        }
        if seen && !split_condition(s, (*b)?, alpha) {
            return None;
        }
        if s.abs() <= ZERO {
            on_line.push(i);
        } else if s > 0.0 {
            left.push(i);
            left_in_view |= seen;
        } else {
            right.push(i);
            right_in_view |= seen;
        }
    }
    for i in on_line {
        if left.len() < right.len() {
            left.push(i);
            left_in_view |= in_view[i];
        } else {
            right.push(i);
            right_in_view |= in_view[i];
        }
    }
    if left.is_empty() || right.is_empty() {
        return None;
    }
    // (With every robot in view, both hold whenever both sides are filled.)
    if !(left_in_view && right_in_view) {
        return None;
    }
    left.sort_unstable();
    right.sort_unstable();
    Some(Split { left, right })
}

/// Eq. (3-10) for one group: true when the group is on the left
/// (`σ_G > 0`) and turns right (`θ*_G < α`), or on the right (`σ_G < 0`)
/// and turns left (`θ*_G > α`), and the centres are close:
/// `d_G < merge_distance`. A group on the line (`|σ_G| ≤ 1e-9`) does not
/// merge, as in the thesis. Angles compared on the circle; NaN is false.
pub fn merge_condition(
    sigma_g: f64,
    heading_g: f64,
    alpha: f64,
    d_g: f64,
    merge_distance: f64,
) -> bool {
    let turn = wrap_angle(heading_g - alpha);
    let towards = (sigma_g > ZERO && turn < 0.0) || (sigma_g < -ZERO && turn > 0.0);
    towards && d_g < merge_distance
}

/// The outline of a group for the merge distance: its shape, member count
/// and size (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupOutline {
    /// Shape the group flies.
    pub kind: ShapeKind,
    /// Number of members.
    pub members: usize,
    /// Formation size `s` (m, inter-robot distance).
    pub size: f64,
}

impl GroupOutline {
    /// `ρ`: the largest distance from the formation centre to a vertex at
    /// size `s` (m), `s · max_i ‖v_i‖` over the unit offsets of §3.2. For a
    /// polygon this is eq. (3-1)'s `r_c = s / (2 sin(π/n))`. NaN when the
    /// size is negative or not finite (so no merge is ever allowed).
    pub fn circumradius(&self) -> f64 {
        if !self.size.is_finite() || self.size < 0.0 {
            return f64::NAN;
        }
        let r = offsets(self.kind, self.members)
            .iter()
            .map(|v| v.norm())
            .fold(0.0, f64::max);
        r * self.size
    }
}

/// The merge threshold used for `d_G` in eq. (3-10) instead of the
/// thesis's `s_pref` (see the module docs): `s_pref + ρ₁ + ρ₂` (m). When
/// `d_G` is at this distance the enclosing circles of the groups are
/// `s_pref` apart, so no UAV of one group is closer than `s_pref` to a UAV of
/// the other.
pub fn merge_distance(s_pref: f64, first: &GroupOutline, second: &GroupOutline) -> f64 {
    s_pref + first.circumradius() + second.circumradius()
}

/// The largest `d_G` at which two groups may merge (m): the closest safe
/// distance [`merge_distance`], or the detection radius `R_det` when that
/// is larger — within it [`sees_group`] can tell that the space between
/// the groups is free (see the module docs).
pub fn merge_range(s_pref: f64, r_det: f64, first: &GroupOutline, second: &GroupOutline) -> f64 {
    let d = merge_distance(s_pref, first, second);
    if d.is_nan() { d } else { d.max(r_det) }
}

/// Whether a group sees the other group, and not an obstacle, towards it:
/// for every member `i` (XY position `x_i` and its agreed obstacle row
/// `c_i` of eq. 3-4 over `headings`), take the bin nearest to the bearing
/// of `other_center` from `x_i`, and the distance at which the other
/// group's nearest body is expected, `e_i = ‖other_center − x_i‖ − reach`
/// (`reach`: the other group's circumradius plus a body radius). The
/// member sees the other group when the row's range `d_θ` in that bin is
/// not shorter than `e_i`, with `d_θ` read back from eq. 3-4:
///
/// ```text
/// c = 0        nothing within R_det             → seen
/// c finite     d_θ = R_det − c / w_d             → seen iff d_θ ≥ e_i
/// c = ∞        d_θ < d_s (step length)           → seen iff e_i < d_s
/// ```
///
/// False for an empty group, a row shorter than `headings`, non-finite
/// input, or `w_d ≤ 0` with a finite non-zero cost (no range to read).
pub fn sees_group(
    members: &[(Vector2<f64>, &[f64])],
    headings: &[f64],
    other_center: &Vector2<f64>,
    reach: f64,
    p: &DirectionParams,
) -> bool {
    if members.is_empty() || headings.is_empty() || !other_center.iter().all(|v| v.is_finite()) {
        return false;
    }
    members.iter().all(|(x, row)| {
        if row.len() < headings.len() || !x.iter().all(|v| v.is_finite()) {
            return false;
        }
        let to = other_center - x;
        let expected = to.norm() - reach;
        if expected <= 0.0 {
            return true;
        }
        let bearing = to.y.atan2(to.x);
        let j = (0..headings.len())
            .min_by(|&a, &b| {
                angular_distance(headings[a], bearing)
                    .total_cmp(&angular_distance(headings[b], bearing))
            })
            .unwrap_or(0);
        let c = row[j];
        if c == 0.0 {
            true
        } else if c.is_infinite() {
            expected < p.step_length
        } else if c.is_finite() && p.w_d > 0.0 {
            p.r_det - c / p.w_d >= expected
        } else {
            false
        }
    })
}

/// One group as seen by the merge test: centre (XY, m), agreed heading
/// `θ*_G` (rad; `None` when the group holds) and whether it sees the other
/// The sides on which the members of a group that have an obstacle on
/// their way would pass it, each by its own best heading (eq. 3-6):
/// `left` when some member in view turns left of the goal direction `α`
/// from the group's centre (`θ*_i − α > 0` on the circle), `right` when
/// some turns right.
///
/// The merge test's counterpart of [`split_decision_in_view`] (a
/// departure, docs/design-notes.md): a group whose members still turn away
/// from the other group to pass an obstacle has not passed what split
/// them, and does not merge ([`merge_decision`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Passing {
    /// Some member in view passes on the left.
    pub left: bool,
    /// Some member in view passes on the right.
    pub right: bool,
}

/// [`Passing`] of a group: `positions` (XY, m) give its centre, `best` and
/// `in_view` are per member as for [`split_decision_in_view`]. Members out
/// of view, with no best heading or non-finite input count for no side.
pub fn passing(
    positions: &[Vector2<f64>],
    goal: &Vector2<f64>,
    best: &[Option<f64>],
    in_view: &[bool],
) -> Passing {
    let mut out = Passing::default();
    if positions.is_empty() {
        return out;
    }
    let center = positions.iter().sum::<Vector2<f64>>() / positions.len() as f64;
    let alpha = (goal.y - center.y).atan2(goal.x - center.x);
    if !alpha.is_finite() || (goal - center).norm() <= 1e-9 {
        return out;
    }
    for (b, &seen) in best.iter().zip(in_view) {
        let Some(b) = b.filter(|b| b.is_finite() && seen) else {
            continue;
        };
        let turn = wrap_angle(b - alpha);
        out.left |= turn > 0.0;
        out.right |= turn < 0.0;
    }
    out
}

/// group through free space ([`sees_group`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroupState {
    /// Centre of the group (XY, m).
    pub center: Vector2<f64>,
    /// Heading the group agreed on (Alg. 3.1), `None` when it holds.
    pub heading: Option<f64>,
    /// The group sees the other one, not an obstacle, towards it.
    pub sees_other: bool,
    /// The sides its members in view would pass an obstacle on.
    pub passing: Passing,
}

/// Alg. 3.3 for two groups: `d_G = ‖X_c1 − X_c2‖` (eq. 3-9), `σ_Gk` of each
/// group centre about the line from `overall_center` to `goal` (eq. 3-7),
/// and `merge = merge_G1 ∧ merge_G2` (eq. 3-10) with the threshold
/// `merge_distance` (m, see [`merge_range`]), each group also seeing the
/// other ([`GroupState::sees_other`]). False when a group holds, or when
/// the goal coincides with the overall centre (within 1e-9 m), or when a
/// group's members in view still pass an obstacle on its far side (the
/// left group passing left, the right one right: [`Passing`]).
pub fn merge_decision(
    groups: &[GroupState; 2],
    overall_center: &Vector2<f64>,
    goal: &Vector2<f64>,
    merge_distance: f64,
) -> bool {
    if (goal - overall_center).norm() <= 1e-9 {
        return false;
    }
    let alpha = (goal.y - overall_center.y).atan2(goal.x - overall_center.x);
    let d_g = (groups[0].center - groups[1].center).norm();
    groups.iter().all(|g| {
        let s = sigma(overall_center, goal, &g.center);
        let turning_away = (s > ZERO && g.passing.left) || (s < -ZERO && g.passing.right);
        g.sees_other
            && !turning_away
            && g.heading
                .is_some_and(|h| merge_condition(s, h, alpha, d_g, merge_distance))
    })
}

/// Merging at the goal (a departure from the thesis, docs/design-notes.md):
/// once a group's centre is within `arrived` (m, the mission's goal
/// tolerance) of the goal, eq. (3-10) cannot hold any more. That group sits
/// at the end of the overall-centre → goal line, so the overall centre, both
/// group centres and the goal are nearly collinear: `σ_G1 ≈ σ_G2 ≈ 0`, and
/// the signs of σ and of the turn are those of tracking noise. The group
/// that arrived first then holds the goal while the other waits beside it
/// (the forest with `w_h = 0.5`: the second triangle waited 5 steps beside
/// the first). At the goal there is nothing left to pass, so the groups
/// merge when `d_G < merge_distance` (m, see [`merge_range`]) and each sees
/// the other through free space, whatever their headings. False for
/// non-finite input.
pub fn merge_at_goal(
    groups: &[GroupState; 2],
    goal: &Vector2<f64>,
    arrived: f64,
    merge_distance: f64,
) -> bool {
    let at_goal = |g: &GroupState| (g.center - goal).norm() <= arrived;
    let d_g = (groups[0].center - groups[1].center).norm();
    groups.iter().any(at_goal) && groups.iter().all(|g| g.sees_other) && d_g < merge_distance
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::{Frame, vertices};
    use nalgebra::Vector3;

    fn v(x: f64, y: f64) -> Vector2<f64> {
        Vector2::new(x, y)
    }

    fn deg(x: f64) -> Option<f64> {
        Some(x.to_radians())
    }

    /// Tables 3.2 and 3.3: hexagon of s = 1.5 around the origin, goal (0, 7).
    fn table_3_2_data() -> (Vec<Vector2<f64>>, Vector2<f64>, Vec<Option<f64>>) {
        let p = vec![
            v(1.5, 0.0),
            v(0.75, -1.3),
            v(0.75, 1.3),
            v(-0.75, -1.3),
            v(-1.5, 0.0),
            v(-0.75, 1.3),
        ];
        let best = [70.0, 75.0, 65.0, 105.0, 110.0, 115.0].map(deg).to_vec();
        (p, v(0.0, 7.0), best)
    }

    #[test]
    fn table_3_2_sigma() {
        let (p, goal, _) = table_3_2_data();
        let s: Vec<f64> = p.iter().map(|q| sigma(&v(0.0, 0.0), &goal, q)).collect();
        let want = [-10.5, -5.25, -5.25, 5.25, 10.5, 5.25];
        for (a, b) in s.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{s:?}");
        }
    }

    #[test]
    fn table_3_2_split() {
        let (p, goal, best) = table_3_2_data();
        let split = split_decision(&p, &goal, &best).unwrap();
        // Right = UAVs 1-3 (0-based 0, 1, 2), left = UAVs 4-6.
        assert_eq!(split.right, vec![0, 1, 2]);
        assert_eq!(split.left, vec![3, 4, 5]);
    }

    #[test]
    fn table_3_4_odd_split() {
        let p = vec![
            v(1.28, 0.0),
            v(0.39, -1.21),
            v(-1.03, -0.75),
            v(-1.03, 0.75),
            v(0.39, 1.21),
        ];
        let best = [75.0, 70.0, 110.0, 105.0, 65.0].map(deg).to_vec();
        let goal = v(0.0, 7.0);
        let s: Vec<f64> = p.iter().map(|q| sigma(&v(0.0, 0.0), &goal, q)).collect();
        for (a, b) in s.iter().zip([-8.96, -2.73, 7.21, 7.21, -2.73]) {
            assert!((a - b).abs() < 1e-9, "{s:?}");
        }
        let split = split_decision(&p, &goal, &best).unwrap();
        // Thesis numbering {1, 2, 5} and {3, 4}.
        assert_eq!(split.right, vec![0, 1, 4]);
        assert_eq!(split.left, vec![2, 3]);
    }

    #[test]
    fn robot_on_the_line_goes_to_the_smaller_side() {
        // Pentagon of eq. (3-1) heading +y: vertex 2 is on the axis behind.
        let f = Frame::from_heading(std::f64::consts::FRAC_PI_2);
        let p: Vec<Vector2<f64>> = vertices(ShapeKind::Polygon, 5, &Vector3::zeros(), 1.5, 0.0, &f)
            .iter()
            .map(|x| x.xy())
            .collect();
        let goal = v(0.0, 10.0);
        let c = p.iter().sum::<Vector2<f64>>() / 5.0;
        assert!(sigma(&c, &goal, &p[2]).abs() <= 1e-9);
        // On the line θ* does not matter: 90° (straight on) still splits.
        let mut best: Vec<Option<f64>> = p
            .iter()
            .map(|q| if q.x > 1e-9 { deg(60.0) } else { deg(120.0) })
            .collect();
        best[2] = deg(90.0);
        let split = split_decision(&p, &goal, &best).unwrap();
        // Two each side; the tie goes right: sizes 3 and 2.
        assert_eq!(split.right.len(), 3);
        assert_eq!(split.left.len(), 2);
        assert!(split.right.contains(&2));
        for i in &split.left {
            assert!(p[*i].x < 0.0);
        }
        assert!(split_condition(0.0, 1.0, 2.0));
        assert!(split_condition(1e-10, -3.0, 2.0));
    }

    #[test]
    fn one_robot_disagrees_no_split() {
        let (p, goal, mut best) = table_3_2_data();
        best[4] = deg(85.0); // a left robot turning right
        assert_eq!(split_decision(&p, &goal, &best), None);
        best[4] = None; // a blocked robot
        assert_eq!(split_decision(&p, &goal, &best), None);
        best[4] = deg(90.0); // straight on is not "left"
        assert_eq!(split_decision(&p, &goal, &best), None);
        // Degenerate inputs.
        let (p, goal, best) = table_3_2_data();
        assert_eq!(split_decision(&p[..1], &goal, &best[..1]), None);
        assert_eq!(split_decision(&p, &goal, &best[..5]), None);
        assert_eq!(split_decision(&p, &v(0.0, 0.0), &best), None);
        assert_eq!(split_decision(&p, &v(f64::NAN, 1.0), &best), None);
        // Both on the centre–goal line: the first goes right, the second left.
        let q = [v(1.0, 1.0), v(1.0, -1.0)];
        let split = split_decision(&q, &v(1.0, 9.0), &[deg(80.0), deg(80.0)]).unwrap();
        assert_eq!((split.left, split.right), (vec![1], vec![0]));
    }

    #[test]
    fn angles_compare_on_the_circle() {
        // Goal towards −x (α = 180°): θ* = −170° is 10° left of α.
        assert!(split_condition(
            1.0,
            (-170f64).to_radians(),
            std::f64::consts::PI
        ));
        assert!(!split_condition(
            -1.0,
            (-170f64).to_radians(),
            std::f64::consts::PI
        ));
        // α = 0 and θ* = 350°: 10° to the right.
        assert!(split_condition(-1.0, 350f64.to_radians(), 0.0));
        assert!(!split_condition(1.0, f64::NAN, 0.0));
    }

    /// Two 3-UAV triangles at s_pref = 1.4, flying +y side by side after a
    /// trunk, centres `d` apart along x.
    fn triangles(d: f64) -> [Vec<Vector3<f64>>; 2] {
        let f = Frame::from_heading(std::f64::consts::FRAC_PI_2);
        let put = |x: f64| {
            vertices(
                ShapeKind::Polygon,
                3,
                &Vector3::new(x, 0.0, 1.5),
                1.4,
                0.0,
                &f,
            )
        };
        [put(-d / 2.0), put(d / 2.0)]
    }

    fn min_cross_distance(g: &[Vec<Vector3<f64>>; 2]) -> f64 {
        let mut m = f64::INFINITY;
        for a in &g[0] {
            for b in &g[1] {
                m = m.min((a - b).norm());
            }
        }
        m
    }

    fn triangle() -> GroupOutline {
        GroupOutline {
            kind: ShapeKind::Polygon,
            members: 3,
            size: 1.4,
        }
    }

    #[test]
    fn merge_distance_of_two_triangles() {
        let rho = triangle().circumradius();
        assert!((rho - 1.4 / 3f64.sqrt()).abs() < 1e-12);
        let t = merge_distance(1.4, &triangle(), &triangle());
        assert!((t - (1.4 + 2.8 / 3f64.sqrt())).abs() < 1e-12);
        // (b) At d_G = threshold no UAV of one group is within s_lower = 1 of
        // the other, whatever the relative placement (sweep the bearing).
        let f = Frame::from_heading(std::f64::consts::FRAC_PI_2);
        for k in 0..72 {
            let phi = (k as f64 * 5.0).to_radians();
            let c2 = Vector3::new(t * phi.cos(), t * phi.sin(), 0.0);
            let g = [
                vertices(ShapeKind::Polygon, 3, &Vector3::zeros(), 1.4, 0.0, &f),
                vertices(ShapeKind::Polygon, 3, &c2, 1.4, 0.0, &f),
            ];
            assert!(min_cross_distance(&g) >= 1.4 - 1e-9, "bearing {k}");
        }
        // The thesis's d_G < s_pref side by side: facing UAVs coincide.
        assert!(min_cross_distance(&triangles(1.4)) < 1e-9);
        // Bad sizes never allow a merge.
        let bad = GroupOutline {
            size: f64::NAN,
            ..triangle()
        };
        assert!(merge_distance(1.4, &bad, &triangle()).is_nan());
    }

    #[test]
    fn merge_after_the_trunk() {
        let goal = v(0.0, 20.0);
        let center = v(0.0, 0.0);
        let t = merge_distance(1.4, &triangle(), &triangle());
        // (a) Side by side with outlines 1.38 m (≤ s_pref) apart, both
        // turning towards each other: merge, and the facing UAVs are 1.6 m
        // apart (≥ s_lower).
        let d = 3.0;
        assert!(d - 2.0 * triangle().circumradius() <= 1.4);
        let groups = [
            GroupState {
                center: v(-d / 2.0, 0.0),
                heading: deg(80.0),
                sees_other: true,
                passing: Default::default(),
            },
            GroupState {
                center: v(d / 2.0, 0.0),
                heading: deg(100.0),
                sees_other: true,
                passing: Default::default(),
            },
        ];
        assert!(merge_decision(&groups, &center, &goal, t));
        assert!((min_cross_distance(&triangles(d)) - 1.6).abs() < 1e-9);
        // The thesis threshold (s_pref) would not merge them there.
        assert!(!merge_decision(&groups, &center, &goal, 1.4));
        // Too far apart.
        let far = [
            GroupState {
                center: v(-2.0, 0.0),
                ..groups[0]
            },
            GroupState {
                center: v(2.0, 0.0),
                ..groups[1]
            },
        ];
        assert!(!merge_decision(&far, &center, &goal, t));
        // One group turning away (left group going left).
        let away = [
            GroupState {
                heading: deg(95.0),
                ..groups[0]
            },
            groups[1],
        ];
        assert!(!merge_decision(&away, &center, &goal, t));
        // Straight on is not "towards".
        let straight = [
            GroupState {
                heading: deg(90.0),
                ..groups[0]
            },
            groups[1],
        ];
        assert!(!merge_decision(&straight, &center, &goal, t));
        // A holding group does not merge.
        let hold = [
            GroupState {
                heading: None,
                ..groups[0]
            },
            groups[1],
        ];
        assert!(!merge_decision(&hold, &center, &goal, t));
        // Goal at the centre.
        assert!(!merge_decision(&groups, &center, &center, t));
        // One group does not see the other (an obstacle between them).
        let hidden = [
            GroupState {
                sees_other: false,
                ..groups[0]
            },
            groups[1],
        ];
        assert!(!merge_decision(&hidden, &center, &goal, t));
    }

    #[test]
    fn groups_merge_at_the_goal_whatever_their_headings() {
        let goal = v(17.5, 40.0);
        let t = merge_range(1.4, 4.0, &triangle(), &triangle());
        // The forest with w_h = 0.5, step 70: the right triangle sits on the
        // goal, the left one 2.4 m from it, both in sight of each other.
        let groups = [
            GroupState {
                center: v(17.50, 40.0),
                heading: deg(95.0),
                sees_other: true,
                passing: Default::default(),
            },
            GroupState {
                center: v(16.10, 38.15),
                heading: deg(70.0),
                sees_other: true,
                passing: Default::default(),
            },
        ];
        let overall = (groups[0].center + groups[1].center) / 2.0;
        // Eq. (3-10) does not merge them: the arrived group is on the line.
        assert!(!merge_decision(&groups, &overall, &goal, t));
        assert!(merge_at_goal(&groups, &goal, 0.5, t));
        // Nobody has arrived yet: only eq. (3-10) decides.
        let before = [
            GroupState {
                center: v(17.5, 38.9),
                ..groups[0]
            },
            groups[1],
        ];
        assert!(!merge_at_goal(&before, &goal, 0.5, t));
        // Out of range, or out of sight: no merge.
        let far = [
            groups[0],
            GroupState {
                center: v(12.0, 38.0),
                ..groups[1]
            },
        ];
        assert!(!merge_at_goal(&far, &goal, 0.5, t));
        let hidden = [
            groups[0],
            GroupState {
                sees_other: false,
                ..groups[1]
            },
        ];
        assert!(!merge_at_goal(&hidden, &goal, 0.5, t));
        // A holding group at the goal still merges; NaN never does.
        let hold = [
            GroupState {
                heading: None,
                ..groups[0]
            },
            groups[1],
        ];
        assert!(merge_at_goal(&hold, &goal, 0.5, t));
        assert!(!merge_at_goal(&groups, &goal, 0.5, f64::NAN));
        assert!(!merge_at_goal(&groups, &v(f64::NAN, 40.0), 0.5, t));
    }

    #[test]
    fn merge_range_is_the_detection_radius_or_the_safe_distance() {
        let safe = merge_distance(1.4, &triangle(), &triangle());
        assert_eq!(merge_range(1.4, 7.0, &triangle(), &triangle()), 7.0);
        assert_eq!(merge_range(1.4, 1.0, &triangle(), &triangle()), safe);
        let bad = GroupOutline {
            size: -1.0,
            ..triangle()
        };
        assert!(merge_range(1.4, 7.0, &bad, &triangle()).is_nan());
    }

    /// The obstacle rows of eq. 3-4 that a robot at `at` computes with a
    /// wall segment (points every 5 cm) and the other group's bodies.
    fn row_with(at: Vector2<f64>, wall: &[Vector2<f64>], bodies: &[Vector2<f64>]) -> Vec<f64> {
        use crate::direction::{obstacle_costs, ranges, uniform_headings};
        let p = params();
        let mut points: Vec<Vector3<f64>> = Vec::new();
        if let [a, b] = wall {
            for k in 0..=200 {
                let q = a + (b - a) * (k as f64 / 200.0);
                points.push(Vector3::new(q.x, q.y, 0.0));
            }
        }
        for c in bodies {
            for k in 0..36 {
                let phi = (k as f64 * 10.0).to_radians();
                points.push(Vector3::new(
                    c.x + 0.1 * phi.cos(),
                    c.y + 0.1 * phi.sin(),
                    0.0,
                ));
            }
        }
        let h = uniform_headings(360);
        obstacle_costs(&ranges(&points, &Vector3::new(at.x, at.y, 0.0), &h, &p), &p)
    }

    fn params() -> DirectionParams {
        DirectionParams {
            r_det: 7.0,
            step_length: 1.5,
            ..DirectionParams::default()
        }
    }

    #[test]
    fn a_group_sees_the_other_unless_a_wall_is_between() {
        let h = crate::direction::uniform_headings(360);
        let p = params();
        // The left group at x = 14 and the right one at x = 21 (centres), a
        // building face from y = -10 to y = 0 at x = 17.5 between them.
        let left = [v(13.5, 0.5), v(14.5, 0.5), v(14.0, -0.4)];
        let right_center = v(21.0, 0.0);
        let right = [v(20.5, 0.5), v(21.5, 0.5), v(21.0, -0.4)];
        let reach = triangle().circumradius() + 0.1;
        let see = |ys: f64, wall_end: f64| {
            let shifted: Vec<Vector2<f64>> = left.iter().map(|q| q + v(0.0, ys)).collect();
            let bodies: Vec<Vector2<f64>> = right.iter().map(|q| q + v(0.0, ys)).collect();
            let wall = [v(17.5, -10.0), v(17.5, wall_end)];
            let rows: Vec<Vec<f64>> = shifted
                .iter()
                .map(|q| row_with(*q, &wall, &bodies))
                .collect();
            let members: Vec<(Vector2<f64>, &[f64])> = shifted
                .iter()
                .zip(&rows)
                .map(|(q, r)| (*q, r.as_slice()))
                .collect();
            sees_group(&members, &h, &(right_center + v(0.0, ys)), reach, &p)
        };
        // Beside the building: the wall is between the groups.
        assert!(!see(-3.0, 0.0));
        // Far past its end (every member's ray clears it): in sight.
        assert!(see(3.0, 0.0));
        // The same place with the building going on: hidden.
        assert!(!see(3.0, 10.0));
        // No wall at all, the other group 7 m away: in sight.
        let rows: Vec<Vec<f64>> = left.iter().map(|q| row_with(*q, &[], &right)).collect();
        let members: Vec<(Vector2<f64>, &[f64])> = left
            .iter()
            .zip(&rows)
            .map(|(q, r)| (*q, r.as_slice()))
            .collect();
        assert!(sees_group(&members, &h, &right_center, reach, &p));
        // Degenerate inputs.
        assert!(!sees_group(&[], &h, &right_center, reach, &p));
        let short: [(Vector2<f64>, &[f64]); 1] = [(left[0], &rows[0][..10])];
        assert!(!sees_group(&short, &h, &right_center, reach, &p));
        assert!(!sees_group(&members, &h, &v(f64::NAN, 0.0), reach, &p));
    }

    #[test]
    fn merge_condition_cases() {
        let a = 90f64.to_radians();
        assert!(merge_condition(5.0, 80f64.to_radians(), a, 1.0, 2.0));
        assert!(merge_condition(-5.0, 100f64.to_radians(), a, 1.0, 2.0));
        assert!(!merge_condition(-5.0, 80f64.to_radians(), a, 1.0, 2.0));
        assert!(!merge_condition(5.0, 80f64.to_radians(), a, 2.0, 2.0));
        assert!(!merge_condition(0.0, 80f64.to_radians(), a, 1.0, 2.0));
        assert!(!merge_condition(5.0, 80f64.to_radians(), a, f64::NAN, 2.0));
    }

    /// A block of 4 × 6 heading +y with a tree ahead: the two front rungs
    /// see it and want to pass it outwards, the rear rungs' way is free.
    /// Under the thesis's unanimity (every robot in view, θ* = α behind)
    /// the block never splits; with the rear abstaining it splits by side.
    #[test]
    fn robots_that_see_nothing_abstain() {
        let f = Frame::from_heading(std::f64::consts::FRAC_PI_2);
        let p: Vec<Vector2<f64>> =
            vertices(ShapeKind::Lattice, 24, &Vector3::zeros(), 1.0, 0.0, &f)
                .iter()
                .map(|x| x.xy())
                .collect();
        let goal = v(0.0, 30.0);
        let front = |q: &Vector2<f64>| q.y > 1.0;
        let best: Vec<Option<f64>> = p
            .iter()
            .map(|q| match (front(q), q.x < 0.0) {
                (false, _) => deg(90.0),
                (true, true) => deg(120.0),
                (true, false) => deg(60.0),
            })
            .collect();
        let in_view: Vec<bool> = p.iter().map(front).collect();
        assert_eq!(split_decision(&p, &goal, &best), None);
        let split = split_decision_in_view(&p, &goal, &best, &in_view).unwrap();
        assert_eq!(split.left.len(), 12);
        for (i, q) in p.iter().enumerate() {
            assert_eq!(split.left.contains(&i), q.x < 0.0, "{i}: {q:?}");
        }
        // A robot in view that turns inwards still vetoes.
        let mut inward = best.clone();
        let i = (0..24).find(|&i| front(&p[i]) && p[i].x < 0.0).unwrap();
        inward[i] = deg(80.0);
        assert_eq!(split_decision_in_view(&p, &goal, &inward, &in_view), None);
        // Only one side in view: no split, however the other side abstains.
        let one_side: Vec<bool> = p.iter().map(|q| front(q) && q.x < 0.0).collect();
        assert_eq!(split_decision_in_view(&p, &goal, &best, &one_side), None);
        // Nobody in view: no split.
        assert_eq!(split_decision_in_view(&p, &goal, &best, &[false; 24]), None);
        // Everyone in view: the thesis's rule.
        let (q, g, b) = table_3_2_data();
        assert_eq!(
            split_decision_in_view(&q, &g, &b, &[true; 6]),
            split_decision(&q, &g, &b)
        );
        assert_eq!(split_decision_in_view(&q, &g, &b, &[true; 5]), None);
    }

    /// `passing` reads the members in view only, each by its own turn
    /// from the goal direction of the group's centre.
    #[test]
    fn passing_sides_of_the_members_in_view() {
        let p = [v(-1.0, 0.0), v(1.0, 0.0), v(0.0, -1.0)];
        let goal = v(0.0, 10.0);
        let best = [deg(120.0), deg(60.0), deg(90.0)];
        let both = passing(&p, &goal, &best, &[true, true, true]);
        assert_eq!(
            both,
            Passing {
                left: true,
                right: true
            }
        );
        let left = passing(&p, &goal, &best, &[true, false, true]);
        assert_eq!(
            left,
            Passing {
                left: true,
                right: false
            }
        );
        assert_eq!(passing(&p, &goal, &best, &[false; 3]), Passing::default());
        // Straight on is no side; a blocked member (None) is no side.
        let straight = passing(&p, &goal, &[deg(90.0), None, deg(90.0)], &[true; 3]);
        assert_eq!(straight, Passing::default());
        assert_eq!(passing(&[], &goal, &[], &[]), Passing::default());
        assert_eq!(
            passing(&p, &v(f64::NAN, 1.0), &best, &[true; 3]),
            Passing::default()
        );
    }

    /// Two groups that merge by eq. (3-10) do not while one still passes an
    /// obstacle on its far side; passing on its near side does not stop it.
    #[test]
    fn a_group_still_passing_on_its_far_side_does_not_merge() {
        let groups = [
            GroupState {
                center: v(-1.5, 0.0),
                heading: deg(80.0),
                sees_other: true,
                passing: Passing::default(),
            },
            GroupState {
                center: v(1.5, 0.0),
                heading: deg(100.0),
                sees_other: true,
                passing: Passing::default(),
            },
        ];
        let (center, goal, d) = (v(0.0, 0.0), v(0.0, 10.0), 5.0);
        assert!(merge_decision(&groups, &center, &goal, d));
        let far = |g: usize, left: bool| {
            let mut gs = groups;
            gs[g].passing = Passing { left, right: !left };
            merge_decision(&gs, &center, &goal, d)
        };
        // Group 0 is on the left (σ > 0 for x < 0 with the goal ahead).
        assert!(sigma(&center, &goal, &groups[0].center) > 0.0);
        assert!(!far(0, true), "left group passing left");
        assert!(
            far(0, false),
            "left group passing right (towards the other)"
        );
        assert!(!far(1, false), "right group passing right");
        assert!(far(1, true), "right group passing left (towards the other)");
    }
}
