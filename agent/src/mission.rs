//! The loop of DESIGN §3 for one UAV, in lockstep with worldsim.
//!
//! One planning step is a sequence of phases (one method each): sense and
//! direction costs, cost consensus (Alg. 3.1), the merge test across groups
//! (Alg. 3.3), region and hyperplane union (Alg. 3.4), optimization and
//! assignment with the decision digest, the membership change, the command.
//!
//! Faults (issue 5): a member whose row is missing from the agreed cost
//! matrix is left out of that step's formation (the shape is regenerated for
//! the members present, so every survivor computes the same one) and its
//! body counts as an obstacle; it is *dropped* once it is a suspect of some
//! survivor ([`crate::peers`]: node dead, or silent for `peer_timeout_ms`)
//! and the group has flooded the suspects ([`LossFlood`]), at the end of
//! that step, with the reassign flag raised. A dropped agent is kept out:
//! if it resumes (SIGCONT) it finds the simulator steps ahead of it, or
//! itself in the agreed loss set, and exits; its UAV hovers (worldsim) and
//! stays an obstacle.

use crate::awake::AwakeClock;
use crate::params;
use crate::peers::PeerWatch;
use crate::scan::obstacle_points;
use crate::setpoint::{Period, PeriodEnd, SetpointLoop};
use crate::swarm_link::SwarmLinks;
use crate::vehicle::{Sensed, Vehicle, WorldsimLink};
use anyhow::{Context, Result, anyhow, bail};
use bus::liveness::Role as NodeRole;
use bus::signals::stop_requested;
use bus::world::SenseMsg;
use bus::{AgentPresence, Bus, BusOptions, SwarmPort};
use config::Scenario;
use consensus::{
    CostRow, DigestFlood, Dissemination, Envelope, Fnv1a, GroupSummary, Header, HyperplaneUnion,
    Inbox, Link, LossFlood, MaxMerge, Membership, PROTOCOL_VERSION, Payload, Phase, RoundCtx,
    SummaryFlood, run_exchange,
};
use formation::guide::Mode;
use formation::nalgebra::{Vector2, Vector3};
use formation::region::{self, Polytope};
use formation::shape::ShapeKind;
use formation::split_merge::{self, GroupOutline, GroupState};
use formation::step::{
    self, DirectionDecision, FormationDecision, FormationState, Member, PlannerParams,
};
use report::events::{AgentEvent, AgentStep, ExitKind};
use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::rc::Rc;
use std::time::{Duration, Instant};

/// Group id used in the header of swarm-wide exchanges (Groups phase).
const SWARM: u32 = u32::MAX;
/// How long the first sense message and the start barrier may take.
const STARTUP: Duration = Duration::from_secs(60);
/// When a round's silent neighbours are checked for dead processes (a
/// killed member then costs this instead of `round_timeout_ms` per round).
const EARLY_CHECK: Duration = Duration::from_millis(20);
/// The retransmission timeout of a lossy link: this many times the median
/// of recent exchanges' median round latency ([`consensus::Pace::bounded`]) …
const RESEND_FACTOR: f64 = 3.0;
/// … and never less than this.
const RESEND_FLOOR: Duration = Duration::from_millis(20);
/// Most rows a single IRIS region contributes (a cap for hostile input).
const MAX_ROWS_PER_AGENT: usize = 256;

fn emit(e: &AgentEvent) {
    let mut out = std::io::stdout().lock();
    let _ = serde_json::to_writer(&mut out, e);
    let _ = out.write_all(b"\n");
    let _ = out.flush();
}

fn v3(p: [f64; 3]) -> Vector3<f64> {
    Vector3::from(p)
}

/// The swarm's grouping as every agent holds it (same on every member).
#[derive(Clone, Debug)]
struct Swarm {
    /// Live agents.
    live: BTreeSet<u32>,
    /// Groups: sets of agent ids (one, or two after a split).
    groups: Vec<BTreeSet<u32>>,
    /// Last agreed position of every live agent.
    positions: BTreeMap<u32, [f64; 3]>,
    /// Last target of every agent of the own group (as every member computed it).
    targets: BTreeMap<u32, [f64; 3]>,
    /// Members of the own group whose rows were in the last agreed cost
    /// matrix (the others' bodies are obstacles until they are back).
    present: BTreeSet<u32>,
    /// Dropped agents with their last agreed position: their UAVs hover
    /// near there (worldsim failsafe), so they are kept out of the region
    /// like the other group's UAVs, and their scan points stay obstacles.
    /// Each as (last agreed position, last target): the UAV flew towards
    /// the target until worldsim noticed, then braked to a stop.
    fallen: BTreeMap<u32, ([f64; 3], [f64; 3])>,
    /// Dropped agents whose process was alive when they were dropped:
    /// out of reach (a partition) or hung. They may be flying to the goal
    /// as a group of their own, so the groups aim at separate points
    /// ([`Agent::group_goal`]).
    apart: BTreeSet<u32>,
    /// The two groups a merge made this group of, until the merge is
    /// checked (empty: no merge to check). A merge is decided by each
    /// group on its own: a group whose decision digests differed drops
    /// it while the other applies it. So in the next step the merged
    /// group keeps the merge only when every member was present in its
    /// rounds, else the two groups come back ([`Agent::merge_test`],
    /// [`round_group`]); the check takes that one step.
    merged_from: Vec<BTreeSet<u32>>,
}

/// The group id the rounds of a group's step carry: its smallest member,
/// but while a merge is checked ([`Swarm::merged_from`]) a tag of all its
/// members that no group of single ids uses (high bit set). A half that
/// did not merge may be named after the same smallest member as the
/// merged group; with the same id in the headers the merged side took
/// that half's rows as its own members' while the half refused the
/// merged side's, and the merged side saw everyone present (random
/// forest 22 of `launcher campaign --diverge`: agent 2 merged alone and
/// was dropped).
fn round_group(group: &BTreeSet<u32>, checking: bool) -> u32 {
    let first = group.first().copied().unwrap_or(0);
    if !checking {
        return first;
    }
    let h = group.iter().fold(Fnv1a::new(), |h, i| h.u64(u64::from(*i)));
    0x8000_0000 | (h.finish() as u32 & 0x7fff_ffff)
}

/// What the merge test (Alg. 3.3) changes in the groups from the next
/// step on. Part of the decision digest; dropped when the digests differ.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum GroupChange {
    /// The groups stay as they are.
    Keep,
    /// Two groups merge into one.
    Merge,
    /// A merge in its check ([`Swarm::merged_from`]) missed members: the
    /// two groups of before come back
    /// ([`report::events::StepEvent::MergeUndone`]).
    Unmerge,
}

impl GroupChange {
    /// The check of a merge: kept when every member of the merged group
    /// was present in its step (the other half merged too), undone
    /// otherwise (it did not, or a member fell silent in that step).
    fn check(all_present: bool) -> Self {
        if all_present {
            Self::Keep
        } else {
            Self::Unmerge
        }
    }

    fn code(self) -> u64 {
        match self {
            Self::Keep => 0,
            Self::Merge => 1,
            Self::Unmerge => 2,
        }
    }
}

impl Swarm {
    fn group_of(&self, id: u32) -> BTreeSet<u32> {
        self.groups
            .iter()
            .find(|g| g.contains(&id))
            .cloned()
            .unwrap_or_default()
    }
    fn split(&self) -> bool {
        self.groups.len() > 1
    }
    /// Whether the own group was made by a merge that is not checked yet
    /// (see [`Swarm::merged_from`]).
    fn checking_merge(&self) -> bool {
        !self.merged_from.is_empty()
    }

    /// The groups from the next step on after the own group `own` decided
    /// a split (Alg. 3.2) or a change of [`GroupChange`] (Alg. 3.3, and the
    /// check of [`Swarm::merged_from`]). Pushes the event; returns whether
    /// the group changed (the next step assigns afresh).
    fn change_groups(
        &mut self,
        own: &BTreeSet<u32>,
        split: Option<&(Vec<u32>, Vec<u32>)>,
        change: GroupChange,
        events: &mut Vec<report::events::StepEvent>,
    ) -> bool {
        use report::events::StepEvent;
        // A merge is checked in the one step after it, the same step on
        // every member (so all switch back to the plain group id at once).
        let before = std::mem::take(&mut self.merged_from);
        if let Some((left, right)) = split {
            self.groups.retain(|g| g != own);
            self.groups.push(left.iter().copied().collect());
            self.groups.push(right.iter().copied().collect());
            self.groups.sort();
            events.push(StepEvent::Split);
            return true;
        }
        match change {
            GroupChange::Keep => false,
            GroupChange::Merge if self.split() => {
                self.merged_from = self.groups.clone();
                events.push(StepEvent::Merge);
                self.groups = vec![self.groups.iter().flatten().copied().collect()];
                true
            }
            GroupChange::Merge => false,
            GroupChange::Unmerge if before.len() == 2 => {
                self.groups = before;
                events.push(StepEvent::MergeUndone);
                true
            }
            GroupChange::Unmerge => false,
        }
    }
}

