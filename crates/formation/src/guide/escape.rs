//! The group's memory across steps: the coarse map, the progress monitor
//! and the guide path, and the point the heading cost aims at this step.
//!
//! Every member of a group holds one [`Escape`] and feeds it, in the same
//! order, the data the group agreed on: the members' rows after the cost
//! consensus ([`Escape::plan`]) and the merged region after the region
//! consensus ([`Escape::visited`]). Its state, and so its [`Aim`], is the
//! same on every member; [`Aim::digest`] goes into the decision digest
//! that checks it. A split leaves both halves with the parent's memory; a
//! merge starts a fresh one (the two groups' memories differ).

use super::map::{CoarseMap, MapError};
use super::progress::{Mode, ProgressMonitor, ProgressSettings, Transition};
use super::search::{GuidePath, SearchSettings};
use crate::region::Polytope;
use crate::step::{self, Member, PlannerParams};
use nalgebra::{Vector2, Vector3};
use std::cell::OnceCell;

/// Settings of the escape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EscapeSettings {
    /// When to escape.
    pub progress: ProgressSettings,
    /// Map cell (m).
    pub cell: f64,
    /// Extra cost inside the clearance, and of traps (see [`SearchSettings`]).
    pub grown_cost: f64,
    /// See [`SearchSettings::trap_cost`].
    pub trap_cost: f64,
    /// Look-ahead (m) of [`Mode::Guided`]: in direct mode, when the
    /// straight way from the group centre towards the goal is blocked on
    /// the map, at the formation's clearance, within this distance, the
    /// heading aims along the guide path before any stall; `0` waits for
    /// the stall (the thesis's direct mode).
    pub guide_ahead: f64,
}

impl Default for EscapeSettings {
    fn default() -> Self {
        Self {
            progress: ProgressSettings::default(),
            cell: 0.5,
            grown_cost: SearchSettings::default().grown_cost,
            trap_cost: SearchSettings::default().trap_cost,
            guide_ahead: 0.0,
        }
    }
}

/// What the heading cost aims at this step.
#[derive(Clone, Debug, PartialEq)]
pub struct Aim {
    /// The point α is measured to (eq. 3-4): the goal, or in escape the
    /// guide path's aim point at the goal's altitude.
    pub point: Vector3<f64>,
    /// Direct or escape.
    pub mode: Mode,
    /// Escape began at this step, after no progress since this step.
    pub entered_since: Option<u64>,
    /// Escape ended at this step.
    pub left: bool,
    /// The guide path (in escape, when one exists).
    pub path: Option<GuidePath>,
}

impl Aim {
    /// A digest of the aim (mode, point bits, path cells) for the decision
    /// check: equal on members that hold the same memory.
    pub fn digest(&self) -> u64 {
        // FNV-1a over the fields' bits.
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |x: u64| {
            for b in x.to_le_bytes() {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        };
        eat(match self.mode {
            Mode::Direct => 0,
            Mode::Escape => 1,
            Mode::Guided => 2,
        });
        for v in self.point.iter() {
            eat(v.to_bits());
        }
        for (i, j) in self.path.iter().flat_map(|p| p.cells.iter()) {
            eat(*i as u64);
            eat(*j as u64);
        }
        h
    }
}

/// The group's memory (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct Escape {
    settings: EscapeSettings,
    map: CoarseMap,
    monitor: ProgressMonitor,
    /// The guide path of the last step in escape.
    path: Option<GuidePath>,
    /// Progress along the guide ([`Escape::refuse_stalled_way`]): the last
    /// step's path length (m), the step the guide last made progress, and
    /// the shortening gathered since.
    guide: Option<GuideProgress>,
    /// The first of the consecutive steps up to the last one whose
    /// formation optimisation found no formation in the merged region
    /// (the group held, [`Escape::visited`]).
    held_since: Option<u64>,
}

/// Progress along the guide path: the sum of the path's shortenings from
/// one step to the next, each counted only when it is at most two step
/// lengths (a longer change is a re-plan: another way, neither progress
/// nor loss). A group that follows its path shortens it step by step; one
/// led back and forth between two ways, or held in place, does not.
#[derive(Clone, Copy, Debug, PartialEq)]
struct GuideProgress {
    last: f64,
    since: u64,
    gain: f64,
}

