//! What the launcher records during a mission and the files it writes at
//! the end (DESIGN §8).

use crate::plan::Plan;
use anyhow::{Context, Result};
use report::events::{AgentEvent, AgentStep, ExitKind, SafetyStep, StepEvent, WorldEvent};
use report::files::{self, AgentLoss, FaultRecord, Outcome, SafetySummary, Summary};
use report::metrics::{self, Stats};
use std::collections::{BTreeMap, BTreeSet};

/// Everything the children reported.
pub struct Flight {
    uavs: usize,
    world_steps: Vec<(u64, f64, Vec<[f64; 3]>)>,
    agent_steps: BTreeMap<(u64, u32), AgentStep>,
    /// The separation filters' records per (step, agent).
    safety: BTreeMap<(u64, u32), SafetyStep>,
    collisions: usize,
    done: Option<(f64, usize, Option<f64>, Option<f64>)>,
    lost: BTreeMap<u32, u64>,
    rejected: BTreeMap<String, u64>,
    /// Agents the survivors agreed to drop: first step reported, and when
    /// the launcher read it.
    /// the earliest agreement time a survivor reported (UNIX ms).
    /// Agreed drops as each agent reported them: (reporter, step, unix ms,
    /// dropped ids).
    drop_reports: Vec<(u32, u64, f64, Vec<u32>)>,
    /// Agents that exited "kept out" (dropped by the others, then resumed):
    /// what they reported after they were dropped is their own view, not
    /// the swarm's.
    kept_out: BTreeSet<u32>,
    /// Injected faults: record, agent hit (if an agent), UNIX ms.
    faults: Vec<(FaultRecord, Option<u32>, f64)>,
    /// Hostile samples sent by `--flood`, per kind.
    pub injected: BTreeMap<String, u64>,
    /// The outcome is decided: drops reported while the processes are
    /// being stopped are the shutdown, not a fault.
    ended: bool,
    /// How each agent that reported its exit left.
    pub exits: BTreeMap<u32, ExitKind>,
}

impl Flight {
    pub fn new(uavs: usize) -> Self {
        Self {
            uavs,
            world_steps: Vec::new(),
            agent_steps: BTreeMap::new(),
            safety: BTreeMap::new(),
            collisions: 0,
            done: None,
            lost: BTreeMap::new(),
            rejected: BTreeMap::new(),
            drop_reports: Vec::new(),
            kept_out: BTreeSet::new(),
            faults: Vec::new(),
            injected: BTreeMap::new(),
            ended: false,
            exits: BTreeMap::new(),
        }
    }

    pub fn world(&mut self, e: WorldEvent) {
        match e {
            WorldEvent::Ready { .. } => {}
            WorldEvent::Step {
                step,
                t,
                positions,
                collisions,
                ..
            } => {
                self.collisions = self.collisions.max(collisions);
                // Steps simulated while the children stop are not part of
                // the flight (how many there are is a race).
                if !self.ended {
                    self.world_steps.push((step, t, positions));
                }
            }
            WorldEvent::Collision {
                t,
                uavs,
                kind,
                penetration,
            } => {
                eprintln!(
                    "\ncollision at t = {t:.3} s: {kind} {uavs:?}, penetration {penetration:.3} m"
                );
                self.collisions += 1;
            }
            WorldEvent::Done {
                t,
                collisions,
                min_obstacle_clearance_m,
                min_separation_m,
            } => {
                self.collisions = self.collisions.max(collisions);
                self.done = Some((t, collisions, min_obstacle_clearance_m, min_separation_m));
            }
        }
    }

