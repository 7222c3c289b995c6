//! Helpers for the end-to-end tests in `tests/`: run the real `launcher`
//! binary (built by `cargo build --release`) on a scenario with a unique
//! mission id, and read what it wrote.

pub mod checks;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Directory holding the workspace binaries of the profile the tests were
/// built with (`target/<profile>/`, next to `deps/` where test binaries live).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target/<profile>")
        .to_path_buf();
    for b in ["launcher", "agent", "worldsim"] {
        assert!(
            dir.join(b).is_file(),
            "{} missing in {}: build the binaries first (cargo build --workspace --release --bins)",
            b,
            dir.display()
        );
    }
    dir
}

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

/// A mission id unique to this test and process.
pub fn mission_id(test: &str) -> String {
    format!("t-{}-{}", test.replace('_', "-"), std::process::id())
}

/// True under CI: the environment variable `CI` is set to anything but
/// empty, `0` or `false` (CI runs `.ci/run` with `CI=true`).
pub fn under_ci() -> bool {
    is_ci(std::env::var("CI").ok().as_deref())
}

fn is_ci(value: Option<&str>) -> bool {
    value.is_some_and(|v| !matches!(v.trim().to_ascii_lowercase().as_str(), "" | "0" | "false"))
}

/// A tool a test needs is missing (`what`: which, and how to install it).
/// Under CI that is a failure (a test never passes by skipping); elsewhere
/// the test says so on stderr and the caller returns.
pub fn tool_missing(what: &str) {
    missing_tool(under_ci(), what);
}

fn missing_tool(ci: bool, what: &str) {
    assert!(!ci, "{what}: under CI a missing tool fails the test");
    eprintln!("SKIPPED: {what}");
}

/// Whether the tests run as root (`--netns` and `--throttle` need it).
pub fn is_root() -> bool {
    unsafe extern "C" {
        fn geteuid() -> u32;
    }
    // SAFETY: geteuid(2) has no preconditions and cannot fail.
    unsafe { geteuid() == 0 }
}

/// A Python interpreter that can `import module` (a PyPI package the
/// tests read the run's output with, as an outside user would):
/// `$TEST_PYTHON`, else `target/ci-venv/bin/python` (`.ci/run` makes that
/// venv). Missing, or without the package, the test fails: it never skips.
pub fn test_python(module: &str, package: &str) -> PathBuf {
    let venv = root().join("target/ci-venv/bin/python");
    let py = match std::env::var_os("TEST_PYTHON") {
        Some(p) => PathBuf::from(p),
        None if venv.is_file() => venv,
        None => panic!(
            "TEST_PYTHON is not set and {} does not exist: this test needs a Python with the \
             `{package}` package (python3 -m venv target/ci-venv && \
             target/ci-venv/bin/pip install {package}; .ci/run does this)",
            venv.display()
        ),
    };
    let ok = Command::new(&py)
        .args(["-c", &format!("import {module}")])
        .status()
        .is_ok_and(|s| s.success());
    assert!(
        ok,
        "{} cannot import {module} (pip install {package} into it)",
        py.display()
    );
    py
}

/// What one `launcher run` produced.
pub struct Run {
    /// Exit code of the launcher.
    pub code: i32,
    /// Output directory.
    pub out: PathBuf,
    /// Parsed summary.json.
    pub summary: Value,
    /// Launcher's stderr.
    pub stderr: String,
}

/// A passed test's output directory goes with its `Run`; a failed one's
/// (the thread is panicking) stays in the temp dir for a look.
impl Drop for Run {
    fn drop(&mut self) {
        remove_unless_panicking(&self.out);
    }
}

/// Removes `dir` unless the current thread is panicking (a failing test's
/// output stays for a look).
pub fn remove_unless_panicking(dir: &Path) {
    if !std::thread::panicking() {
        let _ = std::fs::remove_dir_all(dir);
    }
}

/// An output directory a test made itself (not through [`launch`]):
/// removed when this guard goes, unless the test is failing.
pub struct OutDir(pub PathBuf);

impl Drop for OutDir {
    fn drop(&mut self) {
        remove_unless_panicking(&self.0);
    }
}

impl std::ops::Deref for OutDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Run {
    /// steps.csv as rows of (header → value) maps.
    pub fn steps(&self) -> Vec<std::collections::BTreeMap<String, String>> {
        csv_rows(&std::fs::read_to_string(self.out.join("steps.csv")).expect("steps.csv"))
    }
}