impl GuideProgress {
    fn new(step: u64, length: f64) -> Self {
        Self {
            last: length,
            since: step,
            gain: 0.0,
        }
    }

    /// Feeds this step's path length; `max_gain` bounds one step's
    /// shortening, `progress_m` is the shortening that counts as progress.
    fn update(&mut self, step: u64, length: f64, max_gain: f64, progress_m: f64) {
        let d = self.last - length;
        if d > 0.0 && d <= max_gain {
            self.gain += d;
        }
        self.last = length;
        if self.gain >= progress_m {
            self.since = step;
            self.gain = 0.0;
        }
    }
}

impl Escape {
    /// A memory that has seen nothing, over the world's XY extent.
    pub fn new(settings: EscapeSettings, p: &PlannerParams) -> Result<Self, MapError> {
        Ok(Self {
            settings,
            map: CoarseMap::new(p.world_min.xy(), p.world_max.xy(), settings.cell)?,
            monitor: ProgressMonitor::new(settings.progress),
            path: None,
            guide: None,
            held_since: None,
        })
    }

    /// The map.
    pub fn map(&self) -> &CoarseMap {
        &self.map
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.monitor.mode()
    }

    /// The clearance the guide keeps for a group of `n`: the narrowest
    /// half-width the formation can take ([`step::min_half_width`]) plus
    /// the body radius and margin by which regions are shrunk.
    pub fn clearance(n: usize, p: &PlannerParams) -> f64 {
        step::min_half_width(n, p) + p.shrink
    }

    /// After the cost consensus of `step`: adds the members' rows to the
    /// map (in id order), feeds the monitor the distance from the group
    /// centre to `goal`, and gives the aim of the heading cost.
    pub fn plan(
        &mut self,
        step: u64,
        members: &[Member],
        goal: &Vector3<f64>,
        p: &PlannerParams,
    ) -> Aim {
        let mut ms: Vec<&Member> = members.iter().collect();
        ms.sort_by_key(|m| m.id);
        for m in &ms {
            self.map
                .add_cost_row(&m.position, &m.obstacle, &p.headings, &p.direction);
        }
        let center = step::center_of(members);
        let search = SearchSettings {
            clearance: Self::clearance(ms.len(), p),
            grown_cost: self.settings.grown_cost,
            trap_cost: self.settings.trap_cost,
            ..SearchSettings::default()
        };
        let dist = (goal - center).norm();
        // The map's cells within the clearance of an obstacle: made at most
        // once per step, when a check or the search first needs them (the
        // traps marked below do not change them).
        let grown: OnceCell<Vec<bool>> = OnceCell::new();
        let map = &self.map;
        let clear = || {
            let layer = grown.get_or_init(|| map.grown(search.clearance));
            map.line_clear(layer, &center.xy(), &goal.xy())
        };
        let transition = self.monitor.update(step, dist, clear);
        let entered_since = match transition {
            Transition::Entered { since } => {
                self.map
                    .mark_traps(u32::try_from(since).unwrap_or(u32::MAX));
                Some(since)
            }
            _ => None,
        };
        let direct = |mode| Aim {
            point: *goal,
            mode,
            entered_since,
            left: transition == Transition::Left,
            path: None,
        };
        let layer = || {
            grown
                .get_or_init(|| self.map.grown(search.clearance))
                .as_slice()
        };
        let mode = match self.monitor.mode() {
            Mode::Direct if self.blocked_ahead(&center.xy(), &goal.xy(), layer) => Mode::Guided,
            mode => mode,
        };
        if mode == Mode::Direct {
            self.path = None;
            self.guide = None;
            return direct(Mode::Direct);
        }
        let refused = self.refuse_stalled_way(step, &center.xy(), search.clearance, p);
        let fresh: Vec<bool>;
        let layer: &[bool] = if refused {
            fresh = self.map.grown(search.clearance);
            &fresh
        } else {
            grown.get_or_init(|| self.map.grown(search.clearance))
        };
        let mut found =
            self.map
                .search_through(layer, &center.xy(), &goal.xy(), &search, self.path.as_ref());
        if found.is_none() && self.map.forget_refused() > 0 {
            // No way is left without the refused cells: they are tried again.
            found = self
                .map
                .search_from(&center.xy(), &goal.xy(), &search, self.path.as_ref());
        }
        if let Some(f) = &found {
            let (max_gain, progress_m) = (
                2.0 * p.direction.step_length,
                self.settings.progress.progress_m,
            );
            match self.guide.as_mut() {
                Some(g) => g.update(step, f.length, max_gain, progress_m),
                None => self.guide = Some(GuideProgress::new(step, f.length)),
            }
        }
        self.path.clone_from(&found);
        let Some(path) = found else {
            return direct(if mode == Mode::Guided {
                Mode::Direct
            } else {
                mode
            });
        };
        let aim: Vector2<f64> = self.map.aim(
            &path,
            &center.xy(),
            p.direction.r_det,
            p.shrink,
            2.0 * p.direction.step_length,
        );
        Aim {
            point: Vector3::new(aim.x, aim.y, goal.z),
            mode,
            entered_since,
            left: false,
            path: Some(path),
        }
    }

