//! `launcher campaign`: many random worlds flown once each, and what is
//! written of them: `campaign.csv` (one row per world), `campaign.md`
//! (success rate with its Wilson score interval, the failures with their
//! reproducing commands, summary figures) and `campaign.svg` (outcome and
//! time ratio per seed).
//!
//! Every number of a row is recomputed from the flight's own files
//! ([`Facts::load`]): margins from `trajectory.csv` and `world.json`
//! ([`metrics::margins`]), path lengths from `trajectory.csv`, heading
//! changes from the group rows of `steps.csv` ([`metrics::heading_changes`]);
//! only the outcome, the mission time and the separation filter's counts
//! come from `summary.json`.
//!
//! * ideal time = ‖goal − start‖ / `vehicle.v_pref` (the straight line
//!   between the formation centres at the horizontal speed limit of every
//!   UAV's controller: no flight is faster, up to the goal tolerance);
//! * time ratio = mission time / ideal time;
//! * path ratio = longest UAV path / ‖goal − start‖.

use crate::ReportError;
use crate::files::Outcome;
use crate::metrics::{self, Margins};
use crate::run::RunData;
use crate::svg::{self, Axes, Svg, esc};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// z of the two-sided 95 % normal quantile.
pub const Z95: f64 = 1.959_963_984_540_054;

/// The time ratio within which a success counts as efficient (issue 14).
pub const TIME_RATIO_LIMIT: f64 = 1.5;

/// Wilson score interval `(lo, hi)` of `k` successes in `n` trials at the
/// normal quantile `z` (`(0, 1)` when `n = 0`).
pub fn wilson(k: usize, n: usize, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = z / denom * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// What one flight's files show.
#[derive(Clone, Debug, PartialEq)]
pub struct Facts {
    /// `summary.json` outcome.
    pub outcome: Outcome,
    /// Collisions the simulator counted.
    pub collisions: usize,
    /// Simulated mission time (s).
    pub mission_time_s: f64,
    /// ‖goal − start‖ of the flown scenario (m).
    pub straight_m: f64,
    /// The ideal time (s): `straight_m / v_pref`.
    pub ideal_s: f64,
    /// Longest UAV path (m), from `trajectory.csv`.
    pub max_path_m: f64,
    /// Margins from `trajectory.csv` and `world.json`.
    pub margins: Margins,
    /// 2 · vehicle radius: centres closer than this touch (m).
    pub contact_m: f64,
    /// Setpoint periods that ended in a safe stop (`summary.json` safety).
    pub safe_stops: u64,
    /// Setpoint periods in which the filter changed the velocity.
    pub interventions: u64,
    /// Heading change per (group, step) transition (deg).
    pub heading_changes: Vec<f64>,
}

impl Facts {
    /// Reads the run directory `dir` ([`RunData::load`]) and recomputes.
    pub fn load(dir: &Path) -> Result<Self, ReportError> {
        let data = RunData::load(dir)?;
        let m = &data.scenario.mission;
        let straight_m = dist(m.start, m.goal);
        let max_path_m = data
            .trajectory
            .iter()
            .map(|p| metrics::path_length(&p.iter().map(|s| s.1).collect::<Vec<_>>()))
            .fold(0.0, f64::max);
        Ok(Self {
            outcome: data.summary.outcome,
            collisions: data.summary.collisions,
            mission_time_s: data.summary.mission_time_s,
            straight_m,
            ideal_s: straight_m / data.scenario.vehicle.v_pref,
            max_path_m,
            margins: metrics::margins(&data.world, &data.trajectory),
            contact_m: 2.0 * data.world.vehicle_radius,
            safe_stops: data.summary.safety.safe_stops,
            interventions: data.summary.safety.interventions,
            heading_changes: metrics::heading_changes(&data.group_rows()),
        })
    }

    /// mission time / ideal time.
    pub fn time_ratio(&self) -> f64 {
        self.mission_time_s / self.ideal_s
    }

    /// longest path / straight line.
    pub fn path_ratio(&self) -> f64 {
        self.max_path_m / self.straight_m
    }

    /// Whether the files show a contact: the simulator's outcome or count,
    /// or the recomputed margins (centres closer than two radii, a body
    /// into an obstacle).
    pub fn contact(&self) -> bool {
        self.outcome == Outcome::Collision
            || self.collisions > 0
            || self
                .margins
                .separation_m
                .is_some_and(|s| s < self.contact_m)
            || self.margins.clearance_m.is_some_and(|c| c < 0.0)
    }

    /// The campaign's word for the outcome: `arrived`, `contact`,
    /// `deadlock`, `timeout`, `agents_lost`, `simulator_lost`,
    /// `interrupted`.
    pub fn outcome_word(&self) -> &'static str {
        if self.contact() {
            return "contact";
        }
        match self.outcome {
            Outcome::ReachedGoal => ARRIVED,
            Outcome::Collision => "contact",
            Outcome::Timeout => "timeout",
            Outcome::Deadlock => "deadlock",
            Outcome::AllAgentsLost => "agents_lost",
            Outcome::SimulatorLost => "simulator_lost",
            Outcome::Interrupted => "interrupted",
        }
    }

    /// Mean and nearest-rank p95 of the heading changes (`None`: none).
    pub fn heading_mean_p95(&self) -> Option<(f64, f64)> {
        mean_p95(&self.heading_changes)
    }
}

