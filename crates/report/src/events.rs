//! One JSON object per line on a child's stdout; the launcher reads them.
//! Logs go to stderr ([`crate::logs`]), so stdout carries only these.

use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

/// What `worldsim` reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum WorldEvent {
    /// Services are open; the first sense messages are out.
    Ready {
        /// Number of UAVs in the world.
        uavs: usize,
    },
    /// One planning period was simulated (lockstep) or one tick elapsed (realtime).
    Step {
        /// Planning step whose commands were applied.
        step: u64,
        /// Simulated time at the end of the period (s).
        t: f64,
        /// Every UAV's position at `t` (m).
        positions: Vec<[f64; 3]>,
        /// UAVs whose commands for `step` did not arrive in time.
        late: Vec<u32>,
        /// Collision events so far.
        collisions: usize,
    },
    /// A collision episode started.
    Collision {
        /// Simulated time (s).
        t: f64,
        /// UAV ids involved (one for obstacle/ground, two for UAV–UAV).
        uavs: Vec<u32>,
        /// `obstacle`, `ground` or `uav`.
        kind: String,
        /// Penetration depth (m).
        penetration: f64,
    },
    /// Final statistics, printed once on exit.
    Done {
        /// Simulated time (s).
        t: f64,
        /// Collision events over the flight.
        collisions: usize,
        /// Minimum clearance between any UAV body and any obstacle (m);
        /// `None` when there is no obstacle.
        min_obstacle_clearance_m: Option<f64>,
        /// Minimum centre distance between two UAVs (m); `None` for one UAV.
        min_separation_m: Option<f64>,
    },
}

/// What an `agent` reports once per planning step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentStep {
    /// Agent id.
    pub id: u32,
    /// Planning step.
    pub step: u64,
    /// Simulated time of the sense message the step used (s).
    pub t: f64,
    /// Group id (smallest member id).
    pub group: u32,
    /// Members of the group, increasing.
    pub members: Vec<u32>,
    /// Whether the swarm is split into groups.
    pub split: bool,
    /// Agreed heading (deg), `None` when holding.
    pub heading_deg: Option<f64>,
    /// Waypoint of the group (m).
    pub waypoint: [f64; 3],
    /// Formation size (m).
    pub size: f64,
    /// Formation rotation (rad).
    pub rotation: f64,
    /// `polygon` or `lattice`.
    pub shape: String,
    /// Rows of the merged region.
    pub hyperplanes: usize,
    /// Own planning time for the step, consensus waits excluded (ms).
    pub planning_ms: f64,
    /// The same work's CPU time on the agent's thread (ms): without the
    /// preemption by the other processes sharing the cores, i.e. what the
    /// step costs on a UAV's own computer.
    #[serde(default)]
    pub planning_cpu_ms: f64,
    /// Own time per stage (ms): direction costs, IRIS region, SQP + LBAP.
    #[serde(default)]
    pub stage_ms: [f64; 3],
    /// Wall time of the whole step, sense to command (ms).
    pub step_wall_ms: f64,
    /// Of `step_wall_ms`, the time the agent's thread waited to run
    /// (ms): behind other processes in a run queue or throttled by a CPU
    /// quota (Linux `run_delay`; 0 where it cannot be read). Its
    /// timeouts discount it (`agent::awake`).
    #[serde(default)]
    pub stalled_ms: f64,
    /// Wall time of each consensus round of the step (µs).
    pub round_us: Vec<u64>,
    /// Per round that completed with every neighbour: µs from the latest
    /// neighbour's send to completion (`consensus::ExchangeReport::latency_us`).
    #[serde(default)]
    pub round_latency_us: Vec<u64>,
    /// Digest mismatches seen in this step's decision exchange.
    pub disagreements: u32,
    /// What happened in the step besides the plan itself.
    pub events: Vec<StepEvent>,
    /// Own target (m).
    pub target: [f64; 3],
    /// The merged obstacle-free region of the step (rows a·x ≤ b as
    /// `[a_x, a_y, a_z, b]`, redundant rows removed), for the region
    /// snapshots of the report.
    #[serde(default)]
    pub region: Vec<[f64; 4]>,
    /// Rounds whose message was sent again this step because a live
    /// neighbour stayed silent past a round timeout (on a lossy link;
    /// `ExchangeReport::resent`).
    #[serde(default)]
    pub resent_rounds: u64,
    /// Swarm envelopes and beacons the link faults (`comms.link_faults`)
    /// dropped on this agent's receipt during this step.
    #[serde(default)]
    pub link_dropped: u64,
}

