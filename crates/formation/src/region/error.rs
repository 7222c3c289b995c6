//! Errors of the region module (§3.5).

use thiserror::Error;

/// Why a region could not be computed.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum RegionError {
    /// The seed (the intermediate waypoint of Alg. 3.4 step 1) coincides
    /// with an obstacle point or lies inside an obstacle polytope, so no
    /// obstacle-free region can contain it.
    #[error("the seed lies in an obstacle")]
    SeedInObstacle,
    /// The seed violates a row of the bounding polytope.
    #[error("the seed lies outside the bounds")]
    SeedOutsideBounds,
    /// The polytope has no interior (its rows are infeasible or it is flat).
    #[error("the polytope is empty or has no interior")]
    EmptyPolytope,
    /// The polytope is unbounded (always include the bounding box).
    #[error("the polytope is unbounded")]
    Unbounded,
    /// An input value (seed, obstacle, row) is not finite.
    #[error("non-finite input: {0}")]
    NonFinite(&'static str),
    /// A settings field is out of range.
    #[error("invalid settings: {0}")]
    InvalidSettings(&'static str),
    /// The conic solver did not reach a usable solution.
    #[error("solver failed: {0}")]
    Solver(String),
}