/// The outcome word of a flight that reached its goal without contact.
pub const ARRIVED: &str = "arrived";
/// The outcome word of a seed whose flight wrote no readable result.
pub const ERROR: &str = "error";
/// The outcome word of a seed for which no valid world was drawn.
pub const NO_WORLD: &str = "no_world";

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt()
}

fn mean_p95(v: &[f64]) -> Option<(f64, f64)> {
    let mut v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    Some((mean, metrics::percentile_sorted(&v, 0.95)))
}

/// One world of a campaign.
#[derive(Clone, Debug, PartialEq)]
pub struct CampaignRow {
    /// The seed the world was drawn from.
    pub seed: u64,
    /// The drawn parameters (key, value), the same keys in every row.
    pub params: Vec<(String, String)>,
    /// The world's scenario file (empty for [`NO_WORLD`]).
    pub world: String,
    /// The flight's output directory.
    pub run: String,
    /// The command that flies the world again (empty for [`NO_WORLD`]).
    pub command: String,
    /// The flight's facts (`None`: not flown, or no readable result).
    pub facts: Option<Facts>,
    /// Why there are no facts.
    pub note: String,
}

impl CampaignRow {
    /// The outcome word ([`Facts::outcome_word`], [`ERROR`] or
    /// [`NO_WORLD`]).
    pub fn outcome(&self) -> &str {
        match &self.facts {
            Some(f) => f.outcome_word(),
            None if self.world.is_empty() => NO_WORLD,
            None => ERROR,
        }
    }

    /// Reached the goal without contact.
    pub fn arrived(&self) -> bool {
        self.outcome() == ARRIVED
    }
}

/// A CSV field, quoted when it holds a comma, a quote or a line break.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn opt(v: Option<f64>, dec: usize) -> String {
    v.filter(|x| x.is_finite())
        .map(|x| format!("{x:.dec$}"))
        .unwrap_or_default()
}

/// The columns of `campaign.csv` after `seed,outcome` and the parameters.
pub const CSV_FACTS: &str = "straight_m,ideal_s,time_s,time_ratio,path_ratio,min_separation_m,min_clearance_m,collisions,safe_stops,interventions,heading_change_mean_deg,heading_change_p95_deg,world,run,command";

/// `campaign.csv`: a header and one row per world; the parameter columns
/// are those of the first row. Missing numbers are empty fields.
pub fn csv(rows: &[CampaignRow]) -> String {
    let keys: Vec<&str> = rows
        .first()
        .map(|r| r.params.iter().map(|(k, _)| k.as_str()).collect())
        .unwrap_or_default();
    let mut s = String::from("seed,outcome");
    for k in &keys {
        s.push(',');
        s.push_str(&field(k));
    }
    let _ = writeln!(s, ",{CSV_FACTS}");
    for r in rows {
        let _ = write!(s, "{},{}", r.seed, r.outcome());
        for k in &keys {
            let v = r
                .params
                .iter()
                .find(|(pk, _)| pk == k)
                .map(|(_, v)| v.as_str())
                .unwrap_or("");
            let _ = write!(s, ",{}", field(v));
        }
        let f = r.facts.as_ref();
        let hp = f.and_then(Facts::heading_mean_p95);
        let cells = [
            opt(f.map(|f| f.straight_m), 3),
            opt(f.map(|f| f.ideal_s), 3),
            opt(f.map(|f| f.mission_time_s), 3),
            opt(f.map(Facts::time_ratio), 4),
            opt(f.map(Facts::path_ratio), 4),
            opt(f.and_then(|f| f.margins.separation_m), 4),
            opt(f.and_then(|f| f.margins.clearance_m), 4),
            f.map(|f| f.collisions.to_string()).unwrap_or_default(),
            f.map(|f| f.safe_stops.to_string()).unwrap_or_default(),
            f.map(|f| f.interventions.to_string()).unwrap_or_default(),
            opt(hp.map(|h| h.0), 3),
            opt(hp.map(|h| h.1), 3),
            field(&r.world),
            field(&r.run),
            field(&r.command),
        ];
        let _ = writeln!(s, ",{}", cells.join(","));
    }
    s
}

