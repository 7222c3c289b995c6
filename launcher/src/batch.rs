//! Many missions flown `parallel` at a time, each a `launcher run` child
//! process of this binary on its own scenario file, output directory, log
//! and mission id (`launcher sweep`, `launcher campaign`).
//!
//! A SIGINT (Ctrl-C) or SIGTERM stops the batch: the runs in flight get a
//! SIGTERM (each cleans up its mission as on its own Ctrl-C), no further
//! run starts, and [`fly`] says it was interrupted. Before, Ctrl-C on a
//! terminal interrupted the runs in flight and the batch went on with the
//! next, and a SIGTERM to the batch alone left its runs behind.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// How often a run in flight is checked for its end or a stop request.
const WATCH: Duration = Duration::from_millis(50);

/// One planned mission.
#[derive(Clone, Debug)]
pub struct Job {
    /// Scenario file flown.
    pub config: PathBuf,
    /// `--out` of the run.
    pub out: PathBuf,
    /// File receiving the run's stdout and stderr.
    pub log: PathBuf,
    /// `--mission-id` of the run.
    pub mission: String,
    /// Arguments of this run only (after the shared ones), e.g. its faults.
    pub args: Vec<String>,
}

/// A finished mission.
pub struct Done {
    /// Index of its job.
    pub index: usize,
    /// Exit code of `launcher run` (−1 when killed by a signal), or why it
    /// could not start.
    pub code: std::io::Result<i32>,
    /// Wall time (s).
    pub wall_s: f64,
}

/// Flies `jobs`, `parallel` at a time, with `extra` arguments for every
/// `launcher run` (`bin_dir`: `--bin-dir`); `each` is called in this
/// thread with the number finished so far and each mission as it ends.
/// `Ok(false)` when a stop signal ended the batch early (module docs):
/// then only the jobs `each` saw were flown to their end.
pub fn fly(
    jobs: &[Job],
    parallel: usize,
    bin_dir: Option<&Path>,
    extra: &[&str],
    mut each: impl FnMut(usize, &Done),
) -> Result<bool> {
    let exe = std::env::current_exe().context("locating the launcher binary")?;
    bus::signals::install().context("installing the signal handlers")?;
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<Done>();
    std::thread::scope(|scope| {
        for _ in 0..parallel.clamp(1, jobs.len().max(1)) {
            let tx = tx.clone();
            let (next, exe) = (&next, &exe);
            scope.spawn(move || {
                loop {
                    if bus::signals::stop_requested() {
                        break;
                    }
                    let index = next.fetch_add(1, Ordering::SeqCst);
                    let Some(job) = jobs.get(index) else { break };
                    let t0 = Instant::now();
                    let code = run_one(exe, job, bin_dir, extra);
                    if bus::signals::stop_requested() {
                        // Cut short: not a result.
                        break;
                    }
                    let done = Done {
                        index,
                        code,
                        wall_s: t0.elapsed().as_secs_f64(),
                    };
                    if tx.send(done).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for (k, done) in rx.into_iter().enumerate() {
            each(k + 1, &done);
        }
    });
    Ok(!bus::signals::stop_requested())
}

fn run_one(exe: &Path, job: &Job, bin_dir: Option<&Path>, extra: &[&str]) -> std::io::Result<i32> {
    let log = std::fs::File::create(&job.log)?;
    let mut cmd = Command::new(exe);
    cmd.arg("run")
        .arg(&job.config)
        .arg("--out")
        .arg(&job.out)
        .args(["--mission-id", &job.mission])
        .args(extra)
        .args(&job.args)
        .stdin(Stdio::null())
        .stdout(log.try_clone()?)
        .stderr(log);
    if let Some(b) = bin_dir {
        cmd.arg("--bin-dir").arg(b);
    }
    let mut child = cmd.spawn()?;
    let mut told = false;
    loop {
        if let Some(status) = child.try_wait()? {
            return Ok(status.code().unwrap_or(-1));
        }
        if !told && bus::signals::stop_requested() {
            // SAFETY: our own child, not yet reaped.
            unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
            told = true;
        }
        std::thread::sleep(WATCH);
    }
}

/// The options of every batch command (`launcher sweep`, `launcher
/// campaign`).
#[derive(clap::Args, Clone, Debug)]
pub struct BatchArgs {
    /// Missions flown at the same time.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Prefix of the missions' ids (`<prefix>-<n>`, n the run's index or
    /// seed; default `<command>-<pid>`).
    #[arg(long)]
    pub mission_prefix: Option<String>,
    /// Directory holding the `agent` and `worldsim` binaries (passed on).
    #[arg(long, env = "FORMATION_BIN_DIR")]
    pub bin_dir: Option<PathBuf>,
}

impl BatchArgs {
    /// Checks `--jobs` and gives the mission-id prefix of the batch
    /// `kind` ([`mission_prefix`]).
    pub fn prefix(&self, kind: &str) -> Result<String> {
        if self.jobs == 0 {
            anyhow::bail!("--jobs must be at least 1");
        }
        mission_prefix(self.mission_prefix.as_deref(), kind)
    }
}

/// The prefix of a batch's mission ids (`<prefix>-<n>`): `given`, or
/// `<kind>-<pid>`; checked as a mission id.
pub fn mission_prefix(given: Option<&str>, kind: &str) -> Result<String> {
    let prefix = given.map_or_else(|| format!("{kind}-{}", std::process::id()), str::to_string);
    bus::mission::MissionId::new(&format!("{prefix}-0"))
        .map_err(|e| anyhow::anyhow!("--mission-prefix: {e}"))?;
    Ok(prefix)
}

/// `given`, or the default output directory `runs/<name>-<seconds since
/// the epoch>`.
pub fn out_dir(given: Option<&Path>, name: &str) -> PathBuf {
    given.map_or_else(
        || {
            let secs = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0);
            PathBuf::from("runs").join(format!("{name}-{secs}"))
        },
        Path::to_path_buf,
    )
}

/// A progress bar of 20 characters.
pub fn bar(done: usize, total: usize) -> String {
    let width = 20;
    let filled = done * width / total.max(1);
    format!("[{}{}]", "#".repeat(filled), ".".repeat(width - filled))
}
