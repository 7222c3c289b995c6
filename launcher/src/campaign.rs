//! `launcher campaign --template forest|urban|CONFIG --seeds A..B [--jobs J]
//! [--set KEY=LO..HI|KEY=VALUE]... [--kills N] [--diverge] [--out DIR]`: a Monte-Carlo
//! campaign, optionally with N agents of every world killed.
//! From each seed a random world is drawn ([`crate::worlds`]) and written
//! as a scenario file that `launcher run` flies as it is; each is flown
//! once (a `launcher run` child per world, [`crate::batch`]), and the
//! results are written as `campaign.csv`, `campaign.md` and `campaign.svg`
//! ([`report::campaign`]).
//!
//! ```text
//! DIR/worlds/seed-007.toml   the world of seed 7 (launcher run flies it)
//! DIR/runs/seed-007/         its flight (summary.json, trajectory.csv, …)
//! DIR/logs/seed-007.log      the launcher run's output
//! DIR/campaign.csv, campaign.md, campaign.svg
//! ```

use crate::batch::{self, bar};
use crate::worlds::{self, Plan, Range, Style};
use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use report::campaign::{self as rc, CampaignRow, Facts};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// `launcher campaign`.
#[derive(Args, Clone, Debug)]
pub struct CampaignArgs {
    /// `forest` (configs/forest.toml), `urban` (configs/urban.toml) or a
    /// scenario file: the settings every world is flown with (its
    /// obstacles are not used; its width, height and altitude are).
    #[arg(long, value_name = "forest|urban|CONFIG")]
    pub template: String,
    /// The kind of world drawn (default: `forest` for the forest template,
    /// `urban` for the urban one; for a CONFIG, urban when all its
    /// obstacles are boxes, else forest).
    #[arg(long, value_enum)]
    pub world: Option<Style>,
    /// Seeds, one world each: `A..B` (both included) or `N`.
    #[arg(long, default_value = "1..100", value_name = "A..B")]
    pub seeds: String,
    /// `KEY=LO..HI`: drawn per seed; `KEY=VALUE`: fixed; KEY a scenario
    /// key or one of the generator's (see --help). Repeatable.
    #[arg(
        long = "set",
        value_name = "KEY=LO..HI|KEY=VALUE",
        long_help = worlds::set_help()
    )]
    pub set: Vec<String>,
    /// Kill N agents in every world (robustness under faults): `--kill
    /// ID@step:K` with distinct ids drawn from the seed, the first at a
    /// step in 3..=40 and each next 1..=20 steps later, as
    /// `tests/configs/double-kills.py` draws them. At most the team size
    /// less one (one UAV always survives). The kills are in the CSV
    /// (`campaign.kills`) and in each row's reproducing command.
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub kills: u32,
    /// In every world one agent, drawn from the seed, reports a decision
    /// digest other than the one it computed at its first merge
    /// (`launcher run --diverge ID@merge`): its group drops the merge the
    /// other group applies. In the CSV as `campaign.diverge`.
    #[arg(long)]
    pub diverge: bool,
    /// Output directory (default: runs/campaign-<template>-<timestamp>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// `--jobs`, `--mission-prefix` (`<prefix>-<seed>`), `--bin-dir`.
    #[command(flatten)]
    pub batch: batch::BatchArgs,
}

/// Splits `A..B` (inclusive) or `N`.
fn parse_seeds(s: &str) -> Result<Vec<u64>> {
    const MAX: u64 = 100_000;
    let num = |t: &str| -> Result<u64> {
        t.trim()
            .parse::<u64>()
            .ok()
            .filter(|&v| v <= i64::MAX as u64)
            .ok_or_else(|| {
                anyhow!(
                    "--seeds {s}: '{}' is not a seed (a whole number 0 ..= {})",
                    t.trim(),
                    i64::MAX
                )
            })
    };
    let (a, b) = match s.split_once("..") {
        Some((a, b)) => (num(a)?, num(b)?),
        None => {
            let n = num(s)?;
            (n, n)
        }
    };
    if a > b {
        bail!("--seeds {s}: the first seed is after the last");
    }
    if b - a >= MAX {
        bail!("--seeds {s}: more than {MAX} worlds");
    }
    Ok((a..=b).collect())
}

