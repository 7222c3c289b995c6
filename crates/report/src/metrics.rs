//! Metrics of chapters 4 and 5 computed from the flight log, and the
//! margins and heading changes of a flight recomputed from its files
//! (`trajectory.csv`, `world.json`, `steps.csv`) for `launcher campaign`.

use crate::events::AgentStep;
use crate::files::Sample;
use config::WorldSpec;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// `{mean, median, p99, max}` of a sample set (DESIGN §8 timing fields,
/// plus the median the speed goals are stated in).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Arithmetic mean.
    pub mean: f64,
    /// Median (nearest rank; absent in files written before it was added).
    #[serde(default)]
    pub median: f64,
    /// 99th percentile (nearest rank).
    pub p99: f64,
    /// Maximum.
    pub max: f64,
}

impl Stats {
    /// Stats of `values` (non-finite values ignored; all zero when empty).
    pub fn of(values: &[f64]) -> Self {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return Self::default();
        }
        v.sort_by(f64::total_cmp);
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        Self {
            mean,
            median: percentile_sorted(&v, 0.5),
            p99: percentile_sorted(&v, 0.99),
            max: v[v.len() - 1],
        }
    }
}

/// Nearest-rank percentile `q ∈ [0, 1]` of sorted, non-empty `v`.
pub fn percentile_sorted(v: &[f64], q: f64) -> f64 {
    let rank = (q * v.len() as f64).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

/// Median of `values` (NaN-free), 0 when empty.
pub fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    percentile_sorted(&v, 0.5)
}

/// Length of a polyline (m).
pub fn path_length(points: &[[f64; 3]]) -> f64 {
    points
        .windows(2)
        .map(|w| {
            ((w[1][0] - w[0][0]).powi(2)
                + (w[1][1] - w[0][1]).powi(2)
                + (w[1][2] - w[0][2]).powi(2))
            .sqrt()
        })
        .sum()
}

/// Distance of `p` from the line through `a` and `b` in the XY plane (m):
/// the lateral deviation of chapter 5's δ_t.
pub fn lateral_deviation(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = (dx * dx + dy * dy).sqrt();
    if len < 1e-12 {
        return ((p[0] - a[0]).powi(2) + (p[1] - a[1]).powi(2)).sqrt();
    }
    ((p[0] - a[0]) * dy - (p[1] - a[1]) * dx).abs() / len
}

/// Chapter 5's per-step averages: δ_t (lateral deviation of the formation
/// centre from the start–goal line), δ_s (|s − s_pref|), δ_r (|θ|), each
/// averaged over the (group, step) rows given as `(centre, size, rotation)`.
pub fn deltas(
    rows: &[([f64; 3], f64, f64)],
    start: [f64; 3],
    goal: [f64; 3],
    s_pref: f64,
) -> (f64, f64, f64) {
    if rows.is_empty() {
        return (0.0, 0.0, 0.0);
    }
    let n = rows.len() as f64;
    let dt = rows
        .iter()
        .map(|(c, _, _)| lateral_deviation(*c, start, goal))
        .sum::<f64>()
        / n;
    let ds = rows.iter().map(|(_, s, _)| (s - s_pref).abs()).sum::<f64>() / n;
    let dr = rows.iter().map(|(_, _, r)| r.abs()).sum::<f64>() / n;
    (dt, ds, dr)
}

/// A flight's margins recomputed from `trajectory.csv` and `world.json`
/// (not from what the simulator reported in `summary.json`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Margins {
    /// Smallest distance between two UAV centres at one trajectory sample
    /// (m); `None` with fewer than two UAVs.
    pub separation_m: Option<f64>,
    /// Smallest distance from a UAV body (a sphere of the world's
    /// `vehicle_radius` around its centre) to an obstacle's surface (m);
    /// negative when a body reaches into an obstacle (down to −radius, a
    /// centre on the surface or inside); `None` without obstacles.
    pub clearance_m: Option<f64>,
}

/// The [`Margins`] of `trajectory` (per UAV id, as
/// [`crate::files::read_trajectory`] gives it) in `world`. UAVs are
/// compared at samples of the same time stamp (to the microsecond).
pub fn margins(world: &WorldSpec, trajectory: &[Vec<Sample>]) -> Margins {
    let ground = world.min[2];
    let r = world.vehicle_radius;
    let mut at: BTreeMap<i64, Vec<[f64; 3]>> = BTreeMap::new();
    let mut clearance: Option<f64> = None;
    for &(t, p) in trajectory.iter().flatten() {
        for o in &world.obstacles {
            let d = o.distance(ground, p) - r;
            clearance = Some(clearance.map_or(d, |c| c.min(d)));
        }
        at.entry((t * 1e6).round() as i64).or_default().push(p);
    }
    let mut separation: Option<f64> = None;
    for ps in at.values() {
        for (i, p) in ps.iter().enumerate() {
            for q in &ps[i + 1..] {
                let d = distance(p, q);
                separation = Some(separation.map_or(d, |s| s.min(d)));
            }
        }
    }
    Margins {
        separation_m: separation,
        clearance_m: clearance,
    }
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt()
}

/// `a − b` wrapped into (−180°, 180°].
pub fn wrap_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    if d > 180.0 { d - 360.0 } else { d }
}

