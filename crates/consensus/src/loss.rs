//! Membership change (beyond the thesis, which assumes no failures,
//! §3.1.7 / §6.2): the group agrees on which members it drops.
//!
//! Every member proposes the members it suspects — its iceoryx2 node is
//! dead, or no round message of it completed for `comms.peer_timeout_ms`
//! — and the proposals are flooded for `d` rounds with set union
//! (`L ← L ∪ L_j`, the same fixed point as Alg. 3.1's element-wise max).
//! After `d` rounds on a lossless link every member holds the union of all
//! proposals, so every survivor removes the same ids at the same step
//! boundary.

use std::collections::BTreeSet;

use crate::protocol::{Dissemination, Protocol, Reject};
use crate::wire::Payload;

/// Floods suspected member ids over the group with union.
#[derive(Clone, Debug)]
pub struct LossFlood {
    members: BTreeSet<u32>,
    lost: BTreeSet<u32>,
    fresh: BTreeSet<u32>,
    mode: Dissemination,
}

impl LossFlood {
    /// Starts from the own proposal; ids outside `members` are ignored
    /// (a member can only drop members).
    pub fn new(
        suspects: impl IntoIterator<Item = u32>,
        members: impl IntoIterator<Item = u32>,
        mode: Dissemination,
    ) -> Self {
        let members: BTreeSet<u32> = members.into_iter().collect();
        let lost: BTreeSet<u32> = suspects
            .into_iter()
            .filter(|i| members.contains(i))
            .collect();
        Self {
            members,
            fresh: lost.clone(),
            lost,
            mode,
        }
    }

    /// The union of every proposal received so far (own included).
    pub fn lost(&self) -> &BTreeSet<u32> {
        &self.lost
    }
}

impl Protocol for LossFlood {
    fn outgoing(&mut self, _round: u32, max_payload_len: usize) -> Vec<Payload> {
        let items: Vec<u32> = match self.mode {
            Dissemination::Full => self.lost.iter().copied().collect(),
            Dissemination::Delta => self.fresh.iter().copied().collect(),
        };
        self.fresh.clear();
        // 4 bytes bound per id; one part per chunk that fits.
        let per = (max_payload_len / 4).max(1);
        items
            .chunks(per)
            .map(|c| Payload::Lost(c.to_vec()))
            .collect()
    }

    /// Accepts `Lost` lists of members only, ids strictly increasing, at
    /// most as many as the group has.
    fn absorb(&mut self, _from: u32, payload: &Payload) -> Result<(), Reject> {
        let Payload::Lost(ids) = payload else {
            return Err(Reject::WrongPayload);
        };
        if ids.len() > self.members.len() {
            return Err(Reject::TooLong);
        }
        if ids.windows(2).any(|w| w[0] >= w[1]) {
            return Err(Reject::BadBin);
        }
        if ids.iter().any(|i| !self.members.contains(i)) {
            return Err(Reject::ForeignRow);
        }
        for &i in ids {
            if self.lost.insert(i) {
                self.fresh.insert(i);
            }
        }
        Ok(())
    }

    fn min_payload_len(&self) -> usize {
        4
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn union_of_proposals_and_hostile_lists_rejected() {
        let mut f = LossFlood::new([2, 9], 0..4, Dissemination::Delta);
        // 9 is not a member: not proposed.
        assert_eq!(f.lost(), &BTreeSet::from([2]));
        assert_eq!(f.outgoing(1, 1000), vec![Payload::Lost(vec![2])]);
        assert_eq!(f.absorb(1, &Payload::Lost(vec![1, 3])), Ok(()));
        assert_eq!(f.lost(), &BTreeSet::from([1, 2, 3]));
        // Delta: only what is new since the last round.
        assert_eq!(f.outgoing(2, 1000), vec![Payload::Lost(vec![1, 3])]);
        assert_eq!(f.outgoing(3, 1000), Vec::<Payload>::new());
        for (bad, why) in [
            (Payload::Lost(vec![3, 1]), Reject::BadBin),
            (Payload::Lost(vec![1, 1]), Reject::BadBin),
            (Payload::Lost(vec![7]), Reject::ForeignRow),
            (Payload::Lost((0..5).collect()), Reject::TooLong),
            (Payload::Decision(1), Reject::WrongPayload),
        ] {
            assert_eq!(f.absorb(1, &bad), Err(why));
        }
        assert_eq!(f.lost(), &BTreeSet::from([1, 2, 3]));
        // Small budgets split the list: 4 bytes per id.
        let mut g = LossFlood::new(0..4, 0..4, Dissemination::Full);
        assert_eq!(
            g.outgoing(1, 8),
            vec![Payload::Lost(vec![0, 1]), Payload::Lost(vec![2, 3])]
        );
    }
}
