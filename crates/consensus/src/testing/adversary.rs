//! A hostile network in front of a [`Link`]: it drops everything from
//! chosen senders, holds envelopes back and releases them later in a
//! shuffled order (delay + reorder), delivers some twice, and slips crafted
//! envelopes in between. Decisions come from a seeded SplitMix64, so a plan
//! is reproducible up to thread timing; tests assert only results that
//! must not depend on it.

use std::collections::{BTreeSet, VecDeque};
use std::time::Duration;

use crate::wire::Envelope;
use crate::{Link, LinkError};

/// What the [`Adversary`] does to received envelopes.
#[derive(Clone, Debug, Default)]
pub struct AdversaryPlan {
    /// Seed of the decisions.
    pub seed: u64,
    /// Probability that an envelope is delivered twice.
    pub duplicate: f64,
    /// Probability that an envelope is held back (released after later
    /// ones, or when nothing else arrives within `poll`).
    pub delay: f64,
    /// How long to wait for other traffic before releasing a held envelope.
    pub poll: Duration,
    /// Senders whose envelopes are all dropped (a silent neighbour).
    pub drop_from: BTreeSet<u32>,
    /// Crafted envelopes, one delivered before each genuine one, in order.
    pub inject: VecDeque<Envelope>,
}

/// A [`Link`] wrapper applying an [`AdversaryPlan`] on the receive side.
pub struct Adversary<L> {
    inner: L,
    plan: AdversaryPlan,
    rng: u64,
    held: Vec<Envelope>,
    ready: VecDeque<Envelope>,
}

impl<L: Link> Adversary<L> {
    /// Wraps `inner`.
    pub fn new(inner: L, plan: AdversaryPlan) -> Self {
        let rng = plan.seed;
        Self {
            inner,
            plan,
            rng,
            held: Vec::new(),
            ready: VecDeque::new(),
        }
    }

    /// Uniform in [0, 1) (SplitMix64).
    fn uniform(&mut self) -> f64 {
        self.rng = self.rng.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.rng;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    fn release_one(&mut self) {
        if !self.held.is_empty() {
            let k = ((self.uniform() * self.held.len() as f64) as usize).min(self.held.len() - 1);
            let e = self.held.swap_remove(k);
            self.ready.push_back(e);
        }
    }
}

impl<L: Link> Link for Adversary<L> {
    fn send(&mut self, env: &Envelope) -> Result<(), LinkError> {
        self.inner.send(env)
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Envelope>, LinkError> {
        loop {
            if let Some(e) = self.ready.pop_front() {
                return Ok(Some(e));
            }
            let wait = if self.held.is_empty() {
                timeout
            } else {
                timeout.min(self.plan.poll)
            };
            match self.inner.recv(wait)? {
                None if self.held.is_empty() => return Ok(None),
                None => self.release_one(),
                Some(e) if self.plan.drop_from.contains(&e.sender) => {}
                Some(e) => {
                    if let Some(g) = self.plan.inject.pop_front() {
                        self.ready.push_back(g);
                    }
                    if self.uniform() < self.plan.delay {
                        self.held.push(e);
                    } else {
                        if self.uniform() < self.plan.duplicate {
                            self.ready.push_back(e.clone());
                        }
                        self.ready.push_back(e);
                        if self.uniform() < 0.5 {
                            self.release_one();
                        }
                    }
                }
            }
        }
    }

    fn max_message_len(&self) -> usize {
        self.inner.max_message_len()
    }
}
