//! What a consensus state machine offers the round driver
//! ([`run_exchange`](crate::run_exchange)).

use crate::wire::Payload;

/// How a machine disseminates its knowledge each round. Both reach the same
/// state after `d` rounds on a lossless link (tested); `Delta` sends less.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Dissemination {
    /// The thesis (Alg. 3.1 step 4, Alg. 3.4 step 4): broadcast everything
    /// known, every round.
    Full,
    /// Broadcast only what was learned since the previous round (round 1:
    /// the own contribution). Every item new to an agent is forwarded
    /// exactly once, which floods it hop by hop like `Full` does. A message
    /// lost to a timeout is not repeated (unlike `Full`).
    #[default]
    Delta,
}

/// Why an envelope or a payload was dropped. Counted per reason in
/// [`ExchangeReport::rejected`](crate::ExchangeReport); never fatal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Reject {
    /// Another protocol version or mission id.
    WrongMission,
    /// The envelope claims to come from this agent itself.
    OwnId,
    /// Sender is not a member of the group.
    NotMember,
    /// Sender's group field is not this group.
    WrongGroup,
    /// Sender is a member but not a neighbour (information travels hop by
    /// hop, §3.1.7).
    NotNeighbour,
    /// For a past round, phase or step.
    Stale,
    /// Round number outside `1 ..= d`.
    BadRound,
    /// A future message that did not fit in the [`Inbox`](crate::Inbox).
    InboxFull,
    /// A part already received from that sender in this round.
    Duplicate,
    /// Malformed [`Payload::Part`] (index ≥ count, count 0 or changed
    /// within a round, nested part, too many parts).
    BadPart,
    /// Payload kind that does not belong to this phase.
    WrongPayload,
    /// Non-finite position (NaN or ±∞), in the header or in a row.
    BadPosition,
    /// Cost NaN, negative or −∞ (eq. 3-4 costs are ≥ 0 or +∞).
    BadCost,
    /// Bin index ≥ m, or bins not strictly increasing.
    BadBin,
    /// More items than the group can possibly have produced.
    TooLong,
    /// Hyperplane not finite or its normal not unit length.
    BadPlane,
    /// Row (or digest) of a robot that is not a member of the group.
    ForeignRow,
    /// For a step more than one ahead: no genuine peer can be there in
    /// lockstep (kept out of the bounded [`Inbox`](crate::Inbox), so a
    /// flood of such messages cannot push out genuine early ones).
    FarFuture,
}

/// A consensus state machine driven round by round.
pub trait Protocol {
    /// The parts to broadcast in `round` (1-based), each with an encoded
    /// payload of at most `max_payload_len` bytes by the bounds of
    /// [`payload_len_bound`](crate::wire::payload_len_bound). At least one
    /// (possibly empty) part: the round's message tells neighbours the
    /// sender is done with the round.
    fn outgoing(&mut self, round: u32, max_payload_len: usize) -> Vec<Payload>;

    /// Merges a payload from neighbour `from`. A payload with any invalid
    /// element is rejected as a whole and leaves the state unchanged.
    fn absorb(&mut self, from: u32, payload: &Payload) -> Result<(), Reject>;

    /// Round `round`'s collection is over (complete or timed out): a
    /// machine that defers merging what it absorbed (e.g. to sort once)
    /// finishes it here, so that the round's time includes it. Called by
    /// the driver after every round, before the next round's
    /// [`outgoing`](Self::outgoing). Default: nothing.
    fn end_round(&mut self, _round: u32) {}

    /// Largest payload a single indivisible item can need (bytes); the
    /// driver refuses links whose budget is smaller.
    fn min_payload_len(&self) -> usize;
}