    /// Learning from a way not taken: when the guide path has not grown
    /// shorter by `progress_m` in `progress_steps` steps while the group
    /// follows it ([`GuideProgress`]), and the group held at every one of
    /// those steps (no formation of §3.6 fitted the merged region: a gap
    /// the map shows open at the clearance that no formation enters), the
    /// formation cannot take that way. A group that moves but does not get
    /// on (before a tunnel it will enter after switching shape) is left to
    /// the planner. The cells of
    /// the last path from the one nearest `center` up to `R_det` along it,
    /// and those within `clearance` of them, beyond `clearance` from
    /// `center`, are refused
    /// ([`CoarseMap::refuse`]): the search leads another way, and the
    /// guide's progress is measured afresh. Returns whether a cell was
    /// refused.
    fn refuse_stalled_way(
        &mut self,
        step: u64,
        center: &Vector2<f64>,
        clearance: f64,
        p: &PlannerParams,
    ) -> bool {
        let s = self.settings.progress;
        let n = u64::from(s.progress_steps);
        let stalled = self.guide.is_some_and(|g| step >= g.since + n);
        let held = self.held_since.is_some_and(|h| step >= h + n);
        if n == 0 || !stalled || !held {
            return false;
        }
        self.guide = None;
        let Some(path) = self.path.as_ref() else {
            return false;
        };
        let map = &self.map;
        let dist = |c: (usize, usize)| (map.center(c) - center).norm();
        let Some(i0) = (0..path.cells.len())
            .min_by(|&a, &b| dist(path.cells[a]).total_cmp(&dist(path.cells[b])))
        else {
            return false;
        };
        // The way is as wide as the formation needs: every cell within the
        // clearance (at least one cell) of a path cell ahead.
        let stamp = map.disk(clearance.max(map.cell()));
        let mut along = 0.0;
        let mut ahead = std::collections::BTreeSet::new();
        for w in path.cells[i0..].windows(2) {
            along += (map.center(w[1]) - map.center(w[0])).norm();
            if along > p.direction.r_det {
                break;
            }
            ahead.extend(map.around(w[1], &stamp).filter(|q| dist(*q) > clearance));
        }
        let ahead: Vec<(usize, usize)> = ahead.into_iter().collect();
        self.map.refuse(&ahead) > 0
    }

