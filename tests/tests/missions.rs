//! End to end: the real launcher spawns worldsim and one agent process per
//! UAV over iceoryx2 and flies a scenario; the assertions read what it wrote
//! (summary.json, steps.csv) and the harness checks that no process and no
//! iceoryx2 file of the mission is left behind.

use swarm_tests::checks::{assert_safe_arrival, decisions, f};
use swarm_tests::{Run, launch};

/// Straight-line distance start → goal of a scenario file (read from its
/// `start = [..]` / `goal = [..]` lines; the tests check the binaries, so
/// they do not link the config crate).
fn straight(config: &str) -> f64 {
    let text = std::fs::read_to_string(swarm_tests::root().join(config)).unwrap();
    let vec = |key: &str| -> Vec<f64> {
        let line = text
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("{key} =")))
            .expect(key);
        let v = line.split('=').nth(1).unwrap().split('#').next().unwrap();
        v.trim()
            .trim_matches(|c| c == '[' || c == ']')
            .split(',')
            .map(|x| x.trim().parse().unwrap())
            .collect()
    };
    let (s, g) = (vec("start"), vec("goal"));
    ((g[0] - s[0]).powi(2) + (g[1] - s[1]).powi(2) + (g[2] - s[2]).powi(2)).sqrt()
}

/// The efficiency criteria: mission time ≤ 1.25 × straight / v_pref
/// and every UAV's path ≤ 1.10 × straight.
fn assert_efficient(run: &Run, config: &str, v_pref: f64) {
    let d = straight(config);
    let t = f(run, "mission_time_s");
    assert!(t <= 1.25 * d / v_pref, "mission time {t} s for {d} m");
    for p in run.summary["path_length_m"].as_array().unwrap() {
        let p = p.as_f64().unwrap();
        assert!(
            p <= 1.10 * d && p >= 0.9 * d,
            "path {p} m for straight {d} m"
        );
    }
}

#[test]
fn forest_splits_merges_and_reaches_the_goal() {
    let run = launch("forest", "configs/forest.toml", &[]);
    assert_safe_arrival(&run);
    assert_efficient(&run, "configs/forest.toml", 1.6);
    assert!(f(&run, "splits") >= 1.0, "{}", run.summary);
    assert!(f(&run, "merges") >= 1.0, "{}", run.summary);
    // steps.csv has one row per group per step, and two groups while split.
    let steps = run.steps();
    assert!(steps.iter().any(|r| r["split"] == "1"));
    let split_rows = steps.iter().filter(|r| r["split"] == "1").count();
    let split_steps: std::collections::BTreeSet<&String> = steps
        .iter()
        .filter(|r| r["split"] == "1")
        .map(|r| &r["step"])
        .collect();
    assert_eq!(
        split_rows,
        2 * split_steps.len(),
        "two groups per split step"
    );
}

/// Urban (Fig. 4.15): split around building A, merge in the cross street,
/// split around B, merge before the gap — and no merge while a building
/// is between the groups (configs/urban.toml: A spans Y 18–40, B 52–70).
#[test]
fn urban_splits_and_merges_twice() {
    let run = launch("urban", "configs/urban.toml", &[]);
    assert_safe_arrival(&run);
    assert_efficient(&run, "configs/urban.toml", 1.6);
    assert!(f(&run, "splits") >= 2.0, "{}", run.summary);
    assert!(f(&run, "merges") >= 2.0, "{}", run.summary);
    let steps = run.steps();
    let groups_at = |s: &str| steps.iter().filter(|r| r["step"] == s).count();
    let mut merged_at: Vec<f64> = Vec::new();
    let mut last = 1;
    let mut order: Vec<&String> = steps.iter().map(|r| &r["step"]).collect();
    order.dedup();
    for s in order {
        let now = groups_at(s);
        if last == 2 && now == 1 {
            let row = steps.iter().find(|r| &r["step"] == s).unwrap();
            merged_at.push(row["waypoint_y"].parse().unwrap());
        }
        last = now;
    }
    assert_eq!(merged_at.len() as f64, f(&run, "merges"), "{merged_at:?}");
    for y in &merged_at {
        let beside = (18.0..40.0).contains(y) || (52.0..70.0).contains(y);
        assert!(!beside, "merged beside a building at Y {y}: {merged_at:?}");
    }
    assert!(
        merged_at.iter().any(|y| (40.0..52.0).contains(y)),
        "no merge in the cross street: {merged_at:?}"
    );
    assert!(
        merged_at.iter().any(|y| *y >= 70.0),
        "no merge after building B: {merged_at:?}"
    );
}