struct Agent<'a> {
    s: &'a Scenario,
    p: PlannerParams,
    id: u32,
    /// Who of the mission is alive, on its transport (what the liveness
    /// checks of [`crate::peers`] read).
    mission: Rc<dyn AgentPresence>,
    mission_hash: u64,
    link: Box<dyn SwarmPort>,
    vehicle: Vehicle,
    setpoints: SetpointLoop,
    inbox: Inbox,
    /// Timeouts discount this agent's own stalls ([`AwakeClock`]).
    clock: Rc<AwakeClock>,
    rejected: BTreeMap<String, u64>,
    peers: PeerWatch,
    /// The mission goal (`p.goal` is the own group's goal of the step).
    goal: Vector3<f64>,
    /// Every agent's offset in the start formation from its centre.
    slots: BTreeMap<u32, Vector3<f64>>,
    /// CPU time spent inside this step's consensus exchanges (µs).
    exchange_cpu_us: u64,
    /// The last step's command was a path-hold (the straight flight to
    /// the target crossed an obstacle's clearance).
    path_held: bool,
    /// This agent's last own IRIS region (rows), the fallback when IRIS
    /// fails ([`region_fallback`]).
    last_region: Vec<[f64; 4]>,
    /// Simulated time of the previous step's sense message (s): the
    /// members' velocities are their agreed positions' change since then.
    prev_t: Option<f64>,
    /// The own group's memory across steps (issue 14): its previous agreed
    /// heading (the turning term of eq. 3-4) and its coarse map, progress
    /// monitor and guide path. Fed only agreed data, so the same on every
    /// member; a merge starts it afresh.
    memory: GroupMemory,
    /// The swarm's pace: how long recent steps' rounds waited for the
    /// slowest neighbour that answered; it scales the peer timeout and
    /// the rounds' patience (issue 16).
    pace: consensus::Pace,
    /// This step's longest wait for a neighbour that answered (µs).
    step_wait_us: u64,
    /// Median round latency of recent exchanges: the retransmission
    /// timeout of a lossy link follows it.
    rtt: consensus::Pace,
    /// What `comms.link_faults` dropped so far (`None`: no link faults).
    faults: Option<bus::impair::FaultCounters>,
    /// Drops already reported in an earlier step's record.
    link_dropped: u64,
    /// Faults injected into this agent's own decisions (`launcher run
    /// --diverge`); none in a normal flight.
    injected: Injected,
    /// Where the agent's events go (stdout in the binary).
    events: &'a mut dyn FnMut(&AgentEvent),
}

/// Faults an agent injects into its own decisions, for tests of the
/// protocol's answer to a member whose decision differs (a flipped bit,
/// floating-point drift): `launcher run --diverge ID@merge`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Injected {
    /// At the first step whose merge test says merge, report a decision
    /// digest other than the one computed: the own group's digests
    /// differ, so it holds and drops the merge while the other group
    /// applies it.
    pub diverge_at_merge: bool,
}

/// See [`Agent::memory`].
struct GroupMemory {
    heading: Option<f64>,
    escape: formation::guide::Escape,
    /// The last aim point in escape (the frame of the next step's rows).
    aim: Option<Vector3<f64>>,
}

impl GroupMemory {
    fn new(s: &Scenario, p: &PlannerParams) -> Result<Self> {
        Ok(Self {
            heading: None,
            escape: formation::guide::Escape::new(params::escape(s), p)
                .context("the coarse map of the dead-end escape")?,
            aim: None,
        })
    }
}

/// What the step's consensus rounds measured (µs): wall time of every
/// round, and the latency of every complete one
/// (`ExchangeReport::{round_us, latency_us}`).
#[derive(Default)]
struct Rounds {
    wall_us: Vec<u64>,
    latency_us: Vec<u64>,
    /// Rounds sent again (`ExchangeReport::resent`).
    resent: u64,
}

/// Why the agent leaves, typed for the launcher, with a sentence for people.
struct Exit {
    kind: ExitKind,
    reason: String,
}

impl Exit {
    fn stopped(reason: &str) -> Self {
        Self {
            kind: ExitKind::Stopped,
            reason: reason.to_string(),
        }
    }

    fn kept_out(reason: String) -> Self {
        Self {
            kind: ExitKind::KeptOut,
            reason,
        }
    }
}

/// What a planning step hands on: the next step's swarm and formation,
/// whether the next step reassigns, and the own target for the setpoint
/// loop (`None`: hold).
struct StepOutcome {
    swarm: Swarm,
    formation: Option<FormationState>,
    reassign: bool,
    target: Option<[f64; 3]>,
    /// The own group and its agreed heading (degrees), as reported.
    group: u32,
    heading_deg: Option<f64>,
}

/// What the decision digests of a step say ([`consensus::tally`]).
struct Verdict {
    /// The resolved digest is not this agent's (a disagreement, counted).
    own_differs: bool,
    /// Members whose digest differed from the resolved one.
    disagreeing: BTreeSet<u32>,
    /// Members whose digest did not arrive and whose process is alive.
    missing: BTreeSet<u32>,
}

impl Verdict {
    /// Whether the step's decision may not be shared by every member
    /// present: then this agent holds ([`StepEvent::DecisionHold`]).
    ///
    /// [`StepEvent::DecisionHold`]: report::events::StepEvent::DecisionHold
    fn hold(&self) -> bool {
        self.diverged() || !self.missing.is_empty()
    }

    /// Whether some digest that arrived differs from another: the members
    /// do not all hold the same decision. The step's merge and split are
    /// then dropped by every member that saw it (with the merge test's
    /// answer in the digest, a member whose test differs is seen). A
    /// digest that merely did not arrive drops neither: the members that
    /// heard it all merge or split, and the one that missed it must do as
    /// they do.
    fn diverged(&self) -> bool {
        self.own_differs || !self.disagreeing.is_empty()
    }
}

/// Per-step scratch: who, where, and what the phases measured.
struct StepCtx {
    step: u64,
    me: u32,
    pos: [f64; 3],
    group: BTreeSet<u32>,
    /// The group's id: its smallest member (in the step records).
    gid: u32,
    /// The group the rounds of this step name in their headers
    /// ([`round_group`]).
    round_gid: u32,
    busy: Duration,
    rounds: Rounds,
    events: Vec<report::events::StepEvent>,
    stage_ms: [f64; 3],
    /// Positions agreed at the previous step (the group's last centre).
    before: BTreeMap<u32, [f64; 3]>,
    /// Simulated seconds since the step `before` was agreed at (`None` at
    /// the first step).
    since_before: Option<f64>,
    /// This step's obstacle points (scan without the members' bodies), for
    /// the path check of the command.
    obstacles: Vec<Vector3<f64>>,
}

impl StepCtx {
    fn header(&self, mission: u64, phase: Phase, group: u32) -> Header {
        Header {
            mission,
            step: self.step,
            phase,
            me: self.me,
            group,
            position: self.pos,
        }
    }
}

/// Runs the mission for agent `id` on the transport of `opts` until
/// worldsim stops or SIGTERM: [`fly`] over the transport's adapters
/// ([`SwarmLinks::open`], [`WorldsimLink`]), one JSON line per event on
/// stdout.
pub fn fly_on_bus(
    s: &Scenario,
    id: u32,
    mission: &str,
    opts: &BusOptions,
    injected: Injected,
) -> Result<()> {
    let node = Bus::open(mission, NodeRole::Agent(id), opts)
        .map_err(|e| anyhow!("opening the mission on {}: {e}", opts.transport))?;
    let links = SwarmLinks::open(&node, s, id)?;
    let vehicle = Vehicle::new(
        Box::new(WorldsimLink::open(&node, id)?),
        id,
        s.run.mode == config::Mode::Realtime,
    );
    fly(s, id, links, vehicle, &mut emit, injected)
}

/// Runs the mission of agent `id` (Alg. 3.1 and 3.4 each planning step,
/// the setpoint loop between them) over its swarm link and its vehicle
/// until the vehicle is gone ([`crate::vehicle::SimulatorGone`], an
/// error), SIGTERM, or the swarm leaves it behind. Every event goes to
/// `events`, the last an [`AgentEvent::Exit`].
pub fn fly(
    s: &Scenario,
    id: u32,
    links: SwarmLinks,
    vehicle: Vehicle,
    events: &mut dyn FnMut(&AgentEvent),
    injected: Injected,
) -> Result<()> {
    let n = s.mission.uavs;
    let SwarmLinks {
        mission,
        rounds: link,
        beacons,
        presence,
        telemetry,
        faults,
    } = links;
    let setpoints = SetpointLoop::new(
        s,
        id,
        &mission,
        presence.clone(),
        beacons,
        telemetry,
        params::safety(s),
    );
    let planner = params::planner(s);
    let clock = Rc::new(AwakeClock::new());
    if !clock.discounts_stalls() {
        tracing::warn!(
            "agent {id}: /proc/thread-self/schedstat unreadable: timeouts run on the wall clock"
        );
    }
    let mut a = Agent {
        s,
        p: planner.clone(),
        id,
        mission: presence,
        mission_hash: bus::mission::mission_hash(&mission),
        link,
        vehicle,
        setpoints,
        inbox: Inbox::new(64 * n.max(8)),
        clock: clock.clone(),
        rejected: BTreeMap::new(),
        peers: PeerWatch::new(
            0..n as u32,
            Duration::from_millis(s.comms.peer_timeout_ms),
            clock,
        ),
        goal: Vector3::from(s.mission.goal),
        slots: start_slots(&s.start_positions()),
        exchange_cpu_us: 0,
        prev_t: None,
        path_held: false,
        last_region: Vec::new(),
        memory: GroupMemory::new(s, &planner)?,
        pace: consensus::Pace::new(s.comms.pace_factor),
        step_wait_us: 0,
        faults,
        link_dropped: 0,
        rtt: consensus::Pace::new(RESEND_FACTOR),
        injected,
        events,
    };
    let exit = match a.run() {
        Ok(r) => r,
        Err(e) => {
            let kind = if e.downcast_ref::<crate::vehicle::SimulatorGone>().is_some() {
                ExitKind::SimulatorGone
            } else {
                ExitKind::Error
            };
            a.exit(Exit {
                kind,
                reason: format!("error: {e:#}"),
            });
            return Err(e);
        }
    };
    a.exit(exit);
    Ok(())
}

