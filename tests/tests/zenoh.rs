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
    let _t = turn();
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

/// worldsim in real time (`run.mode = "realtime"`) over Zenoh: the clock
/// starts only once every agent has its first scan (an agent whose
/// subscriber was not reached yet used to find the simulator a tick ahead
/// and exit), and the forest is flown to the goal with no contact and no
/// disagreement. Late agents keep their setpoint here, so the decisions
/// are not compared with lockstep's. (At twice real time the agents fell
/// a tick behind at step 13 and left: see how-it-works.md, known gaps.)
#[test]
fn forest_in_real_time_over_zenoh_reaches_the_goal() {
    let _t = turn();
    let run = launch(
        "zrealtime",
        FOREST,
        &[
            "--transport",
            "zenoh",
            "--set",
            "run.mode=\"realtime\"",
            "--no-mcap",
        ],
    );
    assert_safe_arrival(&run);
}

#[test]
fn forest_over_zenoh_drops_a_killed_agent_within_one_step() {
    let _t = turn();
    let run = launch(
        "zkill",
        FOREST,
        &["--transport", "zenoh", "--kill", "1@step:5", "--no-mcap"],
    );
    assert_survived(&run, &[1], Fault::Kill);
    assert_eq!(run.summary["faults"][0]["step"], 5);
}

/// The same kill with every process in its own network namespace (issue
/// 15: "kill an agent's process in its namespace"): dropped within one
/// step, as on iceoryx2, and no namespace left.
#[test]
fn a_killed_agent_in_its_namespace_is_dropped_within_one_step() {
    if !swarm_tests::is_root() {
        swarm_tests::tool_missing("--netns needs root");
        return;
    }
    let _t = turn();
    let run = launch(
        "znskill",
        FOREST,
        &[
            "--transport",
            "zenoh",
            "--netns",
            "--kill",
            "1@step:5",
            "--no-mcap",
        ],
    );
    assert_survived(&run, &[1], Fault::Kill);
    assert_eq!(run.summary["faults"][0]["step"], 5);
    let mission = run.summary["mission"].as_str().unwrap().to_string();
    assert_eq!(namespaces_of(&mission), Vec::<String>::new());
}

/// SIGSTOP for 2 s over Zenoh: the stopped agent's liveliness token stays
/// (its session's threads are stopped too, but the TCP links stay open), so
/// it is dropped by the heartbeat deadline, as on iceoryx2, and leaves
/// "kept out" when it resumes.
#[test]
fn sigstop_over_zenoh_is_dropped_by_the_deadline_and_kept_out() {
    let _t = turn();
    let run = launch(
        "zstop",
        FOREST,
        &[
            "--transport",
            "zenoh",
            "--stop",
            "2@step:1:for=2",
            "--no-mcap",
        ],
    );
    swarm_tests::checks::assert_stopped_and_kept_out(&run, 2);
}

/// A foreign session floods the Zenoh swarm bus with every kind of
/// hostile message: the mission completes, and the agents count what
/// they dropped per reason, as on iceoryx2 (tests/faults.rs). The forest,
/// not the three-UAV scenario: the flood's session needs a moment to
/// link to every process, and the three UAVs arrive within a second.
#[test]
fn garbage_flood_over_zenoh_is_dropped_and_counted() {
    let _t = turn();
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

/// Network namespaces named after a mission (`ip netns list`).
fn namespaces_of(mission: &str) -> Vec<String> {
    let out = std::process::Command::new("ip")
        .args(["netns", "list"])
        .output()
        .expect("ip netns list");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| l.contains(&format!("fc-{mission}-")))
        .map(str::to_string)
        .collect()
}

/// Network interfaces of the host's own namespace (`ip -o link`).
fn host_links() -> Vec<String> {
    let out = std::process::Command::new("ip")
        .args(["-o", "link"])
        .output()
        .expect("ip -o link");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split(':').nth(1).map(|n| n.trim().to_string()))
        .collect()
}

