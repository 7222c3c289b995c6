//! The round driver shared by Alg. 3.1, Alg. 3.4 and the digest exchange:
//! `for k = 1, …, d`: broadcast, receive from every neighbour `j ∈ M_i`,
//! merge.
//!
//! A round ends when the whole round-`k` message of every neighbour has
//! arrived, or when `round_timeout` passes (the round then completes with
//! what arrived, and the silent neighbours are recorded in
//! [`ExchangeReport::missing`]); nothing blocks longer than that, unless
//! the context has a liveness probe ([`RoundCtx::with_patience`]): then
//! silent neighbours that are still alive are waited for up to
//! `round_timeout + patience`, dead ones are not. A
//! neighbour is at most one round ahead of a waiting agent (it cannot finish
//! round `k + 1` without the agent's round-`k + 1` message), so its early
//! messages are kept in the [`Inbox`] until their round starts.

use std::collections::{BTreeMap, BTreeSet};
use std::time::Duration;

use crate::clock::Clock;
use crate::membership::Membership;
use crate::protocol::{Protocol, Reject};
use crate::wire::{Envelope, HEADER_BOUND, PROTOCOL_VERSION, Payload, Phase, envelope_len_bound};
use crate::{Link, LinkError};

/// Why an exchange could not run. Bad input from peers is never an error
/// (it is dropped and counted); these are local faults.
#[derive(Debug, thiserror::Error)]
pub enum ConsensusError {
    /// The link failed.
    #[error(transparent)]
    Link(#[from] LinkError),
    /// The agent itself is not a member of the group it runs for.
    #[error("agent {0} is not a member of its group")]
    NotAMember(u32),
    /// The link cannot carry one indivisible item with its header.
    #[error("link carries {max_message_len} bytes, an item needs {needed}")]
    MessageTooSmall {
        /// [`Link::max_message_len`].
        max_message_len: usize,
        /// Header bound + the largest item (bytes).
        needed: usize,
    },
    /// A round's message would need more than `u16::MAX` parts.
    #[error("a round's message needs {0} parts (> 65535)")]
    TooManyParts(usize),
    /// The agent's own contribution is invalid (e.g. a NaN cost).
    #[error("own contribution rejected: {0:?}")]
    InvalidOwn(Reject),
    /// Invalid protocol settings.
    #[error("bad settings: {0}")]
    BadSettings(String),
}

/// Who is talking about what: the header fields of every envelope the agent
/// sends in one exchange.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Header {
    /// Mission id hash.
    pub mission: u64,
    /// Planning step.
    pub step: u64,
    /// Exchange within the step.
    pub phase: Phase,
    /// This agent's id.
    pub me: u32,
    /// This agent's group id.
    pub group: u32,
    /// This agent's current position (world frame, m).
    pub position: [f64; 3],
}

/// Of the given silent neighbours, those still alive (see
/// [`RoundCtx::with_patience`]).
pub type LivenessProbe<'a> = dyn Fn(&BTreeSet<u32>) -> BTreeSet<u32> + 'a;

/// Everything [`run_exchange`] needs besides the link and the machine.
pub struct RoundCtx<'a> {
    /// Header of the envelopes sent.
    pub header: Header,
    /// The group `V_i` (includes `me`).
    pub members: BTreeSet<u32>,
    /// `M_i`: the only senders whose messages are merged.
    pub neighbours: BTreeSet<u32>,
    /// Number of rounds (the diameter `d` of the own component).
    pub rounds: u32,
    /// Longest wait for a round's messages.
    pub round_timeout: Duration,
    /// Clock for deadlines and round times.
    pub clock: &'a dyn Clock,
    /// Extra wait beyond `round_timeout` for silent neighbours that
    /// `probe` reports alive (slow, not dead); zero by default.
    pub patience: Duration,
    /// Which of the given silent neighbours are still alive (e.g. their
    /// process is running); `None`: nobody is waited for beyond
    /// `round_timeout`.
    pub probe: Option<&'a LivenessProbe<'a>>,
    /// After this much of a round, the silent neighbours are checked once
    /// with `gone`; when they are all gone the round ends at once instead
    /// of at `round_timeout` (a dead member cannot answer, and the graph and
    /// the number of rounds stay as agreed). `None`: no early check.
    pub early_check: Option<(Duration, &'a GoneProbe<'a>)>,
}

