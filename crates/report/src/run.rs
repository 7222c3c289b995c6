//! A finished run as the report reads it back ([`RunData::load`]): the
//! files a run leaves in its output directory, so a finished run can be
//! plotted and reported again at any time.

use crate::ReportError;
use crate::events::{AgentStep, StepEvent};
use crate::files::{self, Sample, Summary};
use config::{Scenario, WorldSpec};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Everything a run directory holds that the plots and the report use.
#[derive(Clone, Debug)]
pub struct RunData {
    /// The run directory.
    pub dir: PathBuf,
    /// `summary.json`.
    pub summary: Summary,
    /// `scenario.toml`, the resolved scenario.
    pub scenario: Scenario,
    /// `world.json`, the world flown.
    pub world: WorldSpec,
    /// `trajectory.csv` per UAV id, in time order.
    pub trajectory: Vec<Vec<Sample>>,
    /// `agent_steps.jsonl`, sorted by (step, agent id).
    pub steps: Vec<AgentStep>,
}

fn read(path: &Path) -> Result<String, ReportError> {
    std::fs::read_to_string(path).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn parse_err(path: &Path, message: impl ToString) -> ReportError {
    ReportError::Parse {
        path: path.to_path_buf(),
        message: message.to_string(),
    }
}

impl RunData {
    /// Reads `summary.json`, `scenario.toml`, `world.json`,
    /// `trajectory.csv` and `agent_steps.jsonl` of run directory `dir`.
    /// A missing `trajectory.csv` or `agent_steps.jsonl` reads as empty (a
    /// mission that failed before its first step); the others are required.
    pub fn load(dir: &Path) -> Result<Self, ReportError> {
        let summary = Summary::read(&dir.join("summary.json"))?;
        let p = dir.join("scenario.toml");
        let scenario =
            config::parse(&read(&p)?, &p.display().to_string()).map_err(|e| parse_err(&p, e))?;
        let p = dir.join("world.json");
        let world = WorldSpec::from_json(&read(&p)?).map_err(|e| parse_err(&p, e))?;
        let uavs = scenario.mission.uavs;
        let p = dir.join("trajectory.csv");
        let trajectory = if p.is_file() {
            files::read_trajectory(&p, uavs)?
        } else {
            vec![Vec::new(); uavs]
        };
        let p = dir.join("agent_steps.jsonl");
        let mut steps = Vec::new();
        if p.is_file() {
            for (i, line) in read(&p)?.lines().enumerate() {
                if line.trim().is_empty() {
                    continue;
                }
                let s: AgentStep = serde_json::from_str(line)
                    .map_err(|e| parse_err(&p, format!("line {}: {e}", i + 1)))?;
                steps.push(s);
            }
        }
        steps.sort_by_key(|s| (s.step, s.id));
        Ok(Self {
            dir: dir.to_path_buf(),
            summary,
            scenario,
            world,
            trajectory,
            steps,
        })
    }

    /// One record per (step, group): the smallest-id member that reported
    /// (what `steps.csv` holds), in (step, group) order.
    pub fn group_rows(&self) -> Vec<&AgentStep> {
        let mut seen = BTreeSet::new();
        let mut rows: Vec<&AgentStep> = self
            .steps
            .iter()
            .filter(|s| seen.insert((s.step, s.group)))
            .collect();
        rows.sort_by_key(|s| (s.step, s.group));
        rows
    }

    /// Steps at which some agent reported event `ev` ([`StepEvent::Split`],
    /// [`StepEvent::Merge`]).
    pub fn event_steps(&self, ev: &StepEvent) -> Vec<u64> {
        let set: BTreeSet<u64> = self
            .steps
            .iter()
            .filter(|s| s.events.contains(ev))
            .map(|s| s.step)
            .collect();
        set.into_iter().collect()
    }

    /// Flight altitude of the plots' horizontal cuts: the start centre's z.
    pub fn flight_altitude(&self) -> f64 {
        self.scenario.mission.start[2]
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::fmt::Write as _;

    /// A synthetic 2-UAV run directory: 10 steps, split at step 4 (each
    /// UAV its own group), merge at step 7; region = the 2 m box around
    /// each group's waypoint, z ∈ [0, 4]; targets 0.5 m left/right of it.
    pub(crate) fn synthetic_run(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("report-unit-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let toml = "[mission]\nname = \"unit\"\nuavs = 2\nstart = [5.0, 2.0, 1.5]\ngoal = [5.0, 18.0, 1.5]\n\
                    [world]\nmin = [0.0, 0.0, 0.0]\nmax = [10.0, 20.0, 4.0]\n\
                    [[world.obstacles]]\ntype = \"cylinder\"\ncenter = [5.0, 10.0]\nradius = 1.0\nheight = 4.0\n\
                    [[world.obstacles]]\ntype = \"sphere\"\ncenter = [2.0, 15.0, 3.5]\nradius = 0.5\n";
        std::fs::write(dir.join("scenario.toml"), toml).unwrap();
        let sc = config::parse(toml, "unit").unwrap();
        std::fs::write(dir.join("world.json"), sc.world().unwrap().to_json()).unwrap();
        std::fs::write(
            dir.join("summary.json"),
            r#"{"mission": "unit", "uavs": 2, "outcome": "reached_goal", "reached_goal": true,
               "mission_time_s": 9.0, "steps": 10, "collisions": 0,
               "min_obstacle_clearance_m": 0.25, "min_separation_m": null,
               "path_length_m": [16.25, 16.5], "splits": 1, "merges": 1, "agents_lost": [],
               "disagreements": 0, "planning_ms": {"mean": 1.5, "p99": 2.25, "max": 3.0},
               "step_wall_ms": {"mean": 4.0, "p99": 5.0, "max": 6.0},
               "consensus_round_us": {"mean": 100.0, "p99": 200.0, "max": 300.0},
               "delta_t_m": 0.125, "delta_s_m": 0.0626, "delta_r_rad": 0.03125,
               "rejected_messages": {}}"#,
        )
        .unwrap();
        let mut traj = String::from("t,uav,x,y,z,vx,vy,vz\n");
        for k in 0..=90 {
            let t = k as f64 * 0.1;
            for id in 0..2 {
                let x = 4.5 + id as f64;
                let _ = writeln!(
                    traj,
                    "{t:.2},{id},{x},{:.3},1.5,0,1,0",
                    2.0 + 16.0 * t / 9.0
                );
            }
        }
        std::fs::write(dir.join("trajectory.csv"), traj).unwrap();
        let mut jsonl = String::new();
        for step in 0..10u64 {
            let split = (4..7).contains(&step);
            for id in 0..2u32 {
                let (group, members) = if split {
                    (id, vec![id])
                } else {
                    (0, vec![0, 1])
                };
                let mut events = Vec::new();
                if step == 4 {
                    events.push(StepEvent::Split);
                }
                if step == 7 {
                    events.push(StepEvent::Merge);
                }
                let wy = 2.0 + 1.6 * step as f64;
                let wx = if split { 4.5 + id as f64 } else { 5.0 };
                let region = vec![
                    [1.0, 0.0, 0.0, wx + 1.0],
                    [-1.0, 0.0, 0.0, -(wx - 1.0)],
                    [0.0, 1.0, 0.0, wy + 1.0],
                    [0.0, -1.0, 0.0, -(wy - 1.0)],
                    [0.0, 0.0, 1.0, 4.0],
                    [0.0, 0.0, -1.0, 0.0],
                ];
                let tx = if split { wx } else { wx - 0.5 + id as f64 };
                let rec = AgentStep {
                    id,
                    step,
                    t: 0.9 * step as f64,
                    group,
                    members,
                    split,
                    heading_deg: Some(90.0),
                    waypoint: [wx, wy, 1.5],
                    size: if split { 1.0 } else { 1.4 - 0.05 * step as f64 },
                    rotation: 0.01 * step as f64,
                    shape: "polygon".into(),
                    hyperplanes: 6,
                    planning_ms: 1.0 + f64::from(id),
                    planning_cpu_ms: 0.9 + f64::from(id),
                    stage_ms: [0.1, 0.4, 0.5],
                    step_wall_ms: 4.0,
                    stalled_ms: 0.5,
                    round_us: vec![100, 200],
                    round_latency_us: vec![20, 30],
                    disagreements: 0,
                    events,
                    target: [tx, wy, 1.5],
                    region,
                    resent_rounds: 0,
                    link_dropped: 0,
                };
                jsonl.push_str(&serde_json::to_string(&rec).unwrap());
                jsonl.push('\n');
            }
        }
        std::fs::write(dir.join("agent_steps.jsonl"), jsonl).unwrap();
        dir
    }
}