/// Hosts simulated on one machine: worldsim and each agent in a network
/// namespace of its own, joined by veth pairs to a bridge in a hub
/// namespace. The three-UAV mission arrives, and afterwards no namespace
/// of the mission is left and the host's interfaces are as before
/// (nothing was created in its namespace). Needs root: without it the
/// launcher must refuse with exit 2 and say so, which is asserted then
/// instead (under CI, which runs as root, a missing root fails).
#[test]
fn three_uavs_in_network_namespaces_leave_nothing_behind() {
    let mission = swarm_tests::mission_id("znetns");
    let _t = turn();
    let root = swarm_tests::is_root();
    if !root {
        swarm_tests::tool_missing("--netns needs root");
    }
    let before = host_links();
    let run = launch(
        "znetns",
        "tests/configs/faults-three.toml",
        &["--transport", "zenoh", "--netns", "--no-mcap"],
    );
    if !root {
        assert_eq!(run.code, 2, "{}", run.stderr);
        assert!(run.stderr.contains("needs root"), "{}", run.stderr);
        return;
    }
    let s = &run.summary;
    assert_eq!(run.code, 0, "{s}\n{}", run.stderr);
    assert_eq!(s["outcome"], "reached_goal", "{s}");
    assert_eq!(s["collisions"], 0);
    assert_eq!(s["disagreements"], 0);
    // Every child ran in its own namespace (it logged its endpoint there).
    let log = std::fs::read_to_string(run.out.join("logs/worldsim.log")).unwrap();
    assert!(log.contains("10.77.0.1:7447"), "{log}");
    assert_eq!(namespaces_of(&mission), Vec::<String>::new());
    assert_eq!(host_links(), before);
}

/// Link faults over Zenoh between network namespaces (issue 15): the
/// urban scenario with 20 ± 5 ms of delay and 2 % loss on every receipt
/// arrives with no contact and no disagreement, and leaves no namespace.
#[test]
fn urban_in_network_namespaces_under_delay_jitter_and_loss() {
    let mission = swarm_tests::mission_id("zlfurban");
    let _t = turn();
    if !swarm_tests::is_root() {
        swarm_tests::tool_missing("--netns needs root");
        return;
    }
    let before = host_links();
    let faults = "delay=20ms,jitter=5ms,loss=2%,seed=4";
    let run = launch(
        "zlfurban",
        "configs/urban.toml",
        &[
            "--transport",
            "zenoh",
            "--netns",
            "--link-faults",
            faults,
            "--no-mcap",
        ],
    );
    swarm_tests::checks::assert_impaired(&run, faults);
    assert_eq!(namespaces_of(&mission), Vec::<String>::new());
    assert_eq!(host_links(), before);
}

