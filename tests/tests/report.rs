//! End to end: the plots, `report.html` and `launcher sweep` that a real
//! mission leaves behind (issue 7). The SVG files are parsed as XML and
//! checked against the run's own data files (trajectory.csv, steps.csv,
//! summary.json); `report.html` is rendered in headless Chromium (a
//! missing `chromium` fails the test under CI, else it is skipped with a
//! message).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use swarm_tests::{Run, assert_no_leftovers, bin_dir, launch, root};

/// The missions of this file fly one at a time (the sweep test starts its
/// missions outside the harness's lock).
static MISSIONS: std::sync::Mutex<()> = std::sync::Mutex::new(());

const SCENARIO: &str = "configs/corridor-shrink.toml";

const PLOTS: [&str; 9] = [
    "top.svg",
    "regions.svg",
    "x.svg",
    "y.svg",
    "z.svg",
    "split.svg",
    "size.svg",
    "rotation.svg",
    "planning.svg",
];

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Parses `text` as XML and checks that the root is an SVG element.
fn parse_svg<'a>(name: &str, text: &'a str) -> roxmltree::Document<'a> {
    let doc = roxmltree::Document::parse(text).unwrap_or_else(|e| panic!("{name} is not XML: {e}"));
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg", "{name}");
    assert_eq!(
        root.tag_name().namespace(),
        Some("http://www.w3.org/2000/svg"),
        "{name}"
    );
    doc
}

fn with_class<'a, 'i>(
    doc: &'a roxmltree::Document<'i>,
    tag: &'a str,
    class: &'a str,
) -> impl Iterator<Item = roxmltree::Node<'a, 'i>> + 'a {
    doc.descendants()
        .filter(move |n| n.has_tag_name(tag) && n.attribute("class") == Some(class))
}

fn points(n: &roxmltree::Node) -> Vec<(f64, f64)> {
    n.attribute("points")
        .unwrap_or("")
        .split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',').expect("x,y");
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect()
}

/// Samples per UAV id in trajectory.csv.
fn samples_per_uav(out: &Path, uavs: usize) -> Vec<usize> {
    let mut n = vec![0; uavs];
    for line in read(&out.join("trajectory.csv")).lines().skip(1) {
        let id: usize = line.split(',').nth(1).unwrap().parse().unwrap();
        n[id] += 1;
    }
    n
}

/// `p` inside the convex polygon `poly` (either orientation), with a
/// tolerance of `tol` px for the 0.1 px rounding of the files.
fn inside_convex(poly: &[(f64, f64)], p: (f64, f64), tol: f64) -> bool {
    let n = poly.len();
    let mut sign = 0.0;
    let area: f64 = (0..n)
        .map(|i| poly[i].0 * poly[(i + 1) % n].1 - poly[(i + 1) % n].0 * poly[i].1)
        .sum();
    if area > 0.0 {
        sign = 1.0;
    } else if area < 0.0 {
        sign = -1.0;
    }
    (0..n).all(|i| {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt().max(1e-9);
        let cross = (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0);
        sign * cross / len >= -tol
    })
}

fn mission(test: &str, config: &str) -> Run {
    let _turn = MISSIONS.lock().unwrap_or_else(|e| e.into_inner());
    launch(test, config, &[])
}

