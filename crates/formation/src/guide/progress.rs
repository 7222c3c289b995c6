//! The progress monitor of the dead-end escape.
//!
//! Fed once per step with the group's agreed distance to its goal, it
//! enters [`Mode::Escape`] when the distance has not shrunk by
//! `progress_m` in `progress_steps` steps, and returns to [`Mode::Direct`]
//! only when both hold: the distance is `progress_m` below where the
//! escape began, and the caller finds the way to the goal clear. The two
//! thresholds are the hysteresis: backing out of a dead end lengthens the
//! distance for a while, and the group must not turn back into the trap as
//! soon as it has left it.

use serde::{Deserialize, Serialize};

/// Settings of the monitor (`planner.progress_m`, `planner.progress_steps`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProgressSettings {
    /// Progress (m) the distance to the goal must make ...
    pub progress_m: f64,
    /// ... within this many steps; `0` turns the monitor off (the thesis).
    pub progress_steps: u32,
}

impl Default for ProgressSettings {
    fn default() -> Self {
        Self {
            progress_m: 0.5,
            progress_steps: 10,
        }
    }
}

/// Where the heading cost aims.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// At the goal (the thesis).
    Direct,
    /// At the guide path's aim point, after a stall.
    Escape,
    /// At the guide path's aim point before any stall, because the
    /// straight way is blocked ahead ([`super::EscapeSettings::guide_ahead`]);
    /// the monitor itself is never in this mode.
    Guided,
}

/// What one [`ProgressMonitor::update`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transition {
    /// No change of mode.
    Stay,
    /// Escape began at this step; the steps since the last progress are
    /// the dead end (`since`: the step of the last progress).
    Entered {
        /// Step of the last progress.
        since: u64,
    },
    /// Escape ended at this step.
    Left,
}

/// The monitor's state; the same on every member of a group when fed the
/// same agreed distances.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProgressMonitor {
    settings: ProgressSettings,
    best: f64,
    best_step: u64,
    escape_from: Option<f64>,
}

impl ProgressMonitor {
    /// A monitor that has seen nothing.
    pub fn new(settings: ProgressSettings) -> Self {
        Self {
            settings,
            best: f64::INFINITY,
            best_step: 0,
            escape_from: None,
        }
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        if self.escape_from.is_some() {
            Mode::Escape
        } else {
            Mode::Direct
        }
    }

    /// The best distance to the goal so far (m).
    pub fn best(&self) -> f64 {
        self.best
    }

    /// Feeds the agreed distance `dist` (m) to the goal at `step`;
    /// `way_clear` is asked only when leaving is possible. A non-finite
    /// distance changes nothing.
    pub fn update(&mut self, step: u64, dist: f64, way_clear: impl FnOnce() -> bool) -> Transition {
        let s = self.settings;
        if !dist.is_finite() || s.progress_steps == 0 {
            return Transition::Stay;
        }
        if !self.best.is_finite() {
            self.best = dist;
            self.best_step = step;
            return Transition::Stay;
        }
        match self.escape_from {
            None => {
                if dist < self.best - s.progress_m {
                    self.best = dist;
                    self.best_step = step;
                    Transition::Stay
                } else if step >= self.best_step + u64::from(s.progress_steps) {
                    self.escape_from = Some(self.best);
                    Transition::Entered {
                        since: self.best_step,
                    }
                } else {
                    Transition::Stay
                }
            }
            Some(from) => {
                if dist < from - s.progress_m && way_clear() {
                    self.escape_from = None;
                    self.best = dist;
                    self.best_step = step;
                    Transition::Left
                } else {
                    Transition::Stay
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn monitor() -> ProgressMonitor {
        ProgressMonitor::new(ProgressSettings {
            progress_m: 0.5,
            progress_steps: 4,
        })
    }

    #[test]
    fn steady_progress_stays_direct() {
        let mut m = monitor();
        for k in 0..50u64 {
            assert_eq!(
                m.update(k, 40.0 - 0.3 * k as f64, || true),
                Transition::Stay
            );
        }
        assert_eq!(m.mode(), Mode::Direct);
    }

    #[test]
    fn a_stall_enters_and_only_real_progress_with_a_clear_way_leaves() {
        let mut m = monitor();
        assert_eq!(m.update(0, 20.0, || true), Transition::Stay);
        assert_eq!(m.update(1, 19.0, || true), Transition::Stay);
        // Dithering within 0.5 m for 4 steps.
        for k in 2..5 {
            assert_eq!(m.update(k, 18.8, || true), Transition::Stay, "step {k}");
        }
        assert_eq!(m.update(5, 18.9, || true), Transition::Entered { since: 1 });
        assert_eq!(m.mode(), Mode::Escape);
        // Backing out: the distance grows; then comes back below 19 − 0.5.
        for (k, d) in [(6, 20.0), (7, 22.0), (8, 21.0), (9, 18.7)] {
            assert_eq!(m.update(k, d, || true), Transition::Stay, "step {k}");
        }
        // Progress, but the way is not clear: still escaping.
        assert_eq!(m.update(10, 18.0, || false), Transition::Stay);
        assert_eq!(m.update(11, 17.9, || true), Transition::Left);
        assert_eq!(m.mode(), Mode::Direct);
        assert_eq!(m.best(), 17.9);
    }

    #[test]
    fn off_and_garbage_change_nothing() {
        let mut m = ProgressMonitor::new(ProgressSettings {
            progress_m: 0.5,
            progress_steps: 0,
        });
        for k in 0..100 {
            assert_eq!(m.update(k, 10.0, || true), Transition::Stay);
        }
        let mut m = monitor();
        m.update(0, 10.0, || true);
        for k in 1..100 {
            assert_eq!(m.update(k, f64::NAN, || true), Transition::Stay);
        }
        assert_eq!(m.mode(), Mode::Direct);
    }
}
