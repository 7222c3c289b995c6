//! The swarm bus over Zenoh: [`ZenohSwarmLink`], a [`consensus::Link`].
//! Agent `i` publishes on `fc/<mission>/swarm/<i>` and subscribes to
//! `fc/<mission>/swarm/*`, one queue per sender key (as iceoryx2 keeps one
//! per publisher); every received sample gets the checks of
//! [`crate::swarm`] (own sender, oversized, decode, version, mission;
//! counted in [`RejectCounts`]). The own publications never come back
//! (remote destinations only), so `own` counts forged own sender ids
//! alone. Publications wait for room in a peer's transmit queue rather
//! than being dropped for it: a round's message must reach every member.

use std::time::Duration;

use consensus::{Envelope, Link, LinkError};
use zenoh::qos::CongestionControl;

use super::inbox::{Inbox, Outbox};
use super::node::ZenohNode;
use crate::error::{OpenError, RecvError, SendError};
use crate::swarm::{HEADER_SLACK, RejectCounts, SWARM_SERVICE, classify};
use crate::transport::SwarmPort;
use crate::wire;

/// Swarm messages queued per sender before its oldest is dropped
/// (iceoryx2 queues `swarm_buffer` per publisher and wakes the agent per
/// sample; here a step's messages of one sender may arrive while the
/// agent flies its setpoints, so the queue holds several rounds).
pub const SWARM_QUEUE_PER_SENDER: usize = 64;

/// One agent's link to the swarm bus of its mission over Zenoh.
#[derive(Debug)]
pub struct ZenohSwarmLink {
    inbox: Inbox,
    outbox: Outbox,
    agent_id: u32,
    mission: u64,
    rejected: RejectCounts,
}

impl ZenohSwarmLink {
    /// Subscribes, then declares the publisher (as on iceoryx2, so the
    /// first send already reaches every peer that opened earlier).
    pub fn open(node: &ZenohNode, agent_id: u32) -> Result<Self, OpenError> {
        let s = node.settings();
        let key = node.key(SWARM_SERVICE);
        let inbox = Inbox::open(
            node.session(),
            format!("{key}/*"),
            SWARM_QUEUE_PER_SENDER,
            s.max_agents + s.extra_participants,
        )?;
        let outbox = Outbox::open(
            node.session(),
            format!("{key}/{agent_id}"),
            s.swarm_slice_len,
            CongestionControl::Block,
        )?;
        Ok(Self {
            inbox,
            outbox,
            agent_id,
            mission: node.mission().hash(),
            rejected: RejectCounts::default(),
        })
    }

    /// Dropped messages so far, per reason.
    pub fn rejected(&self) -> RejectCounts {
        self.rejected
    }

    /// Encodes and publishes `env`.
    pub fn send_envelope(&self, env: &Envelope) -> Result<(), SendError> {
        self.outbox.send(&wire::encode_envelope(env)?)
    }

    /// The next valid envelope from another agent, or `None` after
    /// `timeout`; invalid messages are dropped and counted on the way.
    pub fn recv_envelope(&mut self, timeout: Duration) -> Result<Option<Envelope>, RecvError> {
        let max_len = self.outbox.max_len();
        let (agent_id, mission) = (self.agent_id, self.mission);
        let rejected = &mut self.rejected;
        self.inbox.recv_with(timeout, |_, bytes| {
            match classify(bytes, max_len, mission, agent_id) {
                Ok(env) => Some(env),
                Err(reason) => {
                    *reason.counter(rejected) += 1;
                    None
                }
            }
        })
    }
}

impl Link for ZenohSwarmLink {
    fn send(&mut self, env: &Envelope) -> Result<(), LinkError> {
        self.send_envelope(env)
            .map_err(|e| LinkError::Transport(e.to_string()))
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Envelope>, LinkError> {
        self.recv_envelope(timeout)
            .map_err(|e| LinkError::Transport(e.to_string()))
    }

    /// The swarm size limit minus [`HEADER_SLACK`], as on iceoryx2, so both
    /// transports split a round's message into the same parts.
    fn max_message_len(&self) -> usize {
        self.outbox.max_len() - HEADER_SLACK
    }
}

impl SwarmPort for ZenohSwarmLink {
    fn rejected(&self) -> RejectCounts {
        self.rejected
    }
    fn send_raw(&mut self, bytes: &[u8]) -> Result<(), SendError> {
        self.outbox.send(bytes)
    }
}