/// The campaign's figures over its rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Figures {
    /// Worlds.
    pub worlds: usize,
    /// Worlds whose flight arrived without contact.
    pub arrived: usize,
    /// Wilson 95 % interval of the success rate.
    pub interval: (f64, f64),
    /// Worlds per outcome word.
    pub outcomes: BTreeMap<String, usize>,
    /// Median and max time ratio of the arrivals.
    pub time_ratio: Option<(f64, f64)>,
    /// Arrivals within [`TIME_RATIO_LIMIT`] × the ideal time.
    pub within_limit: usize,
    /// Median and max path ratio of the arrivals.
    pub path_ratio: Option<(f64, f64)>,
    /// Smallest centre distance over every flight, and its seed.
    pub min_separation: Option<(f64, u64)>,
    /// Smallest body clearance over every flight, and its seed.
    pub min_clearance: Option<(f64, u64)>,
    /// Mean and p95 of the heading change per step, pooled over every
    /// (group, step) transition of every flight.
    pub heading: Option<(f64, f64)>,
    /// Safe stops and filter interventions, summed over the flights.
    pub safe_stops: u64,
    /// See `safe_stops`.
    pub interventions: u64,
}

fn median_max(v: &[f64]) -> Option<(f64, f64)> {
    let mut v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some((metrics::percentile_sorted(&v, 0.5), v[v.len() - 1]))
}