/// Whether every one of the given neighbours is gone for good (its
/// process dead): [`RoundCtx::early_check`].
pub type GoneProbe<'a> = dyn Fn(&BTreeSet<u32>) -> bool + 'a;

impl<'a> RoundCtx<'a> {
    /// Context from the agreed membership: neighbours `M_i` and
    /// `rounds = d` of the component of `header.me` in the graph with
    /// radius `r_com` (m).
    pub fn new(
        header: Header,
        membership: &Membership,
        r_com: f64,
        round_timeout: Duration,
        clock: &'a dyn Clock,
    ) -> Result<Self, ConsensusError> {
        let graph = membership.graph(r_com);
        let rounds = graph
            .component_diameter(header.me)
            .ok_or(ConsensusError::NotAMember(header.me))?;
        Ok(Self {
            header,
            members: membership.ids().collect(),
            neighbours: graph.neighbours(header.me).into_iter().collect(),
            rounds,
            round_timeout,
            clock,
            patience: Duration::ZERO,
            probe: None,
            early_check: None,
        })
    }

    /// Ends a round `after` its start when every neighbour still silent
    /// is `gone` (see [`RoundCtx::early_check`]).
    pub fn with_early_check(mut self, after: Duration, gone: &'a GoneProbe<'a>) -> Self {
        self.early_check = Some((after, gone));
        self
    }

    /// Waits up to `patience` more for silent neighbours that `probe`
    /// reports alive (asked after one `round_timeout`, then after twice as
    /// long each time, up to 16 round timeouts; on a link that may lose
    /// envelopes the round's message, and every round of this step and the
    /// step before, are sent again each time), so
    /// that a slow member does not fall out of a round while a dead one
    /// costs only `round_timeout`.
    pub fn with_patience(mut self, patience: Duration, probe: &'a LivenessProbe<'a>) -> Self {
        self.patience = patience;
        self.probe = Some(probe);
        self
    }
}

/// What one exchange did.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ExchangeReport {
    /// Rounds run (`d`).
    pub rounds: u32,
    /// Time per round by the injected clock (µs): from the round's first
    /// send to its completion. It includes waiting for neighbours that
    /// are still computing (on a loaded host, the spread of their
    /// planning).
    pub round_us: Vec<u64>,
    /// Per round that completed with every neighbour, when both sides
    /// have a wall clock ([`Clock::wall_us`]): µs from the *latest* send
    /// of the round among this agent and its neighbours to its completion
    /// here — the part of the round that is communication, not waiting
    /// for a neighbour (or this agent) to get there. Meaningful on one
    /// host (the clocks are the same).
    pub latency_us: Vec<u64>,
    /// Neighbours whose message of some round did not (completely) arrive
    /// before the timeout.
    pub missing: BTreeSet<u32>,
    /// The longest a round waited for a neighbour whose message did
    /// complete (µs from the round's first send; 0 for messages that were
    /// waiting in the inbox): the pace of the live swarm, which a hung or
    /// dead neighbour does not inflate ([`crate::Pace`]).
    pub slowest_us: u64,
    /// Bytes sent, by [`envelope_len_bound`] (an upper bound).
    pub bytes_sent: u64,
    /// Envelopes sent.
    pub envelopes_sent: u64,
    /// Retransmissions: how many times a round's message (and the earlier
    /// rounds of the step, [`Inbox`]) was sent again because a neighbour was still
    /// silent after a `round_timeout` (they are counted in
    /// `envelopes_sent` and `bytes_sent` too).
    pub resent: u64,
    /// Dropped envelopes / payloads per reason.
    pub rejected: BTreeMap<Reject, u64>,
    /// Senders of envelopes that arrived for a step (or a finished
    /// exchange of this step) this agent has left: alive and behind, not
    /// hung (a stopped or dead process sends nothing) — evidence that a
    /// silent neighbour is slow (issue 16: slow is not dead). A neighbour
    /// that sends its earlier rounds again after a loss shows up here too.
    pub late: BTreeSet<u32>,
}

impl ExchangeReport {
    /// Total dropped.
    pub fn rejected_total(&self) -> u64 {
        self.rejected.values().sum()
    }

    fn reject(&mut self, r: Reject) {
        *self.rejected.entry(r).or_insert(0) += 1;
    }
}