/// Splits `KEY=LO..HI` or `KEY=VALUE`.
fn parse_set(set: &str) -> Result<(String, Range)> {
    let (key, value) = set
        .split_once('=')
        .ok_or_else(|| anyhow!("--set {set}: expected KEY=LO..HI or KEY=VALUE"))?;
    let (key, value) = (key.trim(), value.trim());
    if key.is_empty() || value.is_empty() {
        bail!("--set {set}: expected KEY=LO..HI or KEY=VALUE");
    }
    let Some((lo, hi)) = value.split_once("..") else {
        return Ok((key.to_string(), Range::Value(value.to_string())));
    };
    let bound = |t: &str| -> Result<f64> {
        t.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| anyhow!("--set {set}: '{}' is not a number (LO..HI)", t.trim()))
    };
    let (l, h) = (bound(lo)?, bound(hi)?);
    if l > h {
        bail!("--set {set}: LO is greater than HI");
    }
    let int = [lo, hi].iter().all(|t| t.trim().parse::<i64>().is_ok());
    Ok((key.to_string(), Range::Uniform { lo: l, hi: h, int }))
}

/// The template's scenario, its world style and mission-name stem.
fn template(args: &CampaignArgs) -> Result<(config::Scenario, Style, String)> {
    let (scenario, default, stem) = match args.template.as_str() {
        "forest" => (
            config::Scenario::forest()?,
            Style::Forest,
            "forest".to_string(),
        ),
        "urban" => (
            config::parse(config::URBAN_TOML, "<built-in urban.toml>")?,
            Style::Urban,
            "urban".to_string(),
        ),
        path => {
            let p = Path::new(path);
            if !p.is_file() {
                bail!("--template {path}: unknown template (forest, urban or a scenario file)");
            }
            let s = config::load(p).map_err(|e| anyhow!("{e}"))?;
            let o = &s.world.obstacles;
            let urban = s.world.random_forest.is_none()
                && !o.is_empty()
                && o.iter().all(|o| matches!(o, config::Obstacle::Box { .. }));
            let stem = s.mission.name.clone();
            (s, if urban { Style::Urban } else { Style::Forest }, stem)
        }
    };
    Ok((scenario, args.world.unwrap_or(default), stem))
}

/// Rejects `--set` keys the campaign cannot apply: a `campaign.` key that
/// is not the style's, a generator value that is not a number, a scenario
/// key or value the scenario refuses (tried at both ends of a range, on
/// the template with an empty world).
fn check_sets(plan: &Plan) -> Result<()> {
    let params = plan.style.params();
    // The keys set to one value in every world are applied together
    // (`formation.shape=lattice` may be what lets `mission.uavs=24` fit);
    // each key is then tried at both ends of its range on top of them.
    let fixed: Vec<(String, String)> = plan
        .sets
        .iter()
        .filter(|(k, _)| !k.starts_with("campaign."))
        .filter_map(|(k, r)| match r {
            Range::Value(v) => Some((k.clone(), v.clone())),
            Range::Uniform { .. } => None,
        })
        .collect();
    let empty = worlds::empty_template(plan).map_err(|e| anyhow!("--template: {e}"))?;
    let try_set = |key: &str, range: &Range| -> Result<()> {
        let values = match range {
            Range::Value(v) => vec![v.clone()],
            r @ Range::Uniform { .. } => vec![r.value(0.0), r.value(1.0 - 1e-12)],
        };
        for v in values {
            let mut sets = fixed.clone();
            sets.push((key.to_string(), v.clone()));
            let mut s = empty.clone();
            s.set_all(&sets)
                .map_err(|e| anyhow!("--set {key}={v}: {e}"))?;
        }
        Ok(())
    };
    for (key, range) in &plan.sets {
        if let Some(p) = params.iter().find(|p| p.key == key) {
            let (lo, hi) = match range {
                Range::Value(v) => {
                    let x = v
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| {
                            anyhow!("--set {key}={v}: the generator's {key} takes a number")
                        })?;
                    (x, x)
                }
                Range::Uniform { lo, hi, .. } => (*lo, *hi),
            };
            let whole = |x: f64| x.fract() == 0.0 && x >= 0.0;
            if p.int && !(whole(lo) && whole(hi)) {
                bail!("--set {key}: {} takes whole numbers ≥ 0", p.what);
            }
            if !key.starts_with("campaign.") {
                try_set(key, range)?;
            }
            continue;
        }
        if key.starts_with("campaign.") || !key.contains('.') {
            let known: Vec<&str> = params.iter().map(|p| p.key).collect();
            bail!(
                "--set {key}: unknown key (the {:?} generator's keys: {}; or a scenario key such as weights.w_t)",
                plan.style,
                known.join(", ")
            );
        }
        try_set(key, range)?;
    }
    Ok(())
}

