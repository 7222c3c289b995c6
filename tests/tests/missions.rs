//! End to end: the real launcher spawns worldsim and one agent process per
//! UAV over iceoryx2 and flies a scenario; the assertions read what it wrote
//! (summary.json, steps.csv) and the harness checks that no process and no
//! iceoryx2 file of the mission is left behind.

use swarm_tests::{Run, launch};

fn f(run: &Run, key: &str) -> f64 {
    run.summary[key]
        .as_f64()
        .unwrap_or_else(|| panic!("summary.{key} missing: {}\n{}", run.summary, run.stderr))
}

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

/// Goal reached, no collision, no disagreement.
fn assert_safe_arrival(run: &Run) {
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
    assert!(
        f(run, "min_separation_m") >= 0.4,
        "bodies touched: {}",
        run.summary
    );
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

#[test]
fn urban_reaches_the_goal_with_a_split_and_a_merge() {
    let run = launch("urban", "configs/urban.toml", &[]);
    assert_safe_arrival(&run);
    assert!(f(&run, "splits") >= 1.0, "{}", run.summary);
    assert!(f(&run, "merges") >= 1.0, "{}", run.summary);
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

/// A 2.0 m gap that the hexagon passes only rotated (configs/README.md:
/// θ ≥ 0.80 rad at s = 1.0): |rotation| > 0.1 rad somewhere in steps.csv.
#[test]
fn corridor_forces_rotation() {
    let run = launch("rotate", "configs/corridor-rotate.toml", &[]);
    assert_safe_arrival(&run);
    let max_rot = run
        .steps()
        .iter()
        .map(|r| r["rotation"].parse::<f64>().unwrap().abs())
        .fold(0.0, f64::max);
    assert!(max_rot > 0.1, "never rotated: max |rotation| {max_rot}");
    assert!(max_rot >= 0.75, "a 2.0 m gap needs θ ≥ 0.80 rad: {max_rot}");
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