/// Envelopes that arrived early (a later round, phase or step), kept for
/// their exchange. Bounded: beyond `cap` envelopes the newcomer is dropped
/// and counted as [`Reject::InboxFull`].
#[derive(Clone, Debug)]
pub struct Inbox {
    cap: usize,
    step: u64,
    /// Phases of `step` already run (their late messages are stale).
    done: BTreeSet<Phase>,
    held: BTreeMap<(u64, Phase, u32), Vec<Envelope>>,
    len: usize,
    /// On a lossy link, every envelope this agent sent in the rounds of
    /// step `history_step` so far (the last of them the round before the
    /// current one, which a neighbour of the own group at most one round
    /// behind still waits for). A member of the other group can be
    /// several exchanges behind after the swarm-wide `Groups` flood (the
    /// own group ran on without it), so a retransmission repeats the whole
    /// step: the previous round alone left one UAV waiting for a lost
    /// summary for 5 s while the other group idled (forest, 2 % loss).
    history: Vec<Envelope>,
    history_step: Option<u64>,
    /// The history of the step before `history_step`: the other group can
    /// also be a whole step behind (worldsim moved on without a late
    /// agent), waiting in that step's Groups flood for a lost summary.
    older: Vec<Envelope>,
}

impl Inbox {
    /// An empty inbox holding at most `cap` envelopes.
    pub fn new(cap: usize) -> Self {
        Self {
            cap,
            step: 0,
            done: BTreeSet::new(),
            held: BTreeMap::new(),
            len: 0,
            history: Vec::new(),
            history_step: None,
            older: Vec::new(),
        }
    }

    /// Envelopes held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when nothing is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Removes and returns every held envelope of `(step, phase)`, by
    /// round (for phases the agent handles itself, e.g. `Groups`).
    pub fn take_phase(&mut self, step: u64, phase: Phase) -> Vec<Envelope> {
        let keys: Vec<_> = self
            .held
            .range((step, phase, 0)..=(step, phase, u32::MAX))
            .map(|(k, _)| *k)
            .collect();
        let mut out = Vec::new();
        for k in keys {
            let v = self.held.remove(&k).unwrap_or_default();
            self.len -= v.len();
            out.extend(v);
        }
        out
    }

    fn take(&mut self, step: u64, phase: Phase, round: u32) -> Vec<Envelope> {
        let v = self.held.remove(&(step, phase, round)).unwrap_or_default();
        self.len -= v.len();
        v
    }

    /// Starts `(step, phase)`: forgets older steps (their envelopes stale).
    fn begin(&mut self, step: u64, report: &mut ExchangeReport) {
        if step > self.step {
            self.step = step;
            self.done.clear();
        }
        let old: Vec<_> = self
            .held
            .range(..(step, Phase::Hello, 0))
            .map(|(k, _)| *k)
            .collect();
        for k in old {
            for _ in self.take(k.0, k.1, k.2) {
                report.reject(Reject::Stale);
            }
        }
    }

    /// Ends `(step, phase)`: its leftovers are stale.
    fn finish(&mut self, step: u64, phase: Phase, report: &mut ExchangeReport) {
        if step == self.step {
            self.done.insert(phase);
        }
        for _ in self.take_phase(step, phase) {
            report.reject(Reject::Stale);
        }
    }

    /// Adds the envelopes of a finished round of `step` to the step's
    /// history (a new step starts it afresh).
    fn record(&mut self, step: u64, sent: Vec<Envelope>) {
        if self.history_step != Some(step) {
            self.older = if self.history_step.is_some_and(|k| k + 1 == step) {
                std::mem::take(&mut self.history)
            } else {
                Vec::new()
            };
            self.history.clear();
            self.history_step = Some(step);
        }
        self.history.extend(sent);
    }

    /// What a retransmission repeats besides the current round: every
    /// round of the latest two steps recorded (nothing is recorded on a
    /// link that loses nothing).
    fn recent(&self) -> impl Iterator<Item = &Envelope> {
        self.older.iter().chain(&self.history)
    }

    /// Keeps an envelope that arrived while the agent was not in an
    /// exchange (e.g. during the start barrier) for its later exchange.
    /// False when the inbox is full (the envelope is dropped).
    pub fn push(&mut self, env: Envelope) -> bool {
        let mut report = ExchangeReport::default();
        self.hold(env, &mut report);
        report.rejected.is_empty()
    }

    fn hold(&mut self, env: Envelope, report: &mut ExchangeReport) {
        if self.len >= self.cap {
            report.reject(Reject::InboxFull);
            return;
        }
        self.len += 1;
        self.held
            .entry((env.step, env.phase, env.round))
            .or_default()
            .push(env);
    }
}