/// The heading change per step (deg, ≥ 0) of the (group, step) rows of
/// `steps.csv` ([`crate::run::RunData::group_rows`]): for every group that
/// has an agreed heading at step k and at step k + 1, |θ(k+1) − θ(k)|
/// wrapped to [0°, 180°]. A step in which the group held (no heading) or
/// did not exist breaks the chain; the first step has no change.
pub fn heading_changes(rows: &[&AgentStep]) -> Vec<f64> {
    let mut last: BTreeMap<u32, (u64, f64)> = BTreeMap::new();
    let mut sorted: Vec<&&AgentStep> = rows.iter().collect();
    sorted.sort_by_key(|r| (r.step, r.group));
    let mut out = Vec::new();
    for r in sorted {
        match r.heading_deg {
            Some(h) => {
                if let Some(&(step, prev)) = last.get(&r.group)
                    && step + 1 == r.step
                {
                    out.push(wrap_deg(h, prev).abs());
                }
                last.insert(r.group, (r.step, h));
            }
            None => {
                last.remove(&r.group);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_of_one_to_hundred() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        let s = Stats::of(&v);
        assert_eq!(s.mean, 50.5);
        assert_eq!(s.p99, 99.0);
        assert_eq!(s.max, 100.0);
        assert_eq!(median(&v), 50.0);
        assert_eq!(s.median, 50.0);
        assert_eq!(Stats::of(&[]), Stats::default());
    }

    #[test]
    fn path_and_deviation() {
        assert_eq!(
            path_length(&[[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [3.0, 4.0, 2.0]]),
            7.0
        );
        assert_eq!(
            lateral_deviation([3.0, 7.0, 1.0], [0.0, 0.0, 0.0], [0.0, 10.0, 0.0]),
            3.0
        );
        let (dt, ds, dr) = deltas(
            &[([1.0, 5.0, 0.0], 1.2, -0.2), ([-3.0, 6.0, 0.0], 1.4, 0.0)],
            [0.0, 0.0, 0.0],
            [0.0, 9.0, 0.0],
            1.4,
        );
        assert!((dt - 2.0).abs() < 1e-12 && (ds - 0.1).abs() < 1e-12 && (dr - 0.1).abs() < 1e-12);
    }

    fn step(group: u32, step: u64, heading: Option<f64>) -> AgentStep {
        serde_json::from_value(serde_json::json!({
            "id": group, "step": step, "t": 0.1 * step as f64, "group": group,
            "members": [group], "split": false, "heading_deg": heading,
            "waypoint": [0.0, 0.0, 1.0], "size": 1.0, "rotation": 0.0,
            "shape": "polygon", "hyperplanes": 6, "planning_ms": 1.0,
            "step_wall_ms": 2.0, "round_us": [], "disagreements": 0,
            "events": [], "target": [0.0, 0.0, 1.0]
        }))
        .unwrap()
    }

    #[test]
    fn heading_changes_wrap_and_follow_each_group() {
        assert_eq!(wrap_deg(10.0, 350.0), 20.0);
        assert_eq!(wrap_deg(350.0, 10.0), -20.0);
        assert_eq!(wrap_deg(-170.0, 170.0), 20.0);
        assert_eq!(wrap_deg(0.0, 180.0), 180.0);
        let rows = [
            step(0, 1, Some(80.0)),
            step(0, 2, Some(100.0)),
            // Group 3 from step 2 on; its first step has no change.
            step(3, 2, Some(-170.0)),
            step(3, 3, Some(170.0)),
            step(0, 3, None),
            // After a hold the chain starts again.
            step(0, 4, Some(10.0)),
            step(0, 5, Some(355.0)),
            // A gap of a step is no change either.
            step(3, 5, Some(0.0)),
        ];
        let refs: Vec<&AgentStep> = rows.iter().collect();
        let mut got = heading_changes(&refs);
        got.sort_by(f64::total_cmp);
        assert_eq!(got, vec![15.0, 20.0, 20.0]);
    }

    #[test]
    fn margins_from_samples_of_the_same_time() {
        let world = WorldSpec {
            min: [0.0, 0.0, 0.0],
            max: [10.0, 10.0, 4.0],
            ground: true,
            obstacles: vec![config::Obstacle::Cylinder {
                center: [5.0, 5.0],
                radius: 1.0,
                height: 4.0,
            }],
            vehicle_radius: 0.2,
        };
        // UAV 0 passes 1.5 m from the axis (body 0.3 m from the surface);
        // UAV 1 is 3 m from UAV 0 at t = 0 and 0.5 m at t = 1; at t = 2
        // only UAV 0 has a sample, 0.1 m from UAV 1's position at t = 1.
        let traj = vec![
            vec![
                (0.0, [0.0, 0.0, 1.0]),
                (1.0, [3.5, 5.0, 1.0]),
                (2.0, [3.5, 5.4, 1.0]),
            ],
            vec![(0.0, [3.0, 0.0, 1.0]), (1.0, [3.5, 5.5, 1.0])],
        ];
        let m = margins(&world, &traj);
        assert!((m.separation_m.unwrap() - 0.5).abs() < 1e-12, "{m:?}");
        assert!((m.clearance_m.unwrap() - 0.3).abs() < 1e-12, "{m:?}");
        // Inside the trunk: the body reaches in by its radius.
        let m = margins(&world, &[vec![(0.0, [5.0, 5.0, 1.0])]]);
        assert_eq!(m.separation_m, None);
        assert!((m.clearance_m.unwrap() + 0.2).abs() < 1e-12);
        let empty = WorldSpec {
            obstacles: vec![],
            ..world
        };
        assert_eq!(margins(&empty, &traj).clearance_m, None);
    }
}
