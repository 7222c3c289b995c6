//! The serve loop: state (and each planning step the scan) out, setpoints
//! in, one setpoint period simulated.
//!
//! **Lockstep** (default): a planning period `T` is cut into
//! [`Scenario::setpoint_ticks`] setpoint periods. For tick j of step k
//! worldsim publishes every UAV's `SenseMsg { step: k, tick: j }` (the
//! lidar scan only at j = 0), waits for the `CommandMsg { step: k, tick: j }`
//! of every live agent, then simulates one setpoint period and moves on.
//! The wait is bounded: an agent that has not answered within the
//! laggard budget (`comms.peer_timeout_ms`, or `comms.pace_factor` times
//! the longest recent wait for an agent that did answer, when that is
//! longer: a swarm that is slow everywhere is waited for, issue 16) of
//! the latest
//! answer of another agent (a
//! laggard; when nobody has answered yet, the whole swarm is slow and is
//! waited for) hovers where it is and is not waited for again until it
//! answers the current tick (an answer for an old tick is a resumed agent
//! that is still behind: it is not waited for); an agent whose iceoryx2
//! node is dead (checked every [`RESEND`] once a tick has waited
//! [`DEAD_CHECK_AFTER`]) is never waited for again (its UAV hovers and
//! stays in the world as an obstacle). Sense messages are re-sent every
//! [`RESEND`] to agents that have not answered, so agents that connect
//! late (pub/sub has no history) still get their first scan.
//!
//! **Realtime**: the first tick is waited for as in lockstep (every agent
//! gets its first scan, re-sent as above); from then on, every
//! `T / (ticks · realtime_factor)` of wall time the setpoints that arrived
//! are applied and one setpoint period is simulated; late agents keep
//! their last setpoint. A late agent's setpoint for an earlier tick is
//! applied when it arrives if it is that agent's newest (agents skip to
//! the newest state in real time, `agent::vehicle`).

use anyhow::{Context, Result, anyhow};
use bus::liveness::{NodeLiveness, Role as NodeRole};
use bus::signals::stop_requested;
use bus::world::{CommandMsg, Motion, SenseMsg};
use bus::{Bus, BusOptions, CommandSource, Presence, SenseSink};
use config::Scenario;
use consensus::Pace;
use report::events::WorldEvent;
use sim::nalgebra::Vector3;
use sim::{CollisionKind, Setpoint, Sim};
use std::collections::BTreeSet;
use std::io::Write;
use std::path::Path;
use std::time::{Duration, Instant};

/// Re-send period of sense messages to agents that have not answered.
const RESEND: Duration = Duration::from_millis(100);
/// Real time: setpoint periods a setpoint is flown without a newer one
/// before the UAV brakes ([`Waiter::expire`]): the one period until the
/// next setpoint is due, and one more of grace.
const SETPOINT_TTL: u64 = 2;
/// How long a step waits before it starts checking for dead agents.
const DEAD_CHECK_AFTER: Duration = Duration::from_millis(150);
/// How long step 0 waits for agents to start (process start-up included).
const STARTUP: Duration = Duration::from_secs(60);

/// Clock mode.
#[derive(Clone, Copy, Debug)]
pub enum Mode {
    /// Wait for every live agent's command each step.
    Lockstep,
    /// Wall-clock paced at this factor.
    Realtime(f64),
}

struct Io {
    sense: Vec<Box<dyn SenseSink>>,
    cmd: Box<dyn CommandSource>,
    traj: std::io::BufWriter<std::fs::File>,
    scan_buf: Vec<Vector3<f64>>,
    reported: usize,
    lidar: crate::lidar_log::LidarLog,
}

fn emit(e: &WorldEvent) {
    let mut out = std::io::stdout().lock();
    let _ = serde_json::to_writer(&mut out, e);
    let _ = out.write_all(b"\n");
    let _ = out.flush();
}

impl Io {
    /// Every scan of the step is cast first and only then are they sent,
    /// back to back: sending each as soon as it was cast gave the first
    /// agent its scan a whole scan-time per UAV before the last one, and
    /// that spread was waited out in the first consensus round of every
    /// step (the cost exchange).
    fn publish(
        &mut self,
        sim: &Sim,
        (step, tick): (u64, u32),
        ids: impl Iterator<Item = usize>,
    ) -> Result<()> {
        let mut out: Vec<SenseMsg> = Vec::new();
        for id in ids {
            out.push(sense(sim, (step, tick), id, &mut self.scan_buf)?);
        }
        for msg in &out {
            let id = msg.id as usize;
            self.sense[id]
                .send(msg)
                .map_err(|e| anyhow!("sense/{id}: {e}"))?;
        }
        self.lidar.record(&out)
    }