impl Default for Inbox {
    /// Holds up to 4096 envelopes.
    fn default() -> Self {
        Self::new(4096)
    }
}

/// Parts received from one neighbour in the current round.
#[derive(Default)]
struct Parts {
    count: u16,
    got: BTreeSet<u16>,
    /// Latest `sent_us` of the parts (0: unknown).
    sent_us: u64,
}

impl Parts {
    fn complete(&self) -> bool {
        self.got.len() == usize::from(self.count)
    }
}

/// Runs `ctx.rounds` rounds of `machine` over `link` (Alg. 3.1 steps 3-9,
/// Alg. 3.4 steps 3-7). Per round: broadcast `machine.outgoing(k)` (split
/// into [`Payload::Part`]s when above the link's message size), then merge
/// round-`k` messages from neighbours until each neighbour's message is
/// complete or the timeout passes.
///
/// Dropped and counted, never merged: another mission or version, the own
/// id, senders outside `ctx.members` or of another group, members that are
/// not neighbours, past rounds/phases/steps, rounds outside `1 ..= d`,
/// malformed parts, duplicate parts, non-finite sender positions, and
/// payloads the machine rejects, and steps more than one ahead. Envelopes
/// of a later round, phase or the next step go to `inbox`.
pub fn run_exchange<L: Link, M: Protocol>(
    link: &mut L,
    ctx: &RoundCtx<'_>,
    machine: &mut M,
    inbox: &mut Inbox,
) -> Result<ExchangeReport, ConsensusError> {
    let h = ctx.header;
    if !ctx.members.contains(&h.me) {
        return Err(ConsensusError::NotAMember(h.me));
    }
    let max_message_len = link.max_message_len();
    let budget = max_message_len.saturating_sub(HEADER_BOUND);
    if budget < machine.min_payload_len() {
        return Err(ConsensusError::MessageTooSmall {
            max_message_len,
            needed: HEADER_BOUND + machine.min_payload_len(),
        });
    }
    let mut report = ExchangeReport {
        rounds: ctx.rounds,
        ..Default::default()
    };
    let round_io_lossy = link.may_lose();
    inbox.begin(h.step, &mut report);
    let timeout_us = u64::try_from(ctx.round_timeout.as_micros()).unwrap_or(u64::MAX);
    let patience_us = u64::try_from(ctx.patience.as_micros()).unwrap_or(u64::MAX);

    for round in 1..=ctx.rounds {
        let t0 = ctx.clock.now_us();
        let sent_us = ctx.clock.wall_us().unwrap_or(0);
        let mine = send_round(
            link,
            &h,
            (round, sent_us),
            machine.outgoing(round, budget),
            &mut report,
        )?;

        let mut parts: BTreeMap<u32, Parts> = BTreeMap::new();
        for env in inbox.take(h.step, h.phase, round) {
            handle(env, ctx, round, machine, &mut parts, inbox, &mut report);
        }
        let mut deadline = t0.saturating_add(timeout_us);
        let hard = deadline.saturating_add(patience_us);
        let mut wait_us = timeout_us;
        let lossy = round_io_lossy;
        let mut round_io = RoundIo {
            link: &mut *link,
            machine: &mut *machine,
            inbox: &mut *inbox,
            report: &mut report,
        };
        if let Some((after, gone)) = ctx.early_check {
            let early = t0
                .saturating_add(u64::try_from(after.as_micros()).unwrap_or(u64::MAX))
                .min(deadline);
            round_io.collect_until(ctx, (round, t0), &mut parts, early)?;
            let silent = silent_neighbours(ctx, &parts);
            if !silent.is_empty() && gone(&silent) {
                deadline = ctx.clock.now_us();
            }
        }
        loop {
            round_io.collect_until(ctx, (round, t0), &mut parts, deadline)?;
            let Some(probe) = ctx.probe else { break };
            let silent = silent_neighbours(ctx, &parts);
            let now = ctx.clock.now_us();
            if silent.is_empty() || now >= hard || probe(&silent).is_empty() {
                break;
            }
            // A live neighbour still silent after a round timeout may have
            // lost what this agent sent (on a lossy link):
            // send this round's message again, and the step's earlier
            // rounds, which a neighbour behind still waits for.
            // Receivers drop what they already have (`Duplicate`, `Stale`).
            if lossy {
                round_io.resend(&mine)?;
            }
            // Backing off (doubling up to 16 round timeouts), the probe
            // with it: 48 agents that each listed the mission's nodes and
            // resent every round timeout kept 2 cores busy with it and
            // slowed every round down further.
            wait_us = wait_us.saturating_mul(2).min(timeout_us.saturating_mul(16));
            deadline = now.saturating_add(wait_us).min(hard);
        }
        machine.end_round(round);
        let silent = silent_neighbours(ctx, &parts);
        if silent.is_empty()
            && let Some(now) = ctx.clock.wall_us()
            && sent_us > 0
            && parts.values().all(|p| p.sent_us > 0)
        {
            // The round could not complete before its last participant
            // sent, this agent included (a late agent finds its
            // neighbours' messages waiting).
            let last = parts.values().map(|p| p.sent_us).fold(sent_us, u64::max);
            report.latency_us.push(now.saturating_sub(last));
        }
        report.missing.extend(silent);
        report.round_us.push(ctx.clock.now_us().saturating_sub(t0));
        if round_io_lossy {
            inbox.record(h.step, mine);
        }
    }
    inbox.finish(h.step, h.phase, &mut report);
    Ok(report)
}

