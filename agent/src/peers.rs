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

/// Last time each peer completed a round with this agent, and which
/// peers missed the last exchange they were expected in.
#[derive(Debug)]
pub struct PeerWatch {
    last_heard: BTreeMap<u32, Instant>,
    missed: BTreeSet<u32>,
    timeout: Duration,
}

impl PeerWatch {
    /// Every peer in `ids` counts as heard now (after the start barrier).
    pub fn new(ids: impl IntoIterator<Item = u32>, timeout: Duration) -> Self {
        let now = Instant::now();
        Self {
            last_heard: ids.into_iter().map(|i| (i, now)).collect(),
            missed: BTreeSet::new(),
            timeout,
        }
    }

    /// `ids` completed a round just now.
    pub fn heard(&mut self, ids: impl IntoIterator<Item = u32>) {
        let now = Instant::now();
        for i in ids {
            self.last_heard.insert(i, now);
            self.missed.remove(&i);
        }
    }

    /// `ids` were expected in an exchange and did not complete it.
    pub fn missed(&mut self, ids: impl IntoIterator<Item = u32>) {
        self.missed.extend(ids);
    }

    /// Of `silent`, the peers worth waiting for beyond the round timeout:
    /// alive in `mission`, not already missing from their previous
    /// exchange, and heard within half the peer timeout. A peer that
    /// answered last time and is late now is busy (a loaded core); one
    /// that missed its last exchange too, or has not been heard for a
    /// while, is hung or out of reach (a partition), and waiting
    /// `peer_timeout_ms` for it in every round would only make this
    /// agent's component fall behind the lockstep simulator while the
    /// heartbeat deadline runs anyway.
    pub fn worth_waiting_for(&self, mission: &str, silent: &BTreeSet<u32>) -> BTreeSet<u32> {
        let recent = self.timeout / 2;
        let fresh: BTreeSet<u32> = silent
            .iter()
            .copied()
            .filter(|i| !self.missed.contains(i))
            .filter(|i| self.last_heard.get(i).is_some_and(|t| t.elapsed() < recent))
            .collect();
        if fresh.is_empty() {
            return fresh;
        }
        alive_agents(mission, &fresh)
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
