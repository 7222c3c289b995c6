//! The two consensus protocols of chapter 3 as transport-agnostic state
//! machines: the diameter-round max-merge of the cost matrix (Alg. 3.1) and
//! the diameter-round hyperplane union (Alg. 3.4), plus the decision digest
//! exchange. They talk to peers through the [`Link`] trait only; the
//! iceoryx2 implementation lives in the `bus` crate, and tests use an
//! in-process link ([`testing`], feature `test-link`).
//!
//! Modules: [`graph`] (communication graph and diameter `d`, §3.1.7),
//! [`max_merge`] (Alg. 3.1), [`union`] (Alg. 3.4), [`digest`] (decision
//! digests), [`impair`] (link faults: delay, jitter, loss), [`loss`] (agreed membership change after a failure), [`pace`] (timeouts
//! that follow the measured pace), [`round`] (the `d`-round driver [`run_exchange`]),
//! [`membership`] (the group and its agreed positions), [`wire`] (messages
//! and their size bounds).
#![warn(missing_docs)]

mod chunk;
pub mod clock;
pub mod digest;
pub mod graph;
pub mod groups;
pub mod impair;
pub mod loss;
pub mod max_merge;
pub mod membership;
pub mod pace;
pub mod protocol;
pub mod round;
#[cfg(any(test, feature = "test-link"))]
pub mod testing;
#[cfg(test)]
mod tests;
pub mod transport;
pub mod union;
pub mod wire;

pub use clock::{Clock, SystemClock, TickClock};
pub use digest::{DigestFlood, Fnv1a, Tally, digest_f64s, tally};
pub use formation::split_merge::Passing;
pub use graph::CommGraph;
pub use groups::SummaryFlood;
pub use impair::{Impaired, LinkFaults};
pub use loss::LossFlood;
pub use max_merge::MaxMerge;
pub use membership::Membership;
pub use pace::Pace;
pub use protocol::{Dissemination, Protocol, Reject};
pub use round::{ConsensusError, ExchangeReport, Header, Inbox, RoundCtx, run_exchange};
pub use transport::Transport;
pub use union::{HyperplaneUnion, RowCap};
pub use wire::{CostRow, Envelope, GroupSummary, PROTOCOL_VERSION, Payload, Phase};

use std::time::Duration;

/// Why a link operation failed. Transport errors are fatal to the round;
/// malformed input is never an error here (a link drops and counts it).
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The transport itself failed (shared memory gone, socket closed, …).
    #[error("transport failed: {0}")]
    Transport(String),
}

/// A broadcast link to the other agents of the swarm (one per agent).
///
/// `send` reaches every agent subscribed to the swarm bus (neighbourhood
/// filtering by `r_com` is done by the protocol, not the link). `recv`
/// blocks until one envelope arrives or `timeout` passes; envelopes that do
/// not decode, or carry another mission id or protocol version, are
/// dropped (and counted) by the link, never returned. A link never returns
/// the agent's own envelopes.
pub trait Link {
    /// Broadcasts one envelope.
    fn send(&mut self, env: &Envelope) -> Result<(), LinkError>;
    /// The next envelope from another agent, or `None` after `timeout`.
    fn recv(&mut self, timeout: Duration) -> Result<Option<Envelope>, LinkError>;
    /// [`Link::recv`] for a caller that cannot make progress before
    /// `awaited` more envelopes have reached it (a round waiting for
    /// `awaited` neighbours): a link may sleep through the ones before,
    /// but never past the `awaited`-th nor past `timeout`. The default
    /// wakes for each, as `recv`.
    fn recv_awaiting(
        &mut self,
        timeout: Duration,
        awaited: usize,
    ) -> Result<Option<Envelope>, LinkError> {
        let _ = awaited;
        self.recv(timeout)
    }
    /// Largest encoded envelope the link can carry (bytes); protocols
    /// split their payload into several envelopes above it.
    fn max_message_len(&self) -> usize {
        usize::MAX
    }
    /// Whether an envelope sent may never arrive (a radio, an impaired
    /// link). Rounds then retransmit while they wait for a live neighbour
    /// ([`run_exchange`]). False by default: shared memory between
    /// lockstep rounds loses nothing (a sender is at most one round ahead
    /// of a receiver), and 96 agents resending to each other spent the
    /// cores on duplicates.
    fn may_lose(&self) -> bool {
        false
    }
}
