//! The loop of DESIGN §3 for one UAV, in lockstep with worldsim.

use crate::params;
use crate::scan::obstacle_points;
use anyhow::{Result, anyhow, bail};
use bus::liveness::{NodeLiveness, Role as NodeRole, list_nodes};
use bus::port::{MissionNode, ServiceSettings};
use bus::signals::stop_requested;
use bus::swarm::SwarmLink;
use bus::world::{CommandMsg, CommandPublisher, SenseMsg, SenseSubscriber};
use config::Scenario;
use consensus::{
    CostRow, DigestFlood, Dissemination, Envelope, Fnv1a, GroupSummary, Header, HyperplaneUnion,
    Inbox, Link, MaxMerge, Membership, PROTOCOL_VERSION, Payload, Phase, RoundCtx, SummaryFlood,
    SystemClock, run_exchange,
};
use formation::nalgebra::{Vector2, Vector3};
use formation::region::{self, Polytope};
use formation::shape::ShapeKind;
use formation::split_merge::{self, GroupOutline, GroupState};
use formation::step::{self, FormationState, Member, PlannerParams};
use report::events::{AgentEvent, AgentStep};
use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::time::{Duration, Instant};

/// Group id used in the header of swarm-wide exchanges (Groups phase).
const SWARM: u32 = u32::MAX;
/// How long the first sense message and the start barrier may take.
const STARTUP: Duration = Duration::from_secs(60);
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
}

struct Agent<'a> {
    s: &'a Scenario,
    p: PlannerParams,
    id: u32,
    mission: String,
    mission_hash: u64,
    link: SwarmLink,
    sense: SenseSubscriber,
    cmd: CommandPublisher,
    inbox: Inbox,
    clock: SystemClock,
    rejected: BTreeMap<String, u64>,
}

/// Runs the mission for agent `id` until worldsim stops or SIGTERM.
pub fn fly(s: &Scenario, id: u32, mission: &str) -> Result<()> {
    let n = s.mission.uavs;
    let node = MissionNode::open(mission, NodeRole::Agent(id), ServiceSettings::for_agents(n))
        .map_err(|e| anyhow!("opening the mission node: {e}"))?;
    let link =
        SwarmLink::with_node(&node, id).map_err(|e| anyhow!("opening the swarm bus: {e}"))?;
    let sense = SenseSubscriber::open(&node, id).map_err(|e| anyhow!("opening sense/{id}: {e}"))?;
    let cmd = CommandPublisher::open(&node, id).map_err(|e| anyhow!("opening cmd/{id}: {e}"))?;
    let mut a = Agent {
        s,
        p: params::planner(s),
        id,
        mission: mission.to_string(),
        mission_hash: bus::mission::mission_hash(mission),
        link,
        sense,
        cmd,
        inbox: Inbox::new(64 * n.max(8)),
        clock: SystemClock::new(),
        rejected: BTreeMap::new(),
    };
    let reason = match a.run() {
        Ok(r) => r,
        Err(e) => {
            a.exit(&format!("error: {e:#}"));
            return Err(e);
        }
    };
    a.exit(&reason);
    Ok(())
}