/// The thesis flew only 6 UAVs; the method is for any n. 24 UAVs are 25
/// processes on this 2-core machine, so this is also a load test.
#[test]
fn open_field_3_6_12_and_24_uavs() {
    for n in ["3", "6", "12", "24"] {
        let run = launch(
            &format!("open_{n}"),
            "configs/open-field.toml",
            &["--uavs", n],
        );
        assert_safe_arrival(&run);
        assert_efficient(&run, "configs/open-field.toml", 1.6);
        assert_eq!(run.summary["uavs"].as_u64(), Some(n.parse().unwrap()));
        assert_eq!(f(&run, "splits"), 0.0, "nothing to split around");
    }
}

/// Issue 16: 48 agent processes on 2 cores, in the lattice over open
/// ground. A step takes a second or more of wall time; slow agents are
/// waited for (the timeouts follow the pace), so nobody is dropped and
/// every decision is shared.
#[test]
fn open_field_48_uavs_in_the_lattice() {
    let run = launch("open_48", "configs/open-field-large.toml", &[]);
    assert_safe_arrival(&run);
    assert_eq!(run.summary["uavs"].as_u64(), Some(48));
    assert_eq!(
        run.summary["agents_lost"],
        serde_json::json!([]),
        "{}",
        run.summary
    );
    assert_eq!(f(&run, "decision_holds"), 0.0, "{}", run.summary);
    assert_efficient(&run, "configs/open-field-large.toml", 1.6);
}

/// Issue 16: 24 UAVs through a larger forest in the lattice, which for a
/// team of more than 12 is a block of 4 columns × 6 rungs (checked from
/// the start positions in trajectory.csv, not from the config). The block
/// splits before the old tree on its centre line (its rear rungs, out of
/// view of the tree, abstain from eq. 3-8), the halves pass it on both
/// sides (UAVs on both sides of the tree at once, recomputed from
/// trajectory.csv), merge again and reach the goal with nobody dropped, no
/// contact (margins recomputed from the files), within 1.5 × the ideal
/// time and 1.15 × the straight path.
#[test]
fn forest_large_24_uavs_split_around_the_old_tree_and_merge() {
    let cfg = "configs/forest-large.toml";
    let run = launch("forest_large", cfg, &[]);
    assert_safe_arrival(&run);
    assert_eq!(run.summary["uavs"].as_u64(), Some(24));
    assert_eq!(
        run.summary["agents_lost"],
        serde_json::json!([]),
        "{}",
        run.summary
    );
    assert!(f(&run, "splits") >= 1.0, "{}", run.summary);
    assert!(f(&run, "merges") >= 1.0, "{}", run.summary);
    let d = straight(cfg);
    let t = f(&run, "mission_time_s");
    assert!(t <= 1.5 * d / 1.6, "mission time {t} s for {d} m");
    for p in run.summary["path_length_m"].as_array().unwrap() {
        let p = p.as_f64().unwrap();
        assert!(p <= 1.15 * d, "path {p} m for straight {d} m");
    }
    // trajectory.csv: t, uav, x, y, …, one sample per UAV and time.
    let traj = std::fs::read_to_string(run.out.join("trajectory.csv")).unwrap();
    let mut at: std::collections::BTreeMap<String, Vec<(f64, f64)>> = Default::default();
    for l in traj.lines().skip(1) {
        let c: Vec<&str> = l.split(',').collect();
        at.entry(c[0].to_string())
            .or_default()
            .push((c[2].parse().unwrap(), c[3].parse().unwrap()));
    }
    let start = &at[at
        .keys()
        .find(|k| k.parse::<f64>().unwrap() == 0.0)
        .unwrap()];
    assert_eq!(start.len(), 24);
    // Heading +y: columns are distinct x, rungs distinct y (1.4 m apart).
    let distinct = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| (*a - *b).abs() < 0.05);
        v
    };
    let xs = distinct(start.iter().map(|p| p.0).collect());
    let ys = distinct(start.iter().map(|p| p.1).collect());
    assert_eq!((xs.len(), ys.len()), (4, 6), "columns {xs:?}, rungs {ys:?}");
    for w in xs.windows(2).chain(ys.windows(2)) {
        assert!((w[1] - w[0] - 1.4).abs() < 0.01, "{xs:?} {ys:?}");
    }
    // The old tree: radius 2.6 at (25, 21). Some moment has UAVs level
    // with it on both sides at once.
    let beside = at.values().any(|p| {
        let level: Vec<f64> = p
            .iter()
            .filter(|q| (q.1 - 21.0).abs() < 1.0)
            .map(|q| q.0)
            .collect();
        level.iter().any(|&x| x < 22.4) && level.iter().any(|&x| x > 27.6)
    });
    assert!(beside, "nobody passed the old tree on both sides at once");
}

