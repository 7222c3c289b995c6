//! The launcher's deadlock judge: a mission that makes no progress for
//! [`DEADLOCK_STEPS`] steps is stopped as `deadlock`.
//!
//! Progress is the distance from the live agents' centre to the goal
//! shrinking by [`PROGRESS_M`] below its best, or, while a group escapes
//! a dead end (`formation::guide`), its guide path's remaining length
//! shrinking by as much below its best *on the current plan*: backing out
//! of a U lengthens the distance for a while. A guide re-planned longer
//! than its best by more than [`REPLAN_M`] (the map learned that the way
//! it took is blocked) starts a new plan: its length becomes the bar, so
//! that following the new plan counts, without resetting the step count
//! (a group that only re-plans is still judged after the same steps).
//! Judged on the best of the discarded plan, a team in urban under link
//! faults that was 9 m from rounding building B on its second plan was
//! stopped as deadlocked.

/// Steps without progress after which the mission is deadlocked.
pub const DEADLOCK_STEPS: u64 = 60;
/// Progress (m) that resets the deadlock counter.
pub const PROGRESS_M: f64 = 0.25;
/// A guide longer than its best by more than this (m) is a new plan.
pub const REPLAN_M: f64 = 5.0;

/// Best distances seen and the step of the last progress.
#[derive(Clone, Debug)]
pub struct Progress {
    best: f64,
    best_guide: f64,
    best_step: u64,
}

impl Default for Progress {
    fn default() -> Self {
        Self {
            best: f64::INFINITY,
            best_guide: f64::INFINITY,
            best_step: 0,
        }
    }
}

impl Progress {
    /// Step `step` ended `dist` from the goal, with the guide's remaining
    /// length `guide` (`None`: no group escaping). True: deadlocked.
    pub fn observe(&mut self, step: u64, dist: f64, guide: Option<f64>) -> bool {
        let closer = dist < self.best - PROGRESS_M;
        if closer {
            self.best = dist;
        }
        let guided = match guide {
            Some(g) if g < self.best_guide - PROGRESS_M => {
                self.best_guide = g;
                true
            }
            Some(g) if g > self.best_guide + REPLAN_M => {
                self.best_guide = g;
                false
            }
            Some(_) => false,
            None => {
                self.best_guide = f64::INFINITY;
                false
            }
        };
        if closer || guided {
            self.best_step = step;
            false
        } else {
            step > self.best_step + DEADLOCK_STEPS
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Steps `from..` at a fixed distance with guides `g(k)`; the first
    /// step judged deadlocked.
    fn first_deadlock(p: &mut Progress, from: u64, g: impl Fn(u64) -> Option<f64>) -> Option<u64> {
        (from..from + 200).find(|&k| p.observe(k, 20.0, g(k)))
    }

    #[test]
    fn standing_still_is_a_deadlock_after_the_step_limit() {
        let mut p = Progress::default();
        assert!(!p.observe(0, 20.0, None));
        assert_eq!(
            first_deadlock(&mut p, 1, |_| None),
            Some(DEADLOCK_STEPS + 1)
        );
    }

    #[test]
    fn following_a_replanned_longer_guide_is_progress() {
        let mut p = Progress::default();
        p.observe(0, 20.0, None);
        // A first plan of 27.6 m is walked for a few steps, then the map
        // shows it blocked: re-planned at 64 m, then walked down 0.5 m a
        // step. The old bar (27 m) would never be met again.
        for (k, g) in [(1, 27.6), (2, 27.3), (3, 27.0)] {
            assert!(!p.observe(k, 20.0, Some(g)));
        }
        let walked = first_deadlock(&mut p, 4, |k| Some(64.0 - 0.5 * (k - 4) as f64));
        assert_eq!(walked, None, "walking the new plan is progress");
    }

    #[test]
    fn replanning_without_walking_is_still_a_deadlock() {
        let mut p = Progress::default();
        p.observe(0, 20.0, Some(30.0));
        // Every few steps a longer plan, never walked.
        let k = first_deadlock(&mut p, 1, |k| Some(30.0 + 6.0 * (k / 5) as f64));
        assert_eq!(k, Some(DEADLOCK_STEPS + 1));
        // Nor does a plan that swings by less than the re-plan margin.
        let mut q = Progress::default();
        q.observe(0, 20.0, Some(30.0));
        let swing = first_deadlock(&mut q, 1, |k| Some(30.0 + (k % 2) as f64 * 4.0));
        assert_eq!(swing, Some(DEADLOCK_STEPS + 1));
    }

    #[test]
    fn getting_closer_to_the_goal_is_progress() {
        let mut p = Progress::default();
        let k = (0..300).find(|&k| p.observe(k, 100.0 - 0.3 * k as f64, None));
        assert_eq!(k, None);
    }
}
