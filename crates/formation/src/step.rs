//! One planning step of one agent after consensus (Fig. 3.2): direction
//! decision, split/merge, formation optimization and assignment, chained.
//!
//! The agent runs it in two halves around the region consensus:
//! [`direction_step`] needs the agreed cost matrix (Alg. 3.1) and gives the
//! waypoint around which each agent computes its own region ([`own_region`]);
//! [`formation_step`] needs the merged hyperplanes (Alg. 3.4). [`plan_step`]
//! chains both for a caller that already holds everything (tests, benches,
//! replays). Every function is deterministic: members are identified by id
//! and processed in increasing id order, whatever order the caller gives.

use crate::assign::{self, Assignment};
use crate::direction::{self, DirectionParams};
use crate::optimize::{self, FormationInput, SqpSettings, Weights};
use crate::region::{self, IrisSettings, Obstacles, Polytope};
use crate::segment::point_segment_distance;
use crate::shape::{self, Frame, ShapeKind};
use crate::split_merge::{self, Split};
use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Parameters shared by every agent (from the scenario).
#[derive(Clone, Debug, PartialEq)]
pub struct PlannerParams {
    /// Candidate headings θ_j (rad), the same on every agent.
    pub headings: Vec<f64>,
    /// Eq. 3-4 weights, R_det, step length, slab.
    pub direction: DirectionParams,
    /// Mission goal: target of the formation centre (m).
    pub goal: Vector3<f64>,
    /// Preferred shape F_pref (eq. 3-18).
    pub preferred: ShapeKind,
    /// Whether the other shape is a candidate (§3.6.4).
    pub switching: bool,
    /// c_sw of eq. 3-18.
    pub switch_cost: f64,
    /// Preferred size s_pref (m).
    pub s_pref: f64,
    /// Lower size bound s_lower (m).
    pub s_lower: f64,
    /// Preferred rotation θ_pref (rad).
    pub theta_pref: f64,
    /// Rotation bound |θ| ≤ θ_max (rad).
    pub theta_max: f64,
    /// w_t, w_s, w_r of eq. 3-14.
    pub weights: Weights,
    /// Body radius + safety margin by which the region is shrunk (m).
    pub shrink: f64,
    /// Whether splitting and merging are enabled (§3.4).
    pub split_merge: bool,
    /// SQP settings of the formation optimization.
    pub sqp: SqpSettings,
    /// IRIS settings for [`own_region`].
    pub iris: IrisSettings,
    /// World bounds (m).
    pub world_min: Vector3<f64>,
    /// World bounds (m).
    pub world_max: Vector3<f64>,
    /// The horizontal deceleration the UAVs brake with (m/s²): the
    /// assignment (§3.7) starts each member from where it can stop,
    /// [`Member::stopping_point`].
    pub brake_accel: f64,
    /// Reassignment (§3.7): the longest path may grow by up to this (m) to
    /// keep the transitions [`PlannerParams::transition_separation`] apart
    /// (`assign::separate_paths`; CAT-ORA, Kratky et al. 2025, bounds the
    /// assignment the same way).
    pub assign_slack: f64,
    /// Smallest centre distance two UAVs' transitions should keep (m):
    /// the separation filter's d_sep.
    pub transition_separation: f64,
}

impl PlannerParams {
    /// The parameters of the thesis's forest scenario (Table 4.1: s_pref
    /// 1.4, s_lower 1.0, θ_max 1.2, w_t 1, w_s 0.5, w_r 0.45; 360 headings)
    /// with a 0.2 m body + 0.1 m margin (`inflate`, `shrink` 0.3), the
    /// polygon preferred and no switching, for `goal` in the world box
    /// `[world_min, world_max]`. Fixtures of tests and benches start here.
    pub fn table_4_1(goal: Vector3<f64>, world_min: Vector3<f64>, world_max: Vector3<f64>) -> Self {
        PlannerParams {
            headings: direction::uniform_headings(360),
            direction: DirectionParams {
                inflate: 0.3,
                ..DirectionParams::default()
            },
            goal,
            preferred: ShapeKind::Polygon,
            switching: false,
            switch_cost: 2.0,
            s_pref: 1.4,
            s_lower: 1.0,
            theta_pref: 0.0,
            theta_max: 1.2,
            weights: Weights {
                w_t: 1.0,
                w_s: 0.5,
                w_r: 0.45,
            },
            shrink: 0.3,
            split_merge: true,
            sqp: SqpSettings::default(),
            iris: IrisSettings::default(),
            world_min,
            world_max,
            brake_accel: 4.0,
            assign_slack: 0.6,
            transition_separation: 0.6,
        }
    }
}

/// What the cost consensus gave about one member of the group.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Member {
    /// Agent id.
    pub id: u32,
    /// Position (m) carried with its cost row.
    pub position: Vector3<f64>,
    /// Obstacle part of its eq. 3-4 row (one value per heading), from
    /// where the member is: its own preference (eq. 3-6, the split
    /// decision) and the group's map (`formation::guide`).
    pub obstacle: Vec<f64>,
    /// The same row seen from where the member can be brought by
    /// narrowing the formation (see [`direction_rows`]): its part of the
    /// group's sum (eq. 3-5). `None`: the same as `obstacle`.
    #[serde(default)]
    pub passage: Option<Vec<f64>>,
    /// Velocity (m/s) as the group knows it (from the agreed positions of
    /// two steps); zero when unknown.
    pub velocity: Vector3<f64>,
}

impl Member {
    /// Where the UAV comes to rest if it brakes now at `brake_accel`
    /// (m/s²): `x + v‖v‖ / (2a)` (horizontal velocity only; the position
    /// itself for `a ≤ 0` or non-finite input). The assignment starts from
    /// there: the thesis's UAVs track waypoints exactly, ours carry their
    /// speed, and a path that begins by reversing a 1.6 m/s motion begins
    /// 0.3 m further along it.
    pub fn stopping_point(&self, brake_accel: f64) -> Vector3<f64> {
        let v = Vector3::new(self.velocity.x, self.velocity.y, 0.0);
        let lead = v * (v.norm() / (2.0 * brake_accel));
        if brake_accel > 0.0 && lead.iter().all(|c| c.is_finite()) {
            self.position + lead
        } else {
            self.position
        }
    }
}

