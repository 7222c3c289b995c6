//! End to end: `launcher campaign` with the real binaries (issue 14 item
//! 3). A few seeds are drawn and flown; every number of `campaign.csv` is
//! checked against what this test recomputes from the flights' own files
//! (trajectory.csv, world.json, steps.csv, the world files), and
//! `campaign.md` and `campaign.svg` against the csv. Bad input exits 2.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use swarm_tests::{OutDir, assert_no_leftovers, bin_dir, csv_rows, margins, obstacle_distance};

/// The campaigns of this file fly one at a time.
static FLIGHTS: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// `launcher campaign <args> --out <tmp> --mission-prefix <unique>`.
fn campaign(tag: &str, args: &[&str]) -> (Output, OutDir, String) {
    let prefix = format!("t-campaign-{tag}-{}", std::process::id());
    let out = std::env::temp_dir().join(format!("formation-e2e-{prefix}"));
    let _ = std::fs::remove_dir_all(&out);
    let output = Command::new(bin_dir().join("launcher"))
        .arg("campaign")
        .args(args)
        .args(["--mission-prefix", &prefix, "--out"])
        .arg(&out)
        .output()
        .expect("launcher starts");
    (output, OutDir(out), prefix)
}

/// The value of `key = …` in a scenario file (the first such line).
fn toml_value(text: &str, key: &str) -> String {
    text.lines()
        .find_map(|l| l.trim().strip_prefix(&format!("{key} = ")))
        .unwrap_or_else(|| panic!("no {key} in {text}"))
        .trim()
        .to_string()
}

fn toml_vec(text: &str, key: &str) -> Vec<f64> {
    toml_value(text, key)
        .trim_matches(|c| c == '[' || c == ']')
        .split(',')
        .map(|x| x.trim().parse().unwrap())
        .collect()
}

fn num(row: &BTreeMap<String, String>, col: &str) -> f64 {
    row[col]
        .parse()
        .unwrap_or_else(|_| panic!("{col} = {:?}", row[col]))
}

/// Per UAV, the path length of trajectory.csv (m).
fn path_lengths(run: &Path) -> Vec<f64> {
    let mut last: BTreeMap<String, [f64; 3]> = BTreeMap::new();
    let mut len: BTreeMap<String, f64> = BTreeMap::new();
    for line in read(&run.join("trajectory.csv")).lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        let p = [2, 3, 4].map(|i| c[i].parse::<f64>().unwrap());
        if let Some(q) = last.insert(c[1].to_string(), p) {
            let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
            *len.entry(c[1].to_string()).or_default() += d;
        }
    }
    len.into_values().collect()
}

/// Each UAV's first trajectory sample.
fn first_positions(run: &Path) -> Vec<[f64; 3]> {
    let mut first: BTreeMap<String, [f64; 3]> = BTreeMap::new();
    for line in read(&run.join("trajectory.csv")).lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        first
            .entry(c[1].to_string())
            .or_insert_with(|| [2, 3, 4].map(|i| c[i].parse::<f64>().unwrap()));
    }
    first.into_values().collect()
}

/// Heading changes per step from steps.csv: per group, between steps k and
/// k + 1 that both have a heading, wrapped to [0°, 180°].
fn heading_changes(run: &Path) -> Vec<f64> {
    let text = read(&run.join("steps.csv"));
    let rows = csv_rows(&text);
    let mut by_group: BTreeMap<String, Vec<(u64, Option<f64>)>> = BTreeMap::new();
    for r in &rows {
        by_group
            .entry(r["group"].clone())
            .or_default()
            .push((r["step"].parse().unwrap(), r["heading_deg"].parse().ok()));
    }
    let mut out = Vec::new();
    for steps in by_group.values_mut() {
        steps.sort_by_key(|s| s.0);
        for w in steps.windows(2) {
            if let ((k0, Some(h0)), (k1, Some(h1))) = (w[0], w[1])
                && k1 == k0 + 1
            {
                let d = (h1 - h0).rem_euclid(360.0);
                out.push(d.min(360.0 - d));
            }
        }
    }
    out
}