    /// Whether the straight way from `center` towards `goal`, over the
    /// first [`EscapeSettings::guide_ahead`] metres, crosses a cell of the
    /// `grown` layer (cells within the clearance of an occupied one,
    /// [`CoarseMap::line_clear`]); never with a look-ahead of 0, which
    /// does not ask for the layer.
    fn blocked_ahead<'a>(
        &self,
        center: &Vector2<f64>,
        goal: &Vector2<f64>,
        grown: impl FnOnce() -> &'a [bool],
    ) -> bool {
        let ahead = self.settings.guide_ahead;
        let d = (goal - center).norm();
        if !(ahead > 0.0 && d > 0.0) {
            return false;
        }
        let to = center + (goal - center) * (ahead / d).min(1.0);
        !self.map.line_clear(grown(), center, &to)
    }

    /// After the region consensus and the optimisation of `step`: the
    /// merged region is visited (and cleared) around the group centre
    /// `center`; `held`: no formation fitted the region (the agreed
    /// decision's `infeasible`), the group holds this step.
    pub fn visited(
        &mut self,
        step: u64,
        region: &Polytope<3>,
        center: &Vector3<f64>,
        held: bool,
        p: &PlannerParams,
    ) {
        if held {
            self.held_since.get_or_insert(step);
        } else {
            self.held_since = None;
        }
        self.map.visit_region(
            region,
            center,
            2.0 * p.direction.r_det,
            u32::try_from(step).unwrap_or(u32::MAX - 1),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A U of point columns open towards −y: bottom y = 20 (x 12 … 18),
    /// arms x = 12 and x = 18 (y 11 … 20), within R_det of its axis.
    fn u_wall() -> Vec<Vector3<f64>> {
        let mut pts = Vec::new();
        let mut column = |x: f64, y: f64| {
            for k in 0..5 {
                pts.push(Vector3::new(x, y, 1.3 + 0.1 * k as f64));
            }
        };
        for k in 0..=30 {
            column(12.0 + 0.2 * k as f64, 20.0);
        }
        for k in 0..45 {
            column(12.0, 11.0 + 0.2 * k as f64);
            column(18.0, 11.0 + 0.2 * k as f64);
        }
        pts
    }

    fn params() -> PlannerParams {
        let mut p = PlannerParams::table_4_1(
            Vector3::new(15.0, 36.0, 1.5),
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(30.0, 40.0, 6.0),
        );
        p.direction.inflate = 0.3;
        p
    }

    fn members(center: &Vector3<f64>, p: &PlannerParams) -> Vec<Member> {
        members_before(&u_wall(), center, p)
    }

    fn members_before(
        pts: &[Vector3<f64>],
        center: &Vector3<f64>,
        p: &PlannerParams,
    ) -> Vec<Member> {
        let pos: Vec<Vector3<f64>> = [(-1.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.0, -1.0)]
            .iter()
            .map(|(dx, dy)| center + Vector3::new(*dx, *dy, 0.0))
            .collect();
        pos.iter()
            .enumerate()
            .map(|(id, q)| {
                let rows = step::direction_rows(pts, q, &pos, p);
                Member {
                    id: id as u32,
                    position: *q,
                    obstacle: rows.own,
                    passage: rows.passage,
                    velocity: Vector3::zeros(),
                }
            })
            .collect()
    }

    /// A group stuck at the bottom of the U: after `progress_steps` the
    /// escape begins, and the guide leads back out of the open side. Two
    /// members that receive the same rows in other orders hold the same
    /// memory and aim, bit for bit, every step.
    #[test]
    fn a_stuck_group_is_guided_out_the_same_on_every_member() {
        let p = params();
        let settings = EscapeSettings::default();
        let mut a = Escape::new(settings, &p).unwrap();
        let mut b = Escape::new(settings, &p).unwrap();
        let goal = p.goal;
        // Approach: the centre moves up the U's axis, then stops at y 17.
        let mut entered = None;
        let mut last = None;
        for step in 0..30u64 {
            let y = (8.0 + step as f64).min(17.0);
            let c = Vector3::new(15.0, y, 1.5);
            let ms = members(&c, &p);
            let mut shuffled = ms.clone();
            shuffled.reverse();
            shuffled.swap(0, 2);
            let aa = a.plan(step, &ms, &goal, &p);
            let ab = b.plan(step, &shuffled, &goal, &p);
            assert_eq!(aa, ab, "step {step}");
            assert_eq!(aa.digest(), ab.digest());
            let region = Polytope::from_box(
                &Vector3::new(c.x - 2.0, c.y - 2.0, 0.0),
                &Vector3::new(c.x + 2.0, c.y + 2.0, 3.0),
            );
            a.visited(step, &region, &c, false, &p);
            b.visited(step, &region, &c, false, &p);
            assert_eq!(a, b);
            if aa.entered_since.is_some() {
                entered = Some(step);
            }
            last = Some((c, aa));
        }
        // Stopped at step 9 (y 17): no progress of 0.5 m in 10 steps.
        assert_eq!(entered, Some(19));
        let (c, aim) = last.unwrap();
        assert_eq!(aim.mode, Mode::Escape);
        let path = aim.path.expect("a way out exists");
        // The way leaves through the open side (below the arms' end) ...
        assert!(path.cells.iter().any(|q| a.map().center(*q).y < 11.0));
        // ... and the aim point is behind the group, not towards the goal.
        assert!(aim.point.y < c.y - 0.5, "{:?}", aim.point);
        // The way is longer than the straight line by going around an arm.
        assert!(path.length > (goal - c).xy().norm() + 10.0);
    }

    /// A wall of columns across the way, y = 12, x 9 … 21, seen from a
    /// group at (15, 9) on its way to (15, 36).
    fn wall_across() -> Vec<Vector3<f64>> {
        (0..=60)
            .flat_map(|k| {
                (0..5).map(move |h| Vector3::new(9.0 + 0.2 * k as f64, 12.0, 1.3 + 0.1 * h as f64))
            })
            .collect()
    }

    /// With a look-ahead, a group that sees a wall across its straight way
    /// aims round one of the wall's ends at once, before any stall, the
    /// same on every member; with none (the thesis) or one shorter than
    /// the way to the wall, it aims at the goal.
    #[test]
    fn a_wall_ahead_is_aimed_round_before_the_group_stalls() {
        let p = params();
        let c = Vector3::new(15.0, 9.0, 1.5);
        let ms = members_before(&wall_across(), &c, &p);
        let mut shuffled = ms.clone();
        shuffled.rotate_left(1);
        let plan = |ahead: f64, ms: &[Member]| {
            let settings = EscapeSettings {
                guide_ahead: ahead,
                ..EscapeSettings::default()
            };
            let mut e = Escape::new(settings, &p).unwrap();
            (e.plan(0, ms, &p.goal, &p), e)
        };
        let (thesis, _) = plan(0.0, &ms);
        assert_eq!(thesis.mode, Mode::Direct);
        assert_eq!(thesis.point, p.goal);
        // The wall's cells grown by the clearance begin about 1.5 m ahead.
        let (short, _) = plan(0.5, &ms);
        assert_eq!(short.mode, Mode::Direct);
        let (guided, e) = plan(8.0, &ms);
        let (other, _) = plan(8.0, &shuffled);
        assert_eq!(guided, other);
        assert_eq!(guided.digest(), other.digest());
        assert_ne!(guided.digest(), thesis.digest());
        assert_eq!(guided.mode, Mode::Guided);
        assert_eq!(guided.entered_since, None);
        assert_eq!(e.mode(), Mode::Direct, "the monitor saw no stall");
        let path = guided.path.expect("a way round the wall");
        // The way passes an end of the part of the wall the members see
        // (within R_det = 4 m: x 11.5 … 18.5) ...
        assert!(
            path.cells
                .iter()
                .any(|q| (e.map().center(*q).x - 15.0).abs() > 3.5)
        );
        // ... and the aim turns off the straight way, towards that end.
        assert!((guided.point.x - 15.0).abs() > 1.0, "{:?}", guided.point);
    }

    /// A group that follows its guide path without getting any nearer
    /// along it (open ground here, the group held where it stands) refuses
    /// the way ahead after `progress_steps` more steps, and is led another
    /// way; the same on every member, whatever the order of their rows; a
    /// region over the refused cells does not open them again.
    #[test]
    fn a_way_the_group_does_not_take_is_refused() {
        let p = params();
        let settings = EscapeSettings::default();
        let steps = u64::from(settings.progress.progress_steps);
        let c = Vector3::new(15.0, 9.0, 1.5);
        let ms = members_before(&[], &c, &p);
        let mut shuffled = ms.clone();
        shuffled.rotate_left(2);
        let clearance = Escape::clearance(ms.len(), &p);
        let straight = |path: &GuidePath, e: &Escape| {
            path.cells
                .iter()
                .all(|q| (e.map().center(*q).x - c.x).abs() < 0.5)
        };
        let refused_cells = |e: &Escape| -> Vec<(usize, usize)> {
            let (nx, ny) = e.map().dims();
            (0..ny)
                .flat_map(|j| (0..nx).map(move |i| (i, j)))
                .filter(|q| e.map().is_refused(*q))
                .collect()
        };
        // `held`: no formation fits the region at any step (the group
        // holds); otherwise it moves, just not on.
        let fly = |held: bool| {
            let mut a = Escape::new(settings, &p).unwrap();
            let mut b = Escape::new(settings, &p).unwrap();
            let mut first = None;
            let mut refused_at = None;
            for step in 0..4 * steps {
                let aa = a.plan(step, &ms, &p.goal, &p);
                let ab = b.plan(step, &shuffled, &p.goal, &p);
                assert_eq!(aa, ab, "step {step}");
                assert_eq!(a, b, "step {step}");
                let region = Polytope::from_box(
                    &Vector3::new(c.x - 6.0, c.y - 6.0, 0.0),
                    &Vector3::new(c.x + 6.0, c.y + 6.0, 3.0),
                );
                a.visited(step, &region, &c, held, &p);
                b.visited(step, &region, &c, held, &p);
                let Some(path) = aa.path else {
                    assert_eq!(aa.mode, Mode::Direct, "step {step}");
                    continue;
                };
                if first.is_none() {
                    // Escape began: the way is the straight one.
                    assert!(straight(&path, &a), "step {step}");
                    first = Some(step);
                } else if refused_at.is_none() && !straight(&path, &a) {
                    refused_at = Some(step);
                    // The cells refused are the straight way ahead, beyond
                    // the clearance and within R_det of the group ...
                    let refused = refused_cells(&a);
                    assert!(!refused.is_empty());
                    for q in &refused {
                        let d = a.map().center(*q) - c.xy();
                        assert!(d.x.abs() <= clearance + 0.5 && d.y > 0.0, "{q:?}");
                        assert!(d.norm() <= p.direction.r_det + clearance + 0.5, "{q:?}");
                    }
                    // ... and the new way passes none of them.
                    assert!(path.cells.iter().all(|q| !a.map().is_refused(*q)));
                }
            }
            (first.expect("escape began"), refused_at, a)
        };
        let (first, refused_at, a) = fly(true);
        assert_eq!(
            refused_at,
            Some(first + steps),
            "refused after a stalled guide"
        );
        // A region over the refused cells (the last one covered them all)
        // left them refused.
        assert!(!refused_cells(&a).is_empty());
        // A group that is not held keeps its way.
        let (_, refused_at, a) = fly(false);
        assert_eq!(refused_at, None);
        assert!(refused_cells(&a).is_empty());
    }

    /// The guide's progress counts a path that shortens step by step, also
    /// after a re-plan made it longer; a path that flips between two ways,
    /// or stays as long as it was, never makes progress.
    #[test]
    fn guide_progress_follows_the_way_not_the_flips() {
        let (max_gain, progress_m) = (2.2, 0.5);
        // Followed: 0.5 m a step, a re-plan 5 m longer at step 3.
        let mut g = GuideProgress::new(0, 16.6);
        for (step, len) in [(1, 16.6), (2, 16.6), (3, 21.7), (4, 21.2), (5, 20.7)] {
            g.update(step, len, max_gain, progress_m);
        }
        assert_eq!(g.since, 5, "progress along the new way at steps 4 and 5");
        g.update(6, 20.7, max_gain, progress_m);
        assert_eq!(g.since, 5);
        g.update(7, 20.4, max_gain, progress_m);
        g.update(8, 20.1, max_gain, progress_m);
        assert_eq!(g.since, 8, "two small shortenings add up");
        // Flipping between a short and a long way: no progress.
        let mut f = GuideProgress::new(0, 10.7);
        for step in 1..40u64 {
            let len = if step % 2 == 1 { 60.5 } else { 10.7 };
            f.update(step, len, max_gain, progress_m);
        }
        assert_eq!(f.since, 0);
    }
}
