//! The telemetry publisher over Zenoh ([`crate::telemetry`]).

use zenoh::qos::CongestionControl;

use super::inbox::Outbox;
use super::node::ZenohNode;
use crate::error::{OpenError, SendError};
use crate::telemetry::{TELEMETRY_SERVICE, TelemetryMsg, TelemetryPort};

/// Largest telemetry sample (bytes): a message is about 400.
const MAX_LEN: usize = 4096;

/// Agent `id`'s publisher on `fc/<mission>/telemetry/<id>`.
#[derive(Debug)]
pub struct ZenohTelemetry {
    outbox: Outbox,
}

impl ZenohTelemetry {
    /// Declares the publisher (samples dropped, never waited for, when a
    /// reader's link is congested).
    pub fn open(node: &ZenohNode, id: u32) -> Result<Self, OpenError> {
        Ok(Self {
            outbox: Outbox::open(
                node.session(),
                node.key(&format!("{TELEMETRY_SERVICE}/{id}")),
                MAX_LEN,
                CongestionControl::Drop,
            )?,
        })
    }
}

impl TelemetryPort for ZenohTelemetry {
    fn publish(&self, msg: &TelemetryMsg) -> Result<(), SendError> {
        let json = serde_json::to_vec(msg).map_err(|e| SendError::Publish(e.to_string()))?;
        self.outbox.send(&json)
    }
}
