//! `launcher run --transport zenoh --netns` (issue 15): hosts simulated on
//! one machine. worldsim and every agent run in a Linux network namespace
//! of their own, each joined by a veth pair to one bridge that lives in a
//! hub namespace of the mission — nothing is created in the host's own
//! namespace, so all traffic stays inside the mission's namespaces and two
//! missions can use the same addresses.
//!
//! | namespace | interface | address |
//! |---|---|---|
//! | `fc-<mission>-hub` | bridge `br0`, veth `v0` … `v<n>` | — |
//! | `fc-<mission>-w` (worldsim) | `eth0` | `10.77.0.1/24` |
//! | `fc-<mission>-a<i>` (agent `i`) | `eth0` | `10.77.0.<i + 2>/24` |
//!
//! Every process listens on port [`PORT`] of its address. The namespaces
//! are deleted when [`Netns`] is dropped (every exit path of `launcher
//! run`, Ctrl-C included: it ends the mission normally), which destroys
//! their veth ends and the bridge with them; a run killed before it could
//! clean up leaves them behind, and the next run of the same mission id
//! deletes them first ([`remove_stale`]). Needs root (`ip netns add`).

use anyhow::{Context, Result, bail};
use std::process::Command;

/// The Zenoh port every process listens on inside its namespace.
pub const PORT: u16 = 7447;

/// Most processes a mission's /24 holds (worldsim and 252 agents).
const MAX_PROCESSES: usize = 253;

/// The namespaces of one mission, deleted on drop.
pub struct Netns {
    mission: String,
    /// Namespaces created so far (hub first), deleted in reverse.
    created: Vec<String>,
}

/// Runs `ip args…`; an error names the command and `ip`'s message.
fn ip(args: &[&str]) -> Result<()> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .with_context(|| format!("running ip {}", args.join(" ")))?;
    if !out.status.success() {
        bail!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok(())
}

/// The hub namespace of `mission`.
fn hub(mission: &str) -> String {
    format!("fc-{mission}-hub")
}

/// The namespace of worldsim (`None`) or of agent `id`.
pub fn namespace(mission: &str, id: Option<u32>) -> String {
    match id {
        None => format!("fc-{mission}-w"),
        Some(i) => format!("fc-{mission}-a{i}"),
    }
}

/// The network namespaces of `mission` that exist now (`ip netns list`).
pub fn existing(mission: &str) -> Vec<String> {
    let prefix = format!("fc-{mission}-");
    let Ok(out) = Command::new("ip").args(["netns", "list"]).output() else {
        return Vec::new();
    };
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|name| {
            name.strip_prefix(&prefix)
                .is_some_and(|t| t == "hub" || t == "w" || t.starts_with('a'))
        })
        .map(str::to_string)
        .collect()
}

/// Deletes the namespaces a killed run of `mission` left behind; returns
/// how many.
pub fn remove_stale(mission: &str) -> usize {
    existing(mission)
        .iter()
        .filter(|ns| ip(&["netns", "delete", ns]).is_ok())
        .count()
}

impl Netns {
    /// Creates the hub with its bridge and one namespace per process
    /// (worldsim and `agents` agents), each with `eth0` on the bridge.
    /// Refuses without root, and for more processes than a /24 holds.
    pub fn create(mission: &str, agents: usize) -> Result<Self> {
        crate::privilege::require_root("--netns", crate::privilege::NETNS)?;
        if agents + 1 > MAX_PROCESSES {
            bail!("--netns: at most {} agents", MAX_PROCESSES - 1);
        }
        let stale = remove_stale(mission);
        if stale > 0 {
            eprintln!(
                "launcher: removed {stale} network namespaces of an earlier run of {mission}"
            );
        }
        let mut me = Self {
            mission: mission.to_string(),
            created: Vec::new(),
        };
        let hub = hub(mission);
        ip(&["netns", "add", &hub])?;
        me.created.push(hub.clone());
        ip(&["-n", &hub, "link", "set", "lo", "up"])?;
        ip(&["-n", &hub, "link", "add", "br0", "type", "bridge"])?;
        ip(&["-n", &hub, "link", "set", "br0", "up"])?;
        for k in 0..=agents {
            let id = k.checked_sub(1).map(|i| i as u32);
            let ns = namespace(mission, id);
            ip(&["netns", "add", &ns])?;
            me.created.push(ns.clone());
            let veth = format!("v{k}");
            ip(&[
                "-n", &hub, "link", "add", &veth, "type", "veth", "peer", "name", "eth0", "netns",
                &ns,
            ])?;
            ip(&["-n", &hub, "link", "set", &veth, "master", "br0", "up"])?;
            let addr = format!("{}/24", address(id));
            ip(&["-n", &ns, "addr", "add", &addr, "dev", "eth0"])?;
            ip(&["-n", &ns, "link", "set", "eth0", "up"])?;
            ip(&["-n", &ns, "link", "set", "lo", "up"])?;
        }
        Ok(me)
    }

    /// The namespace worldsim (`None`) or agent `id` runs in.
    pub fn namespace(&self, id: Option<u32>) -> String {
        namespace(&self.mission, id)
    }

    /// The Zenoh endpoint worldsim (`None`) or agent `id` listens on.
    pub fn endpoint(&self, id: Option<u32>) -> String {
        format!("tcp/{}:{PORT}", address(id))
    }
}

/// The address of worldsim (`None`) or agent `id` in the mission's /24.
fn address(id: Option<u32>) -> String {
    format!("10.77.0.{}", id.map_or(1, |i| i + 2))
}

impl Drop for Netns {
    fn drop(&mut self) {
        for ns in self.created.iter().rev() {
            if let Err(e) = ip(&["netns", "delete", ns]) {
                eprintln!("launcher: {e}");
            }
        }
    }
}
