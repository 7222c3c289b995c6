//! The guide path: A* over the [`CoarseMap`] (8-connected, octile
//! heuristic), and the aim point the heading cost turns to.
//!
//! Cost of a move of length `ℓ` into a cell: `ℓ · (1 + trap_cost·[trap] +
//! grown_cost·[grown])`, where *grown* cells are within `clearance` of an
//! occupied cell. Occupied cells are never entered (the start cell
//! excepted). With `grown_cost = ∞` the grown cells are walls too: the
//! search then answers whether a body of radius `clearance` has a way
//! through (the campaign's check of a random world). A diagonal move needs
//! both cells beside it free of occupation, so the path does not slip
//! between two occupied cells touching at a corner.
//!
//! Ties are broken by cell index, so the same map gives the same path on
//! every member, whatever order its data came in.

use super::map::CoarseMap;
use nalgebra::Vector2;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Settings of [`CoarseMap::search`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchSettings {
    /// Radius kept clear of occupied cells (m).
    pub clearance: f64,
    /// Extra cost factor inside the clearance; `∞` forbids it.
    pub grown_cost: f64,
    /// Extra cost factor of a trap cell.
    pub trap_cost: f64,
    /// Discount in `[0, 1)` of the cells of the previous guide path: the
    /// way once chosen is kept unless another is clearly shorter (without
    /// it, two equal ways round an obstacle swap as the map grows, and the
    /// group turns back and forth between them).
    pub commit: f64,
}

impl Default for SearchSettings {
    fn default() -> Self {
        Self {
            clearance: 1.0,
            grown_cost: 20.0,
            trap_cost: 4.0,
            commit: 0.3,
        }
    }
}

/// A path over the map from the start's cell to the goal's cell.
#[derive(Clone, Debug, PartialEq)]
pub struct GuidePath {
    /// The cells, start first.
    pub cells: Vec<(usize, usize)>,
    /// The path's cost (m, weighted).
    pub cost: f64,
    /// The path's length from the start to the goal cell's centre (m).
    pub length: f64,
}

#[derive(PartialEq)]
struct Open {
    f: f64,
    k: usize,
}
impl Eq for Open {}
impl Ord for Open {
    fn cmp(&self, o: &Self) -> Ordering {
        // BinaryHeap is a max-heap: the smallest f (then index) first.
        o.f.total_cmp(&self.f).then(o.k.cmp(&self.k))
    }
}
impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

const MOVES: [(isize, isize); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

impl CoarseMap {
    /// The cheapest path from `start` to `goal` (see the module
    /// documentation), or `None` when either is outside the map, the goal
    /// is occupied (or grown, with `grown_cost = ∞`), or no path exists.
    pub fn search(
        &self,
        start: &Vector2<f64>,
        goal: &Vector2<f64>,
        s: &SearchSettings,
    ) -> Option<GuidePath> {
        self.search_from(start, goal, s, None)
    }

    /// [`CoarseMap::search`] with the cells of `previous` discounted by
    /// [`SearchSettings::commit`].
    pub fn search_from(
        &self,
        start: &Vector2<f64>,
        goal: &Vector2<f64>,
        s: &SearchSettings,
        previous: Option<&GuidePath>,
    ) -> Option<GuidePath> {
        self.search_through(&self.grown(s.clearance), start, goal, s, previous)
    }

    /// [`CoarseMap::search_from`] over `grown`, the layer
    /// [`CoarseMap::grown`] gives for `s.clearance` (for a caller that
    /// needs the layer itself too); `None` when it is not of this map.
    pub fn search_through(
        &self,
        grown: &[bool],
        start: &Vector2<f64>,
        goal: &Vector2<f64>,
        s: &SearchSettings,
        previous: Option<&GuidePath>,
    ) -> Option<GuidePath> {
        let (s0, g0) = (self.cell_of(start)?, self.cell_of(goal)?);
        let (nx, ny) = self.dims();
        if grown.len() != nx * ny {
            return None;
        }
        let (gi, gk) = (g0, self.index(g0));
        let wall = |k: usize| self.is_occupied((k % nx, k / nx));
        let forbidden = |k: usize| wall(k) || (grown[k] && s.grown_cost.is_infinite());
        if forbidden(gk) {
            return None;
        }
        let commit = if s.commit.is_finite() {
            s.commit.clamp(0.0, 0.9)
        } else {
            0.0
        };
        let mut favoured = vec![false; nx * ny];
        for c in previous.iter().flat_map(|p| p.cells.iter()) {
            if c.0 < nx && c.1 < ny {
                favoured[self.index(*c)] = true;
            }
        }
        let weight = |k: usize| {
            let c = (k % nx, k / nx);
            let mut w = if favoured[k] { 1.0 - commit } else { 1.0 };
            if grown[k] {
                w += s.grown_cost;
            }
            if self.is_trap(c) {
                w += s.trap_cost.max(0.0);
            }
            w
        };
        let h = |(i, j): (usize, usize)| {
            let dx = i.abs_diff(gi.0) as f64;
            let dy = j.abs_diff(gi.1) as f64;
            // Scaled by the smallest weight, so that it never overestimates.
            (dx.max(dy) + (std::f64::consts::SQRT_2 - 1.0) * dx.min(dy))
                * self.cell()
                * (1.0 - commit)
        };
        let n = nx * ny;
        let mut g = vec![f64::INFINITY; n];
        let mut from = vec![usize::MAX; n];
        let mut closed = vec![false; n];
        let sk = self.index(s0);
        g[sk] = 0.0;
        let mut open = BinaryHeap::new();
        open.push(Open { f: h(s0), k: sk });
        while let Some(Open { k, .. }) = open.pop() {
            if closed[k] {
                continue;
            }
            closed[k] = true;
            if k == gk {
                let mut cells = vec![(k % nx, k / nx)];
                let mut c = k;
                while from[c] != usize::MAX {
                    c = from[c];
                    cells.push((c % nx, c / nx));
                }
                cells.reverse();
                let length = cells
                    .windows(2)
                    .map(|w| (self.center(w[1]) - self.center(w[0])).norm())
                    .sum();
                return Some(GuidePath {
                    cells,
                    cost: g[gk],
                    length,
                });
            }
            let (i, j) = ((k % nx) as isize, (k / nx) as isize);
            for (di, dj) in MOVES {
                let (a, b) = (i + di, j + dj);
                if a < 0 || b < 0 || a >= nx as isize || b >= ny as isize {
                    continue;
                }
                let q = b as usize * nx + a as usize;
                if closed[q] || forbidden(q) {
                    continue;
                }
                if di != 0 && dj != 0 {
                    let side1 = j as usize * nx + a as usize;
                    let side2 = b as usize * nx + i as usize;
                    if forbidden(side1) || forbidden(side2) {
                        continue;
                    }
                }
                let len = if di != 0 && dj != 0 {
                    std::f64::consts::SQRT_2
                } else {
                    1.0
                } * self.cell();
                let cost = g[k] + len * weight(q);
                if cost < g[q] {
                    g[q] = cost;
                    from[q] = k;
                    open.push(Open {
                        f: cost + h((a as usize, b as usize)),
                        k: q,
                    });
                }
            }
        }
        None
    }

    /// Whether the segment `a → b` crosses no cell of `blocked` (a layer
    /// from [`CoarseMap::grown`]), sampled every quarter cell. Cells of
    /// `blocked` that hold `a` and the run of blocked cells the segment
    /// starts in are ignored: a group already close to a wall may leave it.
    pub fn line_clear(&self, blocked: &[bool], a: &Vector2<f64>, b: &Vector2<f64>) -> bool {
        let len = (b - a).norm();
        let n = (len / (self.cell() / 4.0)).ceil().max(1.0) as usize;
        let mut leaving = true;
        for s in 0..=n {
            let q = a + (b - a) * (s as f64 / n as f64);
            let Some(c) = self.cell_of(&q) else {
                return false;
            };
            let blocked_here = blocked[self.index(c)];
            if leaving && blocked_here && !self.is_occupied(c) {
                continue;
            }
            leaving = false;
            if blocked_here {
                return false;
            }
        }
        true
    }

    /// The aim point on `path` for a group at `from`: the centre of the
    /// farthest path cell within `lookahead` (m, along the path) that is in
    /// line of sight past the cells grown by `clearance`. When that is
    /// nearer than `min_ahead` along the path (the group is among grown
    /// cells, or the path bends at once), the path cell `min_ahead` along
    /// it: the aim only sets the direction α of eq. 3-4, whose obstacle
    /// costs keep the heading clear, and an aim next to the centre would
    /// leave the group where it is. A one-cell path aims at its cell.
    pub fn aim(
        &self,
        path: &GuidePath,
        from: &Vector2<f64>,
        lookahead: f64,
        clearance: f64,
        min_ahead: f64,
    ) -> Vector2<f64> {
        let blocked = self.grown(clearance);
        let mut along = 0.0;
        let mut sighted: Option<(f64, Vector2<f64>)> = None;
        let mut ahead: Option<Vector2<f64>> = None;
        let mut last = self.center(path.cells[0]);
        for w in path.cells.windows(2) {
            let q = self.center(w[1]);
            along += (q - self.center(w[0])).norm();
            last = q;
            if along > lookahead {
                break;
            }
            if ahead.is_none() && along >= min_ahead {
                ahead = Some(q);
            }
            if self.line_clear(&blocked, from, &q) {
                sighted = Some((along, q));
            }
        }
        match sighted {
            Some((d, q)) if d >= min_ahead => q,
            _ => ahead.unwrap_or(last),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open(w: f64, h: f64) -> CoarseMap {
        CoarseMap::new(Vector2::zeros(), Vector2::new(w, h), 0.5).unwrap()
    }

    fn length(m: &CoarseMap, p: &GuidePath) -> f64 {
        p.cells
            .windows(2)
            .map(|w| (m.center(w[1]) - m.center(w[0])).norm())
            .sum()
    }

    #[test]
    fn an_open_map_gives_the_straight_way() {
        let m = open(10.0, 10.0);
        let p = m
            .search(
                &Vector2::new(1.0, 1.0),
                &Vector2::new(9.0, 1.0),
                &SearchSettings::default(),
            )
            .unwrap();
        assert_eq!(p.cells.first(), Some(&(2, 2)));
        assert_eq!(p.cells.last(), Some(&(18, 2)));
        assert!((length(&m, &p) - 8.0).abs() < 1e-9);
        assert!(p.cells.iter().all(|c| c.1 == 2));
    }

    /// A wall across x = 5 from y = 0 to y = 8: the way goes over its top.
    fn walled() -> CoarseMap {
        let mut m = open(10.0, 10.0);
        m.occupy_rect(&Vector2::new(5.0, 4.0), &Vector2::new(0.4, 8.0), 0.0);
        m
    }

    #[test]
    fn a_wall_is_gone_around_with_clearance() {
        let m = walled();
        let s = SearchSettings {
            clearance: 0.6,
            grown_cost: f64::INFINITY,
            trap_cost: 0.0,
            commit: 0.0,
        };
        let p = m
            .search(&Vector2::new(2.0, 2.0), &Vector2::new(8.0, 2.0), &s)
            .unwrap();
        // It passes above the wall's end (y ≤ 8 + the wall's cells),
        // never through an occupied or grown cell.
        let grown = m.grown(0.6);
        assert!(p.cells.iter().all(|c| !grown[m.index(*c)]));
        assert!(p.cells.iter().any(|c| m.center(*c).y > 8.5));
        // A wider body has no way: the gap above the wall is 1.5 m.
        let wide = SearchSettings {
            clearance: 1.6,
            ..s
        };
        assert_eq!(
            m.search(&Vector2::new(2.0, 2.0), &Vector2::new(8.0, 2.0), &wide),
            None
        );
        // Soft clearance: the way exists, through the grown cells.
        let soft = SearchSettings {
            grown_cost: 20.0,
            ..wide
        };
        assert!(
            m.search(&Vector2::new(2.0, 2.0), &Vector2::new(8.0, 2.0), &soft)
                .is_some()
        );
        // Outside the map: no path.
        assert_eq!(
            m.search(&Vector2::new(-1.0, 2.0), &Vector2::new(8.0, 2.0), &s),
            None
        );
    }

    #[test]
    fn the_aim_is_the_farthest_point_in_sight() {
        let m = walled();
        let s = SearchSettings {
            clearance: 0.6,
            grown_cost: f64::INFINITY,
            trap_cost: 0.0,
            commit: 0.0,
        };
        let from = Vector2::new(2.0, 2.0);
        let p = m.search(&from, &Vector2::new(8.0, 2.0), &s).unwrap();
        let aim = m.aim(&p, &from, 6.0, 0.6, 1.0);
        // In sight of (2, 2), past the grown wall, on the way up.
        assert!(m.line_clear(&m.grown(0.6), &from, &aim));
        assert!(aim.y > 2.5 && aim.x < 5.0, "{aim}");
        // Within the lookahead.
        assert!((aim - from).norm() <= 6.0);
        // A short lookahead gives a nearer point.
        let near = m.aim(&p, &from, 2.0, 0.6, 1.0);
        assert!((near - from).norm() <= 2.0 + 0.36 && (aim - from).norm() > 2.0);
        // Nothing in sight far enough: the path cell `min_ahead` along.
        let along = |q: Vector2<f64>| {
            let k = p
                .cells
                .iter()
                .position(|c| m.center(*c) == q)
                .expect("on the path");
            length(
                &m,
                &GuidePath {
                    cells: p.cells[..=k].to_vec(),
                    ..p.clone()
                },
            )
        };
        let far = m.aim(&p, &from, 12.0, 0.6, 9.0);
        assert!(
            along(far) >= 9.0 && along(far) < 9.0 + 0.75,
            "{}",
            along(far)
        );
        assert!(along(aim) < 9.0);
    }

    #[test]
    fn traps_are_avoided_not_forbidden() {
        // A trap across the straight way from (1, 2) to (9, 2), x 4..6,
        // y 0..6; the way above it (y > 6) is longer.
        let mut m = open(10.0, 10.0);
        let region = crate::region::Polytope::from_box(
            &nalgebra::Vector3::new(4.0, 0.0, 0.0),
            &nalgebra::Vector3::new(6.0, 6.0, 3.0),
        );
        m.visit_region(&region, &nalgebra::Vector3::new(5.0, 3.0, 1.0), 5.0, 1);
        let (from, to) = (Vector2::new(1.0, 2.0), Vector2::new(9.0, 2.0));
        let s = SearchSettings::default();
        let straight = m.search(&from, &to, &s).unwrap();
        assert!(straight.cells.iter().all(|c| c.1 == 4));
        m.mark_traps(1);
        let p = m.search(&from, &to, &s).unwrap();
        assert!(p.cells.iter().all(|c| !m.is_trap(*c)));
        assert!(p.cells.iter().any(|c| m.center(*c).y > 6.0));
        // Walled in on both sides of the trap, the way goes through it.
        m.occupy_rect(&Vector2::new(5.0, 8.0), &Vector2::new(2.0, 4.0), 0.0);
        let p = m.search(&from, &to, &s).unwrap();
        assert!(p.cells.iter().any(|c| m.is_trap(*c)));
    }

    #[test]
    fn the_way_once_chosen_is_kept() {
        // A disk in the middle: round it left or right, the same length.
        let mut m = open(10.0, 10.0);
        m.occupy_disk(&Vector2::new(5.0, 5.0), 1.5);
        let (from, to) = (Vector2::new(5.0, 1.0), Vector2::new(5.0, 9.0));
        let s = SearchSettings::default();
        let first = m.search(&from, &to, &s).unwrap();
        let side = |p: &GuidePath| {
            p.cells
                .iter()
                .map(|c| m.center(*c).x - 5.0)
                .sum::<f64>()
                .signum()
        };
        // The mirror image of the first path as the previous one: kept.
        let mirror = GuidePath {
            cells: first.cells.iter().map(|&(i, j)| (19 - i, j)).collect(),
            ..first.clone()
        };
        let kept = m.search_from(&from, &to, &s, Some(&mirror)).unwrap();
        assert_eq!(side(&kept), side(&mirror));
        assert_ne!(side(&kept), side(&first));
        assert!(
            kept.length < 1.2 * first.length,
            "{} {}",
            kept.length,
            first.length
        );
        // Without the discount it goes the first way again.
        let free = SearchSettings { commit: 0.0, ..s };
        let again = m.search_from(&from, &to, &free, Some(&mirror)).unwrap();
        assert_eq!(side(&again), side(&first));
        assert!((again.length - first.length).abs() < 1e-9);
    }

    #[test]
    fn the_same_map_in_any_order_gives_the_same_path() {
        // Equivalent input in a different order: the same cells occupied.
        let disks = [
            (3.0, 3.0, 0.7),
            (6.0, 6.5, 1.0),
            (7.5, 2.0, 0.5),
            (4.0, 7.0, 0.4),
        ];
        let mut a = open(10.0, 10.0);
        for (x, y, r) in disks {
            a.occupy_disk(&Vector2::new(x, y), r);
        }
        let mut b = open(10.0, 10.0);
        for (x, y, r) in disks.iter().rev() {
            b.occupy_disk(&Vector2::new(*x, *y), *r);
        }
        assert_eq!(a, b);
        let s = SearchSettings::default();
        let pa = a
            .search(&Vector2::new(0.5, 0.5), &Vector2::new(9.5, 9.5), &s)
            .unwrap();
        let pb = b
            .search(&Vector2::new(0.5, 0.5), &Vector2::new(9.5, 9.5), &s)
            .unwrap();
        assert_eq!(pa, pb);
        assert_eq!(pa.cost.to_bits(), pb.cost.to_bits());
    }
}
