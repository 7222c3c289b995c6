//! Typed errors of the simulation library.

use thiserror::Error;

/// Everything that can be rejected by the simulation library.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// A parameter is out of its documented range (or NaN).
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Field name, as in the params struct.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// What the valid range is.
        reason: &'static str,
    },
    /// An obstacle of the world is degenerate (non-positive size, NaN).
    #[error("obstacle {index} is invalid: {reason}")]
    InvalidObstacle {
        /// Index in `World::obstacles`.
        index: usize,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// World bounds are NaN or `min > max` on some axis.
    #[error("world bounds are invalid (need finite min <= max)")]
    InvalidBounds,
    /// A vector input (start, target) has a NaN or infinite component.
    #[error("{what} is not finite")]
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// A UAV id outside `0..count`.
    #[error("no UAV with id {id} (the simulation has {count})")]
    NoSuchUav {
        /// Requested id.
        id: usize,
        /// Number of simulated UAVs.
        count: usize,
    },
}

/// The range checks of the params structs' `validate`: every `positive`
/// value finite and `> 0`, every `non_negative` value finite and `>= 0`;
/// the first one out of range is the error.
pub(crate) fn check_ranges(
    positive: &[(&'static str, f64)],
    non_negative: &[(&'static str, f64)],
) -> Result<(), SimError> {
    for &(name, value) in positive {
        if !(value.is_finite() && value > 0.0) {
            return Err(SimError::InvalidParameter {
                name,
                value,
                reason: "must be finite and > 0",
            });
        }
    }
    for &(name, value) in non_negative {
        if !(value.is_finite() && value >= 0.0) {
            return Err(SimError::InvalidParameter {
                name,
                value,
                reason: "must be finite and >= 0",
            });
        }
    }
    Ok(())
}
