//! `launcher`: validates a scenario, spawns `worldsim` and one `agent` per
//! UAV, supervises the mission and writes its results (DESIGN §1, §8).
//!
//! Exit codes: 0 mission succeeded, 1 mission failed, 2 bad input.

mod batch;
mod bench;
mod campaign;
mod children;
mod cli;
mod faults;
mod mission;
mod netns;
mod output;
mod plan;
mod plots;
mod privilege;
mod progress;
mod sweep;
mod throttle;
mod worlds;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    let result = match cli.command {
        cli::Command::Validate(args) => cli::validate(&args),
        cli::Command::Run(args) => mission::run(*args),
        cli::Command::Bench(args) => bench::run(args),
        cli::Command::Sweep(args) => sweep::run(&args),
        cli::Command::Campaign(args) => campaign::run(&args),
        cli::Command::Plot(args) => plots::run(&args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("launcher: {e:#}");
            ExitCode::from(2)
        }
    }
}