/// What an agent's separation filter did over one planning period
/// (`formation::safety`, issue 12).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SafetyStep {
    /// Agent id.
    pub id: u32,
    /// Planning step.
    pub step: u64,
    /// Setpoint periods flown.
    pub ticks: u32,
    /// Setpoint periods in which the filter changed the nominal velocity.
    pub interventions: u32,
    /// Setpoint periods that ended in a safe stop (no feasible velocity).
    pub safe_stops: u32,
    /// Simulated seconds with the filter active (interventions × period).
    pub active_s: f64,
    /// Largest change of the nominal velocity (m/s).
    pub max_change_mps: f64,
    /// Smallest centre distance to a neighbour the filter saw (m);
    /// `None` without neighbours.
    pub min_pair_m: Option<f64>,
    /// Smallest distance to an obstacle point the filter saw (m).
    pub min_point_m: Option<f64>,
    /// Beacons of the period that came late (older than one period).
    pub stale_beacons: u32,
    /// Setpoint periods skipped to catch up with a simulator on the wall
    /// clock (`run.mode = "realtime"`; always 0 in lockstep).
    #[serde(default)]
    pub skipped_ticks: u32,
}

/// Something that happened in an agent's planning step (`AgentStep::events`),
/// as JSON `{"kind": "lost", "agents": [2], "unix_ms": …}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StepEvent {
    /// The group splits in two from the next step on (Alg. 3.3).
    Split,
    /// The groups merge into one from the next step on (Alg. 3.3).
    Merge,
    /// The merge of the last step is undone: some member of the merged
    /// group was absent from this step (the other group did not merge,
    /// its decision digests having differed, or a member fell silent).
    /// The two groups of before come back from the next step on; they may
    /// merge again after.
    MergeUndone,
    /// The shape family differs from the previous step's (§3.6.4).
    Switch,
    /// The targets were assigned anew (LBAP, §3.7).
    Reassign,
    /// No formation fits the region: the group holds (§3.6).
    Hold,
    /// The straight flight to the own target would cut past an obstacle:
    /// this UAV holds.
    PathHold,
    /// The group's decision digests differed, or some member's digest did
    /// not arrive: this UAV holds where the step began (the separation
    /// filter stays on) instead of flying a decision the others may not
    /// share, and the next step assigns afresh (issue 16: a disagreement
    /// must never turn into divergent commands).
    DecisionHold {
        /// Members whose digest differed from the resolved one.
        disagreeing: BTreeSet<u32>,
        /// Members whose digest did not arrive.
        missing: BTreeSet<u32>,
    },
    /// The own IRIS region failed (`error`); the UAV contributed a fallback.
    RegionFailed {
        /// The region error.
        error: String,
    },
    /// Agents expected this step and not heard (suspects of a loss).
    Missing {
        /// Their ids.
        agents: BTreeSet<u32>,
    },
    /// The agents the group agreed to drop (membership change).
    Lost {
        /// Their ids.
        agents: BTreeSet<u32>,
        /// When the drop was agreed, wall clock (ms since the UNIX epoch).
        unix_ms: f64,
    },
    /// Dropped agents whose processes are still alive (a partition): kept
    /// apart from then on.
    Apart {
        /// Their ids.
        agents: BTreeSet<u32>,
    },
    /// The hyperplane union reached its row cap and dropped `rows` rows
    /// (the least constraining at the group's seed); the region was
    /// shrunk to stay inside them (`consensus::RowCap`).
    UnionRowsDropped {
        /// Distinct rows dropped.
        rows: usize,
    },
    /// The progress monitor found no progress since step `since`: the
    /// group follows a guide path (dead-end escape, `formation::guide`).
    EscapeBegan {
        /// The step of the last progress.
        since: u64,
    },
    /// In escape, or guided before a stall (`planner.guide_ahead_m`): the
    /// heading cost aims at `aim` on a guide path of length `path_m`
    /// (`None`: no path was found, it aims at the goal).
    Guide {
        /// The aim point (m).
        aim: [f64; 3],
        /// Length of the guide path from the group centre (m).
        path_m: Option<f64>,
    },
    /// The escape ended: progress past where it began, and the way to the
    /// goal clear.
    EscapeEnded,
}

