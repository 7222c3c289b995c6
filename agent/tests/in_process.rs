//! The mission loop as a library ([`agent::fly`]): the agents of one
//! process, each on its own thread with its own iceoryx2 node and real
//! swarm links, fly the thesis forest on an in-process vehicle link to the
//! simulator (crates/sim), stepped in lockstep as worldsim steps it. No
//! worldsim, launcher or agent process runs. The flight is judged on the
//! simulator's own record (its positions, collisions, centre distances
//! and clearances), not on what the agents report.

use std::collections::{BTreeMap, VecDeque};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use agent::{Injected, SimulatorGone, SwarmLinks, Vehicle, VehicleLink};
use bus::world::{CommandMsg, SenseMsg};
use bus::{Bus, BusOptions, RecvError, Role, SendError};
use consensus::Link;
use report::events::{AgentEvent, ExitKind};
use sim::Sim;
use sim::nalgebra::Vector3;

/// How the simulated flight ended.
#[derive(Clone, Copy, Debug, PartialEq)]
enum End {
    /// The swarm's centre came within the goal tolerance after this step.
    Goal(u64),
    /// `mission.max_steps` were flown without arriving.
    Timeout,
}

/// The world every agent's vehicle link shares, stepped as worldsim's
/// lockstep serve loop steps it: the states of a stamp out, every UAV's
/// setpoint for it in, one setpoint period simulated.
struct World {
    sim: Sim,
    ticks: u32,
    period: f64,
    goal: Vector3<f64>,
    tolerance: f64,
    max_steps: u64,
    /// The stamp whose setpoints are awaited.
    stamp: (u64, u32),
    /// Simulated time at the start of the stamp's planning step.
    step_start: f64,
    commands: BTreeMap<u32, CommandMsg>,
    /// States sent and not yet read, per UAV.
    inbox: Vec<VecDeque<SenseMsg>>,
    scan_buf: Vec<Vector3<f64>>,
    end: Option<End>,
}

impl World {
    fn new(s: &config::Scenario) -> Self {
        let n = s.mission.uavs;
        let mut w = Self {
            sim: worldsim::convert::build_sim(s).expect("the forest's simulation"),
            ticks: s.setpoint_ticks(),
            period: s.planning_period(),
            goal: Vector3::from(s.mission.goal),
            tolerance: s.mission.goal_tolerance,
            max_steps: s.mission.max_steps as u64,
            stamp: (0, 0),
            step_start: 0.0,
            commands: BTreeMap::new(),
            inbox: vec![VecDeque::new(); n],
            scan_buf: Vec::new(),
            end: None,
        };
        w.publish();
        w
    }

    fn publish(&mut self) {
        for id in 0..self.inbox.len() {
            let m = worldsim::serve::sense(&self.sim, self.stamp, id, &mut self.scan_buf)
                .expect("a state of every UAV");
            self.inbox[id].push_back(m);
        }
    }

    /// Takes UAV `cmd.id`'s setpoint; the last one of the stamp simulates
    /// its setpoint period.
    fn command(&mut self, cmd: &CommandMsg) {
        if self.end.is_some() || (cmd.step, cmd.tick) != self.stamp {
            return;
        }
        self.commands.insert(cmd.id, cmd.clone());
        if self.commands.len() < self.inbox.len() {
            return;
        }
        for c in std::mem::take(&mut self.commands).values() {
            worldsim::serve::apply(&mut self.sim, c);
        }
        let (step, tick) = self.stamp;
        let end = self.step_start + self.period * f64::from(tick + 1) / f64::from(self.ticks);
        self.sim
            .advance((end - self.sim.time()).max(0.0))
            .expect("a finite setpoint period");
        if tick + 1 < self.ticks {
            self.stamp = (step, tick + 1);
        } else {
            let states = self.sim.states();
            let centre =
                states.iter().map(|st| st.position).sum::<Vector3<f64>>() / states.len() as f64;
            if (centre - self.goal).norm() <= self.tolerance {
                self.end = Some(End::Goal(step));
            } else if step + 1 >= self.max_steps {
                self.end = Some(End::Timeout);
            }
            self.stamp = (step + 1, 0);
            self.step_start = self.sim.time();
        }
        if self.end.is_none() {
            self.publish();
        }
    }
}

