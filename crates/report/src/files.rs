//! The output files of DESIGN §8: `summary.json`, `steps.csv`, and reading
//! `trajectory.csv` (written by worldsim).

use crate::ReportError;
use crate::events::AgentStep;
use crate::metrics::Stats;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

/// Mission outcome (DESIGN §8).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The formation centre reached the goal.
    ReachedGoal,
    /// A UAV collided.
    Collision,
    /// `max_steps` or `run.timeout_s` passed.
    Timeout,
    /// No progress towards the goal for many steps.
    Deadlock,
    /// Every agent process is gone.
    AllAgentsLost,
    /// The simulator process died.
    SimulatorLost,
    /// The user interrupted the mission.
    Interrupted,
}

/// `summary.json`'s `safety`: what the separation filters did (issue 12).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SafetySummary {
    /// The filter ran (`safety.enabled`).
    pub enabled: bool,
    /// Setpoint periods (over all agents) in which the filter changed the
    /// nominal velocity.
    pub interventions: u64,
    /// Simulated seconds of filter activity, summed over agents.
    pub active_s: f64,
    /// Largest change of a nominal velocity (m/s).
    pub max_change_mps: f64,
    /// Setpoint periods that ended in a safe stop.
    pub safe_stops: u64,
    /// Smallest centre distance between two UAVs the filters saw (m;
    /// from beacons, `null` without neighbours).
    pub min_pair_m: Option<f64>,
    /// Smallest distance to an obstacle point the filters saw (m).
    pub min_point_m: Option<f64>,
    /// Beacons that came late.
    pub stale_beacons: u64,
    /// Setpoint periods the agents skipped to catch up with a simulator
    /// on the wall clock (real time only).
    #[serde(default)]
    pub skipped_ticks: u64,
}

/// `summary.json` (DESIGN §8; extra fields are additions).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Mission id.
    pub mission: String,
    /// UAV count.
    pub uavs: usize,
    /// Outcome.
    pub outcome: Outcome,
    /// `outcome == reached_goal`.
    pub reached_goal: bool,
    /// Simulated mission time (s).
    pub mission_time_s: f64,
    /// Planning steps flown.
    pub steps: u64,
    /// Collision events.
    pub collisions: usize,
    /// Minimum UAV-body clearance to obstacles (m); `null` when there is
    /// no obstacle or the simulator reported none.
    pub min_obstacle_clearance_m: Option<f64>,
    /// Minimum UAV centre distance (m); `null` for one UAV or when the
    /// simulator reported none.
    pub min_separation_m: Option<f64>,
    /// Path length per UAV (m), from trajectory.csv.
    pub path_length_m: Vec<f64>,
    /// Split events.
    pub splits: u32,
    /// Merge events.
    pub merges: u32,
    /// Ids of lost agents.
    pub agents_lost: Vec<u32>,
    /// Decision digest mismatches.
    pub disagreements: u64,
    /// Agent-steps held because the decision digests differed or did not
    /// all arrive (`StepEvent::DecisionHold`).
    #[serde(default)]
    pub decision_holds: u64,
    /// Per-agent planning time per step (ms).
    pub planning_ms: Stats,
    /// Per-agent planning CPU time per step (ms; the agent thread's CPU
    /// clock over the same work as `planning_ms`).
    #[serde(default)]
    pub planning_cpu_ms: Stats,
    /// Per-agent wall time per step (ms).
    pub step_wall_ms: Stats,
    /// Consensus round wall time (µs), including waiting for neighbours
    /// that are still computing.
    pub consensus_round_us: Stats,
    /// Consensus round latency (µs): from the latest neighbour's send of a
    /// round to its completion, per round that completed with everyone.
    #[serde(default)]
    pub consensus_latency_us: Stats,
    /// Chapter 5 δ_t (m).
    pub delta_t_m: f64,
    /// Chapter 5 δ_s (m).
    pub delta_s_m: f64,
    /// Chapter 5 δ_r (rad).
    pub delta_r_rad: f64,
    /// Rejected swarm messages per reason, summed over agents.
    pub rejected_messages: BTreeMap<String, u64>,
    /// Every agent lost (process gone or dropped by the swarm), with the
    /// steps (issue 5).
    #[serde(default)]
    pub agents_lost_at: Vec<AgentLoss>,
    /// The separation filters' record.
    #[serde(default)]
    pub safety: SafetySummary,
    /// Faults the launcher injected (`--kill`, `--stop`).
    #[serde(default)]
    pub faults: Vec<FaultRecord>,
    /// Hostile samples the launcher's `--flood` published, per kind.
    #[serde(default)]
    pub injected_messages: BTreeMap<String, u64>,
    /// Hyperplanes the agents' unions dropped at their row cap, summed
    /// over every agent's steps (0 in a healthy run: the cap holds every
    /// member's rows; each such step planned in a region shrunk to stay
    /// inside the dropped rows).
    #[serde(default)]
    pub union_rows_dropped: u64,
    /// The link faults every agent's receipts suffered
    /// (`comms.link_faults`, `launcher run --link-faults`), in their text
    /// form; `null` without.
    #[serde(default)]
    pub link_faults: Option<String>,
    /// Swarm envelopes and beacons the link faults dropped, summed over
    /// the agents.
    #[serde(default)]
    pub link_dropped: u64,
    /// Rounds whose message an agent sent again because a live neighbour
    /// stayed silent past a round timeout, summed over the agents (only
    /// on a lossy link).
    #[serde(default)]
    pub resent_rounds: u64,
    /// `launcher run --only worldsim`: this launcher ran the simulator
    /// alone, so the agent-derived fields (steps.csv, disagreements,
    /// planning and round timing, rejected messages) are empty; the agents'
    /// launchers have their records. `null`: the whole mission.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub only: Option<String>,
}