fn min_with_seed(rows: &[CampaignRow], get: impl Fn(&Facts) -> Option<f64>) -> Option<(f64, u64)> {
    rows.iter()
        .filter_map(|r| r.facts.as_ref().and_then(&get).map(|v| (v, r.seed)))
        .filter(|(v, _)| v.is_finite())
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

impl Figures {
    /// The figures of `rows`.
    pub fn of(rows: &[CampaignRow]) -> Self {
        let arrived: Vec<&Facts> = rows
            .iter()
            .filter(|r| r.arrived())
            .filter_map(|r| r.facts.as_ref())
            .collect();
        let mut outcomes = BTreeMap::new();
        for r in rows {
            *outcomes.entry(r.outcome().to_string()).or_insert(0) += 1;
        }
        let ratios: Vec<f64> = arrived.iter().map(|f| f.time_ratio()).collect();
        let flown = rows.iter().filter_map(|r| r.facts.as_ref());
        let pooled: Vec<f64> = flown
            .clone()
            .flat_map(|f| f.heading_changes.iter().copied())
            .collect();
        Self {
            worlds: rows.len(),
            arrived: arrived.len(),
            interval: wilson(arrived.len(), rows.len(), Z95),
            outcomes,
            time_ratio: median_max(&ratios),
            within_limit: ratios.iter().filter(|&&r| r <= TIME_RATIO_LIMIT).count(),
            path_ratio: median_max(&arrived.iter().map(|f| f.path_ratio()).collect::<Vec<_>>()),
            min_separation: min_with_seed(rows, |f| f.margins.separation_m),
            min_clearance: min_with_seed(rows, |f| f.margins.clearance_m),
            heading: mean_p95(&pooled),
            safe_stops: flown.clone().map(|f| f.safe_stops).sum(),
            interventions: flown.map(|f| f.interventions).sum(),
        }
    }
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

/// `campaign.md`: the success rate with its Wilson 95 % interval, the
/// outcomes, the summary figures and a table of every failure with its
/// reproducing command. `title` names the campaign (template and seeds),
/// `command` is the campaign's own command line.
pub fn markdown(title: &str, command: &str, rows: &[CampaignRow]) -> String {
    let f = Figures::of(rows);
    let mut s = format!("# Campaign: {title}\n\n`{command}`\n\n");
    let rate = if f.worlds > 0 {
        f.arrived as f64 / f.worlds as f64
    } else {
        0.0
    };
    let _ = writeln!(
        s,
        "**{} of {} worlds arrived** ({}; Wilson 95 % interval {} – {}).\n",
        f.arrived,
        f.worlds,
        pct(rate),
        pct(f.interval.0),
        pct(f.interval.1)
    );
    let outcomes: Vec<String> = f.outcomes.iter().map(|(k, v)| format!("{k} {v}")).collect();
    let _ = writeln!(s, "Outcomes: {}.\n", outcomes.join(", "));
    let mm = |v: Option<(f64, f64)>| {
        v.map(|(a, b)| format!("{a:.3} / {b:.3}"))
            .unwrap_or_else(|| "–".into())
    };
    let ms = |v: Option<(f64, u64)>| {
        v.map(|(x, seed)| format!("{x:.3} m (seed {seed})"))
            .unwrap_or_else(|| "–".into())
    };
    s.push_str("| figure | value |\n|---|---|\n");
    let _ = writeln!(
        s,
        "| time ÷ ideal of the arrivals, median / max | {} |",
        mm(f.time_ratio)
    );
    let _ = writeln!(
        s,
        "| arrivals within {TIME_RATIO_LIMIT} × the ideal time | {} of {} |",
        f.within_limit, f.arrived
    );
    let _ = writeln!(
        s,
        "| longest path ÷ straight line of the arrivals, median / max | {} |",
        mm(f.path_ratio)
    );
    let _ = writeln!(
        s,
        "| min separation between UAV centres, every flight | {} |",
        ms(f.min_separation)
    );
    let _ = writeln!(
        s,
        "| min clearance UAV body – obstacle, every flight | {} |",
        ms(f.min_clearance)
    );
    let _ = writeln!(
        s,
        "| heading change per step, mean / p95 (every group step of every flight) | {} |",
        f.heading
            .map(|(m, p)| format!("{m:.2}° / {p:.2}°"))
            .unwrap_or_else(|| "–".into())
    );
    let _ = writeln!(
        s,
        "| separation filter: safe stops / interventions (setpoint periods, all flights) | {} / {} |",
        f.safe_stops, f.interventions
    );
    let failures: Vec<&CampaignRow> = rows.iter().filter(|r| !r.arrived()).collect();
    if failures.is_empty() {
        s.push_str("\nNo failures.\n");
    } else {
        let _ = writeln!(s, "\n## Failures ({})\n", failures.len());
        s.push_str(
            "| seed | outcome | time ÷ ideal | parameters | reproduce |\n|---|---|---|---|---|\n",
        );
        for r in failures {
            let params: Vec<String> = r.params.iter().map(|(k, v)| format!("{k}={v}")).collect();
            let repro = if r.command.is_empty() {
                r.note.clone()
            } else {
                format!("`{}`", r.command)
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} |",
                r.seed,
                r.outcome(),
                opt(r.facts.as_ref().map(Facts::time_ratio), 3),
                params.join(" "),
                repro
            );
        }
    }
    s.push_str(
        "\nTime ÷ ideal: mission time over ‖goal − start‖ / vehicle.v_pref. Path ÷ straight: \
         the longest UAV path over ‖goal − start‖. Separation, clearance and paths are \
         recomputed from each flight's trajectory.csv and world.json; heading changes from \
         its steps.csv. See docs/campaign.md.\n",
    );
    s
}

/// Colour of an outcome word in `campaign.svg`.
fn outcome_colour(word: &str) -> &'static str {
    match word {
        ARRIVED => "#2ca02c",
        "contact" => "#d62728",
        "deadlock" => "#ff7f0e",
        "timeout" => "#9467bd",
        NO_WORLD => "#bcbd22",
        _ => "#7f7f7f",
    }
}

