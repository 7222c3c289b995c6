//! Who of the swarm is still there (issue 5; the thesis assumes no
//! failures, §6.2).
//!
//! Two signals: the iceoryx2 node of a SIGKILLed or crashed agent is
//! reported `Dead` at once (or is gone after a clean exit), and a peer
//! whose round messages stopped completing for `comms.peer_timeout_ms` is
//! silent (hung, SIGSTOP). Either makes it a *suspect*; suspects are only
//! proposals — the group agrees on the drop with
//! [`consensus::LossFlood`] so every survivor removes it at the same step.

use bus::liveness::{NodeLiveness, Role, list_nodes};
use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

/// The agents of `ids` whose node in `mission` is alive (all of them
/// when the nodes cannot be listed: never give up on a peer for that).
pub fn alive_agents(mission: &str, ids: &BTreeSet<u32>) -> BTreeSet<u32> {
    match alive(mission) {
        Some(a) => ids.intersection(&a).copied().collect(),
        None => ids.clone(),
    }
}

fn alive(mission: &str) -> Option<BTreeSet<u32>> {
    list_nodes(mission).ok().map(|nodes| {
        nodes
            .into_iter()
            .filter(|n| n.state == NodeLiveness::Alive)
            .filter_map(|n| match n.role {
                Some(Role::Agent(i)) => Some(i),
                _ => None,
            })
            .collect()
    })
}

/// Last time each peer completed a round with this agent.
#[derive(Debug)]
pub struct PeerWatch {
    last_heard: BTreeMap<u32, Instant>,
    timeout: Duration,
}

impl PeerWatch {
    /// Every peer in `ids` counts as heard now (after the start barrier).
    pub fn new(ids: impl IntoIterator<Item = u32>, timeout: Duration) -> Self {
        let now = Instant::now();
        Self {
            last_heard: ids.into_iter().map(|i| (i, now)).collect(),
            timeout,
        }
    }

    /// `ids` completed a round just now.
    pub fn heard(&mut self, ids: impl IntoIterator<Item = u32>) {
        let now = Instant::now();
        for i in ids {
            self.last_heard.insert(i, now);
        }
    }

    /// Of the peers in `absent` (expected but not heard this step), those
    /// whose node is not alive in `mission`, or that have been silent for
    /// the peer timeout. Lists the mission's nodes only when `absent` is
    /// non-empty (a directory scan).
    pub fn suspects(&self, mission: &str, absent: &BTreeSet<u32>) -> BTreeSet<u32> {
        if absent.is_empty() {
            return BTreeSet::new();
        }
        let alive = alive(mission);
        absent
            .iter()
            .copied()
            .filter(|i| {
                let gone = alive.as_ref().is_some_and(|a| !a.contains(i));
                let silent = self
                    .last_heard
                    .get(i)
                    .is_none_or(|t| t.elapsed() >= self.timeout);
                gone || silent
            })
            .collect()
    }
}
