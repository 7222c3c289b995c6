//! Checks the end-to-end tests share (missions, faults, transports): a
//! safe arrival recomputed from the run's files, the decision columns of
//! steps.csv, and the survival of agents lost to faults.

use crate::Run;
use serde_json::Value;
use std::collections::BTreeSet;

/// A number of summary.json (the test fails when it is missing).
pub fn f(run: &Run, key: &str) -> f64 {
    run.summary[key]
        .as_f64()
        .unwrap_or_else(|| panic!("summary.{key} missing: {}\n{}", run.summary, run.stderr))
}

/// Goal reached, no collision, no disagreement.
pub fn assert_safe_arrival(run: &Run) {
    assert_eq!(
        run.code, 0,
        "launcher failed: {}\n{}",
        run.summary, run.stderr
    );
    assert_eq!(run.summary["outcome"], "reached_goal", "{}", run.summary);
    assert_eq!(f(run, "collisions"), 0.0, "{}", run.summary);
    assert_eq!(f(run, "disagreements"), 0.0, "{}", run.summary);
    let uavs = run.summary["uavs"].as_u64().unwrap() as usize;
    assert_eq!(run.summary["path_length_m"].as_array().unwrap().len(), uavs);
    // Recomputed from trajectory.csv and world.json: with the separation
    // filter on (the default) centres stay ≥ 0.5 m apart (d_sep 0.6 m) and
    // bodies ≥ 0.05 m from obstacles; the thesis's pipeline alone
    // (`--set safety.enabled=false`) only has to stay clear of contact.
    let m = crate::margins(&run.out);
    let filtered = run.summary["safety"]["enabled"] != false;
    let (sep, clear) = if filtered { (0.5, 0.05) } else { (0.4, 0.0) };
    assert!(m.separation >= sep, "centres {m:?} (filter {filtered})");
    assert!(m.clearance >= clear, "clearance {m:?} (filter {filtered})");
    // No hyperplane dropped at a union's row cap: none in any agent's step
    // record, and the summary says so.
    let steps = std::fs::read_to_string(run.out.join("agent_steps.jsonl")).unwrap();
    let capped = steps
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|r| {
            r["events"]
                .as_array()
                .unwrap()
                .iter()
                .any(|e| e["kind"] == "union_rows_dropped")
        })
        .count();
    assert_eq!(capped, 0);
    assert_eq!(run.summary["union_rows_dropped"], 0, "{}", run.summary);
    assert_flown_decisions_agree(run);
}

/// The goal reached without contact and nobody dropped, the margins
/// recomputed from trajectory.csv and world.json (centres ≥ 0.5 m, bodies
/// ≥ 0.05 m from obstacles, as for every filtered flight), where a fault
/// may make members disagree: every decision flown was the same on every
/// member that flew it, a disagreement was held
/// ([`assert_flown_decisions_agree`]).
pub fn assert_arrival_without_loss(run: &Run) {
    let s = &run.summary;
    assert_eq!(run.code, 0, "{s}\n{}", run.stderr);
    assert_eq!(s["outcome"], "reached_goal", "{s}");
    assert_eq!(s["agents_lost"], serde_json::json!([]), "{s}");
    assert_eq!(s["collisions"], 0, "{s}");
    let m = crate::margins(&run.out);
    assert!(m.separation >= 0.5 && m.clearance >= 0.05, "{m:?}");
    assert_flown_decisions_agree(run);
}

/// Decision columns of steps.csv (everything but the timing).
pub fn decisions(run: &Run) -> Vec<Vec<String>> {
    const KEYS: [&str; 12] = [
        "step",
        "group",
        "members",
        "split",
        "heading_deg",
        "waypoint_x",
        "waypoint_y",
        "waypoint_z",
        "size",
        "rotation",
        "shape",
        "hyperplanes",
    ];
    run.steps()
        .iter()
        .map(|r| KEYS.iter().map(|k| r[*k].clone()).collect())
        .collect()
}