#[test]
fn run_writes_valid_plots_and_a_report_with_the_summary_numbers() {
    let run = mission("report-plots", SCENARIO);
    assert_eq!(run.code, 0, "{}\n{}", run.summary, run.stderr);
    let uavs = run.summary["uavs"].as_u64().unwrap() as usize;
    let plots = run.out.join("plots");
    let mut texts = Vec::new();
    for name in PLOTS {
        let text = read(&plots.join(name));
        parse_svg(name, &text);
        texts.push(text);
    }

    // Top view: one path per UAV, with every trajectory sample.
    let top = parse_svg("top.svg", &texts[0]);
    let paths: Vec<_> = with_class(&top, "polyline", "uav-path").collect();
    assert_eq!(paths.len(), uavs, "one path per UAV");
    let ids: BTreeSet<usize> = paths
        .iter()
        .map(|p| p.attribute("data-uav").unwrap().parse().unwrap())
        .collect();
    assert_eq!(ids, (0..uavs).collect());
    let samples = samples_per_uav(&run.out, uavs);
    for p in &paths {
        let id: usize = p.attribute("data-uav").unwrap().parse().unwrap();
        assert_eq!(points(p).len(), samples[id], "UAV {id}'s path");
    }
    // The corridor's two walls are cut at flight altitude (boxes 6 m tall).
    assert_eq!(with_class(&top, "polygon", "obstacle").count(), 2);
    assert_eq!(with_class(&top, "rect", "start").count(), 1);
    assert_eq!(with_class(&top, "polygon", "goal").count(), 1);

    // X, Y, Z over time: one line per UAV each.
    for (k, name) in ["x.svg", "y.svg", "z.svg"].iter().enumerate() {
        let doc = parse_svg(name, &texts[2 + k]);
        let ids: BTreeSet<usize> = with_class(&doc, "polyline", "uav-line")
            .map(|p| p.attribute("data-uav").unwrap().parse().unwrap())
            .collect();
        assert_eq!(ids, (0..uavs).collect(), "{name}");
    }

    // Size and rotation: one line per group id of steps.csv.
    let groups: BTreeSet<String> = run.steps().iter().map(|r| r["group"].clone()).collect();
    for (name, text) in [("size.svg", &texts[6]), ("rotation.svg", &texts[7])] {
        let doc = parse_svg(name, text);
        let got: BTreeSet<String> = with_class(&doc, "polyline", "group-line")
            .map(|p| p.attribute("data-group").unwrap().to_string())
            .collect();
        assert_eq!(got, groups, "{name}");
    }

    // Region snapshots: ≥ 5 panels (5 evenly spread steps), each with a
    // region, and every target inside its panel's region cut (targets are
    // formation vertices inside the shrunk region at flight altitude).
    let reg = parse_svg("regions.svg", &texts[1]);
    let panels: Vec<_> = with_class(&reg, "g", "panel").collect();
    assert!(panels.len() >= 5, "{} panels", panels.len());
    let mut held = 0;
    for panel in &panels {
        let step = panel.attribute("data-step").unwrap();
        let polys: Vec<Vec<(f64, f64)>> = panel
            .descendants()
            .filter(|n| n.attribute("class") == Some("region"))
            .map(|n| points(&n))
            .collect();
        assert!(!polys.is_empty(), "step {step}: no region");
        let targets: Vec<(f64, f64)> = panel
            .descendants()
            .filter(|n| n.attribute("class") == Some("target"))
            .map(|n| {
                (
                    n.attribute("cx").unwrap().parse().unwrap(),
                    n.attribute("cy").unwrap().parse().unwrap(),
                )
            })
            .collect();
        assert_eq!(targets.len(), uavs, "step {step}: one target per UAV");
        if panel.attribute("data-held") == Some("1") {
            held += 1;
            continue;
        }
        for t in targets {
            assert!(
                polys.iter().any(|p| inside_convex(p, t, 0.6)),
                "step {step}: target {t:?} outside every region {polys:?}"
            );
        }
    }
    assert!(
        held * 2 <= panels.len(),
        "{held} of {} panels hold",
        panels.len()
    );

    // report.html: self-contained, every plot inlined, summary numbers.
    let html = read(&run.out.join("report.html"));
    assert_eq!(html.matches("<svg ").count(), PLOTS.len());
    for banned in ["<script", " src=", "href=\"http", "url(http", "@import"] {
        assert!(!html.contains(banned), "report.html has {banned}");
    }
    let s = &run.summary;
    let f = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("{k}"));
    let mut expect = vec![
        s["outcome"].as_str().unwrap().to_string(),
        format!("{:.2}", f("mission_time_s")),
        format!("{:.3}", f("min_obstacle_clearance_m")),
        format!("{:.3}", f("min_separation_m")),
        format!("{} / {}", s["splits"], s["merges"]),
        format!("{:.3}", f("delta_t_m")),
        format!("{:.3}", f("delta_s_m")),
        format!("{:.3}", f("delta_r_rad")),
    ];
    for key in ["planning_ms", "step_wall_ms"] {
        let st = &s[key];
        expect.push(format!(
            "{:.2} / {:.2} / {:.2}",
            st["mean"].as_f64().unwrap(),
            st["p99"].as_f64().unwrap(),
            st["max"].as_f64().unwrap()
        ));
    }
    for p in s["path_length_m"].as_array().unwrap() {
        expect.push(format!("{:.2}", p.as_f64().unwrap()));
    }
    for e in &expect {
        assert!(html.contains(e.as_str()), "report.html lacks {e}");
    }

    render_in_chromium(&run.out.join("report.html"), &expect);
}

