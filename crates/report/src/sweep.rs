//! The sensitivity analysis of chapter 5 (Tables 5.1–5.4): one mission per
//! value of one parameter, the chapter's δ_t, δ_s, δ_r per value, and
//! whether the thesis's trend holds.
//!
//! * δ_t — mean over (group, step) rows of the perpendicular distance of the
//!   formation centre from the start–goal line (m);
//! * δ_s — mean of |s − s_pref| (m);
//! * δ_r — mean of |θ| (rad)
//!
//! (computed by [`crate::metrics::deltas`] into `summary.json`).
//!
//! A trend is judged by Spearman's rank correlation ρ between the parameter
//! and the metric over the runs that reached the goal: it **holds** when ρ
//! has the sign the thesis reports and |ρ| ≥ [`RHO_MIN`], and it is
//! **undetermined** when fewer than [`MIN_RUNS`] runs reached the goal (two
//! points always have ρ = ±1); it is also reported whether the metric is
//! strictly monotonic.

use crate::files::Summary;
use crate::svg::{self, Series, esc};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Smallest |ρ| that counts as a trend.
pub const RHO_MIN: f64 = 0.5;

/// Fewest runs that reached the goal for a trend verdict.
pub const MIN_RUNS: usize = 3;

/// The verdict on one trend.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// ρ has the thesis's sign and |ρ| ≥ [`RHO_MIN`].
    Holds,
    /// It does not.
    DoesNotHold,
    /// Fewer than [`MIN_RUNS`] runs reached the goal.
    TooFewRuns,
}

impl Verdict {
    /// The verdict in words.
    pub fn words(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::DoesNotHold => "does NOT hold",
            Verdict::TooFewRuns => "undetermined (fewer than 3 runs reached the goal)",
        }
    }
}

/// One run of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRow {
    /// The value as given on the command line.
    pub value: String,
    /// The value as a number (NaN if it is not one).
    pub x: f64,
    /// `outcome` of summary.json (`error` when the run wrote none).
    pub outcome: String,
    /// Whether the goal was reached.
    pub reached_goal: bool,
    /// Mission time (s).
    pub mission_time_s: f64,
    /// Longest UAV path (m).
    pub max_path_m: f64,
    /// δ_t (m).
    pub delta_t_m: f64,
    /// δ_s (m).
    pub delta_s_m: f64,
    /// δ_r (rad).
    pub delta_r_rad: f64,
    /// Split events.
    pub splits: u64,
    /// Merge events.
    pub merges: u64,
    /// The run's output directory.
    pub dir: PathBuf,
}

impl SweepRow {
    /// The row of a run from its `summary.json` (`None`: the run wrote no
    /// summary, and the row reads `error` with NaN numbers).
    pub fn new(value: &str, dir: PathBuf, summary: Option<&Summary>) -> Self {
        let x = value.trim().parse::<f64>().unwrap_or(f64::NAN);
        let f = |get: fn(&Summary) -> f64| summary.map_or(f64::NAN, get);
        Self {
            value: value.trim().to_string(),
            x,
            outcome: summary.map_or("error".into(), |s| s.outcome.to_string()),
            reached_goal: summary.is_some_and(|s| s.reached_goal),
            mission_time_s: f(|s| s.mission_time_s),
            max_path_m: f(|s| s.path_length_m.iter().copied().fold(f64::NAN, f64::max)),
            delta_t_m: f(|s| s.delta_t_m),
            delta_s_m: f(|s| s.delta_s_m),
            delta_r_rad: f(|s| s.delta_r_rad),
            splits: summary.map_or(0, |s| u64::from(s.splits)),
            merges: summary.map_or(0, |s| u64::from(s.merges)),
            dir,
        }
    }

    /// (δ_t, δ_s, δ_r).
    pub fn deltas(&self) -> [f64; 3] {
        [self.delta_t_m, self.delta_s_m, self.delta_r_rad]
    }
}

/// The CSV header of `sweep.csv`.
pub const CSV_HEADER: &str =
    "key,value,outcome,mission_time_s,max_path_m,delta_t_m,delta_s_m,delta_r_rad,splits,merges,dir";