impl Agent<'_> {
    fn exit(&mut self, reason: &str) {
        let mut rejected = self.rejected.clone();
        let r = self.link.rejected();
        for (k, v) in [
            ("decode", r.decode),
            ("version", r.version),
            ("mission", r.mission),
            ("oversized", r.oversized),
        ] {
            if v > 0 {
                *rejected.entry(k.to_string()).or_default() += v;
            }
        }
        emit(&AgentEvent::Exit {
            id: self.id,
            reason: reason.to_string(),
            rejected,
        });
    }

    fn count(&mut self, report: &consensus::ExchangeReport) {
        for (r, c) in &report.rejected {
            *self.rejected.entry(format!("{r:?}")).or_default() += c;
        }
    }

    fn worldsim_alive(&self) -> bool {
        list_nodes(&self.mission)
            .map(|nodes| {
                nodes
                    .iter()
                    .any(|n| n.role == Some(NodeRole::Worldsim) && n.state == NodeLiveness::Alive)
            })
            .unwrap_or(false)
    }

    /// The sense message of `step`, or why there is none.
    fn sense(&mut self, step: u64, budget: Duration) -> Result<Option<SenseMsg>> {
        let mut since = Instant::now();
        loop {
            if stop_requested() {
                return Ok(None);
            }
            match self
                .sense
                .recv(Duration::from_millis(100))
                .map_err(|e| anyhow!("sense: {e}"))?
            {
                Some(m) if m.step == step => return Ok(Some(m)),
                Some(_) => {}
                None if since.elapsed() >= budget => {
                    if !self.worldsim_alive() {
                        bail!(
                            "the simulator is gone (no sense message for step {step} and no live worldsim node)"
                        );
                    }
                    since = Instant::now();
                }
                None => {}
            }
        }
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

    fn run(&mut self) -> Result<String> {
        let first = match self.sense(0, STARTUP)? {
            Some(m) => m,
            None => return Ok("stopped before the first step".into()),
        };
        let positions = self.barrier(first.position)?;
        emit(&AgentEvent::Ready { id: self.id });
        let mut swarm = Swarm {
            live: positions.keys().copied().collect(),
            groups: vec![positions.keys().copied().collect()],
            targets: positions.clone(),
            positions,
        };
        let mut formation: Option<FormationState> = None;
        let mut force_reassign = true;
        let mut msg = first;
        let mut step = 0u64;
        loop {
            let (next_swarm, next_formation, reassign) =
                self.step(step, &msg, &swarm, formation.as_ref(), force_reassign)?;
            swarm = next_swarm;
            formation = next_formation;
            force_reassign = reassign;
            step += 1;
            let budget = Duration::from_millis(self.s.comms.peer_timeout_ms) * 3;
            msg = match self.sense(step, budget)? {
                Some(m) => m,
                None => return Ok("stopped".into()),
            };
        }
    }

    fn exchange<M: consensus::Protocol>(
        &mut self,
        header: Header,
        membership: &Membership,
        machine: &mut M,
        round_us: &mut Vec<u64>,
    ) -> Result<consensus::ExchangeReport> {
        let ctx = RoundCtx::new(
            header,
            membership,
            self.s.comms.r_com,
            Duration::from_millis(self.s.comms.round_timeout_ms),
            &self.clock,
        )
        .map_err(|e| anyhow!("{e}"))?;
        let report = run_exchange(&mut self.link, &ctx, machine, &mut self.inbox)
            .map_err(|e| anyhow!("{e}"))?;
        round_us.extend(&report.round_us);
        self.count(&report);
        Ok(report)
    }

    /// One planning step; returns the swarm and formation for the next.
    fn step(
        &mut self,
        step: u64,
        msg: &SenseMsg,
        swarm: &Swarm,
        prev: Option<&FormationState>,
        force_reassign: bool,
    ) -> Result<(Swarm, Option<FormationState>, bool)> {
        let wall = Instant::now();
        let mut busy = Duration::ZERO;
        let mut round_us = Vec::new();
        let mut events = Vec::new();
        let me = self.id;
        let pos = msg.position;
        let group = swarm.group_of(me);
        let gid = *group.first().unwrap_or(&me);

        // 1-2. Sense and direction costs (eq. 3-4).
        let t = Instant::now();
        let mut bodies: Vec<(Vector3<f64>, Vector3<f64>)> = Vec::new();
        let mut unknown: Vec<(Vector3<f64>, Vector3<f64>)> = Vec::new();
        for i in group.iter().filter(|&&i| i != me) {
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
        let mates: Vec<Vector3<f64>> = group
            .iter()
            .filter_map(|i| {
                if *i == me {
                    Some(v3(pos))
                } else {
                    swarm.positions.get(i).map(|p| v3(*p))
                }
            })
            .collect();
        let obstacle = step::direction_costs(&points, &v3(pos), &mates, &self.p);
        let bins: Vec<(u16, f64)> = obstacle
            .iter()
            .enumerate()
            .filter(|(_, c)| **c != 0.0)
            .map(|(j, &c)| (j as u16, c))
            .collect();
        busy += t.elapsed();
        let mut stage_ms = [t.elapsed().as_secs_f64() * 1e3, 0.0, 0.0];

        // 3. Cost consensus (Alg. 3.1) within the group.
        let mut known: BTreeMap<u32, [f64; 3]> = group
            .iter()
            .filter_map(|i| swarm.positions.get(i).map(|p| (*i, *p)))
            .collect();
        known.insert(me, pos);
        let membership = Membership::new(known.clone());
        let mission = self.mission_hash;
        let header = |phase, group| Header {
            mission,
            step,
            phase,
            me,
            group,
            position: pos,
        };
        let own = CostRow {
            robot: me,
            position: pos,
            bins,
        };
        let mut mm = MaxMerge::new(
            own,
            self.p.headings.len(),
            group.iter().copied(),
            Dissemination::Delta,
        )
        .map_err(|e| anyhow!("{e}"))?;
        self.exchange(
            header(Phase::Costs, gid),
            &membership,
            &mut mm,
            &mut round_us,
        )?;
        let t = Instant::now();
        let m = self.p.headings.len();
        let members: Vec<Member> = mm
            .rows()
            .values()
            .map(|r| {
                let mut row = vec![0.0; m];
                for &(j, c) in &r.bins {
                    if let Some(x) = row.get_mut(usize::from(j)) {
                        *x = c;
                    }
                }
                Member {
                    id: r.robot,
                    position: v3(r.position),
                    obstacle: row,
                }
            })
            .collect();
        let ids: Vec<u32> = members.iter().map(|m| m.id).collect();

        // 4. Direction and split (eq. 3-5 … 3-8, Alg. 3.2).
        let dir = step::direction_step(&members, !swarm.split(), &self.p);
        busy += t.elapsed();

        // Merge test (Alg. 3.3): both groups' summaries over the whole swarm.
        let mut merge = false;
        let mut other_positions: BTreeMap<u32, [f64; 3]> = BTreeMap::new();
        if swarm.split() {
            let own = GroupSummary {
                group: gid,
                members: ids.clone(),
                center: dir.center.into(),
                heading: dir.heading,
                positions: members.iter().map(|m| m.position.into()).collect(),
            };
            let all: BTreeMap<u32, [f64; 3]> = swarm
                .positions
                .iter()
                .filter(|(i, _)| swarm.live.contains(i))
                .map(|(i, p)| (*i, if *i == me { pos } else { *p }))
                .collect();
            let mut flood = SummaryFlood::new(own, all.keys().copied().collect());
            self.exchange(
                header(Phase::Groups, SWARM),
                &Membership::new(all),
                &mut flood,
                &mut round_us,
            )?;
            let t = Instant::now();
            let known = flood.known();
            for g in known.values().filter(|g| g.group != gid) {
                for (id, p) in g.members.iter().zip(&g.positions) {
                    other_positions.insert(*id, *p);
                }
            }
            if known.len() == 2 {
                let g: Vec<&GroupSummary> = known.values().collect();
                let outline = |s: &GroupSummary| GroupOutline {
                    kind: prev.map(|f| f.kind).unwrap_or(self.p.preferred),
                    members: s.members.len(),
                    size: self.p.s_pref,
                };
                let state = |s: &GroupSummary| GroupState {
                    center: Vector2::new(s.center[0], s.center[1]),
                    heading: s.heading,
                };
                let total: f64 = g.iter().map(|s| s.members.len() as f64).sum();
                let overall = g.iter().fold(Vector2::zeros(), |c, s| {
                    c + Vector2::new(s.center[0], s.center[1]) * (s.members.len() as f64 / total)
                });
                let d = split_merge::merge_distance(self.p.s_pref, &outline(g[0]), &outline(g[1]));
                merge = split_merge::merge_decision(
                    &[state(g[0]), state(g[1])],
                    &overall,
                    &self.p.goal.xy(),
                    d,
                );
            }
            busy += t.elapsed();
        }

        // 5. Own region (Alg. 3.4 line 2) and hyperplane union.
        let t = Instant::now();
        let now: Vec<(Vector3<f64>, Vector3<f64>)> =
            members.iter().map(|m| (m.position, m.position)).collect();
        let iris_points = obstacle_points(&msg.scan, &now, clearance);
        let keep_out: Vec<Vector3<f64>> = other_positions.values().map(|&p| v3(p)).collect();
        let keep_out_radius = (self.p.s_lower - self.p.shrink).max(self.s.vehicle.radius);
        let own_rows = match step::own_region(
            &iris_points,
            &keep_out,
            keep_out_radius,
            &v3(pos),
            &step::iris_seed(&dir, &self.p),
            &self.p,
        ) {
            Ok(poly) => region::to_rows(&poly),
            Err(e) => {
                events.push(format!("region: {e}"));
                let r = Vector3::repeat(self.p.direction.r_det);
                let b = Polytope::from_box(
                    &(v3(pos) - r).sup(&self.p.world_min),
                    &(v3(pos) + r).inf(&self.p.world_max),
                );
                region::to_rows(&b)
            }
        };
        busy += t.elapsed();
        stage_ms[1] = t.elapsed().as_secs_f64() * 1e3;
        let mut hu = HyperplaneUnion::new(
            &own_rows,
            Dissemination::Delta,
            1e-9,
            MAX_ROWS_PER_AGENT * group.len().max(1),
        )
        .map_err(|e| anyhow!("{e}"))?;
        self.exchange(
            header(Phase::Region, gid),
            &membership,
            &mut hu,
            &mut round_us,
        )?;
        let t = Instant::now();
        let merged = region::remove_redundant(&region::from_rows(hu.rows()), 1e-9);

        // 6-7. Optimization and assignment.
        let fd = step::formation_step(&members, &dir, &merged, prev, force_reassign, &self.p);
        busy += t.elapsed();
        stage_ms[2] = t.elapsed().as_secs_f64() * 1e3;
        if fd.infeasible {
            events.push("hold".into());
        }
        if fd.reassigned {
            events.push("reassign".into());
        }
        if prev.is_some_and(|f| f.kind != fd.kind) {
            events.push("switch".into());
        }

        // Decision digest.
        let mut h = Fnv1a::new().u64(match fd.kind {
            ShapeKind::Polygon => 0,
            ShapeKind::Lattice => 1,
        });
        h = h.f64(fd.size).f64(fd.rotation).f64s(fd.center.as_slice());
        for (id, t) in &fd.targets {
            h = h.u64(u64::from(*id)).f64s(t.as_slice());
        }
        let digest = h.finish();
        let mut df = DigestFlood::new(me, digest, group.iter().copied(), Dissemination::Delta)
            .map_err(|e| anyhow!("{e}"))?;
        self.exchange(
            header(Phase::Decision, gid),
            &membership,
            &mut df,
            &mut round_us,
        )?;
        let disagree = df.tally().is_some_and(|t| t.resolved != digest);

        // 8. Command.
        let target = fd.targets.iter().find(|(i, _)| *i == me).map(|(_, t)| *t);
        let cmd = CommandMsg {
            step,
            id: me,
            target: target.map(Into::into).unwrap_or(pos),
            hold: target.is_none(),
        };
        self.cmd.send(&cmd).map_err(|e| anyhow!("cmd/{me}: {e}"))?;

        // Next step's swarm: split / merge apply from the next step on.
        let mut next = swarm.clone();
        for m in &members {
            next.positions.insert(m.id, m.position.into());
        }
        for (id, t) in &fd.targets {
            next.targets.insert(*id, (*t).into());
        }
        for (id, p) in &other_positions {
            // The other group's targets are not known here: assume each
            // body may have moved up to one step length towards anywhere.
            next.positions.insert(*id, *p);
            next.targets.remove(id);
        }
        let mut reassign = false;
        if let Some((left, right)) = &dir.split {
            let (l, r): (BTreeSet<u32>, BTreeSet<u32>) = (
                left.iter().copied().collect(),
                right.iter().copied().collect(),
            );
            next.groups.retain(|g| *g != group);
            next.groups.push(l);
            next.groups.push(r);
            next.groups.sort();
            events.push("split".into());
            reassign = true;
        } else if merge {
            let all: BTreeSet<u32> = next.groups.iter().flatten().copied().collect();
            next.groups = vec![all];
            events.push("merge".into());
            reassign = true;
        }
        let missing: Vec<u32> = group.iter().copied().filter(|i| !ids.contains(i)).collect();
        if !missing.is_empty() {
            events.push(format!("missing {missing:?}"));
        }

        emit(&AgentEvent::Step(Box::new(AgentStep {
            id: me,
            step,
            t: msg.t,
            group: gid,
            members: ids,
            split: swarm.split(),
            heading_deg: dir.heading.map(f64::to_degrees),
            waypoint: dir.waypoint.into(),
            size: fd.size,
            rotation: fd.rotation,
            shape: match fd.kind {
                ShapeKind::Polygon => "polygon".into(),
                ShapeKind::Lattice => "lattice".into(),
            },
            hyperplanes: merged.len(),
            planning_ms: busy.as_secs_f64() * 1e3,
            stage_ms,
            step_wall_ms: wall.elapsed().as_secs_f64() * 1e3,
            round_us,
            disagreements: u32::from(disagree),
            events,
            target: cmd.target,
            region: region::to_rows(&merged),
        })));
        let next_formation = if reassign { None } else { Some(fd.state) };
        Ok((next, next_formation, reassign))
    }
}