    fn record(&mut self, sim: &mut Sim) -> Result<()> {
        for s in sim.take_samples() {
            writeln!(
                self.traj,
                "{:.3},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}",
                s.t,
                s.uav,
                s.position.x,
                s.position.y,
                s.position.z,
                s.velocity.x,
                s.velocity.y,
                s.velocity.z
            )?;
        }
        self.traj.flush()?;
        for c in &sim.collisions()[self.reported..] {
            let (uavs, kind) = match c.kind {
                CollisionKind::Obstacle { .. } => (vec![c.uav as u32], "obstacle"),
                CollisionKind::Ground => (vec![c.uav as u32], "ground"),
                CollisionKind::Uav { other } => (vec![c.uav as u32, other as u32], "uav"),
            };
            emit(&WorldEvent::Collision {
                t: c.t,
                uavs,
                kind: kind.into(),
                penetration: c.penetration,
            });
        }
        self.reported = sim.collisions().len();
        Ok(())
    }
}

/// UAV `id`'s state at stamp `(step, tick)`, with its lidar scan at tick
/// 0 (cast into `scan_buf`, reused across calls).
pub fn sense(
    sim: &Sim,
    (step, tick): (u64, u32),
    id: usize,
    scan_buf: &mut Vec<Vector3<f64>>,
) -> Result<SenseMsg> {
    scan_buf.clear();
    if tick == 0 {
        sim.scan_into(id, scan_buf).map_err(|e| anyhow!("{e}"))?;
    }
    let st = sim
        .states()
        .get(id)
        .ok_or_else(|| anyhow!("no UAV {id} in the simulation"))?;
    Ok(SenseMsg {
        step,
        tick,
        t: sim.time(),
        id: id as u32,
        position: st.position.into(),
        velocity: st.velocity.into(),
        scan: scan_buf
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect(),
    })
}

/// Applies an agent's setpoint to its UAV: `Hold` is a position target
/// where the UAV is, `Position` a target with velocity feed-forward,
/// `Velocity` a velocity setpoint.
pub fn apply(sim: &mut Sim, cmd: &CommandMsg) {
    let id = cmd.id as usize;
    let sp = match cmd.motion {
        Motion::Hold => Setpoint::position(sim.states()[id].position),
        Motion::Position { target, velocity } => Setpoint {
            position: Some(Vector3::from(target)),
            velocity: Vector3::from(velocity),
        },
        Motion::Velocity(v) => Setpoint::velocity(Vector3::from(v)),
    };
    // A non-finite setpoint is refused by the simulator: the last one holds.
    let _ = sim.set_setpoint(id, sp);
}

/// Failsafe of a UAV whose agent died or went silent: brake at the
/// controller's full deceleration and hover where it comes to rest (a zero
/// velocity setpoint), not at its last target (which may lie a step ahead
/// inside the formation the survivors are rebuilding) and not back at the
/// point of detection. Braking onto `p + v / kp` instead (a smooth stop
/// over up to 0.8 m) carried a UAV killed 0.31 m from a trunk into it.
fn hover_here(sim: &mut Sim, id: usize) {
    let _ = sim.set_setpoint(id, Setpoint::velocity(Vector3::zeros()));
}

/// Agents whose node (iceoryx2) or liveliness token (Zenoh) is dead.
fn dead_agents(mission: &Presence) -> BTreeSet<usize> {
    mission
        .list_nodes()
        .map(|nodes| {
            nodes
                .into_iter()
                .filter(|n| n.state == NodeLiveness::Dead)
                .filter_map(|n| match n.role {
                    Some(NodeRole::Agent(id)) => Some(id as usize),
                    _ => None,
                })
                .collect()
        })
        .unwrap_or_default()
}

/// Who is waited for, across ticks: agents found dead are never waited
/// for again, silent ones until they answer the current tick.
struct Waiter {
    n: usize,
    mode: Mode,
    /// `comms.peer_timeout_ms`: the floor of the laggard budget, which
    /// follows the swarm's pace (`comms.pace_factor`, [`Pace`]).
    peer_timeout: Duration,
    /// How long recent steps waited for their last answering agent.
    pace: Pace,
    /// This step's longest wait for an agent that answered.
    step_slowest: Duration,
    dead: BTreeSet<usize>,
    silent: BTreeSet<usize>,
    /// Realtime mode: wall time of the next tick.
    next_tick: Instant,
    /// Realtime mode: wall time of one setpoint period at factor 1.
    tick_wall: Duration,
    /// Realtime mode: the stamp of each agent's latest applied setpoint.
    applied: Vec<Option<(u64, u32)>>,
    /// Realtime mode: for a UAV flying a setpoint that moves it (not a
    /// hold), the tick (counted over the mission) it was applied in.
    moving_since: Vec<Option<u64>>,
    /// Setpoint periods per planning step.
    ticks: u32,
}