/// `sweep.csv`: one row per value.
pub fn csv(key: &str, rows: &[SweepRow]) -> String {
    let mut s = format!("{CSV_HEADER}\n");
    for r in rows {
        let _ = writeln!(
            s,
            "{key},{},{},{:.3},{:.3},{:.4},{:.4},{:.4},{},{},{}",
            r.value,
            r.outcome,
            r.mission_time_s,
            r.max_path_m,
            r.delta_t_m,
            r.delta_s_m,
            r.delta_r_rad,
            r.splits,
            r.merges,
            r.dir.display()
        );
    }
    s
}

/// Whether a metric rises or falls as the parameter grows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// Increases with the parameter.
    Rises,
    /// Decreases with the parameter.
    Falls,
}

impl Direction {
    fn sign(self) -> f64 {
        match self {
            Direction::Rises => 1.0,
            Direction::Falls => -1.0,
        }
    }

    fn word(self) -> &'static str {
        match self {
            Direction::Rises => "rises",
            Direction::Falls => "falls",
        }
    }
}

/// What chapter 5 reports for one parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Expectation {
    /// Sweep key (`weights.w_t`, …, `beta`).
    pub key: &'static str,
    /// Thesis table.
    pub table: &'static str,
    /// Direction of (δ_t, δ_s, δ_r) as the parameter grows.
    pub directions: [Direction; 3],
    /// The table's rows: (value, δ_t, δ_s, δ_r).
    pub thesis: [(f64, f64, f64, f64); 5],
}

use Direction::{Falls, Rises};

/// Tables 5.1–5.4 of the thesis (values copied from the tables; the
/// directions are the ones the text states and the tables show).
pub const EXPECTATIONS: [Expectation; 4] = [
    Expectation {
        key: "weights.w_t",
        table: "Table 5.1 (translational weight w_t)",
        directions: [Falls, Rises, Rises],
        thesis: [
            (0.5, 0.674, 0.067, 0.035),
            (0.75, 0.618, 0.118, 0.041),
            (1.0, 0.575, 0.142, 0.044),
            (1.25, 0.552, 0.159, 0.047),
            (1.5, 0.495, 0.182, 0.054),
        ],
    },
    Expectation {
        key: "weights.w_r",
        table: "Table 5.2 (rotational weight w_r)",
        directions: [Rises, Rises, Falls],
        thesis: [
            (0.25, 0.498, 0.0, 0.092),
            (0.35, 0.512, 0.089, 0.068),
            (0.45, 0.575, 0.142, 0.044),
            (0.55, 0.593, 0.161, 0.032),
            (0.65, 0.613, 0.168, 0.023),
        ],
    },
    Expectation {
        key: "weights.w_s",
        table: "Table 5.3 (size weight w_s)",
        directions: [Rises, Falls, Rises],
        thesis: [
            (0.3, 0.502, 0.202, 0.014),
            (0.4, 0.534, 0.181, 0.029),
            (0.5, 0.575, 0.142, 0.044),
            (0.6, 0.589, 0.111, 0.049),
            (0.7, 0.608, 0.087, 0.061),
        ],
    },
    Expectation {
        key: "beta",
        table: "Table 5.4 (β = w_a / w_d)",
        directions: [Falls, Rises, Rises],
        thesis: [
            (0.25, 0.695, 0.120, 0.037),
            (0.5, 0.631, 0.134, 0.041),
            (0.75, 0.575, 0.142, 0.044),
            (1.0, 0.522, 0.154, 0.047),
            (1.25, 0.473, 0.159, 0.054),
        ],
    },
];

/// The thesis's expectation for sweep key `key`, if chapter 5 has one.
pub fn expectation(key: &str) -> Option<&'static Expectation> {
    EXPECTATIONS.iter().find(|e| e.key == key)
}

/// Average ranks (1-based; ties share the mean of their ranks).
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let mean = (i + j) as f64 / 2.0 + 1.0;
        for k in &idx[i..=j] {
            r[*k] = mean;
        }
        i = j + 1;
    }
    r
}

/// Spearman's rank correlation: the Pearson correlation of the average
/// ranks. 0 when either side is constant or fewer than two pairs.
pub fn spearman(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    if n < 2 {
        return 0.0;
    }
    let (rx, ry) = (ranks(&x[..n]), ranks(&y[..n]));
    let m = (n as f64 + 1.0) / 2.0;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (a, b) = (rx[i] - m, ry[i] - m);
        sxy += a * b;
        sxx += a * a;
        syy += b * b;
    }
    if sxx <= 0.0 || syy <= 0.0 {
        0.0
    } else {
        sxy / (sxx * syy).sqrt()
    }
}

