//! `--link-faults` on either transport (issue 15): an agent's swarm link
//! and beacons behind [`consensus::impair`]'s decorator, so that delay,
//! jitter and loss reach the rounds and the separation filter alike.
//!
//! The world services (sense, command) stay unimpaired: they stand for
//! the UAV's own wiring between autopilot and companion computer, not for
//! the radio between UAVs.

use std::sync::Arc;
use std::time::Duration;

use consensus::LinkFaults;
use consensus::impair::{DelayQueue, ImpairCounts, Impaired, Impairment, recv_impaired};

use crate::beacon::BeaconMsg;
use crate::error::{RecvError, SendError};
use crate::swarm::RejectCounts;
use crate::transport::{BeaconPort, SwarmPort};

/// The draw streams of one agent: one per decorated port.
const SWARM_STREAM: u32 = 0;
const BEACON_STREAM: u32 = 1;

/// What the impairment of one agent did so far.
#[derive(Clone, Debug, Default)]
pub struct FaultCounters {
    swarm: Arc<ImpairCounts>,
    beacons: Arc<ImpairCounts>,
}

impl FaultCounters {
    /// Swarm envelopes dropped by the loss draw.
    pub fn envelopes_dropped(&self) -> u64 {
        self.swarm.dropped()
    }
    /// Beacons dropped by the loss draw.
    pub fn beacons_dropped(&self) -> u64 {
        self.beacons.dropped()
    }
    /// Messages of both kinds delivered (late).
    pub fn passed(&self) -> u64 {
        self.swarm.passed() + self.beacons.passed()
    }
}

/// Agent `id`'s swarm link and beacons with `faults` on every receipt;
/// the counters follow both.
pub fn impair(
    faults: &LinkFaults,
    id: u32,
    swarm: Box<dyn SwarmPort>,
    beacons: Box<dyn BeaconPort>,
) -> (Box<dyn SwarmPort>, Box<dyn BeaconPort>, FaultCounters) {
    let swarm = Impaired::new(swarm, faults.impairment(id, SWARM_STREAM));
    let beacons = ImpairedBeacons {
        inner: beacons,
        fates: faults.impairment(id, BEACON_STREAM),
        queue: DelayQueue::default(),
    };
    let counters = FaultCounters {
        swarm: swarm.counts(),
        beacons: beacons.fates.counts(),
    };
    (Box::new(swarm), Box::new(beacons), counters)
}

impl SwarmPort for Impaired<Box<dyn SwarmPort>> {
    fn rejected(&self) -> RejectCounts {
        self.inner().rejected()
    }
    fn send_raw(&mut self, bytes: &[u8]) -> Result<(), SendError> {
        self.inner_mut().send_raw(bytes)
    }
}

/// Beacons whose receipts suffer the link faults.
struct ImpairedBeacons {
    inner: Box<dyn BeaconPort>,
    fates: Impairment,
    queue: DelayQueue<BeaconMsg>,
}

impl BeaconPort for ImpairedBeacons {
    fn send(&self, msg: &BeaconMsg) -> Result<(), SendError> {
        self.inner.send(msg)
    }
    fn recv(&mut self, timeout: Duration) -> Result<Option<BeaconMsg>, RecvError> {
        let inner = &mut self.inner;
        recv_impaired(&mut self.fates, &mut self.queue, timeout, |t| inner.recv(t))
    }
    fn rejected(&self) -> u64 {
        self.inner.rejected()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::beacon::BeaconLink;
    use crate::port::{MissionNode, ServiceSettings};
    use crate::role::Role;
    use crate::swarm::SwarmLink;
    use consensus::{Envelope, Link, PROTOCOL_VERSION, Payload, Phase};

    fn envelope(mission: &str, step: u64) -> Envelope {
        Envelope {
            version: PROTOCOL_VERSION,
            mission: crate::mission_hash(mission),
            step,
            phase: Phase::Decision,
            round: 1,
            sender: 0,
            group: 0,
            position: [1.0, 2.0, 3.0],
            sent_us: 0,
            payload: Payload::Decision(step),
        }
    }

    #[test]
    fn over_iceoryx2_exactly_the_seeded_messages_are_lost() {
        let mission = format!("impair-{}", std::process::id());
        let faults: LinkFaults = "loss=35%,seed=5".parse().unwrap();
        // The fates agent 1 deals out, from a fresh draw of the same seed.
        let mut oracle = faults.impairment(1, SWARM_STREAM);
        let kept: Vec<u64> = (0..60).filter(|_| oracle.fate().is_some()).collect();
        let mut oracle = faults.impairment(1, BEACON_STREAM);
        let kept_beacons: Vec<u64> = (0..60).filter(|_| oracle.fate().is_some()).collect();
        assert_ne!(kept, kept_beacons, "the two streams draw apart");
        {
            let settings = ServiceSettings::for_agents(2);
            let node0 = MissionNode::open(&mission, Role::Agent(0), settings.clone()).unwrap();
            let node1 = MissionNode::open(&mission, Role::Agent(1), settings).unwrap();
            let mut tx = SwarmLink::with_node(&node0, 0).unwrap();
            let tx_beacons = BeaconLink::open(&node0, 0).unwrap();
            let (mut rx, mut rx_beacons, counters) = impair(
                &faults,
                1,
                Box::new(SwarmLink::with_node(&node1, 1).unwrap()),
                Box::new(BeaconLink::open(&node1, 1).unwrap()),
            );
            assert!(rx.may_lose() && !tx.may_lose());
            let (mut got, mut got_beacons) = (Vec::new(), Vec::new());
            for step in 0..60u64 {
                // Shared memory delivers at once: a zero wait either takes
                // the message or finds it dropped.
                tx.send(&envelope(&mission, step)).unwrap();
                if let Some(e) = rx.recv(Duration::ZERO).unwrap() {
                    assert_eq!(e, envelope(&mission, step));
                    got.push(step);
                }
                let mut b = BeaconMsg {
                    mission: crate::mission_hash(&mission),
                    id: 0,
                    step,
                    tick: 0,
                    t: 0.0,
                    position: [0.0; 3],
                    velocity: [0.0; 3],
                    setpoint: [0.0; 3],
                };
                tx_beacons.send(&b).unwrap();
                if let Some(r) = rx_beacons.recv(Duration::ZERO).unwrap() {
                    b.step = r.step;
                    assert_eq!(r, b);
                    got_beacons.push(r.step);
                }
            }
            assert_eq!(got, kept);
            assert_eq!(got_beacons, kept_beacons);
            assert_eq!(counters.envelopes_dropped(), 60 - kept.len() as u64);
            assert_eq!(counters.beacons_dropped(), 60 - kept_beacons.len() as u64);
            assert_eq!(counters.passed(), (kept.len() + kept_beacons.len()) as u64);
            assert_eq!(rx.rejected().total(), 0);
        }
        crate::remove_mission_files(&mission).unwrap();
        assert!(crate::mission_files(&mission).unwrap().is_empty());
    }
}