    pub fn agent(&mut self, e: AgentEvent) {
        match e {
            AgentEvent::Ready { .. } => {}
            // A step after the last world step of the flight is not part
            // of it (the agents are being stopped: one that exits first is
            // `Dead` to the others, who may still report it lost). The
            // last step's own records may come after the world's line.
            AgentEvent::Step(s) if self.ended && Some(s.step) > self.last_step() => {}
            AgentEvent::Step(s) => {
                for e in s.events.iter().filter(|_| !self.ended) {
                    if let StepEvent::Lost { agents, unix_ms } = e {
                        let ids = agents.iter().copied().collect();
                        self.drop_reports.push((s.id, s.step, *unix_ms, ids));
                    }
                }
                self.agent_steps.insert((s.step, s.id), *s);
            }
            AgentEvent::Safety(r) if self.ended && Some(r.step) > self.last_step() => {}
            AgentEvent::Safety(r) => {
                self.safety.insert((r.step, r.id), r);
            }
            AgentEvent::Exit {
                id,
                kind,
                reason,
                rejected,
            } => {
                self.exits.insert(id, kind);
                if kind == ExitKind::KeptOut {
                    self.kept_out.insert(id);
                }
                if kind != ExitKind::Stopped {
                    eprintln!("\nagent {id}: {reason}");
                }
                for (k, v) in rejected {
                    *self.rejected.entry(k).or_default() += v;
                }
            }
        }
    }

    /// The shortest guide path (m) an agent reported at the latest step
    /// any agent reported, when a group is escaping a dead end
    /// (`StepEvent::Guide`).
    pub fn guide_remaining(&self) -> Option<f64> {
        let (&(last, _), _) = self.agent_steps.last_key_value()?;
        self.agent_steps
            .range((last, 0)..=(last, u32::MAX))
            .flat_map(|(_, s)| s.events.iter())
            .filter_map(|e| match e {
                StepEvent::Guide { path_m, .. } => *path_m,
                _ => None,
            })
            .min_by(f64::total_cmp)
    }

    pub fn lost(&mut self, id: u32) {
        let step = self.world_steps.last().map(|s| s.0).unwrap_or(0);
        self.lost.entry(id).or_insert(step);
    }

    /// Agent step records received.
    pub fn agent_step_count(&self) -> usize {
        self.agent_steps.len()
    }

    pub fn lost_count(&self) -> usize {
        self.lost.len()
    }

    /// Agents whose process is gone or that the swarm dropped.
    pub fn gone_count(&self) -> usize {
        self.lost
            .keys()
            .copied()
            .chain(self.dropped().into_keys())
            .collect::<BTreeSet<_>>()
            .len()
    }

    /// The outcome is decided (see `ended`).
    pub fn end(&mut self) {
        self.ended = true;
        if let Some(last) = self.last_step() {
            self.agent_steps.retain(|&(step, _), _| step <= last);
            self.safety.retain(|&(step, _), _| step <= last);
            self.drop_reports.retain(|&(_, step, _, _)| step <= last);
        }
    }

    fn last_step(&self) -> Option<u64> {
        self.world_steps.last().map(|w| w.0)
    }

    /// Records an injected fault (`agent`: the agent it hit).
    pub fn fault(&mut self, record: FaultRecord, agent: Option<u32>) {
        self.faults.push((record, agent, unix_ms()));
    }

    /// Agents the swarm dropped: id → (first step, earliest report time),
    /// from the reports of agents that were not kept out. A report that an
    /// agent was dropped at step k is void when that agent went on with a
    /// later step (a dropped agent resumed after SIGCONT may report, for the
    /// step it was stopped in, that everyone else was lost: its own view).
    fn dropped(&self) -> BTreeMap<u32, (u64, f64)> {
        let mut last: BTreeMap<u32, u64> = BTreeMap::new();
        for &(step, id) in self.agent_steps.keys() {
            let l = last.entry(id).or_insert(step);
            *l = (*l).max(step);
        }
        let mut dropped: BTreeMap<u32, (u64, f64)> = BTreeMap::new();
        for (reporter, step, at, ids) in &self.drop_reports {
            if self.kept_out.contains(reporter) {
                continue;
            }
            for &id in ids
                .iter()
                .filter(|id| last.get(id).is_none_or(|l| l <= step))
            {
                let d = dropped.entry(id).or_insert((*step, *at));
                if *step < d.0 {
                    *d = (*step, *at);
                } else if *step == d.0 {
                    d.1 = d.1.min(*at);
                }
            }
        }
        dropped
    }

