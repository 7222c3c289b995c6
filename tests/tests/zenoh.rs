//! The Zenoh transport end to end (issue 15; built with `--features
//! swarm-tests/zenoh`, which also puts Zenoh into the binaries): the real
//! launcher flies the forest over Zenoh and over iceoryx2, and the two
//! flights must take the very same decisions; an agent killed over Zenoh
//! must be dropped as on iceoryx2; hostile bytes on the Zenoh swarm bus
//! are dropped and counted. The harness checks that no process and no
//! file of any mission is left behind.
//!
//! Over Zenoh the launcher gives every process its own loopback endpoint
//! (worldsim listens, the agents connect to it and to each other) and
//! multicast scouting is off, so these missions cannot meet another test's.

use swarm_tests::checks::{Fault, assert_safe_arrival, assert_survived, decisions, f};
use swarm_tests::{Run, launch};

const FOREST: &str = "configs/forest.toml";

/// The steps.csv columns the brief of issue 15 names (a transport must not
/// change a single one), with the step and group they belong to.
fn decision_columns(run: &Run) -> Vec<Vec<String>> {
    const KEYS: [&str; 8] = [
        "step",
        "group",
        "members",
        "split",
        "heading_deg",
        "size",
        "rotation",
        "shape",
    ];
    run.steps()
        .iter()
        .map(|r| KEYS.iter().map(|k| r[*k].clone()).collect())
        .collect()
}

#[test]
fn forest_over_zenoh_takes_the_decisions_of_iceoryx2() {
    let zenoh = launch("zforest", FOREST, &["--transport", "zenoh", "--no-mcap"]);
    let iox = launch(
        "ziforest",
        FOREST,
        &["--transport", "iceoryx2", "--no-mcap"],
    );
    assert_safe_arrival(&zenoh);
    assert_safe_arrival(&iox);
    assert!(f(&zenoh, "splits") >= 1.0, "{}", zenoh.summary);
    assert!(f(&zenoh, "merges") >= 1.0, "{}", zenoh.summary);
    let (a, b) = (decision_columns(&zenoh), decision_columns(&iox));
    assert!(a.len() > 60, "only {} rows over Zenoh", a.len());
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(x, y, "steps.csv row {i}: Zenoh ≠ iceoryx2");
    }
    assert_eq!(
        a.len(),
        b.len(),
        "rows: Zenoh {} ≠ iceoryx2 {}",
        a.len(),
        b.len()
    );
    // Lockstep with every message delivered: the waypoints and hyperplane
    // counts agree too.
    assert_eq!(decisions(&zenoh), decisions(&iox));
}

#[test]
fn forest_over_zenoh_drops_a_killed_agent_within_one_step() {
    let run = launch(
        "zkill",
        FOREST,
        &["--transport", "zenoh", "--kill", "1@step:5", "--no-mcap"],
    );
    assert_survived(&run, &[1], Fault::Kill);
    assert_eq!(run.summary["faults"][0]["step"], 5);
}

/// A foreign session floods the Zenoh swarm bus with every kind of
/// hostile message: the mission completes, and the agents count what
/// they dropped per reason, as on iceoryx2 (tests/faults.rs). The forest,
/// not the three-UAV scenario: the flood's session needs a moment to
/// link to every process, and the three UAVs arrive within a second.
#[test]
fn garbage_flood_over_zenoh_is_dropped_and_counted() {
    let run = launch(
        "zflood",
        FOREST,
        &["--transport", "zenoh", "--flood", "2000", "--no-mcap"],
    );
    let s = &run.summary;
    assert_eq!(run.code, 0, "{s}\n{}", run.stderr);
    assert_eq!(s["outcome"], "reached_goal");
    assert_eq!(s["collisions"], 0);
    assert_eq!(s["disagreements"], 0);
    assert_eq!(s["agents_lost"], serde_json::json!([]));
    let sent: std::collections::BTreeMap<String, u64> =
        serde_json::from_value(s["injected_messages"].clone()).unwrap();
    assert!(sent.values().sum::<u64>() > 200, "{sent:?}");
    let rej = &s["rejected_messages"];
    for reason in ["decode", "version", "mission"] {
        assert!(rej[reason].as_u64().unwrap_or(0) > 0, "{reason}: {rej}");
    }
}
