//! Decision digests (DESIGN §3 step 6): same inputs ⇒ same optimized
//! formation on every agent; the agents check it by exchanging a 64-bit
//! digest of their decision and counting disagreements.
//!
//! **Digest.** 64-bit FNV-1a (offset basis `0xcbf29ce484222325`, prime
//! `0x100000001b3`) over the little-endian bytes of each value: `f64` by
//! `to_bits` (every NaN first mapped to the one bit pattern of `f64::NAN`,
//! so NaNs digest equal; `0.0` and `−0.0` differ), integers as their
//! little-endian bytes. Stable across platforms and versions.
//!
//! **Resolution (what we chose).** The digests are flooded over the group
//! for `d` rounds ([`DigestFlood`], like Alg. 3.1), so every member ends
//! with the same `agent → digest` map. [`tally`] then names the *resolved*
//! digest: the one held by the most agents; a tie goes to the digest of the
//! smallest agent id among the tied. An agent whose own digest differs is a
//! *disagreement*: it is counted and reported (`summary.json`,
//! `disagreements`). The digest does not carry the decision, so a
//! disagreeing agent cannot adopt the resolved one here; what it does about
//! it (e.g. hold position for the step) is the agent binary's policy.

use std::collections::{BTreeMap, BTreeSet};

use crate::ConsensusError;
use crate::chunk::pack;
use crate::protocol::{Dissemination, Protocol, Reject};
use crate::wire::{DIGEST_BOUND, Payload};

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

/// Incremental 64-bit FNV-1a hasher over decision values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Self::new()
    }
}

impl Fnv1a {
    /// The FNV-1a offset basis.
    pub fn new() -> Self {
        Self(FNV_OFFSET)
    }

    /// Feeds raw bytes: `h ← (h ⊕ byte) · prime` per byte.
    pub fn bytes(mut self, bytes: &[u8]) -> Self {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(FNV_PRIME);
        }
        self
    }

    /// Feeds `x.to_bits()` little-endian (NaN canonicalized).
    pub fn f64(self, x: f64) -> Self {
        let x = if x.is_nan() { f64::NAN } else { x };
        self.bytes(&x.to_bits().to_le_bytes())
    }

    /// Feeds every value of `xs` as by [`f64`](Self::f64).
    pub fn f64s(self, xs: &[f64]) -> Self {
        xs.iter().fold(self, |h, &x| h.f64(x))
    }

    /// Feeds a `u64` little-endian.
    pub fn u64(self, x: u64) -> Self {
        self.bytes(&x.to_le_bytes())
    }

    /// The digest.
    pub fn finish(self) -> u64 {
        self.0
    }
}

/// Digest of a decision given as a flat list of `f64` (e.g. centre, size,
/// rotation, target points, shape as a number): FNV-1a over their bits.
pub fn digest_f64s(values: &[f64]) -> u64 {
    Fnv1a::new().f64s(values).finish()
}

/// The outcome of comparing the group's digests.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Tally {
    /// The resolved digest (majority; tie → smallest agent id's digest).
    pub resolved: u64,
    /// Agents whose digest differs from `resolved`, increasing.
    pub disagreeing: BTreeSet<u32>,
    /// Members whose digest never arrived, increasing.
    pub missing: BTreeSet<u32>,
}

/// Resolves the known digests of `members` (see the module docs). `None`
/// when no digest is known.
pub fn tally(digests: &BTreeMap<u32, u64>, members: &BTreeSet<u32>) -> Option<Tally> {
    // digest → (count, smallest holder)
    let mut votes: BTreeMap<u64, (usize, u32)> = BTreeMap::new();
    for (&agent, &d) in digests.iter().filter(|(a, _)| members.contains(a)) {
        let v = votes.entry(d).or_insert((0, agent));
        v.0 += 1;
        v.1 = v.1.min(agent);
    }
    let (&resolved, _) = votes
        .iter()
        .max_by(|(_, (ca, ia)), (_, (cb, ib))| ca.cmp(cb).then(ib.cmp(ia)))?;
    Some(Tally {
        resolved,
        disagreeing: digests
            .iter()
            .filter(|&(a, &d)| members.contains(a) && d != resolved)
            .map(|(&a, _)| a)
            .collect(),
        missing: members
            .iter()
            .copied()
            .filter(|a| !digests.contains_key(a))
            .collect(),
    })
}

/// Floods `agent → digest` over the group for `d` rounds (Full or Delta,
/// like [`MaxMerge`](crate::MaxMerge)). Two different digests claimed for
/// one agent (a fault) keep the larger and are counted in
/// [`conflicts`](Self::conflicts).
#[derive(Clone, Debug)]
pub struct DigestFlood {
    members: BTreeSet<u32>,
    digests: BTreeMap<u32, u64>,
    fresh: BTreeSet<u32>,
    mode: Dissemination,
    conflicts: u64,
}