impl Waiter {
    /// A step ended: its longest wait for an agent that answered is one
    /// sample of the pace (a late or dead agent never answers, so it does
    /// not inflate it).
    fn end_step(&mut self) {
        self.pace.record(self.step_slowest);
        self.step_slowest = Duration::ZERO;
    }

    /// Applies `c` in tick `(step, tick)` and remembers its stamp.
    fn take(&mut self, sim: &mut Sim, c: &CommandMsg, (step, tick): (u64, u32)) {
        let i = c.id as usize;
        apply(sim, c);
        self.applied[i] = Some((c.step, c.tick));
        self.moving_since[i] = (!matches!(c.motion, Motion::Hold))
            .then(|| step * u64::from(self.ticks) + u64::from(tick));
    }

    /// Real time: the offboard-loss failsafe of an autopilot (PX4's
    /// `COM_OF_LOSS_T`, here in setpoint periods). A setpoint is only good
    /// while the stream lasts: the separation filter checked it for one
    /// period, and a velocity setpoint would fly on forever, a position
    /// target in a straight line that nobody checks any more. A UAV whose
    /// agent sent no newer one for [`SETPOINT_TTL`] periods (its agent is
    /// stalled, e.g. in a slow consensus round) brakes to rest where it
    /// is, at full deceleration: the filter keeps every state it commands
    /// safe to brake from (`formation::safety`'s braking barrier). The
    /// next setpoint its agent sends is flown again.
    fn expire(&mut self, sim: &mut Sim, (step, tick): (u64, u32)) {
        let now = step * u64::from(self.ticks) + u64::from(tick);
        for (i, since) in self.moving_since.iter_mut().enumerate() {
            if since.is_some_and(|k| now >= k + SETPOINT_TTL) {
                hover_here(sim, i);
                *since = None;
            }
        }
    }

    /// Publishes the state of `(step, tick)` and collects the setpoints of
    /// every live agent (rules in the module docs); returns the agents
    /// that became late in this tick (they hover).
    fn collect(
        &mut self,
        io: &mut Io,
        sim: &mut Sim,
        mission: &Presence,
        (step, tick): (u64, u32),
    ) -> Result<Vec<u32>> {
        let mut pending: BTreeSet<usize> = (0..self.n).filter(|i| !self.dead.contains(i)).collect();
        io.publish(sim, (step, tick), pending.iter().copied())?;
        let first = step == 0 && tick == 0;
        let started = Instant::now();
        let budget = if first {
            STARTUP
        } else {
            self.pace.scale(self.peer_timeout)
        };
        let mut last_send = Instant::now();
        let mut last_dead_check = Instant::now();
        let mut last_answer: Option<Instant> = None;
        let mut late = Vec::new();
        loop {
            if stop_requested() {
                return Ok(late);
            }
            let waiting: Vec<usize> = pending
                .iter()
                .copied()
                .filter(|i| !self.silent.contains(i))
                .collect();
            let deadline = match self.mode {
                // The first tick waits for every agent in either mode; in
                // real time the clock starts only then: over Zenoh a
                // subscriber declared at start is not reached at once, and
                // agents that missed the first scan found the simulator a
                // tick ahead and gave up ("started at step 0, not 0").
                _ if first && waiting.is_empty() => {
                    self.next_tick = Instant::now();
                    return Ok(late);
                }
                _ if first => started + budget,
                Mode::Lockstep if waiting.is_empty() => return Ok(late),
                // Laggards are judged from the latest answer, not from the
                // tick's start: a slow step of the whole swarm is waited for.
                Mode::Lockstep => match last_answer {
                    Some(t) => t + budget,
                    None => Instant::now() + RESEND,
                },
                Mode::Realtime(f) => {
                    let d = self.next_tick + self.tick_wall.div_f64(f);
                    if Instant::now() >= d {
                        self.next_tick = d;
                        self.expire(sim, (step, tick));
                        return Ok(late);
                    }
                    d
                }
            };
            let now = Instant::now();
            if now >= deadline {
                let gone = dead_agents(mission);
                for i in waiting {
                    if gone.contains(&i) {
                        self.dead.insert(i);
                    } else {
                        self.silent.insert(i);
                    }
                    hover_here(sim, i);
                    late.push(i as u32);
                }
                return Ok(late);
            }
            let wait = RESEND.min(deadline - now);
            match io
                .cmd
                .recv(wait)
                .map_err(|e| anyhow!("receiving setpoints: {e}"))?
            {
                Some(c)
                    if (c.step, c.tick) == (step, tick) && pending.contains(&(c.id as usize)) =>
                {
                    self.take(sim, &c, (step, tick));
                    last_answer = Some(Instant::now());
                    if !first {
                        // (The first tick waits out the processes' start.)
                        self.step_slowest = self.step_slowest.max(started.elapsed());
                    }
                    pending.remove(&(c.id as usize));
                    self.silent.remove(&(c.id as usize));
                }
                // Real time: a late agent's setpoint answers an earlier
                // tick; it is still the newest that agent sent, so it is
                // flown (the agent skips to the newest state and catches
                // up, issue 16).
                Some(c)
                    if matches!(self.mode, Mode::Realtime(_))
                        && !first
                        && (c.id as usize) < self.n
                        && (c.step, c.tick) < (step, tick)
                        && self.applied[c.id as usize].is_none_or(|a| a < (c.step, c.tick)) =>
                {
                    self.take(sim, &c, (step, tick));
                }
                // An answer for an old tick: a resumed agent that is still
                // behind (the swarm may have dropped it); not waited for.
                _ => {}
            }
            if !first
                && started.elapsed() >= DEAD_CHECK_AFTER
                && last_dead_check.elapsed() >= RESEND
            {
                for i in dead_agents(mission) {
                    if pending.remove(&i) {
                        self.dead.insert(i);
                        hover_here(sim, i);
                        late.push(i as u32);
                    }
                }
                last_dead_check = Instant::now();
            }
            if last_send.elapsed() >= RESEND {
                let again: Vec<usize> = pending
                    .iter()
                    .copied()
                    .filter(|i| !self.silent.contains(i))
                    .collect();
                io.publish(sim, (step, tick), again.into_iter())?;
                last_send = Instant::now();
            }
        }
    }
}

