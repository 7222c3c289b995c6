//! State beacons (issue 12): `fc/<mission>/beacon`, one hop, at the
//! setpoint rate.
//!
//! Every agent publishes its UAV's state each setpoint period and keeps
//! its neighbours' latest ones; the separation filter reads them
//! (`formation::safety`). worldsim still tells each agent only about its
//! own UAV: what an agent knows of another UAV comes from that UAV's
//! agent. A received beacon is dropped and counted if it is the agent's
//! own, does not decode, belongs to another mission, or carries a
//! non-finite number.

use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::error::{OpenError, RecvError, SendError};
use crate::mission::mission_hash;
use crate::port::{Inbox, MissionNode, Outbox};
use crate::wire;

/// Service name tail of the beacon service.
pub const BEACON_SERVICE: &str = "beacon";

/// One UAV's state as its agent reports it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BeaconMsg {
    /// [`mission_hash`] of the mission.
    pub mission: u64,
    /// Sender (UAV id).
    pub id: u32,
    /// Planning step.
    pub step: u64,
    /// Setpoint period within the step.
    pub tick: u32,
    /// Simulated (vehicle) time of the state (s).
    pub t: f64,
    /// Position, world frame (m).
    pub position: [f64; 3],
    /// Velocity, world frame (m/s).
    pub velocity: [f64; 3],
    /// The velocity the agent commands for this period (m/s).
    pub setpoint: [f64; 3],
}

impl BeaconMsg {
    fn is_finite(&self) -> bool {
        self.t.is_finite()
            && self
                .position
                .iter()
                .chain(&self.velocity)
                .chain(&self.setpoint)
                .all(|v| v.is_finite())
    }
}

/// A received beacon for agent `id` of the mission with hash `mission`,
/// or `None` (dropped and counted by the caller) when it does not decode,
/// is another mission's, carries `id` itself (forged or own) or a
/// non-finite number. The same check on every transport.
pub(crate) fn accept_beacon(bytes: &[u8], mission: u64, id: u32) -> Option<BeaconMsg> {
    wire::decode::<BeaconMsg>(bytes)
        .ok()
        .filter(|m| m.mission == mission && m.id != id && m.is_finite())
}

/// One agent's beacon publisher and subscriber.
#[derive(Debug)]
pub struct BeaconLink {
    inbox: Inbox,
    outbox: Outbox,
    id: u32,
    mission: u64,
    rejected: u64,
}

impl BeaconLink {
    /// Opens the mission's beacon service for agent `id`.
    pub fn open(node: &MissionNode, id: u32) -> Result<Self, OpenError> {
        let spec = node.settings().beacon();
        // Woken by the doorbell of the service, slot = agent id, as the
        // swarm bus (`crate::doorbell`).
        let slot = id as usize;
        let inbox = node.rung_inbox(BEACON_SERVICE, &spec, slot)?;
        let outbox = node.rung_outbox(BEACON_SERVICE, &spec, Some(slot))?;
        Ok(Self {
            inbox,
            outbox,
            id,
            mission: mission_hash(node.mission().as_str()),
            rejected: 0,
        })
    }

    /// Publishes `msg` and wakes the receivers.
    pub fn send(&self, msg: &BeaconMsg) -> Result<(), SendError> {
        self.outbox.send(&wire::encode(msg)?)
    }

    /// The next valid beacon of another agent, or `None` after `timeout`.
    pub fn recv(&mut self, timeout: Duration) -> Result<Option<BeaconMsg>, RecvError> {
        self.recv_awaiting(timeout, 1)
    }

    /// [`BeaconLink::recv`] by a caller that waits for the beacons of
    /// `awaited` peers: it sleeps until that many have been sent (or the
    /// timeout), not for each (`crate::doorbell`).
    pub fn recv_awaiting(
        &mut self,
        timeout: Duration,
        awaited: u32,
    ) -> Result<Option<BeaconMsg>, RecvError> {
        let own = self.outbox.id();
        let (id, mission) = (self.id, self.mission);
        let rejected = &mut self.rejected;
        self.inbox.recv_with(timeout, awaited, |_, sample| {
            if sample.origin() == own {
                return None;
            }
            let m = accept_beacon(sample.payload(), mission, id);
            *rejected += u64::from(m.is_none());
            m
        })
    }

    /// Dropped beacons (undecodable, foreign, forged own id, non-finite).
    pub fn rejected(&self) -> u64 {
        self.rejected
    }
}