    /// `agents_lost_at` of the summary.
    fn losses(&self) -> Vec<AgentLoss> {
        let all_dropped = self.dropped();
        let ids: BTreeSet<u32> = self
            .lost
            .keys()
            .chain(all_dropped.keys())
            .copied()
            .collect();
        ids.into_iter()
            .map(|id| {
                let fault = self.faults.iter().find(|f| f.1 == Some(id));
                let dropped = all_dropped.get(&id);
                AgentLoss {
                    id,
                    exited_step: self.lost.get(&id).copied(),
                    dropped_step: dropped.map(|d| d.0),
                    fault: fault.map(|f| f.0.spec.clone()),
                    fault_step: fault.map(|f| f.0.step),
                    fault_to_drop_ms: fault.zip(dropped).map(|(f, d)| d.1 - f.2),
                }
            })
            .collect()
    }

    pub fn collisions(&self) -> usize {
        self.collisions
    }

    pub fn last_world_step(&self) -> Option<(u64, f64, &[[f64; 3]])> {
        self.world_steps
            .last()
            .map(|(s, t, p)| (*s, *t, p.as_slice()))
    }

    /// Mean position of the UAVs whose agents are alive.
    pub fn live_centre(&self, positions: &[[f64; 3]]) -> [f64; 3] {
        let dropped = self.dropped();
        let live: Vec<&[f64; 3]> = positions
            .iter()
            .enumerate()
            .filter(|(i, _)| {
                let i = *i as u32;
                !self.lost.contains_key(&i) && !dropped.contains_key(&i)
            })
            .map(|(_, p)| p)
            .collect();
        let n = live.len().max(1) as f64;
        let mut c = [0.0; 3];
        for p in live {
            for k in 0..3 {
                c[k] += p[k] / n;
            }
        }
        c
    }

    /// `summary.json`'s `safety`, over every agent's setpoint periods.
    fn safety_summary(&self, enabled: bool) -> SafetySummary {
        let mut out = SafetySummary {
            enabled,
            ..SafetySummary::default()
        };
        let min = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        for r in self.safety.values() {
            out.interventions += u64::from(r.interventions);
            out.safe_stops += u64::from(r.safe_stops);
            out.active_s += r.active_s;
            out.max_change_mps = out.max_change_mps.max(r.max_change_mps);
            out.min_pair_m = min(out.min_pair_m, r.min_pair_m);
            out.min_point_m = min(out.min_point_m, r.min_point_m);
            out.stale_beacons += u64::from(r.stale_beacons);
            out.skipped_ticks += u64::from(r.skipped_ticks);
        }
        out
    }

    /// Number of groups in the latest agent step.
    pub fn groups_now(&self) -> usize {
        let Some(((last, _), _)) = self.agent_steps.last_key_value() else {
            return 1;
        };
        self.agent_steps
            .range((*last, 0)..)
            .map(|(_, s)| s.group)
            .collect::<BTreeSet<_>>()
            .len()
    }

    /// Rows the agents' hyperplane unions dropped at the cap, summed over
    /// every agent step of the flight.
    fn union_rows_dropped(&self) -> u64 {
        self.agent_steps
            .values()
            .flat_map(|s| &s.events)
            .map(|e| match e {
                StepEvent::UnionRowsDropped { rows } => *rows as u64,
                _ => 0,
            })
            .sum()
    }

    /// Link-fault drops and resent rounds, summed over every agent step of
    /// the flight.
    fn link_record(&self) -> (u64, u64) {
        self.agent_steps.values().fold((0, 0), |(d, r), s| {
            (d + s.link_dropped, r + s.resent_rounds)
        })
    }

    /// One record per (step, group): the smallest-id member that reported.
    fn group_rows(&self) -> Vec<&AgentStep> {
        let mut seen = BTreeSet::new();
        self.agent_steps
            .values()
            .filter(|s| seen.insert((s.step, s.group)))
            .collect()
    }
}

