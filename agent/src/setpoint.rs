//! The setpoint loop (issue 12, DESIGN §10): between two planning steps
//! the agent streams setpoints at `vehicle.setpoint_hz`, each through the
//! separation filter ([`formation::safety`]).
//!
//! Per setpoint period (tick) of a planning step: the UAV's own state
//! (tick 0: the planning step's sense message, with the scan), the own
//! beacon out on the swarm's beacon service, the live peers' beacons of
//! the same tick in (bounded wait: a peer that misses the deadline is not
//! waited for again until it is heard), the filter on the nominal velocity
//! towards the planner's target, the setpoint to the vehicle.
//!
//! What the filter is given:
//! * every peer with a beacon of this tick: **reciprocal**;
//! * a peer whose latest beacon is older: **passive**, where it was last
//!   seen, inflated by `v_max · age`; a dropped one's inflation is capped
//!   at its failsafe braking distance `|v| / kp_pos` (worldsim brakes it
//!   to rest within it), and once it is surely at rest it is left to the
//!   scan (`NeighbourModel::rest_age`);
//! * the step's scan without the bodies of the peers that beaconed at
//!   tick 0 (the scan's time) and without the own body: trunks, walls,
//!   ground, and the bodies of UAVs that did not report.
//!
//! When the nominal velocity satisfies every constraint, the setpoint is
//! the planner's position target itself (exactly the thesis's command);
//! when the filter changes it, a velocity setpoint; on a safe stop, zero
//! velocity (the velocity loop brakes at the controller's full
//! deceleration).

use crate::scan::obstacle_points;
use crate::vehicle::{Sensed, Vehicle};
use anyhow::{Result, anyhow};
use bus::BeaconPort;
use bus::beacon::BeaconMsg;
use bus::telemetry::TelemetryMsg;
use bus::world::{CommandMsg, Motion, SenseMsg};
use formation::nalgebra::Vector3;
use formation::safety::{Neighbour, NeighbourKind, SafetyFilter, SafetySettings};
use report::events::SafetyStep;
use sim::quadrotor::{ControllerParams, Setpoint, position_loop};
use std::collections::{BTreeMap, BTreeSet};
use std::rc::Rc;
use std::time::{Duration, Instant};

/// When silent peers' processes are checked during the beacon wait.
const EARLY_CHECK: Duration = Duration::from_millis(20);
/// Scan points this close to a reporting UAV's centre are its body (m
/// beyond the vehicle radius): the lidar hits the body sphere, and beacon
/// and scan are of the same instant; f32 points and the sphere's
/// discretisation need a few cm. A wider slack erased the trunk points
/// next to a neighbour passing a trunk (forest, β = 1: a trunk touched).
const BODY_SLACK: f64 = 0.03;
/// Peers farther than this are left out of the filter (m): no constraint
/// of theirs can bind within a planning period.
const FILTER_RANGE: f64 = 10.0;

/// How long a tick waits for the live peers' beacons: a round timeout,
/// or on a lossy link (`comms.link_faults`) twice the longest delay plus
/// 20 ms, when that is shorter. A lost beacon is common there (2 % of 5
/// peers at 20 Hz is two a second), and waiting a round timeout for each
/// stalled the whole lockstep; the peer is then flown around where its
/// last beacon put it, inflated by its age (`formation::safety`), which
/// is what a lost beacon means anyway.
///
/// In real time (`run.mode = "realtime"`) at most half a setpoint period
/// of wall time: the simulator does not wait, and a peer a tick behind
/// held every agent that waited for it up to a round timeout per tick, so
/// the whole swarm fell behind for good (the forest crawled to its step
/// limit after one agent was slowed to 1 % of a core for 3 s).
fn beacon_timeout(s: &config::Scenario) -> Duration {
    let round = Duration::from_millis(s.comms.round_timeout_ms);
    let wait = match &s.comms.link_faults {
        Some(f) if f.loses() => round.min(2 * (f.delay + f.jitter) + Duration::from_millis(20)),
        _ => round,
    };
    if s.run.mode == config::Mode::Realtime {
        let tick_wall = s.planning_period() / f64::from(s.setpoint_ticks()) / s.run.realtime_factor;
        wait.min(Duration::from_secs_f64(0.5 * tick_wall))
    } else {
        wait
    }
}