impl Summary {
    /// Reads `summary.json` at `path`; every field a run writes must be
    /// there (the ones marked `default` were added later).
    pub fn read(path: &Path) -> Result<Self, ReportError> {
        let text = std::fs::read_to_string(path).map_err(|source| ReportError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|e| ReportError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }
}

impl std::fmt::Display for Outcome {
    /// The name summary.json uses (`reached_goal`, …).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = serde_json::to_value(self).map_err(|_| std::fmt::Error)?;
        f.write_str(v.as_str().unwrap_or("?"))
    }
}

/// One lost agent (summary.json `agents_lost_at`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentLoss {
    /// Agent id.
    pub id: u32,
    /// World step at which its process was seen gone (`None`: still
    /// running at the end, e.g. stopped and kept out).
    pub exited_step: Option<u64>,
    /// Step at which the survivors agreed to drop it (`None`: never).
    pub dropped_step: Option<u64>,
    /// The injected fault that hit it, if any (`--kill 2@step:5`).
    pub fault: Option<String>,
    /// World step after which that fault was applied.
    pub fault_step: Option<u64>,
    /// Wall time from the fault's signal to the first survivor reporting
    /// the agreed drop (ms).
    pub fault_to_drop_ms: Option<f64>,
}

/// One injected fault (summary.json `faults`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FaultRecord {
    /// The argument as given (`2@step:5`, `worldsim@t:3`, `1@step:4:for=2`).
    pub spec: String,
    /// `kill` or `stop`.
    pub action: String,
    /// World step after which it was applied.
    pub step: u64,
    /// Simulated time then (s).
    pub t: f64,
}

/// The header of `steps.csv` (DESIGN §8).
pub const STEPS_HEADER: &str = "step,t,group,members,split,heading_deg,waypoint_x,waypoint_y,waypoint_z,size,rotation,shape,hyperplanes,planning_ms";

/// One row per group per step: the record of the group's smallest-id
/// member that reported (records are expected sorted by step, group).
pub fn write_steps_csv(path: &Path, rows: &[&AgentStep]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "{STEPS_HEADER}")?;
    for r in rows {
        let members: Vec<String> = r.members.iter().map(u32::to_string).collect();
        let heading = r.heading_deg.map(|h| format!("{h:.3}")).unwrap_or_default();
        writeln!(
            f,
            "{},{:.4},{},{},{},{},{:.4},{:.4},{:.4},{:.4},{:.5},{},{},{:.3}",
            r.step,
            r.t,
            r.group,
            members.join(" "),
            u8::from(r.split),
            heading,
            r.waypoint[0],
            r.waypoint[1],
            r.waypoint[2],
            r.size,
            r.rotation,
            r.shape,
            r.hyperplanes,
            r.planning_ms
        )?;
    }
    f.flush()
}

/// The header of `trajectory.csv` (DESIGN §8).
pub const TRAJECTORY_HEADER: &str = "t,uav,x,y,z,vx,vy,vz";

/// One trajectory sample: time (s) and position (m).
pub type Sample = (f64, [f64; 3]);

/// Every UAV's samples from the `trajectory.csv` at `path`, indexed by UAV
/// id, in file (time) order (see [`parse_trajectory`]).
pub fn read_trajectory(path: &Path, uavs: usize) -> Result<Vec<Vec<Sample>>, ReportError> {
    let text = std::fs::read_to_string(path).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(parse_trajectory(&text, uavs))
}

/// Parses `trajectory.csv` text (`t,uav,x,y,z,…`) into samples per UAV id
/// (`uavs` ids; rows of other ids and malformed rows are skipped).
pub fn parse_trajectory(text: &str, uavs: usize) -> Vec<Vec<Sample>> {
    let mut out = vec![Vec::new(); uavs];
    for line in text.lines().skip(1) {
        let v: Vec<&str> = line.split(',').collect();
        if v.len() < 5 {
            continue;
        }
        let (Ok(t), Ok(id), Ok(x), Ok(y), Ok(z)) = (
            v[0].parse::<f64>(),
            v[1].parse::<usize>(),
            v[2].parse::<f64>(),
            v[3].parse::<f64>(),
            v[4].parse::<f64>(),
        ) else {
            continue;
        };
        if let Some(p) = out.get_mut(id) {
            p.push((t, [x, y, z]));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectory_rows_per_uav_malformed_and_foreign_ones_skipped() {
        let t = parse_trajectory(
            "t,uav,x,y,z,vx,vy,vz\n0,0,1,2,3,0,0,0\n0,1,4,5,6,0,0,0\n0.02,0,1.5,2,3,0,0,0\nbad\n0.02,7,0,0,0,0,0,0\n0.04,1,x,0,0\n",
            2,
        );
        assert_eq!(t[0], vec![(0.0, [1.0, 2.0, 3.0]), (0.02, [1.5, 2.0, 3.0])]);
        assert_eq!(t[1], vec![(0.0, [4.0, 5.0, 6.0])]);
        let missing = Path::new("/nonexistent/trajectory.csv");
        assert!(matches!(
            read_trajectory(missing, 2),
            Err(ReportError::Io { path, .. }) if path == missing
        ));
    }
}
