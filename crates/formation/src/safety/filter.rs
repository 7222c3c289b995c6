//! The filter: constraints from neighbours and obstacle points, then the
//! velocity closest to the nominal one ([`super::projection`]).
//!
//! For a neighbour `j` at centre distance `δ` with `n = (pᵢ − pⱼ)/δ`, gap
//! `g = δ − d − inflationⱼ` and `w = max(0, −n·vⱼ)` the speed at which j
//! moves away, this UAV's own approach speed `−n·uᵢ` is bounded by the
//! static barrier `C_s` ([`super::barrier`]) of its *share* of the gap:
//!
//! * **reciprocal** (it runs the same filter on the same beacons, `d =
//!   d_sep`): half the gap plus the distance j needs to stop if it brakes
//!   at full deceleration `A` from `w` (a safe stop), `gᵢ = g/2 + w²/(2A)`.
//!   Each stops within its half, so the pair never closes the gap; a UAV
//!   flying behind another in formation is not braked (`w` keeps its
//!   share large), one behind a UAV that stops is, as soon as the beacon
//!   shows it (the share falls back to g/2).
//! * **passive** (dropped, dead, silent: it will not yield; `d =
//!   passive_clearance`): the whole gap, `gᵢ = g + w²/(2A)`, and its own
//!   approach `max(0, n·vⱼ)` is this UAV's to undo.
//!
//! So `n·uᵢ ≥ −C_s(gᵢ)` (+ the passive one's approach). (Sharing a correction about the pair's mean
//! velocity, as ORCA does, needs the other to do its half: a member
//! squeezed into a safe stop did not, and the pair touched; a bound
//! against the other's current velocity let the follower of a braking UAV
//! close in faster than it could stop.)
//!
//! For an obstacle point `q` at distance `δ`, `g = δ − (radius + margin)`
//! and `n·uᵢ ≥ −C_s(g)`. Points with `C_s(g) ≥ v_max` cannot bind
//! ([`super::barrier::static_reach`]) and are skipped; of the rest, the
//! nearest point per direction bin (36 of azimuth, by a pseudo-angle, × 6
//! of the elevation's sine) is kept, so a trunk of hundreds of hits is a
//! handful of constraints.
//!
//! Every distance is taken from where the bodies will be when a new
//! setpoint takes effect, `p + v · lookahead` (the velocity loop's lag):
//! the barrier bounds the commanded velocity, and the vehicle reaches it
//! late (in the corridor a UAV sliding around a wall's corner at 0.5 m/s
//! of approach came within 1 cm of it without the look-ahead).
//!
//! When the nominal velocity already satisfies every constraint it is
//! returned unchanged (no intervention). When no velocity of norm
//! ≤ `v_max` satisfies them all, the outcome is a **safe stop**: the
//! caller brakes at full deceleration.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::barrier::{closing_static, static_reach};
use super::projection::{HalfSpace, closest_feasible};

/// Fastest way out of a violated gap, as a fraction of the speed bound.
const ESCAPE: f64 = 0.5;
/// Sine of the elevation of a pair's centre line above which its 3-D plane
/// joins the horizontal one (see [`SafetyFilter::filter`]).
const STACKED: f64 = 0.1;
/// Azimuth bins of the point screening.
const AZIMUTH_BINS: usize = 36;
/// Elevation bins of the point screening.
const ELEVATION_BINS: usize = 6;

/// Settings of the separation filter (units in each field).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SafetySettings {
    /// Smallest allowed distance between two UAV centres (m).
    pub d_sep: f64,
    /// Smallest allowed distance from a UAV centre to an obstacle point
    /// (m): vehicle radius + margin.
    pub point_clearance: f64,
    /// Smallest allowed centre distance to a passive UAV (m): twice the
    /// vehicle radius + margin.
    pub passive_clearance: f64,
    /// Deceleration the barrier assumes of this UAV (m/s²); below the
    /// controller's limit, so the braking it promises can be flown.
    pub brake_accel: f64,
    /// Hardest deceleration of another UAV (m/s²): the controller's limit,
    /// at which a safe stop brakes.
    pub other_brake_accel: f64,
    /// Reaction time (s): a setpoint period plus the lag of the velocity
    /// loop.
    pub reaction_s: f64,
    /// How far ahead the distances are taken (s): the velocity loop's lag.
    pub lookahead_s: f64,
    /// Speed bound of the filtered velocity (m/s).
    pub v_max: f64,
    /// Vertical speed bound (m/s).
    pub v_max_z: f64,
}