/// Sends the envelopes of the rounds this agent ran in this step and the
/// step before again ([`Inbox::recent`]), for an agent that waits outside
/// an exchange (for its simulator, say) while a neighbour may still wait
/// for one of them: a lost envelope would
/// otherwise hold that neighbour, and in lockstep everyone, until its
/// patience ends. Returns the envelopes sent.
pub fn resend_previous<L: Link>(link: &mut L, inbox: &Inbox) -> Result<usize, ConsensusError> {
    if !link.may_lose() {
        return Ok(0);
    }
    let mut sent = 0;
    for env in inbox.recent() {
        link.send(env)?;
        sent += 1;
    }
    Ok(sent)
}

/// The neighbours whose parts of the current round are not all in,
/// increasing.
fn incomplete<'p>(
    ctx: &'p RoundCtx<'_>,
    parts: &'p BTreeMap<u32, Parts>,
) -> impl Iterator<Item = u32> + 'p {
    ctx.neighbours
        .iter()
        .copied()
        .filter(|j| !parts.get(j).is_some_and(Parts::complete))
}

/// The neighbours whose parts of the current round are not all in.
fn silent_neighbours(ctx: &RoundCtx<'_>, parts: &BTreeMap<u32, Parts>) -> BTreeSet<u32> {
    incomplete(ctx, parts).collect()
}

/// What receiving in a round works on.
struct RoundIo<'r, L, M> {
    link: &'r mut L,
    machine: &'r mut M,
    inbox: &'r mut Inbox,
    report: &'r mut ExchangeReport,
}

impl<L: Link, M: Protocol> RoundIo<'_, L, M> {
    /// Sends the step's earlier rounds and `current` again
    /// ([`Inbox::recent`]).
    fn resend(&mut self, current: &[Envelope]) -> Result<(), ConsensusError> {
        self.report.resent += 1;
        for env in self.inbox.recent().chain(current) {
            self.report.bytes_sent += envelope_len_bound(env) as u64;
            self.report.envelopes_sent += 1;
            self.link.send(env)?;
        }
        Ok(())
    }

    /// Receives and handles envelopes until every neighbour's parts of
    /// `round` (begun at `t0`, µs) are in or the clock reaches `until`.
    fn collect_until(
        &mut self,
        ctx: &RoundCtx<'_>,
        (round, t0): (u32, u64),
        parts: &mut BTreeMap<u32, Parts>,
        until: u64,
    ) -> Result<(), ConsensusError> {
        // Every neighbour whose parts are not all in sends at least one
        // more envelope before the round can end.
        let mut awaited = incomplete(ctx, parts).count();
        while awaited > 0 {
            let now = ctx.clock.now_us();
            if now >= until {
                break;
            }
            match self
                .link
                .recv_awaiting(Duration::from_micros(until - now), awaited)?
            {
                None => break,
                Some(env) => {
                    let from = env.sender;
                    let before = parts.get(&from).is_some_and(Parts::complete);
                    handle(
                        env,
                        ctx,
                        round,
                        self.machine,
                        parts,
                        self.inbox,
                        self.report,
                    );
                    if !before
                        && ctx.neighbours.contains(&from)
                        && parts.get(&from).is_some_and(Parts::complete)
                    {
                        awaited -= 1;
                        let waited = ctx.clock.now_us().saturating_sub(t0);
                        self.report.slowest_us = self.report.slowest_us.max(waited);
                    }
                }
            }
        }
        Ok(())
    }
}

