//! The coarse map: an occupancy grid over the world's XY plane.
//!
//! Cell `(i, j)` covers `[min.x + i·c, min.x + (i+1)·c) × [min.y + j·c, …)`
//! for the cell size `c`. A cell is *occupied* when an obstacle was seen in
//! it, *visited* when an agreed region covered it (with the step), and a
//! *trap* when it was visited while the group made no progress (a dead end
//! the group backed out of, [`CoarseMap::mark_traps`]). Cells never seen are
//! free: the search is optimistic, as a robot exploring must be.

use crate::direction::DirectionParams;
use crate::region::Polytope;
use nalgebra::{Vector2, Vector3};
use thiserror::Error;

/// The most cells a map may have (a 2 km × 2 km world at 1 m cells).
pub const MAX_CELLS: usize = 4_000_000;

/// `visited` value of a cell never visited.
const NEVER: u32 = u32::MAX;

/// Why a map could not be made.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum MapError {
    /// Bounds or cell size not finite, or the cell size not positive.
    #[error("map bounds and cell size must be finite, with a positive cell size")]
    NonFinite,
    /// `max` not above `min` on both axes.
    #[error("map bounds are empty")]
    Empty,
    /// More than [`MAX_CELLS`] cells.
    #[error("map of {0} cells is too large (at most {MAX_CELLS}): use larger cells")]
    TooLarge(usize),
}

/// An occupancy grid over the XY plane (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct CoarseMap {
    min: Vector2<f64>,
    cell: f64,
    nx: usize,
    ny: usize,
    occupied: Vec<bool>,
    visited: Vec<u32>,
    trap: Vec<bool>,
    /// Cells occupied by [`CoarseMap::refuse`] that nothing was seen in:
    /// a region does not clear them, [`CoarseMap::forget_refused`] does.
    refused: Vec<bool>,
}

impl CoarseMap {
    /// An empty map over `[min, max]` with square cells of side `cell` (m).
    pub fn new(min: Vector2<f64>, max: Vector2<f64>, cell: f64) -> Result<Self, MapError> {
        if !(min.iter().chain(max.iter()).all(|v| v.is_finite()) && cell.is_finite() && cell > 0.0)
        {
            return Err(MapError::NonFinite);
        }
        if max.x <= min.x || max.y <= min.y {
            return Err(MapError::Empty);
        }
        let nx = ((max.x - min.x) / cell).ceil() as usize;
        let ny = ((max.y - min.y) / cell).ceil() as usize;
        let n = nx.saturating_mul(ny);
        if n > MAX_CELLS {
            return Err(MapError::TooLarge(n));
        }
        Ok(Self {
            min,
            cell,
            nx,
            ny,
            occupied: vec![false; n],
            visited: vec![NEVER; n],
            trap: vec![false; n],
            refused: vec![false; n],
        })
    }