/// Setpoint periods from stamp `from` up to (not including) `to`, with
/// `ticks` periods per planning step; `from` may name the tick one past a
/// step's last (`(k, ticks)` is `(k + 1, 0)`).
fn ticks_between(from: (u64, u32), to: (u64, u32), ticks: u32) -> u32 {
    let index = |(k, j): (u64, u32)| {
        k.saturating_mul(u64::from(ticks))
            .saturating_add(u64::from(j))
    };
    u32::try_from(index(to).saturating_sub(index(from))).unwrap_or(u32::MAX)
}

/// What the planning step hands the setpoint loop.
pub struct Period<'a> {
    /// Planning step.
    pub step: u64,
    /// Its sense message (tick 0, with the scan; in catch-up mode it may
    /// be a later tick carrying an earlier scan, [`Vehicle::with_scan`]).
    pub first: &'a SenseMsg,
    /// The stamp of the state the scan was taken at.
    pub scan_at: (u64, u32),
    /// The planner's target; `None`: hold where the step began.
    pub target: Option<[f64; 3]>,
    /// Agents expected to beacon (live, not this one).
    pub live: &'a BTreeSet<u32>,
    /// Dropped agents (their UAVs brake once their agents stop commanding).
    pub fallen: &'a BTreeSet<u32>,
    /// The own group (its smallest member), for the telemetry.
    pub group: u32,
    /// The group's agreed heading (degrees), for the telemetry.
    pub heading_deg: Option<f64>,
}

/// How a period ended.
pub enum PeriodEnd {
    /// Every tick was flown.
    Flown,
    /// SIGTERM / SIGINT.
    Stopped,
    /// The simulator went on without this agent.
    Behind(u64),
    /// Catch-up mode: the simulator reached a later step; its newest
    /// state begins the next planning step.
    Next(SenseMsg),
}

/// The setpoint loop of one agent.
pub struct SetpointLoop {
    id: u32,
    /// `fc/<mission>/telemetry/<id>` (Zenoh only).
    telemetry: Option<Box<dyn bus::telemetry::TelemetryPort>>,
    mission_name: String,
    mission_hash: u64,
    /// Who of the mission is alive (dead agents are not waited for).
    mission: Rc<dyn bus::AgentPresence>,
    beacons: Box<dyn BeaconPort>,
    filter: SafetyFilter,
    enabled: bool,
    ticks: u32,
    tick_s: f64,
    controller: ControllerParams,
    radius: f64,
    /// Wait for a tick's beacons.
    beacon_timeout: Duration,
    /// Budget of a state wait (as the planning step's sense wait).
    state_budget: Duration,
    latest: BTreeMap<u32, BeaconMsg>,
    /// Peers that missed a tick's deadline: not waited for until heard.
    silent: BTreeSet<u32>,
    points: Vec<Vector3<f64>>,
    last_command: Vector3<f64>,
}

impl SetpointLoop {
    /// The loop for agent `id` of scenario `s`, beaconing on `beacons`
    /// (and telemetry on `telemetry`, when there is one) of mission
    /// `mission_name`, whose live agents `mission` tells.
    pub fn new(
        s: &config::Scenario,
        id: u32,
        mission_name: &str,
        mission: Rc<dyn bus::AgentPresence>,
        beacons: Box<dyn BeaconPort>,
        telemetry: Option<Box<dyn bus::telemetry::TelemetryPort>>,
        settings: SafetySettings,
    ) -> Self {
        let ticks = s.setpoint_ticks();
        Self {
            id,
            telemetry,
            mission_name: mission_name.to_string(),
            mission_hash: bus::mission::mission_hash(mission_name),
            mission,
            beacons,
            filter: SafetyFilter::new(settings),
            enabled: s.safety.enabled,
            ticks,
            tick_s: s.planning_period() / f64::from(ticks),
            controller: crate::params::controller(s),
            radius: s.vehicle.radius,
            beacon_timeout: beacon_timeout(s),
            state_budget: Duration::from_millis(s.comms.peer_timeout_ms),
            latest: BTreeMap::new(),
            silent: BTreeSet::new(),
            points: Vec::new(),
            last_command: Vector3::zeros(),
        }
    }

