//! Scenario schema (DESIGN §8) and its validation, shared by every binary.
//!
//! A scenario is a TOML file with the sections `[mission]`, `[formation]`,
//! `[weights]`, `[planner]`, `[sensing]`, `[comms]`, `[vehicle]`, `[world]`
//! and `[run]`; all but `[mission]` and `[world]` may be omitted, and the
//! defaults are the thesis's scenario 1 (Table 4.1). Unknown keys are errors.
//! [`load`] / [`parse`] reject every invalid value before any process starts,
//! with a message naming file, line, column and dotted key:
//!
//! ```text
//! configs/x.toml:12:1: formation.s_lower: must be ≤ formation.s_pref (1.4), got 2.0
//! ```
//!
//! [`Scenario::world`] is the world actually flown (explicit obstacles plus
//! the procedural forest), serialisable as `world.json`.

#![warn(missing_docs)]

mod error;
mod scenario;
mod schema;
mod source;
mod validate;
mod world;

pub use error::{ConfigError, Diagnostic};
pub use scenario::{load, parse};
pub use schema::{
    Comms, Formation, Mission, Mode, Obstacle, Planner, RandomForest, Run, Safety, Scenario,
    Sensing, Shape, Transport, Vehicle, Weights, World,
};
pub use world::WorldSpec;

/// The built-in scenario of `launcher run` without CONFIG: thesis scenario 1.
pub const FOREST_TOML: &str = include_str!("../../../configs/forest.toml");

/// Thesis scenario 2, `configs/urban.toml` (a template of `launcher campaign`).
pub const URBAN_TOML: &str = include_str!("../../../configs/urban.toml");
