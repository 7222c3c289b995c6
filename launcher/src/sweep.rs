//! `launcher sweep CONFIG --set KEY=V1,V2,... [--jobs J]`: the sensitivity
//! analysis of thesis chapter 5. One `launcher run` per value (a child
//! process of this binary, on the scenario with KEY set), then δ_t, δ_s,
//! δ_r, outcome, mission time and longest path per value, printed and
//! written as `sweep.csv`, `sweep.svg` and `sweep.md` (with the verdict on
//! the thesis's trend where Tables 5.1–5.4 have one).
//!
//! Keys are the scenario's dotted keys (`weights.w_t`, `weights.w_r`,
//! `weights.w_s`, `planner.step_length`, …) and `beta`, which sets
//! w_a = β · w_d with w_d as configured (Table 5.4: β = w_a / w_d).

use crate::batch::{self, bar};
use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use report::files::Summary;
use report::sweep::{self, SweepRow};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// `launcher sweep`.
#[derive(Args, Clone, Debug)]
pub struct SweepArgs {
    /// Scenario file (TOML).
    pub config: PathBuf,
    /// KEY=V1,V2,... (one key; `beta` means w_a / w_d with w_d fixed).
    #[arg(long = "set", value_name = "KEY=V1,V2,...")]
    pub set: String,
    /// Output directory (default: runs/sweep-<mission>-<key>-<timestamp>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// `--jobs`, `--mission-prefix` (`<prefix>-<index>`), `--bin-dir`.
    #[command(flatten)]
    pub batch: batch::BatchArgs,
}

/// One planned run: the value and the mission flown with it.
struct Job {
    value: String,
    run: batch::Job,
}

/// Splits `KEY=V1,V2,...`.
fn parse_set(set: &str) -> Result<(String, Vec<String>)> {
    let (key, values) = set
        .split_once('=')
        .ok_or_else(|| anyhow!("--set {set}: expected KEY=V1,V2,..."))?;
    let values: Vec<String> = values
        .split(',')
        .map(|v| v.trim().to_string())
        .filter(|v| !v.is_empty())
        .collect();
    if key.trim().is_empty() || values.is_empty() {
        bail!("--set {set}: expected KEY=V1,V2,...");
    }
    Ok((key.trim().to_string(), values))
}

/// The scenario with `key` set to `value` (`beta`: w_a = β · w_d).
fn apply(base: &config::Scenario, key: &str, value: &str) -> Result<config::Scenario> {
    let mut s = base.clone();
    if key == "beta" {
        let beta: f64 = value
            .parse()
            .map_err(|_| anyhow!("--set beta={value}: not a number"))?;
        let w_a = beta * s.weights.w_d;
        s.set("weights.w_a", &format!("{w_a:?}"))
            .map_err(|e| anyhow!("beta={value}: {e}"))?;
    } else {
        s.set(key, value).map_err(|e| anyhow!("{e}"))?;
    }
    Ok(s)
}