/// The verdict on one metric of one table.
#[derive(Clone, Debug, PartialEq)]
pub struct Trend {
    /// `δ_t`, `δ_s` or `δ_r`.
    pub metric: &'static str,
    /// What the thesis reports.
    pub expected: Direction,
    /// Spearman's ρ between parameter and metric.
    pub rho: f64,
    /// Strictly monotonic in the expected direction.
    pub monotonic: bool,
    /// Whether the thesis's trend holds.
    pub verdict: Verdict,
    /// Runs used (those that reached the goal with finite numbers).
    pub runs: usize,
}

/// The trends of the runs (sorted by value) against the thesis for `key`;
/// `None` when chapter 5 has no table for it.
pub fn trends(key: &str, rows: &[SweepRow]) -> Option<Vec<Trend>> {
    let e = expectation(key)?;
    let mut used: Vec<&SweepRow> = rows
        .iter()
        .filter(|r| r.reached_goal && r.x.is_finite() && r.deltas().iter().all(|d| d.is_finite()))
        .collect();
    used.sort_by(|a, b| a.x.total_cmp(&b.x));
    let x: Vec<f64> = used.iter().map(|r| r.x).collect();
    Some(
        ["δ_t", "δ_s", "δ_r"]
            .iter()
            .enumerate()
            .map(|(k, metric)| {
                let y: Vec<f64> = used.iter().map(|r| r.deltas()[k]).collect();
                let rho = spearman(&x, &y);
                let sign = e.directions[k].sign();
                let monotonic = y.len() >= 2 && y.windows(2).all(|w| (w[1] - w[0]) * sign > 0.0);
                Trend {
                    metric,
                    expected: e.directions[k],
                    rho,
                    monotonic,
                    verdict: if used.len() < MIN_RUNS {
                        Verdict::TooFewRuns
                    } else if rho * sign >= RHO_MIN {
                        Verdict::Holds
                    } else {
                        Verdict::DoesNotHold
                    },
                    runs: used.len(),
                }
            })
            .collect(),
    )
}

/// `sweep.md`: the per-value table, the trend verdicts against the thesis
/// (stated whether they hold or not) and the thesis's table for reference.
pub fn markdown(key: &str, config: &str, rows: &[SweepRow]) -> String {
    let mut s = format!("# Sweep of `{key}` on `{config}`\n\n");
    s.push_str("| value | outcome | mission time (s) | max path (m) | δ_t (m) | δ_s (m) | δ_r (rad) | splits | merges |\n|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} | {:.2} | {:.3} | {:.3} | {:.3} | {} | {} |",
            r.value,
            r.outcome,
            r.mission_time_s,
            r.max_path_m,
            r.delta_t_m,
            r.delta_s_m,
            r.delta_r_rad,
            r.splits,
            r.merges
        );
    }
    match (expectation(key), trends(key, rows)) {
        (Some(e), Some(t)) => {
            let _ = writeln!(
                s,
                "\n## Trends against the thesis's {}\n\nJudged by Spearman's ρ over the {} run(s) that reached the goal: a trend holds when ρ has the thesis's sign and |ρ| ≥ {RHO_MIN}; at least {MIN_RUNS} runs are needed for a verdict.\n",
                e.table,
                t.first().map(|t| t.runs).unwrap_or(0)
            );
            for t in &t {
                let _ = writeln!(
                    s,
                    "- {} {} as `{key}` grows (thesis): **{}** (ρ = {:+.2}{})",
                    t.metric,
                    t.expected.word(),
                    t.verdict.words(),
                    t.rho,
                    if t.monotonic {
                        ", strictly monotonic"
                    } else {
                        ", not monotonic"
                    }
                );
            }
            let _ = writeln!(
                s,
                "\nThesis {}:\n\n| value | δ_t (m) | δ_s (m) | δ_r (rad) |\n|---|---|---|---|",
                e.table
            );
            for (v, a, b, c) in e.thesis {
                let _ = writeln!(s, "| {v} | {a:.3} | {b:.3} | {c:.3} |");
            }
        }
        _ => {
            let _ = writeln!(
                s,
                "\nChapter 5 has no table for `{key}`: no trend to compare."
            );
        }
    }
    s
}

