//! worldsim ↔ agent services of one mission (DESIGN §1, §3 steps 1 and 8).
//!
//! * `fc/<mission>/sense/<id>`: worldsim publishes UAV `id`'s own state
//!   and lidar scan ([`SenseMsg`]); its event service of the same name
//!   wakes the agent.
//!   Lockstep per setpoint period: tick 0 of a planning step carries the
//!   scan, the other ticks the state alone.
//! * `fc/<mission>/cmd/<id>`: agent `id` publishes its setpoint of each
//!   tick ([`CommandMsg`]); all agents notify one shared event service
//!   `fc/<mission>/cmd`, so worldsim waits on a single listener for a
//!   command of any UAV.
//!
//! Samples that do not decode, or carry another UAV id than their
//! service's, are dropped and counted ([`SenseSubscriber::rejected`],
//! [`CommandSubscriber::rejected`]).

use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::error::{OpenError, RecvError, SendError};
use crate::port::{Inbox, MissionNode, Outbox};
use crate::wire;

/// Service name tail of UAV `id`'s sense service.
pub fn sense_service(id: u32) -> String {
    format!("sense/{id}")
}

/// Service name tail of UAV `id`'s command service.
pub fn cmd_service(id: u32) -> String {
    format!("cmd/{id}")
}

/// The event service all command publishers notify.
pub const CMD_EVENT: &str = "cmd";

/// A received sense message for UAV `id`, or `None` (dropped and counted
/// by the caller) when it does not decode or is another UAV's. The same
/// check on every transport.
pub(crate) fn accept_sense(bytes: &[u8], id: u32) -> Option<SenseMsg> {
    wire::decode::<SenseMsg>(bytes).ok().filter(|m| m.id == id)
}

/// A received command on UAV `id`'s service, or `None` (dropped and
/// counted by the caller) when it does not decode or names another UAV.
pub(crate) fn accept_command(bytes: &[u8], id: u32) -> Option<CommandMsg> {
    wire::decode::<CommandMsg>(bytes)
        .ok()
        .filter(|m| m.id == id)
}

/// What worldsim tells one agent each setpoint period: its own state, and
/// at the first period of a planning step (tick 0) its own lidar scan.
/// Nothing else about the world reaches an agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SenseMsg {
    /// Planning step the state belongs to.
    pub step: u64,
    /// Setpoint period within the step (0: the planning tick, with the scan).
    pub tick: u32,
    /// Simulated time (s).
    pub t: f64,
    /// UAV id.
    pub id: u32,
    /// Position, world frame (m).
    pub position: [f64; 3],
    /// Velocity, world frame (m/s).
    pub velocity: [f64; 3],
    /// Lidar hits, world frame (m); at most channels × points per channel
    /// (16 × 360 = 5760 points ≈ 69 kB).
    pub scan: Vec<[f32; 3]>,
}

/// What a setpoint asks of the vehicle (the autopilot's setpoint kinds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Motion {
    /// Hover where the UAV is when the setpoint arrives.
    Hold,
    /// Fly to `target` (world frame, m) with velocity feed-forward
    /// `velocity` (m/s): the planner's command.
    Position {
        /// Position target.
        target: [f64; 3],
        /// Velocity feed-forward.
        velocity: [f64; 3],
    },
    /// Fly this velocity (world frame, m/s), no position loop: the
    /// separation filter's command.
    Velocity([f64; 3]),
}

/// What an agent tells worldsim each setpoint period.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandMsg {
    /// Planning step the setpoint answers.
    pub step: u64,
    /// Setpoint period within the step.
    pub tick: u32,
    /// UAV id.
    pub id: u32,
    /// The setpoint.
    pub motion: Motion,
}

/// worldsim's publisher of one UAV's [`SenseMsg`].
#[derive(Debug)]
pub struct SensePublisher {
    outbox: Outbox,
    id: u32,
}