/// The half-width the formation's footprint can be brought down to across
/// the goal direction: `s_lower · cos θ_max · max |aᵢ|` for the narrowest
/// candidate shape (the preferred one, and the other one when switching is
/// enabled), with `aᵢ` the lateral unit offsets of eq. (3-1) … (3-3).
pub fn min_half_width(n: usize, p: &PlannerParams) -> f64 {
    let half = |kind| {
        shape::offsets(kind, n)
            .iter()
            .map(|v| v.x.abs())
            .fold(0.0, f64::max)
    };
    let mut w = half(p.preferred);
    if p.switching {
        w = w.min(half(p.preferred.other()));
    }
    p.s_lower * p.theta_max.min(std::f64::consts::FRAC_PI_2).cos() * w
}

/// One agent's two obstacle rows of eq. (3-4) (see [`direction_rows`]).
#[derive(Clone, Debug, PartialEq)]
pub struct DirectionRows {
    /// From where the agent is, with the `∞` rule at its reachable
    /// position: its own preference (eq. 3-6 … 3-8) and the map.
    pub own: Vec<f64>,
    /// Finite part and `∞` rule both at the reachable position: the
    /// agent's part of the group's sum (eq. 3-5). `None` when the agent
    /// cannot be brought closer to the centre (the same row as `own`).
    pub passage: Option<Vec<f64>>,
}

/// One agent's obstacle rows of eq. (3-4), judged at its *reachable*
/// position instead of where it is.
///
/// Deviation from the thesis (docs/design-notes.md): the thesis blocks a heading
/// for the whole group as soon as one member sees an obstacle within one
/// step along it (max-consensus keeps the `∞`), and prices every heading by
/// what each member sees from where it is. A member on the edge of the
/// formation then blocks every gap narrower than the current formation, and
/// prices the walls of a gap the formation would pass narrowed, before the
/// optimization (eq. 3-14) gets the chance to shrink or rotate the
/// formation into it: the team turns away (Fig. 3.13's narrow passage
/// becomes a deadlock; corridor-rotate dithered sideways in front of its
/// gap). Here both are decided from
/// `p' = p − (1 − k)·((p − c)·l)·l`, the agent's position with its lateral
/// offset from the group centre `c` scaled by
/// `k = min(1, min_half_width / current half-width)` (`l` the horizontal
/// unit vector across the direction to the goal): the narrowest the
/// formation can become. The `own` row keeps the finite part
/// `(R_det − d_θ)·w_d` of the agent's own ranges, so the per-member
/// preferences that drive the split decision (eq. 3-6 … 3-8) are the
/// thesis's; the `passage` row, summed by the group, takes it at `p'`.
/// Safety does not rest on this rule: targets always lie in the
/// obstacle-free region.
///
/// `group` holds the positions of the group's members (own included); with
/// fewer than two the rule is the thesis's. Each row has one value per
/// heading of `p.headings`.
pub fn direction_rows(
    points_world: &[Vector3<f64>],
    position: &Vector3<f64>,
    group: &[Vector3<f64>],
    p: &PlannerParams,
) -> DirectionRows {
    let thesis = || DirectionRows {
        own: direction::obstacle_costs(
            &direction::ranges(points_world, position, &p.headings, &p.direction),
            &p.direction,
        ),
        passage: None,
    };
    let finite: Vec<&Vector3<f64>> = group
        .iter()
        .filter(|q| q.iter().all(|v| v.is_finite()))
        .collect();
    if finite.len() < 2 || !position.iter().all(|v| v.is_finite()) {
        return thesis();
    }
    let c = finite.iter().fold(Vector3::zeros(), |a, q| a + *q) / finite.len() as f64;
    let Some(frame) = Frame::towards(&c, &p.goal) else {
        return thesis();
    };
    let lat = |q: &Vector3<f64>| (q - c).dot(&frame.right);
    let current = finite.iter().map(|q| lat(q).abs()).fold(0.0, f64::max);
    let k = if current > 1e-9 {
        (min_half_width(finite.len(), p) / current).min(1.0)
    } else {
        1.0
    };
    // Both positions at the group's flight level: the formation can be
    // flattened (θ = 0 is horizontal), so a member's vertical offset is not
    // where the formation will be.
    let level = Vector3::new(position.x, position.y, c.z);
    let reachable = level - frame.right * ((1.0 - k) * lat(position));
    let own = direction::ranges(points_world, &level, &p.headings, &p.direction);
    let blocked = direction::ranges(points_world, &reachable, &p.headings, &p.direction);
    let d = &p.direction;
    let row = |finite_from: &[f64]| -> Vec<f64> {
        finite_from
            .iter()
            .zip(&blocked)
            .map(|(&r, &b)| {
                if b.is_nan() || b < d.step_length || r.is_nan() {
                    f64::INFINITY
                } else {
                    direction::obstacle_costs(&[r.max(d.step_length)], d)[0]
                }
            })
            .collect()
    };
    let own_row = row(&own);
    let passage = row(&blocked);
    DirectionRows {
        passage: (passage != own_row).then_some(passage),
        own: own_row,
    }
}

/// Result of the direction half (eq. 3-4 … 3-8).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DirectionDecision {
    /// Group centre: mean of the members' positions (m).
    pub center: Vector3<f64>,
    /// α: angle from the centre to the goal (rad).
    pub alpha: f64,
    /// θ* (rad); `None` when every member blocks every heading (hold; see
    /// [`direction::least_blocked_sum`]).
    pub heading: Option<f64>,
    /// Intermediate waypoint (m): centre + step·(cos θ*, sin θ*), or the goal
    /// when it is closer than a step, or the centre when holding.
    pub waypoint: Vector3<f64>,
    /// Per member (in increasing id order) its best heading θ*_i (eq. 3-6).
    pub best: Vec<Option<f64>>,
    /// Member ids in increasing order.
    pub ids: Vec<u32>,
    /// Alg. 3.2 result by member id: `(left, right)`, when the group splits.
    pub split: Option<(Vec<u32>, Vec<u32>)>,
    /// The sides the members in view would pass an obstacle on (the merge
    /// test's guard, [`split_merge::Passing`]).
    #[serde(default)]
    pub passing: split_merge::Passing,
}

fn sorted(members: &[Member]) -> Vec<&Member> {
    let mut m: Vec<&Member> = members.iter().collect();
    m.sort_by_key(|x| x.id);
    m
}

/// Mean of the members' positions.
pub fn center_of(members: &[Member]) -> Vector3<f64> {
    let n = members.len().max(1) as f64;
    sorted(members)
        .iter()
        .fold(Vector3::zeros(), |c, m| c + m.position)
        / n
}

