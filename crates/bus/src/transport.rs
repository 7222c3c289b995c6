//! The one seam between the processes and the transport (issue 15).
//!
//! A process opens its [`Bus`] once — iceoryx2 shared memory on one host,
//! or Zenoh over TCP/UDP between hosts (cargo feature `zenoh`) — and asks
//! it for the ports it needs, as trait objects: the swarm link
//! ([`SwarmPort`], a [`consensus::Link`]), the world services
//! ([`SenseSource`] / [`SenseSink`], [`CommandSink`] / [`CommandSource`]),
//! the beacons ([`BeaconPort`]) and who is alive ([`Presence`]). Agent and
//! worldsim code is written once over these traits and never asks which
//! transport carries it.
//!
//! Both transports carry the same bytes ([`crate::wire`]) and apply the
//! same checks on receipt: a message that does not decode, belongs to
//! another mission or UAV, or is longer than the service's limit is dropped
//! and counted, never returned and never an error.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use consensus::{Envelope, Link, LinkError};

use crate::beacon::{BeaconLink, BeaconMsg};
use crate::error::{OpenError, RecvError, SendError};
use crate::liveness::{LivenessError, NodeInfo, NodeLiveness};
use crate::mission::MissionId;
use crate::port::{MissionNode, ServiceSettings};
use crate::role::Role;
use crate::swarm::{RejectCounts, SwarmLink};
use crate::telemetry::TelemetryPort;
use crate::world::{
    CommandMsg, CommandPublisher, CommandSubscriber, SenseMsg, SensePublisher, SenseSubscriber,
};

pub use consensus::Transport;

/// Whether this build carries the transport (Zenoh needs the `zenoh` cargo
/// feature).
pub fn is_built(t: Transport) -> bool {
    match t {
        Transport::Iceoryx2 => true,
        Transport::Zenoh => cfg!(feature = "zenoh"),
    }
}

/// How a Zenoh session is opened (ignored by iceoryx2).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ZenohOptions {
    /// A Zenoh JSON5 configuration file to start from (routers, TLS, access
    /// control); `None`: Zenoh's defaults in peer mode.
    pub config_file: Option<PathBuf>,
    /// Endpoints to listen on (`tcp/127.0.0.1:7447`); they replace the
    /// file's. Empty and no file: `tcp/127.0.0.1:0` (loopback, any port),
    /// so nothing is reachable from another host unless asked for.
    pub listen: Vec<String>,
    /// Endpoints to connect to (they replace the file's), retried until
    /// the peer listens.
    pub connect: Vec<String>,
    /// Multicast scouting: off unless asked for, so that concurrent
    /// missions on one network never find each other (this also overrides
    /// the file). Gossip over the configured links stays on.
    pub scouting: bool,
}

/// Everything [`Bus::open`] needs besides the mission and the role.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BusOptions {
    /// The transport.
    pub transport: Transport,
    /// Limits of every service (message sizes on both transports, queue
    /// and port counts on iceoryx2); equal in every process of a mission.
    pub settings: ServiceSettings,
    /// Zenoh session options.
    pub zenoh: ZenohOptions,
}

impl BusOptions {
    /// iceoryx2 with the limits of [`ServiceSettings::for_agents`]`(n)`.
    pub fn iceoryx2(n: usize) -> Self {
        Self {
            transport: Transport::Iceoryx2,
            settings: ServiceSettings::for_agents(n),
            zenoh: ZenohOptions::default(),
        }
    }
}

/// One agent's swarm link, on either transport.
pub trait SwarmPort: Link {
    /// Dropped messages so far, per reason.
    fn rejected(&self) -> RejectCounts;
    /// Broadcasts raw `bytes` as one message, unchecked beyond the size
    /// limit: fault injection and hostile-input tests only.
    fn send_raw(&mut self, bytes: &[u8]) -> Result<(), SendError>;
}