    /// Beacons dropped on receipt so far.
    pub fn rejected(&self) -> u64 {
        self.beacons.rejected()
    }

    /// Flies the setpoint periods of one planning step; returns how it
    /// ended and what the filter did.
    pub fn fly(
        &mut self,
        vehicle: &mut Vehicle,
        p: &Period,
        idle: (Duration, &mut dyn FnMut() -> Result<()>),
    ) -> Result<(PeriodEnd, SafetyStep)> {
        let (every, action) = idle;
        let mut rec = SafetyStep {
            id: self.id,
            step: p.step,
            ..SafetyStep::default()
        };
        let hold = p.first.position;
        let target = Vector3::from(p.target.unwrap_or(hold));
        // A dropped UAV brakes under worldsim's failsafe once its agent
        // stops commanding it: its process is dead, or it stopped beaconing.
        let dead: BTreeSet<u32> = p
            .fallen
            .difference(&crate::peers::alive_agents(&*self.mission, p.fallen))
            .copied()
            .collect();
        let stopped_age = STOPPED_PERIODS * self.tick_s;
        let braking = |id: u32, age: f64| {
            p.fallen.contains(&id) && (dead.contains(&id) || age >= stopped_age)
        };
        let catch_up = vehicle.catches_up();
        // Catch-up mode: the simulator step whose end ends this period. A
        // period ends at a simulator step's boundary, the same for every
        // agent: that of the step in which this agent decided (the first
        // state it reads after the step's first), not of the step it
        // sensed in. An agent that planned past a boundary flies the rest
        // of the simulator step it finds instead of leaving at once: an
        // agent left one step behind by a stall (agent 2 at 1 % of a core)
        // otherwise stayed behind for good, flying its full periods while
        // the others waited for its rows each step and braked, their
        // setpoint loops idle (a 27 m flight timed out after 400 steps).
        let mut boundary = p.first.step;
        // The state being answered: the step's first, then each next one.
        let mut owned: Option<SenseMsg> = None;
        for flown in 0u32.. {
            let state = owned.as_ref().unwrap_or(p.first);
            let pos = Vector3::from(state.position);
            let vel = Vector3::from(state.velocity);
            // Stamped as the state answered (worldsim's step and tick; the
            // planning step's in lockstep).
            let at = (state.step, state.tick);
            let beacon = BeaconMsg {
                mission: self.mission_hash,
                id: self.id,
                step: at.0,
                tick: at.1,
                t: state.t,
                position: state.position,
                velocity: state.velocity,
                setpoint: self.last_command.into(),
            };
            self.beacons
                .send(&beacon)
                .map_err(|e| anyhow!("beacon: {e}"))?;
            self.gather(at, p.live)?;
            if flown == 0 {
                self.scan_points(p, &pos);
            }
            let neighbours = self.neighbours(state.t, &pos, &braking, &mut rec);
            let nominal = position_loop(&self.controller, &pos, &Setpoint::position(target));
            rec.ticks += 1;
            let motion = if self.enabled {
                let out = self
                    .filter
                    .filter(&pos, &vel, &nominal, &neighbours, &self.points);
                rec.min_pair_m = min_opt(rec.min_pair_m, out.min_pair_distance);
                rec.min_point_m = min_opt(rec.min_point_m, out.min_point_distance);
                if out.intervened {
                    rec.interventions += 1;
                    rec.active_s += self.tick_s;
                    rec.max_change_mps = rec.max_change_mps.max((out.velocity - nominal).norm());
                }
                if out.safe_stop {
                    rec.safe_stops += 1;
                    self.last_command = Vector3::zeros();
                    Motion::Velocity([0.0; 3])
                } else if out.intervened {
                    self.last_command = out.velocity;
                    Motion::Velocity(out.velocity.into())
                } else {
                    self.last_command = nominal;
                    position(target)
                }
            } else {
                self.last_command = nominal;
                position(target)
            };
            vehicle.send(&CommandMsg {
                step: at.0,
                tick: at.1,
                id: self.id,
                motion,
            })?;
            if let Some(port) = &self.telemetry {
                // A reader that fails never stops the flight.
                let sent = port.publish(&TelemetryMsg {
                    mission_id: self.mission_name.clone(),
                    state: BeaconMsg {
                        setpoint: self.last_command.into(),
                        ..beacon
                    },
                    group: p.group,
                    heading_deg: p.heading_deg,
                    target: p.target,
                });
                if let Err(e) = sent {
                    tracing::warn!("agent {}: telemetry: {e}", self.id);
                }
            }
            if !catch_up && flown + 1 == self.ticks {
                break;
            }
            // The tick after this state's: in lockstep exactly that one
            // (`at` is `(p.step, flown)` there); in catch-up mode the newest
            // at or after it, and one of a step after `boundary` ends the
            // period and begins the next planning step.
            let want = (at.0, at.1 + 1);
            match vehicle.state(want, self.state_budget, (every, &mut *action))? {
                Sensed::Msg(m) => {
                    let skipped = ticks_between(want, (m.step, m.tick), self.ticks);
                    rec.skipped_ticks = rec.skipped_ticks.saturating_add(skipped);
                    if catch_up && m.step > boundary {
                        if flown > 0 {
                            return Ok((PeriodEnd::Next(m), rec));
                        }
                        boundary = m.step;
                    }
                    owned = Some(m);
                }
                Sensed::Stopped => return Ok((PeriodEnd::Stopped, rec)),
                Sensed::Behind(k) => return Ok((PeriodEnd::Behind(k), rec)),
            }
        }
        Ok((PeriodEnd::Flown, rec))
    }

