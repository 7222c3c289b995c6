//! The mission's child processes: spawned with tokio, stdout lines
//! forwarded to one channel, stderr to a log file per child, and always
//! terminated and reaped (SIGTERM, then SIGKILL after a grace period;
//! `kill_on_drop` covers every other exit path).

use anyhow::{Context, Result};
use std::path::Path;
use std::process::Stdio;
use std::time::Duration;
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::{Child, Command};
use tokio::sync::mpsc;

/// Who a line or an exit came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Role {
    /// The simulator.
    World,
    /// Agent with this id.
    Agent(u32),
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Role::World => write!(f, "worldsim"),
            Role::Agent(i) => write!(f, "agent-{i}"),
        }
    }
}

/// Something a child did.
#[derive(Debug)]
pub enum ChildMsg {
    /// One stdout line.
    Line(Role, String),
    /// The child's stdout closed (it exited or is exiting).
    Closed(Role),
}

/// The running children of one mission.
pub struct Children {
    procs: Vec<(Role, Child)>,
    tx: mpsc::UnboundedSender<ChildMsg>,
    world_tx: Option<mpsc::UnboundedSender<ChildMsg>>,
}

impl Children {
    /// An empty set whose children will report on `tx`.
    pub fn new(tx: mpsc::UnboundedSender<ChildMsg>) -> Self {
        Self {
            procs: Vec::new(),
            tx,
            world_tx: None,
        }
    }

    /// The simulator's lines go to `tx` instead (a channel of their own,
    /// so the supervisor reads them ahead of a backlog of agent lines and
    /// injects step-timed faults on time).
    pub fn world_channel(&mut self, tx: mpsc::UnboundedSender<ChildMsg>) {
        self.world_tx = Some(tx);
    }

    /// Spawns `program args…` as `role`, stderr to `log`.
    pub fn spawn(&mut self, role: Role, program: &Path, args: &[String], log: &Path) -> Result<()> {
        let log =
            std::fs::File::create(log).with_context(|| format!("creating {}", log.display()))?;
        let mut child = Command::new(program)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::from(log))
            .kill_on_drop(true)
            .spawn()
            .with_context(|| format!("starting {role} ({})", program.display()))?;
        let stdout = child.stdout.take().context("child stdout")?;
        let tx = match (&self.world_tx, role) {
            (Some(w), Role::World) => w.clone(),
            _ => self.tx.clone(),
        };
        tokio::spawn(async move {
            let mut lines = BufReader::new(stdout).lines();
            while let Ok(Some(line)) = lines.next_line().await {
                if tx.send(ChildMsg::Line(role, line)).is_err() {
                    return;
                }
            }
            let _ = tx.send(ChildMsg::Closed(role));
        });
        self.procs.push((role, child));
        Ok(())
    }

    /// Roles whose process has exited (reaped here), with their status text.
    /// Children not yet reaped.
    pub fn running(&self) -> usize {
        self.procs.len()
    }

    pub fn reap_exited(&mut self) -> Vec<(Role, String)> {
        let mut gone = Vec::new();
        self.procs
            .retain_mut(|(role, child)| match child.try_wait() {
                Ok(Some(status)) => {
                    gone.push((*role, status.to_string()));
                    false
                }
                _ => true,
            });
        gone
    }

    /// The pid of the child `role` while it runs (not yet reaped).
    pub fn pid(&self, role: Role) -> Option<u32> {
        self.procs
            .iter()
            .find(|(r, _)| *r == role)
            .and_then(|(_, child)| child.id())
    }

    /// Sends `signal` to the child `role` if it is running; false when it
    /// is not (already exited or never started).
    pub fn signal(&self, role: Role, signal: i32) -> bool {
        for (r, child) in &self.procs {
            if *r == role
                && let Some(pid) = child.id()
            {
                // SAFETY: kill(2) with a pid we spawned and have not reaped
                // yet (tokio's `id()` is `None` once the child is reaped).
                return unsafe { libc::kill(pid as i32, signal) } == 0;
            }
        }
        false
    }

    /// Terminates every child matching `which` (SIGTERM, then SIGKILL after
    /// `grace`) and reaps them.
    pub async fn stop(&mut self, which: impl Fn(Role) -> bool, grace: Duration) {
        for (role, child) in &self.procs {
            if which(*role)
                && let Some(pid) = child.id()
            {
                // SAFETY: kill(2) with a pid we spawned and have not reaped
                // yet (`id()` is `None` once it is). SIGCONT too: a stopped child (fault injection) would
                // hold SIGTERM pending until the grace period ends. SIGTERM
                // first, so that an agent that sees the SIGCONT also sees the
                // stop request and does not take itself for a resumed,
                // kept-out agent (pending signals are delivered lowest
                // number first).
                unsafe {
                    libc::kill(pid as i32, libc::SIGTERM);
                    libc::kill(pid as i32, libc::SIGCONT);
                }
            }
        }
        let deadline = tokio::time::Instant::now() + grace;
        for (role, child) in self.procs.iter_mut() {
            if !which(*role) {
                continue;
            }
            if tokio::time::timeout_at(deadline, child.wait())
                .await
                .is_err()
            {
                let _ = child.start_kill();
                let _ = child.wait().await;
            }
        }
        self.procs.retain(|(role, _)| !which(*role));
    }

    /// Waits until every child matching `which` has exited on its own, at
    /// most `limit`; true when they all did.
    pub async fn wait_exit(&mut self, which: impl Fn(Role) -> bool, limit: Duration) -> bool {
        let deadline = tokio::time::Instant::now() + limit;
        for (role, child) in self.procs.iter_mut() {
            if which(*role)
                && tokio::time::timeout_at(deadline, child.wait())
                    .await
                    .is_err()
            {
                return false;
            }
        }
        true
    }

    /// Stops everything: agents first, then the simulator (so that it can
    /// write its final statistics).
    pub async fn stop_all(&mut self, grace: Duration) {
        self.stop(|r| matches!(r, Role::Agent(_)), grace).await;
        self.stop(|r| r == Role::World, grace).await;
    }
}
