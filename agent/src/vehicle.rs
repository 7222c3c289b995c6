//! The vehicle link: the agent's seam to its UAV (worldsim over the
//! mission's transport today; a MAVLink autopilot later). State and scan
//! in, setpoints out.
//!
//! [`VehicleLink`] is the seam: a stream of [`SenseMsg`] states, a sink of
//! [`CommandMsg`] setpoints and whether the vehicle is still there.
//! [`WorldsimLink`] is its adapter to worldsim's `sense/<id>` and
//! `cmd/<id>` services; an in-process simulation (`agent/tests`) is
//! another. [`Vehicle`] holds what every link shares: waiting for the
//! state of a stamp, catching up in real time, the scan of a late state.

use anyhow::{Result, anyhow};
use bus::liveness::{NodeLiveness, Role as NodeRole};
use bus::signals::stop_requested;
use bus::world::{CommandMsg, SenseMsg};
use bus::{Bus, CommandSink, Presence, RecvError, SendError, SenseSource};
use std::time::{Duration, Instant};

/// One UAV's link to its vehicle (DESIGN §3: state and scan in, setpoints
/// out).
pub trait VehicleLink {
    /// The next state of this UAV, or `None` after `timeout`.
    fn recv(&mut self, timeout: Duration) -> Result<Option<SenseMsg>, RecvError>;
    /// Sends a setpoint.
    fn send(&mut self, cmd: &CommandMsg) -> Result<(), SendError>;
    /// Whether the vehicle (its simulator, its autopilot) is still there;
    /// asked only after a state has been awaited for a whole budget.
    fn present(&self) -> bool;
}

/// [`VehicleLink`] over worldsim's services on the mission's transport.
pub struct WorldsimLink {
    sense: Box<dyn SenseSource>,
    cmd: Box<dyn CommandSink>,
    presence: Presence,
}

impl WorldsimLink {
    /// Opens `sense/<id>` and `cmd/<id>` on `node`.
    pub fn open(node: &Bus, id: u32) -> Result<Self> {
        Ok(Self {
            sense: node
                .sense_source(id)
                .map_err(|e| anyhow!("opening sense/{id}: {e}"))?,
            cmd: node
                .command_sink(id)
                .map_err(|e| anyhow!("opening cmd/{id}: {e}"))?,
            presence: node.presence(),
        })
    }
}

impl VehicleLink for WorldsimLink {
    fn recv(&mut self, timeout: Duration) -> Result<Option<SenseMsg>, RecvError> {
        self.sense.recv(timeout)
    }

    fn send(&mut self, cmd: &CommandMsg) -> Result<(), SendError> {
        self.cmd.send(cmd)
    }

    /// worldsim's node is alive.
    fn present(&self) -> bool {
        self.presence
            .list_nodes()
            .map(|nodes| {
                nodes
                    .iter()
                    .any(|n| n.role == Some(NodeRole::Worldsim) && n.state == NodeLiveness::Alive)
            })
            .unwrap_or(false)
    }
}

/// What [`Vehicle::state`] got.
pub enum Sensed {
    /// The state of the expected (step, tick).
    Msg(SenseMsg),
    /// SIGTERM / SIGINT.
    Stopped,
    /// The simulator is at a later step: this agent was left behind (it
    /// hung) and the swarm went on without it.
    Behind(u64),
}

/// A state's stamp: (planning step, setpoint period) in the simulator's
/// numbering.
pub type Stamp = (u64, u32);

/// One UAV's vehicle: its [`VehicleLink`] and the stamps it waits for.
pub struct Vehicle {
    link: Box<dyn VehicleLink>,
    id: u32,
    /// Real time (`run.mode = "realtime"`): the simulator does not wait,
    /// so a late agent skips to the newest state instead of leaving.
    catch_up: bool,
    /// The latest scan seen and the stamp of its state (catch-up only): a
    /// planning step whose newest state is not a scan tick plans on it.
    scan: Option<(Stamp, Vec<[f32; 3]>)>,
}

impl Vehicle {
    /// UAV `id` over `link`; `catch_up` for a vehicle that runs on the
    /// wall clock ([`Vehicle::state`]).
    pub fn new(link: Box<dyn VehicleLink>, id: u32, catch_up: bool) -> Self {
        Self {
            link,
            id,
            catch_up,
            scan: None,
        }
    }

    /// Whether a late state is skipped to the newest ([`Vehicle::state`]).
    pub fn catches_up(&self) -> bool {
        self.catch_up
    }