impl Link for Box<dyn SwarmPort> {
    fn send(&mut self, env: &Envelope) -> Result<(), LinkError> {
        (**self).send(env)
    }
    fn recv(&mut self, timeout: Duration) -> Result<Option<Envelope>, LinkError> {
        (**self).recv(timeout)
    }
    fn recv_awaiting(
        &mut self,
        timeout: Duration,
        awaited: usize,
    ) -> Result<Option<Envelope>, LinkError> {
        (**self).recv_awaiting(timeout, awaited)
    }
    fn max_message_len(&self) -> usize {
        (**self).max_message_len()
    }
    fn may_lose(&self) -> bool {
        (**self).may_lose()
    }
}

/// An agent's receiver of its own UAV's [`SenseMsg`].
pub trait SenseSource {
    /// The next message for this UAV, or `None` after `timeout`.
    fn recv(&mut self, timeout: Duration) -> Result<Option<SenseMsg>, RecvError>;
    /// Dropped messages (undecodable, oversized, for another UAV).
    fn rejected(&self) -> u64;
}

/// worldsim's sender of one UAV's [`SenseMsg`].
pub trait SenseSink {
    /// The UAV id.
    fn id(&self) -> u32;
    /// Sends `msg` (whose `id` should be this sink's).
    fn send(&self, msg: &SenseMsg) -> Result<(), SendError>;
}

/// An agent's sender of its setpoints.
pub trait CommandSink {
    /// Sends `msg`.
    fn send(&self, msg: &CommandMsg) -> Result<(), SendError>;
}

/// worldsim's receiver of the setpoints of many UAVs.
pub trait CommandSource {
    /// The next command of any UAV, or `None` after `timeout`.
    fn recv(&mut self, timeout: Duration) -> Result<Option<CommandMsg>, RecvError>;
    /// Dropped messages (undecodable, oversized, on another UAV's key).
    fn rejected(&self) -> u64;
}

/// One agent's beacon publisher and subscriber.
pub trait BeaconPort {
    /// Publishes `msg`.
    fn send(&self, msg: &BeaconMsg) -> Result<(), SendError>;
    /// The next valid beacon of another agent, or `None` after `timeout`.
    fn recv(&mut self, timeout: Duration) -> Result<Option<BeaconMsg>, RecvError>;
    /// [`BeaconPort::recv`] for a caller that waits for the beacons of
    /// `awaited` peers (each sends at least one more): a port may sleep
    /// until that many have been sent, never longer nor past `timeout`.
    /// The default wakes for each, as `recv`.
    fn recv_awaiting(
        &mut self,
        timeout: Duration,
        awaited: usize,
    ) -> Result<Option<BeaconMsg>, RecvError> {
        let _ = awaited;
        self.recv(timeout)
    }
    /// Dropped beacons (undecodable, foreign, forged own id, non-finite).
    fn rejected(&self) -> u64;
}

/// Which of a mission's agents may be alive: what the agent's liveness
/// checks ask of their swarm link (a silent peer whose process runs is
/// waited for, a dead one is not). [`Presence`] answers it on iceoryx2
/// and Zenoh.
pub trait AgentPresence {
    /// Of the agents `ids`, those that may be alive; `None` when the
    /// transport cannot tell (never give up on a peer for that).
    fn alive_agents(&self, ids: &BTreeSet<u32>) -> Option<BTreeSet<u32>>;
}

impl AgentPresence for Presence {
    fn alive_agents(&self, ids: &BTreeSet<u32>) -> Option<BTreeSet<u32>> {
        Presence::alive_agents(self, ids)
    }
}

/// Who is alive in a mission, as the transport sees it: iceoryx2 node
/// states, or Zenoh liveliness tokens. Cheap to clone.
#[derive(Debug, Clone)]
pub enum Presence {
    /// iceoryx2: the node files of this mission, and the processes of the
    /// agents seen alive in them (see [`Presence::alive_agents`]).
    Iceoryx2(MissionId, Arc<Mutex<BTreeMap<u32, ProcessMark>>>),
    /// Zenoh: the liveliness tokens this session has seen.
    #[cfg(feature = "zenoh")]
    Zenoh(std::sync::Arc<crate::zenoh_port::ZenohPresence>),
}