/// Direction half of the step (Alg. 3.1 lines 10–11, eq. 3-5 … 3-8, Alg. 3.2).
/// `split_allowed`: the group is not split already and splitting is on.
/// `prev_heading`: the group's previous agreed heading, for the turning
/// term of [`direction::turning_costs`] (`None`: the thesis's eq. 3-4).
///
/// `stalled`: the group follows a guide path out of a stall
/// ([`crate::guide`]); its sum of eq. 3-5 then takes the members' passage
/// rows ([`direction_rows`]), otherwise their own rows. Away from a stall
/// the group prices headings from where its members are, as the thesis
/// does: a trunk ahead makes the members' preferences differ and the team
/// splits around it (§3.6, the forest and urban scenarios; with the
/// passage rows always summed they never split). In front of a gap that
/// only the narrowed formation passes, those prices turn the group aside
/// at every step (corridor-rotate dithered sideways between 0° and 180°
/// until the deadlock verdict); stalled, it prices the gap by what the
/// narrowed formation meets.
pub fn direction_step(
    members: &[Member],
    split_allowed: bool,
    prev_heading: Option<f64>,
    stalled: bool,
    p: &PlannerParams,
) -> DirectionDecision {
    let ms = sorted(members);
    let center = center_of(members);
    let alpha = direction::angle_to_goal(&center, &p.goal);
    // Eq. 3-4 rows; the group's sum adds the turning term to each, the
    // members' own preferences (eq. 3-6, the split decision) do not: a
    // group that keeps its heading must still split at an obstacle that
    // its members would pass on different sides.
    let rows: Vec<Vec<f64>> = ms
        .iter()
        .map(|m| direction::angle_costs(&m.obstacle, &p.headings, alpha, p.direction.w_a))
        .collect();
    // Stalled, the group's sum takes each member's passage row.
    let turned: Vec<Vec<f64>> = ms
        .iter()
        .zip(&rows)
        .map(|(m, own)| {
            let row = match m.passage.as_ref().filter(|_| stalled) {
                Some(passage) => {
                    &direction::angle_costs(passage, &p.headings, alpha, p.direction.w_a)
                }
                None => own,
            };
            direction::turning_costs(row, &p.headings, prev_heading, alpha, p.direction.w_h)
        })
        .collect();
    let sum = direction::cost_sum(&turned);
    let heading = direction::best_heading(&sum, &p.headings, alpha)
        .or_else(|| {
            let fallback = direction::least_blocked_sum(&turned);
            direction::best_heading(&fallback, &p.headings, alpha)
        })
        .map(|j| p.headings[j]);
    let to_goal = Vector2::new(p.goal.x - center.x, p.goal.y - center.y).norm();
    let waypoint = match heading {
        None => center,
        Some(_) if to_goal <= p.direction.step_length => p.goal,
        Some(h) => {
            let mut w = direction::waypoint(&center, h, p.direction.step_length);
            w.z = center.z
                + (p.goal.z - center.z).clamp(-p.direction.step_length, p.direction.step_length);
            w
        }
    };
    let best: Vec<Option<f64>> = rows
        .iter()
        .map(|r| direction::best_heading(r, &p.headings, alpha).map(|j| p.headings[j]))
        .collect();
    let ids: Vec<u32> = ms.iter().map(|m| m.id).collect();
    let pos: Vec<Vector2<f64>> = ms.iter().map(|m| m.position.xy()).collect();
    // A member whose own way to the goal is free within R_det (no obstacle
    // cost at the heading nearest α) is out of view: it abstains from a
    // split and counts for no side of `passing` (departures, see
    // `split_merge::split_decision_in_view`).
    let ahead = (0..p.headings.len()).min_by(|&i, &j| {
        direction::angular_distance(alpha, p.headings[i])
            .total_cmp(&direction::angular_distance(alpha, p.headings[j]))
    });
    let in_view: Vec<bool> = ms
        .iter()
        .map(|m| {
            ahead
                .and_then(|j| m.obstacle.get(j))
                .is_none_or(|&o| o != 0.0)
        })
        .collect();
    let split = if split_allowed && p.split_merge && ms.len() >= 2 {
        split_merge::split_decision_in_view(&pos, &p.goal.xy(), &best, &in_view).map(|s: Split| {
            (
                s.left.iter().map(|&i| ids[i]).collect(),
                s.right.iter().map(|&i| ids[i]).collect(),
            )
        })
    } else {
        None
    };
    let passing = split_merge::passing(&pos, &p.goal.xy(), &best, &in_view);
    DirectionDecision {
        center,
        alpha,
        heading,
        waypoint,
        best,
        ids,
        split,
        passing,
    }
}

/// How far beyond the waypoint IRIS is seeded when the group is stalled,
/// as a fraction of the step length (see [`iris_seed`]).
pub const SEED_LOOKAHEAD: f64 = 0.5;

/// Progress of the group centre over one step, as a fraction of the step
/// length, below which the group counts as stalled (see [`iris_seed`]).
pub const STALL: f64 = 0.1;

/// Where every member's IRIS starts (Alg. 3.4 line 2): a point, and when
/// the group is stalled the direction of a needle through it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IrisSeed {
    /// The seed (m): inside the region IRIS returns.
    pub point: Vector3<f64>,
    /// When set, IRIS starts from a needle along this unit vector
    /// (see [`start_ellipsoid`]) instead of a ball.
    pub along: Option<Vector3<f64>>,
}

impl IrisSeed {
    /// A ball at `point` (the thesis's seed).
    pub fn at(point: Vector3<f64>) -> Self {
        Self { point, along: None }
    }
}

/// The seed of every member's IRIS (Alg. 3.4 line 2): the waypoint, as in
/// the thesis, unless the group is stalled — its centre moved less than
/// `STALL · step_length` since the previous step (`prev_center`, from the
/// positions agreed then) — in which case the waypoint moved
/// `SEED_LOOKAHEAD · step_length` further along the agreed heading, with a
/// needle along the heading.
///
/// Why: in front of a passage (a gap, a tunnel) a region grown from a
/// waypoint just short of it fills the open space before the passage and
/// never contains it; the formation cannot enter, and the waypoint, one
/// step ahead of a centre that does not move, stays where it is. Seeded a
/// little further, the region is the passage extended backwards, which
/// contains the waypoint whenever the way is free. The seed stays at the
/// waypoint otherwise, because a region grown further ahead tends not to
/// contain the members' current positions, and the straight flight from a
/// position outside the region to a target inside it can cut a corner.
/// The needle: grown from a ball at the mouth of a tunnel, the first
/// planes pass through the mouth's edges facing back at the seed, and
/// the region is a wedge too short for the formation (lattice-switch held
/// at the mouth for good, the filter on); see [`region::iris_from`].
/// Every member computes the same seed from the shared decision and the
/// shared previous positions.
pub fn iris_seed(
    dir: &DirectionDecision,
    prev_center: Option<&Vector3<f64>>,
    p: &PlannerParams,
) -> IrisSeed {
    let step = p.direction.step_length;
    let stalled = prev_center.is_some_and(|c| (dir.center - c).norm() < STALL * step);
    match dir.heading {
        Some(h) if stalled && (dir.waypoint - p.goal).xy().norm() > 1e-9 => {
            let along = Frame::from_heading(h).forward;
            IrisSeed {
                point: dir.waypoint + along * (SEED_LOOKAHEAD * step),
                along: Some(along),
            }
        }
        _ => IrisSeed::at(dir.waypoint),
    }
}