/// Renders `page` in headless Chromium (where the `chromium` package is not
/// installed: a failure under CI, else skipped with a message): the DOM Chromium builds must hold
/// the summary table, every inlined SVG and the numbers, and a screenshot
/// must be a PNG of the requested size.
fn render_in_chromium(page: &Path, expect: &[String]) {
    let path = std::env::var_os("PATH").unwrap_or_default();
    let Some(chromium) = std::env::split_paths(&path)
        .flat_map(|d| ["chromium", "chromium-browser"].map(|c| d.join(c)))
        .find(|p| p.is_file())
    else {
        swarm_tests::tool_missing(
            "chromium is not installed (apt-get install chromium); report.html was not rendered",
        );
        return;
    };
    let profile = std::env::temp_dir().join(format!("report-chromium-{}", std::process::id()));
    let url = format!("file://{}", page.canonicalize().unwrap().display());
    let base = |extra: &[&str]| -> std::process::Output {
        let mut c = Command::new("timeout");
        c.arg("120")
            .arg(&chromium)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--hide-scrollbars",
                "--no-first-run",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .args(extra)
            .arg(&url);
        c.output().expect("chromium starts")
    };
    let dom = base(&["--dump-dom"]);
    assert!(
        dom.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&dom.stderr)
    );
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert!(
        dom.contains("id=\"summary\""),
        "no summary table in the DOM"
    );
    assert_eq!(dom.matches("<svg ").count(), PLOTS.len(), "SVGs in the DOM");
    for e in expect {
        assert!(dom.contains(e.as_str()), "rendered DOM lacks {e}");
    }
    let png = profile.join("report.png");
    let shot = base(&[
        &format!("--screenshot={}", png.display()),
        "--window-size=1200,2400",
    ]);
    assert!(
        shot.status.success(),
        "{}",
        String::from_utf8_lossy(&shot.stderr)
    );
    let bytes = std::fs::read(&png).expect("screenshot written");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    assert_eq!((be(16), be(20)), (1200, 2400), "IHDR width, height");
    let _ = std::fs::remove_dir_all(&profile);
}

/// Rows of a CSV file as (header → value) maps.
fn csv_rows(path: &Path) -> Vec<std::collections::BTreeMap<String, String>> {
    swarm_tests::csv_rows(&read(path))
}

fn close(a: &str, b: f64, tol: f64) -> bool {
    a.parse::<f64>()
        .map(|a| (a - b).abs() <= tol)
        .unwrap_or(false)
}