/// Wall clock, ms since the UNIX epoch (agents report in the same unit).
fn unix_ms() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64() * 1e3)
        .unwrap_or(0.0)
}

/// Writes steps.csv, summary.json, flight.mcap (unless `--no-mcap`), the
/// plots and report.html; returns the summary.
pub fn write_all(plan: &Plan, outcome: Outcome, flight: &Flight) -> Result<Summary> {
    let s = &plan.scenario;
    let rows = flight.group_rows();
    files::write_steps_csv(&plan.out.join("steps.csv"), &rows).context("writing steps.csv")?;
    write_agent_records(plan, flight)?;
    write_summary(plan, outcome, flight, &rows, s)
}

/// agent_steps.jsonl and safety.jsonl: what the agents reported (all a
/// launcher of agents alone, `--only A..B`, writes).
pub fn write_agent_records(plan: &Plan, flight: &Flight) -> Result<()> {
    let mut jsonl = String::new();
    for r in flight.agent_steps.values() {
        jsonl.push_str(&serde_json::to_string(r)?);
        jsonl.push('\n');
    }
    std::fs::write(plan.out.join("agent_steps.jsonl"), jsonl)
        .context("writing agent_steps.jsonl")?;
    let mut jsonl = String::new();
    for r in flight.safety.values() {
        jsonl.push_str(&serde_json::to_string(r)?);
        jsonl.push('\n');
    }
    std::fs::write(plan.out.join("safety.jsonl"), jsonl).context("writing safety.jsonl")?;
    Ok(())
}