/// The seed of a step's second region (Alg. 3.4 again, the same on every
/// member) when the first, grown from `first`, held no formation: the
/// needle along the agreed heading through the same point. `None` when the
/// first was already a needle, or there is no heading.
///
/// Why: in a passage the ball's region is cut short by the planes of the
/// members who see only part of it (lattice-switch held two steps of three
/// inside its tunnel with the filter on). Flown from the needle at every
/// step, lattice-switch and corridor-rotate took 22.70 and 22.02 s, but
/// the forest and urban teams split and merged elsewhere than the
/// thesis's (BENCHMARKS.md): so the thesis's ball comes first, and the
/// needle only where the ball's region holds no formation.
pub fn retry_seed(
    dir: &DirectionDecision,
    first: &IrisSeed,
    p: &PlannerParams,
) -> Option<IrisSeed> {
    let h = dir.heading?;
    if first.along.is_some() || (dir.waypoint - p.goal).xy().norm() <= 1e-9 {
        return None;
    }
    Some(IrisSeed {
        point: first.point,
        along: Some(Frame::from_heading(h).forward),
    })
}

/// Radius of the needle IRIS starts from (m); obstacles keep twice this
/// from its axis (see [`start_ellipsoid`]).
pub const NEEDLE_RADIUS: f64 = 0.05;

/// The ellipsoid IRIS starts from for `seed`: the ball of
/// `iris.initial_radius`, or for a seed with a direction the needle
/// centred at the seed along it, of half-length up to one step length,
/// cut short where an obstacle point (or a keep-out body) comes within
/// `2 · NEEDLE_RADIUS` of its axis or where it would leave `bounds`;
/// the ball when that leaves less than `2 · NEEDLE_RADIUS`.
pub fn start_ellipsoid(
    seed: &IrisSeed,
    obstacles: &Obstacles<3>,
    keep_out_radius: f64,
    bounds: &Polytope<3>,
    p: &PlannerParams,
) -> region::Ellipsoid<3> {
    let c = seed.point;
    let ball = region::Ellipsoid::ball(c, p.iris.initial_radius);
    let Some(h) = seed.along.filter(|h| (h.norm() - 1.0).abs() < 1e-9) else {
        return ball;
    };
    let r = NEEDLE_RADIUS.max(p.iris.initial_radius);
    let mut a = p.direction.step_length;
    let mut block = |q: &Vector3<f64>, body: f64| {
        let d = q - c;
        let t = d.dot(&h);
        if (d - h * t).norm() < 2.0 * r + body {
            a = a.min(t.abs() - 2.0 * r - body);
        }
    };
    for q in &obstacles.points {
        block(q, 0.0);
    }
    for cube in &obstacles.polytopes {
        let centre = cube.iter().sum::<Vector3<f64>>() / cube.len().max(1) as f64;
        block(&centre, keep_out_radius * 3f64.sqrt());
    }
    for (n, b) in bounds.a.iter().zip(&bounds.b) {
        let rate = n.dot(&h).abs();
        if rate > 1e-12 {
            a = a.min((b - n.dot(&c)) / rate - r);
        }
    }
    if a < 2.0 * r {
        return ball;
    }
    region::Ellipsoid::needle(c, &h, a, r).unwrap_or(ball)
}

/// Whether the straight flight from `from` to `to` keeps at least
/// `clearance` from every obstacle point, or at least does not get closer
/// to any point that is already nearer than `clearance` (moving away from
/// an obstacle is always allowed).
///
/// Not in the thesis, a last check at the command: the targets lie in a
/// convex obstacle-free region (eq. 3-13), but the member's current
/// position need not, and the segment to the target can then cut a corner
/// past a trunk (seen after losses, when the team re-forms). A member whose
/// path fails the check holds for that step; the agreed decision is not
/// changed. Non-finite points are ignored.
pub fn path_clear(
    points: &[Vector3<f64>],
    from: &Vector3<f64>,
    to: &Vector3<f64>,
    clearance: f64,
) -> bool {
    points
        .iter()
        .filter(|q| q.iter().all(|x| x.is_finite()))
        .all(|q| {
            let d = point_segment_distance(q, from, to);
            d >= clearance || d >= (q - from).norm() - 1e-9
        })
}

/// The agent's own region (Alg. 3.4 line 2): IRIS around `seed` from the
/// agent's own obstacle points, bounded by the world and by the agent's
/// sensing box `position ± R_det` (unknown space is not free space).
///
/// `keep_out` are the positions of the other group's UAVs after a split:
/// each becomes a cube obstacle of half-size `keep_out_radius`, so the
/// group's targets (the region is further shrunk by body radius + margin)
/// stay that far from where the other group is, even while both groups
/// move towards each other before a merge.
pub fn own_region(
    points_world: &[Vector3<f64>],
    keep_out: &[Vector3<f64>],
    keep_out_radius: f64,
    position: &Vector3<f64>,
    seed: &Vector3<f64>,
    p: &PlannerParams,
) -> Result<Polytope<3>, region::RegionError> {
    let r = Vector3::repeat(p.direction.r_det);
    let bounds = Polytope::from_box(
        &(position - r).sup(&p.world_min),
        &(position + r).inf(&p.world_max),
    );
    own_region_within(
        points_world,
        keep_out,
        keep_out_radius,
        &bounds,
        &IrisSeed::at(*seed),
        p,
    )
}