    /// Collects the beacons of `at` (or later: a peer that caught up
    /// first) from the expected peers (bounded).
    fn gather(&mut self, at: (u64, u32), live: &BTreeSet<u32>) -> Result<()> {
        let fresh = |b: &BeaconMsg| (b.step, b.tick) >= at;
        let mut waiting: BTreeSet<u32> = live
            .iter()
            .copied()
            .filter(|i| *i != self.id && !self.silent.contains(i))
            .filter(|i| !self.latest.get(i).is_some_and(fresh))
            .collect();
        let started = Instant::now();
        let mut checked = false;
        loop {
            let left = self.beacon_timeout.saturating_sub(started.elapsed());
            let wait = if waiting.is_empty() {
                Duration::ZERO
            } else if !checked {
                left.min(EARLY_CHECK.saturating_sub(started.elapsed()))
            } else {
                left
            };
            // Every peer still awaited sends at least one more beacon.
            match self
                .beacons
                .recv_awaiting(wait, waiting.len().max(1))
                .map_err(|e| anyhow!("beacon: {e}"))?
            {
                Some(b) => {
                    let newer = self
                        .latest
                        .get(&b.id)
                        .is_none_or(|o| (o.step, o.tick) <= (b.step, b.tick));
                    if newer {
                        if fresh(&b) {
                            waiting.remove(&b.id);
                            self.silent.remove(&b.id);
                        }
                        self.latest.insert(b.id, b);
                    }
                }
                None if waiting.is_empty() => return Ok(()),
                None if !checked => {
                    checked = true;
                    // Dead processes will not beacon: stop waiting for them.
                    let alive = crate::peers::alive_agents(&*self.mission, &waiting);
                    for i in waiting.difference(&alive).copied().collect::<Vec<_>>() {
                        waiting.remove(&i);
                        self.silent.insert(i);
                    }
                }
                None => {
                    self.silent.extend(waiting);
                    return Ok(());
                }
            }
        }
    }

    /// The step's scan without the bodies of the peers that beaconed at
    /// the scan's tick and without the own body.
    fn scan_points(&mut self, p: &Period, own: &Vector3<f64>) {
        let bodies: Vec<(Vector3<f64>, Vector3<f64>)> = self
            .latest
            .values()
            .filter(|b| (b.step, b.tick) == p.scan_at && p.live.contains(&b.id))
            .map(|b| Vector3::from(b.position))
            .chain(std::iter::once(*own))
            .map(|x| (x, x))
            .collect();
        self.points = obstacle_points(&p.first.scan, &bodies, self.radius + BODY_SLACK);
    }

