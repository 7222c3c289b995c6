//! Command line (DESIGN §8).

use anyhow::Result;
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Distributed formation control of a UAV swarm: one process per UAV.
#[derive(Parser)]
#[command(version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Fly a mission: worldsim + one agent process per UAV.
    Run(Box<RunArgs>),
    /// Check a scenario file and print what it describes.
    Validate(ValidateArgs),
    /// Benchmarks: consensus rounds (iceoryx2 vs sockets vs one hop) and
    /// planning time per step (BENCHMARKS.md).
    Bench(crate::bench::BenchArgs),
    /// Fly a scenario once per value of one parameter (thesis chapter 5).
    Sweep(crate::sweep::SweepArgs),
    /// Fly many random worlds drawn from seeds (a Monte-Carlo campaign):
    /// campaign.csv, campaign.md (success rate, failures) and campaign.svg.
    Campaign(crate::campaign::CampaignArgs),
    /// Regenerate plots/ and report.html of finished run directories.
    Plot(crate::plots::PlotArgs),
}

#[derive(Args, Clone, Debug)]
pub struct RunArgs {
    /// Scenario file (TOML). Omitted: the built-in forest scenario.
    pub config: Option<PathBuf>,
    /// Output directory (default: runs/<mission>-<timestamp>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override mission.uavs.
    #[arg(long)]
    pub uavs: Option<usize>,
    /// Override mission.seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Mission id for the shared-memory services (default: mission.name).
    #[arg(long)]
    pub mission_id: Option<String>,
    /// Override comms.transport: `iceoryx2` (shared memory, the default) or
    /// `zenoh` (needs a build with the zenoh feature). Over Zenoh every
    /// process gets its own loopback endpoint (worldsim listens, the
    /// agents connect to it and to each other), so concurrent missions
    /// never meet.
    #[arg(long, value_name = "iceoryx2|zenoh")]
    pub transport: Option<String>,
    /// With `--transport zenoh`: run worldsim and every agent in a Linux
    /// network namespace of its own (`fc-<mission>-w`, `fc-<mission>-a<i>`),
    /// joined by veth pairs to one bridge in `fc-<mission>-hub`, as if each
    /// were a host; deleted on every exit. Needs root.
    #[arg(long)]
    pub netns: bool,
    /// With `--transport zenoh`: every process also connects to this
    /// endpoint, e.g. a Zenoh router or an outside tool listening on
    /// `tcp/127.0.0.1:7450` that subscribes to
    /// `fc/<mission>/telemetry/*` (JSON). Not with `--netns`. Repeatable.
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_connect: Vec<String>,
    /// With `--transport zenoh`: start only this part of the mission, for
    /// a swarm spread over hosts: `worldsim` (writes trajectory.csv and
    /// summary.json), or agents `A..B` (both included) or `A` (write
    /// agent_steps.jsonl and safety.jsonl, and end when their simulator
    /// does). The other parts are started by hand or by other launchers
    /// with the same CONFIG and `--mission-id`; see the README's
    /// three-host recipe. Needs `--zenoh-listen` and, for agents,
    /// `--zenoh-connect`.
    #[arg(long, value_name = "worldsim|A..B")]
    pub only: Option<String>,
    /// With `--only`: the endpoint the processes started here listen on,
    /// e.g. `tcp/0.0.0.0:7447` for worldsim, `tcp/10.0.0.2:0` for agents
    /// (port 0: one free port each). Repeatable.
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_listen: Vec<String>,
    /// Impair every agent's receipts of swarm traffic (rounds and
    /// beacons) on either transport, in user space:
    /// `delay=20ms,jitter=5ms,loss=2%[,seed=S]` (each part optional; sets
    /// `comms.link_faults`). Reproducible from the seed; counted in
    /// summary.json (`link_dropped`, `resent_rounds`).
    #[arg(long, value_name = "delay=MS,jitter=MS,loss=P%[,seed=S]")]
    pub link_faults: Option<String>,
    /// Directory holding the `agent` and `worldsim` binaries
    /// (default: the launcher's own directory).
    #[arg(long, env = "FORMATION_BIN_DIR")]
    pub bin_dir: Option<PathBuf>,
    /// Print progress even when stderr is not a terminal.
    #[arg(long)]
    pub progress: bool,
    /// SIGKILL a process: `ID@step:K` once worldsim has simulated step K,
    /// `ID@t:SECONDS` at simulated time t; ID is an agent id or
    /// `worldsim`. Repeatable.
    #[arg(long = "kill", value_name = "ID@step:K|ID@t:SECONDS")]
    pub kill: Vec<String>,
    /// SIGSTOP a process at `ID@step:K` (or `ID@t:SECONDS`), and SIGCONT
    /// it after `:for=SECONDS` of wall time when given. Repeatable.
    #[arg(long = "stop", value_name = "ID@step:K[:for=SECONDS]")]
    pub stop: Vec<String>,
    /// Slow an agent without stopping it: limit its process to P % of one
    /// core at `ID@step:K` (or `ID@t:SECONDS`), lifted after
    /// `:for=SECONDS` of wall time when given, e.g. `3@step:10:cpu=5%:for=6`
    /// (a cgroup CPU quota; needs root). A slow agent must not be dropped.
    /// Repeatable.
    #[arg(long = "throttle", value_name = "ID@step:K:cpu=P%[:for=SECONDS]")]
    pub throttle: Vec<String>,
    /// Make an agent's decision differ: at the first step whose merge
    /// test says merge, agent ID reports a decision digest other than the
    /// one it computed (as a flipped bit or floating-point drift would),
    /// so its group holds and drops the merge the other group applies.
    /// Repeatable.
    #[arg(long = "diverge", value_name = "ID@merge")]
    pub diverge: Vec<String>,
    /// Fault injection: publish this many hostile messages per second on
    /// the swarm bus from a foreign node (garbage, truncated, oversized,
    /// wrong version / mission, forged senders, NaN positions, huge
    /// claims) while the mission flies.
    #[arg(long, value_name = "PER_SECOND")]
    pub flood: Option<u32>,
    /// Do not write the 3-D recording `DIR/flight.mcap` (Foxglove).
    #[arg(long)]
    pub no_mcap: bool,
    /// Override one config key, e.g. `--set safety.enabled=false` (fly the
    /// thesis's pipeline without the separation filter) or
    /// `--set weights.w_t=1.5`; validated like the file. Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

#[derive(Args, Clone, Debug)]
pub struct ValidateArgs {
    /// Scenario file (TOML).
    pub config: PathBuf,
}

/// `launcher validate CONFIG`: exit 0 and a one-paragraph description, or
/// exit 2 and the error naming file, line and key.
pub fn validate(args: &ValidateArgs) -> Result<ExitCode> {
    match config::load(&args.config) {
        Ok(s) => {
            let world = s.world()?;
            println!(
                "{}: mission '{}', {} UAVs, {} obstacles, start {:?} → goal {:?}: valid",
                args.config.display(),
                s.mission.name,
                s.mission.uavs,
                world.obstacles.len(),
                s.mission.start,
                s.mission.goal
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("{e}");
            Ok(ExitCode::from(2))
        }
    }
}
