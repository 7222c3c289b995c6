//! What one formation optimization is given (eq. 3-13 … 3-18): the
//! [`FormationInput`] with its cost [`Weights`], the check of its ranges
//! ([`validate`]) and the errors of the optimization ([`OptimizeError`]).
//! Both the problem forms (`problem.rs`) and the entry points
//! (`formation.rs`) take it.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::sqp::SqpError;
use crate::region::Polytope;
use crate::shape::{Frame, ShapeKind};

/// Weights of the cost terms of eq. (3-14).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    /// Translational weight `w_t` (eq. 3-15), per m².
    pub w_t: f64,
    /// Size weight `w_s` (eq. 3-16), per m².
    pub w_s: f64,
    /// Rotational weight `w_r` (eq. 3-17), per rad².
    pub w_r: f64,
}

/// Everything one formation optimization needs (eq. 3-13 … 3-18).
#[derive(Clone, Debug)]
pub struct FormationInput<'a> {
    /// Shape family of this candidate.
    pub kind: ShapeKind,
    /// Number of robots `n ≥ 1`.
    pub n: usize,
    /// Formation frame (forward towards the goal).
    pub frame: Frame,
    /// Intermediate waypoint `X_G`, m (eq. 3-15).
    pub waypoint: Vector3<f64>,
    /// Obstacle-free convex region `A x ≤ b` (eq. 3-11), unit-norm rows.
    pub region: &'a Polytope<3>,
    /// Distance by which every row is tightened (body radius + margin), m.
    pub shrink: f64,
    /// Cost weights of eq. (3-14).
    pub weights: Weights,
    /// Preferred size `s_pref`, m; also the upper bound on `s`.
    pub s_pref: f64,
    /// Lower bound on the size, m (`0 < s_lower ≤ s_pref`).
    pub s_lower: f64,
    /// Preferred rotation `θ_pref`, rad (eq. 3-17), `|θ_pref| ≤ θ_max`.
    pub theta_pref: f64,
    /// Bound on the rotation `|θ| ≤ θ_max`, rad (`≥ 0`).
    pub theta_max: f64,
    /// Switching cost `c_sw ≥ 0` added when `kind ≠ preferred` (eq. 3-18).
    pub switch_cost: f64,
    /// The preferred shape `F_pref` (eq. 3-18).
    pub preferred: ShapeKind,
    /// The group's previous rotation θ, rad (0: none). Of two mirror
    /// solutions `±θ` the one on its side is kept unless the other is
    /// cheaper by [`ROTATION_KEEP`] of the cost (a departure from the
    /// thesis, docs/design-notes.md).
    pub prev_rotation: f64,
}

/// The relative cost margin by which a rotation on the other side of
/// `θ_pref` than the previous one must be cheaper to be chosen (see
/// [`FormationInput::prev_rotation`]). A rotated hexagon in a symmetric
/// gap found `+θ` and `−θ` within a hair of each other and flipped
/// between them every few steps: every flip swaps UAVs vertically.
pub const ROTATION_KEEP: f64 = 0.5;

/// Why no formation was returned.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum OptimizeError {
    /// An input field is NaN, infinite or out of range.
    #[error("invalid formation input `{field}`")]
    InvalidInput {
        /// The offending field.
        field: &'static str,
    },
    /// The region cannot hold the shape at `s_lower` for any `|θ| ≤ θ_max`.
    #[error("region cannot hold the formation at s_lower with |θ| ≤ θ_max")]
    Infeasible,
    /// `optimize_candidates` was given no candidate.
    #[error("no candidate shapes")]
    NoCandidates,
    /// Phase 1 found the problem feasible but no feasible point survived the
    /// final check (numerical failure).
    #[error("no feasible formation found although the region is feasible")]
    SolverFailed,
    /// Bad SQP settings.
    #[error(transparent)]
    Sqp(#[from] SqpError),
}

/// Checks every field of `input` (see the field docs for the ranges).
pub(crate) fn validate(input: &FormationInput) -> Result<(), OptimizeError> {
    let bad = |field: &'static str| Err(OptimizeError::InvalidInput { field });
    let unit = |v: &Vector3<f64>| v.iter().all(|c| c.is_finite()) && (v.norm() - 1.0).abs() < 1e-6;
    if input.n == 0 {
        return bad("n");
    }
    if !unit(&input.frame.forward) || !unit(&input.frame.right) {
        return bad("frame");
    }
    if input.frame.forward.dot(&input.frame.right).abs() > 1e-6 {
        return bad("frame");
    }
    if !input.waypoint.iter().all(|c| c.is_finite()) {
        return bad("waypoint");
    }
    let r = input.region;
    if r.a.len() != r.b.len()
        || r.b.iter().any(|b| !b.is_finite())
        || r.a.iter().any(|a| !a.iter().all(|c| c.is_finite()))
    {
        return bad("region");
    }
    let nonneg = |v: f64| v.is_finite() && v >= 0.0;
    if !nonneg(input.shrink) {
        return bad("shrink");
    }
    let w = &input.weights;
    if !nonneg(w.w_t) || !nonneg(w.w_s) || !nonneg(w.w_r) {
        return bad("weights");
    }
    if !(input.s_lower.is_finite() && input.s_lower > 0.0) {
        return bad("s_lower");
    }
    if !(input.s_pref.is_finite() && input.s_pref >= input.s_lower) {
        return bad("s_pref");
    }
    if !nonneg(input.theta_max) {
        return bad("theta_max");
    }
    if !(input.theta_pref.is_finite() && input.theta_pref.abs() <= input.theta_max) {
        return bad("theta_pref");
    }
    if !nonneg(input.switch_cost) {
        return bad("switch_cost");
    }
    Ok(())
}