    /// The filter's view of the other UAVs at simulated time `t`
    /// ([`beacon_neighbour`] of each latest beacon in range).
    fn neighbours(
        &self,
        t: f64,
        pos: &Vector3<f64>,
        braking: &dyn Fn(u32, f64) -> bool,
        rec: &mut SafetyStep,
    ) -> Vec<Neighbour> {
        let model = NeighbourModel {
            fresh_age: 0.5 * self.tick_s,
            v_max: self.filter.settings.v_max,
            kp_pos: self.controller.kp_pos_xy,
            kp_vel: self.controller.kp_vel_xy,
            a_max: self.controller.a_max_xy,
        };
        // The scan is the step's first (up to a planning period old): a
        // braking UAV is left to it once it was at rest when scanned.
        let period = f64::from(self.ticks) * self.tick_s;
        self.latest
            .values()
            .filter(|b| (Vector3::from(b.position) - pos).norm() <= FILTER_RANGE)
            .filter(|b| {
                let age = (t - b.t).max(0.0);
                !(braking(b.id, age) && age - period >= model.rest_age(b))
            })
            .map(|b| {
                let age = (t - b.t).max(0.0);
                let n = model.neighbour(b, age, braking(b.id, age));
                if n.kind == NeighbourKind::Passive {
                    rec.stale_beacons += 1;
                }
                n
            })
            .collect()
    }
}

/// Beacons younger than this many setpoint periods do not show that a
/// dropped UAV stopped commanding: it may still be flying, with the
/// velocity it reported. A dropped agent whose process runs and beacons
/// (two sides of the swarm that each dropped the other after their group
/// views diverged under load: forest, 2 % loss, two UAVs closed at
/// 1.8 m/s while each modelled the other as braking) is a late peer, not a
/// braking one. 10 periods (0.5 s at 20 Hz): ten beacons in a row lost
/// at 2 % loss is 1e-17; a SIGSTOPped agent is dropped only after the
/// peer timeout, long after that.
pub const STOPPED_PERIODS: f64 = 10.0;

/// What the filter assumes of a peer from its latest beacon (issue 12,
/// DESIGN §10), with `age = t − t_beacon ≥ 0`:
///
/// ```text
/// age ≤ fresh_age         reciprocal, at p with v, no inflation
/// braking                 passive, at p at rest, inflated min(v_max·age, |v| / kp_pos)
/// otherwise               passive, at p with v, inflated v_max·age
/// ```
///
/// `braking` holds for a dropped UAV whose agent no longer commands it
/// (its process is dead, or its beacons stopped [`STOPPED_PERIODS`] ago):
/// worldsim's failsafe brakes it to rest within `|v| / kp_pos` of `p`.
/// Once it is surely at rest ([`NeighbourModel::rest_age`]) it is left to
/// the scan, which holds its body like a trunk's.
#[derive(Clone, Copy, Debug)]
pub struct NeighbourModel {
    /// Half a setpoint period (s).
    pub fresh_age: f64,
    /// The filter's speed bound (m/s).
    pub v_max: f64,
    /// The position loop's gain (1/s).
    pub kp_pos: f64,
    /// The velocity loop's gain (1/s).
    pub kp_vel: f64,
    /// The controller's horizontal acceleration limit (m/s²).
    pub a_max: f64,
}

impl NeighbourModel {
    /// How long after its last beacon `b` a braking UAV is surely at rest:
    /// `|v| / a_max` of braking at the acceleration limit, then ten time
    /// constants `1 / kp_vel` of the velocity loop (the residual speed is
    /// below `e⁻¹⁰` of where the limit lets go).
    ///
    /// Why: the disc of `|v| / kp_pos` around the last beacon is the right
    /// keep-out while it brakes, but it stayed for good: two survivors
    /// between a dead UAV's 0.79 m disc, a trunk and each other had no
    /// feasible velocity, one safe-stopped and the other was squeezed to
    /// zero, every setpoint until the deadlock verdict (forest,
    /// `--kill 4@step:18 --kill 1@step:26`). At rest, its body is in every
    /// scan taken since, and the filter keeps the body clearance from it.
    pub fn rest_age(&self, b: &BeaconMsg) -> f64 {
        Vector3::from(b.velocity).xy().norm() / self.a_max + 10.0 / self.kp_vel
    }