impl Agent<'_> {
    fn exit(&mut self, Exit { kind, reason }: Exit) {
        let mut rejected = self.rejected.clone();
        let r = self.link.rejected();
        for (k, v) in [
            ("decode", r.decode),
            ("version", r.version),
            ("mission", r.mission),
            ("oversized", r.oversized),
            ("beacon", self.setpoints.rejected()),
        ] {
            if v > 0 {
                *rejected.entry(k.to_string()).or_default() += v;
            }
        }
        tracing::info!("agent {}: exit: {reason}", self.id);
        (self.events)(&AgentEvent::Exit {
            id: self.id,
            kind,
            reason,
            rejected,
        });
    }

    /// Simulated seconds between the previous step's state (at `prev_t`)
    /// and `msg`, for the members' velocities ([`StepCtx::since_before`]).
    /// In lockstep every member senses at the same instant, so its own
    /// clock is the group's. In real time each member skips to its newest
    /// state and senses at an instant of its own: each clock would give
    /// each member velocities of its own and a decision of its own (a
    /// digest that differs, held: 1 flight in 4 with an agent starved,
    /// 2026-12-24). There the planning period is what they agree on.
    fn since(&self, prev_t: f64, msg: &SenseMsg) -> f64 {
        if self.vehicle.catches_up() {
            self.s.planning_period()
        } else {
            msg.t - prev_t
        }
    }

    /// Receipts the link faults dropped since the previous step's record.
    fn link_dropped_since_last(&mut self) -> u64 {
        let Some(c) = &self.faults else { return 0 };
        let total = c.envelopes_dropped() + c.beacons_dropped();
        let new = total.saturating_sub(self.link_dropped);
        self.link_dropped = total;
        new
    }

    fn count(&mut self, report: &consensus::ExchangeReport) {
        for (r, c) in &report.rejected {
            *self.rejected.entry(format!("{r:?}")).or_default() += c;
        }
    }

    /// The point the own group flies to. The mission goal, unless agents
    /// were dropped alive (`Swarm::apart`): then each group aims at its
    /// members' share of the start formation moved to the goal, `goal +
    /// mean_{i ∈ group} slot_i`, so that components of a partition, which
    /// cannot agree with each other, do not all converge on one point
    /// (the thesis assumes a connected graph, §3.1.7). The launcher's goal
    /// test (the live agents' centre) still holds: the shares of all
    /// groups average to the live agents' mean slot, 0.28 m from the goal
    /// for five of six (a hung agent kept out).
    fn group_goal(&self, swarm: &Swarm, group: &BTreeSet<u32>) -> Vector3<f64> {
        if swarm.apart.is_empty() || group.is_empty() {
            return self.goal;
        }
        let sum = group
            .iter()
            .filter_map(|i| self.slots.get(i))
            .fold(Vector3::zeros(), |a, v| a + v);
        self.goal + sum / group.len() as f64
    }

    fn envelope(
        &self,
        step: u64,
        phase: Phase,
        group: u32,
        position: [f64; 3],
        payload: Payload,
    ) -> Envelope {
        Envelope {
            version: PROTOCOL_VERSION,
            mission: self.mission_hash,
            step,
            phase,
            round: 0,
            sender: self.id,
            group,
            position,
            sent_us: 0,
            payload,
        }
    }

    /// Start barrier: everyone connected and everyone knows it. Returns
    /// every agent's position (from the envelopes' headers).
    fn barrier(&mut self, position: [f64; 3]) -> Result<BTreeMap<u32, [f64; 3]>> {
        let n = self.s.mission.uavs as u32;
        let mut heard: BTreeMap<u32, ([f64; 3], bool)> = BTreeMap::new();
        heard.insert(self.id, (position, false));
        let started = Instant::now();
        let mut last = Instant::now() - Duration::from_secs(1);
        loop {
            let all_heard = heard.len() as u32 == n;
            let all_done = all_heard && heard.iter().all(|(&i, (_, full))| i == self.id || *full);
            if last.elapsed() >= Duration::from_millis(50) || all_done {
                let env = self.envelope(
                    0,
                    Phase::Hello,
                    0,
                    position,
                    Payload::Hello {
                        heard: heard.keys().copied().collect(),
                    },
                );
                self.link
                    .send(&env)
                    .map_err(|e| anyhow!("swarm bus: {e}"))?;
                last = Instant::now();
            }
            if all_done {
                return Ok(heard.into_iter().map(|(i, (p, _))| (i, p)).collect());
            }
            if started.elapsed() > STARTUP || stop_requested() {
                bail!("start barrier: heard {} of {} agents", heard.len(), n);
            }
            if let Some(env) = self
                .link
                .recv(Duration::from_millis(20))
                .map_err(|e| anyhow!("swarm bus: {e}"))?
            {
                match &env.payload {
                    Payload::Hello { heard: h }
                        if env.sender < n && env.position.iter().all(|v| v.is_finite()) =>
                    {
                        heard.insert(env.sender, (env.position, h.len() as u32 == n));
                    }
                    _ if env.step == 0 && env.phase != Phase::Hello => {
                        self.inbox.push(env);
                    }
                    _ => {}
                }
            }
        }
    }

    fn run(&mut self) -> Result<Exit> {
        let first = match self
            .vehicle
            .state((0, 0), STARTUP, (STARTUP, &mut || Ok(())))?
        {
            Sensed::Msg(m) => m,
            Sensed::Stopped => return Ok(Exit::stopped("stopped before the first step")),
            Sensed::Behind(k) => bail!("the simulator started at step {k}, not 0"),
        };
        let positions = self.barrier(first.position)?;
        self.peers.heard(positions.keys().copied());
        (self.events)(&AgentEvent::Ready { id: self.id });
        let mut swarm = Swarm {
            live: positions.keys().copied().collect(),
            groups: vec![positions.keys().copied().collect()],
            targets: positions.clone(),
            present: positions.keys().copied().collect(),
            fallen: BTreeMap::new(),
            apart: BTreeSet::new(),
            merged_from: Vec::new(),
            positions,
        };
        let mut formation: Option<FormationState> = None;
        let mut force_reassign = true;
        let mut msg = first;
        // The stamp of the state the planning scan was taken at.
        let mut scan_at = (0, 0);
        let mut step = 0u64;
        let budget = Duration::from_millis(self.s.comms.peer_timeout_ms);
        loop {
            self.step_wait_us = 0;
            let Some(StepOutcome {
                swarm: next_swarm,
                formation: next_formation,
                reassign,
                target,
                group,
                heading_deg,
            }) = self.step(step, &msg, &swarm, formation.as_ref(), force_reassign)?
            else {
                if stop_requested() {
                    return Ok(Exit::stopped("stopped"));
                }
                return Ok(Exit::kept_out(format!(
                    "kept out: agent {} was stopped and continued (SIGCONT) in step {step}; \
                     the swarm drops a peer silent for {} ms",
                    self.id,
                    self.peers.timeout().as_millis()
                )));
            };
            if !next_swarm.live.contains(&self.id) {
                return Ok(Exit::kept_out(format!(
                    "kept out: the swarm dropped agent {} at step {step} (it was silent for {} ms)",
                    self.id,
                    self.peers.timeout().as_millis()
                )));
            }
            let peers: BTreeSet<u32> = next_swarm
                .live
                .iter()
                .copied()
                .filter(|i| *i != self.id)
                .collect();
            let fallen: BTreeSet<u32> = next_swarm.fallen.keys().copied().collect();
            let period = Period {
                step,
                first: &msg,
                scan_at,
                target,
                live: &peers,
                fallen: &fallen,
                group,
                heading_deg,
            };
            let every = Duration::from_millis(self.s.comms.round_timeout_ms);
            let (link, inbox) = (&mut self.link, &self.inbox);
            let mut resend = || resend_last_round(link, inbox);
            let (end, record) =
                self.setpoints
                    .fly(&mut self.vehicle, &period, (every, &mut resend))?;
            (self.events)(&AgentEvent::Safety(record));
            let mut next = None;
            match end {
                PeriodEnd::Flown => {}
                PeriodEnd::Next(m) => next = Some(m),
                PeriodEnd::Stopped => return Ok(Exit::stopped("stopped")),
                PeriodEnd::Behind(k) => {
                    return Ok(Exit::kept_out(format!(
                        "kept out: resumed at step {step} but the simulator is at step {k}; the swarm has dropped agent {}",
                        self.id
                    )));
                }
            }
            swarm = next_swarm;
            formation = next_formation;
            force_reassign = reassign;
            self.pace.record(Duration::from_micros(self.step_wait_us));
            step += 1;
            let every = Duration::from_millis(self.s.comms.round_timeout_ms);
            let (link, inbox) = (&mut self.link, &self.inbox);
            let mut resend = || resend_last_round(link, inbox);
            let sensed = match next {
                // Real time: the setpoint loop already holds it.
                Some(m) => Sensed::Msg(m),
                None => self
                    .vehicle
                    .state((step, 0), budget, (every, &mut resend))?,
            };
            (msg, scan_at) = match sensed {
                Sensed::Msg(m) => self.vehicle.with_scan(m),
                Sensed::Stopped => return Ok(Exit::stopped("stopped")),
                Sensed::Behind(k) => {
                    return Ok(Exit::kept_out(format!(
                        "kept out: resumed at step {step} but the simulator is at step {k}; the swarm has dropped agent {}",
                        self.id
                    )));
                }
            };
        }
    }

    /// Runs one exchange; the neighbours whose messages completed every
    /// round count as heard.
    fn exchange<M: consensus::Protocol>(
        &mut self,
        header: Header,
        membership: &Membership,
        machine: &mut M,
        cx: &mut StepCtx,
    ) -> Result<consensus::ExchangeReport> {
        // A silent neighbour whose process runs is slow, not gone: wait for
        // it up to the peer timeout in all (rows must not go missing because
        // a busy core delayed one member); a dead one costs round_timeout.
        // The peer timeout follows the swarm's pace (issue 16), and this
        // step's own planning so far: the others plan the same problem,
        // and a hold step's SQP took 1.5 s on every member while the
        // previous steps' pace said 1 s (lattice-switch lost a row).
        // On a lossy link the round timeout is also when a silent live
        // neighbour is sent the step's rounds again: it follows the
        // measured round latency (3 × the typical recent median, from
        // 20 ms up to `round_timeout_ms`), not the fixed value tuned for
        // shared memory (issue 15: a 2 % loss at 20 ms delay waited
        // 200 ms per lost message).
        let configured = Duration::from_millis(self.s.comms.round_timeout_ms);
        let round_timeout = if self.link.may_lose() {
            self.rtt.bounded(RESEND_FLOOR, configured)
        } else {
            configured
        };
        let own = cx.busy.mul_f64(self.s.comms.pace_factor);
        let patience = self.peers.timeout().max(own).saturating_sub(round_timeout);
        let (mission, peers) = (&self.mission, &self.peers);
        let probe = |silent: &BTreeSet<u32>| peers.worth_waiting_for(&**mission, silent);
        let gone =
            |silent: &BTreeSet<u32>| crate::peers::alive_agents(&**mission, silent).is_empty();
        let ctx = RoundCtx::new(
            header,
            membership,
            self.s.comms.r_com,
            round_timeout,
            &*self.clock,
        )
        .map_err(|e| anyhow!("{e}"))?
        .with_patience(patience, &probe)
        .with_early_check(EARLY_CHECK, &gone);
        let cpu0 = crate::bench::cpu_us();
        let report = run_exchange(&mut self.link, &ctx, machine, &mut self.inbox)
            .map_err(|e| anyhow!("{e}"))?;
        self.exchange_cpu_us += crate::bench::cpu_us().saturating_sub(cpu0);
        let heard: Vec<u32> = ctx
            .neighbours
            .difference(&report.missing)
            .copied()
            .collect();
        drop(ctx);
        cx.rounds.wall_us.extend(&report.round_us);
        cx.rounds.latency_us.extend(&report.latency_us);
        cx.rounds.resent += report.resent;
        if let Some(median) = consensus::pace::upper_median(report.latency_us.iter().copied()) {
            self.rtt.record(Duration::from_micros(median));
        }
        self.count(&report);
        self.peers.heard(heard);
        self.peers.missed(report.missing.iter().copied());
        self.peers.heard_late(report.late.iter().copied());
        self.step_wait_us = self.step_wait_us.max(report.slowest_us);
        Ok(report)
    }

    /// One planning step; returns the swarm and formation for the next,
    /// or `None` when this agent was stopped and continued (SIGSTOP /
    /// SIGCONT) during it: the others have dropped it by now (or will,
    /// as a silent peer), and what it decided alone with stale rounds must
    /// not be commanded or reported (documented "kept out").
    fn step(
        &mut self,
        step: u64,
        msg: &SenseMsg,
        swarm: &Swarm,
        prev: Option<&FormationState>,
        force_reassign: bool,
    ) -> Result<Option<StepOutcome>> {
        // Continued at the sense wait: leave before any round with the
        // stale view (the check after the membership exchange below is for
        // a stop in the middle of the step).
        if bus::signals::continued() && !stop_requested() {
            return Ok(None);
        }
        let wall = Instant::now();
        let stalled0 = self.clock.stalled();
        let cpu0 = crate::bench::cpu_us();
        self.exchange_cpu_us = 0;
        let group = swarm.group_of(self.id);
        let goal = self.group_goal(swarm, &group);
        // The rows of this step are framed towards where the group aimed
        // last step (the goal, or the guide's aim point in escape).
        self.p.goal = self.memory.aim.unwrap_or(goal);
        // Before any round has measured the pace, the first step waits for
        // live peers as long as the start does (every process builds its
        // first scan and region at once).
        let peer_timeout = if step == 0 {
            STARTUP
        } else {
            self.pace
                .scale(Duration::from_millis(self.s.comms.peer_timeout_ms))
        };
        self.peers.begin_step(step, peer_timeout);
        let mut cx = StepCtx {
            step,
            me: self.id,
            pos: msg.position,
            gid: *group.first().unwrap_or(&self.id),
            round_gid: round_group(&group, swarm.checking_merge()),
            group,
            busy: Duration::ZERO,
            rounds: Rounds::default(),
            events: Vec::new(),
            stage_ms: [0.0; 3],
            before: swarm.positions.clone(),
            since_before: self
                .prev_t
                .map(|t| self.since(t, msg))
                .filter(|dt| *dt > 0.0),
            obstacles: Vec::new(),
        };
        let bins = self.direction_costs(&mut cx, msg, swarm);
        let members = self.cost_consensus(&mut cx, swarm, bins)?;
        let ids: Vec<u32> = members.iter().map(|m| m.id).collect();
        let present = Membership::new(members.iter().map(|m| (m.id, m.position.into())));
        let t = Instant::now();
        let aim = self.memory.escape.plan(step, &members, &goal, &self.p);
        self.aim_events(&mut cx, &aim);
        self.p.goal = aim.point;
        self.memory.aim = (aim.mode != Mode::Direct).then_some(aim.point);
        // A group led along a guide path follows it as one: Alg. 3.2
        // splits only in direct mode (halves that split in a dead end
        // merged again with fresh memories and stalled anew, forever).
        let dir = step::direction_step(
            &members,
            !swarm.split() && !swarm.checking_merge() && aim.mode == Mode::Direct,
            self.memory.heading,
            aim.mode == Mode::Escape,
            &self.p,
        );
        cx.busy += t.elapsed();
        let (change, others) = self.merge_test(&mut cx, swarm, &members, &dir, prev, &goal)?;
        let mut keep_out: Vec<[f64; 3]> = others.values().copied().collect();
        let near = 2.0 * self.p.direction.r_det;
        for (p, t) in swarm.fallen.values() {
            if (v3(*p) - v3(cx.pos)).norm() <= near {
                keep_out.extend([*p, *t]);
            }
        }
        let view = (msg, swarm, &members[..], &keep_out[..], &dir, &present);
        let (mut merged, seed) = self.region(&mut cx, view, None)?;
        let t = Instant::now();
        let mut fd = step::formation_step(&members, &dir, &merged, prev, force_reassign, &self.p);
        let mut formation_time = t.elapsed();
        // No formation fits the region grown from the ball: once more from
        // the needle (every member sees the same infeasible step).
        if let Some(retry) = fd
            .infeasible
            .then(|| step::retry_seed(&dir, &seed, &self.p))
            .flatten()
        {
            (merged, _) = self.region(&mut cx, view, Some(retry))?;
            let t = Instant::now();
            fd = step::formation_step(&members, &dir, &merged, prev, force_reassign, &self.p);
            formation_time += t.elapsed();
        }
        cx.busy += formation_time;
        cx.stage_ms[2] = formation_time.as_secs_f64() * 1e3;
        self.memory
            .escape
            .visited(step, &merged, &dir.center, fd.infeasible, &self.p);
        let mut verdict = self.decision(&mut cx, &fd, prev, &present, (aim.digest(), change))?;
        // A member whose process is dead commands nothing: its missing
        // digest cannot lead to divergent commands (a kill mid-step must
        // not hold the survivors).
        verdict.missing = crate::peers::alive_agents(&*self.mission, &verdict.missing);
        let lost = self.membership_change(&mut cx, swarm, &present, &others)?;
        if bus::signals::continued() && !stop_requested() {
            return Ok(None);
        }
        let apart = crate::peers::alive_agents(&*self.mission, &lost);
        if !apart.is_empty() {
            cx.events.push(report::events::StepEvent::Apart {
                agents: apart.clone(),
            });
        }
        let mut command = self.command(&mut cx, &fd);
        if verdict.hold() {
            // Not every member is known to fly this decision: nobody who
            // knows it does (issue 16). Hold where the step began, the
            // separation filter on, and assign afresh next step.
            cx.events.push(report::events::StepEvent::DecisionHold {
                disagreeing: verdict.disagreeing.clone(),
                missing: verdict.missing.clone(),
            });
            command = None;
        }
        let target = command.unwrap_or(cx.pos);
        // A split or merge changes the groups from the next step on: only
        // one the members share is applied. A member whose rows differed
        // from the others' (it missed some while starved) decided a split
        // of its own; applied, it flew alone while the others waited for
        // it (docs/faults.md).
        let change = if verdict.diverged() {
            GroupChange::Keep
        } else {
            change
        };
        let split = dir.split.as_ref().filter(|_| !verdict.diverged());
        let (mut next, reassign) =
            next_swarm(&mut cx, swarm, &members, &fd, split, change, &others, &lost);
        // After digests that differ, every member that saw them assigns
        // afresh and forgets the group's memory. A member that only missed
        // a digest computed what the others did: it holds this step and
        // keeps both, or it would differ from them next step (a slow member
        // whose digest came late made three members reset, the next step
        // split the group into two camps of three, and it fell apart:
        // forest, 2 % loss, one agent at 1 % of a core).
        let reassign = reassign || verdict.diverged();
        next.apart.extend(apart);
        self.memory.heading = dir.heading.or(self.memory.heading);
        if (change != GroupChange::Keep && dir.split.is_none()) || verdict.diverged() {
            // The two groups' memories differ (a merge, or one undone), or some member's
            // memory or decision differed from the others' (it missed a
            // row, say): start afresh, the same on every member that saw
            // the same digests.
            self.memory = GroupMemory::new(self.s, &self.p)?;
        }

        let (gid, heading_deg) = (cx.gid, dir.heading.map(f64::to_degrees));
        let link_dropped = self.link_dropped_since_last();
        (self.events)(&AgentEvent::Step(Box::new(AgentStep {
            id: cx.me,
            step,
            t: msg.t,
            group: cx.gid,
            members: ids,
            split: swarm.split(),
            heading_deg,
            waypoint: dir.waypoint.into(),
            size: fd.size,
            rotation: fd.rotation,
            shape: match fd.kind {
                ShapeKind::Polygon => "polygon".into(),
                ShapeKind::Lattice => "lattice".into(),
            },
            hyperplanes: merged.len(),
            planning_ms: cx.busy.as_secs_f64() * 1e3,
            planning_cpu_ms: crate::bench::cpu_us()
                .saturating_sub(cpu0)
                .saturating_sub(self.exchange_cpu_us) as f64
                / 1e3,
            stage_ms: cx.stage_ms,
            step_wall_ms: wall.elapsed().as_secs_f64() * 1e3,
            stalled_ms: self.clock.stalled().saturating_sub(stalled0).as_secs_f64() * 1e3,
            round_us: cx.rounds.wall_us,
            round_latency_us: cx.rounds.latency_us,
            disagreements: u32::from(verdict.own_differs),
            events: cx.events,
            target,
            region: region::to_rows(&merged),
            resent_rounds: cx.rounds.resent,
            link_dropped,
        })));
        let next_formation = if reassign { None } else { Some(fd.state) };
        self.prev_t = Some(msg.t);
        Ok(Some(StepOutcome {
            swarm: next,
            formation: next_formation,
            reassign,
            target: command,
            group: gid,
            heading_deg,
        }))
    }

    /// The escape's events of this step: it began, it guides (in escape or
    /// guided ahead of a stall), it ended.
    fn aim_events(&self, cx: &mut StepCtx, aim: &formation::guide::Aim) {
        use report::events::StepEvent;
        if let Some(since) = aim.entered_since {
            cx.events.push(StepEvent::EscapeBegan { since });
        }
        if aim.mode != Mode::Direct {
            cx.events.push(StepEvent::Guide {
                aim: aim.point.into(),
                path_m: aim.path.as_ref().map(|p| p.length),
            });
        }
        if aim.left {
            cx.events.push(StepEvent::EscapeEnded);
        }
    }

    /// Steps 1-2: the own scan minus the bodies of the members present in
    /// the last step, then the own row of direction costs (eq. 3-4) in
    /// compact form (non-zero obstacle bins).
    fn direction_costs(&self, cx: &mut StepCtx, msg: &SenseMsg, swarm: &Swarm) -> Vec<(u16, f64)> {
        let t = Instant::now();
        let (me, pos) = (cx.me, cx.pos);
        let mut bodies: Vec<(Vector3<f64>, Vector3<f64>)> = Vec::new();
        let mut unknown: Vec<(Vector3<f64>, Vector3<f64>)> = Vec::new();
        let mates_ids: Vec<u32> = cx
            .group
            .iter()
            .copied()
            .filter(|i| *i != me && swarm.present.contains(i))
            .collect();
        for i in &mates_ids {
            if let Some(&p) = swarm.positions.get(i) {
                match swarm.targets.get(i) {
                    Some(t) => bodies.push((v3(p), v3(*t))),
                    None => unknown.push((v3(p), v3(p))),
                }
            }
        }
        bodies.push((v3(pos), v3(pos)));
        let clearance = self.s.vehicle.radius + 0.25;
        let mut points = obstacle_points(&msg.scan, &bodies, clearance);
        if !unknown.is_empty() {
            let reach = clearance + self.p.direction.step_length;
            let u: Vec<[f32; 3]> = points
                .iter()
                .map(|p| [p.x as f32, p.y as f32, p.z as f32])
                .collect();
            points = obstacle_points(&u, &unknown, reach);
        }
        restore_fallen(&mut points, &msg.scan, swarm, self.s.vehicle.radius + 0.9);
        let mut mates: Vec<Vector3<f64>> = mates_ids
            .iter()
            .filter_map(|i| swarm.positions.get(i).map(|p| v3(*p)))
            .collect();
        mates.push(v3(pos));
        let rows = step::direction_rows(&points, &v3(pos), &mates, &self.p);
        cx.busy += t.elapsed();
        cx.stage_ms[0] = t.elapsed().as_secs_f64() * 1e3;
        crate::rows::encode(&rows)
    }

    /// Step 3: cost consensus (Alg. 3.1) within the group. The members are
    /// those whose rows arrived (same set on every agent that got the same
    /// rows), with the positions in their rows.
    fn cost_consensus(
        &mut self,
        cx: &mut StepCtx,
        swarm: &Swarm,
        bins: Vec<(u16, f64)>,
    ) -> Result<Vec<Member>> {
        let mut known: BTreeMap<u32, [f64; 3]> = cx
            .group
            .iter()
            .filter_map(|i| swarm.positions.get(i).map(|p| (*i, *p)))
            .collect();
        // The graph of the round (neighbours, diameter) must be the same on
        // every member: it comes from the positions agreed at the previous
        // step only (the own fresh position would differ from what the
        // others hold and split the graph near r_com).
        known.entry(cx.me).or_insert(cx.pos);
        let membership = Membership::new(known);
        let own = CostRow {
            robot: cx.me,
            position: cx.pos,
            bins,
        };
        let mut mm = MaxMerge::new(
            own,
            crate::rows::bins(self.p.headings.len()),
            cx.group.iter().copied(),
            Dissemination::Delta,
        )
        .map_err(|e| anyhow!("{e}"))?;
        let header = cx.header(self.mission_hash, Phase::Costs, cx.round_gid);
        self.exchange(header, &membership, &mut mm, cx)?;
        let t = Instant::now();
        let m = self.p.headings.len();
        let members = mm
            .rows()
            .values()
            .map(|r| {
                let rows = crate::rows::decode(&r.bins, m);
                let position = v3(r.position);
                let velocity = match (cx.before.get(&r.robot), cx.since_before) {
                    (Some(b), Some(dt)) => (position - v3(*b)) / dt,
                    _ => Vector3::zeros(),
                };
                Member {
                    id: r.robot,
                    position,
                    obstacle: rows.own,
                    passage: rows.passage,
                    velocity,
                }
            })
            .collect();
        cx.busy += t.elapsed();
        Ok(members)
    }

    /// Merge test (Alg. 3.3): both groups' summaries over the whole swarm.
    /// Returns the change of groups and the other group's members with
    /// positions.
    ///
    /// A merged group in the step after its merge ([`Swarm::merged_from`])
    /// floods its summary too, marked `checking`, and keeps the merge only
    /// when every member was present (its rounds carry a tag of the whole
    /// group, [`round_group`], so a half that did not merge is absent from
    /// them): otherwise the two groups of before come back. The half that
    /// did not merge, split, does not merge with a group in its check
    /// this step, nor (as always) when it heard no other summary: either
    /// way its answer is the same on every member, whatever summaries
    /// each heard. The next step both are split and test afresh.
    fn merge_test(
        &mut self,
        cx: &mut StepCtx,
        swarm: &Swarm,
        members: &[Member],
        dir: &DirectionDecision,
        prev: Option<&FormationState>,
        goal: &Vector3<f64>,
    ) -> Result<(GroupChange, BTreeMap<u32, [f64; 3]>)> {
        let mut others: BTreeMap<u32, [f64; 3]> = BTreeMap::new();
        let checking = swarm.checking_merge();
        if !swarm.split() && !checking {
            return Ok((GroupChange::Keep, others));
        }
        // The summary names the group after its smallest *present* member
        // (the flood checks that), which is the group id unless that member
        // is missing this step.
        let own_id = members.first().map(|m| m.id).unwrap_or(cx.me);
        // (A summary marked `checking` is never merge-tested, so its
        // line of sight is not read.)
        let sees_other = self.sees_other_group(swarm, &cx.group, members, prev);
        let own = GroupSummary {
            group: own_id,
            members: members.iter().map(|m| m.id).collect(),
            center: dir.center.into(),
            heading: dir.heading,
            positions: members.iter().map(|m| m.position.into()).collect(),
            sees_other,
            lattice: prev.map_or(self.p.preferred, |f| f.kind) == ShapeKind::Lattice,
            checking,
            passing: dir.passing,
        };
        let all: BTreeMap<u32, [f64; 3]> = swarm
            .positions
            .iter()
            .filter(|(i, _)| swarm.live.contains(i))
            .map(|(i, p)| (*i, *p))
            .collect();
        let mut flood = SummaryFlood::new(own, all.keys().copied().collect());
        let header = cx.header(self.mission_hash, Phase::Groups, SWARM);
        self.exchange(header, &Membership::new(all), &mut flood, cx)?;
        let t = Instant::now();
        let known = flood.known();
        let own_members: BTreeSet<u32> = members.iter().map(|m| m.id).collect();
        // In a check only a group with no member present here is another
        // group (a member of the own group that missed a row names the
        // own group after another member).
        let other_group = |g: &&GroupSummary| {
            g.group != own_id && (!checking || g.members.iter().all(|m| !own_members.contains(m)))
        };
        for g in known.values().filter(other_group) {
            for (id, p) in g.members.iter().zip(&g.positions) {
                others.insert(*id, *p);
            }
        }
        let mut change = GroupChange::Keep;
        if checking {
            change = GroupChange::check(members.len() == cx.group.len());
        } else if known.len() == 2 && !known.values().any(|g| g.checking) {
            let g: Vec<&GroupSummary> = known.values().collect();
            if self.merge_answer([g[0], g[1]], goal) {
                change = GroupChange::Merge;
            }
        }
        cx.busy += t.elapsed();
        Ok((change, others))
    }

    /// Alg. 3.3's answer for two group summaries: merge (eq. 3-9, 3-10, or
    /// both at the goal). It reads nothing but the summaries and the
    /// mission's parameters, so both groups reach the same answer.
    fn merge_answer(&self, g: [&GroupSummary; 2], goal: &Vector3<f64>) -> bool {
        let outline = |s: &GroupSummary| GroupOutline {
            kind: if s.lattice {
                ShapeKind::Lattice
            } else {
                ShapeKind::Polygon
            },
            members: s.members.len(),
            size: self.p.s_pref,
        };
        let state = |s: &GroupSummary| GroupState {
            center: Vector2::new(s.center[0], s.center[1]),
            heading: s.heading,
            sees_other: s.sees_other,
            passing: s.passing,
        };
        let total: f64 = g.iter().map(|s| s.members.len() as f64).sum();
        let overall = g.iter().fold(Vector2::zeros(), |c, s| {
            c + Vector2::new(s.center[0], s.center[1]) * (s.members.len() as f64 / total)
        });
        let d = split_merge::merge_range(
            self.p.s_pref,
            self.p.direction.r_det,
            &outline(g[0]),
            &outline(g[1]),
        );
        let groups = [state(g[0]), state(g[1])];
        // The group's goal, not the aim point of an escape: the other
        // group decides with the same goal.
        split_merge::merge_decision(&groups, &overall, &goal.xy(), d)
            || split_merge::merge_at_goal(&groups, &goal.xy(), self.s.mission.goal_tolerance, d)
    }

    /// The outline the line-of-sight test gives the other group of
    /// `members` UAVs: the shape this group flew last step (the preferred
    /// one at first) at s_pref.
    fn merge_outline(&self, prev: Option<&FormationState>, members: usize) -> GroupOutline {
        GroupOutline {
            kind: prev.map(|f| f.kind).unwrap_or(self.p.preferred),
            members,
            size: self.p.s_pref,
        }
    }

    /// Whether the own group sees the other one through free space
    /// ([`split_merge::sees_group`]): from the obstacle rows agreed in this
    /// step's Alg. 3.1 and the other group's positions agreed at the last
    /// step, so every member computes the same answer.
    fn sees_other_group(
        &self,
        swarm: &Swarm,
        group: &BTreeSet<u32>,
        members: &[Member],
        prev: Option<&FormationState>,
    ) -> bool {
        let other: Vec<Vector2<f64>> = swarm
            .positions
            .iter()
            .filter(|(i, _)| swarm.live.contains(i) && !group.contains(i))
            .map(|(_, p)| Vector2::new(p[0], p[1]))
            .collect();
        if other.is_empty() {
            return false;
        }
        let center = other.iter().sum::<Vector2<f64>>() / other.len() as f64;
        let reach = self.merge_outline(prev, other.len()).circumradius() + self.s.vehicle.radius;
        let rows: Vec<(Vector2<f64>, &[f64])> = members
            .iter()
            .map(|m| (m.position.xy(), m.obstacle.as_slice()))
            .collect();
        split_merge::sees_group(&rows, &self.p.headings, &center, reach, &self.p.direction)
    }

    /// Step 5: own region (Alg. 3.4 line 2) and the hyperplane union over
    /// the members present.
    #[allow(clippy::too_many_arguments)]
    fn region(
        &mut self,
        cx: &mut StepCtx,
        (msg, swarm, members, keep_out, dir, present): RegionView<'_>,
        retry: Option<step::IrisSeed>,
    ) -> Result<(Polytope<3>, step::IrisSeed)> {
        let t = Instant::now();
        let pos = cx.pos;
        let clearance = self.s.vehicle.radius + 0.25;
        let now: Vec<(Vector3<f64>, Vector3<f64>)> =
            members.iter().map(|m| (m.position, m.position)).collect();
        let mut iris_points = obstacle_points(&msg.scan, &now, clearance);
        restore_fallen(
            &mut iris_points,
            &msg.scan,
            swarm,
            self.s.vehicle.radius + 0.9,
        );
        // Only the path check at the command reads them, and it runs only
        // with the separation filter off.
        if !self.s.safety.enabled {
            cx.obstacles.clone_from(&iris_points);
        }
        let keep_out: Vec<Vector3<f64>> = keep_out.iter().map(|&p| v3(p)).collect();
        let keep_out_radius = (self.p.s_lower - self.p.shrink).max(self.s.vehicle.radius);
        let group_now: Vec<Vector3<f64>> = members.iter().map(|m| m.position).collect();
        let before: Vec<Vector3<f64>> = members
            .iter()
            .filter_map(|m| cx.before.get(&m.id).map(|p| v3(*p)))
            .collect();
        let prev_center = (before.len() == members.len() && !before.is_empty())
            .then(|| before.iter().sum::<Vector3<f64>>() / before.len() as f64);
        // A UAV flying alone whose last flight was blocked (path-hold)
        // seeds its region at its own position: the convex region then
        // holds both it and its target, so the straight flight between
        // them is clear. Seeded at the waypoint it held behind a trunk at
        // every step. (Alone only: a group's seed must be the same on
        // every member, and path-holds are each member's own.)
        let seed = if let Some(retry) = retry {
            retry
        } else if members.len() == 1 && self.path_held {
            step::IrisSeed::at(v3(cx.pos))
        } else {
            step::iris_seed(dir, prev_center.as_ref(), &self.p)
        };
        // A keep-out cube around the seed would make IRIS fail (and the
        // fallback box below knows no obstacle): such a body is left to
        // its lidar points.
        let keep_out: Vec<Vector3<f64>> = keep_out
            .into_iter()
            .filter(|k| (k - seed.point).amax() > keep_out_radius + 1e-6)
            .collect();
        let own_rows = match step::own_region_within(
            &iris_points,
            &keep_out,
            keep_out_radius,
            &step::group_bounds(&group_now, &self.p),
            &seed,
            &self.p,
        ) {
            // More rows than a region may send (the union refuses its own
            // contribution beyond the cap, and the agent left the mission:
            // a lone survivor in a random city, `launcher campaign
            // --template urban --kills 2`, seeds 2, 12, 14, 18): the step
            // plans on the last region instead, as when IRIS fails; never
            // on a truncated one, which would be larger than the free space.
            Ok(poly) if poly.len() > MAX_ROWS_PER_AGENT => {
                cx.events.push(report::events::StepEvent::RegionFailed {
                    error: format!(
                        "{} rows, more than the {MAX_ROWS_PER_AGENT} a region may send",
                        poly.len()
                    ),
                });
                region_fallback(&self.last_region, &v3(pos))
            }
            Ok(poly) => {
                let rows = region::to_rows(&poly);
                self.last_region.clone_from(&rows);
                rows
            }
            Err(e) => {
                cx.events.push(report::events::StepEvent::RegionFailed {
                    error: e.to_string(),
                });
                region_fallback(&self.last_region, &v3(pos))
            }
        };
        cx.busy += t.elapsed();
        cx.stage_ms[1] = t.elapsed().as_secs_f64() * 1e3;
        let mut hu = HyperplaneUnion::new(
            &own_rows,
            Dissemination::Delta,
            consensus::union::DEFAULT_TOL,
            consensus::RowCap {
                max_rows: MAX_ROWS_PER_AGENT * present.len().max(1),
                reference: seed.point.into(),
            },
        )
        .map_err(|e| anyhow!("{e}"))?;
        let phase = if retry.is_some() {
            Phase::RegionRetry
        } else {
            Phase::Region
        };
        let header = cx.header(self.mission_hash, phase, cx.round_gid);
        self.exchange(header, present, &mut hu, cx)?;
        if hu.dropped() > 0 {
            cx.events
                .push(report::events::StepEvent::UnionRowsDropped { rows: hu.dropped() });
        }
        let t = Instant::now();
        let merged = region::remove_redundant(&region::from_rows(&hu.region_rows()), 1e-9);
        cx.busy += t.elapsed();
        Ok((merged, seed))
    }

    /// Decision digest of steps 6-7 (with the group memory's digest),
    /// flooded over the members present, and what the tally says.
    fn decision(
        &mut self,
        cx: &mut StepCtx,
        fd: &FormationDecision,
        prev: Option<&FormationState>,
        present: &Membership,
        (memory_digest, change): (u64, GroupChange),
    ) -> Result<Verdict> {
        if fd.infeasible {
            cx.events.push(report::events::StepEvent::Hold);
        }
        if fd.reassigned {
            cx.events.push(report::events::StepEvent::Reassign);
        }
        if prev.is_some_and(|f| f.kind != fd.kind) {
            cx.events.push(report::events::StepEvent::Switch);
        }
        let mut h = Fnv1a::new().u64(match fd.kind {
            ShapeKind::Polygon => 0,
            ShapeKind::Lattice => 1,
        });
        h = h.f64(fd.size).f64(fd.rotation).f64s(fd.center.as_slice());
        // The group's memory (escape mode, aim, guide path) is checked
        // with the decision it led to.
        h = h.u64(memory_digest);
        // And the merge test's answer: it changes the swarm's groups from
        // the next step on, and a member that saw a different set of group
        // summaries (it missed a flood under load) must not merge alone
        // (forest, 2 % loss, a loaded host: one member merged, its group
        // did not, and each side later dropped the other).
        h = h.u64(change.code());
        if self.injected.diverge_at_merge && change == GroupChange::Merge {
            self.injected.diverge_at_merge = false;
            tracing::warn!(
                "agent {}: injected fault: a decision digest other than the computed one at step {}",
                cx.me,
                cx.step
            );
            h = h.u64(0xd1e5);
        }
        for (id, t) in &fd.targets {
            h = h.u64(u64::from(*id)).f64s(t.as_slice());
        }
        let digest = h.finish();
        let mut df = DigestFlood::new(cx.me, digest, present.ids(), Dissemination::Delta)
            .map_err(|e| anyhow!("{e}"))?;
        let header = cx.header(self.mission_hash, Phase::Decision, cx.round_gid);
        self.exchange(header, present, &mut df, cx)?;
        Ok(match df.tally() {
            Some(t) => Verdict {
                own_differs: t.resolved != digest,
                disagreeing: t.disagreeing,
                missing: t.missing,
            },
            // The own digest is always known: unreachable, and safe.
            None => Verdict {
                own_differs: true,
                disagreeing: BTreeSet::new(),
                missing: present.ids().collect(),
            },
        })
    }

    /// Membership change: the live agents this agent expected but did not
    /// hear this step (own group: no row; other group: no summary) are
    /// checked ([`PeerWatch::suspects`]); the suspects of every member
    /// present are flooded with union ([`LossFlood`]), and the union is
    /// dropped from the next step on, the same on every survivor.
    fn membership_change(
        &mut self,
        cx: &mut StepCtx,
        swarm: &Swarm,
        present: &Membership,
        others: &BTreeMap<u32, [f64; 3]>,
    ) -> Result<BTreeSet<u32>> {
        let mut absent: BTreeSet<u32> = cx
            .group
            .iter()
            .copied()
            .filter(|i| !present.contains(*i))
            .collect();
        if swarm.split() {
            absent.extend(
                swarm
                    .live
                    .iter()
                    .copied()
                    .filter(|i| !cx.group.contains(i) && !others.contains_key(i)),
            );
        }
        if !absent.is_empty() {
            cx.events.push(report::events::StepEvent::Missing {
                agents: absent.clone(),
            });
        }
        let suspects = self.peers.suspects(&*self.mission, &absent);
        let mut lf = LossFlood::new(suspects, swarm.live.iter().copied(), Dissemination::Delta);
        let header = cx.header(self.mission_hash, Phase::Membership, cx.round_gid);
        self.exchange(header, present, &mut lf, cx)?;
        let lost = lf.lost().clone();
        if !lost.is_empty() {
            // When the drop was agreed, for the kill → membership figure.
            let unix = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs_f64() * 1e3)
                .unwrap_or(0.0);
            cx.events.push(report::events::StepEvent::Lost {
                agents: lost.clone(),
                unix_ms: unix,
            });
        }
        Ok(lost)
    }

    /// Step 8: the own target for the setpoint loop (`None`: hold).
    fn command(&mut self, cx: &mut StepCtx, fd: &FormationDecision) -> Option<[f64; 3]> {
        let mut target = fd
            .targets
            .iter()
            .find(|(i, _)| *i == cx.me)
            .map(|(_, t)| *t);
        // The straight flight to the target must not cut past an obstacle
        // (the region holds the target, not necessarily the path). With
        // the separation filter on, the filter keeps the clearance along
        // the way (it slides the UAV around the obstacle); holding instead
        // left a member behind a trunk for good once the formation had
        // moved on (forest, β = 0.5: deadlock 2 m before the goal).
        let clearance = self.s.vehicle.radius + 0.05;
        if !self.s.safety.enabled
            && let Some(t) = target
            && !step::path_clear(&cx.obstacles, &v3(cx.pos), &t, clearance)
        {
            cx.events.push(report::events::StepEvent::PathHold);
            target = None;
        }
        self.path_held = target.is_none() && !fd.targets.is_empty();
        target.map(Into::into)
    }
}

