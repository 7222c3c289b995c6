//! The per-step formation planner of the thesis, chapter 3 (Fig. 3.2), as a
//! pure library: no IO, no threads, no clock, deterministic `f64`.
//!
//! The modules follow the order of execution of one planning step:
//! [`shape`] (§3.2), [`direction`] (§3.3), [`split_merge`] (§3.4),
//! [`region`] (§3.5), [`optimize`] (§3.6), [`assign`] (§3.7), and [`step`],
//! which chains them for one agent after consensus.
#![warn(missing_docs)]

pub mod assign;
pub mod direction;
pub mod guide;
pub mod optimize;
pub mod region;
pub mod safety;
pub mod segment;
pub mod shape;
pub mod split_merge;
pub mod step;

pub use nalgebra;
