//! The swarm link: the agent's seam to its peers (iceoryx2 on one host,
//! Zenoh across hosts).
//!
//! Everything an agent exchanges with the other agents goes through the
//! ports of a [`SwarmLinks`]: the consensus rounds of Alg. 3.1 / 3.4
//! ([`bus::SwarmPort`]), the setpoint loop's beacons
//! ([`bus::BeaconPort`]), who of the mission is alive
//! ([`bus::AgentPresence`], answered by [`bus::Presence`])
//! and, on Zenoh, the telemetry stream. [`SwarmLinks::open`] is the
//! adapter to a mission's transport ([`bus::Bus`]); the mission loop
//! ([`crate::mission::fly`]) knows only the ports.

use std::rc::Rc;
use std::time::Duration;

use anyhow::{Result, anyhow};
use bus::impair::FaultCounters;
use bus::telemetry::TelemetryPort;
use bus::{AgentPresence, BeaconPort, Bus, RejectCounts, SendError, SwarmPort};
use consensus::{Envelope, Link, LinkError};

/// One agent's ports to its peers.
pub struct SwarmLinks {
    /// The mission's name (it names the services; its hash is in every
    /// envelope and beacon, [`bus::mission_hash`]).
    pub mission: String,
    /// The consensus rounds.
    pub rounds: Box<dyn SwarmPort>,
    /// The beacons of the setpoint loop.
    pub beacons: Box<dyn BeaconPort>,
    /// Who of the mission is alive (shared by every liveness check).
    pub presence: Rc<dyn AgentPresence>,
    /// `fc/<mission>/telemetry/<id>` (Zenoh only).
    pub telemetry: Option<Box<dyn TelemetryPort>>,
    /// What `comms.link_faults` dropped so far (`None`: no link faults).
    pub faults: Option<FaultCounters>,
}

impl SwarmLinks {
    /// Agent `id`'s ports on `node`, behind `s.comms.link_faults` when
    /// the scenario injects link faults. In real time the rounds are run
    /// as on a link that may lose ([`MayLose`]).
    pub fn open(node: &Bus, s: &config::Scenario, id: u32) -> Result<Self> {
        let rounds = node
            .swarm(id)
            .map_err(|e| anyhow!("opening the swarm bus: {e}"))?;
        let beacons = node
            .beacons(id)
            .map_err(|e| anyhow!("opening the beacon service: {e}"))?;
        let telemetry = node
            .telemetry(id)
            .map_err(|e| anyhow!("opening the telemetry publisher: {e}"))?;
        let rounds = if s.run.mode == config::Mode::Realtime {
            Box::new(MayLose(rounds))
        } else {
            rounds
        };
        let links = Self {
            mission: node.mission().as_str().to_string(),
            rounds,
            beacons,
            presence: Rc::new(node.presence()),
            telemetry,
            faults: None,
        };
        Ok(match &s.comms.link_faults {
            Some(f) => {
                tracing::info!("agent {id}: link faults {f} on every receipt");
                links.impaired(f, id)
            }
            None => links,
        })
    }

    /// These ports behind the link faults `f` (`comms.link_faults`) on
    /// every receipt of agent `id`.
    pub fn impaired(self, f: &consensus::LinkFaults, id: u32) -> Self {
        let (rounds, beacons, counters) = bus::impair::impair(f, id, self.rounds, self.beacons);
        Self {
            rounds,
            beacons,
            faults: Some(counters),
            ..self
        }
    }
}

/// A swarm port whose envelopes may be lost, whatever its transport says:
/// the rounds then keep the latest two steps' envelopes and send them
/// again to a silent live neighbour (`consensus::run_exchange`).
///
/// Shared memory loses nothing between lockstep rounds (a sender is at
/// most one round ahead of a receiver). In real time it can: the
/// simulator waits for nobody, the others go on without a starved agent
/// (its rows missing, it is not dropped), and it comes back several
/// steps behind. Its per-sender queue of the swarm bus overflowed
/// meanwhile (the oldest envelopes dropped), and envelopes more than one
/// step ahead of it were refused (`Reject::FarFuture`), so nothing of the
/// step its peers are in reached it, and nobody sent it again: it heard
/// nobody in three steps in a row and dropped its live peers, while they
/// waited for it until the mission was called a deadlock (forest, agent 2
/// at 0.2 % of a core for 3 s, twice real time, 4 flights of 6 beside a
/// loaded machine).
pub struct MayLose(pub Box<dyn SwarmPort>);

impl Link for MayLose {
    fn send(&mut self, env: &Envelope) -> Result<(), LinkError> {
        self.0.send(env)
    }
    fn recv(&mut self, timeout: Duration) -> Result<Option<Envelope>, LinkError> {
        self.0.recv(timeout)
    }
    fn recv_awaiting(
        &mut self,
        timeout: Duration,
        awaited: usize,
    ) -> Result<Option<Envelope>, LinkError> {
        self.0.recv_awaiting(timeout, awaited)
    }
    fn max_message_len(&self) -> usize {
        self.0.max_message_len()
    }
    fn may_lose(&self) -> bool {
        true
    }
}

impl SwarmPort for MayLose {
    fn rejected(&self) -> RejectCounts {
        self.0.rejected()
    }
    fn send_raw(&mut self, bytes: &[u8]) -> Result<(), SendError> {
        self.0.send_raw(bytes)
    }
}