/// The bounds every member of a group gives its IRIS (Alg. 3.4 line 2):
/// the box around the members' positions widened by `R_det/√2`
/// horizontally (the largest square inside a member's sensing disk) and by
/// `R_det` vertically, within the world.
///
/// Deviation from a per-agent sensing box: the union of Alg. 3.4 is an
/// intersection of half-spaces, so per-agent boxes would shrink the merged
/// region to the intersection of all boxes, which for a wide formation
/// (12 UAVs at 4 m of R_det) is narrower than the formation itself and the
/// team deadlocks in open space. Every member computes the same box from
/// the positions the cost consensus gave it, so its rows coincide in the
/// union; each point of the box is within about `R_det` of some member,
/// whose own points then bound the region there.
pub fn group_bounds(group: &[Vector3<f64>], p: &PlannerParams) -> Polytope<3> {
    let finite = group.iter().filter(|q| q.iter().all(|v| v.is_finite()));
    let (lo, hi) = finite.fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), q| (lo.inf(q), hi.sup(q)),
    );
    if !(lo.iter().all(|v| v.is_finite()) && hi.iter().all(|v| v.is_finite())) {
        return Polytope::from_box(&p.world_min, &p.world_max);
    }
    let h = p.direction.r_det;
    let w = Vector3::new(h / 2f64.sqrt(), h / 2f64.sqrt(), h);
    Polytope::from_box(&(lo - w).sup(&p.world_min), &(hi + w).inf(&p.world_max))
}

/// IRIS around `seed` within `bounds` (see [`own_region`] for `keep_out`).
pub fn own_region_within(
    points_world: &[Vector3<f64>],
    keep_out: &[Vector3<f64>],
    keep_out_radius: f64,
    bounds: &Polytope<3>,
    seed: &IrisSeed,
    p: &PlannerParams,
) -> Result<Polytope<3>, region::RegionError> {
    let cube = |c: &Vector3<f64>| -> Vec<Vector3<f64>> {
        (0..8)
            .map(|k| {
                let sgn = |b: usize| {
                    if k & b == 0 {
                        -keep_out_radius
                    } else {
                        keep_out_radius
                    }
                };
                c + Vector3::new(sgn(1), sgn(2), sgn(4))
            })
            .collect()
    };
    let reach = p.direction.r_det * 2.0 + keep_out_radius;
    let near = |c: &&Vector3<f64>| (*c - seed.point).norm() <= reach;
    let polytopes = keep_out.iter().filter(near).map(cube).collect();
    let obstacles = Obstacles {
        points: points_world.to_vec(),
        polytopes,
    };
    let start = start_ellipsoid(seed, &obstacles, keep_out_radius, bounds, p);
    region::iris_from(start, &seed.point, &obstacles, bounds, &p.iris).map(|r| r.polytope)
}

/// The formation an agent holds between steps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FormationState {
    /// Current shape.
    pub kind: ShapeKind,
    /// Members (increasing ids) the assignment refers to.
    pub members: Vec<u32>,
    /// `vertex_of[k]`: vertex index assigned to `members[k]`.
    pub vertex_of: Vec<usize>,
    /// Last frame (kept when the centre is at the goal).
    pub frame: Frame,
    /// The frame of the last assignment: the formation is assigned anew
    /// when its frame has turned by more than [`REASSIGN_TURN`] since.
    pub assigned: Frame,
    /// The active rows of the last solution: the next optimization's warm
    /// start (the same answer, sooner; [`optimize::WarmStart`]).
    #[serde(default)]
    pub warm: Option<optimize::WarmStart>,
    /// The last rotation θ (rad), kept through holds: the side of `θ_pref`
    /// the next optimization keeps ([`optimize::ROTATION_KEEP`]).
    #[serde(default)]
    pub rotation: f64,
}

/// The turn of the formation's frame (rad) since its last assignment
/// beyond which it is assigned anew. The vertices turn with the frame
/// about the centre; kept on their old vertices after a half turn (a group
/// backing out of a dead end: the frame follows the aim point of the guide
/// path, `formation::guide`), members would cross the formation to reach
/// them, and the separation filter would stop them against each other.
/// A departure from the thesis, whose frame always faces the one goal.
pub const REASSIGN_TURN: f64 = std::f64::consts::FRAC_PI_4;

/// Result of the formation half (§3.6, §3.7).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FormationDecision {
    /// Chosen shape.
    pub kind: ShapeKind,
    /// Formation centre (m).
    pub center: Vector3<f64>,
    /// Size s (m).
    pub size: f64,
    /// Rotation θ (rad).
    pub rotation: f64,
    /// Objective value J (eq. 3-14).
    pub cost: f64,
    /// `(member id, target)` in increasing id order.
    pub targets: Vec<(u32, Vector3<f64>)>,
    /// Whether the assignment was recomputed this step.
    pub reassigned: bool,
    /// The optimization found no feasible formation: members hold position.
    pub infeasible: bool,
    /// State for the next step.
    pub state: FormationState,
}