/// While waiting for the simulator: the last round's envelopes again, on a
/// link that may lose them ([`consensus::round::resend_previous`]).
fn resend_last_round(link: &mut impl Link, inbox: &Inbox) -> Result<()> {
    consensus::round::resend_previous(link, inbox)
        .map(|_| ())
        .map_err(|e| anyhow!("{e}"))
}

/// The rows an agent contributes to the union when its own IRIS failed
/// (audit of issue 13): its last good region, whose rows still exclude the
/// obstacles it saw then, or, without one, a box of 1 mm around its own
/// position. Either way no obstacle only this UAV sees is left out of the
/// group's region; with the box the group's region cannot hold a
/// formation and the group holds (a sensing box without obstacle planes
/// used to stand in, and let such an obstacle in).
fn region_fallback(last: &[[f64; 4]], position: &Vector3<f64>) -> Vec<[f64; 4]> {
    if !last.is_empty() {
        return last.to_vec();
    }
    let r = Vector3::repeat(1e-3);
    region::to_rows(&Polytope::from_box(&(position - r), &(position + r)))
}

/// Each agent's offset from the centre of the start formation
/// (`positions[i]` is agent `i`'s start).
fn start_slots(positions: &[[f64; 3]]) -> BTreeMap<u32, Vector3<f64>> {
    if positions.is_empty() {
        return BTreeMap::new();
    }
    let centre =
        positions.iter().fold(Vector3::zeros(), |a, p| a + v3(*p)) / positions.len() as f64;
    positions
        .iter()
        .enumerate()
        .map(|(i, p)| (i as u32, v3(*p) - centre))
        .collect()
}