/// `comms.peer_timeout_ms` of the fault tests' scenarios (the default).
pub const PEER_TIMEOUT_MS: f64 = 1000.0;
/// Sanity bound on fault → drop wall time: the launcher's own deadline
/// for agents to notice a loss (3 × peer timeout + 2 s); a drop later
/// than that means detection is broken, not that the machine is busy.
pub const DROP_SANITY_MS: f64 = 3.0 * PEER_TIMEOUT_MS + 2000.0;

/// Every agent step record (agent_steps.jsonl).
pub fn agent_steps(run: &Run) -> Vec<Value> {
    std::fs::read_to_string(run.out.join("agent_steps.jsonl"))
        .expect("agent_steps.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).expect("json line"))
        .collect()
}

/// The agent ids of a step event of `kind` (`{"kind": "lost", "agents":
/// [1, 3], …}`: the agreed drop); none for an event of another kind.
pub fn event_ids(event: &Value, kind: &str) -> Vec<u32> {
    if event["kind"] != kind {
        return Vec::new();
    }
    event["agents"]
        .as_array()
        .unwrap_or_else(|| panic!("{kind} event without agents: {event}"))
        .iter()
        .map(|v| v.as_u64().unwrap() as u32)
        .collect()
}

/// How an agent was lost: SIGKILL (its node is dead at once) or SIGSTOP
/// (alive but silent until the heartbeat deadline).
#[derive(Clone, Copy, PartialEq)]
pub enum Fault {
    /// SIGKILL.
    Kill,
    /// SIGSTOP.
    Stop,
}

/// Goal reached, no collision, no disagreement, the `lost` agents (and
/// only they) lost, each dropped by every survivor at one step, after
/// which no survivor names it as a member. A killed agent is dropped at
/// the first step it sends nothing in: after the last step it reported
/// (`L`), and at the latest at `L + 2` (it may have sent part of `L + 1`
/// before it died).
pub fn assert_survived(run: &Run, lost: &[u32], fault: Fault) {
    let s = &run.summary;
    assert_eq!(run.code, 0, "{s}\n{}", run.stderr);
    assert_eq!(s["outcome"], "reached_goal", "{s}");
    assert_eq!(s["collisions"], 0, "{s}");
    assert_eq!(s["disagreements"], 0, "{s}");
    let got: Vec<u32> = s["agents_lost"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as u32)
        .collect();
    assert_eq!(got, lost, "{s}");
    let steps = agent_steps(run);
    for loss in s["agents_lost_at"].as_array().unwrap() {
        let id = loss["id"].as_u64().unwrap() as u32;
        let dropped = loss["dropped_step"]
            .as_u64()
            .unwrap_or_else(|| panic!("agent {id} never dropped: {s}"));
        let ms = loss["fault_to_drop_ms"].as_f64().unwrap();
        assert!(
            ms <= DROP_SANITY_MS,
            "agent {id} dropped {ms} ms after the fault: {s}"
        );
        assert!(dropped >= loss["fault_step"].as_u64().unwrap());
        if fault == Fault::Kill {
            let last = steps
                .iter()
                .filter(|r| r["id"].as_u64() == Some(u64::from(id)))
                .map(|r| r["step"].as_u64().unwrap())
                .max()
                .unwrap_or(0);
            assert!(
                (last + 1..=last + 2).contains(&dropped),
                "agent {id} last reported step {last}, dropped at {dropped}: {s}"
            );
        }
        // Every survivor reports the drop at the same step …
        let reporters: BTreeSet<u64> = steps
            .iter()
            .filter(|r| {
                r["events"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|e| event_ids(e, "lost").contains(&id))
            })
            .map(|r| r["step"].as_u64().unwrap())
            .collect();
        assert_eq!(reporters, BTreeSet::from([dropped]), "agent {id}");
        // … and no one counts it as a member afterwards.
        for r in steps
            .iter()
            .filter(|r| r["step"].as_u64().unwrap() > dropped)
        {
            let members = r["members"].as_array().unwrap();
            assert!(
                !members.iter().any(|m| m.as_u64() == Some(u64::from(id))),
                "agent {id} still a member: {r}"
            );
            assert_ne!(r["id"].as_u64(), Some(u64::from(id)), "{r}");
        }
    }
}

/// A flight under `--link-faults FAULTS` (issue 15; FAULTS written as
/// `delay=…ms,jitter=…ms,loss=…%,seed=…`): messages were lost and
/// recovered by retransmission, and summary.json's counts are the sums of
/// the agents' step records.
pub fn assert_impaired(run: &Run, faults: &str) {
    assert_safe_arrival(run);
    let s = &run.summary;
    // `faults` is written in the canonical form the launcher records.
    assert_eq!(s["link_faults"], faults, "{s}");
    let steps = agent_steps(run);
    let sum = |k: &str| steps.iter().map(|r| r[k].as_u64().unwrap()).sum::<u64>();
    let (dropped, resent) = (sum("link_dropped"), sum("resent_rounds"));
    assert!(
        dropped > 0 && resent > 0,
        "dropped {dropped}, resent {resent}"
    );
    assert_eq!(s["link_dropped"], dropped, "{s}");
    assert_eq!(s["resent_rounds"], resent, "{s}");
    // Every round still completed: no live agent dropped, none missing.
    assert_eq!(s["agents_lost"], serde_json::json!([]), "{s}");
}

/// Every decision that was flown was the same on every member that flew
/// it: per step and group, the members without a `decision_hold` event
/// report the same members, heading, size, rotation and shape; and a
/// member whose own digest differed (a disagreement) held that step. So
/// a disagreement, where one happens, is never flown (issue 15: "degrade
/// safely: hold").
pub fn assert_flown_decisions_agree(run: &Run) {
    let mut flown: std::collections::BTreeMap<(u64, u64), (u64, String)> = Default::default();
    for r in agent_steps(run) {
        let held = r["events"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e["kind"] == "decision_hold");
        if r["disagreements"].as_u64().unwrap() > 0 {
            assert!(held, "a disagreement flown: {r}");
        }
        if held {
            continue;
        }
        let key = (r["step"].as_u64().unwrap(), r["group"].as_u64().unwrap());
        let decision = format!(
            "{} {} {} {} {}",
            r["members"], r["heading_deg"], r["size"], r["rotation"], r["shape"]
        );
        let id = r["id"].as_u64().unwrap();
        if let Some((other, d)) = flown.get(&key) {
            assert_eq!(
                d, &decision,
                "step {} group {}: agent {other} and agent {id} flew different decisions",
                key.0, key.1
            );
        } else {
            flown.insert(key, (id, decision));
        }
    }
}

/// Agent `id` was stopped (SIGSTOP) and continued 2 s later: the swarm
/// dropped it after the heartbeat deadline, not before; it resumed before
/// the goal, noticed, and left "kept out"; its envelopes for old steps
/// were dropped by the others.
pub fn assert_stopped_and_kept_out(run: &Run, id: u32) {
    assert_survived(run, &[id], Fault::Stop);
    let loss = &run.summary["agents_lost_at"][0];
    let ms = loss["fault_to_drop_ms"].as_f64().unwrap();
    assert!(ms >= PEER_TIMEOUT_MS * 0.9, "dropped after {ms} ms");
    // Stopped early, so that the 2 s end well before the goal.
    assert!(
        run.stderr.contains(&format!("fault: continue agent-{id}")),
        "the mission ended before the SIGCONT: {}",
        run.stderr
    );
    let log = std::fs::read_to_string(run.out.join(format!("logs/agent-{id}.log"))).unwrap();
    assert!(log.contains("kept out"), "{log}");
    // (When it exits relative to the drop is a race: it may notice its
    // SIGCONT and leave before the others' drop step, or after the goal.)
    assert!(run.summary["rejected_messages"]["Stale"].as_u64().unwrap() > 0);
}