/// The rows of CSV `text` without quoted fields, as (header → value) maps;
/// a row with more or fewer cells than the header fails the test.
pub fn csv_rows(text: &str) -> Vec<std::collections::BTreeMap<String, String>> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            assert_eq!(cells.len(), header.len(), "CSV row {l:?}: cells ≠ header");
            header
                .iter()
                .map(|h| h.to_string())
                .zip(cells.into_iter().map(str::to_string))
                .collect()
        })
        .collect()
}

/// Missions of one test binary fly one at a time: each is 1 + N processes
/// on a 2-core machine, and the lockstep rounds have timeouts.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Runs `launcher run <config> --mission-id <id> --out <tmp> <extra…>`.
pub fn launch(test: &str, config: &str, extra: &[&str]) -> Run {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let bins = bin_dir();
    let id = mission_id(test);
    let out = std::env::temp_dir().join(format!("formation-e2e-{id}"));
    let _ = std::fs::remove_dir_all(&out);
    let cfg = root().join(config);
    let output = Command::new(bins.join("launcher"))
        .arg("run")
        .arg(&cfg)
        .args(["--mission-id", &id, "--out"])
        .arg(&out)
        .args(extra)
        .output()
        .expect("launcher starts");
    let stderr = String::from_utf8_lossy(&output.stderr).to_string();
    let summary = std::fs::read_to_string(out.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null);
    assert_no_leftovers(&id);
    Run {
        code: output.status.code().unwrap_or(-1),
        out,
        summary,
        stderr,
    }
}

/// Reads a launcher's `--progress` stderr until its first step line:
/// the mission flies. Fails the test when the stream ends first. Returns
/// what was read.
pub fn wait_until_flying(err: &mut impl std::io::BufRead) -> String {
    let mut seen = Vec::new();
    while !String::from_utf8_lossy(&seen).contains("step ") {
        let mut chunk = Vec::new();
        assert!(
            err.read_until(b'\r', &mut chunk).expect("launcher stderr") > 0,
            "mission ended early: {}",
            String::from_utf8_lossy(&seen)
        );
        seen.extend_from_slice(&chunk);
    }
    String::from_utf8_lossy(&seen).into_owned()
}

/// The iceoryx2 files (shared memory, node and service files) that name
/// `mission`.
pub fn mission_files(mission: &str) -> Vec<PathBuf> {
    let mut left = Vec::new();
    for dir in ["/dev/shm", "/tmp/iceoryx2"] {
        walk(Path::new(dir), mission, &mut left);
    }
    left
}

/// Running (not zombie) processes whose command line names `mission`.
pub fn mission_processes(mission: &str) -> Vec<String> {
    let mut found = Vec::new();
    let Ok(procs) = std::fs::read_dir("/proc") else {
        return found;
    };
    for p in procs.flatten() {
        if let Ok(cmd) = std::fs::read(p.path().join("cmdline")) {
            let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
            if cmd.contains(&format!("--mission-id {mission} ")) {
                found.push(cmd);
            }
        }
    }
    found
}

/// No process of this mission is running, no iceoryx2 file names it and
/// no cgroup of its `--throttle` is left.
pub fn assert_no_leftovers(mission: &str) {
    let left = mission_files(mission);
    assert!(
        left.is_empty(),
        "leftover iceoryx2 files of {mission}: {left:?}"
    );
    if let Some(cmd) = mission_processes(mission).first() {
        panic!("leftover process of {mission}: {cmd}");
    }
    let groups = mission_cgroups(mission);
    assert!(
        groups.is_empty(),
        "leftover cgroups of {mission}: {groups:?}"
    );
}

/// The CPU cgroups `launcher run --throttle` made for `mission`
/// (`fc-<mission>-agent-<id>`, cgroup v1 or v2).
pub fn mission_cgroups(mission: &str) -> Vec<PathBuf> {
    let prefix = format!("fc-{mission}-");
    ["cpu", "cpu,cpuacct", "", "unified"]
        .iter()
        .map(|d| Path::new("/sys/fs/cgroup").join(d))
        .filter_map(|d| std::fs::read_dir(d).ok())
        .flat_map(|rd| rd.flatten().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with(&prefix))
        })
        .collect()
}