    /// The newest of `m` and every state already queued after it (the
    /// queued ones are skipped); every scan passed on the way is kept.
    fn newest(&mut self, mut m: SenseMsg) -> Result<SenseMsg> {
        loop {
            if m.tick == 0 {
                self.scan = Some(((m.step, m.tick), m.scan.clone()));
            }
            match self
                .link
                .recv(Duration::ZERO)
                .map_err(|e| anyhow!("sense: {e}"))?
            {
                Some(n) if (n.step, n.tick) > (m.step, m.tick) => m = n,
                Some(_) => {}
                None => return Ok(m),
            }
        }
    }

    /// `m` with the latest scan seen, and the stamp of the state that scan
    /// belongs to: `m`'s own for a scan tick (tick 0). A caught-up state
    /// of a later tick plans on the scan of its step (or an earlier one):
    /// the obstacles are static and the scan is in the world frame.
    pub fn with_scan(&self, mut m: SenseMsg) -> (SenseMsg, Stamp) {
        if m.tick == 0 {
            let at = (m.step, m.tick);
            return (m, at);
        }
        match &self.scan {
            Some((at, scan)) => {
                m.scan = scan.clone();
                (m, *at)
            }
            None => {
                let at = (m.step, m.tick);
                (m, at)
            }
        }
    }

    /// The state of `(step, tick)`, or why there is none. In catch-up mode
    /// `(step, tick)` is the earliest stamp wanted: a later state is
    /// taken (the newest queued, [`Vehicle::newest`]) and the ticks in
    /// between are skipped, as an autopilot link drops stale telemetry;
    /// otherwise (lockstep) a later state means the simulator went on
    /// without this agent ([`Sensed::Behind`]). Each `budget`
    /// without one, the link is asked whether the vehicle is still there
    /// ([`VehicleLink::present`], worldsim's node): not there is an error
    /// (the mission cannot go on), alive means keep waiting (lockstep
    /// worldsim may be waiting for a late agent). `idle` runs every
    /// `idle.0` of waiting (the agent sends its last round message again:
    /// a neighbour may still wait for it, and lockstep worldsim waits for
    /// that neighbour, issue 16).
    pub fn state(
        &mut self,
        (step, tick): (u64, u32),
        budget: Duration,
        idle: (Duration, &mut dyn FnMut() -> Result<()>),
    ) -> Result<Sensed> {
        let (mut every, action) = idle;
        let mut since = Instant::now();
        let mut idle_since = Instant::now();
        let cap = every.saturating_mul(16);
        loop {
            if idle_since.elapsed() >= every {
                action()?;
                idle_since = Instant::now();
                // Backing off, as the rounds do.
                every = every.saturating_mul(2).min(cap);
            }
            if stop_requested() {
                return Ok(Sensed::Stopped);
            }
            match self
                .link
                .recv(Duration::from_millis(50).min(budget))
                .map_err(|e| anyhow!("sense: {e}"))?
            {
                Some(m) if (m.step, m.tick) == (step, tick) && !self.catch_up => {
                    return Ok(Sensed::Msg(m));
                }
                Some(m) if (m.step, m.tick) >= (step, tick) && self.catch_up => {
                    return Ok(Sensed::Msg(self.newest(m)?));
                }
                Some(m) if (m.step, m.tick) > (step, tick) => return Ok(Sensed::Behind(m.step)),
                Some(_) => {}
                None if since.elapsed() >= budget => {
                    if !self.link.present() {
                        return Err(SimulatorGone {
                            step,
                            tick,
                            budget_ms: budget.as_millis(),
                        }
                        .into());
                    }
                    since = Instant::now();
                }
                None => {}
            }
        }
    }

    /// Sends a setpoint.
    pub fn send(&mut self, cmd: &CommandMsg) -> Result<()> {
        self.link
            .send(cmd)
            .map_err(|e| anyhow!("cmd/{}: {e}", self.id))
    }
}

/// The simulator ended (or died): no sense message within the budget and
/// the vehicle link says it is gone (no live worldsim node). Typed, so that the agent's exit says so
/// (`ExitKind::SimulatorGone`): for agents started apart from their
/// simulator (`launcher run --only`) it is how a mission ends.
#[derive(Debug)]
pub struct SimulatorGone {
    step: u64,
    tick: u32,
    budget_ms: u128,
}

impl std::fmt::Display for SimulatorGone {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the simulator is gone (no sense message for step {} tick {} within {} ms and the vehicle is not present: no live worldsim node)",
            self.step, self.tick, self.budget_ms
        )
    }
}

impl std::error::Error for SimulatorGone {}
