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

use crate::beacon::BeaconMsg;
use crate::error::SendError;

/// Service name tail: `telemetry/<id>`.
pub const TELEMETRY_SERVICE: &str = "telemetry";

/// One UAV's state and what its group decided, once per setpoint period.
/// In JSON the state's fields are at the top level: `mission` (the
/// mission id's hash), `id`, `step`, `tick`, `t`, `position`, `velocity`,
/// `setpoint`, beside `mission_id`, `group`, `heading_deg` and `target`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TelemetryMsg {
    /// Mission id (as on the command line).
    pub mission_id: String,
    /// The state, as the agent beacons it to its neighbours.
    #[serde(flatten)]
    pub state: BeaconMsg,
    /// The UAV's group (its smallest member id), as in steps.csv.
    pub group: u32,
    /// The group's agreed heading (degrees; `null` when it has none).
    pub heading_deg: Option<f64>,
    /// The target the planner gave this UAV for the step (`null`: hold).
    pub target: Option<[f64; 3]>,
}

/// A publisher of one UAV's telemetry.
pub trait TelemetryPort {
    /// Publishes `msg`; a reader that cannot keep up loses samples, the
    /// mission never waits for it.
    fn publish(&self, msg: &TelemetryMsg) -> Result<(), SendError>;
}
