//! The messages agents exchange on the swarm bus (DESIGN §3): every one
//! carries protocol version, mission id, step, phase, round, sender, group
//! and sender position.

use serde::{Deserialize, Serialize};

/// Bumped on every incompatible change of [`Envelope`] or [`Payload`].
pub const PROTOCOL_VERSION: u16 = 6;

/// Which exchange of a planning step a message belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Phase {
    /// Start barrier / membership announcement before step 0.
    Hello,
    /// Liveness only.
    Heartbeat,
    /// Alg. 3.1: cost-matrix max-merge.
    Costs,
    /// Alg. 3.4: hyperplane union.
    Region,
    /// Digest of the optimized decision.
    Decision,
    /// What the merge test (eq. 3-9/3-10) needs from the other group.
    Groups,
    /// Which members the group drops at the end of the step
    /// ([`LossFlood`](crate::LossFlood)).
    Membership,
    /// Alg. 3.4 again, from the needle, after a step whose region held no
    /// formation (`step::retry_seed`).
    RegionRetry,
}

/// One robot's row of the cost matrix (eq. 3-4) in compact form: only the
/// obstacle part `(R_det − d_θ)·w_d` (or `+∞` when `d_θ < d_s`) of the bins
/// where it is non-zero. The deviation part `|α − θ|·w_a` is computed by
/// every member from the agreed centre, so it never travels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CostRow {
    /// Robot (agent id) the row belongs to.
    pub robot: u32,
    /// That robot's position when it computed the row (world frame, m).
    pub position: [f64; 3],
    /// `(bin, obstacle cost)` pairs, bins strictly increasing.
    pub bins: Vec<(u16, f64)>,
}

/// A group's summary for the merge test across groups (eq. 3-9, 3-10).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupSummary {
    /// Group id (the smallest member id).
    pub group: u32,
    /// Members, increasing.
    pub members: Vec<u32>,
    /// Agreed centre of the group (m).
    pub center: [f64; 3],
    /// Agreed heading θ* of the group (rad), `None` when holding.
    pub heading: Option<f64>,
    /// Position of each member (same order as `members`, m), so that after
    /// a merge every agent knows where the other group's bodies are.
    pub positions: Vec<[f64; 3]>,
    /// The group sees the other group through free space (the merge test's
    /// line of sight, `formation::split_merge::sees_group`), from data the
    /// group agreed on.
    pub sees_other: bool,
    /// The group flew the lattice last step (else the polygon): the shape
    /// of its outline in the merge test, so that both groups give each
    /// outline the same shape and so reach the same answer.
    pub lattice: bool,
    /// The group merged at the last step and checks the merge in this
    /// one (a group the other half did not join comes apart again): the
    /// other group does not merge with it this step.
    pub checking: bool,
    /// The sides its members in view would pass an obstacle on
    /// (`formation::split_merge::passing`): a group still passing one on
    /// its far side does not merge.
    pub passing: formation::split_merge::Passing,
}

/// The payload of one envelope.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Payload {
    /// Start barrier: the sender is connected; `ready` lists who it has heard.
    Hello {
        /// Agent ids the sender has heard from so far.
        heard: Vec<u32>,
    },
    /// Liveness only.
    Heartbeat,
    /// Alg. 3.1: rows of the cost matrix known to the sender (new ones only
    /// under delta flooding).
    Costs(Vec<CostRow>),
    /// Alg. 3.4: hyperplanes `[a_x, a_y, a_z, b]` with `‖a‖ = 1`.
    Region(Vec<[f64; 4]>),
    /// Digest of the sender's decision for this step.
    Decision(u64),
    /// The sender group's summary.
    Groups(GroupSummary),
    /// Decision digests known to the sender, `(agent, digest)` with agents
    /// strictly increasing (flooded over the group like the cost rows).
    Digests(Vec<(u32, u64)>),
    /// Members the sender proposes to drop (dead or silent for
    /// `peer_timeout_ms`), ids strictly increasing.
    Lost(Vec<u32>),
    /// Part `index` of `count` of one round's message when it does not fit
    /// in one envelope ([`Link::max_message_len`](crate::Link)); `body` is
    /// never itself a `Part`. A round's message without a wrapper is part 0
    /// of 1.
    Part {
        /// 0-based part number, `< count`.
        index: u16,
        /// Number of parts the sender sends in this round (≥ 1).
        count: u16,
        /// The part's content.
        body: Box<Payload>,
    },
}