/// A 2.0 m gap that the hexagon passes only rotated (configs/README.md:
/// θ ≥ 0.80 rad at s = 1.0): |rotation| ≥ 0.75 rad somewhere in steps.csv,
/// on the thesis's planner (no filter, no turning term) and with the
/// defaults (the separation filter and `weights.w_h`). Without the turning
/// term the filtered team dithered between 0° and 180° in front of the gap
/// until the dead-end escape led it in (47.82 s, twice the thesis's
/// planner); with it the team keeps its heading and goes in. Issue 12: the
/// defaults take at most 5 % longer than the thesis's planner.
#[test]
fn corridor_forces_rotation() {
    let max_rot = |run: &Run| {
        run.steps()
            .iter()
            .map(|r| r["rotation"].parse::<f64>().unwrap().abs())
            .fold(0.0, f64::max)
    };
    let mut times = Vec::new();
    for (name, args) in [
        (
            "rotate",
            &["--set", "safety.enabled=false", "--set", "weights.w_h=0"][..],
        ),
        ("rotate-filter", &[][..]),
    ] {
        let run = launch(name, "configs/corridor-rotate.toml", args);
        assert_safe_arrival(&run);
        let r = max_rot(&run);
        assert!(r >= 0.75, "{name}: a 2.0 m gap needs θ ≥ 0.80 rad: {r}");
        times.push(f(&run, "mission_time_s"));
    }
    assert!(
        times[1] <= 1.05 * times[0],
        "with the defaults {:.2} s, the thesis's planner {:.2} s",
        times[1],
        times[0]
    );
}

/// The centre of the live UAVs per time stamp of trajectory.csv (x, y).
fn centres(run: &Run) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(run.out.join("trajectory.csv")).unwrap();
    let mut by_t: std::collections::BTreeMap<String, Vec<(f64, f64)>> = Default::default();
    for line in text.lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        let xy = (c[2].parse().unwrap(), c[3].parse().unwrap());
        by_t.entry(c[0].to_string()).or_default().push(xy);
    }
    by_t.values()
        .map(|v| {
            let n = v.len() as f64;
            (
                v.iter().map(|p| p.0).sum::<f64>() / n,
                v.iter().map(|p| p.1).sum::<f64>() / n,
            )
        })
        .collect()
}