/// Runs the mission's world until SIGTERM/SIGINT.
pub fn serve(
    s: &Scenario,
    mut sim: Sim,
    mission: &str,
    out: &Path,
    mode: Mode,
    opts: &BusOptions,
) -> Result<()> {
    let n = s.mission.uavs;
    let node = Bus::open(mission, NodeRole::Worldsim, opts)
        .map_err(|e| anyhow!("opening the mission on {}: {e}", opts.transport))?;
    let ids: Vec<u32> = (0..n as u32).collect();
    let sense = ids
        .iter()
        .map(|&id| node.sense_sink(id).map_err(|e| anyhow!("sense/{id}: {e}")))
        .collect::<Result<Vec<_>>>()?;
    let cmd = node
        .command_source(&ids)
        .map_err(|e| anyhow!("cmd services: {e}"))?;
    let path = out.join("trajectory.csv");
    let mut traj = std::io::BufWriter::new(
        std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?,
    );
    writeln!(traj, "{}", report::files::TRAJECTORY_HEADER)?;
    let mut io = Io {
        sense,
        cmd,
        traj,
        scan_buf: Vec::new(),
        reported: 0,
        lidar: crate::lidar_log::LidarLog::create(out)?,
    };
    io.record(&mut sim)?;
    let ticks = s.setpoint_ticks();
    let period = s.planning_period();
    let mut w = Waiter {
        n,
        mode,
        peer_timeout: Duration::from_millis(s.comms.peer_timeout_ms),
        dead: BTreeSet::new(),
        silent: BTreeSet::new(),
        next_tick: Instant::now(),
        tick_wall: Duration::from_secs_f64(period / f64::from(ticks)),
        applied: vec![None; n],
        moving_since: vec![None; n],
        ticks,
        pace: Pace::new(s.comms.pace_factor),
        step_slowest: Duration::ZERO,
    };
    emit(&WorldEvent::Ready { uavs: n });
    let mut step: u64 = 0;
    let mission = &node.presence();
    'steps: while !stop_requested() {
        let step_start = sim.time();
        let mut late = Vec::new();
        for tick in 0..ticks {
            late.extend(w.collect(&mut io, &mut sim, mission, (step, tick))?);
            if stop_requested() {
                break 'steps;
            }
            let end = step_start + period * f64::from(tick + 1) / f64::from(ticks);
            sim.advance((end - sim.time()).max(0.0))
                .map_err(|e| anyhow!("{e}"))?;
            io.record(&mut sim)?;
        }
        w.end_step();
        emit(&WorldEvent::Step {
            step,
            t: sim.time(),
            positions: sim.states().iter().map(|st| st.position.into()).collect(),
            late,
            collisions: sim.collisions().len(),
        });
        step += 1;
    }
    io.traj.flush()?;
    emit(&WorldEvent::Done {
        t: sim.time(),
        collisions: sim.collisions().len(),
        min_obstacle_clearance_m: Some(sim.min_obstacle_clearance()).filter(|v| v.is_finite()),
        min_separation_m: Some(sim.min_separation()).filter(|v| v.is_finite()),
    });
    Ok(())
}
