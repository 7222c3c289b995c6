//! Lidar scan pre-processing: which points are obstacles and which are the
//! swarm's own bodies.
//!
//! A point is an obstacle when it is farther than `clearance` from every
//! member's body segment `(last position, last target)` (the own body
//! included). Testing every point against every member is
//! O(points × members): at 48 UAVs, 15 % of an agent's CPU in flight
//! (perf, open field), at every setpoint tick. A point within `clearance`
//! of a segment lies in the segment's bounding box grown by `clearance`,
//! so the segments are binned by those boxes in a grid of horizontal
//! cells and each point is tested only against the segments of its own
//! cell: the same points, for a few tests each.

use std::ops::Range;

use formation::nalgebra::Vector3;
use formation::segment::point_segment_distance as segment_distance;

/// Cells a segment may cover before it is tested against every point
/// instead (a segment far longer than a tick's flight, or not finite).
const MAX_CELLS: i64 = 64;

/// Scan points (world frame) farther than `clearance` from every member
/// body segment `(last position, last target)` (own body included).
pub fn obstacle_points(
    scan: &[[f32; 3]],
    members: &[(Vector3<f64>, Vector3<f64>)],
    clearance: f64,
) -> Vec<Vector3<f64>> {
    let bins = Bins::new(members, clearance);
    scan.iter()
        .map(|p| Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .filter(|p| {
            bins.near(p)
                .all(|k| segment_distance(p, &members[k].0, &members[k].1) > clearance)
        })
        .collect()
}

/// The members' segments by horizontal cell of side `side`: `(cell,
/// member)` pairs sorted by cell, and the members to test everywhere.
struct Bins {
    side: f64,
    by_cell: Vec<((i64, i64), usize)>,
    everywhere: Vec<usize>,
}

impl Bins {
    fn new(members: &[(Vector3<f64>, Vector3<f64>)], clearance: f64) -> Self {
        // Without a usable clearance (negative, NaN) every segment is
        // tested, as the definition says.
        let usable = clearance.is_finite() && clearance >= 0.0;
        let side = (2.0 * clearance).max(0.5);
        let mut by_cell = Vec::new();
        let mut everywhere = Vec::new();
        for (k, (a, b)) in members.iter().enumerate() {
            let lo = |i: usize| ((a[i].min(b[i]) - clearance) / side).floor();
            let hi = |i: usize| ((a[i].max(b[i]) + clearance) / side).floor();
            let (x, y) = (lo(0)..=hi(0), lo(1)..=hi(1));
            // (`min`/`max` drop a NaN: the coordinates themselves must
            // be finite, as a NaN distance removes every point.)
            let finite = a.iter().chain(b.iter()).all(|v| v.is_finite())
                && [*x.start(), *x.end(), *y.start(), *y.end()]
                    .iter()
                    .all(|v| v.abs() < 1e15);
            let cells = if finite {
                (x.end() - x.start() + 1.0) * (y.end() - y.start() + 1.0)
            } else {
                f64::INFINITY
            };
            if !usable || cells > MAX_CELLS as f64 {
                everywhere.push(k);
                continue;
            }
            for cx in *x.start() as i64..=*x.end() as i64 {
                for cy in *y.start() as i64..=*y.end() as i64 {
                    by_cell.push(((cx, cy), k));
                }
            }
        }
        by_cell.sort_unstable();
        Self {
            side,
            by_cell,
            everywhere,
        }
    }

    /// The members a point `p` may be within `clearance` of.
    fn near(&self, p: &Vector3<f64>) -> impl Iterator<Item = usize> + '_ {
        let cell = (
            (p[0] / self.side).floor() as i64,
            (p[1] / self.side).floor() as i64,
        );
        self.everywhere
            .iter()
            .copied()
            .chain(self.by_cell[self.range(cell)].iter().map(|&(_, k)| k))
    }

    fn range(&self, cell: (i64, i64)) -> Range<usize> {
        let from = self.by_cell.partition_point(|&(c, _)| c < cell);
        let to = from + self.by_cell[from..].partition_point(|&(c, _)| c == cell);
        from..to
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn member_bodies_are_removed_others_kept() {
        let scan = [
            [1.0, 0.0, 0.0],
            [1.25, 0.0, 0.0],
            [3.0, 0.0, 0.0],
            [f32::NAN, 0.0, 0.0],
            [2.0, 0.25, 0.0],
        ];
        let at = Vector3::new(1.0, 0.1, 0.0);
        let kept = obstacle_points(&scan, &[(at, at)], 0.35);
        assert_eq!(
            kept,
            vec![Vector3::new(3.0, 0.0, 0.0), Vector3::new(2.0, 0.25, 0.0)]
        );
        // A member moving from (1, 0.1) to (2, 0.1) may be anywhere on the way.
        let kept = obstacle_points(&scan, &[(at, Vector3::new(2.0, 0.1, 0.0))], 0.35);
        assert_eq!(kept, vec![Vector3::new(3.0, 0.0, 0.0)]);
        assert_eq!(obstacle_points(&scan, &[], 0.35).len(), 4);
    }

    #[test]
    fn the_grid_keeps_exactly_the_points_every_segment_test_keeps() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(48);
        for case in 0..200 {
            let n = rng.random_range(0..60);
            let spread = rng.random_range(1.0..30.0);
            let mut members: Vec<(Vector3<f64>, Vector3<f64>)> = (0..n)
                .map(|_| {
                    let a = Vector3::from_fn(|_, _| rng.random_range(-spread..spread));
                    let step = Vector3::from_fn(|_, _| rng.random_range(-1.5..1.5));
                    (a, a + step)
                })
                .collect();
            // Now and then a very long segment, one across a cell border
            // at negative coordinates, or one that is not finite.
            if case % 7 == 0 && n > 0 {
                members[0].1 = members[0].0 + Vector3::new(80.0, -60.0, 0.0);
            }
            if case % 11 == 0 {
                members.push((
                    Vector3::new(-0.01, -0.49, 1.0),
                    Vector3::new(0.01, -0.51, 1.0),
                ));
            }
            if case % 13 == 0 {
                members.push((Vector3::new(f64::NAN, 0.0, 0.0), Vector3::zeros()));
            }
            // Points anywhere, and points around the segments (within and
            // just beyond the clearances tried).
            let mut scan: Vec<[f32; 3]> = (0..300)
                .map(|_| [0, 1, 2].map(|_| rng.random_range(-spread..spread) as f32))
                .collect();
            for _ in 0..300.min(40 * members.len()) {
                let (a, b) = members[rng.random_range(0..members.len())];
                let on = a + (b - a) * rng.random_range(0.0..1.0);
                let off = Vector3::from_fn(|_, _| rng.random_range(-1.2..1.2));
                scan.push([0, 1, 2].map(|i| (on[i] + off[i]) as f32));
            }
            for clearance in [0.0, 0.3, rng.random_range(0.0..2.5), -1.0, f64::NAN] {
                let all: Vec<Vector3<f64>> = scan
                    .iter()
                    .map(|p| Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
                    .filter(|p| p.iter().all(|v| v.is_finite()))
                    .filter(|p| {
                        members
                            .iter()
                            .all(|(a, b)| segment_distance(p, a, b) > clearance)
                    })
                    .collect();
                assert_eq!(
                    obstacle_points(&scan, &members, clearance),
                    all,
                    "case {case}, clearance {clearance}"
                );
            }
        }
    }
}