/// Scan points on the bodies of dropped agents' UAVs are obstacles even
/// where a member's body filter (its segment from position to target)
/// would erase them: adds back every scan point within `reach` of the
/// segment from a fallen UAV's last agreed position to its last target
/// (it flew on towards the target, then braked).
fn restore_fallen(points: &mut Vec<Vector3<f64>>, scan: &[[f32; 3]], swarm: &Swarm, reach: f64) {
    if swarm.fallen.is_empty() {
        return;
    }
    let fallen: Vec<(Vector3<f64>, Vector3<f64>)> = swarm
        .fallen
        .values()
        .map(|(p, t)| (v3(*p), v3(*t)))
        .collect();
    let near = |q: &Vector3<f64>, (a, b): &(Vector3<f64>, Vector3<f64>)| {
        formation::segment::point_segment_distance(q, a, b) <= reach
    };
    for q in scan {
        let q = Vector3::new(f64::from(q[0]), f64::from(q[1]), f64::from(q[2]));
        // A duplicate of a point kept by the filter is harmless to eq.
        // (3-4) and to IRIS.
        if fallen.iter().any(|f| near(&q, f)) {
            points.push(q);
        }
    }
}

/// The next step's swarm: positions and targets of this step; split,
/// merge and membership change apply from the next step on. Returns it
/// with the reassign flag (split, merge or member lost).
#[allow(clippy::too_many_arguments)]
fn next_swarm(
    cx: &mut StepCtx,
    swarm: &Swarm,
    members: &[Member],
    fd: &FormationDecision,
    split: Option<&(Vec<u32>, Vec<u32>)>,
    change: GroupChange,
    others: &BTreeMap<u32, [f64; 3]>,
    lost: &BTreeSet<u32>,
) -> (Swarm, bool) {
    let mut next = swarm.clone();
    for m in members {
        next.positions.insert(m.id, m.position.into());
    }
    for (id, t) in &fd.targets {
        next.targets.insert(*id, (*t).into());
    }
    for (id, p) in others {
        // The other group's targets are not known here: assume each
        // body may have moved up to one step length towards anywhere.
        next.positions.insert(*id, *p);
        next.targets.remove(id);
    }
    // After a merge the other group's bodies are members' bodies too.
    next.present = members
        .iter()
        .map(|m| m.id)
        .chain(others.keys().copied())
        .collect();
    let mut reassign = next.change_groups(&cx.group, split, change, &mut cx.events);
    if !lost.is_empty() {
        for g in &mut next.groups {
            g.retain(|i| !lost.contains(i));
        }
        next.groups.retain(|g| !g.is_empty());
        for g in &mut next.merged_from {
            g.retain(|i| !lost.contains(i));
        }
        next.merged_from.retain(|g| !g.is_empty());
        if next.merged_from.len() < 2 {
            next.merged_from.clear();
        }
        next.live.retain(|i| !lost.contains(i));
        next.present.retain(|i| !lost.contains(i));
        for i in lost {
            if let Some(p) = next.positions.remove(i) {
                let t = next.targets.get(i).copied().unwrap_or(p);
                next.fallen.insert(*i, (p, t));
            }
            next.targets.remove(i);
        }
        // Only a group that lost a member has a new shape to fill; a loss
        // in the other group must not reassign this one mid-flight (two
        // members swapped sides at speed and touched, forest, kills
        // 3@step:7 and 5@step:15).
        reassign |= lost.iter().any(|i| cx.group.contains(i));
    }
    (next, reassign)
}