fn walk(dir: &Path, needle: &str, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.to_string_lossy().contains(needle) {
            out.push(p.clone());
        }
        if p.is_dir() {
            walk(&p, needle, out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ci_is_any_value_but_empty_zero_or_false() {
        for (v, ci) in [
            (None, false),
            (Some(""), false),
            (Some("0"), false),
            (Some("false"), false),
            (Some("FALSE"), false),
            (Some("true"), true),
            (Some("1"), true),
            (Some("yes"), true),
        ] {
            assert_eq!(is_ci(v), ci, "CI={v:?}");
        }
    }

    #[test]
    #[should_panic(expected = "under CI a missing tool fails the test")]
    fn a_missing_tool_fails_under_ci() {
        missing_tool(true, "chromium is not installed");
    }

    #[test]
    fn a_missing_tool_outside_ci_is_a_message() {
        missing_tool(false, "chromium is not installed");
    }
}

/// What the test harness recomputes of a flight from `trajectory.csv` and
/// `world.json` alone (the launcher's summary is not consulted).
#[derive(Clone, Copy, Debug)]
pub struct Margins {
    /// Smallest distance between two UAV centres at one sample (m).
    pub separation: f64,
    /// Smallest distance from a UAV body (sphere of `vehicle_radius`) to
    /// an obstacle's surface (m); negative: inside.
    pub clearance: f64,
}

/// Distance from `p` to an obstacle of `world.json` (negative inside).
pub fn obstacle_distance(o: &Value, p: [f64; 3]) -> f64 {
    let v = |k: &str, i: usize| o[k][i].as_f64().unwrap_or(f64::NAN);
    match o["type"].as_str() {
        Some("cylinder") => {
            let d = (p[0] - v("center", 0)).hypot(p[1] - v("center", 1))
                - o["radius"].as_f64().unwrap_or(f64::NAN);
            let above = p[2] - o["height"].as_f64().unwrap_or(f64::NAN);
            if above > 0.0 {
                d.max(0.0).hypot(above)
            } else {
                d
            }
        }
        Some("box") => {
            let yaw = o["yaw_deg"].as_f64().unwrap_or(0.0).to_radians();
            let (dx, dy) = (p[0] - v("center", 0), p[1] - v("center", 1));
            let local = [
                dx * yaw.cos() + dy * yaw.sin(),
                -dx * yaw.sin() + dy * yaw.cos(),
                p[2] - v("center", 2),
            ];
            let q: Vec<f64> = (0..3)
                .map(|i| local[i].abs() - v("size", i) / 2.0)
                .collect();
            let outside = q.iter().map(|x| x.max(0.0).powi(2)).sum::<f64>().sqrt();
            if outside > 0.0 {
                outside
            } else {
                q.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            }
        }
        Some("sphere") => {
            let c = [v("center", 0), v("center", 1), v("center", 2)];
            let d2: f64 = (0..3).map(|i| (p[i] - c[i]).powi(2)).sum();
            d2.sqrt() - o["radius"].as_f64().unwrap_or(f64::NAN)
        }
        _ => f64::NAN,
    }
}

/// The flight's [`Margins`], recomputed from the run directory's files.
pub fn margins(out: &Path) -> Margins {
    let world: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("world.json")).expect("world.json"))
            .expect("world.json is JSON");
    let r = world["vehicle_radius"].as_f64().expect("vehicle_radius");
    let obstacles = world["obstacles"].as_array().cloned().unwrap_or_default();
    let text = std::fs::read_to_string(out.join("trajectory.csv")).expect("trajectory.csv");
    let mut at: std::collections::BTreeMap<String, Vec<[f64; 3]>> = Default::default();
    for line in text.lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        if c.len() < 5 {
            continue;
        }
        let p = [2, 3, 4].map(|i| c[i].parse::<f64>().unwrap_or(f64::NAN));
        at.entry(c[0].to_string()).or_default().push(p);
    }
    let (mut separation, mut clearance) = (f64::INFINITY, f64::INFINITY);
    for ps in at.values() {
        for (i, p) in ps.iter().enumerate() {
            for o in &obstacles {
                clearance = clearance.min(obstacle_distance(o, *p) - r);
            }
            for q in &ps[i + 1..] {
                let d2: f64 = (0..3).map(|k| (p[k] - q[k]).powi(2)).sum();
                separation = separation.min(d2.sqrt());
            }
        }
    }
    Margins {
        separation,
        clearance,
    }
}