/// A dead end (configs/dead-end.toml): a U-shaped wall across the way, open
/// towards the start, walls above the ceiling. The team enters the U, backs
/// out, goes around an arm and arrives without contact. The thesis's
/// planner holds at the bottom until the deadlock verdict.
#[test]
fn a_dead_end_is_backed_out_of() {
    let run = launch("dead-end", "configs/dead-end.toml", &[]);
    assert_safe_arrival(&run);
    let c = centres(&run);
    // Inside the U: between the arms (x 8.6 .. 21.4), past their open end
    // (y 11), within 4 m of the bottom (y 20).
    let inside = |p: &(f64, f64)| p.0 > 8.6 && p.0 < 21.4 && p.1 > 16.0 && p.1 < 20.0;
    let entered = c.iter().position(inside).expect("never entered the U");
    // Then back below the arms' open end ...
    let out = entered
        + c[entered..]
            .iter()
            .position(|p| p.1 < 11.0)
            .expect("never backed out of the U");
    // ... then beside an arm (outside the U, level with it) ...
    let around = out
        + c[out..]
            .iter()
            .position(|p| (p.0 < 8.0 || p.0 > 22.0) && p.1 > 12.0 && p.1 < 20.0)
            .expect("never went around an arm");
    // ... and beyond the bottom, to the goal.
    assert!(
        c[around..].iter().any(|p| p.1 > 21.0),
        "never passed the bottom"
    );
    let log = std::fs::read_to_string(run.out.join("agent_steps.jsonl")).unwrap();
    assert!(log.contains("\"escape_began\""), "no escape event");
}

/// A dense random forest (tests/configs/dense-forest-86.toml): the team
/// splits and merges among 90 trunks with every member holding the same
/// rows bit for bit, so no step is held for a disagreement and no live
/// agent is dropped (before the exact union: a one-sided merge, three
/// agents dropped, deadlock).
#[test]
fn a_dense_forest_splits_and_merges_without_a_disagreement() {
    let run = launch("dense-86", "tests/configs/dense-forest-86.toml", &[]);
    assert_safe_arrival(&run);
    assert!(f(&run, "splits") >= 1.0, "{}", run.summary);
    assert!(f(&run, "merges") >= 1.0, "{}", run.summary);
    let lost = run.summary["agents_lost"].as_array().expect("agents_lost");
    assert!(lost.is_empty(), "{}", run.summary);
    let log = std::fs::read_to_string(run.out.join("agent_steps.jsonl")).unwrap();
    for kind in ["\"decision_hold\"", "\"apart\"", "\"lost\""] {
        assert!(!log.contains(kind), "a {kind} event");
    }
}