struct Shared {
    world: Mutex<World>,
    changed: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, World> {
        self.world
            .lock()
            .expect("no agent thread panicked holding the world")
    }
}

/// One UAV's [`VehicleLink`] into the shared simulation.
struct SimLink {
    shared: Arc<Shared>,
    id: usize,
}

impl VehicleLink for SimLink {
    fn recv(&mut self, timeout: Duration) -> Result<Option<SenseMsg>, RecvError> {
        let deadline = Instant::now() + timeout;
        let mut w = self.shared.lock();
        loop {
            if let Some(m) = w.inbox[self.id].pop_front() {
                return Ok(Some(m));
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if w.end.is_some() || left.is_zero() {
                return Ok(None);
            }
            w = self
                .shared
                .changed
                .wait_timeout(w, left)
                .expect("no agent thread panicked holding the world")
                .0;
        }
    }

    fn send(&mut self, cmd: &CommandMsg) -> Result<(), SendError> {
        self.shared.lock().command(cmd);
        self.shared.changed.notify_all();
        Ok(())
    }

    fn present(&self) -> bool {
        self.shared.lock().end.is_none()
    }
}

/// Removes the mission's iceoryx2 files however the test ends.
struct MissionFiles(String);

impl Drop for MissionFiles {
    fn drop(&mut self) {
        let _ = bus::remove_mission_files(&self.0);
    }
}

#[test]
fn agents_in_one_process_fly_the_forest_over_iceoryx2_on_the_simulator() {
    let s = config::Scenario::forest().expect("the built-in forest");
    let n = s.mission.uavs;
    assert!(n >= 3, "the thesis forest flies a swarm");
    let mission = format!("inproc-{}", std::process::id());
    let files = MissionFiles(mission.clone());
    let shared = Arc::new(Shared {
        world: Mutex::new(World::new(&s)),
        changed: Condvar::new(),
    });
    let opts = BusOptions::iceoryx2(n);
    let flights: Vec<(anyhow::Result<()>, Vec<AgentEvent>)> = std::thread::scope(|scope| {
        let agents: Vec<_> = (0..n as u32)
            .map(|id| {
                let (s, mission, opts, shared) = (&s, &mission, &opts, shared.clone());
                scope.spawn(move || {
                    let node = Bus::open(mission, Role::Agent(id), opts).expect("a node");
                    let links = SwarmLinks::open(&node, s, id).expect("the swarm links");
                    let link = SimLink {
                        shared,
                        id: id as usize,
                    };
                    let vehicle = Vehicle::new(Box::new(link), id, false);
                    let mut events = Vec::new();
                    let mut record = |e: &AgentEvent| events.push(e.clone());
                    let flown = agent::fly(s, id, links, vehicle, &mut record, Injected::default());
                    (flown, events)
                })
            })
            .collect();
        agents
            .into_iter()
            .map(|a| a.join().expect("an agent thread"))
            .collect()
    });

    let w = shared.lock();
    let Some(End::Goal(step)) = w.end else {
        panic!("the swarm did not arrive: {:?} at {:?}", w.end, w.stamp);
    };
    assert!(
        step > 10,
        "arrived after {step} steps: the forest is longer"
    );
    let arrived_s = w.sim.time();
    assert_eq!(w.sim.collisions().len(), 0, "{:?}", w.sim.collisions());
    // The separation filter's margins, as the end-to-end flights check
    // them (centres ≥ 0.5 m at d_sep 0.6 m, bodies ≥ 0.05 m from trunks),
    // here at every physics step of the simulator.
    assert!(w.sim.min_separation() >= 0.5, "{}", w.sim.min_separation());
    assert!(
        w.sim.min_obstacle_clearance() >= 0.05,
        "{}",
        w.sim.min_obstacle_clearance()
    );
    drop(w);

    for (id, (flown, events)) in flights.iter().enumerate() {
        // The vehicle is gone once the swarm arrived: that ends an agent.
        let err = flown
            .as_ref()
            .expect_err("an agent ends when its vehicle does");
        assert!(
            err.downcast_ref::<SimulatorGone>().is_some(),
            "agent {id}: {err:#}"
        );
        assert!(
            matches!(events.first(), Some(AgentEvent::Ready { .. })),
            "agent {id}"
        );
        match events.last() {
            Some(AgentEvent::Exit { kind, .. }) => {
                assert_eq!(*kind, ExitKind::SimulatorGone, "agent {id}")
            }
            e => panic!("agent {id} ended with {e:?}"),
        }
        let steps: Vec<_> = events
            .iter()
            .filter_map(|e| match e {
                AgentEvent::Step(r) => Some(r),
                _ => None,
            })
            .collect();
        // Every step was planned by every agent, none against its group.
        assert_eq!(steps.len() as u64, step + 1, "agent {id}");
        assert!(steps.iter().all(|r| r.disagreements == 0), "agent {id}");
    }
    // Every group flew one decision: per step, every member of a group
    // has the same members and heading as the others.
    let mut split_steps = 0;
    for k in 0..=step as usize {
        let mut groups: BTreeMap<u32, BTreeMap<u32, _>> = BTreeMap::new();
        for (id, (_, events)) in flights.iter().enumerate() {
            let r = events.iter().filter_map(step_of).nth(k).expect("a step");
            let d = (r.members.clone(), r.heading_deg.map(f64::to_bits));
            groups.entry(r.group).or_default().insert(id as u32, d);
        }
        split_steps += usize::from(groups.len() > 1);
        for (g, members) in &groups {
            let first = members.values().next();
            assert!(
                members.values().all(|d| Some(d) == first),
                "step {k}, group {g}: {members:?}"
            );
            let ids: Vec<u32> = members.keys().copied().collect();
            assert_eq!(first.map(|d| &d.0), Some(&ids), "step {k}, group {g}");
        }
    }
    eprintln!(
        "arrived at {arrived_s:.2} s after {} steps, {split_steps} of them split",
        step + 1
    );

    // Nothing of the mission is left but what its last node leaves for
    // the next (iceoryx2's management segment, the doorbells).
    let left = bus::mission_files(&mission).expect("the mission's files");
    assert!(
        left.iter().all(|p| {
            let p = p.to_string_lossy();
            p.ends_with(".global_mgmt") || p.contains(".doorbell.")
        }),
        "{left:?}"
    );
    drop(files);
    assert!(
        bus::mission_files(&mission)
            .expect("the mission's files")
            .is_empty()
    );
}

fn step_of(e: &AgentEvent) -> Option<&report::events::AgentStep> {
    match e {
        AgentEvent::Step(r) => Some(r),
        _ => None,
    }
}

/// In real time the swarm bus may lose (a starved agent's queue overflows
/// while the others go on, `agent::swarm_link::MayLose`), so the rounds
/// send again to silent live neighbours; in lockstep it loses nothing and
/// nothing is sent twice.
#[test]
fn in_real_time_the_rounds_run_as_on_a_link_that_may_lose() {
    let mission = format!("inproc-rt-{}", std::process::id());
    let files = MissionFiles(mission.clone());
    let lockstep = config::Scenario::forest().expect("the built-in forest");
    let mut realtime = lockstep.clone();
    realtime.run.mode = config::Mode::Realtime;
    let node = Bus::open(&mission, Role::Agent(0), &BusOptions::iceoryx2(2)).expect("a node");
    let lossless = SwarmLinks::open(&node, &lockstep, 0).expect("the swarm links");
    assert!(!lossless.rounds.may_lose());
    drop(lossless);
    let lossy = SwarmLinks::open(&node, &realtime, 0).expect("the swarm links");
    assert!(lossy.rounds.may_lose());
    drop((lossy, node));
    drop(files);
    assert!(
        bus::mission_files(&mission)
            .expect("the mission's files")
            .is_empty()
    );
}
