//! The swarm bus: [`SwarmLink`], the iceoryx2 implementation of
//! [`consensus::Link`] (DESIGN §3, §6).
//!
//! One publish-subscribe service `fc/<mission>/swarm` and its doorbell
//! ([`crate::doorbell`]): every agent publishes its envelopes there,
//! subscribes to everyone's, and is woken by its slot (its id) of the
//! doorbell. Each received sample is checked in this order and dropped
//! (and counted in [`RejectCounts`]) if it is
//! 1. from the agent's own publisher, or names the agent as sender (`own`);
//! 2. longer than the service's slice limit (`oversized`);
//! 3. not starting with a decodable version, or not a whole [`Envelope`]
//!    (`decode`);
//! 4. of another [`PROTOCOL_VERSION`] (`version`), checked on the first
//!    field alone so that a future layout is still told apart;
//! 5. of another mission, by [`mission_hash`] (`mission`).

use std::time::Duration;

use consensus::{Envelope, Link, LinkError, PROTOCOL_VERSION};
use serde::{Deserialize, Serialize};

use crate::error::{OpenError, RecvError, SendError};
use crate::mission::mission_hash;
use crate::port::{Inbox, MissionNode, Outbox, ServiceSettings};
use crate::role::Role;
use crate::wire;

/// Service name tail of the swarm bus.
pub const SWARM_SERVICE: &str = "swarm";

/// Bytes kept free below the slice limit in [`SwarmLink::max_message_len`],
/// so a protocol that sizes its payload and adds the envelope header
/// (≤ 71 B in varint encoding) still fits.
pub const HEADER_SLACK: usize = 96;

/// Dropped samples per reason (see the module docs for the order).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RejectCounts {
    /// Not a decodable envelope.
    pub decode: u64,
    /// Another protocol version.
    pub version: u64,
    /// Another mission.
    pub mission: u64,
    /// Longer than the slice limit.
    pub oversized: u64,
    /// Sent by this agent (own publisher or own sender id).
    pub own: u64,
}

impl RejectCounts {
    /// All dropped samples.
    pub fn total(&self) -> u64 {
        self.decode + self.version + self.mission + self.oversized + self.own
    }
}

/// One agent's link to the swarm bus of its mission.
#[derive(Debug)]
pub struct SwarmLink {
    inbox: Inbox,
    outbox: Outbox,
    agent_id: u32,
    mission: u64,
    rejected: RejectCounts,
    // Dropped last: the ports above keep the services alive meanwhile.
    _node: Option<MissionNode>,
}

impl SwarmLink {
    /// Opens the swarm bus of `mission` for agent `agent_id` on a new node
    /// `agent-<id>`.
    pub fn open(
        mission: &str,
        agent_id: u32,
        settings: ServiceSettings,
    ) -> Result<Self, OpenError> {
        let node = MissionNode::open(mission, Role::Agent(agent_id), settings)?;
        let mut link = Self::with_node(&node, agent_id)?;
        link._node = Some(node);
        Ok(link)
    }

    /// Opens the swarm bus on an existing node (an agent process that also
    /// talks to worldsim uses one node for everything).
    pub fn with_node(node: &MissionNode, agent_id: u32) -> Result<Self, OpenError> {
        let spec = node.settings().swarm();
        // Subscribe before publishing, so the first send already reaches
        // every peer that opened earlier. Receivers are woken by the
        // doorbell of the service, slot = agent id (`crate::doorbell`).
        let slot = agent_id as usize;
        let inbox = node.rung_inbox(SWARM_SERVICE, &spec, slot)?;
        let outbox = node.rung_outbox(SWARM_SERVICE, &spec, Some(slot))?;
        Ok(Self {
            inbox,
            outbox,
            agent_id,
            mission: mission_hash(node.mission().as_str()),
            rejected: RejectCounts::default(),
            _node: None,
        })
    }

    /// The agent id the link filters its own envelopes by.
    pub fn agent_id(&self) -> u32 {
        self.agent_id
    }

    /// Dropped samples so far, per reason.
    pub fn rejected(&self) -> RejectCounts {
        self.rejected
    }

    /// Encodes and broadcasts `env`, then wakes the receivers.
    pub fn send_envelope(&self, env: &Envelope) -> Result<(), SendError> {
        let bytes = wire::encode_envelope(env)?;
        self.outbox.send(&bytes)
    }

    /// Broadcasts raw `bytes` as one sample (no encoding, no checks
    /// beyond the slice limit): fault injection and hostile-input tests
    /// only — every receiver must drop and count what does not decode.
    pub fn send_raw(&self, bytes: &[u8]) -> Result<(), SendError> {
        self.outbox.send(bytes)
    }

    /// The next valid envelope from another agent, or `None` after
    /// `timeout`; invalid samples are dropped and counted on the way.
    pub fn recv_envelope(&mut self, timeout: Duration) -> Result<Option<Envelope>, RecvError> {
        self.recv_envelope_awaiting(timeout, 1)
    }