#[test]
fn sweep_over_three_values_gives_three_rows_matching_the_runs() {
    let _turn = MISSIONS.lock().unwrap_or_else(|e| e.into_inner());
    let prefix = format!("t-sweep-{}", std::process::id());
    let out = std::env::temp_dir().join(format!("formation-e2e-{prefix}"));
    let _ = std::fs::remove_dir_all(&out);
    let _out = swarm_tests::OutDir(out.clone());
    let output = Command::new(bin_dir().join("launcher"))
        .arg("sweep")
        .arg(root().join(SCENARIO))
        .args(["--set", "weights.w_s=0.3,0.5,0.7", "--jobs", "1"])
        .args(["--mission-prefix", &prefix, "--out"])
        .arg(&out)
        .output()
        .expect("launcher starts");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    for i in 0..3 {
        assert_no_leftovers(&format!("{prefix}-{i}"));
    }
    assert_eq!(output.status.code(), Some(0), "{stdout}\n{stderr}");
    // Progress: one line per finished run.
    for k in 1..=3 {
        assert!(stderr.contains(&format!("{k}/3 weights.w_s=")), "{stderr}");
    }
    let rows = csv_rows(&out.join("sweep.csv"));
    assert_eq!(rows.len(), 3);
    for (row, v) in rows.iter().zip(["0.3", "0.5", "0.7"]) {
        assert_eq!(row["key"], "weights.w_s");
        assert_eq!(row["value"], v);
        let dir = PathBuf::from(&row["dir"]);
        // The run flew the scenario with the value set …
        let toml = read(&dir.join("scenario.toml"));
        assert!(
            toml.lines()
                .any(|l| l.replace(' ', "") == format!("w_s={v}")),
            "{}: w_s is not {v}",
            dir.display()
        );
        // … and the row holds that run's numbers.
        let s: serde_json::Value = serde_json::from_str(&read(&dir.join("summary.json"))).unwrap();
        assert_eq!(row["outcome"], s["outcome"].as_str().unwrap());
        for (col, key, tol) in [
            ("mission_time_s", "mission_time_s", 5e-4),
            ("delta_t_m", "delta_t_m", 5e-5),
            ("delta_s_m", "delta_s_m", 5e-5),
            ("delta_r_rad", "delta_r_rad", 5e-5),
        ] {
            assert!(
                close(&row[col], s[key].as_f64().unwrap(), tol),
                "{v}: {col} {} vs {}",
                row[col],
                s[key]
            );
        }
        let max_path = s["path_length_m"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p.as_f64().unwrap())
            .fold(f64::MIN, f64::max);
        assert!(close(&row["max_path_m"], max_path, 5e-4));
        assert!(stdout.contains(&format!("{:.3}", s["delta_s_m"].as_f64().unwrap())));
        // Each run has its own plots and report.
        assert!(dir.join("report.html").is_file());
    }
    // The plot: valid SVG, one δ line of 3 points per metric, plus the
    // thesis's Table 5.3 (w_s) for reference; the markdown states the trend.
    let text = read(&out.join("sweep.svg"));
    let doc = parse_svg("sweep.svg", &text);
    let lines: Vec<_> = with_class(&doc, "polyline", "sweep-line").collect();
    assert_eq!(lines.len(), 3);
    assert!(lines.iter().all(|l| points(l).len() == 3));
    let md = read(&out.join("sweep.md"));
    assert!(md.contains("Table 5.3"), "{md}");
    assert_eq!(
        md.lines().filter(|l| l.starts_with("- δ")).count(),
        3,
        "one verdict per metric: {md}"
    );
    drop(_turn);

    // The same mission flown on its own: lockstep runs are not bit-for-bit
    // repeatable (step timing), so compare outcome and mission time only.
    let run = mission("report-sweep-single", SCENARIO);
    assert_eq!(
        run.summary["outcome"].as_str(),
        Some(rows[1]["outcome"].as_str())
    );
    let t = run.summary["mission_time_s"].as_f64().unwrap();
    let ts: f64 = rows[1]["mission_time_s"].parse().unwrap();
    assert!(
        (t - ts).abs() <= 0.1 * ts,
        "{t} s alone vs {ts} s in the sweep"
    );
}