#[test]
fn corridor_forces_shrinking() {
    let run = launch("shrink", "configs/corridor-shrink.toml", &[]);
    assert_safe_arrival(&run);
    let min_size = run
        .steps()
        .iter()
        .map(|r| r["size"].parse::<f64>().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(min_size < 1.4 - 0.05, "never shrank: min size {min_size}");
}

/// agent and worldsim log through `tracing` on stderr (the launcher keeps
/// it in logs/*.log), filtered by RUST_LOG; stdout stays the JSON-line
/// protocol (nothing on it here).
#[test]
fn children_log_on_stderr_filtered_by_rust_log() {
    let bins = swarm_tests::bin_dir();
    let missing = ["--config", "/nonexistent/x.toml", "--mission-id", "t-logs"];
    for (bin, extra) in [
        ("worldsim", ["--out", "/nonexistent/out"]),
        ("agent", ["--id", "0"]),
    ] {
        for (rust_log, shown) in [(None, true), (Some("error"), true), (Some("off"), false)] {
            let mut c = std::process::Command::new(bins.join(bin));
            c.args(missing).args(extra).env_remove("RUST_LOG");
            if let Some(v) = rust_log {
                c.env("RUST_LOG", v);
            }
            let out = c.output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            let what = format!("{bin}, RUST_LOG={rust_log:?}: {err}");
            assert_eq!(out.status.code(), Some(1), "{what}");
            assert!(out.stdout.is_empty(), "{what}");
            if shown {
                assert!(
                    err.contains(" ERROR ") && err.contains("/nonexistent/x.toml: cannot read"),
                    "{what}"
                );
            } else {
                assert!(err.is_empty(), "{what}");
            }
        }
    }
}

#[test]
fn validate_rejects_bad_input_with_exit_2() {
    let bins = swarm_tests::bin_dir();
    let dir = std::env::temp_dir().join(format!("formation-e2e-validate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    let good = std::fs::read_to_string(swarm_tests::root().join("configs/forest.toml")).unwrap();
    std::fs::write(&bad, good.replace("s_lower = 1.0", "s_lower = 2.0")).unwrap();
    let out = std::process::Command::new(bins.join("launcher"))
        .arg("validate")
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("formation.s_lower") && err.contains("bad.toml:"),
        "{err}"
    );
    let out = std::process::Command::new(bins.join("launcher"))
        .arg("run")
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "run refuses before starting anything"
    );
    let ok = std::process::Command::new(bins.join("launcher"))
        .arg("validate")
        .arg(swarm_tests::root().join("configs/forest.toml"))
        .output()
        .unwrap();
    assert_eq!(ok.status.code(), Some(0));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Consensus rounds each agent ran per step, from agent_steps.jsonl.
fn rounds(run: &Run) -> Rounds {
    std::fs::read_to_string(run.out.join("agent_steps.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .map(|v| {
            (
                (v["step"].as_u64().unwrap(), v["id"].as_u64().unwrap()),
                v["round_us"].as_array().unwrap().len(),
            )
        })
        .collect()
}

/// Multi-hop: 12 UAVs (a polygon 5.4 m across) with r_com = 3 m, so the
/// graph diameter is ≥ 2 and the costs and hyperplanes travel hop by hop.
/// The mission must take exactly the decisions it takes with full
/// connectivity, in at least twice the rounds.
/// (The forest shows it while split only: see the next test.)
#[test]
fn multi_hop_takes_the_same_decisions_as_full_connectivity() {
    let text =
        std::fs::read_to_string(swarm_tests::root().join("configs/open-field.toml")).unwrap();
    assert!(
        !text.contains("[comms]"),
        "open-field.toml sets [comms] itself"
    );
    let hop = format!("{text}\n[comms]\nr_com = 3.0\n");
    let (_, ra, rb) =
        same_decisions_over_hops("hop", "configs/open-field.toml", &hop, &["--uavs", "12"]);
    for (k, n) in &ra {
        assert!(rb[k] >= 2 * n, "step/agent {k:?}: {} rounds vs {n}", rb[k]);
    }
}

/// Consensus rounds per (step, agent).
type Rounds = std::collections::BTreeMap<(u64, u64), usize>;

/// Flies `config` as it is and as `hop_text` (the same scenario with a
/// smaller r_com), both safely to the goal with the very same decisions;
/// returns the full-connectivity run and both runs' rounds per step and
/// agent (same keys).
fn same_decisions_over_hops(
    tag: &str,
    config: &str,
    hop_text: &str,
    args: &[&str],
) -> (Run, Rounds, Rounds) {
    let dir = std::env::temp_dir().join(format!("formation-e2e-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let hop = dir.join("hop.toml");
    std::fs::write(&hop, hop_text).unwrap();
    let full = launch(&format!("{tag}_full"), config, args);
    let multi = launch(&format!("{tag}_multi"), hop.to_str().unwrap(), args);
    let _ = std::fs::remove_dir_all(&dir);
    assert_safe_arrival(&full);
    assert_safe_arrival(&multi);
    let (a, b) = (decisions(&full), decisions(&multi));
    assert!(!a.is_empty());
    assert_eq!(a, b, "multi-hop decisions differ from full connectivity");
    let (ra, rb) = (rounds(&full), rounds(&multi));
    assert_eq!(ra.keys().collect::<Vec<_>>(), rb.keys().collect::<Vec<_>>());
    (full, ra, rb)
}

/// Multi-hop in the forest: with r_com = 3.9 m the hexagon (2.8 m across)
/// is one hop, but around the split trunk the two groups' nearest UAVs are
/// 3.71 m apart (the longest edge of the swarm's minimum spanning tree in
/// the full-connectivity run) and their far UAVs out of range, so the
/// swarm-wide exchanges of the split (merge test, membership) take two or
/// more rounds, hop by hop, while the graph stays connected. The mission
/// must take exactly the decisions it takes with full connectivity.
/// (A smaller r_com cuts the graph around the trunk: that is the
/// partition of the fault tests, where decisions differ by design.)
#[test]
fn forest_multi_hop_takes_the_same_decisions_as_full_connectivity() {
    let text = std::fs::read_to_string(swarm_tests::root().join("configs/forest.toml")).unwrap();
    let full_line = "r_com = 100.0";
    assert!(
        text.contains(full_line),
        "forest.toml flies with full connectivity"
    );
    let hop = text.replace(full_line, "r_com = 3.9");
    let (full, ra, rb) = same_decisions_over_hops("fhop", "configs/forest.toml", &hop, &[]);
    let split_steps: std::collections::BTreeSet<u64> = full
        .steps()
        .iter()
        .filter(|r| r["split"] == "1")
        .map(|r| r["step"].parse().unwrap())
        .collect();
    assert!(!split_steps.is_empty(), "the forest splits");
    // Hop by hop: more rounds than with full connectivity in most split
    // steps, for every agent; never fewer anywhere.
    let mut hop_steps = 0;
    for s in &split_steps {
        if (0..6u64).all(|id| rb[&(*s, id)] > ra[&(*s, id)]) {
            hop_steps += 1;
        }
    }
    assert!(
        2 * hop_steps >= split_steps.len(),
        "{hop_steps} of {} split steps ran extra rounds",
        split_steps.len()
    );
    for (k, n) in &ra {
        assert!(rb[k] >= *n, "step/agent {k:?}: {} rounds vs {n}", rb[k]);
    }
}

/// Fig. 3.30: a tunnel only the lattice passes; the team switches to the
/// lattice before it and back to the polygon after it.
#[test]
fn lattice_switch_switches_and_switches_back() {
    // Without and with the separation filter (the same planner, the
    // default turning term in both): with the filter
    // the lattice held at the tunnel's mouth for good until IRIS was
    // seeded with a needle along the heading when stalled (step::iris_seed),
    // and it held two steps of three inside the tunnel (36.46 s) until a
    // region that held no formation was grown again from the needle
    // (step::retry_seed). Issue 12: the filter costs at most 5 % of the
    // mission time. (The thesis's planner, `weights.w_h=0` without the
    // filter, flies it in 25.80 s, the defaults in 30.96 s; BENCHMARKS.md.)
    let mut times = Vec::new();
    for (name, args) in [
        ("switch", &["--set", "safety.enabled=false"][..]),
        ("switch-filter", &[][..]),
    ] {
        let run = launch(name, "configs/lattice-switch.toml", args);
        assert_safe_arrival(&run);
        times.push(f(&run, "mission_time_s"));
        let shapes: Vec<(u64, String)> = run
            .steps()
            .iter()
            .map(|r| (r["step"].parse().unwrap(), r["shape"].clone()))
            .collect();
        assert_eq!(shapes.first().map(|s| s.1.as_str()), Some("polygon"));
        assert_eq!(shapes.last().map(|s| s.1.as_str()), Some("polygon"));
        let lattice: Vec<u64> = shapes
            .iter()
            .filter(|s| s.1 == "lattice")
            .map(|s| s.0)
            .collect();
        assert!(!lattice.is_empty(), "{name}: never switched to the lattice");
        // The switch happens at the tunnel: the steps flown as a lattice
        // are where the waypoint is near or inside it (Y 14 .. 24).
        for r in run.steps().iter().filter(|r| r["shape"] == "lattice") {
            let y: f64 = r["waypoint_y"].parse().unwrap();
            assert!((12.0..=25.0).contains(&y), "{name}: lattice at y = {y}");
        }
    }
    assert!(
        times[1] <= 1.05 * times[0],
        "with the filter {:.2} s, without {:.2} s",
        times[1],
        times[0]
    );
}

/// worldsim in real time over iceoryx2 (twice real time): the forest is
/// flown to the goal with no contact and no disagreement, in about half
/// its simulated time of wall time.
#[test]
fn forest_in_real_time_reaches_the_goal() {
    let run = launch(
        "realtime",
        "configs/forest.toml",
        &[
            "--set",
            "run.mode=\"realtime\"",
            "--set",
            "run.realtime_factor=2",
            "--no-mcap",
        ],
    );
    assert_safe_arrival(&run);
    assert!(f(&run, "mission_time_s") > 20.0, "{}", run.summary);
}
