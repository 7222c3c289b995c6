//! The vehicle link: the agent's seam to its UAV (worldsim over the
//! mission's transport today; a MAVLink autopilot later). State and scan
//! in, setpoints out.

use anyhow::{Result, anyhow};
use bus::liveness::{NodeLiveness, Role as NodeRole};
use bus::signals::stop_requested;
use bus::world::{CommandMsg, SenseMsg};
use bus::{Bus, CommandSink, Presence, SenseSource};
use std::time::{Duration, Instant};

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

/// One UAV's vehicle link over the mission's worldsim services.
pub struct Vehicle {
    sense: Box<dyn SenseSource>,
    cmd: Box<dyn CommandSink>,
    presence: Presence,
    id: u32,
}

impl Vehicle {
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
            id,
        })
    }

    fn worldsim_alive(&self) -> bool {
        self.presence
            .list_nodes()
            .map(|nodes| {
                nodes
                    .iter()
                    .any(|n| n.role == Some(NodeRole::Worldsim) && n.state == NodeLiveness::Alive)
            })
            .unwrap_or(false)
    }

    /// The state of `(step, tick)`, or why there is none. Each `budget`
    /// without one, the simulator's node is checked: not alive is an error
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
                .sense
                .recv(Duration::from_millis(50).min(budget))
                .map_err(|e| anyhow!("sense: {e}"))?
            {
                Some(m) if (m.step, m.tick) == (step, tick) => return Ok(Sensed::Msg(m)),
                Some(m) if (m.step, m.tick) > (step, tick) => return Ok(Sensed::Behind(m.step)),
                Some(_) => {}
                None if since.elapsed() >= budget => {
                    if !self.worldsim_alive() {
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
    pub fn send(&self, cmd: &CommandMsg) -> Result<()> {
        self.cmd
            .send(cmd)
            .map_err(|e| anyhow!("cmd/{}: {e}", self.id))
    }
}

/// The simulator ended (or died): no sense message within the budget and
/// no live worldsim node. Typed, so that the agent's exit says so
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
            "the simulator is gone (no sense message for step {} tick {} within {} ms and no live worldsim node)",
            self.step, self.tick, self.budget_ms
        )
    }
}

impl std::error::Error for SimulatorGone {}