impl Presence {
    /// The mission's processes with their state. On Zenoh a process whose
    /// token was withdrawn (it exited, was killed, or its link broke:
    /// Zenoh cannot tell these apart) is `Dead`; one never seen is absent.
    pub fn list_nodes(&self) -> Result<Vec<NodeInfo>, LivenessError> {
        match self {
            Presence::Iceoryx2(m, _) => crate::liveness::list_nodes(m.as_str()),
            #[cfg(feature = "zenoh")]
            Presence::Zenoh(p) => Ok(p.list()),
        }
    }
}

impl Presence {
    /// iceoryx2: the agents' processes seen alive so far.
    fn seen(&self) -> Option<&Mutex<BTreeMap<u32, ProcessMark>>> {
        match self {
            Presence::Iceoryx2(_, seen) => Some(seen),
            #[cfg(feature = "zenoh")]
            Presence::Zenoh(_) => None,
        }
    }

    /// Of the agents `ids`, those that may be alive; `None` when the
    /// transport cannot tell (never give up on a peer for that).
    ///
    /// iceoryx2: the agents whose node is `Alive` (nodes appear when the
    /// process opens the mission, before it sends anything). Zenoh: the
    /// agents whose token has not been withdrawn — a token not seen yet
    /// (its link still coming up, or its declaration behind the peer's
    /// first messages) is not taken for a death.
    ///
    /// On iceoryx2 a listing reads every node's files (at 96 agents, with
    /// nearly every setpoint tick of every agent asking, 45 % of the
    /// agents' CPU): an agent once listed alive is asked about by its
    /// process instead (`/proc/<pid>/stat`: present, not a zombie, the
    /// same start time; a process that exited, was killed or whose pid was
    /// taken again is dead, as its node is). The nodes are listed only
    /// for an agent not seen alive yet, or whose process cannot be read.
    pub fn alive_agents(&self, ids: &BTreeSet<u32>) -> Option<BTreeSet<u32>> {
        if let Some(seen) = self.seen() {
            let seen = seen.lock().ok()?;
            let mut alive = BTreeSet::new();
            let asked = ids
                .iter()
                .all(|i| match seen.get(i).and_then(ProcessMark::alive) {
                    Some(true) => {
                        alive.insert(*i);
                        true
                    }
                    Some(false) => true,
                    None => false,
                });
            if asked {
                return Some(alive);
            }
        }
        let nodes = self.list_nodes().ok()?;
        let agent = |n: &NodeInfo| match n.role {
            Some(Role::Agent(i)) => Some(i),
            _ => None,
        };
        if let Some(seen) = self.seen()
            && let Ok(mut seen) = seen.lock()
        {
            for n in nodes.iter().filter(|n| n.state == NodeLiveness::Alive) {
                if let (Some(i), Some(pid)) = (agent(n), n.pid)
                    && let Some(mark) = ProcessMark::of(pid)
                {
                    seen.insert(i, mark);
                }
            }
        }
        Some(match self {
            Presence::Iceoryx2(..) => nodes
                .iter()
                .filter(|n| n.state == NodeLiveness::Alive)
                .filter_map(agent)
                .filter(|i| ids.contains(i))
                .collect(),
            #[cfg(feature = "zenoh")]
            Presence::Zenoh(_) => {
                let alive: BTreeSet<u32> = nodes
                    .iter()
                    .filter(|n| n.state == NodeLiveness::Alive)
                    .filter_map(agent)
                    .collect();
                let dead: BTreeSet<u32> = nodes
                    .iter()
                    .filter(|n| n.state == NodeLiveness::Dead)
                    .filter_map(agent)
                    .filter(|i| !alive.contains(i))
                    .collect();
                ids.difference(&dead).copied().collect()
            }
        })
    }
}