fn write_summary(
    plan: &Plan,
    outcome: Outcome,
    flight: &Flight,
    rows: &[&AgentStep],
    s: &config::Scenario,
) -> Result<Summary> {
    let traj =
        files::read_trajectory(&plan.out.join("trajectory.csv"), flight.uavs).unwrap_or_default();
    let path_length_m: Vec<f64> = (0..flight.uavs)
        .map(|i| {
            let points: Vec<[f64; 3]> = traj.get(i).into_iter().flatten().map(|s| s.1).collect();
            metrics::path_length(&points)
        })
        .collect();
    let count = |ev: StepEvent| -> u32 {
        let mut seen = BTreeSet::new();
        flight
            .agent_steps
            .values()
            .filter(|r| r.events.contains(&ev) && seen.insert(r.step))
            .count() as u32
    };
    let all: Vec<&AgentStep> = flight.agent_steps.values().collect();
    let planning: Vec<f64> = all.iter().map(|r| r.planning_ms).collect();
    let planning_cpu: Vec<f64> = all.iter().map(|r| r.planning_cpu_ms).collect();
    let wall: Vec<f64> = all.iter().map(|r| r.step_wall_ms).collect();
    let rounds: Vec<f64> = all
        .iter()
        .flat_map(|r| r.round_us.iter().map(|&u| u as f64))
        .collect();
    let latency: Vec<f64> = all
        .iter()
        .flat_map(|r| r.round_latency_us.iter().map(|&u| u as f64))
        .collect();
    let centres: Vec<([f64; 3], f64, f64)> = rows
        .iter()
        .map(|r| (r.waypoint, r.size, r.rotation))
        .collect();
    let (dt, ds, dr) = metrics::deltas(
        &centres,
        s.mission.start,
        s.mission.goal,
        s.formation.s_pref,
    );
    let (t_end, collisions, clearance, separation) = flight.done.unwrap_or((
        flight.last_world_step().map(|w| w.1).unwrap_or(0.0),
        flight.collisions,
        None,
        None,
    ));
    let dropped = flight.dropped();
    let summary = Summary {
        mission: plan.mission_id.clone(),
        uavs: flight.uavs,
        outcome,
        reached_goal: outcome == Outcome::ReachedGoal,
        mission_time_s: flight.last_world_step().map(|w| w.1).unwrap_or(t_end),
        steps: flight.world_steps.len() as u64,
        collisions: collisions.max(flight.collisions),
        min_obstacle_clearance_m: clearance,
        min_separation_m: separation,
        path_length_m,
        splits: count(StepEvent::Split),
        merges: count(StepEvent::Merge),
        agents_lost: flight.losses().iter().map(|l| l.id).collect(),
        // A dropped agent that resumes decides alone: not the swarm's.
        disagreements: all
            .iter()
            .filter(|r| dropped.get(&r.id).is_none_or(|d| r.step < d.0))
            .map(|r| u64::from(r.disagreements))
            .sum(),
        decision_holds: all
            .iter()
            .filter(|r| dropped.get(&r.id).is_none_or(|d| r.step < d.0))
            .filter(|r| {
                r.events
                    .iter()
                    .any(|e| matches!(e, StepEvent::DecisionHold { .. }))
            })
            .count() as u64,
        planning_ms: Stats::of(&planning),
        planning_cpu_ms: Stats::of(&planning_cpu),
        step_wall_ms: Stats::of(&wall),
        consensus_round_us: Stats::of(&rounds),
        consensus_latency_us: Stats::of(&latency),
        delta_t_m: dt,
        delta_s_m: ds,
        delta_r_rad: dr,
        rejected_messages: flight.rejected.clone(),
        agents_lost_at: flight.losses(),
        safety: flight.safety_summary(s.safety.enabled),
        faults: flight.faults.iter().map(|f| f.0.clone()).collect(),
        injected_messages: flight.injected.clone(),
        union_rows_dropped: flight.union_rows_dropped(),
        link_faults: s.comms.link_faults.map(|f| f.to_string()),
        link_dropped: flight.link_record().0,
        resent_rounds: flight.link_record().1,
        only: plan.only.as_ref().map(|o| o.describe()),
    };
    let json = serde_json::to_string_pretty(&summary)?;
    std::fs::write(plan.out.join("summary.json"), json + "\n").context("writing summary.json")?;
    if plan.mcap {
        crate::plots::record(&plan.out);
    }
    crate::plots::write(&plan.out);
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(id: u32, step: u64, events: Vec<StepEvent>) -> AgentEvent {
        let s: AgentStep = serde_json::from_value(serde_json::json!({
            "id": id, "step": step, "t": 0.1 * step as f64, "group": 0,
            "members": [0, 1, 2], "split": false, "waypoint": [0.0, 0.0, 1.0],
            "size": 1.0, "rotation": 0.0, "shape": "polygon", "hyperplanes": 6,
            "planning_ms": 1.0, "step_wall_ms": 2.0, "round_us": [],
            "disagreements": 0, "events": events, "target": [0.0, 0.0, 1.0]
        }))
        .unwrap();
        AgentEvent::Step(Box::new(s))
    }

    #[test]
    fn lost_events_are_the_drops_at_their_agreement_time() {
        let mut f = Flight::new(3);
        let lost = |agents: &[u32], unix_ms: f64| StepEvent::Lost {
            agents: agents.iter().copied().collect(),
            unix_ms,
        };
        f.agent(step(0, 4, vec![StepEvent::Split]));
        f.agent(step(0, 5, vec![lost(&[2], 1000.0)]));
        f.agent(step(1, 5, vec![StepEvent::Hold, lost(&[2], 990.0)]));
        // Suspects that were not dropped are no drop.
        f.agent(step(1, 6, vec![StepEvent::Missing { agents: [0].into() }]));
        assert_eq!(f.dropped(), BTreeMap::from([(2, (5, 990.0))]));
        assert_eq!(f.gone_count(), 1);
    }

    #[test]
    fn union_rows_dropped_are_summed_over_agent_steps() {
        let mut f = Flight::new(2);
        assert_eq!(f.union_rows_dropped(), 0);
        let dropped = |rows| StepEvent::UnionRowsDropped { rows };
        f.agent(step(0, 1, vec![dropped(3)]));
        f.agent(step(1, 1, vec![StepEvent::Reassign, dropped(4)]));
        f.agent(step(0, 2, vec![StepEvent::Hold]));
        f.agent(step(1, 3, vec![dropped(1)]));
        assert_eq!(f.union_rows_dropped(), 8);
    }
}
