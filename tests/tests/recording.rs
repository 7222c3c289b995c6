//! The 3-D recording end to end (issue 13): `launcher run` writes
//! `DIR/flight.mcap`, read back by the `mcap` package of PyPI (a reader
//! nobody here wrote) through `tests/read_mcap.py`. Every expected value is
//! computed from `trajectory.csv`, `lidar.jsonl` and `agent_steps.jsonl`
//! here, not from what the launcher reports.
//!
//! The interpreter is `$TEST_PYTHON` (`.ci/run` makes a venv with the
//! package and sets it), else `target/ci-venv/bin/python` when present; a
//! missing interpreter or package fails the test (it never skips).

use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;
use swarm_tests::{Run, launch, root};

const FOREST: &str = "configs/forest.toml";

/// The Python with the `mcap` package.
fn python() -> PathBuf {
    swarm_tests::test_python("mcap.reader", "mcap")
}

/// What `tests/read_mcap.py` read from `file`.
fn read_back(file: &Path) -> Value {
    let out = Command::new(python())
        .arg(root().join("tests/read_mcap.py"))
        .arg(file)
        .output()
        .expect("python starts");
    assert!(
        out.status.success(),
        "read_mcap.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("read_mcap.py prints JSON")
}

/// `trajectory.csv`: (t, [x, y, z]) per UAV id.
fn trajectory(run: &Run) -> BTreeMap<usize, Vec<(f64, [f64; 3])>> {
    let text = std::fs::read_to_string(run.out.join("trajectory.csv")).expect("trajectory.csv");
    let mut per: BTreeMap<usize, Vec<(f64, [f64; 3])>> = BTreeMap::new();
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        per.entry(v[1] as usize)
            .or_default()
            .push((v[0], [v[2], v[3], v[4]]));
    }
    per
}

/// Lines of a JSON-lines file of the run.
fn jsonl(run: &Run, file: &str) -> Vec<Value> {
    std::fs::read_to_string(run.out.join(file))
        .unwrap_or_else(|e| panic!("{file}: {e}"))
        .lines()
        .map(|l| serde_json::from_str(l).expect("json line"))
        .collect()
}

fn ns(t: f64) -> i64 {
    (t * 1e9).round() as i64
}