/// A process's connection to its mission on one transport; the ports are
/// opened from it and may outlive it only on iceoryx2 (keep it for as long
/// as the ports are used).
#[derive(Debug)]
pub enum Bus {
    /// iceoryx2: one node of the mission.
    Iceoryx2(MissionNode),
    /// Zenoh: one session with this process's liveliness token.
    #[cfg(feature = "zenoh")]
    Zenoh(crate::zenoh_port::ZenohNode),
}

impl Bus {
    /// Opens the mission on `opts.transport` as `role`.
    /// [`OpenError::Unavailable`] when the transport is not built in.
    pub fn open(mission: &str, role: Role, opts: &BusOptions) -> Result<Self, OpenError> {
        match opts.transport {
            Transport::Iceoryx2 => Ok(Bus::Iceoryx2(MissionNode::open(
                mission,
                role,
                opts.settings.clone(),
            )?)),
            #[cfg(feature = "zenoh")]
            Transport::Zenoh => Ok(Bus::Zenoh(crate::zenoh_port::ZenohNode::open(
                mission,
                role,
                opts.settings.clone(),
                &opts.zenoh,
            )?)),
            #[cfg(not(feature = "zenoh"))]
            Transport::Zenoh => Err(OpenError::Unavailable(Transport::Zenoh)),
        }
    }

    /// The transport.
    pub fn transport(&self) -> Transport {
        match self {
            Bus::Iceoryx2(_) => Transport::Iceoryx2,
            #[cfg(feature = "zenoh")]
            Bus::Zenoh(_) => Transport::Zenoh,
        }
    }

    /// The mission.
    pub fn mission(&self) -> &MissionId {
        match self {
            Bus::Iceoryx2(n) => n.mission(),
            #[cfg(feature = "zenoh")]
            Bus::Zenoh(n) => n.mission(),
        }
    }

    /// The swarm link of agent `id`.
    pub fn swarm(&self, id: u32) -> Result<Box<dyn SwarmPort>, OpenError> {
        Ok(match self {
            Bus::Iceoryx2(n) => Box::new(SwarmLink::with_node(n, id)?),
            #[cfg(feature = "zenoh")]
            Bus::Zenoh(n) => Box::new(n.swarm(id)?),
        })
    }

    /// Agent `id`'s receiver of its sense messages.
    pub fn sense_source(&self, id: u32) -> Result<Box<dyn SenseSource>, OpenError> {
        Ok(match self {
            Bus::Iceoryx2(n) => Box::new(SenseSubscriber::open(n, id)?),
            #[cfg(feature = "zenoh")]
            Bus::Zenoh(n) => Box::new(n.sense_source(id)?),
        })
    }

    /// worldsim's sender of UAV `id`'s sense messages.
    pub fn sense_sink(&self, id: u32) -> Result<Box<dyn SenseSink>, OpenError> {
        Ok(match self {
            Bus::Iceoryx2(n) => Box::new(SensePublisher::open(n, id)?),
            #[cfg(feature = "zenoh")]
            Bus::Zenoh(n) => Box::new(n.sense_sink(id)?),
        })
    }

    /// Agent `id`'s sender of its setpoints.
    pub fn command_sink(&self, id: u32) -> Result<Box<dyn CommandSink>, OpenError> {
        Ok(match self {
            Bus::Iceoryx2(n) => Box::new(CommandPublisher::open(n, id)?),
            #[cfg(feature = "zenoh")]
            Bus::Zenoh(n) => Box::new(n.command_sink(id)?),
        })
    }