/// `campaign.svg`: time ÷ ideal per seed, one marker per world coloured by
/// its outcome (worlds without a time at the bottom edge), the 1.0 and
/// [`TIME_RATIO_LIMIT`] lines, and a legend with the count per outcome.
/// Each marker is a `<circle class="world" data-seed=".." data-outcome=".."
/// data-ratio="..">`.
pub fn svg(title: &str, rows: &[CampaignRow]) -> String {
    let (w, h) = (820.0, 360.0);
    let mut doc = Svg::new(w, h);
    let seeds: Vec<f64> = rows.iter().map(|r| r.seed as f64).collect();
    let (x0, x1) = match (
        seeds.iter().copied().reduce(f64::min),
        seeds.iter().copied().reduce(f64::max),
    ) {
        (Some(a), Some(b)) => (a - 0.5, b + 0.5),
        _ => (0.0, 1.0),
    };
    let top_ratio = rows
        .iter()
        .filter_map(|r| r.facts.as_ref().map(Facts::time_ratio))
        .filter(|x| x.is_finite())
        .fold(TIME_RATIO_LIMIT, f64::max);
    let ax = Axes {
        left: 64.0,
        top: 30.0,
        width: 600.0,
        height: h - 30.0 - 50.0,
        x0,
        x1,
        y0: 0.0,
        y1: top_ratio * 1.08,
    };
    doc.text(
        (w / 2.0, 18.0),
        14.0,
        "middle",
        &format!("{title}: outcome and time ÷ ideal per seed"),
        r#"font-weight="bold""#,
    );
    ax.frame(&mut doc, "seed", "mission time ÷ ideal time");
    for (y, dash) in [(1.0, "2 3"), (TIME_RATIO_LIMIT, "6 3")] {
        let (a, b) = (ax.px(ax.x0, y), ax.px(ax.x1, y));
        doc.line(
            a,
            b,
            "#555555",
            1.0,
            &format!(r#"stroke-dasharray="{dash}" class="ratio-line" data-ratio="{y}""#),
        );
    }
    let radius = (ax.scale_x() * 0.35).clamp(1.5, 5.0);
    for r in rows {
        let word = r.outcome();
        let ratio = r
            .facts
            .as_ref()
            .map(Facts::time_ratio)
            .filter(|x| x.is_finite());
        let p = ax.px(r.seed as f64, ratio.unwrap_or(0.0));
        doc.circle(
            p,
            radius,
            outcome_colour(word),
            "none",
            &format!(
                r#"class="world" data-seed="{}" data-outcome="{}" data-ratio="{}""#,
                r.seed,
                esc(word),
                ratio.map(|x| format!("{x:.4}")).unwrap_or_default()
            ),
        );
    }
    let counts = Figures::of(rows).outcomes;
    let names: Vec<(String, &str)> = counts
        .iter()
        .map(|(k, v)| (format!("{k} ({v})"), outcome_colour(k)))
        .collect();
    svg::legend(
        &mut doc,
        ax.left + ax.width + 14.0,
        ax.top + 4.0,
        names.iter().map(|(n, c)| (n.as_str(), *c)),
    );
    doc.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_hand_computed_intervals() {
        // 8 of 10: p = 0.8, z²/n = 0.384146; centre (0.8 + 0.192073) /
        // 1.384146 = 0.716740; half = 1.959964 / 1.384146 ·
        // √(0.016 + 0.0096037) = 0.226578.
        let (lo, hi) = wilson(8, 10, Z95);
        assert!((lo - 0.490162).abs() < 1e-5, "{lo}");
        assert!((hi - 0.943318).abs() < 1e-5, "{hi}");
        // 100 of 100: (1 + z²/200 − z·√(z²/40000)) / (1 + z²/100) =
        // n / (n + z²) = 100 / 103.841459 = 0.963006; the top is 1.
        let (lo, hi) = wilson(100, 100, Z95);
        assert!((lo - 0.963006).abs() < 1e-5, "{lo}");
        assert_eq!(hi, 1.0);
        // 0 of 10: top z² / (n + z²) = 3.841459 / 13.841459 = 0.277533.
        let (lo, hi) = wilson(0, 10, Z95);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.277533).abs() < 1e-5, "{hi}");
        // 98 of 100 (the issue's bar): centre (0.98 + 0.019207) / 1.038415
        // = 0.962243, half = 1.887458 · √(0.000196 + 0.0000096) = 0.032255.
        let (lo, hi) = wilson(98, 100, Z95);
        assert!((lo - 0.929988).abs() < 1e-5, "{lo}");
        assert!((hi - 0.994498).abs() < 1e-5, "{hi}");
        assert_eq!(wilson(0, 0, Z95), (0.0, 1.0));
    }

    fn facts(outcome: Outcome, time: f64, sep: f64) -> Facts {
        Facts {
            outcome,
            collisions: 0,
            mission_time_s: time,
            straight_m: 32.0,
            ideal_s: 20.0,
            max_path_m: 40.0,
            margins: Margins {
                separation_m: Some(sep),
                clearance_m: Some(0.25),
            },
            contact_m: 0.4,
            safe_stops: 1,
            interventions: 10,
            heading_changes: (0..20).map(f64::from).collect(),
        }
    }

    fn row(seed: u64, f: Option<Facts>) -> CampaignRow {
        CampaignRow {
            seed,
            params: vec![
                ("mission.uavs".into(), "4".into()),
                ("campaign.length".into(), "30.5".into()),
            ],
            world: format!("c/worlds/seed-{seed}.toml"),
            run: format!("c/runs/seed-{seed}"),
            command: format!("launcher run c/worlds/seed-{seed}.toml"),
            facts: f,
            note: String::new(),
        }
    }

    #[test]
    fn outcomes_rows_and_figures() {
        let rows = vec![
            row(1, Some(facts(Outcome::ReachedGoal, 24.0, 0.7))),
            row(2, Some(facts(Outcome::Deadlock, 50.0, 0.9))),
            // Reached the goal, but the recomputed centres touched.
            row(3, Some(facts(Outcome::ReachedGoal, 22.0, 0.35))),
            row(4, Some(facts(Outcome::ReachedGoal, 32.0, 0.8))),
            row(5, None),
            CampaignRow {
                world: String::new(),
                command: String::new(),
                note: "no valid world in 20 draws".into(),
                ..row(6, None)
            },
        ];
        let words: Vec<&str> = rows.iter().map(CampaignRow::outcome).collect();
        assert_eq!(
            words,
            [
                "arrived", "deadlock", "contact", "arrived", "error", "no_world"
            ]
        );
        let f = Figures::of(&rows);
        assert_eq!((f.worlds, f.arrived), (6, 2));
        assert_eq!(f.interval, wilson(2, 6, Z95));
        // Ratios of the arrivals: 1.2 and 1.6 (nearest-rank median 1.2).
        assert_eq!(f.time_ratio, Some((1.2, 1.6)));
        assert_eq!(f.within_limit, 1);
        assert_eq!(f.path_ratio, Some((1.25, 1.25)));
        assert_eq!(f.min_separation, Some((0.35, 3)));
        // Pooled 0..19 four times: p95 is rank 76 of 80 → 18.
        assert_eq!(f.heading, Some((9.5, 18.0)));
        assert_eq!((f.safe_stops, f.interventions), (4, 40));
        let c = csv(&rows);
        let lines: Vec<&str> = c.lines().collect();
        assert_eq!(lines.len(), 7);
        assert_eq!(
            lines[0],
            format!("seed,outcome,mission.uavs,campaign.length,{CSV_FACTS}")
        );
        assert!(
            lines[1].starts_with("1,arrived,4,30.5,32.000,20.000,24.000,1.2000,1.2500,0.7000,0.2500,0,1,10,9.500,18.000,"),
            "{}",
            lines[1]
        );
        assert!(lines[1].ends_with(",launcher run c/worlds/seed-1.toml"));
        assert!(lines[5].starts_with("5,error,4,30.5,,,,"), "{}", lines[5]);
        let md = markdown(
            "forest, seeds 1..6",
            "launcher campaign --seeds 1..6",
            &rows,
        );
        assert!(md.contains("**2 of 6 worlds arrived** (33.3 %"), "{md}");
        assert!(md.contains("## Failures (4)"), "{md}");
        assert!(md.contains("| 2 | deadlock | 2.500 | mission.uavs=4 campaign.length=30.5 | `launcher run c/worlds/seed-2.toml` |"), "{md}");
        assert!(md.contains("| 6 | no_world |  | mission.uavs=4 campaign.length=30.5 | no valid world in 20 draws |"), "{md}");
        assert!(!md.contains("seed-1.toml"), "{md}");
        let svg = svg("forest", &rows);
        assert_eq!(svg.matches(r#"class="world""#).count(), 6);
        assert!(svg.contains(r#"data-seed="4" data-outcome="arrived" data-ratio="1.6000""#));
        assert!(svg.contains("deadlock (1)"));
    }

    #[test]
    fn csv_fields_with_commas_are_quoted() {
        assert_eq!(field("a,b"), "\"a,b\"");
        assert_eq!(field("say \"x\""), "\"say \"\"x\"\"\"");
        assert_eq!(field("plain"), "plain");
        assert_eq!(field("q\",x"), "\"q\"\",x\"");
    }
}
