//! `report.html`: one self-contained page (no script, no network, every
//! figure inlined as SVG) with the summary table of a run and its plots.
//!
//! Numbers are printed from `summary.json` (read as [`Summary`]: a file
//! that lacks a field is an error, not a silent default) with fixed decimals: times in s
//! and lengths in m with 2, clearance and separation with 3, milliseconds
//! with 2, microseconds with 0, δ_t/δ_s/δ_r with 3.

use crate::ReportError;
use crate::files::Summary;
use crate::metrics::{self, Stats, percentile_sorted};
use crate::plots::{self, Plot};
use crate::run::RunData;
use crate::svg::esc;
use std::fmt::Write as _;
use std::path::Path;

/// `x` with `dec` decimals; `n/a` when it is absent or not finite.
pub fn num(x: impl Into<Option<f64>>, dec: usize) -> String {
    match x.into() {
        Some(x) if x.is_finite() => format!("{x:.dec$}"),
        _ => "n/a".to_string(),
    }
}

/// `p50 / p90 / p99 / max` of `values` with `dec` decimals (`n/a` when empty).
pub fn percentiles(values: &[f64], dec: usize) -> String {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return "n/a".into();
    }
    v.sort_by(f64::total_cmp);
    [0.5, 0.9, 0.99, 1.0]
        .iter()
        .map(|q| format!("{:.dec$}", percentile_sorted(&v, *q)))
        .collect::<Vec<_>>()
        .join(" / ")
}

fn straight_line(data: &RunData) -> f64 {
    let (s, g) = (data.scenario.mission.start, data.scenario.mission.goal);
    metrics::path_length(&[s, g])
}

const STYLE: &str = "body{font-family:sans-serif;margin:24px;max-width:1100px;color:#222}\
table{border-collapse:collapse;margin:8px 0 20px}td,th{border:1px solid #ccc;padding:4px 10px;text-align:left}\
th{background:#f2f2f2}td.n{text-align:right;font-variant-numeric:tabular-nums}\
figure{margin:18px 0;border-top:1px solid #ddd;padding-top:8px}figcaption{font-weight:bold;margin-bottom:6px}\
svg{max-width:100%;height:auto}.bad{color:#b00020;font-weight:bold}.good{color:#1b7a1b;font-weight:bold}";