impl DigestFlood {
    /// Knows only the own digest; `members` must contain `me`.
    pub fn new(
        me: u32,
        digest: u64,
        members: impl IntoIterator<Item = u32>,
        mode: Dissemination,
    ) -> Result<Self, ConsensusError> {
        let members: BTreeSet<u32> = members.into_iter().collect();
        if !members.contains(&me) {
            return Err(ConsensusError::InvalidOwn(Reject::ForeignRow));
        }
        Ok(Self {
            members,
            digests: BTreeMap::from([(me, digest)]),
            fresh: BTreeSet::from([me]),
            mode,
            conflicts: 0,
        })
    }

    /// Digests known so far.
    pub fn digests(&self) -> &BTreeMap<u32, u64> {
        &self.digests
    }

    /// Number of conflicting digests received for one agent.
    pub fn conflicts(&self) -> u64 {
        self.conflicts
    }

    /// [`tally`] of the known digests.
    pub fn tally(&self) -> Option<Tally> {
        tally(&self.digests, &self.members)
    }
}

impl Protocol for DigestFlood {
    fn outgoing(&mut self, _round: u32, max_payload_len: usize) -> Vec<Payload> {
        let items: Vec<(u32, u64)> = match self.mode {
            Dissemination::Full => self.digests.iter().map(|(&a, &d)| (a, d)).collect(),
            Dissemination::Delta => self
                .fresh
                .iter()
                .filter_map(|a| self.digests.get(a).map(|&d| (*a, d)))
                .collect(),
        };
        self.fresh.clear();
        pack(&items, |_| DIGEST_BOUND, max_payload_len)
            .into_iter()
            .map(Payload::Digests)
            .collect()
    }

    /// Accepts `Digests` with members only, agents strictly increasing.
    fn absorb(&mut self, _from: u32, payload: &Payload) -> Result<(), Reject> {
        let Payload::Digests(items) = payload else {
            return Err(Reject::WrongPayload);
        };
        if items.len() > self.members.len() {
            return Err(Reject::TooLong);
        }
        if items.iter().any(|(a, _)| !self.members.contains(a)) {
            return Err(Reject::ForeignRow);
        }
        if items.windows(2).any(|w| w[0].0 >= w[1].0) {
            return Err(Reject::BadBin);
        }
        for &(a, d) in items {
            match self.digests.get(&a) {
                None => {
                    self.digests.insert(a, d);
                    self.fresh.insert(a);
                }
                Some(&k) if k == d => {}
                Some(&k) => {
                    self.conflicts += 1;
                    if d > k {
                        self.digests.insert(a, d);
                        self.fresh.insert(a);
                    }
                }
            }
        }
        Ok(())
    }

    fn min_payload_len(&self) -> usize {
        DIGEST_BOUND
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_reference_values() {
        // Published FNV-1a 64 test vectors: "" and "a".
        assert_eq!(Fnv1a::new().finish(), 0xcbf29ce484222325);
        assert_eq!(Fnv1a::new().bytes(b"a").finish(), 0xaf63dc4c8601ec8c);
        assert_eq!(Fnv1a::new().bytes(b"foobar").finish(), 0x85944171f73967e8);
        // f64 goes through its little-endian bits.
        let x = 1.5f64;
        assert_eq!(
            digest_f64s(&[x]),
            Fnv1a::new().bytes(&x.to_bits().to_le_bytes()).finish()
        );
        assert_eq!(digest_f64s(&[f64::NAN]), digest_f64s(&[-f64::NAN]));
        assert_ne!(digest_f64s(&[0.0]), digest_f64s(&[-0.0]));
        assert_ne!(digest_f64s(&[1.0, 2.0]), digest_f64s(&[2.0, 1.0]));
    }

    #[test]
    fn tally_majority_then_smallest_id() {
        let members = BTreeSet::from([1, 2, 3, 4, 5]);
        let d = BTreeMap::from([(1, 7), (2, 9), (3, 9), (4, 7), (5, 9)]);
        let t = tally(&d, &members).unwrap();
        assert_eq!(t.resolved, 9);
        assert_eq!(t.disagreeing, BTreeSet::from([1, 4]));
        // Tie 2 : 2 → the digest of agent 1.
        let d = BTreeMap::from([(1, 9), (2, 7), (3, 7), (4, 9)]);
        let t = tally(&d, &members).unwrap();
        assert_eq!(t.resolved, 9);
        assert_eq!(t.disagreeing, BTreeSet::from([2, 3]));
        assert_eq!(t.missing, BTreeSet::from([5]));
        assert_eq!(tally(&BTreeMap::new(), &members), None);
    }
}