impl SensePublisher {
    /// Opens `sense/<id>` for publishing.
    pub fn open(node: &MissionNode, id: u32) -> Result<Self, OpenError> {
        let tail = sense_service(id);
        let outbox = node.outbox(&tail, &tail, &node.settings().sense())?;
        Ok(Self { outbox, id })
    }

    /// The UAV id.
    pub fn id(&self) -> u32 {
        self.id
    }

    /// Sends `msg` (whose `id` should be this publisher's) and wakes the agent.
    pub fn send(&self, msg: &SenseMsg) -> Result<(), SendError> {
        self.outbox.send(&wire::encode(msg)?)
    }
}

/// An agent's subscriber of its own [`SenseMsg`].
#[derive(Debug)]
pub struct SenseSubscriber {
    inbox: Inbox,
    id: u32,
    rejected: u64,
}

impl SenseSubscriber {
    /// Opens `sense/<id>` for receiving.
    pub fn open(node: &MissionNode, id: u32) -> Result<Self, OpenError> {
        let tail = sense_service(id);
        let inbox = node.inbox(std::slice::from_ref(&tail), &tail, &node.settings().sense())?;
        Ok(Self {
            inbox,
            id,
            rejected: 0,
        })
    }

    /// The next message for this UAV, or `None` after `timeout`.
    pub fn recv(&mut self, timeout: Duration) -> Result<Option<SenseMsg>, RecvError> {
        let id = self.id;
        let rejected = &mut self.rejected;
        self.inbox.recv_with(timeout, 1, |_, s| {
            let m = accept_sense(s.payload(), id);
            *rejected += u64::from(m.is_none());
            m
        })
    }

    /// Dropped samples (undecodable or for another id).
    pub fn rejected(&self) -> u64 {
        self.rejected
    }
}

/// An agent's publisher of its [`CommandMsg`].
#[derive(Debug)]
pub struct CommandPublisher {
    outbox: Outbox,
    id: u32,
}

impl CommandPublisher {
    /// Opens `cmd/<id>` for publishing (notifying the shared `cmd` event).
    pub fn open(node: &MissionNode, id: u32) -> Result<Self, OpenError> {
        let outbox = node.outbox(&cmd_service(id), CMD_EVENT, &node.settings().cmd())?;
        Ok(Self { outbox, id })
    }

    /// The UAV id.
    pub fn id(&self) -> u32 {
        self.id
    }

    /// Sends `msg` and wakes worldsim.
    pub fn send(&self, msg: &CommandMsg) -> Result<(), SendError> {
        self.outbox.send(&wire::encode(msg)?)
    }
}

/// worldsim's subscriber of the commands of many UAVs, one listener for all.
#[derive(Debug)]
pub struct CommandSubscriber {
    inbox: Inbox,
    ids: Vec<u32>,
    rejected: u64,
}

impl CommandSubscriber {
    /// Opens `cmd/<id>` for every id in `ids`, plus the shared `cmd` listener.
    pub fn open(node: &MissionNode, ids: &[u32]) -> Result<Self, OpenError> {
        let tails: Vec<String> = ids.iter().map(|&id| cmd_service(id)).collect();
        let inbox = node.inbox(&tails, CMD_EVENT, &node.settings().cmd())?;
        Ok(Self {
            inbox,
            ids: ids.to_vec(),
            rejected: 0,
        })
    }

    /// The next command of any UAV, or `None` after `timeout`.
    pub fn recv(&mut self, timeout: Duration) -> Result<Option<CommandMsg>, RecvError> {
        let ids = &self.ids;
        let rejected = &mut self.rejected;
        self.inbox.recv_with(timeout, 1, |i, s| {
            let m = accept_command(s.payload(), ids[i]);
            *rejected += u64::from(m.is_none());
            m
        })
    }

    /// Dropped samples (undecodable or on another UAV's service).
    pub fn rejected(&self) -> u64 {
        self.rejected
    }
}