/// Formation half of the step: optimize over the candidate shapes in the
/// merged `region` (eq. 3-13 … 3-18), then assign (LBAP) when the shape or
/// the membership changed or `force_reassign` (split, merge, member lost).
pub fn formation_step(
    members: &[Member],
    dir: &DirectionDecision,
    region: &Polytope<3>,
    prev: Option<&FormationState>,
    force_reassign: bool,
    p: &PlannerParams,
) -> FormationDecision {
    let ms = sorted(members);
    let ids: Vec<u32> = ms.iter().map(|m| m.id).collect();
    let n = ms.len();
    let frame = Frame::towards(&dir.center, &p.goal)
        .or_else(|| prev.map(|s| s.frame))
        .unwrap_or_else(|| Frame::from_heading(dir.alpha));
    let prev_kind = prev.map(|s| s.kind).unwrap_or(p.preferred);
    let hold = |frame: Frame| FormationDecision {
        kind: prev_kind,
        center: dir.center,
        size: p.s_pref,
        rotation: 0.0,
        cost: f64::INFINITY,
        targets: ms.iter().map(|m| (m.id, m.position)).collect(),
        reassigned: false,
        infeasible: true,
        state: prev.cloned().unwrap_or(FormationState {
            kind: prev_kind,
            members: ids.clone(),
            vertex_of: (0..n).collect(),
            frame,
            assigned: frame,
            warm: None,
            rotation: 0.0,
        }),
    };
    if n == 0 || dir.heading.is_none() {
        return hold(frame);
    }
    let mut kinds = vec![p.preferred];
    if p.switching && n >= 3 {
        kinds.push(p.preferred.other());
    }
    let inputs: Vec<FormationInput> = kinds
        .iter()
        .map(|&kind| FormationInput {
            kind,
            n,
            frame,
            waypoint: dir.waypoint,
            region,
            shrink: p.shrink,
            weights: p.weights,
            s_pref: p.s_pref,
            s_lower: p.s_lower,
            theta_pref: p.theta_pref,
            theta_max: p.theta_max,
            switch_cost: p.switch_cost,
            preferred: p.preferred,
            prev_rotation: prev.map_or(0.0, |s| s.rotation),
        })
        .collect();
    let warm = prev.and_then(|s| s.warm.as_ref());
    let Ok(sol) = optimize::optimize_candidates_warm(&inputs, &p.sqp, warm) else {
        return hold(frame);
    };
    let same_members = prev.is_some_and(|s| s.members == ids);
    let turned = prev.is_some_and(|s| s.assigned.forward.dot(&frame.forward) < REASSIGN_TURN.cos());
    let reassign =
        force_reassign || !same_members || turned || prev.is_none_or(|s| s.kind != sol.kind);
    let vertex_of = if reassign {
        let from: Vec<Vector3<f64>> = ms.iter().map(|m| m.stopping_point(p.brake_accel)).collect();
        let cost = assign::distance_matrix(&from, &sol.vertices);
        match assign::bottleneck_assignment(&cost) {
            Ok(Assignment {
                mut target_of,
                bottleneck,
                ..
            }) => {
                // Safety before optimality: a swap may lengthen the longest
                // path by up to the slack.
                assign::separate_paths(
                    &from,
                    &sol.vertices,
                    &mut target_of,
                    bottleneck + p.assign_slack,
                    p.transition_separation,
                );
                target_of
            }
            Err(_) => (0..n).collect(),
        }
    } else {
        prev.map(|s| s.vertex_of.clone())
            .unwrap_or_else(|| (0..n).collect())
    };
    let targets = ids
        .iter()
        .zip(&vertex_of)
        .map(|(&id, &v)| (id, sol.vertices[v]))
        .collect();
    FormationDecision {
        kind: sol.kind,
        center: sol.center,
        size: sol.size,
        rotation: sol.rotation,
        cost: sol.cost,
        targets,
        reassigned: reassign,
        infeasible: false,
        state: FormationState {
            kind: sol.kind,
            members: ids,
            vertex_of,
            frame,
            assigned: if reassign {
                frame
            } else {
                prev.map_or(frame, |s| s.assigned)
            },
            warm: Some(sol.warm),
            rotation: sol.rotation,
        },
    }
}

/// Everything one step needs once both consensus exchanges are done.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepInput {
    /// The group after cost consensus.
    pub members: Vec<Member>,
    /// Whether the group may split this step.
    pub split_allowed: bool,
    /// The merged region (Alg. 3.4 output).
    pub region: Polytope<3>,
    /// Formation held since the previous step.
    pub prev: Option<FormationState>,
    /// Reassign regardless of shape (membership changed, split, merge).
    pub force_reassign: bool,
    /// The group's previous agreed heading (the turning term).
    #[serde(default)]
    pub prev_heading: Option<f64>,
}

/// The decision of one step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// Direction half.
    pub direction: DirectionDecision,
    /// Formation half.
    pub formation: FormationDecision,
}

/// Both halves of the step for a caller that holds the merged region.
pub fn plan_step(input: &StepInput, p: &PlannerParams) -> Decision {
    let direction = direction_step(
        &input.members,
        input.split_allowed,
        input.prev_heading,
        false,
        p,
    );
    let formation = formation_step(
        &input.members,
        &direction,
        &input.region,
        input.prev.as_ref(),
        input.force_reassign,
        p,
    );
    Decision {
        direction,
        formation,
    }
}