fn p95(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let rank = (0.95 * v.len() as f64).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

/// The Wilson 95 % interval in per cent, as campaign.md writes it.
fn wilson_text(k: usize, n: usize) -> String {
    let (k, n, z) = (k as f64, n as f64, 1.959_964_f64);
    let p = k / n;
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z / d * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    format!(
        "{:.1} % – {:.1} %",
        100.0 * (c - h).max(0.0),
        100.0 * (c + h).min(1.0)
    )
}

fn summary_word(outcome: &str) -> &str {
    match outcome {
        "reached_goal" => "arrived",
        "collision" => "contact",
        other => other,
    }
}

/// Checks one campaign's files against the flights; returns the rows.
fn check_campaign(out: &Path, seeds: &[u64], code: i32) -> Vec<BTreeMap<String, String>> {
    let rows = csv_rows(&read(&out.join("campaign.csv")));
    assert_eq!(
        rows.iter()
            .map(|r| num(r, "seed") as u64)
            .collect::<Vec<_>>(),
        seeds
    );
    let arrived = rows.iter().filter(|r| r["outcome"] == "arrived").count();
    assert_eq!(code, if arrived == rows.len() { 0 } else { 1 });
    for r in &rows {
        let seed = &r["seed"];
        let world = PathBuf::from(&r["world"]);
        let run = PathBuf::from(&r["run"]);
        let kills: String = r
            .get("campaign.kills")
            .map(|k| k.split(' ').map(|k| format!(" --kill {k}")).collect())
            .unwrap_or_default();
        assert_eq!(
            r["command"],
            format!("launcher run {}{kills}", world.display())
        );
        // The world file is what was flown: the run's resolved scenario is
        // the file without its comment header.
        let text = read(&world);
        let body: String = text
            .lines()
            .skip_while(|l| l.starts_with('#') || l.is_empty())
            .map(|l| format!("{l}\n"))
            .collect();
        assert_eq!(body, read(&run.join("scenario.toml")), "seed {seed}");
        // The drawn parameters are the file's.
        assert_eq!(toml_value(&text, "uavs"), r["mission.uavs"], "seed {seed}");
        let (start, goal) = (toml_vec(&text, "start"), toml_vec(&text, "goal"));
        assert!(
            (goal[1] - start[1] - num(r, "campaign.length")).abs() < 1e-9,
            "seed {seed}"
        );
        // Outcome: the summary's (and no contact in the recomputed margins).
        let summary: serde_json::Value =
            serde_json::from_str(&read(&run.join("summary.json"))).unwrap();
        let m = margins(&run);
        let radius: f64 = toml_value(&text, "radius").parse().unwrap();
        let contact = m.separation < 2.0 * radius || m.clearance < 0.0;
        let expect = if contact {
            "contact"
        } else {
            summary_word(summary["outcome"].as_str().unwrap())
        };
        assert_eq!(r["outcome"], expect, "seed {seed}");
        // Margins, paths, time and headings, recomputed here.
        let close = |col: &str, v: f64, tol: f64| {
            assert!(
                (num(r, col) - v).abs() <= tol,
                "seed {seed}: {col} {} vs recomputed {v}",
                r[col]
            );
        };
        close("min_separation_m", m.separation, 6e-5);
        close("min_clearance_m", m.clearance, 6e-5);
        let straight = ((goal[0] - start[0]).powi(2)
            + (goal[1] - start[1]).powi(2)
            + (goal[2] - start[2]).powi(2))
        .sqrt();
        close("straight_m", straight, 6e-4);
        let longest = path_lengths(&run).into_iter().fold(0.0, f64::max);
        close("path_ratio", longest / straight, 6e-5);
        let v_pref: f64 = toml_value(&text, "v_pref").parse().unwrap();
        let t = summary["mission_time_s"].as_f64().unwrap();
        close("time_ratio", t / (straight / v_pref), 6e-5);
        let h = heading_changes(&run);
        assert!(!h.is_empty(), "seed {seed}: no heading changes");
        close("heading_change_p95_deg", p95(&h), 6e-4);
        close(
            "heading_change_mean_deg",
            h.iter().sum::<f64>() / h.len() as f64,
            6e-4,
        );
        assert_eq!(
            r["safe_stops"],
            summary["safety"]["safe_stops"].to_string(),
            "seed {seed}"
        );
        // Valid by construction: every UAV of the start formation, and the
        // goal centre, clear of every obstacle of world.json.
        let w: serde_json::Value = serde_json::from_str(&read(&run.join("world.json"))).unwrap();
        let goal = [goal[0], goal[1], goal[2]];
        for (p, what) in first_positions(&run)
            .into_iter()
            .map(|p| (p, "a UAV at the start"))
            .chain([(goal, "the goal")])
        {
            for o in w["obstacles"].as_array().unwrap() {
                let d = obstacle_distance(o, p);
                assert!(d > radius, "seed {seed}: {what} {p:?} is {d} m from {o}");
            }
        }
    }
    // campaign.md: the success rate, its interval, every failure with its
    // reproducing command.
    let md = read(&out.join("campaign.md"));
    assert!(
        md.contains(&format!("**{arrived} of {} worlds arrived**", rows.len())),
        "{md}"
    );
    assert!(md.contains(&wilson_text(arrived, rows.len())), "{md}");
    for r in rows.iter().filter(|r| r["outcome"] != "arrived") {
        assert!(
            md.lines().any(
                |l| l.starts_with(&format!("| {} | {} |", r["seed"], r["outcome"]))
                    && l.contains(&format!("`{}`", r["command"]))
            ),
            "failure of seed {} missing: {md}",
            r["seed"]
        );
    }
    // campaign.svg: one marker per world with the csv's outcome and ratio.
    let svg = read(&out.join("campaign.svg"));
    let doc = roxmltree::Document::parse(&svg).expect("campaign.svg is XML");
    let markers: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("circle") && n.attribute("class") == Some("world"))
        .collect();
    assert_eq!(markers.len(), rows.len());
    for (m, r) in markers.iter().zip(&rows) {
        assert_eq!(m.attribute("data-seed"), Some(r["seed"].as_str()));
        assert_eq!(m.attribute("data-outcome"), Some(r["outcome"].as_str()));
        assert_eq!(m.attribute("data-ratio"), Some(r["time_ratio"].as_str()));
    }
    rows
}