    /// The neighbour of beacon `b`, `age` seconds old.
    /// The neighbour of beacon `b`, `age` seconds old.
    pub fn neighbour(&self, b: &BeaconMsg, age: f64, braking: bool) -> Neighbour {
        let velocity = Vector3::from(b.velocity);
        let (velocity, inflation, kind) = if age <= self.fresh_age {
            (velocity, 0.0, NeighbourKind::Reciprocal)
        } else if braking {
            let reach = velocity.norm() / self.kp_pos;
            (
                Vector3::zeros(),
                (self.v_max * age).min(reach),
                NeighbourKind::Passive,
            )
        } else {
            (velocity, self.v_max * age, NeighbourKind::Passive)
        };
        Neighbour {
            position: b.position.into(),
            velocity,
            inflation,
            kind,
        }
    }
}

fn position(target: Vector3<f64>) -> Motion {
    Motion::Position {
        target: target.into(),
        velocity: [0.0; 3],
    }
}

fn min_opt(a: Option<f64>, b: f64) -> Option<f64> {
    if !b.is_finite() {
        return a;
    }
    Some(a.map_or(b, |a| a.min(b)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim::{LidarParams, Sim, VehicleParams, World};

    const TICK: f64 = 0.05;

    #[test]
    fn ticks_between_counts_across_steps() {
        // 7 periods per step: (3, 5) → (4, 2) skips (3, 5), (3, 6), (4, 0), (4, 1).
        assert_eq!(ticks_between((3, 5), (4, 2), 7), 4);
        // One past a step's last tick is the next step's first.
        assert_eq!(ticks_between((3, 7), (4, 0), 7), 0);
        assert_eq!(ticks_between((3, 1), (3, 1), 7), 0);
        // A state older than the one wanted is no skip.
        assert_eq!(ticks_between((4, 0), (3, 6), 7), 0);
    }

    fn beacon(id: u32, t: f64, p: Vector3<f64>, v: Vector3<f64>) -> BeaconMsg {
        BeaconMsg {
            mission: 1,
            id,
            step: 0,
            tick: 0,
            t,
            position: p.into(),
            velocity: v.into(),
            setpoint: [0.0; 3],
        }
    }

    fn model(c: &ControllerParams) -> NeighbourModel {
        NeighbourModel {
            fresh_age: 0.5 * TICK,
            v_max: SafetySettings::default().v_max,
            kp_pos: c.kp_pos_xy,
            kp_vel: c.kp_vel_xy,
            a_max: c.a_max_xy,
        }
    }

    /// The simulator's quadrotor at full speed gets the failsafe's zero
    /// velocity setpoint: from [`NeighbourModel::rest_age`] after its last
    /// beacon on it has stopped (under 1 mm/s) and moves less than 1 mm
    /// in the next 2 s, and it came to rest within `|v| / kp_pos` of the
    /// beacon's position (the braking disc).
    #[test]
    fn a_braking_uav_is_at_rest_by_its_rest_age() {
        let c = ControllerParams::default();
        let world = World {
            min: Vector3::new(-50.0, -50.0, 0.0),
            max: Vector3::new(50.0, 50.0, 10.0),
            ground: true,
            obstacles: vec![],
        };
        let mut sim = Sim::new(
            world,
            &[Vector3::new(-20.0, 0.0, 1.5)],
            VehicleParams::default(),
            c.clone(),
            LidarParams::default(),
        )
        .unwrap();
        let dir = Vector3::new(0.6, 0.8, 0.0);
        sim.set_setpoint(0, Setpoint::velocity(dir * c.v_pref))
            .unwrap();
        for _ in 0..100 {
            sim.advance(TICK).unwrap();
        }
        let s = sim.states()[0].clone();
        assert!(s.velocity.norm() > 0.95 * c.v_pref, "{:?}", s.velocity);
        let b = beacon(0, sim.time(), s.position, s.velocity);
        sim.set_setpoint(0, Setpoint::velocity(Vector3::zeros()))
            .unwrap();
        let m = model(&c);
        let rest = m.rest_age(&b);
        assert!(rest > 0.0 && rest < 3.0, "{rest}");
        while sim.time() - b.t < rest {
            sim.advance(TICK).unwrap();
        }
        let at = sim.states()[0].clone();
        assert!(at.velocity.norm() < 1e-3, "{:?}", at.velocity);
        let reach = Vector3::from(b.velocity).norm() / c.kp_pos_xy;
        assert!((at.position - s.position).norm() <= reach);
        for _ in 0..40 {
            sim.advance(TICK).unwrap();
        }
        assert!((sim.states()[0].position - at.position).norm() < 1e-3);
    }

    /// Two UAVs on the simulator's quadrotors fly head-on to each other's
    /// start at full speed, each taking the other for dropped (the split
    /// swarm of a divergent group view), each filtering its setpoint on
    /// the other's beacon of the previous setpoint period; `braking`: each
    /// models the other as braking under the failsafe. Returns the
    /// closest centre distance flown.
    fn split_brain_approach(braking: bool) -> f64 {
        let c = ControllerParams::default();
        let world = World {
            min: Vector3::new(-20.0, -20.0, 0.0),
            max: Vector3::new(20.0, 20.0, 10.0),
            ground: true,
            obstacles: vec![],
        };
        let (a, b) = (Vector3::new(0.0, 0.0, 1.5), Vector3::new(8.0, 0.05, 1.5));
        let mut sim = Sim::new(
            world,
            &[a, b],
            VehicleParams::default(),
            c.clone(),
            LidarParams::default(),
        )
        .unwrap();
        let targets = [b, a];
        let mut filters = [0, 1].map(|_| SafetyFilter::new(SafetySettings::default()));
        let m = model(&c);
        let mut closest = f64::INFINITY;
        let mut last: Vec<BeaconMsg> = (0..2)
            .map(|i| beacon(i as u32, 0.0, sim.states()[i].position, Vector3::zeros()))
            .collect();
        for _ in 0..200 {
            let t = sim.time();
            let states: Vec<_> = sim.states().to_vec();
            for i in 0..2 {
                let other = &last[1 - i];
                let n = m.neighbour(other, t - other.t, braking);
                let (p, v) = (states[i].position, states[i].velocity);
                let nominal = position_loop(&c, &p, &Setpoint::position(targets[i]));
                let out = filters[i].filter(&p, &v, &nominal, &[n], &[]);
                let sp = if out.safe_stop {
                    Setpoint::velocity(Vector3::zeros())
                } else {
                    Setpoint::velocity(out.velocity)
                };
                sim.set_setpoint(i, sp).unwrap();
            }
            last = (0..2)
                .map(|i| beacon(i as u32, t, states[i].position, states[i].velocity))
                .collect();
            sim.advance(TICK).unwrap();
            closest = closest.min(sim.min_separation());
        }
        closest
    }

    #[test]
    fn a_dropped_uav_that_still_beacons_is_not_taken_for_a_braking_one() {
        let c = ControllerParams::default();
        let m = model(&c);
        let b = beacon(
            3,
            1.0,
            Vector3::new(1.0, 2.0, 1.5),
            Vector3::new(1.2, 0.0, 0.0),
        );
        let late = m.neighbour(&b, 0.1, false);
        assert_eq!(late.kind, NeighbourKind::Passive);
        assert_eq!(late.velocity, Vector3::new(1.2, 0.0, 0.0));
        assert!((late.inflation - 0.16).abs() < 1e-12);
        let braked = m.neighbour(&b, 2.0, true);
        assert_eq!(braked.velocity, Vector3::zeros());
        assert!((braked.inflation - 1.2 / c.kp_pos_xy).abs() < 1e-12);
        let fresh = m.neighbour(&b, 0.01, true);
        assert_eq!(fresh.kind, NeighbourKind::Reciprocal);
        assert_eq!(fresh.inflation, 0.0);
    }

    #[test]
    fn two_sides_of_a_split_swarm_keep_apart_at_full_speed() {
        let contact = 2.0 * VehicleParams::default().radius;
        let braking = split_brain_approach(true);
        let late = split_brain_approach(false);
        // Modelled as braking, each leaves the whole approach to the other.
        assert!(braking < contact, "braking model: {braking:.3} m");
        assert!(late >= contact + 0.05, "late model: {late:.3} m");
    }
}