/// Why an agent left (`AgentEvent::Exit`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExitKind {
    /// SIGTERM / SIGINT (the mission ended or was interrupted).
    Stopped,
    /// The swarm dropped it (it was silent) and it noticed: what it did
    /// after that is its own view, not the swarm's.
    KeptOut,
    /// It failed (the reason says how).
    Error,
    /// Its simulator ended or died (no sense message, no live worldsim).
    SimulatorGone,
}

/// One line of an agent's stdout.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum AgentEvent {
    /// Connected to the swarm (start barrier passed).
    Ready {
        /// Agent id.
        id: u32,
    },
    /// A planning step.
    Step(Box<AgentStep>),
    /// The setpoint periods of a planning step.
    Safety(SafetyStep),
    /// The agent stops (reason in text).
    Exit {
        /// Agent id.
        id: u32,
        /// Why, typed.
        kind: ExitKind,
        /// Why, in a sentence for people.
        reason: String,
        /// Rejected swarm messages per reason.
        rejected: std::collections::BTreeMap<String, u64>,
    },
}

#[cfg(test)]
mod tests {
    #[test]
    fn exit_kind_is_typed_json() {
        let e = AgentEvent::Exit {
            id: 3,
            kind: ExitKind::KeptOut,
            reason: "kept out: the swarm dropped agent 3".into(),
            rejected: Default::default(),
        };
        let j = serde_json::to_string(&e).unwrap();
        assert!(j.contains("\"kind\":\"kept_out\""), "{j}");
        assert_eq!(serde_json::from_str::<AgentEvent>(&j).unwrap(), e);
        // An exit line without a kind is refused, not read as a default.
        let old = r#"{"event":"exit","id":3,"reason":"stopped","rejected":{}}"#;
        assert!(serde_json::from_str::<AgentEvent>(old).is_err());
    }

    use super::*;

    #[test]
    fn step_events_are_tagged_json() {
        let lost = StepEvent::Lost {
            agents: BTreeSet::from([3, 1]),
            unix_ms: 12.5,
        };
        let json = r#"{"kind":"lost","agents":[1,3],"unix_ms":12.5}"#;
        assert_eq!(serde_json::to_string(&lost).unwrap(), json);
        assert_eq!(serde_json::from_str::<StepEvent>(json).unwrap(), lost);
        assert_eq!(
            serde_json::to_string(&StepEvent::PathHold).unwrap(),
            r#"{"kind":"path_hold"}"#
        );
        let failed = StepEvent::RegionFailed {
            error: "no seed".into(),
        };
        let text = serde_json::to_string(&failed).unwrap();
        assert_eq!(text, r#"{"kind":"region_failed","error":"no seed"}"#);
        // The strings of old (`lost {1, 3}`) and unknown kinds are refused,
        // not read as something else.
        assert!(serde_json::from_str::<StepEvent>(r#""lost {1, 3}""#).is_err());
        assert!(serde_json::from_str::<StepEvent>(r#"{"kind":"lost"}"#).is_err());
        assert!(serde_json::from_str::<StepEvent>(r#"{"kind":"flip"}"#).is_err());
    }
}