#[test]
fn a_small_forest_campaign_matches_its_flights() {
    let _turn = FLIGHTS.lock().unwrap_or_else(|e| e.into_inner());
    let (o, out, prefix) = campaign(
        "forest",
        &[
            "--template",
            "forest",
            "--seeds",
            "1..3",
            "--set",
            "campaign.length=25..30",
            "--set",
            "weights.w_t=0.8..1.2",
        ],
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    for seed in 1..=3 {
        assert_no_leftovers(&format!("{prefix}-{seed}"));
        // Not a terminal: one plain progress line per flight.
        assert!(
            stderr.contains(&format!("{seed}/3 seed {seed}: ")),
            "{stderr}"
        );
    }
    let rows = check_campaign(&out, &[1, 2, 3], o.status.code().unwrap_or(-1));
    for r in &rows {
        let w_t = num(r, "weights.w_t");
        assert!((0.8..=1.2).contains(&w_t), "{w_t}");
        let text = read(Path::new(&r["world"]));
        assert_eq!(toml_value(&text, "w_t").parse::<f64>().unwrap(), w_t);
        let len = num(r, "campaign.length");
        assert!((25.0..=30.0).contains(&len));
        let uavs = num(r, "mission.uavs");
        assert!((3.0..=8.0).contains(&uavs));
    }
    // Drawn per seed: the three worlds differ.
    let distinct: std::collections::BTreeSet<String> = rows
        .iter()
        .map(|r| format!("{} {}", r["campaign.length"], r["campaign.trunks"]))
        .collect();
    assert_eq!(distinct.len(), 3);
}

/// `--kills 2`: two agents of every world are killed at steps drawn from
/// the seed (distinct ids, the first at step 3..=40, the next 1..=20
/// later); the kills are in the csv and the reproducing command, and
/// every kill the flight reached was injected and lost that agent.
#[test]
fn a_campaign_with_kills_kills_what_it_lists() {
    let _turn = FLIGHTS.lock().unwrap_or_else(|e| e.into_inner());
    let (o, out, prefix) = campaign(
        "kills",
        &[
            "--template",
            "forest",
            "--seeds",
            "5..6",
            "--kills",
            "2",
            "--set",
            "campaign.length=25..30",
        ],
    );
    for seed in 5..=6 {
        assert_no_leftovers(&format!("{prefix}-{seed}"));
    }
    let rows = check_campaign(&out, &[5, 6], o.status.code().unwrap_or(-1));
    let mut injected = 0;
    for r in &rows {
        let uavs = num(r, "mission.uavs") as u64;
        let kills: Vec<(u64, u64)> = r["campaign.kills"]
            .split(' ')
            .map(|k| {
                let (id, step) = k.split_once("@step:").expect("ID@step:K");
                (id.parse().unwrap(), step.parse().unwrap())
            })
            .collect();
        assert_eq!(kills.len(), 2, "{r:?}");
        assert_ne!(kills[0].0, kills[1].0, "{r:?}");
        assert!(kills.iter().all(|(id, _)| *id < uavs), "{r:?}");
        assert!((3..=40).contains(&kills[0].1), "{r:?}");
        assert!((1..=20).contains(&(kills[1].1 - kills[0].1)), "{r:?}");
        let summary: serde_json::Value =
            serde_json::from_str(&read(&Path::new(&r["run"]).join("summary.json"))).unwrap();
        let steps = summary["steps"].as_u64().unwrap();
        let lost: Vec<u64> = summary["agents_lost"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        for (id, step) in kills.iter().filter(|(_, k)| *k + 1 < steps) {
            assert!(
                lost.contains(id),
                "kill {id}@step:{step} not lost: {summary}"
            );
            injected += 1;
        }
        // Nobody else was lost.
        assert!(
            lost.iter().all(|id| kills.iter().any(|(k, _)| k == id)),
            "{summary}"
        );
    }
    assert!(injected >= 2, "no kill was reached");
}

/// A lone survivor in a random city: seed 2 of the urban template with
/// two of its three agents killed. Its IRIS region had 366 rows, more
/// than a region may send (256); the union refused its own contribution
/// and the agent left ("own contribution rejected: TooLong"): all agents
/// lost. Now the step plans on the last region and the survivor arrives.
#[test]
fn a_lone_survivor_with_a_region_too_big_to_send_still_arrives() {
    let _turn = FLIGHTS.lock().unwrap_or_else(|e| e.into_inner());
    let (o, out, prefix) = campaign(
        "lone",
        &["--template", "urban", "--seeds", "2", "--kills", "2"],
    );
    assert_no_leftovers(&format!("{prefix}-2"));
    let rows = check_campaign(&out, &[2], o.status.code().unwrap_or(-1));
    assert_eq!(rows[0]["mission.uavs"], "3", "{:?}", rows[0]);
    assert_eq!(rows[0]["outcome"], "arrived", "{:?}", rows[0]);
    // The case was met: a region too big to send, flown on the last one.
    let steps = read(&Path::new(&rows[0]["run"]).join("agent_steps.jsonl"));
    assert!(
        steps.contains("a region may send"),
        "no oversized region: the world no longer tests it"
    );
}

#[test]
fn a_failed_world_is_listed_with_its_command_and_exits_1() {
    let _turn = FLIGHTS.lock().unwrap_or_else(|e| e.into_inner());
    // Five steps cannot reach a goal 40 m away: a timeout.
    let (o, out, prefix) = campaign(
        "urban",
        &[
            "--template",
            "urban",
            "--seeds",
            "4",
            "--set",
            "mission.max_steps=5",
            "--set",
            "campaign.length=40",
        ],
    );
    assert_no_leftovers(&format!("{prefix}-4"));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    let rows = check_campaign(&out, &[4], 1);
    assert_eq!(rows[0]["outcome"], "timeout");
    // The world file flies as a user types it: validate accepts it.
    let v = Command::new(bin_dir().join("launcher"))
        .args(["validate", &rows[0]["world"]])
        .output()
        .unwrap();
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));
}