/// The telemetry key (issue 15) read by a client nobody here wrote: the
/// `eclipse-zenoh` package of PyPI listens on a loopback port, the
/// launcher's `--zenoh-connect` makes every process connect to it, and
/// `tests/telemetry.py` checks each sample of `fc/<mission>/telemetry/*`
/// against the run's trajectory.csv (state at the same simulated time) and
/// steps.csv (group, membership and heading of the step).
#[test]
fn telemetry_is_read_by_the_python_zenoh_client() {
    use std::io::{BufRead, BufReader, Write};
    use std::process::{Command, Stdio};
    let _t = turn();
    let py = swarm_tests::test_python("zenoh", "eclipse-zenoh==1.10.2");
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .unwrap()
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mission = swarm_tests::mission_id("ztelemetry");
    let mut reader = Command::new(py)
        .arg(swarm_tests::root().join("tests/telemetry.py"))
        .args([&endpoint, &mission])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("python starts");
    let mut lines = BufReader::new(reader.stdout.take().unwrap()).lines();
    // The subscriber is declared before the mission starts.
    assert_eq!(lines.next().unwrap().unwrap(), "ready");
    let run = launch(
        "ztelemetry",
        "configs/forest.toml",
        &[
            "--transport",
            "zenoh",
            "--zenoh-connect",
            &endpoint,
            "--no-mcap",
        ],
    );
    let mut stdin = reader.stdin.take().unwrap();
    writeln!(stdin, "{}", run.out.display()).unwrap();
    drop(stdin);
    let report: serde_json::Value =
        serde_json::from_str(&lines.next().expect("a report").unwrap()).unwrap();
    assert!(reader.wait().unwrap().success());
    eprintln!("telemetry.py: {report}");
    assert_safe_arrival(&run);
    assert_eq!(report["mismatches"], serde_json::json!([]), "{report}");
    assert_eq!(report["undecodable"], serde_json::json!([]), "{report}");
    assert_eq!(
        report["ids"],
        serde_json::json!([0, 1, 2, 3, 4, 5]),
        "{report}"
    );
    // One sample per UAV and setpoint period (safety.jsonl counts the
    // periods flown); a subscriber that joins late may miss the first.
    let samples = report["samples"].as_u64().unwrap();
    let periods: u64 = std::fs::read_to_string(run.out.join("safety.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["ticks"]
                .as_u64()
                .unwrap()
        })
        .sum();
    // The step after the last one (flown while the mission ends) is in
    // no file: at most one period of every UAV.
    let after_end = report["after_end"].as_u64().unwrap();
    assert!(after_end <= 6, "{report}");
    let recorded = samples - after_end;
    assert!(
        recorded * 10 >= periods * 9,
        "{samples} samples of {periods} periods"
    );
    assert!(
        recorded <= periods,
        "{samples} samples of {periods} periods"
    );
    assert_eq!(report["matched_steps"], recorded, "{report}");
    // Every sample's state is within trajectory.csv's time span.
    assert_eq!(report["matched_states"], recorded, "{report}");
}

/// Three hosts in network namespaces the test makes itself (`fc-<m>-A`,
/// `-B`, `-C` on a bridge in `fc-<m>-hub`), deleted on drop.
struct Hosts {
    names: Vec<String>,
}

impl Hosts {
    fn ip(args: &[&str]) {
        let out = std::process::Command::new("ip")
            .args(args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr)
        );
    }

    fn new(mission: &str) -> Self {
        let hub = format!("fc-{mission}-hub");
        let mut me = Hosts {
            names: vec![hub.clone()],
        };
        Self::ip(&["netns", "add", &hub]);
        Self::ip(&["-n", &hub, "link", "add", "br0", "type", "bridge"]);
        Self::ip(&["-n", &hub, "link", "set", "br0", "up"]);
        for (k, h) in ["A", "B", "C"].iter().enumerate() {
            let ns = format!("fc-{mission}-{h}");
            Self::ip(&["netns", "add", &ns]);
            me.names.push(ns.clone());
            let veth = format!("v{k}");
            Self::ip(&[
                "-n", &hub, "link", "add", &veth, "type", "veth", "peer", "name", "eth0", "netns",
                &ns,
            ]);
            Self::ip(&["-n", &hub, "link", "set", &veth, "master", "br0", "up"]);
            let addr = format!("10.78.0.{}/24", k + 1);
            Self::ip(&["-n", &ns, "addr", "add", &addr, "dev", "eth0"]);
            Self::ip(&["-n", &ns, "link", "set", "eth0", "up"]);
            Self::ip(&["-n", &ns, "link", "set", "lo", "up"]);
        }
        me
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for ns in self.names.iter().rev() {
            let _ = std::process::Command::new("ip")
                .args(["netns", "delete", ns])
                .status();
        }
    }
}

