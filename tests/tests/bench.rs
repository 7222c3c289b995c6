//! `launcher bench` end to end: real agent processes in bench mode. What is
//! asserted is the protocol's outcome (agreement, nothing lost, byte counts
//! that follow from the wire bounds, the lattice's diameter) and the
//! cleanup; never speed (that is BENCHMARKS.md's business).

use serde_json::Value;
use std::path::Path;
use std::process::Command;

/// Runs `launcher bench <args…> --json <tmp>` and returns (exit code,
/// parsed JSON, launcher pid).
fn bench(name: &str, args: &[&str]) -> (i32, Value, u32) {
    let bins = swarm_tests::bin_dir();
    let json = std::env::temp_dir().join(format!("bench-{name}-{}.json", std::process::id()));
    let _ = std::fs::remove_file(&json);
    let child = Command::new(bins.join("launcher"))
        .arg("bench")
        .args(args)
        .arg("--json")
        .arg(&json)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("launcher starts");
    let pid = child.id();
    let out = child.wait_with_output().expect("launcher runs");
    let text = std::fs::read_to_string(&json)
        .unwrap_or_else(|_| panic!("no JSON; stderr: {}", String::from_utf8_lossy(&out.stderr)));
    let _ = std::fs::remove_file(&json);
    (
        out.status.code().unwrap_or(-1),
        serde_json::from_str(&text).expect("JSON"),
        pid,
    )
}

/// No file, socket directory or process of the launcher's bench missions
/// (`bench-<what>-<n>-<launcher pid>-…`) is left.
fn assert_clean(pid: u32) {
    let needle = format!("-{pid}-");
    let mut left = Vec::new();
    for dir in ["/dev/shm", "/tmp/iceoryx2"] {
        walk(Path::new(dir), &needle, &mut left);
    }
    if let Ok(rd) = std::fs::read_dir(std::env::temp_dir()) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with("fc-sock-bench-") && name.contains(&needle) {
                left.push(e.path());
            }
        }
    }
    assert!(left.is_empty(), "left behind: {left:?}");
    for p in std::fs::read_dir("/proc").expect("/proc").flatten() {
        if let Ok(cmd) = std::fs::read(p.path().join("cmdline")) {
            let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
            assert!(
                !(cmd.contains("--mission-id bench-") && cmd.contains(&needle)),
                "leftover process: {cmd}"
            );
        }
    }
}

fn walk(dir: &Path, needle: &str, out: &mut Vec<std::path::PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().to_string();
        if name.contains("bench-") && name.contains(needle) {
            out.push(p.clone());
        }
        if p.is_dir() {
            walk(&p, needle, out);
        }
    }
}

fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64()
        .unwrap_or_else(|| panic!("{k} missing in {v}"))
}

#[test]
fn bench_consensus_complete_graph_agrees_and_counts_bytes_by_the_wire_bounds() {
    let (code, v, pid) = bench(
        "d1",
        &[
            "consensus",
            "--agents",
            "4",
            "--rounds",
            "3",
            "--pings",
            "50",
        ],
    );
    assert_clean(pid);
    assert_eq!(code, 0, "{v}");
    let rows = v.as_array().expect("array");
    assert_eq!(rows.len(), 1, "one object per N");
    let r = &rows[0];
    for k in [
        "agents",
        "diameter",
        "rounds_per_step",
        "round_us",
        "step_us",
        "bytes_per_agent_step",
        "socket_round_us",
        "hop_us",
    ] {
        assert!(!r[k].is_null(), "field {k} missing: {r}");
    }
    for k in ["round_us", "step_us", "socket_round_us"] {
        for q in ["median", "p99", "max"] {
            assert!(r[k][q].is_number(), "{k}.{q}: {r}");
        }
    }
    assert!(r["hop_us"]["median"].is_number());
    // Every round completed (lost 0 below), and a round's latency (from
    // its last send) is a part of its wall time: up to the two clocks'
    // difference (wall vs monotonic, a few µs).
    let median = |k: &str| f(&r[k], "median");
    let (lat, round) = (median("latency_us"), median("round_us"));
    assert!(
        lat.is_finite() && lat <= round + 50.0,
        "latency {lat} vs round {round}: {r}"
    );
    assert_eq!(r["agents"], 4);
    // r_com 100 m over a 2 × 2 lattice of 1 m: complete graph.
    assert_eq!(r["diameter"], 1);
    assert_eq!(r["rounds_per_step"], 2); // one Alg. 3.1 + one Alg. 3.4 round
    assert_eq!(
        r["agree"], true,
        "iceoryx2, socket delta and socket full agree"
    );
    assert_eq!(r["lost_steps"], 0);
    // d = 1: one envelope per exchange. Costs: header 128 + row 64 + 60
    // bins × 16 = 1152 B. Region: 128 + 40 × (20..=60 own + 6 world rows).
    let b = f(r, "bytes_per_agent_step");
    assert!(
        (1152.0 + 128.0 + 40.0 * 26.0..=1152.0 + 128.0 + 40.0 * 66.0).contains(&b),
        "{b}"
    );
    // With one round there is nothing to forward: full == delta.
    assert_eq!(f(r, "bytes_per_agent_step_full"), b);
    assert!(f(r, "shm_bytes") > 0.0);
    assert!(f(r, "rss_kib_max") > 0.0);
}