/// The printed table (plain text) of a sweep, with the trend verdicts.
pub fn text(key: &str, rows: &[SweepRow]) -> String {
    let mut s = format!(
        "{:>10} {:>14} {:>9} {:>9} {:>8} {:>8} {:>9}\n",
        key.rsplit('.').next().unwrap_or(key),
        "outcome",
        "time (s)",
        "max path",
        "δ_t (m)",
        "δ_s (m)",
        "δ_r (rad)"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:>10} {:>14} {:>9.2} {:>9.2} {:>8.3} {:>8.3} {:>9.3}",
            r.value,
            r.outcome,
            r.mission_time_s,
            r.max_path_m,
            r.delta_t_m,
            r.delta_s_m,
            r.delta_r_rad
        );
    }
    if let (Some(e), Some(ts)) = (expectation(key), trends(key, rows)) {
        let _ = writeln!(s, "trends vs thesis {}:", e.table);
        for t in ts {
            let _ = writeln!(
                s,
                "  {} {}: {} (ρ = {:+.2}{})",
                t.metric,
                t.expected.word(),
                t.verdict.words(),
                t.rho,
                if t.monotonic { ", monotonic" } else { "" }
            );
        }
    }
    s
}

/// `sweep.svg`: δ_t, δ_s and δ_r against the parameter, one panel each,
/// with the thesis's values (dashed) where chapter 5 has a table.
pub fn svg(key: &str, rows: &[SweepRow]) -> String {
    let mut sorted: Vec<&SweepRow> = rows.iter().filter(|r| r.x.is_finite()).collect();
    sorted.sort_by(|a, b| a.x.total_cmp(&b.x));
    let e = expectation(key);
    let names = [("δ_t", "δ_t (m)"), ("δ_s", "δ_s (m)"), ("δ_r", "δ_r (rad)")];
    let mut body = String::new();
    let (mut width, mut y) = (0.0f64, 0.0);
    for (k, (name, unit)) in names.iter().enumerate() {
        let mut ours = Series::new("this project", "#1f77b4");
        ours.points = sorted
            .iter()
            .map(|r| {
                let v = r.deltas()[k];
                v.is_finite().then_some((r.x, v))
            })
            .collect();
        ours.attrs = format!(r#"class="sweep-line" data-metric="{name}""#);
        ours.markers = true;
        let mut series = vec![ours];
        if let Some(e) = e {
            let mut th = Series::new(
                format!("thesis {}", e.table.split(" (").next().unwrap_or(e.table)),
                "#d62728",
            );
            th.points = e
                .thesis
                .iter()
                .map(|t| Some((t.0, [t.1, t.2, t.3][k])))
                .collect();
            th.attrs = r#"stroke-dasharray="5 3""#.into();
            series.push(th);
        }
        let chart = svg::line_chart(&format!("{name} against {key}"), key, unit, &series, None);
        let inner = chart
            .strip_prefix("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n")
            .unwrap_or(&chart);
        // Nested <svg> at its row; width/height read back from the chart.
        let attr = |a: &str| -> f64 {
            inner
                .split(&format!(" {a}=\""))
                .nth(1)
                .and_then(|t| t.split('"').next())
                .and_then(|t| t.parse().ok())
                .unwrap_or(0.0)
        };
        let (w, h) = (attr("width"), attr("height"));
        body.push_str(&inner.replacen("<svg ", &format!("<svg x=\"0\" y=\"{y:.0}\" "), 1));
        width = width.max(w);
        y += h;
    }
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{y:.0}\" viewBox=\"0 0 {width:.0} {y:.0}\">\n<title>{}</title>\n{body}</svg>\n",
        esc(&format!("sweep of {key}"))
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::files::Outcome;
    use crate::metrics::Stats;

    fn row(x: f64, d: [f64; 3]) -> SweepRow {
        let s = Summary {
            mission: "m".into(),
            uavs: 2,
            outcome: Outcome::ReachedGoal,
            reached_goal: true,
            mission_time_s: 20.0,
            steps: 20,
            collisions: 0,
            min_obstacle_clearance_m: Some(0.5),
            min_separation_m: Some(1.0),
            path_length_m: vec![30.0, 31.5],
            splits: 1,
            merges: 1,
            agents_lost: vec![],
            disagreements: 0,
            decision_holds: 0,
            planning_ms: Stats::default(),
            planning_cpu_ms: Stats::default(),
            step_wall_ms: Stats::default(),
            consensus_round_us: Stats::default(),
            consensus_latency_us: Stats::default(),
            delta_t_m: d[0],
            delta_s_m: d[1],
            delta_r_rad: d[2],
            rejected_messages: Default::default(),
            agents_lost_at: vec![],
            faults: vec![],
            injected_messages: Default::default(),
            union_rows_dropped: 0,
            link_faults: None,
            link_dropped: 0,
            resent_rounds: 0,
            only: None,
            safety: Default::default(),
        };
        SweepRow::new(&x.to_string(), PathBuf::from("r"), Some(&s))
    }

    #[test]
    fn spearman_of_known_orders() {
        assert_eq!(spearman(&[1.0, 2.0, 3.0], &[10.0, 20.0, 30.0]), 1.0);
        assert_eq!(spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]), -1.0);
        assert_eq!(spearman(&[1.0, 2.0, 3.0], &[5.0, 5.0, 5.0]), 0.0);
        // Ranks (1,2,3,4) vs (2,1,4,3): Σd² = 4, ρ = 1 − 6·4/(4·15) = 0.6.
        assert!((spearman(&[1.0, 2.0, 3.0, 4.0], &[2.0, 1.0, 4.0, 3.0]) - 0.6).abs() < 1e-12);
        assert_eq!(ranks(&[3.0, 1.0, 3.0]), vec![2.5, 1.0, 2.5]);
    }

    #[test]
    fn thesis_tables_follow_their_own_trends() {
        // Each thesis table, read as sweep rows, must satisfy the directions
        // stated in the text (a check on the transcribed numbers).
        for e in EXPECTATIONS {
            let rows: Vec<SweepRow> = e.thesis.iter().map(|t| row(t.0, [t.1, t.2, t.3])).collect();
            let t = trends(e.key, &rows).unwrap();
            assert!(
                t.iter().all(|t| t.verdict == Verdict::Holds && t.monotonic),
                "{}: {t:?}",
                e.key
            );
        }
    }

    #[test]
    fn a_reversed_trend_is_reported() {
        let rows = vec![
            row(0.5, [0.5, 0.2, 0.01]),
            row(1.0, [0.6, 0.1, 0.02]),
            row(1.5, [0.7, 0.0, 0.03]),
        ];
        let t = trends("weights.w_t", &rows).unwrap();
        let v: Vec<Verdict> = t.iter().map(|t| t.verdict).collect();
        assert_eq!(
            v,
            [Verdict::DoesNotHold, Verdict::DoesNotHold, Verdict::Holds]
        );
        let md = markdown("weights.w_t", "c.toml", &rows);
        assert_eq!(md.matches("does NOT hold").count(), 2, "{md}");
        assert!(trends("planner.step_length", &rows).is_none());
        let c = csv("weights.w_t", &rows);
        assert_eq!(c.lines().count(), 4);
        assert!(
            c.lines().nth(1).unwrap().starts_with(
                "weights.w_t,0.5,reached_goal,20.000,31.500,0.5000,0.2000,0.0100,1,1,"
            )
        );
    }

    #[test]
    fn failed_runs_are_rows_but_not_trend_points() {
        let mut rows = vec![row(0.5, [0.5, 0.1, 0.01]), row(1.0, [0.4, 0.2, 0.02])];
        rows.push(SweepRow::new("1.5", PathBuf::from("x"), None));
        assert_eq!(rows[2].outcome, "error");
        assert!(rows[2].delta_t_m.is_nan());
        rows.push(row(2.0, [0.3, 0.3, 0.03]));
        let t = trends("weights.w_t", &rows).unwrap();
        assert_eq!(t[0].runs, 3);
        assert!(t.iter().all(|t| t.verdict == Verdict::Holds));
        // Two runs that reached the goal: ρ = ±1 says nothing.
        rows.truncate(3);
        let t = trends("weights.w_t", &rows).unwrap();
        assert_eq!(t[0].runs, 2);
        assert!(t.iter().all(|t| t.verdict == Verdict::TooFewRuns));
        assert!(text("weights.w_t", &rows).contains("undetermined"));
    }
}
