//! The world services and the beacons over Zenoh, with the checks of
//! [`crate::world`] and [`crate::beacon`]: `sense/<id>` (worldsim → agent),
//! `cmd/<id>` (agent → worldsim, which subscribes to `cmd/*` once and
//! takes the UAV id from the key) and `beacon/<id>` (agent `id` to every
//! agent, which subscribes to `beacon/*`). A message longer than its
//! service's limit is dropped and counted like one that does not decode
//! (on iceoryx2 it cannot arrive). Commands wait for room in worldsim's
//! transmit queue (lockstep waits for every one); sense messages (resent
//! by worldsim) and beacons (one per setpoint period) are dropped for a
//! peer whose queue is full.

use std::time::Duration;

use zenoh::qos::CongestionControl;

use super::inbox::{Inbox, Outbox};
use super::node::ZenohNode;
use crate::beacon::{BEACON_SERVICE, BeaconMsg, accept_beacon};
use crate::error::{OpenError, RecvError, SendError};
use crate::transport::{BeaconPort, CommandSink, CommandSource, SenseSink, SenseSource};
use crate::wire;
use crate::world::{
    CommandMsg, SenseMsg, accept_command, accept_sense, cmd_service, sense_service,
};

/// Sense messages an agent's queue holds (it reads each tick's in turn).
const SENSE_QUEUE: usize = 4;
/// Messages per sender in the command and beacon queues.
const QUEUE_PER_SENDER: usize = 16;

/// An agent's receiver of its own UAV's sense messages.
#[derive(Debug)]
pub struct ZenohSenseSource {
    inbox: Inbox,
    id: u32,
    max_len: usize,
    rejected: u64,
}

impl ZenohSenseSource {
    /// Subscribes to `sense/<id>`.
    pub fn open(node: &ZenohNode, id: u32) -> Result<Self, OpenError> {
        Ok(Self {
            inbox: Inbox::open(node.session(), node.key(&sense_service(id)), SENSE_QUEUE, 1)?,
            id,
            max_len: node.settings().sense_slice_len,
            rejected: 0,
        })
    }
}

impl SenseSource for ZenohSenseSource {
    fn recv(&mut self, timeout: Duration) -> Result<Option<SenseMsg>, RecvError> {
        let (id, max_len) = (self.id, self.max_len);
        let rejected = &mut self.rejected;
        self.inbox.recv_with(timeout, |_, bytes| {
            let m = (bytes.len() <= max_len)
                .then(|| accept_sense(bytes, id))
                .flatten();
            *rejected += u64::from(m.is_none());
            m
        })
    }
    fn rejected(&self) -> u64 {
        self.rejected
    }
}

/// worldsim's sender of one UAV's sense messages.
#[derive(Debug)]
pub struct ZenohSenseSink {
    outbox: Outbox,
    id: u32,
}

impl ZenohSenseSink {
    /// Declares the publisher on `sense/<id>`.
    pub fn open(node: &ZenohNode, id: u32) -> Result<Self, OpenError> {
        Ok(Self {
            outbox: Outbox::open(
                node.session(),
                node.key(&sense_service(id)),
                node.settings().sense_slice_len,
                CongestionControl::Drop,
            )?,
            id,
        })
    }
}

impl SenseSink for ZenohSenseSink {
    fn id(&self) -> u32 {
        self.id
    }
    fn send(&self, msg: &SenseMsg) -> Result<(), SendError> {
        self.outbox.send(&wire::encode(msg)?)
    }
}

/// An agent's sender of its setpoints.
#[derive(Debug)]
pub struct ZenohCommandSink {
    outbox: Outbox,
}

impl ZenohCommandSink {
    /// Declares the publisher on `cmd/<id>`.
    pub fn open(node: &ZenohNode, id: u32) -> Result<Self, OpenError> {
        Ok(Self {
            outbox: Outbox::open(
                node.session(),
                node.key(&cmd_service(id)),
                node.settings().cmd_slice_len,
                CongestionControl::Block,
            )?,
        })
    }
}

impl CommandSink for ZenohCommandSink {
    fn send(&self, msg: &CommandMsg) -> Result<(), SendError> {
        self.outbox.send(&wire::encode(msg)?)
    }
}

/// worldsim's receiver of every UAV's setpoints (one subscriber, `cmd/*`).
#[derive(Debug)]
pub struct ZenohCommandSource {
    inbox: Inbox,
    /// `fc/<mission>/cmd/`: the key of UAV `id` is this plus `id`.
    prefix: String,
    ids: Vec<u32>,
    max_len: usize,
    rejected: u64,
}

impl ZenohCommandSource {
    /// Subscribes to `cmd/*`; commands of UAVs outside `ids` are dropped.
    pub fn open(node: &ZenohNode, ids: &[u32]) -> Result<Self, OpenError> {
        let s = node.settings();
        let prefix = format!("{}/", node.key("cmd"));
        Ok(Self {
            inbox: Inbox::open(
                node.session(),
                format!("{prefix}*"),
                QUEUE_PER_SENDER,
                ids.len() + s.extra_participants,
            )?,
            prefix,
            ids: ids.to_vec(),
            max_len: s.cmd_slice_len,
            rejected: 0,
        })
    }
}

impl CommandSource for ZenohCommandSource {
    fn recv(&mut self, timeout: Duration) -> Result<Option<CommandMsg>, RecvError> {
        let (ids, prefix, max_len) = (&self.ids, &self.prefix, self.max_len);
        let rejected = &mut self.rejected;
        self.inbox.recv_with(timeout, |key, bytes| {
            let id = key
                .strip_prefix(prefix.as_str())
                .and_then(|t| t.parse::<u32>().ok())
                .filter(|id| ids.contains(id));
            let m = id
                .filter(|_| bytes.len() <= max_len)
                .and_then(|id| accept_command(bytes, id));
            *rejected += u64::from(m.is_none());
            m
        })
    }
    fn rejected(&self) -> u64 {
        self.rejected
    }
}

/// One agent's beacon publisher and subscriber on `beacon`.
#[derive(Debug)]
pub struct ZenohBeacons {
    inbox: Inbox,
    outbox: Outbox,
    id: u32,
    mission: u64,
    rejected: u64,
}

impl ZenohBeacons {
    /// Subscribes to and publishes on `beacon`.
    pub fn open(node: &ZenohNode, id: u32) -> Result<Self, OpenError> {
        let s = node.settings();
        let key = node.key(BEACON_SERVICE);
        Ok(Self {
            inbox: Inbox::open(
                node.session(),
                format!("{key}/*"),
                QUEUE_PER_SENDER,
                s.max_agents + s.extra_participants,
            )?,
            outbox: Outbox::open(
                node.session(),
                format!("{key}/{id}"),
                s.beacon_slice_len,
                CongestionControl::Drop,
            )?,
            id,
            mission: node.mission().hash(),
            rejected: 0,
        })
    }
}

impl BeaconPort for ZenohBeacons {
    fn send(&self, msg: &BeaconMsg) -> Result<(), SendError> {
        self.outbox.send(&wire::encode(msg)?)
    }
    fn recv(&mut self, timeout: Duration) -> Result<Option<BeaconMsg>, RecvError> {
        let (id, mission, max_len) = (self.id, self.mission, self.outbox.max_len());
        let rejected = &mut self.rejected;
        self.inbox.recv_with(timeout, |_, bytes| {
            let m = (bytes.len() <= max_len)
                .then(|| accept_beacon(bytes, mission, id))
                .flatten();
            *rejected += u64::from(m.is_none());
            m
        })
    }
    fn rejected(&self) -> u64 {
        self.rejected
    }
}
