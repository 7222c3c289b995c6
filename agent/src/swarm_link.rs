//! The swarm link: the agent's seam to its peers (iceoryx2 on one host,
//! Zenoh across hosts).
//!
//! Everything an agent exchanges with the other agents goes through the
//! ports of a [`SwarmLinks`]: the consensus rounds of Alg. 3.1 / 3.4
//! ([`bus::SwarmPort`]), the setpoint loop's beacons
//! ([`bus::BeaconPort`]), who of the mission is alive ([`bus::Presence`])
//! and, on Zenoh, the telemetry stream. [`SwarmLinks::open`] is the
//! adapter to a mission's transport ([`bus::Bus`]); the mission loop
//! ([`crate::mission::fly`]) knows only the ports.

use anyhow::{Result, anyhow};
use bus::impair::FaultCounters;
use bus::telemetry::TelemetryPort;
use bus::{BeaconPort, Bus, Presence, SwarmPort};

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
    pub presence: Presence,
    /// `fc/<mission>/telemetry/<id>` (Zenoh only).
    pub telemetry: Option<Box<dyn TelemetryPort>>,
    /// What `comms.link_faults` dropped so far (`None`: no link faults).
    pub faults: Option<FaultCounters>,
}

impl SwarmLinks {
    /// Agent `id`'s ports on `node`, behind `s.comms.link_faults` when
    /// the scenario injects link faults.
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
        let links = Self {
            mission: node.mission().as_str().to_string(),
            rounds,
            beacons,
            presence: node.presence(),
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