/// The report page of `data` with `plots` inlined.
pub fn page(data: &RunData, plots: &[Plot]) -> String {
    let s: &Summary = &data.summary;
    let mut h = String::new();
    let title = format!(
        "Mission {} ({}, {} UAVs)",
        s.mission, data.scenario.mission.name, data.scenario.mission.uavs
    );
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head><body>\n<h1>{}</h1>\n",
        esc(&title),
        esc(&title)
    );
    let outcome = s.outcome.to_string();
    let ok = s.reached_goal;
    let straight = straight_line(data);
    let paths = &s.path_length_m;
    let pmin = paths.iter().copied().fold(f64::INFINITY, f64::min);
    let pmax = paths.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let lost: Vec<String> = s.agents_lost.iter().map(u32::to_string).collect();
    let planning: Vec<f64> = data.steps.iter().map(|r| r.planning_ms).collect();
    let wall: Vec<f64> = data.steps.iter().map(|r| r.step_wall_ms).collect();
    let rounds: Vec<f64> = data
        .steps
        .iter()
        .flat_map(|r| r.round_us.iter().map(|&u| u as f64))
        .collect();
    let stats = |st: &Stats, dec: usize| -> String {
        format!(
            "{} / {} / {}",
            num(st.mean, dec),
            num(st.p99, dec),
            num(st.max, dec)
        )
    };
    let rows: Vec<(&str, String)> = vec![
        (
            "Outcome",
            format!(
                "<span class=\"{}\">{}</span>",
                if ok { "good" } else { "bad" },
                esc(&outcome)
            ),
        ),
        ("Mission time (s)", num(s.mission_time_s, 2)),
        ("Planning steps", s.steps.to_string()),
        ("Straight line start → goal (m)", format!("{straight:.2}")),
        (
            "Path length min – max (m)",
            if paths.is_empty() {
                "n/a".into()
            } else {
                format!(
                    "{pmin:.2} – {pmax:.2} ({:.1} % – {:.1} % of the straight line)",
                    100.0 * pmin / straight.max(1e-9),
                    100.0 * pmax / straight.max(1e-9)
                )
            },
        ),
        ("Collisions", s.collisions.to_string()),
        (
            "Min clearance UAV body – obstacle (m)",
            num(s.min_obstacle_clearance_m, 3),
        ),
        (
            "Min separation between UAV centres (m)",
            num(s.min_separation_m, 3),
        ),
        ("Splits / merges", format!("{} / {}", s.splits, s.merges)),
        (
            "Agents lost",
            if lost.is_empty() {
                "none".into()
            } else {
                lost.join(", ")
            },
        ),
        ("Decision disagreements", s.disagreements.to_string()),
        ("Decision holds (agent-steps)", s.decision_holds.to_string()),
        (
            "Region rows dropped at the union's cap (agent-steps summed)",
            s.union_rows_dropped.to_string(),
        ),
        (
            "Link faults: messages dropped / rounds resent",
            match &s.link_faults {
                Some(f) => format!("{f}: {} / {}", s.link_dropped, s.resent_rounds),
                None => format!("none: 0 / {}", s.resent_rounds),
            },
        ),
        (
            "Planning time per agent-step mean / p99 / max (ms)",
            stats(&s.planning_ms, 2),
        ),
        (
            "Step wall time mean / p99 / max (ms)",
            stats(&s.step_wall_ms, 2),
        ),
        (
            "Consensus round mean / p99 / max (µs)",
            stats(&s.consensus_round_us, 0),
        ),
        (
            "Planning time p50 / p90 / p99 / max (ms)",
            percentiles(&planning, 2),
        ),
        (
            "Step wall time p50 / p90 / p99 / max (ms)",
            percentiles(&wall, 2),
        ),
        (
            "Consensus round p50 / p90 / p99 / max (µs)",
            percentiles(&rounds, 0),
        ),
        (
            "δ_t (m) / δ_s (m) / δ_r (rad) (chapter 5)",
            format!(
                "{} / {} / {}",
                num(s.delta_t_m, 3),
                num(s.delta_s_m, 3),
                num(s.delta_r_rad, 3)
            ),
        ),
    ];
    h.push_str("<h2>Summary</h2>\n<table id=\"summary\">\n");
    for (k, v) in rows {
        let _ = writeln!(h, "<tr><th>{}</th><td class=\"n\">{v}</td></tr>", esc(k));
    }
    h.push_str(&safety_table(&s.safety));
    h.push_str("</table>\n<h2>Path length per UAV</h2>\n<table id=\"paths\"><tr><th>UAV</th><th>path (m)</th><th>÷ straight line</th></tr>\n");
    for (i, p) in paths.iter().enumerate() {
        let _ = writeln!(
            h,
            "<tr><td>{i}</td><td class=\"n\">{p:.2}</td><td class=\"n\">{:.3}</td></tr>",
            p / straight.max(1e-9)
        );
    }
    h.push_str("</table>\n");
    if !s.rejected_messages.is_empty() {
        let list: Vec<String> = s
            .rejected_messages
            .iter()
            .map(|(k, v)| format!("{} {}", esc(k), v))
            .collect();
        let _ = writeln!(
            h,
            "<p>Swarm messages dropped by the receivers (summed over agents): {}.</p>",
            list.join(", ")
        );
    }
    h.push_str(&recording_link(&data.dir));
    h.push_str("<h2>Figures</h2>\n");
    for p in plots {
        let body = p
            .svg
            .strip_prefix("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n")
            .unwrap_or(&p.svg);
        let _ = write!(
            h,
            "<figure id=\"{}\"><figcaption>{} <small>(plots/{})</small></figcaption>\n{body}</figure>\n",
            esc(p.file.trim_end_matches(".svg")),
            plots::describe(p),
            esc(&p.file)
        );
    }
    let _ = writeln!(
        h,
        "<p><small>Generated from {} by the report crate; regenerate with <code>launcher plot DIR</code>.</small></p>\n</body></html>",
        esc(&data.dir.display().to_string())
    );
    h
}

/// A paragraph linking `dir/flight.mcap` (relative, beside report.html)
/// with its size; empty when the run has none (`--no-mcap`).
fn recording_link(dir: &Path) -> String {
    let file = crate::recording::MCAP_FILE;
    match std::fs::metadata(dir.join(file)) {
        Ok(m) if m.is_file() => format!(
            "<h2>3-D recording</h2>\n<p id=\"recording\"><a href=\"{file}\">{file}</a> ({:.1} MB, MCAP): \
             the world, every UAV's pose and path, each step's targets, merged regions and groups, \
             and the lidar scans. Open it in Foxglove and scrub the flight.</p>\n",
            m.len() as f64 / 1e6
        ),
        _ => String::new(),
    }
}

/// Loads run directory `dir`, writes `dir/plots/*.svg` and
/// `dir/report.html`; returns the plots.
pub fn write_run_report(dir: &Path) -> Result<Vec<Plot>, ReportError> {
    let data = RunData::load(dir)?;
    let plots = plots::write_all(&data, &dir.join("plots"))?;
    let path = dir.join("report.html");
    std::fs::write(&path, page(&data, &plots))
        .map_err(|source| ReportError::Io { path, source })?;
    Ok(plots)
}