    /// [`SwarmLink::recv_envelope`] by a caller that cannot make progress
    /// before `awaited` more envelopes have been sent to it: it sleeps
    /// through the ones before (`crate::doorbell`).
    pub fn recv_envelope_awaiting(
        &mut self,
        timeout: Duration,
        awaited: u32,
    ) -> Result<Option<Envelope>, RecvError> {
        let own = self.outbox.id();
        let max_len = self.outbox.max_len();
        let (agent_id, mission) = (self.agent_id, self.mission);
        let rejected = &mut self.rejected;
        self.inbox.recv_with(timeout, awaited, |_, sample| {
            if sample.origin() == own {
                rejected.own += 1;
                return None;
            }
            match classify(sample.payload(), max_len, mission, agent_id) {
                Ok(env) => Some(env),
                Err(reason) => {
                    *reason.counter(rejected) += 1;
                    None
                }
            }
        })
    }
}

/// Why a received sample is dropped (one counter of [`RejectCounts`] each).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Reject {
    Decode,
    Version,
    Mission,
    Oversized,
    Own,
}

impl Reject {
    pub(crate) fn counter(self, c: &mut RejectCounts) -> &mut u64 {
        match self {
            Reject::Decode => &mut c.decode,
            Reject::Version => &mut c.version,
            Reject::Mission => &mut c.mission,
            Reject::Oversized => &mut c.oversized,
            Reject::Own => &mut c.own,
        }
    }
}

/// Steps 2–5 (and the sender half of 1) of the module docs; the same
/// checks for every transport (the socket link too).
pub(crate) fn classify(
    bytes: &[u8],
    max_len: usize,
    mission: u64,
    agent_id: u32,
) -> Result<Envelope, Reject> {
    if bytes.len() > max_len {
        return Err(Reject::Oversized);
    }
    let (version, _) = wire::decode_prefix::<u16>(bytes).map_err(|_| Reject::Decode)?;
    if version != PROTOCOL_VERSION {
        return Err(Reject::Version);
    }
    let env = wire::decode_envelope(bytes).map_err(|_| Reject::Decode)?;
    if env.mission != mission {
        return Err(Reject::Mission);
    }
    if env.sender == agent_id {
        return Err(Reject::Own);
    }
    Ok(env)
}