impl Default for SafetySettings {
    /// The default vehicle (radius 0.2 m, v_pref 1.6 m/s, a_max 4 m/s²)
    /// with a 0.1 m margin and d_sep = 2 · radius + 0.2 m.
    fn default() -> Self {
        Self {
            d_sep: 0.6,
            point_clearance: 0.3,
            passive_clearance: 0.5,
            brake_accel: 3.0,
            other_brake_accel: 4.0,
            reaction_s: 0.2,
            lookahead_s: 0.1,
            v_max: 1.6,
            v_max_z: 1.0,
        }
    }
}

/// How a neighbour takes part.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NeighbourKind {
    /// Runs the same filter on the same beacons: takes half of each pair
    /// constraint.
    Reciprocal,
    /// Will not yield (dropped, dead, silent): avoided alone, at
    /// `passive_clearance`.
    Passive,
}

/// Another UAV as the filter sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbour {
    /// Last reported centre (m).
    pub position: Vector3<f64>,
    /// Last reported velocity (m/s).
    pub velocity: Vector3<f64>,
    /// Extra radius for the report's age (m): `v_max · age`.
    pub inflation: f64,
    /// Reciprocal or passive.
    pub kind: NeighbourKind,
}

/// What the filter decided for one setpoint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterOutcome {
    /// The velocity to fly (m/s); zero on a safe stop.
    pub velocity: Vector3<f64>,
    /// The nominal velocity violated a constraint and was changed.
    pub intervened: bool,
    /// No velocity satisfied every constraint: brake at full deceleration.
    pub safe_stop: bool,
    /// Smallest centre distance to a neighbour (m, `+∞` without any).
    pub min_pair_distance: f64,
    /// Smallest distance to an obstacle point (m, `+∞` without any).
    pub min_point_distance: f64,
    /// Constraints the filter built (after screening).
    pub constraints: usize,
}

/// The filter with its settings and a scratch buffer (allocation-free
/// after the first call).
#[derive(Clone, Debug)]
pub struct SafetyFilter {
    /// Settings.
    pub settings: SafetySettings,
    planes: Vec<HalfSpace>,
    bins: Vec<Option<(f64, Vector3<f64>)>>,
}

impl SafetyFilter {
    /// A filter with `settings`.
    pub fn new(settings: SafetySettings) -> Self {
        Self {
            settings,
            planes: Vec::new(),
            bins: vec![None; AZIMUTH_BINS * ELEVATION_BINS],
        }
    }

