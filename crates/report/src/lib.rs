//! The flight log of a mission and what is computed from it: the JSON-line
//! events that `worldsim` and `agent` print for the launcher ([`events`]),
//! the output files of DESIGN §8 ([`files`]) and the metrics of chapters 4
//! and 5 ([`metrics`]).
#![warn(missing_docs)]

pub mod events;
pub mod files;
pub mod metrics;