impl Link for SwarmLink {
    fn send(&mut self, env: &Envelope) -> Result<(), LinkError> {
        self.send_envelope(env)
            .map_err(|e| LinkError::Transport(e.to_string()))
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Envelope>, LinkError> {
        self.recv_envelope(timeout)
            .map_err(|e| LinkError::Transport(e.to_string()))
    }

    fn recv_awaiting(
        &mut self,
        timeout: Duration,
        awaited: usize,
    ) -> Result<Option<Envelope>, LinkError> {
        // Sleep through half of what the round still awaits: the round
        // wakes about log₂ n times instead of n − 1, and absorbs the
        // first half while the second is on its way, so that little is
        // left to do after the last envelope (at n = 6 and 24: round and
        // latency medians below both waking for each envelope and waking
        // only for the last, BENCHMARKS.md 2026-12-24).
        let awaited = u32::try_from(awaited.div_ceil(2)).unwrap_or(u32::MAX);
        self.recv_envelope_awaiting(timeout, awaited)
            .map_err(|e| LinkError::Transport(e.to_string()))
    }

    /// The swarm slice limit minus [`HEADER_SLACK`].
    fn max_message_len(&self) -> usize {
        self.outbox.max_len() - HEADER_SLACK
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use consensus::{Payload, Phase};

    fn envelope(mission: &str, sender: u32, step: u64) -> Envelope {
        Envelope {
            version: PROTOCOL_VERSION,
            mission: mission_hash(mission),
            step,
            phase: Phase::Decision,
            round: 1,
            sender,
            group: 0,
            position: [1.0, 2.0, 3.0],
            sent_us: 0,
            payload: Payload::Decision(step * 31 + u64::from(sender)),
        }
    }

    fn unique(name: &str) -> String {
        format!("{name}-{}", std::process::id())
    }

    #[test]
    fn garbage_is_dropped_and_counted_per_reason() {
        let mission = unique("garbage");
        let settings = ServiceSettings::for_agents(4);
        {
            let mut link = SwarmLink::open(&mission, 0, settings.clone()).unwrap();
            // A raw publisher on the same swarm service, with a larger
            // slice so it can also send oversized samples.
            let raw_node =
                MissionNode::open(&mission, Role::Other("raw".into()), settings.clone()).unwrap();
            let mut spec = settings.swarm();
            spec.slice_len *= 2;
            let raw = raw_node.rung_outbox(SWARM_SERVICE, &spec, None).unwrap();

            let valid = [envelope(&mission, 1, 10), envelope(&mission, 2, 11)];
            let good = wire::encode(&valid[0]).unwrap();
            // decode: empty, every truncation of a valid envelope except
            // the empty one (already counted), pseudo-random bytes behind a
            // valid version byte and an invalid varint marker (255), and a
            // valid envelope with a trailing byte.
            let mut decode_bad: Vec<Vec<u8>> = vec![vec![]];
            for cut in 1..good.len() {
                decode_bad.push(good[..cut].to_vec());
            }
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x2545_F491_4F6C_DD1D);
            for len in [8usize, 40, 300] {
                let mut b = vec![PROTOCOL_VERSION as u8, 255];
                b.extend((0..len).map(|_| rng.random::<u8>()));
                decode_bad.push(b);
            }
            let mut trailing = good.clone();
            trailing.push(0);
            decode_bad.push(trailing);

            let mut wrong_version = valid[0].clone();
            wrong_version.version = PROTOCOL_VERSION + 1;
            let wrong_mission = envelope("other-mission", 1, 12);
            let own_sender = envelope(&mission, 0, 13);
            let oversized = vec![0u8; settings.swarm_slice_len + 1];

            // Every sample is taken by the recv right after it (the
            // per-connection buffer holds only 4).
            raw.send(&good).unwrap();
            let got = link.recv_envelope(Duration::from_secs(5)).unwrap();
            assert_eq!(got.as_ref(), Some(&valid[0]));
            let mut bad = decode_bad.clone();
            bad.push(wire::encode(&wrong_version).unwrap());
            bad.push(wire::encode(&wrong_mission).unwrap());
            bad.push(wire::encode(&own_sender).unwrap());
            bad.push(oversized);
            for b in &bad {
                raw.send(b).unwrap();
                assert_eq!(link.recv_envelope(Duration::ZERO).unwrap(), None);
            }
            link.send_envelope(&valid[1]).unwrap(); // own publisher
            assert_eq!(link.recv_envelope(Duration::ZERO).unwrap(), None);
            raw.send(&wire::encode(&valid[1]).unwrap()).unwrap();
            let got = link.recv_envelope(Duration::from_secs(5)).unwrap();
            assert_eq!(got.as_ref(), Some(&valid[1]));
            assert_eq!(link.recv_envelope(Duration::ZERO).unwrap(), None);

            let r = link.rejected();
            assert_eq!(r.decode, decode_bad.len() as u64);
            assert_eq!(r.version, 1);
            assert_eq!(r.mission, 1);
            assert_eq!(r.oversized, 1);
            assert_eq!(r.own, 2);
        }
        // What outlives the processes: iceoryx2's management segment of
        // the prefix and the swarm bus's doorbell.
        assert_eq!(crate::remove_mission_files(&mission).unwrap(), 2);
        assert_eq!(
            crate::mission_files(&mission).unwrap(),
            Vec::<std::path::PathBuf>::new()
        );
    }

    #[test]
    fn an_id_beyond_the_participants_still_sends_and_receives() {
        // A fault injector forges sender 100 000: no doorbell slot.
        let mission = unique("forged");
        let settings = ServiceSettings::for_agents(2);
        {
            let mut agent = SwarmLink::open(&mission, 0, settings.clone()).unwrap();
            let mut forged = SwarmLink::open(&mission, 100_000, settings).unwrap();
            let from_forged = envelope(&mission, 100_000, 1);
            forged.send_envelope(&from_forged).unwrap();
            let got = agent.recv_envelope(Duration::from_secs(5)).unwrap();
            assert_eq!(got.as_ref(), Some(&from_forged));
            let from_agent = envelope(&mission, 0, 2);
            agent.send_envelope(&from_agent).unwrap();
            let got = forged.recv_envelope(Duration::from_secs(5)).unwrap();
            assert_eq!(got.as_ref(), Some(&from_agent));
            assert_eq!(
                forged.recv_envelope(Duration::from_millis(5)).unwrap(),
                None
            );
        }
        crate::remove_mission_files(&mission).unwrap();
        assert!(crate::mission_files(&mission).unwrap().is_empty());
    }

    #[test]
    fn recv_without_sender_times_out() {
        let mission = unique("timeout");
        {
            let mut link = SwarmLink::open(&mission, 0, ServiceSettings::for_agents(2)).unwrap();
            assert_eq!(link.recv_envelope(Duration::from_millis(30)).unwrap(), None);
            assert_eq!(link.rejected().total(), 0);
        }
        // What outlives the processes: iceoryx2's management segment of
        // the prefix and the swarm bus's doorbell.
        assert_eq!(crate::remove_mission_files(&mission).unwrap(), 2);
        assert!(crate::mission_files(&mission).unwrap().is_empty());
    }

    #[test]
    fn max_message_len_is_slice_minus_slack() {
        let mission = unique("maxlen");
        {
            let link = SwarmLink::open(&mission, 3, ServiceSettings::for_agents(4)).unwrap();
            assert_eq!(link.max_message_len(), 8 * 1024 - HEADER_SLACK);
            let mut env = envelope(&mission, 3, 1);
            env.payload = Payload::Region(vec![[0.5; 4]; 300]); // 9.6 kB
            assert!(matches!(
                link.send_envelope(&env),
                Err(SendError::TooLarge { .. })
            ));
        }
        // What outlives the processes: iceoryx2's management segment of
        // the prefix and the swarm bus's doorbell.
        assert_eq!(crate::remove_mission_files(&mission).unwrap(), 2);
        assert!(crate::mission_files(&mission).unwrap().is_empty());
    }
}