/// A file-name-safe form of a value.
fn slug(v: &str) -> String {
    v.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// `launcher sweep`: exit 0 when every run reached the goal, 1 when some
/// did not, 2 on bad input.
pub fn run(args: &SweepArgs) -> Result<ExitCode> {
    let plan = match prepare(args) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("launcher: {e:#}");
            return Ok(ExitCode::from(2));
        }
    };
    let (key, out, jobs) = plan;
    let (rows, completed) = fly(args, &jobs)?;
    let text = sweep::text(&key, &rows);
    print!("{text}");
    std::fs::write(out.join("sweep.csv"), sweep::csv(&key, &rows)).context("writing sweep.csv")?;
    std::fs::write(out.join("sweep.svg"), sweep::svg(&key, &rows)).context("writing sweep.svg")?;
    std::fs::write(
        out.join("sweep.md"),
        sweep::markdown(&key, &args.config.display().to_string(), &rows),
    )
    .context("writing sweep.md")?;
    eprintln!(
        "sweep of {key}: {} runs, results in {} (sweep.csv, sweep.svg, sweep.md)",
        rows.len(),
        out.display()
    );
    if !completed {
        eprintln!("launcher: sweep interrupted: the runs not flown have no summary");
    }
    Ok(if completed && rows.iter().all(|r| r.reached_goal) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// Validates everything and writes one scenario file per value.
fn prepare(args: &SweepArgs) -> Result<(String, PathBuf, Vec<Job>)> {
    let (key, values) = parse_set(&args.set)?;
    let base = config::load(&args.config).map_err(|e| anyhow!("{e}"))?;
    let scenarios: Vec<config::Scenario> = values
        .iter()
        .map(|v| apply(&base, &key, v))
        .collect::<Result<_>>()?;
    let prefix = args.batch.prefix("sweep")?;
    let out = batch::out_dir(
        args.out.as_deref(),
        &format!("sweep-{}-{}", base.mission.name, slug(&key)),
    );
    for d in ["configs", "runs", "logs"] {
        std::fs::create_dir_all(out.join(d))
            .with_context(|| format!("creating {}", out.join(d).display()))?;
    }
    let mut jobs = Vec::new();
    for (i, (v, s)) in values.iter().zip(&scenarios).enumerate() {
        let name = format!("{i:02}-{}", slug(v));
        let config = out.join("configs").join(format!("{name}.toml"));
        std::fs::write(&config, s.to_toml())
            .with_context(|| format!("writing {}", config.display()))?;
        jobs.push(Job {
            value: v.clone(),
            run: batch::Job {
                config,
                out: out.join("runs").join(&name),
                log: out.join("logs").join(format!("{name}.log")),
                mission: format!("{prefix}-{i}"),
                args: Vec::new(),
            },
        });
    }
    Ok((key, out, jobs))
}

/// Flies the jobs, `--jobs` at a time, printing one progress line per
/// finished run; returns the rows in value order.
/// The rows of every run, and whether the batch ran to its end (not
/// stopped by a signal: then the runs not flown have no summary).
fn fly(args: &SweepArgs, jobs: &[Job]) -> Result<(Vec<SweepRow>, bool)> {
    let total = jobs.len();
    let started = Instant::now();
    eprintln!("{} 0/{total} sweep of {}", bar(0, total), args.set);
    let runs: Vec<batch::Job> = jobs.iter().map(|j| j.run.clone()).collect();
    let completed = batch::fly(
        &runs,
        args.batch.jobs,
        args.batch.bin_dir.as_deref(),
        &[],
        |done, d| {
            let job = &jobs[d.index];
            let status = match &d.code {
                Ok(c) => summary_line(&job.run.out, *c),
                Err(e) => format!("could not start: {e}"),
            };
            eprintln!(
                "{} {done}/{total} {}={}: {status} ({:.1} s wall, {:.0} s elapsed)",
                bar(done, total),
                args.set.split('=').next().unwrap_or(""),
                job.value,
                d.wall_s,
                started.elapsed().as_secs_f64()
            );
        },
    )?;
    let rows = jobs
        .iter()
        .map(|j| {
            let summary = read_summary(&j.run.out);
            SweepRow::new(&j.value, j.run.out.clone(), summary.as_ref())
        })
        .collect();
    Ok((rows, completed))
}

/// The run's summary; `None` (said on stderr unless the file is missing)
/// when it cannot be read.
fn read_summary(dir: &Path) -> Option<Summary> {
    let path = dir.join("summary.json");
    match Summary::read(&path) {
        Ok(s) => Some(s),
        Err(e) => {
            if path.exists() {
                eprintln!("launcher sweep: {e}");
            }
            None
        }
    }
}

fn summary_line(dir: &Path, code: i32) -> String {
    match read_summary(dir) {
        Some(s) => format!(
            "{}, {} s, δ_t {} m, δ_s {} m, δ_r {} rad",
            s.outcome,
            report::html::num(s.mission_time_s, 2),
            report::html::num(s.delta_t_m, 3),
            report::html::num(s.delta_s_m, 3),
            report::html::num(s.delta_r_rad, 3)
        ),
        None => format!("no summary.json (exit {code}), see the log"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_parsing() {
        assert_eq!(
            parse_set("weights.w_t=0.5, 1,1.5").unwrap(),
            (
                "weights.w_t".to_string(),
                vec!["0.5".into(), "1".into(), "1.5".into()]
            )
        );
        assert!(parse_set("weights.w_t").is_err());
        assert!(parse_set("=1,2").is_err());
        assert!(parse_set("k=").is_err());
        assert_eq!(slug("1.5"), "1.5");
        assert_eq!(slug("a b/c"), "a_b_c");
    }

    #[test]
    fn beta_sets_w_a_from_w_d() {
        let base = config::parse(config::FOREST_TOML, "forest").unwrap();
        let s = apply(&base, "beta", "0.5").unwrap();
        assert_eq!(s.weights.w_a, 0.5 * base.weights.w_d);
        assert_eq!(s.weights.w_d, base.weights.w_d);
        let s = apply(&base, "weights.w_t", "1.25").unwrap();
        assert_eq!(s.weights.w_t, 1.25);
        assert!(apply(&base, "beta", "x").is_err());
        assert!(apply(&base, "weights.nope", "1").is_err());
        assert!(apply(&base, "weights.w_t", "-1").is_err());
    }
}