    /// worldsim's receiver of the setpoints of the UAVs `ids`.
    pub fn command_source(&self, ids: &[u32]) -> Result<Box<dyn CommandSource>, OpenError> {
        Ok(match self {
            Bus::Iceoryx2(n) => Box::new(CommandSubscriber::open(n, ids)?),
            #[cfg(feature = "zenoh")]
            Bus::Zenoh(n) => Box::new(n.command_source(ids)?),
        })
    }

    /// Agent `id`'s beacons.
    pub fn beacons(&self, id: u32) -> Result<Box<dyn BeaconPort>, OpenError> {
        Ok(match self {
            Bus::Iceoryx2(n) => Box::new(BeaconLink::open(n, id)?),
            #[cfg(feature = "zenoh")]
            Bus::Zenoh(n) => Box::new(n.beacons(id)?),
        })
    }

    /// Agent `id`'s telemetry publisher (`fc/<mission>/telemetry/<id>`,
    /// JSON): on Zenoh only, `None` on iceoryx2 ([`crate::telemetry`]).
    pub fn telemetry(&self, id: u32) -> Result<Option<Box<dyn TelemetryPort>>, OpenError> {
        Ok(match self {
            Bus::Iceoryx2(_) => {
                let _ = id;
                None
            }
            #[cfg(feature = "zenoh")]
            Bus::Zenoh(n) => Some(Box::new(crate::zenoh_port::ZenohTelemetry::open(n, id)?)),
        })
    }

    /// Who is alive in the mission.
    pub fn presence(&self) -> Presence {
        match self {
            Bus::Iceoryx2(n) => Presence::Iceoryx2(n.mission().clone(), Arc::default()),
            #[cfg(feature = "zenoh")]
            Bus::Zenoh(n) => Presence::Zenoh(n.presence()),
        }
    }
}

// The iceoryx2 ports behind the traits (their inherent methods).

impl SwarmPort for SwarmLink {
    fn rejected(&self) -> RejectCounts {
        SwarmLink::rejected(self)
    }
    fn send_raw(&mut self, bytes: &[u8]) -> Result<(), SendError> {
        SwarmLink::send_raw(self, bytes)
    }
}

impl SenseSource for SenseSubscriber {
    fn recv(&mut self, timeout: Duration) -> Result<Option<SenseMsg>, RecvError> {
        SenseSubscriber::recv(self, timeout)
    }
    fn rejected(&self) -> u64 {
        SenseSubscriber::rejected(self)
    }
}

impl SenseSink for SensePublisher {
    fn id(&self) -> u32 {
        SensePublisher::id(self)
    }
    fn send(&self, msg: &SenseMsg) -> Result<(), SendError> {
        SensePublisher::send(self, msg)
    }
}

impl CommandSink for CommandPublisher {
    fn send(&self, msg: &CommandMsg) -> Result<(), SendError> {
        CommandPublisher::send(self, msg)
    }
}

impl CommandSource for CommandSubscriber {
    fn recv(&mut self, timeout: Duration) -> Result<Option<CommandMsg>, RecvError> {
        CommandSubscriber::recv(self, timeout)
    }
    fn rejected(&self) -> u64 {
        CommandSubscriber::rejected(self)
    }
}