/// Broadcasts one round's payloads; `(round, sent_us)`: the round and the
/// wall-clock stamp of its envelopes. Returns the envelopes sent (kept for
/// a retransmission).
fn send_round<L: Link>(
    link: &mut L,
    h: &Header,
    (round, sent_us): (u32, u64),
    payloads: Vec<Payload>,
    report: &mut ExchangeReport,
) -> Result<Vec<Envelope>, ConsensusError> {
    let n = payloads.len().max(1);
    let count = u16::try_from(n).map_err(|_| ConsensusError::TooManyParts(n))?;
    let payloads = if payloads.is_empty() {
        vec![Payload::Heartbeat]
    } else {
        payloads
    };
    let mut sent = Vec::with_capacity(payloads.len());
    for (index, body) in payloads.into_iter().enumerate() {
        let payload = if count == 1 {
            body
        } else {
            // index < count ≤ u16::MAX.
            Payload::Part {
                index: index as u16,
                count,
                body: Box::new(body),
            }
        };
        let env = Envelope {
            version: PROTOCOL_VERSION,
            mission: h.mission,
            step: h.step,
            phase: h.phase,
            round,
            sender: h.me,
            group: h.group,
            position: h.position,
            sent_us,
            payload,
        };
        report.bytes_sent += envelope_len_bound(&env) as u64;
        report.envelopes_sent += 1;
        link.send(&env)?;
        sent.push(env);
    }
    Ok(sent)
}

/// Classifies one envelope: merge (current round), hold (later), or drop.
fn handle<M: Protocol>(
    env: Envelope,
    ctx: &RoundCtx<'_>,
    round: u32,
    machine: &mut M,
    parts: &mut BTreeMap<u32, Parts>,
    inbox: &mut Inbox,
    report: &mut ExchangeReport,
) {
    let h = &ctx.header;
    if env.version != PROTOCOL_VERSION || env.mission != h.mission {
        return report.reject(Reject::WrongMission);
    }
    if env.sender == h.me {
        return report.reject(Reject::OwnId);
    }
    // Where does it belong in time?
    let key = (env.step, env.phase);
    if env.step < h.step
        || (env.step == h.step && env.phase != h.phase && inbox.done.contains(&env.phase))
    {
        report.late.insert(env.sender);
        return report.reject(Reject::Stale);
    }
    if env.step > h.step.saturating_add(1) {
        return report.reject(Reject::FarFuture);
    }
    if key != (h.step, h.phase) {
        // Another exchange (possibly with another group): judged there.
        return inbox.hold(env, report);
    }
    // This exchange: who sent it?
    if !ctx.members.contains(&env.sender) {
        return report.reject(Reject::NotMember);
    }
    if env.group != h.group {
        return report.reject(Reject::WrongGroup);
    }
    if !ctx.neighbours.contains(&env.sender) {
        return report.reject(Reject::NotNeighbour);
    }
    if !env.position.iter().all(|v| v.is_finite()) {
        return report.reject(Reject::BadPosition);
    }
    // Which round?
    if env.round == 0 || env.round > ctx.rounds {
        return report.reject(Reject::BadRound);
    }
    if env.round < round {
        return report.reject(Reject::Stale);
    }
    if env.round > round {
        return inbox.hold(env, report);
    }
    let (index, count, body) = match &env.payload {
        Payload::Part { index, count, body } => {
            if *count == 0 || index >= count || matches!(**body, Payload::Part { .. }) {
                return report.reject(Reject::BadPart);
            }
            (*index, *count, &**body)
        }
        other => (0, 1, other),
    };
    if let Some(p) = parts.get(&env.sender) {
        if p.count != count {
            return report.reject(Reject::BadPart);
        }
        if p.got.contains(&index) {
            return report.reject(Reject::Duplicate);
        }
    }
    // An empty round message is sent as `Heartbeat` (see `send_round`).
    if !matches!(body, Payload::Heartbeat)
        && let Err(r) = machine.absorb(env.sender, body)
    {
        return report.reject(r);
    }
    let p = parts.entry(env.sender).or_insert_with(|| Parts {
        count,
        got: BTreeSet::new(),
        sent_us: 0,
    });
    p.got.insert(index);
    p.sent_us = p.sent_us.max(env.sent_us);
}
