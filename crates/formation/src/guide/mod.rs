//! Dead-end escape (the thesis's own future work, §6.2): a coarse map that
//! the group builds from what it agreed on, a search over it for a guide
//! path, and a progress monitor that decides when the heading cost aims at
//! the guide instead of the goal.
//!
//! The thesis's planner looks one step ahead and remembers nothing: a
//! formation that enters a U-shaped wall open towards it dithers at the
//! bottom for good. Following Alonso-Mora et al. (2019), a global planner
//! feeds intermediate goals to the local formation planner:
//!
//! - [`map`]: an occupancy grid over the world's XY plane, filled from the
//!   obstacle rows of the agreed cost matrices (eq. 3-4 read back as ranges)
//!   and cleared inside the agreed merged regions (Alg. 3.4), which it also
//!   remembers as visited. Every member of a group feeds it the same data in
//!   the same order, so every member holds the same grid, bit for bit.
//! - [`search`]: A* over the grid with the obstacles grown by a clearance,
//!   and the aim point: the farthest point of the path in line of sight.
//! - [`progress`]: the monitor that enters escape when the distance to the
//!   goal has not shrunk by `progress_m` in `progress_steps` steps, and
//!   leaves it when the distance is below where escape began and the way to
//!   the goal is clear.
//!
//! Everything here is deterministic `f64` and integer arithmetic on inputs
//! taken in id order; nothing reads a clock or a process.

pub mod escape;
pub mod map;
pub mod progress;
pub mod search;

pub use escape::{Aim, Escape, EscapeSettings};
pub use map::{CoarseMap, MapError};
pub use progress::{Mode, ProgressMonitor, ProgressSettings, Transition};
pub use search::{GuidePath, SearchSettings};