impl BeaconPort for BeaconLink {
    fn send(&self, msg: &BeaconMsg) -> Result<(), SendError> {
        BeaconLink::send(self, msg)
    }
    fn recv(&mut self, timeout: Duration) -> Result<Option<BeaconMsg>, RecvError> {
        BeaconLink::recv(self, timeout)
    }
    fn recv_awaiting(
        &mut self,
        timeout: Duration,
        awaited: usize,
    ) -> Result<Option<BeaconMsg>, RecvError> {
        let awaited = u32::try_from(awaited).unwrap_or(u32::MAX);
        BeaconLink::recv_awaiting(self, timeout, awaited)
    }
    fn rejected(&self) -> u64 {
        BeaconLink::rejected(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transport_names_round_trip() {
        for t in [Transport::Iceoryx2, Transport::Zenoh] {
            assert_eq!(t.as_str().parse::<Transport>().unwrap(), t);
        }
        assert!("dds".parse::<Transport>().is_err());
        assert_eq!(is_built(Transport::Zenoh), cfg!(feature = "zenoh"));
    }

    #[cfg(not(feature = "zenoh"))]
    #[test]
    fn zenoh_without_the_feature_is_a_clear_error() {
        let opts = BusOptions {
            transport: Transport::Zenoh,
            ..BusOptions::iceoryx2(2)
        };
        let e = Bus::open("no-zenoh", Role::Agent(0), &opts).unwrap_err();
        assert!(matches!(e, OpenError::Unavailable(Transport::Zenoh)));
        assert!(e.to_string().contains("--features"), "{e}");
    }
}

/// A process as `/proc` shows it: its pid and its start time (clock ticks
/// after boot, field 22 of `/proc/<pid>/stat`), which tells it from a
/// later process given the same pid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProcessMark {
    pid: i32,
    start: u64,
}

impl ProcessMark {
    /// The process `pid` now, if it runs (not a zombie).
    fn of(pid: i32) -> Option<Self> {
        let (state, start) = proc_stat(pid)?;
        runs(state).then_some(Self { pid, start })
    }

    /// Whether the process still runs: `Some(false)` when it is gone, a
    /// zombie or another process; `None` when `/proc` cannot tell.
    fn alive(&self) -> Option<bool> {
        match read_proc_stat(self.pid) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Some(false),
            Err(_) => None,
            Ok(s) => {
                let (state, start) = parse_proc_stat(&s)?;
                Some(start == self.start && runs(state))
            }
        }
    }
}

/// Whether a process in `/proc` state `state` runs: not a zombie (`Z`)
/// and not dead (`X`, `x`).
fn runs(state: char) -> bool {
    !matches!(state, 'Z' | 'X' | 'x')
}

/// `/proc/<pid>/stat`, one read (NotFound: no such process).
fn read_proc_stat(pid: i32) -> std::io::Result<String> {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
}

/// State letter and start time of `/proc/<pid>/stat`.
fn proc_stat(pid: i32) -> Option<(char, u64)> {
    parse_proc_stat(&read_proc_stat(pid).ok()?)
}

/// State letter and start time from the text of `/proc/<pid>/stat` (the
/// fields after the command name, which is in parentheses and may hold
/// spaces).
fn parse_proc_stat(s: &str) -> Option<(char, u64)> {
    let rest = &s[s.rfind(')')? + 1..];
    let mut f = rest.split_whitespace();
    let state = f.next()?.chars().next()?;
    // Fields 3.. follow; the start time is field 22, the 20th after `)`.
    let start = f.nth(18)?.parse().ok()?;
    Some((state, start))
}

#[cfg(test)]
mod process_tests {
    use super::*;

    #[test]
    fn a_process_is_alive_until_killed_and_its_pid_is_its_own() {
        let mut child = std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .unwrap();
        let pid = child.id() as i32;
        let mark = ProcessMark::of(pid).unwrap();
        assert_eq!(mark.alive(), Some(true));
        // The same pid with another start time is another process.
        let other = ProcessMark {
            start: mark.start + 1,
            ..mark
        };
        assert_eq!(other.alive(), Some(false));
        child.kill().unwrap();
        // Killed, not reaped: a zombie until `wait`, dead either way.
        let deadline = std::time::Instant::now() + Duration::from_secs(5);
        while mark.alive() != Some(false) {
            assert!(std::time::Instant::now() < deadline, "still alive");
            std::thread::yield_now();
        }
        assert_eq!(ProcessMark::of(pid), None);
        child.wait().unwrap();
        assert_eq!(mark.alive(), Some(false));
        assert_eq!(ProcessMark::of(pid), None);
        // This process: its own mark is alive.
        let me = ProcessMark::of(std::process::id() as i32).unwrap();
        assert_eq!(me.alive(), Some(true));
    }
}
