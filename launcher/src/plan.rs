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
    /// `--kill` / `--stop` / `--throttle`, in command-line order.
    pub faults: Vec<Fault>,
    /// The host's CPU controller (found when a `--throttle` is given).
    pub cpu_controller: Option<crate::throttle::CpuController>,
    /// `--flood` rate (samples per second).
    pub flood: Option<u32>,
    /// Write `flight.mcap` (not `--no-mcap`).
    pub mcap: bool,
    /// `--netns`: every process in a network namespace of its own.
    pub netns: bool,
    /// `--zenoh-connect`: endpoints every process also connects to.
    pub zenoh_connect: Vec<String>,
    /// `--only`: the part of the mission started here (`None`: all).
    pub only: Option<Only>,
    /// `--zenoh-listen` (with `--only`): where the processes listen.
    pub zenoh_listen: Vec<String>,
    /// `--diverge ID@merge`: agents that report a digest other than the
    /// one computed at their first merge.
    pub diverge: std::collections::BTreeSet<u32>,
}

/// `launcher run --only`: one part of a mission spread over hosts.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Only {
    /// The simulator alone.
    Worldsim,
    /// These agents alone (ids, ascending).
    Agents(Vec<u32>),
}

impl Only {
    /// `worldsim`, `A..B` (both included) or `A`, for a mission of `uavs`.
    pub fn parse(text: &str, uavs: usize) -> Result<Self, String> {
        let t = text.trim();
        if t == "worldsim" {
            return Ok(Only::Worldsim);
        }
        let id = |v: &str| -> Result<u32, String> {
            let i: u32 = v
                .trim()
                .parse()
                .map_err(|_| format!("--only {text}: `worldsim`, `A..B` or `A` (agent ids)"))?;
            if i as usize >= uavs {
                return Err(format!(
                    "--only {text}: agent {i}, but the mission has {uavs} UAVs"
                ));
            }
            Ok(i)
        };
        let (a, b) = match t.split_once("..") {
            Some((a, b)) => (id(a)?, id(b)?),
            None => (id(t)?, id(t)?),
        };
        if a > b {
            return Err(format!("--only {text}: {a} > {b}"));
        }
        Ok(Only::Agents((a..=b).collect()))
    }

    /// Whether the simulator is started here.
    pub fn runs_world(only: Option<&Only>) -> bool {
        !matches!(only, Some(Only::Agents(_)))
    }

    /// The agents started here, of `uavs`.
    pub fn agents(only: Option<&Only>, uavs: usize) -> Vec<u32> {
        match only {
            None => (0..uavs as u32).collect(),
            Some(Only::Worldsim) => Vec::new(),
            Some(Only::Agents(ids)) => ids.clone(),
        }
    }

    /// For summary.json: what this launcher ran.
    pub fn describe(&self) -> String {
        match self {
            Only::Worldsim => "worldsim".into(),
            Only::Agents(ids) => match (ids.first(), ids.last()) {
                (Some(a), Some(b)) if a != b => format!("agents {a}..{b}"),
                (Some(a), _) => format!("agent {a}"),
                _ => "no agent".into(),
            },
        }
    }
}

impl Plan {
    /// The mission's transport (`comms.transport`, `--transport`).
    pub fn transport(&self) -> config::Transport {
        self.scenario.comms.transport
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_parses_worldsim_ranges_and_single_agents() {
        assert_eq!(Only::parse("worldsim", 6), Ok(Only::Worldsim));
        assert_eq!(Only::parse("0..2", 6), Ok(Only::Agents(vec![0, 1, 2])));
        assert_eq!(Only::parse("5", 6), Ok(Only::Agents(vec![5])));
        for bad in ["6", "3..6", "2..1", "a..b", "", "-1"] {
            assert!(Only::parse(bad, 6).is_err(), "{bad}");
        }
        assert_eq!(Only::parse("3..5", 6).unwrap().describe(), "agents 3..5");
        assert_eq!(Only::agents(Some(&Only::Worldsim), 6), Vec::<u32>::new());
        assert_eq!(Only::agents(None, 2), vec![0, 1]);
        assert!(!Only::runs_world(Some(&Only::Agents(vec![1]))));
    }
}
