//! Faults end to end (issue 5): agents killed or stopped mid-flight, a
//! dead simulator, hostile bytes on the swarm bus, concurrent missions and
//! a duplicate mission id. Every test runs the real launcher; the harness
//! checks that no process and no iceoryx2 file of the mission is left.
//!
//! Expected values: a killed agent must be dropped by every survivor at
//! the same step (the agreed-membership rule), at the first step it sends
//! nothing in (its node is `Dead` at once), so at most two steps after the
//! last step it reported; a stopped one once silent for
//! `comms.peer_timeout_ms`. The survivors must reach the goal with no
//! collision and agree on every decision after the loss (0 disagreements
//! in the digest exchange).
//!
//! Time from fault to drop is a figure (docs/faults.md, measured over 20
//! kills by `tests/configs/fault-figures.py`), not asserted here beyond a
//! sanity bound: a loaded machine stretches every step, and with it the
//! wall time to the next step boundary, without anything being wrong.

use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::io::BufReader;
use std::process::{Command, Stdio};
use swarm_tests::checks::{
    Fault, agent_steps, assert_impaired, assert_stopped_and_kept_out, assert_survived, event_ids,
};
use swarm_tests::{assert_no_leftovers, bin_dir, launch, mission_id, root};

/// Missions of this file fly one at a time (some spawn launchers
/// themselves, outside the harness's own lock).
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn turn() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

const FOREST: &str = "configs/forest.toml";
const THREE: &str = "tests/configs/faults-three.toml";
#[test]
fn forest_kill_one_at_step_5() {
    let _t = turn();
    let run = launch("kill1", FOREST, &["--kill", "1@step:5"]);
    assert_survived(&run, &[1], Fault::Kill);
    assert_eq!(run.summary["faults"][0]["step"], 5);
}

#[test]
fn forest_kill_two_at_steps_5_and_12() {
    let _t = turn();
    let run = launch(
        "kill2",
        FOREST,
        &["--kill", "1@step:5", "--kill", "3@step:12"],
    );
    assert_survived(&run, &[1, 3], Fault::Kill);
}

/// Agent 1 dies at step 5; the five survivors split 2 + 3 before step 20
/// (which three depends on when the kill lands in step 6; agent 3 is in
/// the three either way); agent 3 dies during the split, so its group
/// goes on as a pair.
#[test]
fn forest_kill_during_a_split() {
    let _t = turn();
    let run = launch(
        "killsplit",
        FOREST,
        &["--kill", "1@step:5", "--kill", "3@step:20"],
    );
    assert_survived(&run, &[1, 3], Fault::Kill);
    let rows = run.steps();
    let group_of_3 = rows
        .iter()
        .find(|r| r["step"] == "19" && r["members"].split(' ').any(|m| m == "3"))
        .expect("agent 3 at step 19");
    assert_eq!(group_of_3["split"], "1", "{group_of_3:?}");
    let trio: Vec<&str> = group_of_3["members"].split(' ').collect();
    assert_eq!(trio.len(), 3, "{group_of_3:?}");
    let pair: String = trio
        .iter()
        .filter(|m| **m != "3")
        .copied()
        .collect::<Vec<_>>()
        .join(" ");
    assert!(
        rows.iter()
            .any(|r| r["members"] == pair && r["split"] == "1"),
        "group {pair} never flew split"
    );
}

/// The forest without faults splits {0, 1, 2} + {3, 4, 5} from step 14
/// to 44. Losing the second group member by member (3, then 4, then its
/// last member 5) leaves one group: the swarm is no longer split, and the
/// three reach the goal.
#[test]
fn forest_loses_a_whole_group_member_by_member() {
    let _t = turn();
    let run = launch(
        "lastmember",
        FOREST,
        &[
            "--kill",
            "3@step:18",
            "--kill",
            "4@step:21",
            "--kill",
            "5@step:25",
        ],
    );
    assert_survived(&run, &[3, 4, 5], Fault::Kill);
    // 5 was its group's last member before it died …
    assert!(
        agent_steps(&run)
            .iter()
            .any(|r| r["id"] == 5 && r["split"] == true && r["members"] == serde_json::json!([5])),
        "agent 5 never flew alone in its group"
    );
    // … and then the swarm is one group.
    let last_drop = run.summary["agents_lost_at"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["dropped_step"].as_u64().unwrap())
        .max()
        .unwrap();
    // (The three may split again later around a trunk, as any team can.)
    let after: Vec<Value> = agent_steps(&run)
        .into_iter()
        .filter(|r| r["step"].as_u64().unwrap() == last_drop + 1)
        .collect();
    assert_eq!(after.len(), 3, "{after:?}");
    for r in &after {
        assert_eq!(r["split"], false, "{r}");
        assert_eq!(r["members"], serde_json::json!([0, 1, 2]), "{r}");
    }
}