/// Conservative bound on the encoded size of an envelope's header, including
/// the payload tag, a [`Payload::Part`] wrapper and one vector length
/// (bytes). The bincode-2 encodings are ≤ 82 bytes (fixed-width integers)
/// and ≤ 71 bytes (standard varint configuration).
pub const HEADER_BOUND: usize = 128;
/// Bound on one [`CostRow`] without its bins: robot ≤ 5, position 24, the
/// bins' length ≤ 9 bytes (bincode's varint; fixed-width: 36 bytes).
pub const ROW_BOUND: usize = 40;
/// Bound on one `(bin, cost)` pair of a [`CostRow`]: the bin ≤ 3 bytes
/// (varint of a u16), the cost 8 (bincode's maxima; fixed-width: 10). Exact,
/// so that a row of both of an agent's rows (`2 × 360` bins, the agent's
/// row layout) fits the 8 KiB swarm message with its header.
pub const BIN_BOUND: usize = 11;
/// Bound on one hyperplane `[f64; 4]` (bincode: 32 bytes).
pub const PLANE_BOUND: usize = 40;
/// Bound on one `(agent, digest)` pair (bincode: ≤ 14 bytes).
pub const DIGEST_BOUND: usize = 16;

/// Upper bound on the encoded size of one cost row (bytes):
/// `ROW_BOUND + BIN_BOUND · |bins|`.
pub fn row_len_bound(row: &CostRow) -> usize {
    ROW_BOUND + BIN_BOUND * row.bins.len()
}

/// Upper bound on the encoded size of a payload without the header (bytes).
pub fn payload_len_bound(payload: &Payload) -> usize {
    match payload {
        Payload::Hello { heard } => 4 * heard.len(),
        Payload::Heartbeat => 0,
        Payload::Costs(rows) => rows.iter().map(row_len_bound).sum(),
        Payload::Region(planes) => PLANE_BOUND * planes.len(),
        Payload::Decision(_) => 8,
        Payload::Groups(g) => 64 + 8 * g.members.len(),
        Payload::Digests(d) => DIGEST_BOUND * d.len(),
        Payload::Lost(ids) => 4 * ids.len(),
        Payload::Part { body, .. } => payload_len_bound(body),
    }
}

/// Upper bound on the encoded size of an envelope (bytes):
/// [`HEADER_BOUND`] + [`payload_len_bound`]. Used to split messages below
/// [`Link::max_message_len`](crate::Link) and to count bytes sent; the
/// encoding itself lives in the `bus` crate, whose tests should check the
/// bound against the real encoder.
pub fn envelope_len_bound(env: &Envelope) -> usize {
    HEADER_BOUND + payload_len_bound(&env.payload)
}

/// Header + payload of every swarm message.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// [`PROTOCOL_VERSION`] of the sender.
    pub version: u16,
    /// Mission id hash (missions never trust each other's messages).
    pub mission: u64,
    /// Planning step.
    pub step: u64,
    /// Exchange within the step.
    pub phase: Phase,
    /// Round within the exchange (1 ..= d).
    pub round: u32,
    /// Sender agent id.
    pub sender: u32,
    /// Sender's group id.
    pub group: u32,
    /// Sender position (world frame, m).
    pub position: [f64; 3],
    /// The sender's wall clock when it sent the envelope (µs since the
    /// Unix epoch, [`crate::Clock::wall_us`]; 0 when it has none). Only
    /// for the round latency measured on one host; never trusted for
    /// anything else.
    pub sent_us: u64,
    /// The message.
    pub payload: Payload,
}