/// A SIGTERM to the campaign alone (not its process group) stops it: the
/// runs in flight are ended and clean up, no further world is flown, the
/// result lists only the worlds flown to their end, and it exits 1.
/// Before, the campaign died and its runs flew on as orphans; and Ctrl-C
/// on a terminal ended the runs in flight but the campaign flew the next.
#[test]
fn a_terminated_campaign_ends_its_runs_and_starts_no_more() {
    let _turn = FLIGHTS.lock().unwrap_or_else(|e| e.into_inner());
    let prefix = format!("t-campaign-term-{}", std::process::id());
    let out = OutDir(std::env::temp_dir().join(format!("formation-e2e-{prefix}")));
    let _ = std::fs::remove_dir_all(&out.0);
    // Link faults make each flight last tens of seconds of wall time.
    let mut child = Command::new(bin_dir().join("launcher"))
        .args([
            "campaign",
            "--template",
            "forest",
            "--seeds",
            "1..6",
            "--jobs",
            "2",
        ])
        .args(["--set", "comms.link_faults=delay=20ms,jitter=5ms,loss=2%"])
        .args(["--mission-prefix", &prefix, "--out"])
        .arg(&out.0)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("launcher starts");
    // Wait until both first worlds have agents flying.
    let started = std::time::Instant::now();
    let flying = |seed: u32| {
        swarm_tests::mission_processes(&format!("{prefix}-{seed}"))
            .iter()
            .any(|c| c.contains("agent"))
    };
    while !(flying(1) && flying(2)) {
        assert!(
            started.elapsed() < std::time::Duration::from_secs(120),
            "the campaign's first runs never flew"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the campaign ended early"
        );
        // A look at the process table every 50 ms, not a fixed wait.
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(killed.success());
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("campaign interrupted: 0 of 6 worlds flown"),
        "{stderr}"
    );
    for seed in 1..=6 {
        assert_no_leftovers(&format!("{prefix}-{seed}"));
    }
    // Seeds 3..=6 never started; the csv holds no world (none ended).
    for seed in 3..=6 {
        assert!(
            !out.0.join("runs").join(format!("seed-{seed}")).exists(),
            "seed {seed} was flown after the stop"
        );
    }
    let csv = read(&out.0.join("campaign.csv"));
    assert_eq!(csv_rows(&csv).len(), 0, "{csv}");
}

#[test]
fn bad_input_exits_2_with_a_message() {
    for (line, says) in [
        ("--template jungle", "unknown template"),
        ("--template forest --seeds 5..1", "--seeds 5..1"),
        ("--template forest --seeds one..3", "not a seed"),
        ("--template forest --set weights.w_t=1..x", "not a number"),
        ("--template forest --set weights.w_t=2..1", "LO is greater"),
        ("--template forest --set weights.nope=1", "weights.nope"),
        ("--template forest --set campaign.nope=1..2", "unknown key"),
        ("--template urban --set campaign.trunks=30", "unknown key"),
        ("--template forest --set weights.w_t", "KEY=LO..HI"),
        ("--template forest --jobs 0", "--jobs"),
    ] {
        let args: Vec<&str> = line.split_whitespace().collect();
        let (o, out, _) = campaign("bad", &args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        // Nothing was flown or written.
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}