/// A planned flight of one seed, or why there is none.
struct Seed {
    seed: u64,
    world: Result<worlds::World, String>,
    name: String,
    /// Fault arguments of this world's flight (`--kill`, `--diverge`).
    faults: Vec<String>,
}

/// The agent of a world of `uavs` UAVs that `--diverge` makes differ:
/// its own stream of the seed, like the kills.
fn draw_diverge(seed: u64, uavs: usize) -> u32 {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x6469_7665_7267_6531);
    rng.random_range(0..uavs.max(1) as u32)
}

/// The `--kill` specs of a world of `uavs` UAVs from `seed` (the
/// `--kills` rule above); its own stream, so the world is the same with
/// and without kills.
fn draw_kills(seed: u64, uavs: usize, n: u32) -> Vec<String> {
    use rand::seq::SliceRandom;
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x6b69_6c6c_735f_3031);
    let mut ids: Vec<usize> = (0..uavs).collect();
    ids.shuffle(&mut rng);
    let n = (n as usize).min(uavs.saturating_sub(1));
    let mut step = rng.random_range(3..=40u32);
    let mut out = Vec::with_capacity(n);
    for (k, id) in ids.into_iter().take(n).enumerate() {
        if k > 0 {
            step += rng.random_range(1..=20u32);
        }
        out.push(format!("{id}@step:{step}"));
    }
    out
}

/// `--kill A --kill B …`.
fn kill_args(kills: &[String]) -> Vec<String> {
    kills
        .iter()
        .flat_map(|k| ["--kill".to_string(), k.clone()])
        .collect()
}