/// Shape helpers re-exported for callers that place the initial formation.
pub use shape::vertices as formation_vertices;

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> PlannerParams {
        PlannerParams {
            switching: true,
            ..PlannerParams::table_4_1(
                Vector3::new(0.0, 30.0, 1.5),
                Vector3::new(-20.0, -20.0, 0.0),
                Vector3::new(20.0, 40.0, 6.0),
            )
        }
    }

    #[test]
    fn the_retry_is_the_needle_through_the_first_seed() {
        let p = params();
        let dir = |heading: Option<f64>, waypoint: Vector3<f64>| DirectionDecision {
            center: Vector3::zeros(),
            alpha: 0.0,
            heading,
            waypoint,
            best: Vec::new(),
            ids: Vec::new(),
            split: None,
            passing: Default::default(),
        };
        let w = Vector3::new(1.0, 2.0, 1.5);
        let ball = IrisSeed::at(w);
        let h = std::f64::consts::FRAC_PI_2;
        let retry = retry_seed(&dir(Some(h), w), &ball, &p).unwrap();
        assert_eq!(retry.point, w);
        assert!((retry.along.unwrap() - Vector3::y()).norm() < 1e-12);
        // Already a needle, no heading, or the waypoint is the goal: none.
        assert_eq!(retry_seed(&dir(Some(h), w), &retry, &p), None);
        assert_eq!(retry_seed(&dir(None, w), &ball, &p), None);
        assert_eq!(
            retry_seed(&dir(Some(h), p.goal), &IrisSeed::at(p.goal), &p),
            None
        );
    }

    #[test]
    fn the_needle_stops_short_of_an_obstacle_on_its_axis() {
        let p = params();
        let bounds = Polytope::from_box(&Vector3::repeat(-10.0), &Vector3::repeat(10.0));
        let obstacles = Obstacles {
            points: vec![Vector3::new(0.0, 0.5, 0.0), Vector3::new(0.3, -0.2, 0.0)],
            polytopes: Vec::new(),
        };
        let seed = IrisSeed {
            point: Vector3::zeros(),
            along: Some(Vector3::y()),
        };
        let e = start_ellipsoid(&seed, &obstacles, 0.0, &bounds, &p);
        // Half-length 0.5 − 2 · 0.05 = 0.4 along y (the point off the axis
        // does not count), radius 0.05 across.
        assert!((e.metric(&Vector3::new(0.0, 0.4, 0.0)) - 1.0).abs() < 1e-9);
        assert!((e.metric(&Vector3::new(0.05, 0.0, 0.0)) - 1.0).abs() < 1e-9);
        for q in &obstacles.points {
            assert!(e.metric(q) > 1.0);
        }
        // A point on the seed's axis closer than twice the radius: a ball.
        let blocked = Obstacles {
            points: vec![Vector3::new(0.0, 0.08, 0.0)],
            polytopes: Vec::new(),
        };
        let e = start_ellipsoid(&seed, &blocked, 0.0, &bounds, &p);
        assert_eq!(
            e,
            region::Ellipsoid::ball(seed.point, p.iris.initial_radius)
        );
    }

    #[test]
    fn stopping_point_leads_along_the_horizontal_velocity() {
        let m = |v: Vector3<f64>| Member {
            id: 0,
            position: Vector3::new(1.0, 2.0, 3.0),
            obstacle: Vec::new(),
            passage: None,
            velocity: v,
        };
        // 1.6 m/s along +x braking at 4 m/s²: 1.6² / 8 = 0.32 m further.
        let p = m(Vector3::new(1.6, 0.0, 0.5)).stopping_point(4.0);
        assert!((p - Vector3::new(1.32, 2.0, 3.0)).norm() < 1e-12);
        // Along a diagonal: ‖v‖² / 2a in the direction of v.
        let v = Vector3::new(-0.6, 0.8, 0.0);
        let p = m(v).stopping_point(2.0);
        assert!((p - (Vector3::new(1.0, 2.0, 3.0) + v * 0.25)).norm() < 1e-12);
        // At rest, no brake, or nonsense: the position.
        assert_eq!(
            m(Vector3::zeros()).stopping_point(4.0),
            Vector3::new(1.0, 2.0, 3.0)
        );
        assert_eq!(m(v).stopping_point(0.0), Vector3::new(1.0, 2.0, 3.0));
        assert_eq!(
            m(Vector3::new(f64::NAN, 0.0, 0.0)).stopping_point(4.0),
            Vector3::new(1.0, 2.0, 3.0)
        );
    }

    /// Six robots in a hexagon at the origin, a corridor |x| ≤ 1.6 ahead
    /// (too narrow for the hexagon at s_pref), obstacle rows from a wall of
    /// points on the right.
    fn input(p: &PlannerParams) -> StepInput {
        let c = Vector3::new(0.0, 0.0, 1.5);
        let f = Frame::towards(&c, &p.goal).unwrap();
        let pos = shape::vertices(ShapeKind::Polygon, 6, &c, 1.4, 0.0, &f);
        let wall: Vec<Vector3<f64>> = (0..40)
            .map(|k| Vector3::new(2.5, -2.0 + 0.1 * k as f64, 1.5))
            .collect();
        let members = pos
            .iter()
            .enumerate()
            .map(|(i, q)| {
                let r = direction::ranges(&wall, q, &p.headings, &p.direction);
                Member {
                    id: i as u32 * 3 + 1,
                    position: *q,
                    obstacle: direction::obstacle_costs(&r, &p.direction),
                    passage: None,
                    velocity: Vector3::zeros(),
                }
            })
            .collect();
        let region =
            Polytope::from_box(&Vector3::new(-1.6, -3.0, 0.0), &Vector3::new(1.6, 6.0, 4.0));
        StepInput {
            members,
            split_allowed: true,
            region,
            prev: None,
            force_reassign: true,
            prev_heading: None,
        }
    }

    /// A block of 24 (4 × 6 at s = 1, heading +y) meets a tree 5.2 m wide
    /// on its centre line: the front rungs have it on their way within
    /// R_det and want to pass it outwards, the rear rungs' way is free.
    /// Alg. 3.2 with the rear abstaining splits the block by side, and each
    /// side's members in view pass on that side only (`passing`), so
    /// neither half merges back while they do.
    #[test]
    fn a_block_splits_at_a_tree_its_rear_does_not_see() {
        let p = params();
        let c = Vector3::new(0.0, 0.0, 1.5);
        let f = Frame::towards(&c, &p.goal).unwrap();
        let pos = shape::vertices(ShapeKind::Lattice, 24, &c, 1.0, 0.0, &f);
        // The tree: points on a circle of radius 2.6 around (0, 7.5).
        let tree: Vec<Vector3<f64>> = (0..720)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 720.0;
                Vector3::new(2.6 * a.cos(), 7.5 + 2.6 * a.sin(), 1.5)
            })
            .collect();
        let members: Vec<Member> = pos
            .iter()
            .enumerate()
            .map(|(i, q)| Member {
                id: i as u32,
                position: *q,
                obstacle: direction::obstacle_costs(
                    &direction::ranges(&tree, q, &p.headings, &p.direction),
                    &p.direction,
                ),
                passage: None,
                velocity: Vector3::zeros(),
            })
            .collect();
        // The rear rungs (y ≤ 0.5) are more than R_det = 4 m from the
        // tree's surface straight ahead (y = 4.9).
        assert!(pos.iter().any(|q| q.y < 0.0));
        let d = direction_step(&members, true, None, false, &p);
        let (left, right) = d.split.clone().expect("the block splits");
        assert_eq!((left.len(), right.len()), (12, 12));
        for id in &left {
            assert!(pos[*id as usize].x < 0.0, "{id} on the left");
        }
        // The whole block's members in view pass on both sides; each half's
        // on its own side.
        assert_eq!(
            d.passing,
            split_merge::Passing {
                left: true,
                right: true
            }
        );
        let half = |ids: &[u32]| -> Vec<Member> {
            members
                .iter()
                .filter(|m| ids.contains(&m.id))
                .cloned()
                .collect()
        };
        let l = direction_step(&half(&left), false, None, false, &p);
        let r = direction_step(&half(&right), false, None, false, &p);
        assert_eq!(
            l.passing,
            split_merge::Passing {
                left: true,
                right: false
            }
        );
        assert_eq!(
            r.passing,
            split_merge::Passing {
                left: false,
                right: true
            }
        );
        // Far from the tree nobody is in view: nothing to pass, no split.
        let away: Vec<Member> = members
            .iter()
            .map(|m| Member {
                position: m.position - Vector3::new(0.0, 10.0, 0.0),
                obstacle: direction::obstacle_costs(
                    &direction::ranges(
                        &tree,
                        &(m.position - Vector3::new(0.0, 10.0, 0.0)),
                        &p.headings,
                        &p.direction,
                    ),
                    &p.direction,
                ),
                ..m.clone()
            })
            .collect();
        let d = direction_step(&away, true, None, false, &p);
        assert_eq!(
            (d.split, d.passing),
            (None, split_merge::Passing::default())
        );
    }

    /// Heading continuity: the group's members hold the same agreed rows in
    /// whatever order they arrived, and the previous heading decides
    /// between two equally good ways around a trunk ahead, the same on each.
    #[test]
    fn the_turning_term_is_applied_identically_by_every_member() {
        let mut p = params();
        p.direction.w_h = 1.0;
        // Goal straight ahead (+y). Every member's row blocks 60° … 120°
        // and is free elsewhere: 59° and 121° cost the same.
        let row: Vec<f64> = (0..360)
            .map(|j| {
                if (60..=120).contains(&j) {
                    f64::INFINITY
                } else {
                    0.0
                }
            })
            .collect();
        let members: Vec<Member> = (0..4u32)
            .map(|id| Member {
                id,
                position: Vector3::new(f64::from(id) - 1.5, 0.0, 1.5),
                obstacle: row.clone(),
                passage: None,
                velocity: Vector3::zeros(),
            })
            .collect();
        let mut shuffled = members.clone();
        shuffled.swap(0, 3);
        shuffled.swap(1, 2);
        let heading = |m: &[Member], prev: Option<f64>, p: &PlannerParams| {
            direction_step(m, false, prev, false, p)
                .heading
                .map(|h| h.to_degrees().round())
        };
        for prev in [None, Some(130f64.to_radians()), Some(40f64.to_radians())] {
            let a = direction_step(&members, false, prev, false, &p);
            let b = direction_step(&shuffled, false, prev, false, &p);
            assert_eq!(a, b, "prev {prev:?}");
        }
        // The previous heading 130° (left of the block) keeps the group
        // left; 40° keeps it right, although the goal lies between.
        assert_eq!(
            heading(&members, Some(130f64.to_radians()), &p),
            Some(121.0)
        );
        assert_eq!(heading(&members, Some(40f64.to_radians()), &p), Some(59.0));
        // Without it the tie goes to the smaller index (59°).
        assert_eq!(heading(&members, None, &p), Some(59.0));
        // w_h = 0 is the thesis whatever the previous heading.
        p.direction.w_h = 0.0;
        assert_eq!(heading(&members, Some(130f64.to_radians()), &p), Some(59.0));
    }

    #[test]
    fn a_group_whose_members_block_every_heading_between_them_still_moves() {
        let p = params();
        // Goal straight ahead (+y, 90°). Member 0 sees an obstacle within a
        // step at 0° … 179°, member 1 at 180° … 359° (two fallen UAVs on
        // either side of the group): every heading of the sum is ∞, and
        // the thesis holds for good. Member 2 also blocks 80° … 100°.
        let row = |blocked: &dyn Fn(usize) -> bool| -> Vec<f64> {
            (0..360)
                .map(|j| if blocked(j) { f64::INFINITY } else { 0.5 })
                .collect()
        };
        let rows = [
            row(&|j| j < 180),
            row(&|j| j >= 180),
            row(&|j| (80..=100).contains(&j)),
        ];
        let members: Vec<Member> = (0..3u32)
            .map(|id| Member {
                id,
                position: Vector3::new(f64::from(id) - 1.0, 0.0, 1.5),
                obstacle: rows[id as usize].clone(),
                passage: None,
                velocity: Vector3::zeros(),
            })
            .collect();
        assert!(direction::cost_sum(&rows).iter().all(|c| c.is_infinite()));
        let d = direction_step(&members, false, None, false, &p);
        // One member blocks every heading outside 80° … 100°; the nearest
        // of those to the goal's 90° are 79° and 101° (the tie goes to the
        // smaller index).
        let h = d.heading.expect("a heading that the fewest members block");
        assert_eq!(h.to_degrees().round(), 79.0);
        let mut shuffled = members.clone();
        shuffled.reverse();
        assert_eq!(direction_step(&shuffled, false, None, false, &p), d);
    }

    #[test]
    fn plan_step_is_bit_identical_and_order_free() {
        let p = params();
        let a = input(&p);
        let first = plan_step(&a, &p);
        assert_eq!(plan_step(&a, &p), first, "same input, same bits");
        let mut shuffled = a.clone();
        shuffled.members.reverse();
        shuffled.members.swap(1, 4);
        assert_eq!(
            plan_step(&shuffled, &p),
            first,
            "member order must not matter"
        );
    }

    #[test]
    fn plan_step_keeps_every_target_inside_the_shrunk_region() {
        let p = params();
        let a = input(&p);
        let d = plan_step(&a, &p);
        assert!(!d.formation.infeasible);
        assert!(d.direction.heading.is_some());
        assert_eq!(d.formation.targets.len(), 6);
        for (_, t) in &d.formation.targets {
            assert!(a.region.slack(t) >= p.shrink - 1e-7, "target {t:?} outside");
        }
        // The corridor is 3.2 m wide: the hexagon at s_pref (2.8 m + 2 × 0.3)
        // does not fit flat, so the formation shrinks, rotates or switches.
        let f = &d.formation;
        assert!(
            f.size < p.s_pref - 1e-6 || f.rotation.abs() > 1e-6 || f.kind == ShapeKind::Lattice,
            "{f:?}"
        );
        // Targets are pairwise distinct by at least s_lower · min spacing.
        for (i, (_, x)) in f.targets.iter().enumerate() {
            for (_, y) in &f.targets[i + 1..] {
                assert!((x - y).norm() >= p.s_lower - 1e-6);
            }
        }
    }

    #[test]
    fn all_headings_blocked_means_hold() {
        let p = params();
        let mut a = input(&p);
        for m in &mut a.members {
            m.obstacle = vec![f64::INFINITY; p.headings.len()];
        }
        let d = plan_step(&a, &p);
        assert_eq!(d.direction.heading, None);
        assert!(d.formation.infeasible);
        for (id, t) in &d.formation.targets {
            let m = a.members.iter().find(|m| m.id == *id).unwrap();
            assert_eq!(*t, m.position, "holds position");
        }
    }

    #[test]
    fn path_clear_rejects_a_corner_cut_and_allows_moving_away() {
        let trunk = [Vector3::new(1.0, 0.1, 0.0)];
        let (a, b) = (Vector3::new(0.0, 0.0, 0.0), Vector3::new(2.0, 0.0, 0.0));
        // The segment passes 0.1 m from the point: blocked at 0.3 m.
        assert!(!path_clear(&trunk, &a, &b, 0.3));
        assert!(path_clear(&trunk, &a, &b, 0.05));
        // Going around it: clear.
        assert!(path_clear(&trunk, &a, &Vector3::new(0.0, -2.0, 0.0), 0.3));
        // Already 0.15 m from a point: moving straight away is allowed,
        // moving closer is not.
        let near = [Vector3::new(0.15, 0.0, 0.0)];
        assert!(path_clear(&near, &a, &Vector3::new(-1.0, 0.0, 0.0), 0.3));
        assert!(!path_clear(&near, &a, &Vector3::new(0.1, 0.0, 0.0), 0.3));
        // No points, or only non-finite ones: clear.
        assert!(path_clear(&[], &a, &b, 0.3));
        assert!(path_clear(&[Vector3::new(f64::NAN, 0.0, 0.0)], &a, &b, 0.3));
    }
}
