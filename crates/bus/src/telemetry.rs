//! `fc/<mission>/telemetry/<id>` (issue 15): what one UAV is doing, in
//! JSON, for tools nobody here wrote (a Python script with the
//! `eclipse-zenoh` package, a Foxglove bridge, a ground station).
//!
//! Every agent publishes one [`TelemetryMsg`] per setpoint period over
//! Zenoh. Unlike every other service it is not [`crate::wire`]: the
//! readers are outside programs, and JSON is what they all read. Nothing
//! in the mission subscribes to it. iceoryx2 missions do not publish it
//! (shared memory needs the reader to speak iceoryx2 and our wire format;
//! the beacons carry the same state there).

use serde::{Deserialize, Serialize};

use crate::error::SendError;

/// Service name tail: `telemetry/<id>`.
pub const TELEMETRY_SERVICE: &str = "telemetry";

/// One UAV's state and what its group decided, once per setpoint period.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TelemetryMsg {
    /// Mission id (as on the command line).
    pub mission: String,
    /// UAV id.
    pub id: u32,
    /// Planning step.
    pub step: u64,
    /// Setpoint period within the step.
    pub tick: u32,
    /// Simulated time of the state (s).
    pub t: f64,
    /// Position, world frame (m).
    pub position: [f64; 3],
    /// Velocity, world frame (m/s).
    pub velocity: [f64; 3],
    /// The UAV's group (its smallest member id), as in steps.csv.
    pub group: u32,
    /// The group's agreed heading (degrees; `null` when it has none).
    pub heading_deg: Option<f64>,
    /// The target the planner gave this UAV for the step (`null`: hold).
    pub target: Option<[f64; 3]>,
    /// The velocity commanded for this period (m/s), after the separation
    /// filter.
    pub setpoint: [f64; 3],
}

/// A publisher of one UAV's telemetry.
pub trait TelemetryPort {
    /// Publishes `msg`; a reader that cannot keep up loses samples, the
    /// mission never waits for it.
    fn publish(&self, msg: &TelemetryMsg) -> Result<(), SendError>;
}