    /// The velocity closest to `nominal` that keeps the separation, from
    /// the UAV's `position` and `velocity`, its `neighbours` and the
    /// obstacle `points` (world frame; the bodies of reporting neighbours
    /// already removed).
    pub fn filter(
        &mut self,
        position: &Vector3<f64>,
        velocity: &Vector3<f64>,
        nominal: &Vector3<f64>,
        neighbours: &[Neighbour],
        points: &[Vector3<f64>],
    ) -> FilterOutcome {
        let s = self.settings.clone();
        let (tau, a) = (s.reaction_s, s.brake_accel);
        let ahead = |p: &Vector3<f64>, v: &Vector3<f64>| p + v * s.lookahead_s;
        let now = *position;
        // The allowed approach across a gap; inside a keep-out (g < 0) the
        // barrier asks to get out at |g|/τ, capped at half the speed bound
        // so that the way out stays feasible (a UAV inside a dropped
        // neighbour's inflated disc stopped for good instead).
        let allowed = |g: f64| closing_static(g, tau, a).max(-ESCAPE * s.v_max);
        let position = &ahead(position, velocity);
        self.planes.clear();
        self.planes.push(HalfSpace {
            normal: -Vector3::z(),
            offset: -s.v_max_z,
        });
        self.planes.push(HalfSpace {
            normal: Vector3::z(),
            offset: -s.v_max_z,
        });
        let mut min_pair = f64::INFINITY;
        for nb in neighbours {
            min_pair = min_pair.min((now - nb.position).norm());
            let r = position - ahead(&nb.position, &nb.velocity);
            let dist = r.norm();
            // The gap is a centre distance in 3-D, and so is the barrier
            // that keeps it: the plane along `r/|r|` bounds the rate at
            // which the distance shrinks, vertical closing included (a
            // rotated hexagon flipping its rotation sign swaps UAVs
            // vertically: with a horizontal normal alone two of them met
            // at 0.396 m in corridor-rotate). The formation is flat (§3.2),
            // so UAVs also make room for each other in the horizontal plane:
            // a plane along the horizontal part of `r` takes the same
            // bound, alone for pairs at nearly the same altitude, so that
            // they do not drift apart in it (in the lattice tunnel they
            // did, 0.26 m, and the group held at its entrance).
            let flat = Vector3::new(r.x, r.y, 0.0);
            let spatial = if dist > 1e-9 {
                r / dist
            } else {
                // Coincident: push apart along a fixed direction.
                Vector3::x()
            };
            // Below `STACKED` the vertical part of `r` changes the distance
            // by at most 0.5 % of it: the horizontal plane alone keeps it.
            let horizontal = flat.norm() > 0.05 * dist && flat.norm() > 1e-9;
            let normals = [
                (!horizontal || r.z.abs() > STACKED * dist).then_some(spatial),
                horizontal.then(|| flat / flat.norm()),
            ];
            for n in normals.into_iter().flatten() {
                let away = (-n.dot(&nb.velocity)).max(0.0);
                let stop_other = away * away / (2.0 * s.other_brake_accel);
                let plane = match nb.kind {
                    NeighbourKind::Reciprocal => {
                        let share = 0.5 * (dist - s.d_sep - nb.inflation) + stop_other;
                        HalfSpace {
                            normal: n,
                            offset: -allowed(share),
                        }
                    }
                    NeighbourKind::Passive => {
                        // It will not yield: its approach is this UAV's to undo.
                        let towards = n.dot(&nb.velocity).max(0.0);
                        let share = dist - s.passive_clearance - nb.inflation + stop_other;
                        HalfSpace {
                            normal: n,
                            offset: towards - allowed(share),
                        }
                    }
                };
                // A constraint no velocity of norm ≤ v_max can violate.
                if plane.offset > -s.v_max {
                    self.planes.push(plane);
                }
            }
        }
        let min_point = self.screen_points(&now, position, points);
        for (d, n) in self.bins.iter().flatten() {
            let g = d - s.point_clearance;
            self.planes.push(HalfSpace {
                normal: *n,
                offset: -allowed(g),
            });
        }
        let constraints = self.planes.len();
        let mut outcome = FilterOutcome {
            velocity: *nominal,
            intervened: false,
            safe_stop: false,
            min_pair_distance: min_pair,
            min_point_distance: min_point,
            constraints,
        };
        // The speed bound is the nominal's own (the position loop's limits):
        // only a separation constraint makes an intervention.
        if self.planes.iter().all(|p| p.slack(nominal) >= 0.0) {
            return outcome;
        }
        outcome.intervened = true;
        match closest_feasible(nominal, &self.planes, s.v_max) {
            Some(u) => outcome.velocity = u,
            None => {
                outcome.velocity = Vector3::zeros();
                outcome.safe_stop = true;
            }
        }
        outcome
    }