#[test]
fn bench_consensus_two_hops_full_flooding_sends_more_for_the_same_result() {
    // 2 × 2 hexagonal lattice, r_com 1.05: 0 and 3 are √3 m apart, the other
    // pairs 1 m: d = 2.
    let (code, v, pid) = bench(
        "d2",
        &[
            "consensus",
            "--agents",
            "4",
            "--rounds",
            "3",
            "--r-com",
            "1.05",
            "--pings",
            "50",
        ],
    );
    assert_clean(pid);
    assert_eq!(code, 0, "{v}");
    let r = &v[0];
    assert_eq!(r["diameter"], 2);
    assert_eq!(r["rounds_per_step"], 4);
    assert_eq!(r["agree"], true);
    assert_eq!(r["lost_steps"], 0);
    assert!(f(r, "bytes_per_agent_step_full") > f(r, "bytes_per_agent_step"));
}

#[test]
fn bench_plan_reports_every_stage_beside_the_thesis() {
    let (code, v, pid) = bench("plan", &["plan", "--agents", "3", "--steps", "2"]);
    assert_clean(pid);
    assert_eq!(code, 0, "{v}");
    let r = &v[0];
    assert_eq!(r["agents"], 3);
    for k in ["costs_ms", "iris_ms", "sqp_ms", "lbap_ms", "total_ms"] {
        for q in ["median", "p99", "max"] {
            assert!(f(&r[k], q) >= 0.0, "{k}.{q}");
        }
    }
    // The total per agent and step is the sum of its stages, so its max is
    // at least each stage's median.
    for k in ["costs_ms", "iris_ms", "sqp_ms", "lbap_ms"] {
        assert!(f(&r["total_ms"], "max") >= f(&r[k], "median"), "{k}");
    }
    assert_eq!(r["thesis_mean_ms"], 268.4);
    assert!(
        f(r, "mean_scan_points") > 0.0,
        "the forest scans hit something"
    );
}

#[test]
fn bench_interrupted_leaves_no_process_and_no_file() {
    let bins = swarm_tests::bin_dir();
    let child = Command::new(bins.join("launcher"))
        .args(["bench", "consensus", "--agents", "4", "--rounds", "1000000"])
        .args(["--pings", "20"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("launcher starts");
    let pid = child.id();
    // Wait (polling /proc, bounded) until the four consensus agents run.
    let needle = format!("--mission-id bench-cons-4-{pid}-");
    let t0 = std::time::Instant::now();
    loop {
        let running = std::fs::read_dir("/proc")
            .expect("/proc")
            .flatten()
            .filter(|p| {
                std::fs::read(p.path().join("cmdline"))
                    .map(|c| {
                        String::from_utf8_lossy(&c)
                            .replace('\0', " ")
                            .contains(&needle)
                    })
                    .unwrap_or(false)
            })
            .count();
        if running == 4 {
            break;
        }
        assert!(
            t0.elapsed() < std::time::Duration::from_secs(60),
            "agents did not start ({running} of 4)"
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    // Ctrl-C to the launcher only: it must stop and reap its agents itself.
    let status = Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
    let out = child.wait_with_output().expect("launcher exits");
    assert_ne!(
        out.status.code(),
        Some(0),
        "an interrupted bench is not a success"
    );
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("interrupted"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_clean(pid);
}