/// `launcher campaign`: exit 0 when every world arrived, 1 otherwise, 2
/// on bad input.
pub fn run(args: &CampaignArgs) -> Result<ExitCode> {
    let (plan, seeds, out, prefix) = match prepare(args) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("launcher: {e:#}");
            return Ok(ExitCode::from(2));
        }
    };
    let width = seeds
        .last()
        .map(|s| s.to_string().len())
        .unwrap_or(1)
        .max(3);
    let started = Instant::now();
    let command = std::iter::once("launcher".to_string())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    let mut planned = Vec::new();
    for &seed in &seeds {
        let name = format!("seed-{seed:0width$}");
        let mut world = worlds::draw(&plan, seed);
        let mut faults = Vec::new();
        if let Ok(w) = &mut world {
            if args.kills > 0 {
                let kills = draw_kills(seed, w.scenario.mission.uavs, args.kills);
                w.params.push(("campaign.kills".into(), kills.join(" ")));
                faults = kill_args(&kills);
            }
            if args.diverge {
                let id = draw_diverge(seed, w.scenario.mission.uavs);
                w.params.push(("campaign.diverge".into(), id.to_string()));
                faults.extend(["--diverge".to_string(), format!("{id}@merge")]);
            }
            let path = world_file(&out, &name);
            let drawn: Vec<String> = w.params.iter().map(|(k, v)| format!("{k}={v}")).collect();
            let text = format!(
                "# The world of seed {seed} of `{command}`.\n# Drawn: {}.\n# Fly it: {}\n\n{}",
                drawn.join(" "),
                reproduce(&path, &faults),
                w.scenario.to_toml()
            );
            std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        }
        planned.push(Seed {
            seed,
            world,
            name,
            faults,
        });
    }
    let flown: Vec<&Seed> = planned.iter().filter(|s| s.world.is_ok()).collect();
    let jobs: Vec<batch::Job> = flown
        .iter()
        .map(|s| batch::Job {
            config: world_file(&out, &s.name),
            out: out.join("runs").join(&s.name),
            log: out.join("logs").join(format!("{}.log", s.name)),
            mission: format!("{prefix}-{}", s.seed),
            args: s.faults.clone(),
        })
        .collect();
    let skipped = planned.len() - flown.len();
    let redrawn = flown
        .iter()
        .filter(|s| s.world.as_ref().is_ok_and(|w| w.attempts > 1))
        .count();
    eprintln!(
        "campaign of {} worlds ({} template, {:?} worlds; {redrawn} redrawn until valid{}), {} at a time, results in {}",
        planned.len(),
        args.template,
        plan.style,
        if skipped > 0 {
            format!(", {skipped} seeds without a valid world")
        } else {
            String::new()
        },
        args.batch.jobs,
        out.display()
    );
    let tty = std::io::stderr().is_terminal();
    let total = jobs.len();
    let mut arrived = 0;
    let mut finished = std::collections::BTreeSet::new();
    let completed = batch::fly(
        &jobs,
        args.batch.jobs,
        args.batch.bin_dir.as_deref(),
        &["--no-mcap"],
        |done, d| {
            let seed = flown[d.index];
            finished.insert(seed.seed);
            let status = match (&d.code, Facts::load(&jobs[d.index].out)) {
                (_, Ok(f)) => {
                    if f.outcome_word() == rc::ARRIVED {
                        arrived += 1;
                    }
                    format!("{}, {:.2} × ideal", f.outcome_word(), f.time_ratio())
                }
                (Ok(c), Err(_)) => format!("error (exit {c}, no result)"),
                (Err(e), Err(_)) => format!("could not start: {e}"),
            };
            let line = format!(
                "{} {done}/{total} seed {}: {status} ({:.1} s wall) | {arrived} of {done} arrived, {:.0} s",
                bar(done, total),
                seed.seed,
                d.wall_s,
                started.elapsed().as_secs_f64()
            );
            if tty {
                eprint!("\r{line:<100}");
            } else {
                eprintln!("{line}");
            }
        },
    )?;
    if tty && total > 0 {
        eprintln!();
    }
    // Interrupted: the worlds flown to their end (and those without a
    // valid world) are the campaign's result; the others were not flown.
    let rows: Vec<CampaignRow> = planned
        .iter()
        .filter(|s| completed || s.world.is_err() || finished.contains(&s.seed))
        .map(|s| row(&out, s))
        .collect();
    if !completed {
        eprintln!(
            "launcher: campaign interrupted: {} of {total} worlds flown; their results are in {}",
            finished.len(),
            out.display()
        );
    }
    let title = format!("{} template, seeds {}", args.template, args.seeds);
    std::fs::write(out.join("campaign.csv"), rc::csv(&rows)).context("writing campaign.csv")?;
    std::fs::write(
        out.join("campaign.md"),
        rc::markdown(&title, &command, &rows),
    )
    .context("writing campaign.md")?;
    std::fs::write(out.join("campaign.svg"), rc::svg(&title, &rows))
        .context("writing campaign.svg")?;
    let f = rc::Figures::of(&rows);
    println!(
        "{} of {} arrived (Wilson 95 %: {:.1}–{:.1} %); {}; results in {} (campaign.csv, campaign.md, campaign.svg)",
        f.arrived,
        f.worlds,
        100.0 * f.interval.0,
        100.0 * f.interval.1,
        f.outcomes
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect::<Vec<_>>()
            .join(", "),
        out.display()
    );
    Ok(if completed && f.arrived == f.worlds {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn world_file(out: &Path, name: &str) -> PathBuf {
    out.join("worlds").join(format!("{name}.toml"))
}

/// The command that flies a world again (its faults included).
fn reproduce(file: &Path, faults: &[String]) -> String {
    std::iter::once(format!("launcher run {}", file.display()))
        .chain(faults.iter().cloned())
        .collect::<Vec<_>>()
        .join(" ")
}

/// The row of one seed, from its flight's files.
fn row(out: &Path, s: &Seed) -> CampaignRow {
    let run = out.join("runs").join(&s.name);
    let (params, world, command, facts, note) = match &s.world {
        Ok(w) => {
            let file = world_file(out, &s.name);
            let facts = Facts::load(&run);
            let note = match &facts {
                Ok(_) => String::new(),
                Err(e) => format!(
                    "no result ({e}); see {}",
                    out.join("logs").join(format!("{}.log", s.name)).display()
                ),
            };
            (
                w.params.clone(),
                file.display().to_string(),
                reproduce(&file, &s.faults),
                facts.ok(),
                note,
            )
        }
        Err(e) => (Vec::new(), String::new(), String::new(), None, e.clone()),
    };
    CampaignRow {
        seed: s.seed,
        params,
        world,
        run: run.display().to_string(),
        command,
        facts,
        note,
    }
}

/// Validates everything and creates the output directories.
fn prepare(args: &CampaignArgs) -> Result<(Plan, Vec<u64>, PathBuf, String)> {
    let seeds = parse_seeds(&args.seeds)?;
    let sets = args
        .set
        .iter()
        .map(|s| parse_set(s))
        .collect::<Result<Vec<_>>>()?;
    let (template, style, stem) = template(args)?;
    let plan = Plan {
        style,
        template,
        stem,
        sets,
    };
    check_sets(&plan)?;
    let prefix = args.batch.prefix("campaign")?;
    let out = batch::out_dir(args.out.as_deref(), &format!("campaign-{}", plan.stem));
    for d in ["worlds", "runs", "logs"] {
        std::fs::create_dir_all(out.join(d))
            .with_context(|| format!("creating {}", out.join(d).display()))?;
    }
    Ok((plan, seeds, out, prefix))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kills_are_drawn_from_the_seed_within_their_rule() {
        for seed in 0..200 {
            let k = draw_kills(seed, 6, 2);
            assert_eq!(k, draw_kills(seed, 6, 2), "not a function of the seed");
            let parsed: Vec<(usize, u32)> = k
                .iter()
                .map(|s| {
                    let (id, step) = s.split_once("@step:").unwrap();
                    (id.parse().unwrap(), step.parse().unwrap())
                })
                .collect();
            assert_eq!(parsed.len(), 2);
            assert_ne!(parsed[0].0, parsed[1].0);
            assert!(parsed.iter().all(|(id, _)| *id < 6));
            assert!((3..=40).contains(&parsed[0].1));
            assert!((1..=20).contains(&(parsed[1].1 - parsed[0].1)));
        }
        // One UAV always survives; none asked, none drawn.
        assert_eq!(draw_kills(7, 3, 5).len(), 2);
        assert!(draw_kills(7, 3, 0).is_empty());
        assert_eq!(
            kill_args(&draw_kills(7, 3, 1)),
            ["--kill".to_string(), draw_kills(7, 3, 1)[0].clone()]
        );
    }

    #[test]
    fn the_diverging_agent_is_drawn_from_the_seed_over_the_whole_team() {
        let drawn: std::collections::BTreeSet<u32> =
            (0..200).map(|seed| draw_diverge(seed, 5)).collect();
        assert_eq!(drawn, (0..5).collect::<std::collections::BTreeSet<u32>>());
        assert!((0..200).all(|seed| draw_diverge(seed, 5) == draw_diverge(seed, 5)));
        assert_eq!(draw_diverge(3, 1), 0);
    }

    #[test]
    fn seed_ranges() {
        assert_eq!(parse_seeds("1..3").unwrap(), vec![1, 2, 3]);
        assert_eq!(parse_seeds(" 7 ").unwrap(), vec![7]);
        assert_eq!(parse_seeds("0..0").unwrap(), vec![0]);
        assert_eq!(parse_seeds("1..100").unwrap().len(), 100);
        for bad in [
            "3..1",
            "a..3",
            "1..",
            "..4",
            "",
            "-1..2",
            "1.5..3",
            "1..200000",
            "9223372036854775808",
        ] {
            assert!(parse_seeds(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn set_ranges_and_values() {
        assert_eq!(
            parse_set("weights.w_t=0.5..1.5").unwrap(),
            (
                "weights.w_t".into(),
                Range::Uniform {
                    lo: 0.5,
                    hi: 1.5,
                    int: false
                }
            )
        );
        assert_eq!(
            parse_set(" mission.uavs = 3..5 ").unwrap(),
            (
                "mission.uavs".into(),
                Range::Uniform {
                    lo: 3.0,
                    hi: 5.0,
                    int: true
                }
            )
        );
        assert_eq!(
            parse_set("campaign.start_dx=-2..2.5").unwrap().1,
            Range::Uniform {
                lo: -2.0,
                hi: 2.5,
                int: false
            }
        );
        assert_eq!(
            parse_set("formation.shape=lattice").unwrap().1,
            Range::Value("lattice".into())
        );
        assert_eq!(
            parse_set("weights.w_t=1.5").unwrap().1,
            Range::Value("1.5".into())
        );
        for bad in [
            "weights.w_t",
            "=1..2",
            "weights.w_t=",
            "weights.w_t=2..1",
            "weights.w_t=a..1",
            "weights.w_t=0.5...1.5",
            "weights.w_t=1..inf",
            "weights.w_t=..1",
        ] {
            assert!(parse_set(bad).is_err(), "{bad}");
        }
    }

    fn plan(sets: &[&str]) -> Result<()> {
        let args = CampaignArgs {
            template: "forest".into(),
            world: None,
            seeds: "1..2".into(),
            set: sets.iter().map(|s| s.to_string()).collect(),
            kills: 0,
            diverge: false,
            out: None,
            batch: batch::BatchArgs {
                jobs: 1,
                mission_prefix: None,
                bin_dir: None,
            },
        };
        let (template, style, stem) = template(&args)?;
        let sets = args
            .set
            .iter()
            .map(|s| parse_set(s))
            .collect::<Result<_>>()?;
        check_sets(&Plan {
            style,
            template,
            stem,
            sets,
        })
    }

    #[test]
    fn unknown_keys_and_values_are_bad_input() {
        assert!(
            plan(&[
                "weights.w_t=0.5..1.5",
                "campaign.trunks=30",
                "mission.uavs=4..6"
            ])
            .is_ok()
        );
        assert!(plan(&["safety.enabled=false", "campaign.clutter=0..2"]).is_ok());
        // 24 UAVs fit as a lattice, not as a polygon: the keys set to one
        // value are judged together, in either order.
        assert!(plan(&["formation.shape=lattice", "mission.uavs=24"]).is_ok());
        assert!(plan(&["mission.uavs=20..24", "formation.shape=lattice"]).is_ok());
        assert!(plan(&["mission.uavs=24"]).is_err());
        let msg = |sets: &[&str]| format!("{:#}", plan(sets).unwrap_err());
        assert!(msg(&["campaign.buildings=4"]).contains("unknown key"));
        assert!(msg(&["campaign.nope=1..2"]).contains("campaign.trunks"));
        assert!(msg(&["beta=1"]).contains("unknown key"));
        assert!(msg(&["weights.nope=1"]).contains("weights.nope"));
        assert!(msg(&["weights.w_t=-1..1"]).contains("weights.w_t"));
        assert!(msg(&["campaign.trunks=2.5"]).contains("whole numbers"));
        assert!(msg(&["campaign.length=far"]).contains("takes a number"));
        assert!(msg(&["mission.uavs=0..4"]).contains("mission.uavs"));
        let bad_template = CampaignArgs {
            template: "jungle".into(),
            world: None,
            seeds: "1".into(),
            set: vec![],
            kills: 0,
            diverge: false,
            out: None,
            batch: batch::BatchArgs {
                jobs: 1,
                mission_prefix: None,
                bin_dir: None,
            },
        };
        assert!(format!("{:#}", template(&bad_template).unwrap_err()).contains("unknown template"));
    }
}