#[test]
fn three_uavs_down_to_one() {
    let _t = turn();
    let run = launch(
        "downto1",
        THREE,
        &["--kill", "1@step:3", "--kill", "2@t:3.0"],
    );
    assert_survived(&run, &[1, 2], Fault::Kill);
    let last = agent_steps(&run).last().cloned().unwrap();
    assert_eq!(last["members"], serde_json::json!([0]));
}

/// Partition: the ring of `faults-partition.toml` (r_com keeps only the
/// hexagon's sides) is cut into {1, 2} and {4, 5} by killing 0 and 3.
/// Each side drops the other's members while they are alive (`apart`),
/// goes on as its own group(s), and nobody is left waiting: all four
/// survivors fly to the end, to separate points (each component aims at
/// its share of the start formation moved to the goal), with no
/// collision. Not asserted: the step at which each side drops the dead
/// and the other side (the sides cannot agree on it, and when a kill
/// lands in a step decides what each side has heard), and decision
/// digests during that transition.
#[test]
fn partition_each_component_goes_on() {
    let _t = turn();
    let run = launch(
        "partition",
        "tests/configs/faults-partition.toml",
        &["--kill", "0@step:3", "--kill", "3@step:3"],
    );
    let s = &run.summary;
    assert_eq!(run.code, 0, "{s}\n{}", run.stderr);
    assert_eq!(s["outcome"], "reached_goal", "{s}");
    assert_eq!(s["collisions"], 0, "{s}");
    // Only the killed ones are lost (the others kept reporting).
    assert_eq!(s["agents_lost"], serde_json::json!([0, 3]), "{s}");
    for loss in s["agents_lost_at"].as_array().unwrap() {
        assert!(loss["dropped_step"].as_u64().is_some(), "{s}");
    }
    let steps = agent_steps(&run);
    let left: BTreeSet<u64> = BTreeSet::from([1, 2]);
    let right: BTreeSet<u64> = BTreeSet::from([4, 5]);
    let last = steps
        .iter()
        .map(|r| r["step"].as_u64().unwrap())
        .max()
        .unwrap();
    for id in [1u64, 2, 4, 5] {
        let own: Vec<&Value> = steps.iter().filter(|r| r["id"] == id).collect();
        let mine = own
            .iter()
            .map(|r| r["step"].as_u64().unwrap())
            .max()
            .unwrap();
        assert!(
            mine + 1 >= last,
            "agent {id} stopped at step {mine} of {last}"
        );
        let (side, other) = if left.contains(&id) {
            (&left, &right)
        } else {
            (&right, &left)
        };
        // Once the cut has settled (the last ten steps), nobody groups
        // across it.
        for r in own
            .iter()
            .filter(|r| r["step"].as_u64().unwrap() + 10 > last)
        {
            for m in r["members"].as_array().unwrap() {
                assert!(side.contains(&m.as_u64().unwrap()), "{r}");
            }
        }
        // Every member of the other side was dropped while alive.
        let apart: BTreeSet<u64> = own
            .iter()
            .flat_map(|r| r["events"].as_array().unwrap().iter())
            .flat_map(|e| event_ids(e, "apart"))
            .map(u64::from)
            .collect();
        assert!(
            apart.is_superset(other),
            "agent {id} dropped {apart:?} alive, not all of {other:?}"
        );
    }
    // The components end apart, not on one point: their goal shares are
    // the centres of two opposite hexagon sides, 1.4·√3 = 2.42 m apart.
    let traj = std::fs::read_to_string(run.out.join("trajectory.csv")).unwrap();
    let rows: Vec<Vec<f64>> = traj
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let t_end = rows.last().unwrap()[0];
    let at = |id: f64| {
        let r = rows
            .iter()
            .find(|r| r[0] == t_end && r[1] == id)
            .expect("final row");
        (r[2], r[3])
    };
    let centre = |a: f64, b: f64| {
        let ((x1, y1), (x2, y2)) = (at(a), at(b));
        ((x1 + x2) / 2.0, (y1 + y2) / 2.0)
    };
    let ((lx, ly), (rx, ry)) = (centre(1.0, 2.0), centre(4.0, 5.0));
    let gap = ((lx - rx).powi(2) + (ly - ry).powi(2)).sqrt();
    assert!(gap >= 1.4, "components ended {gap} m apart");
}

