//! A mission as prepared before its first process starts ([`Plan`]):
//! `launcher run` builds it, the supervisor flies it, the output files
//! are written from it.

use crate::faults::Fault;
use std::path::PathBuf;

/// Everything a mission needs before the first process starts.
pub struct Plan {
    pub scenario: config::Scenario,
    pub mission_id: String,
    pub out: PathBuf,
    pub config_path: PathBuf,
    pub bin_dir: PathBuf,
    pub progress: bool,
    /// `--kill` / `--stop`, in command-line order.
    pub faults: Vec<Fault>,
    /// `--flood` rate (samples per second).
    pub flood: Option<u32>,
    /// Write `flight.mcap` (not `--no-mcap`).
    pub mcap: bool,
    /// `--netns`: every process in a network namespace of its own.
    pub netns: bool,
    /// `--zenoh-connect`: endpoints every process also connects to.
    pub zenoh_connect: Vec<String>,
}

impl Plan {
    /// The mission's transport (`comms.transport`, `--transport`).
    pub fn transport(&self) -> config::Transport {
        self.scenario.comms.transport
    }
}