/// What a step's region exchange reads (`Agent::region`): the sense
/// message, the swarm, the group, the keep-out bodies, the direction
/// decision and the members present.
type RegionView<'a> = (
    &'a SenseMsg,
    &'a Swarm,
    &'a [Member],
    &'a [[f64; 3]],
    &'a DirectionDecision,
    &'a Membership,
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_region_falls_back_to_the_last_one_or_a_point() {
        let p = Vector3::new(3.0, 4.0, 1.5);
        // No last region: a 1 mm box around the UAV, which no formation fits.
        let rows = region_fallback(&[], &p);
        let poly = region::from_rows(&rows);
        assert!(poly.contains(&p, 1e-12));
        assert!(!poly.contains(&(p + Vector3::new(0.01, 0.0, 0.0)), 1e-12));
        // A last region (with an obstacle's plane x ≤ 3.5): it is kept.
        let last = vec![[1.0, 0.0, 0.0, 3.5], [-1.0, 0.0, 0.0, 0.0]];
        assert_eq!(region_fallback(&last, &p), last);
    }

    fn swarm_of(groups: &[&BTreeSet<u32>]) -> Swarm {
        let live: BTreeSet<u32> = groups.iter().copied().flatten().copied().collect();
        let at: BTreeMap<u32, [f64; 3]> = live.iter().map(|i| (*i, [0.0; 3])).collect();
        Swarm {
            live: live.clone(),
            groups: groups.iter().map(|g| (*g).clone()).collect(),
            positions: at.clone(),
            targets: at,
            present: live,
            fallen: BTreeMap::new(),
            apart: BTreeSet::new(),
            merged_from: Vec::new(),
        }
    }

    /// The hole this closes (issue 16): at a merge, the digests of group
    /// {3, 4, 5} differed, so it dropped the merge that {0, 1, 2}
    /// applied; each side then took the other for silent and dropped it
    /// alive. Now the merged side checks the merge the next step: the
    /// other half is absent from its round, so it undoes the merge, while
    /// the other half does not merge with a group in its check. After that
    /// step both sides hold the same groups.
    #[test]
    fn a_merge_one_half_dropped_is_undone_and_both_halves_agree_again() {
        use report::events::StepEvent;
        let a: BTreeSet<u32> = [0, 1, 2].into();
        let b: BTreeSet<u32> = [3, 4, 5].into();
        let all: BTreeSet<u32> = a.union(&b).copied().collect();
        let mut ev = Vec::new();
        // Step k: a merges; b's digests differed, so b keeps its groups.
        let (mut va, mut vb) = (swarm_of(&[&a, &b]), swarm_of(&[&a, &b]));
        assert!(va.change_groups(&a, None, GroupChange::Merge, &mut ev));
        assert!(!vb.change_groups(&b, None, GroupChange::Keep, &mut ev));
        assert_eq!(ev, [StepEvent::Merge]);
        assert_eq!(va.groups, std::slice::from_ref(&all));
        assert_eq!(va.merged_from, [a.clone(), b.clone()]);
        assert_eq!(vb.groups, [a.clone(), b.clone()]);
        assert!(!vb.checking_merge());
        // Step k+1: b is absent from a's round; b keeps its groups.
        let mut ev = Vec::new();
        assert!(va.change_groups(&all, None, GroupChange::check(false), &mut ev));
        assert!(!vb.change_groups(&b, None, GroupChange::Keep, &mut ev));
        assert_eq!(ev, [StepEvent::MergeUndone]);
        assert_eq!(va.groups, vb.groups);
        assert!(!va.checking_merge() && !vb.checking_merge());
    }

    /// The check takes the step after the merge, on every member alike:
    /// kept when everyone was present.
    #[test]
    fn a_merge_is_checked_for_one_step() {
        let a: BTreeSet<u32> = [0, 1].into();
        let b: BTreeSet<u32> = [2, 3].into();
        let all: BTreeSet<u32> = a.union(&b).copied().collect();
        let mut ev = Vec::new();
        let mut v = swarm_of(&[&a, &b]);
        v.change_groups(&a, None, GroupChange::Merge, &mut ev);
        assert!(v.checking_merge());
        assert!(!v.change_groups(&all, None, GroupChange::check(true), &mut ev));
        assert!(!v.checking_merge());
        assert_eq!(v.groups, std::slice::from_ref(&all));
        // One group: nothing to merge; no check: nothing to undo.
        assert!(!v.change_groups(&all, None, GroupChange::Merge, &mut ev));
        assert!(!v.change_groups(&all, None, GroupChange::Unmerge, &mut ev));
        assert_eq!(v.groups, [all]);
    }

    /// While a merge is checked the rounds carry a tag of the whole group,
    /// never the id a half that did not merge uses (its smallest member).
    #[test]
    fn the_rounds_of_a_merge_in_check_are_not_a_halfs() {
        let a: BTreeSet<u32> = [0, 1].into();
        let b: BTreeSet<u32> = [2].into();
        let all: BTreeSet<u32> = a.union(&b).copied().collect();
        assert_eq!(round_group(&all, false), 0);
        assert_eq!(round_group(&a, false), 0);
        let tag = round_group(&all, true);
        assert_eq!(tag, round_group(&all.clone(), true));
        for half in [&a, &b] {
            assert_ne!(tag, round_group(half, false));
            assert_ne!(tag, round_group(half, true));
        }
        assert!(all.iter().all(|i| *i != tag));
    }

    /// Issue 16: only a step whose digests all arrived and all agree is
    /// flown; a member that disagrees, or is not known to agree, holds.
    #[test]
    fn only_a_complete_unanimous_tally_is_flown() {
        let v = |own_differs, disagreeing: &[u32], missing: &[u32]| Verdict {
            own_differs,
            disagreeing: disagreeing.iter().copied().collect(),
            missing: missing.iter().copied().collect(),
        };
        assert!(!v(false, &[], &[]).hold());
        // Another member disagrees: this one agrees with the majority and
        // still holds (the other may fly something else).
        assert!(v(false, &[3], &[]).hold());
        // This one is the odd one out.
        assert!(v(true, &[1], &[]).hold());
        // A digest that never arrived: agreement unknown.
        assert!(v(false, &[], &[2]).hold());
        // Only digests that differ drop the step's merge and split.
        assert!(!v(false, &[], &[2]).diverged());
        assert!(v(false, &[3], &[]).diverged() && v(true, &[], &[]).diverged());
        assert!(!v(false, &[], &[]).diverged());
    }

    /// lattice-switch held at the tunnel's mouth for good with the
    /// separation filter on (2026-12-22): the six members at rest in a
    /// lattice, the front row 0.7 m inside, the waypoint 0.7 m in. The
    /// stalled seed 0.55 m further; every member's lidar from there, its
    /// region by IRIS within the group's bounds, merged (Alg. 3.4). Grown
    /// from a ball, the rear members' regions end at a stripe of the
    /// tunnel's floor they see through the mouth and the lattice does not
    /// fit at any size; grown from the needle along the heading, it does.
    #[test]
    fn the_lattice_fits_the_region_grown_from_a_needle_at_the_tunnel_mouth() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../configs/lattice-switch.toml"
        );
        let s = config::load(std::path::Path::new(path)).unwrap();
        let p = crate::params::planner(&s);
        let world = sim::World::from_spec(&s.world().unwrap());
        let lidar = sim::Lidar::new(crate::params::lidar(&s)).unwrap();
        let members = [
            [10.4197, 14.7309, 1.6048],
            [10.4238, 13.5065, 1.6005],
            [10.3560, 12.5163, 1.5921],
            [9.6674, 12.5087, 1.5038],
            [9.6301, 13.5023, 1.4942],
            [9.6485, 14.7181, 1.4970],
        ]
        .map(Vector3::from);
        let heading = Vector3::y();
        let waypoint = Vector3::new(10.0242, 14.6804, 1.6);
        let point = waypoint + heading * 0.55;
        let bounds = step::group_bounds(&members, &p);
        let r = s.vehicle.radius;
        let now: Vec<(Vector3<f64>, Vector3<f64>)> = members.iter().map(|m| (*m, *m)).collect();
        let merged = |seed: step::IrisSeed| {
            let mut rows = Vec::new();
            for (i, m) in members.iter().enumerate() {
                let others: Vec<Vector3<f64>> = (0..members.len())
                    .filter(|&j| j != i)
                    .map(|j| members[j])
                    .collect();
                let scan: Vec<[f32; 3]> = lidar
                    .scan_world(&world, m, &others, r)
                    .iter()
                    .map(|q| [q.x as f32, q.y as f32, q.z as f32])
                    .collect();
                let points = crate::scan::obstacle_points(&scan, &now, r + 0.25);
                let own = step::own_region_within(&points, &[], 0.5, &bounds, &seed, &p).unwrap();
                region::union_rows(&mut rows, &region::to_rows(&own), 1e-9);
            }
            region::remove_redundant(&region::from_rows(&rows), 1e-9)
        };
        // The planner's formation half (both shapes, switching on).
        let group: Vec<Member> = members
            .iter()
            .zip(0u32..)
            .map(|(q, id)| Member {
                id,
                position: *q,
                obstacle: Vec::new(),
                passage: None,
                velocity: Vector3::zeros(),
            })
            .collect();
        let dir = DirectionDecision {
            center: step::center_of(&group),
            alpha: std::f64::consts::FRAC_PI_2,
            heading: Some(std::f64::consts::FRAC_PI_2),
            waypoint,
            best: Vec::new(),
            ids: (0..6).collect(),
            split: None,
            passing: Default::default(),
        };
        let fits = |region: &Polytope<3>| {
            let fd = step::formation_step(&group, &dir, region, None, true, &p);
            !fd.infeasible && fd.kind == ShapeKind::Lattice
        };
        let ball = merged(step::IrisSeed::at(point));
        let needle = merged(step::IrisSeed {
            point,
            along: Some(heading),
        });
        assert!(!fits(&ball), "a ball's region holds no lattice");
        assert!(fits(&needle), "the needle's region holds the lattice");
    }
}