    /// Fills the direction bins with the nearest point each that can bind
    /// (gap below [`static_reach`]).
    /// Returns the nearest distance of any point to `now` (the UAV's
    /// position, not the look-ahead one).
    fn screen_points(
        &mut self,
        now: &Vector3<f64>,
        position: &Vector3<f64>,
        points: &[Vector3<f64>],
    ) -> f64 {
        let s = &self.settings;
        let reach = s.point_clearance + static_reach(s.v_max, s.reaction_s, s.brake_accel);
        let reach2 = reach * reach;
        self.bins.iter_mut().for_each(|b| *b = None);
        let mut nearest2 = f64::INFINITY;
        for q in points {
            nearest2 = nearest2.min((now - q).norm_squared());
            let r = position - q;
            let d2 = r.norm_squared();
            if d2 >= reach2 || d2 < 1e-18 {
                continue;
            }
            // Bin by the direction from the point to the UAV: a pseudo-angle
            // of the azimuth (monotone in it, four linear pieces, no atan2)
            // and the sine of the elevation.
            let d = d2.sqrt();
            let k = direction_bin(&r, d);
            if self.bins[k].is_none_or(|(bd, _)| d < bd) {
                self.bins[k] = Some((d, r / d));
            }
        }
        nearest2.sqrt()
    }
}