#[test]
fn all_agents_lost_is_a_failed_mission_with_a_summary() {
    let _t = turn();
    let run = launch(
        "killall",
        THREE,
        &[
            "--kill", "0@step:3", "--kill", "1@step:3", "--kill", "2@step:3",
        ],
    );
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert_eq!(run.summary["outcome"], "all_agents_lost", "{}", run.summary);
    assert_eq!(run.summary["agents_lost"], serde_json::json!([0, 1, 2]));
}

/// Documented behaviour: a peer silent for peer_timeout_ms is dropped;
/// when it resumes it knows it was stopped (SIGCONT) or finds the
/// simulator ahead, and exits ("kept out") without commanding or
/// reporting the step it was stopped in; its UAV hovers as an obstacle.
/// The mission goes on and completes.
#[test]
fn sigstop_two_seconds_then_sigcont() {
    let _t = turn();
    let run = launch("stop2", FOREST, &["--stop", "2@step:1:for=2"]);
    assert_stopped_and_kept_out(&run, 2);
}

/// A merge one group drops (issue 16): at its first merge agent 4
/// reports a decision digest other than the one it computed
/// (`--diverge 4@merge`), so its group holds and drops the merge that
/// the other group applies. Before, each side then took the other for
/// silent and dropped it alive (`lost`, `apart`): two swarms for the rest
/// of the flight. Now the merged side checks the merge the next step:
/// the other half is absent from its round, so it undoes the merge, and
/// the other half does not merge with a group in its check. Nobody is
/// dropped, the halves' views of the groups agree again (every member a
/// member names names the same members) from two steps after the
/// one-sided merge on, they merge later, and the goal is reached without
/// contact (recomputed from the files).
#[test]
fn a_merge_one_group_drops_is_checked_and_nobody_is_dropped() {
    let _t = turn();
    let run = launch("divmerge", FOREST, &["--diverge", "4@merge", "--no-mcap"]);
    let s = &run.summary;
    swarm_tests::checks::assert_arrival_without_loss(&run);
    let steps = agent_steps(&run);
    let kinds = |r: &Value| -> Vec<String> {
        r["events"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["kind"].as_str().unwrap().to_string())
            .collect()
    };
    // The fault took: in one step agent 4's group held on differing
    // digests while the other group merged.
    let members_of = |r: &Value| -> BTreeSet<u64> {
        r["members"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect()
    };
    let one_sided = steps
        .iter()
        .filter(|r| r["id"] == 4 && kinds(r).contains(&"decision_hold".to_string()))
        .map(|r| r["step"].as_u64().unwrap())
        .find(|k| {
            steps.iter().any(|r| {
                r["step"] == *k
                    && !members_of(r).contains(&4)
                    && kinds(r).contains(&"merge".to_string())
            })
        })
        .unwrap_or_else(|| panic!("no one-sided merge: {s}"));
    for r in &steps {
        let k = kinds(r);
        assert!(
            !k.contains(&"lost".to_string()) && !k.contains(&"apart".to_string()),
            "a live agent dropped: {r}"
        );
    }
    let mut by_step: BTreeMap<u64, BTreeMap<u64, BTreeSet<u64>>> = BTreeMap::new();
    for r in &steps {
        by_step
            .entry(r["step"].as_u64().unwrap())
            .or_default()
            .insert(r["id"].as_u64().unwrap(), members_of(r));
    }
    for (k, views) in by_step.range(one_sided + 2..) {
        for (id, group) in views {
            for j in group {
                assert_eq!(
                    views.get(j),
                    Some(group),
                    "step {k}: agent {id} names {group:?}, agent {j} does not"
                );
            }
        }
    }
    // And they merged again: everyone in one group at the end.
    let last = by_step.values().next_back().unwrap();
    assert!(last.values().all(|g| g.len() == 6), "{last:?}");
}

#[test]
fn killed_simulator_is_reported_and_every_agent_notices() {
    let _t = turn();
    let run = launch("killworld", THREE, &["--kill", "worldsim@step:6"]);
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert_eq!(run.summary["outcome"], "simulator_lost", "{}", run.summary);
    // The kill follows worldsim's line for step 6; under load the lockstep
    // simulator can finish a step or two more before the signal lands
    // (9 seen beside a campaign), never fewer.
    let steps = run.summary["steps"].as_u64().unwrap();
    assert!((7..=12).contains(&steps), "{}", run.summary);
    for id in 0..3 {
        let log = std::fs::read_to_string(run.out.join(format!("logs/agent-{id}.log"))).unwrap();
        assert!(log.contains("the simulator is gone"), "agent {id}: {log}");
    }
}

/// A foreign node floods the swarm bus with every kind of hostile sample
/// during the mission: the mission completes as without it, and the
/// agents count what they dropped, per reason.
/// Link faults over iceoryx2 (issue 15): 20 ± 5 ms of delay and 2 % loss
/// on every receipt of rounds and beacons. The forest is flown to the goal
/// with no contact (recomputed from the files) and no disagreement: the
/// lost messages are sent again.
#[test]
fn forest_under_delay_jitter_and_loss() {
    let _t = turn();
    let faults = "delay=20ms,jitter=5ms,loss=2%,seed=3";
    let run = launch("lfforest", FOREST, &["--link-faults", faults, "--no-mcap"]);
    assert_impaired(&run, faults);
    assert!(
        run.summary["splits"].as_u64().unwrap() >= 1,
        "{}",
        run.summary
    );
}

/// Slow is not dead (issues 15 and 16): under the same link faults two
/// agents in turn get 0.5 % of a core for 15 s of wall time (a cgroup CPU
/// quota, `--throttle`: 1 ms every 200 ms; at 1 % a step's few ms of CPU
/// no longer made it twice as slow once the bus woke agents less often):
/// they keep running, only late. Nobody is dropped,
/// the goal is reached without contact (recomputed from the files), every
/// decision flown was the same on every member that flew it (a member
/// whose digest differed held), and the slowness was real (the throttled
/// steps at least twice the flight's unthrottled pace).
#[test]
fn slow_agents_under_loss_are_waited_for_not_dropped() {
    if !swarm_tests::is_root() {
        swarm_tests::tool_missing("--throttle needs root");
        return;
    }
    let _t = turn();
    let faults = "delay=20ms,jitter=5ms,loss=2%,seed=1";
    let run = launch(
        "slowlf",
        FOREST,
        &[
            "--link-faults",
            faults,
            "--no-mcap",
            "--throttle",
            "3@step:8:cpu=0.5%:for=15",
            "--throttle",
            "5@step:30:cpu=0.5%:for=15",
        ],
    );
    let s = &run.summary;
    assert_eq!(run.code, 0, "{s}\n{}", run.stderr);
    assert_eq!(s["outcome"], "reached_goal", "{s}");
    assert_eq!(s["agents_lost"], serde_json::json!([]), "{s}");
    let m = swarm_tests::margins(&run.out);
    assert!(m.separation >= 0.5 && m.clearance >= 0.05, "{m:?}");
    swarm_tests::checks::assert_flown_decisions_agree(&run);
    for id in [3, 5] {
        assert!(
            run.stderr.contains(&format!("throttle agent-{id}"))
                && run.stderr.contains(&format!("full speed for agent-{id}")),
            "{}",
            run.stderr
        );
    }
    let recorded: Vec<&str> = s["faults"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["action"].as_str().unwrap())
        .collect();
    assert_eq!(recorded, ["throttle", "throttle"], "{s}");
    // The slowness was real, judged against the same flight's own pace so
    // that neither a fast nor a loaded machine moves the bar. Agent 3 is
    // throttled from step 8 for 15 s of wall time: steps 9..=14 lie inside
    // that window even at 2.5 s per step. Agent 5's window (step 30, 15 s)
    // is over by step 50 at the throttled pace of 0.6–1.3 s per step. The
    // step time is the slowest member's (`step_wall_ms`, max per step).
    let steps = agent_steps(&run);
    let slowest_of = |keep: &dyn Fn(u64) -> bool| -> Vec<f64> {
        let mut by_step: BTreeMap<u64, f64> = BTreeMap::new();
        for r in &steps {
            let k = r["step"].as_u64().unwrap();
            if keep(k) {
                let w = r["step_wall_ms"].as_f64().unwrap();
                let e = by_step.entry(k).or_insert(0.0);
                *e = e.max(w);
            }
        }
        by_step.into_values().collect()
    };
    let median = |mut v: Vec<f64>| -> f64 {
        assert!(!v.is_empty(), "no steps in the window");
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let throttled = slowest_of(&|k| (9..=14).contains(&k));
    let slowest = throttled.iter().copied().fold(0.0, f64::max);
    let throttled = median(throttled);
    let free = median(slowest_of(&|k| k >= 50));
    assert!(
        throttled >= 2.0 * free,
        "median step {throttled} ms throttled against {free} ms free: not slowed"
    );
    // Slower than the fixed round timeout of the config (200 ms) twice
    // over: a timeout that did not follow the pace would have dropped it.
    assert!(slowest >= 400.0, "slowest step {slowest} ms: not slowed");
}

/// Slow is not dead in real time either (issue 16): with worldsim on the
/// wall clock (twice real time), agent 2 gets 0.5 % of a core (1 ms every
/// 200 ms: at 1 % its step no longer outlasted a planning period) for 3 s from
/// step 6. The swarm's steps then take longer than a planning period of
/// wall time, so every agent finds the simulator ticks ahead. Each skips
/// to the newest state instead of leaving, and a UAV whose agent is
/// stalled brakes (the offboard-loss failsafe). Before: every agent left
/// ("resumed at step 8 but the simulator is at step 9") and two UAVs
/// collided. Now nobody is dropped and the goal is reached without
/// contact (recomputed from the files).
#[test]
fn a_slow_agent_in_real_time_is_caught_up_not_dropped() {
    if !swarm_tests::is_root() {
        swarm_tests::tool_missing("--throttle needs root");
        return;
    }
    let _t = turn();
    let run = forest_in_real_time("rtslow", "2@step:6:cpu=0.5%:for=3");
    let s = &run.summary;
    swarm_tests::checks::assert_safe_arrival(&run);
    assert_eq!(s["agents_lost"], serde_json::json!([]), "{s}");
    assert!(run.stderr.contains("throttle agent-2"), "{}", run.stderr);
    // The slowness was real: some step took longer than a planning period
    // (0.34375 s simulated, 172 ms of wall time at factor 2), so the world
    // moved on meanwhile, and the agents skipped the ticks they missed.
    let slowest = agent_steps(&run)
        .iter()
        .filter(|r| (6..=30).contains(&r["step"].as_u64().unwrap()))
        .map(|r| r["step_wall_ms"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(slowest >= 172.0, "slowest step {slowest} ms: not slowed");
    assert!(
        s["safety"]["skipped_ticks"].as_u64().unwrap() > 0,
        "nothing skipped: {s}"
    );
}

/// The forest twice real time (`run.mode = "realtime"`), one agent
/// throttled by `throttle` (`launcher run --throttle`), no recording.
fn forest_in_real_time(test: &str, throttle: &str) -> swarm_tests::Run {
    launch(
        test,
        FOREST,
        &[
            "--set",
            "run.mode=\"realtime\"",
            "--set",
            "run.realtime_factor=2",
            "--no-mcap",
            "--throttle",
            throttle,
        ],
    )
}

/// Processes that spin on a core until dropped: a loaded machine.
struct BusyLoops(Vec<std::process::Child>);

impl BusyLoops {
    fn spawn(n: usize) -> Self {
        BusyLoops(
            (0..n)
                .map(|_| {
                    std::process::Command::new("sh")
                        .args(["-c", "while :; do :; done"])
                        .spawn()
                        .expect("sh")
                })
                .collect(),
        )
    }
}

impl Drop for BusyLoops {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// A starved agent in real time drops nobody (issue 16): agent 2 gets
/// 0.2 % of a core (1 ms every 500 ms) for 3 s from step 6, twice real
/// time, beside two busy loops. The others go on without its rows and it
/// comes back steps behind, its share of the swarm bus overflowed; the
/// rounds send the step again to it (`agent::swarm_link::MayLose`).
/// Before: it heard nobody for three steps and dropped its live peers,
/// who waited for it until the launcher called a deadlock (4 of 6
/// flights beside a loaded machine).
#[test]
fn a_starved_agent_in_real_time_beside_busy_loops_drops_nobody() {
    if !swarm_tests::is_root() {
        swarm_tests::tool_missing("--throttle needs root");
        return;
    }
    let _t = turn();
    let _load = BusyLoops::spawn(2);
    let run = forest_in_real_time("rtstarve", "2@step:6:cpu=0.2%:for=3");
    // A step the laggard planned with rows the others did not wait for
    // differs from theirs: it holds (`decision_hold`), never flies it.
    swarm_tests::checks::assert_arrival_without_loss(&run);
    assert!(run.stderr.contains("throttle agent-2"), "{}", run.stderr);
    // The starvation was real: a step of agent 2's outlasted two planning
    // periods of wall time (172 ms each; its few ms of CPU at 1 ms per
    // 500 ms).
    let slowest = agent_steps(&run)
        .iter()
        .filter(|r| r["id"] == 2 && (6..=30).contains(&r["step"].as_u64().unwrap()))
        .map(|r| r["step_wall_ms"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(slowest >= 400.0, "slowest step {slowest} ms: not starved");
}

#[test]
fn garbage_flood_is_dropped_and_counted() {
    let _t = turn();
    let run = launch("flood", THREE, &["--flood", "2000"]);
    let s = &run.summary;
    assert_eq!(run.code, 0, "{s}\n{}", run.stderr);
    assert_eq!(s["outcome"], "reached_goal");
    assert_eq!(s["collisions"], 0);
    assert_eq!(s["disagreements"], 0);
    assert_eq!(s["agents_lost"], serde_json::json!([]));
    let sent: BTreeMap<String, u64> =
        serde_json::from_value(s["injected_messages"].clone()).unwrap();
    assert!(sent.values().sum::<u64>() > 200, "{sent:?}");
    let rej = &s["rejected_messages"];
    for reason in ["decode", "version", "mission"] {
        assert!(rej[reason].as_u64().unwrap_or(0) > 0, "{reason}: {rej}");
    }
    // Forged senders, NaN positions and bad hyperplanes (the flood guesses
    // a step and the cost exchange is a small part of a step's wall time
    // since the setpoint loop: most arrive after it and are stale; the
    // per-reason judgement is unit-tested in consensus::tests).
    let judged: u64 = [
        "NotMember",
        "BadPosition",
        "BadPlane",
        "WrongGroup",
        "Stale",
    ]
    .iter()
    .map(|r| rej[*r].as_u64().unwrap_or(0))
    .sum();
    assert!(judged > 0, "{rej}");
}

fn spawn(test: &str, config: &str, id: &str) -> (std::process::Child, swarm_tests::OutDir) {
    let out = std::env::temp_dir().join(format!("formation-e2e-{id}"));
    let _ = std::fs::remove_dir_all(&out);
    let child = Command::new(bin_dir().join("launcher"))
        .arg("run")
        .arg(root().join(config))
        .args(["--mission-id", id, "--progress", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{test}: launcher: {e}"));
    (child, swarm_tests::OutDir(out))
}

fn summary(out: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// A mission killed with its whole process group (launcher, worldsim and
/// agents: SIGKILL, nobody cleans up) leaves stale iceoryx2 files of dead
/// nodes. A second `launcher run` of the same id is not refused: it
/// removes them, flies, and leaves nothing behind.
#[test]
fn a_dead_missions_stale_files_are_cleaned_by_the_next_run() {
    use std::os::unix::process::CommandExt;
    let _t = turn();
    let id = mission_id("stale");
    let out = std::env::temp_dir().join(format!("formation-e2e-{id}"));
    let _out = swarm_tests::OutDir(out.clone());
    let mut first = Command::new(bin_dir().join("launcher"))
        .arg("run")
        .arg(root().join(THREE))
        .args(["--mission-id", &id, "--progress", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .unwrap();
    let mut err = BufReader::new(first.stderr.take().unwrap());
    swarm_tests::wait_until_flying(&mut err);
    let group = format!("-{}", first.id());
    let kill = Command::new("kill")
        .args(["-KILL", "--", &group])
        .status()
        .unwrap();
    assert!(kill.success());
    first.wait().unwrap();
    // The orphaned children die from the same signal; wait until they are
    // gone (bounded), so that the second run sees dead nodes only.
    let gone_by = std::time::Instant::now() + std::time::Duration::from_secs(10);
    while !swarm_tests::mission_processes(&id).is_empty() {
        assert!(
            std::time::Instant::now() < gone_by,
            "killed processes linger"
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(
        !swarm_tests::mission_files(&id).is_empty(),
        "the kill left no stale file to clean"
    );
    let (second, out2) = spawn("stale", THREE, &id);
    let done = second.wait_with_output().unwrap();
    let msg = String::from_utf8_lossy(&done.stderr);
    assert!(done.status.success(), "{msg}");
    assert_eq!(summary(&out2)["outcome"], "reached_goal");
    assert_no_leftovers(&id);
}

#[test]
fn two_concurrent_missions_do_not_see_each_other() {
    let _t = turn();
    let (a_id, b_id) = (mission_id("concurrent-a"), mission_id("concurrent-b"));
    let (mut a, a_out) = spawn("concurrent", THREE, &a_id);
    let (mut b, b_out) = spawn("concurrent", THREE, &b_id);
    let (ca, cb) = (a.wait().unwrap(), b.wait().unwrap());
    assert_no_leftovers(&a_id);
    assert_no_leftovers(&b_id);
    for (c, out) in [(ca, &a_out), (cb, &b_out)] {
        let s = summary(out);
        assert!(c.success(), "{s}");
        assert_eq!(s["outcome"], "reached_goal");
        assert_eq!(s["disagreements"], 0);
        // Nothing of the other mission reached the protocol.
        assert_eq!(s["rejected_messages"].get("mission"), None, "{s}");
    }
}

#[test]
fn duplicate_mission_id_is_refused_while_the_first_flies() {
    let _t = turn();
    let id = mission_id("dup");
    let (mut first, out) = spawn("dup", THREE, &id);
    // Wait until the first mission flies (its progress line).
    let mut err = BufReader::new(first.stderr.take().unwrap());
    swarm_tests::wait_until_flying(&mut err);
    let second_out =
        swarm_tests::OutDir(std::env::temp_dir().join(format!("formation-e2e-{id}-second")));
    let second = Command::new(bin_dir().join("launcher"))
        .arg("run")
        .arg(root().join(THREE))
        .args(["--mission-id", &id, "--out"])
        .arg(&second_out.0)
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(2), "{msg}");
    assert!(msg.contains("in use by a running mission"), "{msg}");
    // Drain the first's stderr so it never blocks, then wait for it.
    std::io::copy(&mut err, &mut std::io::sink()).unwrap();
    assert!(first.wait().unwrap().success());
    assert_eq!(summary(&out)["outcome"], "reached_goal");
    assert_no_leftovers(&id);
}

/// SIGTERM or SIGHUP to the launcher (a `kill`, a closed terminal) ends
/// the mission as Ctrl-C does: "Interrupted", exit 1, the flown part
/// written, and no process or iceoryx2 file of the mission left (before,
/// only SIGINT was handled: the launcher died and worldsim and every agent
/// flew on).
#[test]
fn sigterm_or_sighup_to_the_launcher_leaves_nothing_behind() {
    let _t = turn();
    for sig in ["TERM", "HUP"] {
        let id = mission_id(&format!("sig{}", sig.to_lowercase()));
        let (mut child, out) = spawn("sigterm", THREE, &id);
        let mut err = BufReader::new(child.stderr.take().unwrap());
        swarm_tests::wait_until_flying(&mut err);
        let sent = Command::new("kill")
            .args([&format!("-{sig}"), &child.id().to_string()])
            .status()
            .unwrap();
        assert!(sent.success());
        let mut rest = String::new();
        std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(1), "SIG{sig}: {rest}");
        assert!(rest.contains("Interrupted"), "SIG{sig}: {rest}");
        assert_eq!(summary(&out)["outcome"], "interrupted", "SIG{sig}");
        assert_no_leftovers(&id);
    }
}