    /// Cell side (m).
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// Cells along x and y.
    pub fn dims(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// The cell holding `p`, or `None` outside the map (or non-finite).
    pub fn cell_of(&self, p: &Vector2<f64>) -> Option<(usize, usize)> {
        let x = (p.x - self.min.x) / self.cell;
        let y = (p.y - self.min.y) / self.cell;
        (x >= 0.0 && y >= 0.0 && x < self.nx as f64 && y < self.ny as f64)
            .then_some((x as usize, y as usize))
    }

    /// Centre of cell `(i, j)` (m).
    pub fn center(&self, (i, j): (usize, usize)) -> Vector2<f64> {
        self.min + Vector2::new(i as f64 + 0.5, j as f64 + 0.5) * self.cell
    }

    pub(crate) fn index(&self, (i, j): (usize, usize)) -> usize {
        j * self.nx + i
    }

    /// Whether cell `c` is occupied.
    pub fn is_occupied(&self, c: (usize, usize)) -> bool {
        self.occupied[self.index(c)]
    }

    /// Whether cell `c` is marked a trap.
    pub fn is_trap(&self, c: (usize, usize)) -> bool {
        self.trap[self.index(c)]
    }

    /// The step at which an agreed region last covered cell `c`.
    pub fn visited_at(&self, c: (usize, usize)) -> Option<u32> {
        let v = self.visited[self.index(c)];
        (v != NEVER).then_some(v)
    }

    /// Number of occupied cells.
    pub fn occupied_count(&self) -> usize {
        self.occupied.iter().filter(|o| **o).count()
    }

    /// Marks the cell holding `p` occupied (ignored outside the map).
    pub fn occupy_point(&mut self, p: &Vector2<f64>) {
        if let Some(c) = self.cell_of(p) {
            let k = self.index(c);
            self.occupied[k] = true;
            self.refused[k] = false;
        }
    }

    /// Cells whose square intersects the set `{q : dist(q) ≤ 0}` for a
    /// signed distance bound `dist` evaluated at cell centres: a cell is
    /// taken when `dist(centre) ≤ half diagonal`. Scans the cells of the
    /// box `[lo, hi]` only.
    /// The index ranges of the cells that hold the points of the box
    /// `[lo, hi]` (clamped to the map), or `None` when the box ends before
    /// the map begins.
    fn cells_in(
        &self,
        lo: &Vector2<f64>,
        hi: &Vector2<f64>,
    ) -> Option<(
        std::ops::RangeInclusive<usize>,
        std::ops::RangeInclusive<usize>,
    )> {
        if hi.x < self.min.x || hi.y < self.min.y {
            return None;
        }
        let clamp = |v: f64, n: usize| (v.max(0.0) as usize).min(n.saturating_sub(1));
        let i0 = clamp(((lo.x - self.min.x) / self.cell).floor(), self.nx);
        let i1 = clamp(((hi.x - self.min.x) / self.cell).floor(), self.nx);
        let j0 = clamp(((lo.y - self.min.y) / self.cell).floor(), self.ny);
        let j1 = clamp(((hi.y - self.min.y) / self.cell).floor(), self.ny);
        Some((i0..=i1, j0..=j1))
    }

    fn occupy_where(
        &mut self,
        lo: Vector2<f64>,
        hi: Vector2<f64>,
        dist: impl Fn(&Vector2<f64>) -> f64,
    ) {
        let half_diag = self.cell * std::f64::consts::FRAC_1_SQRT_2;
        let Some((is, js)) = self.cells_in(&lo, &hi) else {
            return;
        };
        for j in js {
            for i in is.clone() {
                if dist(&self.center((i, j))) <= half_diag {
                    let k = self.index((i, j));
                    self.occupied[k] = true;
                    self.refused[k] = false;
                }
            }
        }
    }

    /// Marks every cell a disk of radius `r` about `c` touches (conservative:
    /// a cell is taken when its centre is within `r` + half a diagonal).
    pub fn occupy_disk(&mut self, c: &Vector2<f64>, r: f64) {
        if !(c.iter().all(|v| v.is_finite()) && r.is_finite() && r >= 0.0) {
            return;
        }
        let e = Vector2::new(r, r);
        self.occupy_where(c - e, c + e, |q| (q - c).norm() - r);
    }

    /// Marks every cell a rectangle touches: centre `c`, full sides `size`,
    /// rotated by `yaw` (rad) counter-clockwise (conservative, as
    /// [`CoarseMap::occupy_disk`]).
    pub fn occupy_rect(&mut self, c: &Vector2<f64>, size: &Vector2<f64>, yaw: f64) {
        if !(c.iter().chain(size.iter()).all(|v| v.is_finite()) && yaw.is_finite()) {
            return;
        }
        let (s, co) = yaw.sin_cos();
        let h = size.abs() / 2.0;
        let reach = h.norm();
        let e = Vector2::new(reach, reach);
        self.occupy_where(c - e, c + e, |q| {
            let d = q - c;
            // The point in the rectangle's own frame; the distance to the
            // rectangle (0 inside).
            let local = Vector2::new(co * d.x + s * d.y, -s * d.x + co * d.y);
            let out = Vector2::new(
                (local.x.abs() - h.x).max(0.0),
                (local.y.abs() - h.y).max(0.0),
            );
            out.norm()
        });
    }

    /// Adds one agreed row of obstacle costs (eq. 3-4, the obstacle part, one
    /// value per heading of `headings`) seen from `position`. A finite cost
    /// `c > 0` is read back as the range `d = R_det − c / w_d` and the cell
    /// at `position + d (cos θ, sin θ)` is occupied. A zero cost is a free
    /// heading. An infinite cost says only that something is within a step
    /// length, not where, and adds nothing: the walls that block a heading
    /// were seen from farther away, with a range, in the steps before.
    pub fn add_cost_row(
        &mut self,
        position: &Vector3<f64>,
        row: &[f64],
        headings: &[f64],
        p: &DirectionParams,
    ) {
        if !position.iter().all(|v| v.is_finite())
            || p.w_d.is_nan()
            || p.w_d <= 0.0
            || !p.r_det.is_finite()
        {
            return;
        }
        for (&c, &theta) in row.iter().zip(headings) {
            if !(c.is_finite() && c > 0.0 && theta.is_finite()) {
                continue;
            }
            let d = (p.r_det - c / p.w_d).max(0.0);
            let hit = position.xy() + Vector2::new(theta.cos(), theta.sin()) * d;
            self.occupy_point(&hit);
        }
    }

    /// Marks the cells of the agreed region `region` (a slice at altitude
    /// `z`) within `reach` of `center` as visited at `step`. A cell whose
    /// whole square lies in the region holds no obstacle at this altitude
    /// (the region is obstacle-free, Alg. 3.4), so it is cleared: an
    /// occupied cell there was a UAV of another group, or a row's inflation.
    pub fn visit_region(
        &mut self,
        region: &Polytope<3>,
        center: &Vector3<f64>,
        reach: f64,
        step: u32,
    ) {
        if region.is_empty() || !center.iter().all(|v| v.is_finite()) || !reach.is_finite() {
            return;
        }
        let z = center.z;
        let h = self.cell / 2.0;
        let inside = |q: &Vector2<f64>| region.contains(&Vector3::new(q.x, q.y, z), 0.0);
        let c2 = center.xy();
        let e = Vector2::new(reach, reach);
        let (lo, hi) = (c2 - e, c2 + e);
        // Only the cells around the centre, not the whole map, every step.
        let Some((is, js)) = self.cells_in(&lo, &hi) else {
            return;
        };
        for j in js {
            for i in is.clone() {
                let q = self.center((i, j));
                if q.x < lo.x || q.x > hi.x || q.y < lo.y || q.y > hi.y || !inside(&q) {
                    continue;
                }
                let k = self.index((i, j));
                self.visited[k] = step;
                let corners = [(-h, -h), (h, -h), (h, h), (-h, h)];
                if !self.refused[k]
                    && corners
                        .iter()
                        .all(|(dx, dy)| inside(&(q + Vector2::new(*dx, *dy))))
                {
                    self.occupied[k] = false;
                }
            }
        }
    }

    /// Occupies `cells` (those outside the map are ignored): a way the
    /// group was led along and did not take ([`super::Escape`]). A region
    /// does not clear such a cell, an obstacle seen in it makes it an
    /// ordinary occupied one. Returns how many cells were newly refused.
    pub fn refuse(&mut self, cells: &[(usize, usize)]) -> usize {
        let mut n = 0;
        for &(i, j) in cells {
            if i >= self.nx || j >= self.ny {
                continue;
            }
            let k = self.index((i, j));
            if !self.occupied[k] {
                self.occupied[k] = true;
                self.refused[k] = true;
                n += 1;
            }
        }
        n
    }

    /// Frees every refused cell (when no way is left without them);
    /// returns how many there were.
    pub fn forget_refused(&mut self) -> usize {
        let mut n = 0;
        for (o, r) in self.occupied.iter_mut().zip(self.refused.iter_mut()) {
            if *r {
                *o = false;
                *r = false;
                n += 1;
            }
        }
        n
    }

    /// Whether cell `c` is refused ([`CoarseMap::refuse`]).
    pub fn is_refused(&self, c: (usize, usize)) -> bool {
        self.refused[self.index(c)]
    }

    /// Marks every cell visited at or after `since` as a trap: the group
    /// was there while it made no progress. The search avoids traps
    /// without forbidding them (a group inside one must still get out).
    pub fn mark_traps(&mut self, since: u32) {
        for (t, v) in self.trap.iter_mut().zip(&self.visited) {
            if *v != NEVER && *v >= since {
                *t = true;
            }
        }
    }

    /// The cell offsets `(di, dj)` whose centres lie within `r` of a cell's
    /// centre: `di² + dj² ≤ (r / cell)²` (the stamp of [`CoarseMap::grown`]
    /// and of a refused way).
    pub fn disk(&self, r: f64) -> Vec<(isize, isize)> {
        if !(r.is_finite() && r >= 0.0) {
            return vec![(0, 0)];
        }
        let k = (r / self.cell).floor() as isize;
        let r2 = (r / self.cell).powi(2);
        (-k..=k)
            .flat_map(|dj| (-k..=k).map(move |di| (di, dj)))
            .filter(|(di, dj)| ((di * di + dj * dj) as f64) <= r2)
            .collect()
    }

    /// The cells of the map at the offsets `stamp` from cell `c`.
    pub fn around<'a>(
        &self,
        (i, j): (usize, usize),
        stamp: &'a [(isize, isize)],
    ) -> impl Iterator<Item = (usize, usize)> + 'a {
        let (nx, ny) = (self.nx as isize, self.ny as isize);
        let (i, j) = (i as isize, j as isize);
        stamp.iter().filter_map(move |(di, dj)| {
            let (a, b) = (i + di, j + dj);
            (a >= 0 && b >= 0 && a < nx && b < ny).then_some((a as usize, b as usize))
        })
    }

    /// Every cell whose centre is within `clearance` of an occupied cell's
    /// centre (occupied cells included): where a body of that radius
    /// cannot be, up to the grid's resolution.
    pub fn grown(&self, clearance: f64) -> Vec<bool> {
        let mut out = self.occupied.clone();
        if !(clearance.is_finite() && clearance > 0.0) {
            return out;
        }
        let stamp = self.disk(clearance);
        let (nx, ny) = (self.nx as isize, self.ny as isize);
        for j in 0..ny {
            for i in 0..nx {
                if !self.occupied[(j * nx + i) as usize] {
                    continue;
                }
                // Only boundary cells grow anything new.
                let inner = [(1, 0), (-1, 0), (0, 1), (0, -1)].iter().all(|(di, dj)| {
                    let (a, b) = (i + di, j + dj);
                    a < 0 || b < 0 || a >= nx || b >= ny || self.occupied[(b * nx + a) as usize]
                });
                if inner {
                    continue;
                }
                for (di, dj) in &stamp {
                    let (a, b) = (i + di, j + dj);
                    if a >= 0 && b >= 0 && a < nx && b < ny {
                        out[(b * nx + a) as usize] = true;
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::direction::{obstacle_costs, ranges, uniform_headings};

    fn map() -> CoarseMap {
        CoarseMap::new(Vector2::new(0.0, 0.0), Vector2::new(10.0, 5.0), 0.5).unwrap()
    }

    /// A disk of cells: the centres within r (cells of 0.5 m), clipped
    /// at the map's edge.
    #[test]
    fn disks_of_cells() {
        let m = map();
        assert_eq!(m.disk(0.0), [(0, 0)]);
        assert_eq!(m.disk(0.49).len(), 1);
        assert_eq!(m.disk(0.5).len(), 5);
        // The diagonal neighbours are 0.707 m away.
        assert_eq!(m.disk(0.70).len(), 5);
        assert_eq!(m.disk(0.71).len(), 9);
        assert_eq!(m.disk(f64::NAN), [(0, 0)]);
        let d = m.disk(0.71);
        let corner: Vec<(usize, usize)> = m.around((0, 0), &d).collect();
        assert_eq!(corner, [(0, 0), (1, 0), (0, 1), (1, 1)]);
        assert_eq!(m.around((5, 5), &d).count(), 9);
        assert_eq!(m.around((19, 9), &d).count(), 4);
    }

    #[test]
    fn cells_and_bounds() {
        let m = map();
        assert_eq!(m.dims(), (20, 10));
        assert_eq!(m.cell_of(&Vector2::new(0.0, 0.0)), Some((0, 0)));
        assert_eq!(m.cell_of(&Vector2::new(9.99, 4.99)), Some((19, 9)));
        assert_eq!(m.cell_of(&Vector2::new(10.0, 1.0)), None);
        assert_eq!(m.cell_of(&Vector2::new(-0.01, 1.0)), None);
        assert_eq!(m.cell_of(&Vector2::new(f64::NAN, 1.0)), None);
        assert_eq!(m.center((1, 2)), Vector2::new(0.75, 1.25));
        let bad = |a: f64, b: f64, c: f64| CoarseMap::new(Vector2::zeros(), Vector2::new(a, b), c);
        assert_eq!(bad(1.0, 1.0, 0.0), Err(MapError::NonFinite));
        assert_eq!(bad(1.0, f64::NAN, 0.5), Err(MapError::NonFinite));
        assert_eq!(bad(0.0, 1.0, 0.5), Err(MapError::Empty));
        assert!(matches!(bad(1e6, 1e6, 0.1), Err(MapError::TooLarge(_))));
    }

    #[test]
    fn disks_and_rects_cover_what_they_touch() {
        let mut m = map();
        m.occupy_disk(&Vector2::new(5.0, 2.5), 0.3);
        // The disk touches the four cells around (5, 2.5) and no other.
        let occ: Vec<(usize, usize)> = (0..10)
            .flat_map(|j| (0..20).map(move |i| (i, j)))
            .filter(|c| m.is_occupied(*c))
            .collect();
        assert_eq!(occ, vec![(9, 4), (10, 4), (9, 5), (10, 5)]);
        // A 2 × 1 rectangle turned by 90° stands 1 wide and 2 tall.
        let mut m = map();
        m.occupy_rect(
            &Vector2::new(2.0, 2.0),
            &Vector2::new(2.0, 1.0),
            std::f64::consts::FRAC_PI_2,
        );
        assert!(m.is_occupied(m.cell_of(&Vector2::new(2.0, 2.9)).unwrap()));
        assert!(m.is_occupied(m.cell_of(&Vector2::new(1.6, 1.1)).unwrap()));
        assert!(!m.is_occupied(m.cell_of(&Vector2::new(2.0, 3.6)).unwrap()));
        assert!(!m.is_occupied(m.cell_of(&Vector2::new(0.7, 2.0)).unwrap()));
        assert!(!m.is_occupied(m.cell_of(&Vector2::new(3.3, 2.0)).unwrap()));
    }

    #[test]
    fn a_cost_row_puts_the_trunk_where_it_is() {
        let p = DirectionParams::default();
        let h = uniform_headings(360);
        let pos = Vector3::new(2.0, 2.0, 1.5);
        // A column of points 2.6 m away at 0°: eq. 3-4 costs it (4 − 2.6)·4.
        let pts: Vec<Vector3<f64>> = (0..5)
            .map(|k| Vector3::new(4.6, 2.0, 1.3 + 0.1 * k as f64))
            .collect();
        let row = obstacle_costs(&ranges(&pts, &pos, &h, &p), &p);
        let mut m = map();
        m.add_cost_row(&pos, &row, &h, &p);
        assert_eq!(m.occupied_count(), 1);
        assert!(m.is_occupied(m.cell_of(&Vector2::new(4.6, 2.0)).unwrap()));
        // Infinite and zero costs add nothing; nor does a non-finite position.
        let mut m = map();
        m.add_cost_row(&pos, &[f64::INFINITY, 0.0, f64::NAN], &h, &p);
        m.add_cost_row(&Vector3::new(f64::NAN, 0.0, 0.0), &row, &h, &p);
        assert_eq!(m.occupied_count(), 0);
    }

    #[test]
    fn refused_cells_stay_until_forgotten_or_seen() {
        let mut m = map();
        m.occupy_point(&Vector2::new(1.1, 1.1)); // cell (2, 2), seen
        assert_eq!(m.refuse(&[(2, 2), (10, 5), (11, 5), (99, 0)]), 2);
        assert!(m.is_refused((10, 5)) && m.is_occupied((10, 5)));
        assert!(!m.is_refused((2, 2)) && m.is_occupied((2, 2)));
        // A region over them does not clear them (it clears a seen cell).
        m.occupy_point(&Vector2::new(6.1, 2.6)); // cell (12, 5), seen
        let region = Polytope::from_box(&Vector3::new(3.0, 1.0, 0.0), &Vector3::new(7.0, 4.0, 3.0));
        m.visit_region(&region, &Vector3::new(5.0, 2.5, 1.5), 10.0, 3);
        assert!(m.is_occupied((10, 5)) && m.is_occupied((11, 5)));
        assert!(!m.is_occupied((12, 5)));
        // An obstacle seen in a refused cell makes it an ordinary one.
        m.occupy_point(&Vector2::new(5.6, 2.6)); // cell (11, 5)
        assert!(!m.is_refused((11, 5)));
        assert_eq!(m.forget_refused(), 1);
        assert!(!m.is_occupied((10, 5)));
        assert!(m.is_occupied((11, 5)) && m.is_occupied((2, 2)));
    }

    #[test]
    fn a_region_clears_what_it_covers_and_is_remembered() {
        let mut m = map();
        m.occupy_point(&Vector2::new(5.1, 2.6)); // cell (10, 5), inside
        m.occupy_point(&Vector2::new(8.8, 2.6)); // cell (17, 5), outside
        let region = Polytope::from_box(&Vector3::new(3.0, 1.0, 0.0), &Vector3::new(7.0, 4.0, 3.0));
        m.visit_region(&region, &Vector3::new(5.0, 2.5, 1.5), 10.0, 7);
        assert!(!m.is_occupied((10, 5)));
        assert!(m.is_occupied((17, 5)));
        assert_eq!(m.visited_at((10, 5)), Some(7));
        assert_eq!(m.visited_at((17, 5)), None);
        // Cells at the region's edge (centre inside, a corner outside)
        // are visited but keep what they hold.
        m.occupy_point(&Vector2::new(6.9, 2.6)); // cell (13, 5): x 6.5..7.0
        let narrower =
            Polytope::from_box(&Vector3::new(3.0, 1.0, 0.0), &Vector3::new(6.8, 4.0, 3.0));
        m.visit_region(&narrower, &Vector3::new(5.0, 2.5, 1.5), 10.0, 8);
        assert!(m.is_occupied((13, 5)));
        assert_eq!(m.visited_at((13, 5)), Some(8));
        m.mark_traps(8);
        assert!(m.is_trap((10, 5)));
        let mut m2 = map();
        m2.visit_region(&region, &Vector3::new(5.0, 2.5, 1.5), 10.0, 3);
        m2.mark_traps(4);
        assert!(!m2.is_trap((10, 5)));
    }

    #[test]
    fn growing_keeps_a_radius_clear() {
        let mut m = map();
        m.occupy_point(&Vector2::new(5.25, 2.25)); // cell (10, 4)
        let g = m.grown(1.0);
        let count = g.iter().filter(|b| **b).count();
        // Cells within 2 cells of (10, 4): the lattice disk of radius 2 (13).
        assert_eq!(count, 13);
        assert!(g[m.index((12, 4))] && !g[m.index((13, 4))] && !g[m.index((12, 6))]);
        assert_eq!(m.grown(0.0).iter().filter(|b| **b).count(), 1);
    }
}
