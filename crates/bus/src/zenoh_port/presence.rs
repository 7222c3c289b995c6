//! Liveness over Zenoh: every process of a mission declares one
//! liveliness token `fc/<mission>/node/<role>/<pid>` for as long as its
//! session lives, and every session keeps the mission's tokens it has seen
//! (a liveliness subscriber with history, so tokens declared before it
//! count too).
//!
//! A token withdrawn — the process exited or was SIGKILLed, and its links
//! closed with it — turns its node [`NodeLiveness::Dead`] at once, as an
//! iceoryx2 node of a killed process is; a hung process keeps its token
//! (its links stay up), which the protocol's heartbeat deadline catches.

use std::collections::BTreeMap;
use std::sync::Mutex;

use zenoh::sample::SampleKind;

use crate::liveness::{NodeInfo, NodeLiveness};
use crate::role::Role;

/// The mission's liveliness tokens one session has seen.
#[derive(Debug)]
pub struct ZenohPresence {
    /// `fc/<mission>/node/` (the prefix of every token).
    prefix: String,
    /// `<role>/<pid>` → alive (token present) or dead (withdrawn).
    nodes: Mutex<BTreeMap<String, NodeLiveness>>,
}

impl ZenohPresence {
    pub(crate) fn new(prefix: String) -> Self {
        Self {
            prefix,
            nodes: Mutex::new(BTreeMap::new()),
        }
    }

    /// Records a liveliness sample (a token appeared or was withdrawn).
    pub(crate) fn update(&self, key: &str, kind: SampleKind) {
        let Some(tail) = key.strip_prefix(&self.prefix) else {
            return;
        };
        let state = match kind {
            SampleKind::Put => NodeLiveness::Alive,
            SampleKind::Delete => NodeLiveness::Dead,
        };
        if let Ok(mut nodes) = self.nodes.lock() {
            nodes.insert(tail.to_owned(), state);
        }
    }

    /// Every node seen, with its role and pid parsed from the token.
    pub fn list(&self) -> Vec<NodeInfo> {
        let Ok(nodes) = self.nodes.lock() else {
            return Vec::new();
        };
        nodes
            .iter()
            .map(|(tail, &state)| {
                let (role, pid) = parse_tail(tail);
                NodeInfo { role, pid, state }
            })
            .collect()
    }
}

/// The token key tail of a process: `<role>/<pid>`.
pub(crate) fn token_tail(role: &Role, pid: u32) -> String {
    format!("{}/{pid}", role.node_name())
}

/// `<role>/<pid>` back into its parts (`None` for what does not parse).
fn parse_tail(tail: &str) -> (Option<Role>, Option<i32>) {
    match tail.rsplit_once('/') {
        Some((role, pid)) => (role.parse().ok(), pid.parse().ok()),
        None => (tail.parse().ok(), None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_appear_and_die() {
        let p = ZenohPresence::new("fc/m/node/".into());
        p.update("fc/m/node/agent-3/41", SampleKind::Put);
        p.update("fc/m/node/worldsim/40", SampleKind::Put);
        p.update("fc/other/node/agent-1/7", SampleKind::Put);
        let mut l = p.list();
        l.sort_by_key(|n| n.pid);
        assert_eq!(l.len(), 2, "{l:?}");
        assert_eq!(l[0].role, Some(Role::Worldsim));
        assert_eq!(l[1].role, Some(Role::Agent(3)));
        assert_eq!(l[1].pid, Some(41));
        assert!(l.iter().all(|n| n.state == NodeLiveness::Alive));
        p.update("fc/m/node/agent-3/41", SampleKind::Delete);
        let dead: Vec<_> = p
            .list()
            .into_iter()
            .filter(|n| n.state == NodeLiveness::Dead)
            .collect();
        assert_eq!(dead.len(), 1);
        assert_eq!(dead[0].role, Some(Role::Agent(3)));
        assert_eq!(token_tail(&Role::Agent(3), 41), "agent-3/41");
    }

    #[test]
    fn only_a_withdrawn_token_is_a_dead_agent() {
        let p = std::sync::Arc::new(ZenohPresence::new("fc/m/node/".into()));
        p.update("fc/m/node/agent-0/10", SampleKind::Put);
        p.update("fc/m/node/agent-1/11", SampleKind::Put);
        p.update("fc/m/node/agent-1/11", SampleKind::Delete);
        let presence = crate::transport::Presence::Zenoh(p);
        let ids = [0, 1, 2].into_iter().collect();
        // 2 was never seen (its link may still be coming up): not dead.
        let alive = presence.alive_agents(&ids).unwrap();
        assert_eq!(alive, [0, 2].into_iter().collect());
    }
}