/// The bin of direction `r` (of length `d`): azimuth by the pseudo-angle
/// `p ∈ [0, 4)` (the position along the unit diamond |x| + |y| = 1, a
/// monotone function of the angle), elevation by `z / d ∈ [−1, 1]`.
fn direction_bin(r: &Vector3<f64>, d: f64) -> usize {
    let (x, y) = (r.x, r.y);
    let l1 = x.abs() + y.abs();
    let p = if l1 < 1e-12 {
        0.0
    } else if y >= 0.0 {
        if x >= 0.0 { y / l1 } else { 1.0 - x / l1 }
    } else if x < 0.0 {
        2.0 - y / l1
    } else {
        3.0 + x / l1
    };
    let ia = ((p / 4.0) * AZIMUTH_BINS as f64) as usize;
    let ie = (((r.z / d).clamp(-1.0, 1.0) + 1.0) / 2.0 * ELEVATION_BINS as f64) as usize;
    ia.min(AZIMUTH_BINS - 1) * ELEVATION_BINS + ie.min(ELEVATION_BINS - 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vector3<f64> {
        Vector3::new(x, y, 0.0)
    }

    /// The defaults without the look-ahead: distances from where the
    /// bodies are, for exact expected values.
    fn now() -> SafetySettings {
        SafetySettings {
            lookahead_s: 0.0,
            ..SafetySettings::default()
        }
    }

    #[test]
    fn lookahead_judges_the_gap_where_the_uav_will_be() {
        let s = SafetySettings::default();
        let mut f = SafetyFilter::new(s.clone());
        // 0.9 m from a point, flying at it at 1 m/s: judged from 0.8 m.
        let o = f.filter(
            &v(0.0, 0.0),
            &v(1.0, 0.0),
            &v(1.6, 0.0),
            &[],
            &[v(0.9, 0.0)],
        );
        let g = 0.9 - 1.0 * s.lookahead_s - s.point_clearance;
        let c = closing_static(g, s.reaction_s, s.brake_accel);
        assert!((o.velocity.x - c).abs() < 1e-9, "{} vs {c}", o.velocity.x);
        assert!((o.min_point_distance - 0.9).abs() < 1e-12);
    }

    #[test]
    fn free_nominal_is_untouched() {
        let mut f = SafetyFilter::new(SafetySettings::default());
        let o = f.filter(
            &v(0.0, 0.0),
            &v(1.0, 0.0),
            &v(1.0, 0.0),
            &[],
            &[v(5.0, 0.0)],
        );
        assert!(!o.intervened && !o.safe_stop);
        assert_eq!(o.velocity, v(1.0, 0.0));
        assert!((o.min_point_distance - 5.0).abs() < 1e-12);
    }

    #[test]
    fn a_near_wall_point_slows_the_approach_to_the_barrier() {
        let s = now();
        let mut f = SafetyFilter::new(s.clone());
        // A point 0.6 m ahead: gap 0.3 m, allowed closing C_s(0.3).
        let o = f.filter(
            &v(0.0, 0.0),
            &v(1.6, 0.0),
            &v(1.6, 0.0),
            &[],
            &[v(0.6, 0.0)],
        );
        assert!(o.intervened && !o.safe_stop);
        let c = closing_static(0.3, s.reaction_s, s.brake_accel);
        assert!((o.velocity.x - c).abs() < 1e-9, "{} vs {c}", o.velocity.x);
        // Sideways motion along the wall is kept.
        let o = f.filter(
            &v(0.0, 0.0),
            &v(1.6, 1.0),
            &v(1.6, 1.0),
            &[],
            &[v(0.6, 0.0)],
        );
        assert!((o.velocity.y - 1.0).abs() < 1e-9);
    }

    #[test]
    fn formation_neighbours_flying_in_parallel_are_not_braked() {
        let mut f = SafetyFilter::new(SafetySettings::default());
        // A hexagon neighbour: 1.4 m away, 30° off the flight direction.
        let (c, sn) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let ahead = Neighbour {
            position: v(1.4 * sn, 1.4 * c),
            velocity: v(0.0, 1.6),
            inflation: 0.0,
            kind: NeighbourKind::Reciprocal,
        };
        let o = f.filter(&v(0.0, 0.0), &v(0.0, 1.6), &v(0.0, 1.6), &[ahead], &[]);
        assert!(!o.intervened);
    }

    #[test]
    fn head_on_pair_each_stops_within_half_the_gap() {
        let s = now();
        let mut f = SafetyFilter::new(s.clone());
        // Head-on at 1.6 m/s each, 1.2 m apart: gap 0.6 m, share 0.3 m.
        let other = Neighbour {
            position: v(1.2, 0.0),
            velocity: v(-1.6, 0.0),
            inflation: 0.0,
            kind: NeighbourKind::Reciprocal,
        };
        let o = f.filter(&v(0.0, 0.0), &v(1.6, 0.0), &v(1.6, 0.0), &[other], &[]);
        let c = closing_static(0.3, s.reaction_s, s.brake_accel);
        assert!(o.intervened);
        assert!((o.velocity.x - c).abs() < 1e-9, "{} vs {c}", o.velocity.x);
        // Its stopping distance fits in its half of the gap.
        assert!(c * s.reaction_s + c * c / (2.0 * s.brake_accel) <= 0.3 + 1e-9);
    }

    /// Two UAVs of a rotated formation swapping altitudes, 0.3 m apart
    /// horizontally (their bodies overlap in plan), each commanded 0.8 m/s
    /// at the other's altitude: the filters keep their centres ≥ 0.5 m
    /// apart in 3-D. With a horizontal pair normal alone the vertical
    /// closing was unbounded (0.466 m here; two met at 0.396 m in
    /// corridor-rotate).
    #[test]
    fn a_vertical_swap_keeps_the_centres_apart() {
        let s = SafetySettings::default();
        let mut fa = SafetyFilter::new(s.clone());
        let mut fb = SafetyFilter::new(s.clone());
        let (mut pa, mut pb) = (Vector3::new(0.0, 0.0, 2.0), Vector3::new(0.3, 0.0, 2.8));
        let (mut va, mut vb) = (Vector3::zeros(), Vector3::zeros());
        let dt = 0.05;
        let mut closest = f64::INFINITY;
        for _ in 0..60 {
            let nb = |p: Vector3<f64>, v: Vector3<f64>| Neighbour {
                position: p,
                velocity: v,
                inflation: 0.0,
                kind: NeighbourKind::Reciprocal,
            };
            let ua = fa.filter(&pa, &va, &Vector3::new(0.0, 0.0, 0.8), &[nb(pb, vb)], &[]);
            let ub = fb.filter(&pb, &vb, &Vector3::new(0.0, 0.0, -0.8), &[nb(pa, va)], &[]);
            // Velocities reached within one period, as a fast velocity loop.
            va = ua.velocity;
            vb = ub.velocity;
            pa += va * dt;
            pb += vb * dt;
            closest = closest.min((pa - pb).norm());
        }
        // Issue 12: centres ≥ 0.5 m apart (0.4 m is contact).
        assert!(closest >= 0.5, "centres {closest:.3} m apart");
    }

    #[test]
    fn follower_of_a_stopping_uav_brakes_before_it_of_one_flying_on() {
        let mut f = SafetyFilter::new(SafetySettings::default());
        let ahead = |vy: f64| Neighbour {
            position: v(0.0, 1.6),
            velocity: v(0.0, vy),
            inflation: 0.0,
            kind: NeighbourKind::Reciprocal,
        };
        let flying = f.filter(&v(0.0, 0.0), &v(0.0, 1.4), &v(0.0, 1.4), &[ahead(1.4)], &[]);
        assert!(!flying.intervened);
        let stopped = f.filter(&v(0.0, 0.0), &v(0.0, 1.4), &v(0.0, 1.4), &[ahead(0.0)], &[]);
        assert!(stopped.intervened && stopped.velocity.y < 1.3);
    }

    #[test]
    fn squeezed_between_two_passive_uavs_is_a_safe_stop() {
        let mut f = SafetyFilter::new(SafetySettings::default());
        let at = |x: f64, vx: f64| Neighbour {
            position: v(x, 0.0),
            velocity: v(vx, 0.0),
            inflation: 0.0,
            kind: NeighbourKind::Passive,
        };
        // Both 0.4 m away (inside 0.5) and closing: no velocity escapes both.
        let o = f.filter(
            &v(0.0, 0.0),
            &v(0.0, 0.0),
            &v(0.0, 1.0),
            &[at(0.4, -1.0), at(-0.4, 1.0)],
            &[],
        );
        assert!(o.safe_stop);
        assert_eq!(o.velocity, Vector3::zeros());
    }

    #[test]
    fn inside_a_passive_uavs_disc_the_way_out_stays_feasible() {
        let mut f = SafetyFilter::new(now());
        // 0.9 m from a dropped UAV whose disc (0.5 m + 0.8 m of failsafe
        // reach) holds this one: get out, at most at half the speed bound.
        let dropped = Neighbour {
            position: v(0.9, 0.0),
            velocity: v(0.0, 0.0),
            inflation: 0.8,
            kind: NeighbourKind::Passive,
        };
        let o = f.filter(&v(0.0, 0.0), &v(0.0, 0.0), &v(1.0, 0.0), &[dropped], &[]);
        assert!(o.intervened && !o.safe_stop);
        assert!((o.velocity.x + 0.8).abs() < 1e-9, "{:?}", o.velocity);
    }

    #[test]
    fn direction_bins_follow_the_azimuth_around_the_circle() {
        let mut last = None;
        for k in 0..720 {
            let a = std::f64::consts::TAU * k as f64 / 720.0;
            let b = direction_bin(&Vector3::new(a.cos(), a.sin(), 0.0), 1.0) / ELEVATION_BINS;
            if let Some(l) = last {
                assert!(b == l || b == l + 1, "bin {l} → {b} at {a}");
            }
            last = Some(b);
        }
        assert_eq!(last, Some(AZIMUTH_BINS - 1));
    }

    #[test]
    fn far_points_are_screened_out() {
        let mut f = SafetyFilter::new(SafetySettings::default());
        let pts: Vec<Vector3<f64>> = (0..1000).map(|i| v(3.0 + i as f64 * 0.01, 0.0)).collect();
        let o = f.filter(&v(0.0, 0.0), &v(1.0, 0.0), &v(1.0, 0.0), &[], &pts);
        assert_eq!(o.constraints, 2); // the two vertical speed bounds
    }
}
