//! `worldsim --config FILE --mission-id ID [--out DIR] [--lockstep|--realtime]`
//!
//! The one process that owns the world (DESIGN §1, §7): it simulates every
//! UAV, serves each agent its own state and lidar scan on `sense/<id>`,
//! takes position commands on `cmd/<id>`, detects collisions and records
//! `trajectory.csv` at 50 Hz and the decimated scans in `lidar.jsonl`.
//! Progress goes to stdout as JSON lines (`report::events::WorldEvent`),
//! logs to stderr.

use worldsim::{convert, serve};

use anyhow::{Context, Result};
use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;

/// Quadrotor world simulator of a formation mission.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    /// Scenario file (TOML).
    #[arg(long)]
    config: PathBuf,
    /// Mission id (names the services: iceoryx2 shared memory or Zenoh key
    /// expressions `fc/<mission>/…`).
    #[arg(long)]
    mission_id: String,
    /// Directory for trajectory.csv (default: current directory).
    #[arg(long, default_value = ".")]
    out: PathBuf,
    /// Override mission.uavs.
    #[arg(long)]
    uavs: Option<usize>,
    /// Override mission.seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Wait for every live agent's command before simulating a planning
    /// period (default unless the scenario says `run.mode = "realtime"`).
    #[arg(long, conflicts_with = "realtime")]
    lockstep: bool,
    /// Run the clock at `run.realtime_factor`; late agents keep their target.
    #[arg(long)]
    realtime: bool,
    /// With `comms.transport = "zenoh"`: a Zenoh endpoint to listen on,
    /// e.g. `tcp/0.0.0.0:7447` for agents on other hosts (default
    /// `tcp/127.0.0.1:0`: loopback, any port). Repeatable.
    #[arg(long, value_name = "ENDPOINT")]
    zenoh_listen: Vec<String>,
    /// With `comms.transport = "zenoh"`: a Zenoh endpoint to connect to
    /// (retried until it listens). Repeatable.
    #[arg(long, value_name = "ENDPOINT")]
    zenoh_connect: Vec<String>,
}

fn main() -> ExitCode {
    let args = Args::parse();
    report::logs::init();
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            ExitCode::from(1)
        }
    }
}

fn run(args: Args) -> Result<()> {
    let mut scenario = config::load(&args.config).map_err(|e| anyhow::anyhow!("{e}"))?;
    if let Some(n) = args.uavs {
        scenario = scenario.with_uavs(n).map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    if let Some(s) = args.seed {
        scenario = scenario.with_seed(s).map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    let realtime = args.realtime || (!args.lockstep && scenario.run.mode == config::Mode::Realtime);
    let opts = bus::BusOptions {
        transport: scenario.comms.transport,
        settings: bus::ServiceSettings::for_agents(scenario.mission.uavs),
        zenoh: bus::ZenohOptions {
            config_file: scenario.comms.zenoh_config.clone(),
            listen: args.zenoh_listen.clone(),
            connect: args.zenoh_connect.clone(),
            scouting: scenario.comms.zenoh_scouting,
        },
    };
    tracing::info!(
        "mission {}, {} UAVs, {}, over {}, output in {}",
        args.mission_id,
        scenario.mission.uavs,
        if realtime { "real time" } else { "lockstep" },
        opts.transport,
        args.out.display()
    );
    bus::signals::install().context("installing the signal handlers")?;
    let sim = convert::build_sim(&scenario).context("building the simulation")?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let mode = if realtime {
        serve::Mode::Realtime(scenario.run.realtime_factor)
    } else {
        serve::Mode::Lockstep
    };
    serve::serve(&scenario, sim, &args.mission_id, &args.out, mode, &opts)
}