/// Checks the recording of `run` against its files; returns what was read.
fn check_recording(run: &Run) -> Value {
    let file = run.out.join("flight.mcap");
    let bytes = std::fs::metadata(&file).expect("flight.mcap").len();
    assert!(bytes <= 20_000_000, "flight.mcap is {bytes} bytes");
    let m = read_back(&file);
    let traj = trajectory(run);
    let n = traj.len();
    assert!(n >= 2, "{n} UAVs in trajectory.csv");

    // Channels and schemas.
    let mut want: BTreeMap<String, &str> = BTreeMap::new();
    for t in ["/world", "/groups", "/targets", "/regions"] {
        want.insert(t.into(), "foxglove.SceneUpdate");
    }
    for i in 0..n {
        want.insert(format!("/uav/{i}/tf"), "foxglove.FrameTransform");
        want.insert(format!("/uav/{i}/path"), "foxglove.PosesInFrame");
        want.insert(format!("/uav/{i}/lidar"), "foxglove.PointCloud");
    }
    let channels = m["channels"].as_object().unwrap();
    let got: BTreeSet<&String> = channels.keys().collect();
    assert_eq!(got, want.keys().collect::<BTreeSet<_>>());
    for (topic, schema) in &want {
        let c = &channels[topic];
        assert_eq!(c["schema"], *schema, "{topic}");
        assert_eq!(c["schema_title"], *schema, "{topic}");
        assert_eq!(c["schema_encoding"], "jsonschema", "{topic}");
        assert_eq!(c["message_encoding"], "json", "{topic}");
    }

    // Per UAV: a pose per 50 Hz sample, a path every 10th sample and the
    // last, a point cloud per scan served; the last pose is the last sample.
    let scans = jsonl(run, "lidar.jsonl");
    let steps = jsonl(run, "agent_steps.jsonl");
    let count = |topic: &str| m["counts"][topic].as_u64().unwrap_or(0) as usize;
    for (&i, samples) in &traj {
        let rows = samples.len();
        assert_eq!(count(&format!("/uav/{i}/tf")), rows, "uav {i}");
        let paths = rows.div_ceil(10) + usize::from((rows - 1) % 10 != 0);
        assert_eq!(count(&format!("/uav/{i}/path")), paths, "uav {i}");
        let served: Vec<&Value> = scans.iter().filter(|s| s["id"] == i).collect();
        let planned = steps.iter().filter(|s| s["id"] == i).count();
        assert_eq!(count(&format!("/uav/{i}/lidar")), served.len(), "uav {i}");
        assert!(
            served.len() >= planned && planned > 0,
            "uav {i}: {} scans, {planned} steps",
            served.len()
        );
        let points: u64 = served
            .iter()
            .map(|s| s["points"].as_array().unwrap().len() as u64)
            .sum();
        assert_eq!(
            m["lidar_points"][format!("/uav/{i}/lidar")],
            points,
            "uav {i}"
        );
        let (t_last, p_last) = samples.last().unwrap();
        let tf = &m["last_tf"][format!("/uav/{i}/tf")];
        assert_eq!(tf[3], format!("uav{i}"));
        let path = &m["last_path"][format!("/uav/{i}/path")];
        for k in 0..3 {
            assert!(
                (tf[k].as_f64().unwrap() - p_last[k]).abs() < 1e-9,
                "uav {i}: {tf} vs {p_last:?}"
            );
            assert!(
                (path[k].as_f64().unwrap() - p_last[k]).abs() < 1e-9,
                "uav {i}: {path}"
            );
        }
        assert_eq!(
            m["last_ns"][format!("/uav/{i}/tf")].as_i64().unwrap(),
            ns(*t_last)
        );
        assert_eq!(
            m["first_ns"][format!("/uav/{i}/tf")].as_i64().unwrap(),
            ns(samples[0].0)
        );
    }

    // The time span is the trajectory's: from its first sample to its
    // last, or to a step's scan after it (simulated time runs on between
    // two 50 Hz samples: less than 20 ms).
    let t0 = traj.values().map(|s| s[0].0).fold(f64::INFINITY, f64::min);
    let t1 = traj
        .values()
        .map(|s| s.last().unwrap().0)
        .fold(0.0, f64::max);
    assert_eq!(m["start_ns"].as_i64().unwrap(), ns(t0));
    let end = m["end_ns"].as_i64().unwrap();
    assert!(
        (ns(t1)..ns(t1 + 0.02)).contains(&end),
        "end {end} ns, trajectory ends at {t1} s"
    );

    // One groups / targets / regions update per planning step; the groups
    // of each step as the agents reported them.
    let mut by_step: BTreeMap<u64, BTreeMap<u64, Vec<u64>>> = BTreeMap::new();
    for s in &steps {
        let members: Vec<u64> = s["members"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        by_step
            .entry(s["step"].as_u64().unwrap())
            .or_default()
            .insert(s["group"].as_u64().unwrap(), members);
    }
    for t in ["/groups", "/targets", "/regions"] {
        assert_eq!(count(t), by_step.len(), "{t}");
    }
    let groups = m["groups"].as_array().unwrap();
    for (g, (step, want)) in groups.iter().zip(&by_step) {
        let labels: BTreeSet<String> = want
            .iter()
            .map(|(g, ms)| {
                let ms: Vec<String> = ms.iter().map(u64::to_string).collect();
                format!("group {g}: {}", ms.join(" "))
            })
            .collect();
        let got: BTreeSet<String> = g["labels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| l.as_str().unwrap().to_string())
            .collect();
        assert_eq!(got, labels, "step {step}");
    }
    // Every step's region is drawn: one entity per group, each a closed
    // polytope (at least 4 facets).
    let regions = m["regions"].as_array().unwrap();
    for (r, (step, want)) in regions.iter().zip(&by_step) {
        let facets = r.as_array().unwrap();
        assert_eq!(facets.len(), want.len(), "step {step}: {r}");
        assert!(
            facets.iter().all(|f| f.as_u64().unwrap() >= 4),
            "step {step}: {r}"
        );
    }
    m
}

#[test]
fn forest_recording_reads_back() {
    let run = launch("mcap", FOREST, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let m = check_recording(&run);
    // The forest splits and merges: two groups at some step.
    let most = m["groups"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["labels"].as_array().unwrap().len())
        .max();
    assert_eq!(most, Some(2));
    let html = std::fs::read_to_string(run.out.join("report.html")).expect("report.html");
    assert!(html.contains("<a href=\"flight.mcap\">flight.mcap</a>"));
}

/// Agent 3 is killed while the forest flies split (groups {0, 1, 2} and
/// {3, 4, 5} from step 14): its UAV keeps its pose messages (it hovers as
/// an obstacle), its scans stop, and the last groups no longer hold it.
#[test]
fn recording_of_a_split_and_a_kill_reads_back() {
    let run = launch("mcap-kill", FOREST, &["--kill", "3@step:20"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(
        run.summary["agents_lost"],
        serde_json::json!([3]),
        "{}",
        run.summary
    );
    let m = check_recording(&run);
    let groups = m["groups"].as_array().unwrap();
    assert!(
        groups
            .iter()
            .any(|g| g["labels"].as_array().unwrap().len() >= 2),
        "never split"
    );
    let last = groups.last().unwrap();
    assert_eq!(last["uav_group"]["3"], "none", "{last}");
    // The dead agent's scans end with it: after step 20 (the kill lands
    // once the launcher has read that step, possibly a few steps later),
    // at most two steps after its last record (the step it died in and
    // the one its death was noticed in); the others' go on.
    let lidar3 = m["counts"]["/uav/3/lidar"].as_u64().unwrap();
    let lidar0 = m["counts"]["/uav/0/lidar"].as_u64().unwrap();
    let planned3 = jsonl(&run, "agent_steps.jsonl")
        .iter()
        .filter(|s| s["id"] == 3)
        .count() as u64;
    assert!(
        lidar3 >= 21 && lidar3 <= planned3 + 2,
        "{lidar3} scans of uav 3, {planned3} steps"
    );
    assert!(lidar0 >= lidar3 + 20, "{lidar0} scans of uav 0");
}

#[test]
fn no_mcap_writes_no_recording() {
    let run = launch(
        "mcap-off",
        "tests/configs/faults-three.toml",
        &["--no-mcap"],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.out.join("summary.json").is_file());
    assert!(!run.out.join("flight.mcap").exists());
    let html = std::fs::read_to_string(run.out.join("report.html")).expect("report.html");
    assert!(!html.contains("flight.mcap"));
}
