//! `agent --config FILE --id I --mission-id ID`: one UAV (DESIGN §3).
//!
//! It knows its own state and scan (from worldsim) and what the other
//! agents tell it on the swarm bus; nothing else. The mission loop is the
//! `agent` library's ([`agent::fly`]); this binary parses the command
//! line and opens the mission's transport. One JSON line per step on
//! stdout (`report::events::AgentEvent`), logs on stderr.

use agent::{bench, mission};

use anyhow::{Context, Result};
use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;

/// One UAV of a formation mission.
#[derive(Parser, Debug)]
#[command(version, about)]
pub struct Args {
    /// Scenario file (TOML).
    #[arg(long)]
    pub config: PathBuf,
    /// This UAV's id (0 ..= uavs − 1).
    #[arg(long)]
    pub id: u32,
    /// Mission id (names the services: iceoryx2 shared memory or Zenoh key
    /// expressions `fc/<mission>/…`).
    #[arg(long)]
    pub mission_id: String,
    /// Override mission.uavs.
    #[arg(long)]
    pub uavs: Option<usize>,
    /// Override mission.seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// With `comms.transport = "zenoh"`: a Zenoh endpoint to listen on,
    /// e.g. `tcp/0.0.0.0:7448` (default `tcp/127.0.0.1:0`: loopback, any
    /// port). Repeatable.
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_listen: Vec<String>,
    /// With `comms.transport = "zenoh"`: a Zenoh endpoint to connect to,
    /// e.g. worldsim's `tcp/10.0.0.1:7447` (retried until it listens).
    /// Repeatable.
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_connect: Vec<String>,
    /// Fault injection (`launcher run --diverge ID@merge`): at the first
    /// step whose merge test says merge, report a decision digest other
    /// than the one computed, as a member whose decision differs would.
    #[arg(long)]
    pub diverge_at_merge: bool,
}

fn main() -> ExitCode {
    // `agent bench …` (launcher bench); every other command line is the
    // mission's, unchanged.
    report::logs::init();
    if std::env::args_os().nth(1).is_some_and(|a| a == "bench") {
        return match bus::signals::install()
            .context("installing the signal handlers")
            .and_then(|()| bench::main(std::env::args_os().skip(1)))
        {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                tracing::error!("agent bench: {e:#}");
                ExitCode::from(1)
            }
        };
    }
    let args = Args::parse();
    match bus::signals::install()
        .context("installing the signal handlers")
        .and_then(|()| run(&args))
    {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("agent {}: {e:#}", args.id);
            ExitCode::from(1)
        }
    }
}

fn run(args: &Args) -> Result<()> {
    let mut scenario = config::load(&args.config).map_err(|e| anyhow::anyhow!("{e}"))?;
    if let Some(n) = args.uavs {
        scenario = scenario.with_uavs(n).map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    if let Some(s) = args.seed {
        scenario = scenario.with_seed(s).map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    if args.id as usize >= scenario.mission.uavs {
        anyhow::bail!(
            "--id {} but the mission has {} UAVs",
            args.id,
            scenario.mission.uavs
        );
    }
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
        "agent {}: mission {}, {} UAVs, over {}",
        args.id,
        args.mission_id,
        scenario.mission.uavs,
        opts.transport
    );
    let injected = mission::Injected {
        diverge_at_merge: args.diverge_at_merge,
    };
    mission::fly_on_bus(&scenario, args.id, &args.mission_id, &opts, injected)
}