/// The separation filters' record (`summary.json` `safety`, issue 12) as
/// a table of its own.
fn safety_table(sf: &crate::files::SafetySummary) -> String {
    let opt = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.3}"));
    let rows: Vec<(&str, String)> = vec![
        (
            "Filter",
            if sf.enabled {
                "on"
            } else {
                "off (the thesis's pipeline alone)"
            }
            .into(),
        ),
        (
            "Interventions (setpoint periods, all agents)",
            sf.interventions.to_string(),
        ),
        ("Seconds active (all agents)", format!("{:.2}", sf.active_s)),
        (
            "Largest change of a nominal velocity (m/s)",
            format!("{:.2}", sf.max_change_mps),
        ),
        ("Safe stops", sf.safe_stops.to_string()),
        (
            "Min centre distance the filters saw (m)",
            opt(sf.min_pair_m),
        ),
        (
            "Min distance to a scan point the filters saw (m)",
            opt(sf.min_point_m),
        ),
        ("Late beacons", sf.stale_beacons.to_string()),
        (
            "Setpoint periods skipped to catch up (real time)",
            sf.skipped_ticks.to_string(),
        ),
    ];
    let mut h = String::from("</table>\n<h2>Separation filter</h2>\n<table id=\"safety\">\n");
    for (k, v) in rows {
        let _ = writeln!(
            h,
            "<tr><th>{}</th><td class=\"n\">{}</td></tr>",
            esc(k),
            esc(&v)
        );
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_formatting() {
        assert_eq!(num(25.1119, 2), "25.11");
        assert_eq!(num(None, 2), "n/a");
        assert_eq!(num(f64::NAN, 2), "n/a");
        assert_eq!(num(3.0, 0), "3");
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentiles(&v, 0), "50 / 90 / 99 / 100");
        assert_eq!(percentiles(&[], 1), "n/a");
    }

    #[test]
    fn report_of_a_synthetic_run_holds_its_summary() {
        let dir = crate::run::tests::synthetic_run("html");
        let plots = write_run_report(&dir).unwrap();
        let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
        assert_eq!(html.matches("<svg ").count(), plots.len());
        for needle in [
            "reached_goal",
            "<td class=\"n\">9.00</td>",
            "0.250",
            "16.25",
            "16.50",
            "1 / 1",
            "1.50 / 2.25 / 3.00",
            "0.125 / 0.063 / 0.031",
            // Straight line (5, 2) → (5, 18): 16 m; 16.5 / 16 = 1.031.
            "<td class=\"n\">16.00</td>",
            "1.031",
            // Planning 1.0 and 2.0 ms, ten each: p50 1.00, p90/p99/max 2.00.
            "1.00 / 2.00 / 2.00 / 2.00",
        ] {
            assert!(html.contains(needle), "report.html lacks {needle}");
        }
        // Separation is null in summary.json (one-UAV style): n/a, no panic.
        assert!(html.contains("n/a"));
        // No recording in this directory: no link.
        assert!(!html.contains("flight.mcap"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_separation_filters_record_has_a_table() {
        let sf = crate::files::SafetySummary {
            enabled: true,
            interventions: 343,
            active_s: 16.84375,
            max_change_mps: 2.094,
            safe_stops: 2,
            min_pair_m: Some(0.7053),
            min_point_m: None,
            stale_beacons: 5,
            skipped_ticks: 17,
        };
        let t = safety_table(&sf);
        assert!(t.contains("<table id=\"safety\">"));
        for needle in [
            "on",
            "343",
            "16.84",
            "2.09",
            "<td class=\"n\">2</td>",
            "0.705",
            "n/a",
            "<td class=\"n\">5</td>",
            "<td class=\"n\">17</td>",
        ] {
            assert!(t.contains(needle), "safety table lacks {needle}: {t}");
        }
        let off = safety_table(&crate::files::SafetySummary::default());
        assert!(off.contains("off (the thesis"));
    }

    #[test]
    fn report_links_the_recording_when_there_is_one() {
        let dir = crate::run::tests::synthetic_run("html-mcap");
        crate::recording::write_run(&dir).unwrap();
        write_run_report(&dir).unwrap();
        let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
        assert!(
            html.contains("<a href=\"flight.mcap\">flight.mcap</a>"),
            "{html}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_summary_without_a_field_is_an_error_not_a_default() {
        let dir = crate::run::tests::synthetic_run("html-bad-summary");
        let path = dir.join("summary.json");
        let text = std::fs::read_to_string(&path).unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v.as_object_mut().unwrap().remove("outcome");
        std::fs::write(&path, v.to_string()).unwrap();
        match RunData::load(&dir) {
            Err(ReportError::Parse { path: p, message }) => {
                assert_eq!(p, path);
                assert!(message.contains("missing field `outcome`"), "{message}");
            }
            other => panic!("{other:?}"),
        }
        // A string where a count belongs is refused too.
        v["outcome"] = "reached_goal".into();
        v["collisions"] = "none".into();
        std::fs::write(&path, v.to_string()).unwrap();
        assert!(matches!(
            RunData::load(&dir),
            Err(ReportError::Parse { .. })
        ));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