/// The README's three-host recipe, recorded in network namespaces: host A
/// runs the simulator (`launcher run --only worldsim`), host B agents 0–2
/// and host C agents 3–5 (`--only 0..2`, `--only 3..5`), each started on
/// its own, connected only through A's endpoint (the agents find each
/// other by Zenoh's gossip). The forest is flown to the goal with no
/// contact (recomputed from A's trajectory.csv and world.json), every
/// agent's record of every step is the one the same flight on one host
/// over iceoryx2 takes, and nothing is left behind.
#[test]
fn three_hosts_fly_the_forest_as_one_host_does() {
    use std::process::{Command, Stdio};
    let _t = turn();
    if !swarm_tests::is_root() {
        swarm_tests::tool_missing("network namespaces need root");
        return;
    }
    let mission = swarm_tests::mission_id("z3hosts");
    let before = host_links();
    let hosts = Hosts::new(&mission);
    let launcher = swarm_tests::bin_dir().join("launcher");
    let config = swarm_tests::root().join(FOREST);
    let out = |h: &str| std::env::temp_dir().join(format!("formation-e2e-{mission}-{h}"));
    let parts: [(&str, &[&str]); 3] = [
        (
            "A",
            &["--only", "worldsim", "--zenoh-listen", "tcp/10.78.0.1:7447"],
        ),
        (
            "B",
            &[
                "--only",
                "0..2",
                "--zenoh-listen",
                "tcp/10.78.0.2:0",
                "--zenoh-connect",
                "tcp/10.78.0.1:7447",
            ],
        ),
        (
            "C",
            &[
                "--only",
                "3..5",
                "--zenoh-listen",
                "tcp/10.78.0.3:0",
                "--zenoh-connect",
                "tcp/10.78.0.1:7447",
            ],
        ),
    ];
    let children: Vec<_> = parts
        .iter()
        .map(|(h, extra)| {
            let _ = std::fs::remove_dir_all(out(h));
            Command::new("ip")
                .args(["netns", "exec", &format!("fc-{mission}-{h}")])
                .arg(&launcher)
                .arg("run")
                .arg(&config)
                .args([
                    "--transport",
                    "zenoh",
                    "--mission-id",
                    &mission,
                    "--no-mcap",
                    "--out",
                ])
                .arg(out(h))
                .args(*extra)
                .stderr(Stdio::piped())
                .spawn()
                .expect("launcher starts")
        })
        .collect();
    let ends: Vec<_> = children
        .into_iter()
        .map(|c| c.wait_with_output().unwrap())
        .collect();
    drop(hosts);
    for ((h, _), e) in parts.iter().zip(&ends) {
        assert!(
            e.status.success(),
            "host {h}: {}\n{}",
            e.status,
            String::from_utf8_lossy(&e.stderr)
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out("A").join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["only"], "worldsim");
    let a = Run {
        code: 0,
        out: out("A"),
        summary,
        stderr: String::from_utf8_lossy(&ends[0].stderr).into(),
    };
    assert_safe_arrival(&a);
    // What the agents of B and C recorded, against one host.
    let records = |dir: &std::path::Path| -> Vec<serde_json::Value> {
        std::fs::read_to_string(dir.join("agent_steps.jsonl"))
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    };
    let key = |r: &serde_json::Value| (r["step"].as_u64().unwrap(), r["id"].as_u64().unwrap());
    const DECISION: [&str; 9] = [
        "group",
        "members",
        "split",
        "heading_deg",
        "waypoint",
        "size",
        "rotation",
        "shape",
        "target",
    ];
    let pick = |rs: Vec<serde_json::Value>| -> std::collections::BTreeMap<(u64, u64), Vec<serde_json::Value>> {
        rs.into_iter()
            .map(|r| (key(&r), DECISION.iter().map(|k| r[*k].clone()).collect()))
            .collect()
    };
    let mut spread = pick(records(&out("B")));
    spread.extend(pick(records(&out("C"))));
    // The agents may have planned the step after the simulator's last one
    // before they saw it end (no launcher on their hosts knows when the
    // world ended): at most one step, not part of the flight.
    let steps = a.summary["steps"].as_u64().unwrap();
    let after = spread.keys().filter(|k| k.0 >= steps).count();
    assert!(after <= 6, "{after} agent-steps after the last of {steps}");
    spread.retain(|k, _| k.0 < steps);
    let one = launch(
        "z3hosts1",
        FOREST,
        &["--transport", "iceoryx2", "--no-mcap"],
    );
    assert_safe_arrival(&one);
    let single = pick(records(&one.out));
    assert_eq!(
        spread.len(),
        single.len(),
        "agent-steps: three hosts ≠ one host"
    );
    for (k, v) in &single {
        assert_eq!(
            spread.get(k),
            Some(v),
            "step {} agent {}: three hosts ≠ one host",
            k.0,
            k.1
        );
    }
    for r in records(&out("B")).iter().chain(&records(&out("C"))) {
        assert_eq!(r["disagreements"], 0, "{r}");
    }
    assert_eq!(namespaces_of(&mission), Vec::<String>::new());
    assert_eq!(host_links(), before);
    swarm_tests::assert_no_leftovers(&mission);
    for h in ["A", "B", "C"] {
        let _ = std::fs::remove_dir_all(out(h));
    }
}

/// Ctrl-C in the middle of a mission in network namespaces: the launcher
/// ends the mission ("Interrupted", exit 1) and still deletes every
/// namespace; no process of the mission is left.
#[test]
fn ctrl_c_in_network_namespaces_leaves_nothing_behind() {
    if !swarm_tests::is_root() {
        swarm_tests::tool_missing("--netns needs root");
        return;
    }
    let _t = turn();
    let id = swarm_tests::mission_id("zctrlc");
    let out = swarm_tests::OutDir(std::env::temp_dir().join(format!("formation-e2e-{id}")));
    let mut child = std::process::Command::new(swarm_tests::bin_dir().join("launcher"))
        .arg("run")
        .arg(swarm_tests::root().join("configs/open-field.toml"))
        .args([
            "--uavs",
            "24",
            "--transport",
            "zenoh",
            "--netns",
            "--no-mcap",
        ])
        .args(["--mission-id", &id, "--progress", "--out"])
        .arg(&*out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = std::io::BufReader::new(child.stderr.take().unwrap());
    swarm_tests::wait_until_flying(&mut err);
    assert!(!namespaces_of(&id).is_empty(), "no namespace while flying");
    let int = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(int.success());
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(1), "{rest}");
    assert!(rest.contains("Interrupted"), "{rest}");
    assert_eq!(namespaces_of(&id), Vec::<String>::new());
    swarm_tests::assert_no_leftovers(&id);
}

/// Missions of this file fly one at a time (the Ctrl-C test spawns its
/// launcher itself, outside the harness's own lock).
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn turn() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

/// `launcher bench consensus --transport zenoh`: the Zenoh runs beside
/// iceoryx2 and the sockets in the same agent processes, every run
/// complete (no lost step) and every transport's final digest equal.
#[test]
fn consensus_bench_runs_over_zenoh_beside_iceoryx2() {
    let _t = turn();
    let json = std::env::temp_dir().join(format!("bench-zenoh-{}.json", std::process::id()));
    let _ = std::fs::remove_file(&json);
    let out = std::process::Command::new(swarm_tests::bin_dir().join("launcher"))
        .args(["bench", "consensus", "--agents", "4", "--rounds", "5"])
        .args(["--pings", "50", "--transport", "zenoh", "--json"])
        .arg(&json)
        .output()
        .expect("launcher runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let text = std::fs::read_to_string(&json).expect("bench JSON");
    std::fs::remove_file(&json).unwrap();
    let rows: serde_json::Value = serde_json::from_str(&text).unwrap();
    let r = &rows[0];
    assert_eq!(r["agents"], 4);
    assert_eq!(r["lost_steps"], 0, "{r}");
    assert_eq!(r["agree"], true, "{r}");
    let z = r["zenoh"]["round_us"]["median"]
        .as_f64()
        .expect("zenoh rounds");
    assert!(z > 0.0, "{r}");
    assert!(stderr.contains("Zenoh round"), "{stderr}");
}
