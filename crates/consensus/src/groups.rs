//! The Groups phase: every group's summary (centre, heading, members)
//! flooded over the whole swarm graph, so that both groups evaluate the
//! merge test (eq. 3-9, 3-10, Alg. 3.3) on the same two summaries.

use crate::{GroupSummary, Payload, Protocol, Reject};
use std::collections::{BTreeMap, BTreeSet};

/// Floods `group id → summary`; a summary travels once per agent (delta).
pub struct SummaryFlood {
    known: BTreeMap<u32, GroupSummary>,
    fresh: BTreeSet<u32>,
    members: BTreeSet<u32>,
}

impl SummaryFlood {
    /// Knows only the own group's summary; `members` is the whole swarm.
    pub fn new(own: GroupSummary, members: BTreeSet<u32>) -> Self {
        let g = own.group;
        Self {
            known: BTreeMap::from([(g, own)]),
            fresh: BTreeSet::from([g]),
            members,
        }
    }

    /// Summaries known so far, by group id.
    pub fn known(&self) -> &BTreeMap<u32, GroupSummary> {
        &self.known
    }
}

fn valid(s: &GroupSummary, members: &BTreeSet<u32>) -> bool {
    s.center.iter().all(|v| v.is_finite())
        && s.heading.is_none_or(f64::is_finite)
        && !s.members.is_empty()
        && s.members.len() <= members.len()
        && s.members.iter().all(|m| members.contains(m))
        && s.members.first() == Some(&s.group)
        && s.positions.len() == s.members.len()
        && s.positions.iter().flatten().all(|v| v.is_finite())
}

impl Protocol for SummaryFlood {
    fn outgoing(&mut self, _round: u32, _max_payload_len: usize) -> Vec<Payload> {
        let out: Vec<Payload> = self
            .fresh
            .iter()
            .filter_map(|g| self.known.get(g))
            .map(|s| Payload::Groups(s.clone()))
            .collect();
        self.fresh.clear();
        if out.is_empty() {
            vec![Payload::Heartbeat]
        } else {
            out
        }
    }

    fn absorb(&mut self, _from: u32, payload: &Payload) -> Result<(), Reject> {
        match payload {
            Payload::Heartbeat => Ok(()),
            Payload::Groups(s) if valid(s, &self.members) => {
                if let std::collections::btree_map::Entry::Vacant(e) = self.known.entry(s.group) {
                    e.insert(s.clone());
                    self.fresh.insert(s.group);
                }
                Ok(())
            }
            Payload::Groups(_) => Err(Reject::ForeignRow),
            _ => Err(Reject::WrongPayload),
        }
    }

    fn min_payload_len(&self) -> usize {
        64 + 8 * self.members.len()
    }
}
