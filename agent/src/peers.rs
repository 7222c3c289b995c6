//! Who of the swarm is still there (issue 5; the thesis assumes no
//! failures, §6.2).
//!
//! Two signals: the iceoryx2 node (or Zenoh liveliness token) of a
//! SIGKILLed or crashed agent is reported `Dead` at once (or is gone
//! after a clean exit), and a peer
//! whose round messages stopped completing for `comms.peer_timeout_ms` is
//! silent (hung, SIGSTOP). Either makes it a *suspect*; suspects are only
//! proposals — the group agrees on the drop with
//! [`consensus::LossFlood`] so every survivor removes it at the same step.

use bus::AgentPresence;
use consensus::Clock;
use std::collections::{BTreeMap, BTreeSet};
use std::rc::Rc;
use std::time::Duration;

/// The agents of `ids` whose node in `mission` is alive (all of them
/// when the nodes cannot be listed: never give up on a peer for that).
pub fn alive_agents(mission: &dyn AgentPresence, ids: &BTreeSet<u32>) -> BTreeSet<u32> {
    if ids.is_empty() {
        return BTreeSet::new();
    }
    mission.alive_agents(ids).unwrap_or_else(|| ids.clone())
}

/// Steps in a row a peer may be absent from the agreed view (its cost row
/// or its group's summary missing, after the rounds' patience) before it
/// is suspected even though some of its messages still get through. Two
/// groups flying side by side without hearing each other plan with each
/// other's bodies where they were, not where they go: in the forest with
/// r_com 2 m they were absent for 35 steps (1 s of wall time) and touched.
pub const ABSENT_STEPS: u32 = 3;

/// At most this many doublings of the peer timeout for a peer that is
/// behind ([`PeerWatch::begin_step`]): 32 × the paced timeout.
pub const MAX_BACKOFF: u32 = 5;

/// Last time each peer completed a round with this agent, and which
/// peers missed the last exchange they were expected in. Times are read
/// on the agent's clock ([`crate::awake::AwakeClock`] in flight): a
/// silence is measured while this agent could listen, not while it
/// waited for a CPU itself.
pub struct PeerWatch {
    clock: Rc<dyn Clock>,
    last_heard: BTreeMap<u32, Duration>,
    /// The step in which each peer last completed an exchange.
    heard_step: BTreeMap<u32, u64>,
    /// The current step ([`PeerWatch::begin_step`]).
    step: u64,
    missed: BTreeSet<u32>,
    /// Since when, and for how many steps, each peer has been absent from
    /// the step's agreed view without a break (see [`PeerWatch::suspects`]).
    absent_since: BTreeMap<u32, (Duration, u32)>,
    timeout: Duration,
    /// Doublings of the peer timeout now ([`PeerWatch::begin_step`]).
    backoff: u32,
    /// Peers that missed an exchange in this step, and in the last one.
    step_missed: BTreeSet<u32>,
    prev_missed: BTreeSet<u32>,
    /// Peers heard late in this step ([`PeerWatch::heard_late`]), and
    /// the last step each was.
    step_late: BTreeSet<u32>,
    late_step: BTreeMap<u32, u64>,
}

impl std::fmt::Debug for PeerWatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PeerWatch")
            .field("last_heard", &self.last_heard)
            .field("step", &self.step)
            .field("missed", &self.missed)
            .field("timeout", &self.timeout)
            .field("backoff", &self.backoff)
            .finish_non_exhaustive()
    }
}

impl PeerWatch {
    /// Every peer in `ids` counts as heard now (after the start barrier),
    /// on `clock`.
    pub fn new(
        ids: impl IntoIterator<Item = u32>,
        timeout: Duration,
        clock: Rc<dyn Clock>,
    ) -> Self {
        let now = Duration::from_micros(clock.now_us());
        Self {
            clock,
            last_heard: ids.into_iter().map(|i| (i, now)).collect(),
            heard_step: BTreeMap::new(),
            step: 0,
            missed: BTreeSet::new(),
            absent_since: BTreeMap::new(),
            timeout,
            backoff: 0,
            step_missed: BTreeSet::new(),
            prev_missed: BTreeSet::new(),
            step_late: BTreeSet::new(),
            late_step: BTreeMap::new(),
        }
    }

    fn now(&self) -> Duration {
        Duration::from_micros(self.clock.now_us())
    }

    /// `ids` completed a round just now.
    pub fn heard(&mut self, ids: impl IntoIterator<Item = u32>) {
        let now = self.now();
        for i in ids {
            self.last_heard.insert(i, now);
            self.heard_step.insert(i, self.step);
            self.missed.remove(&i);
        }
    }

    /// Peers whose envelopes arrived for a step or exchange this agent had
    /// left ([`consensus::ExchangeReport::late`]): alive and behind. They
    /// count as heard (not silent) and are waited for again.
    pub fn heard_late(&mut self, ids: impl IntoIterator<Item = u32>) {
        let now = self.now();
        for i in ids {
            if let Some(t) = self.last_heard.get_mut(&i) {
                *t = now;
                self.heard_step.insert(i, self.step);
                self.missed.remove(&i);
                self.step_late.insert(i);
                self.late_step.insert(i, self.step);
            }
        }
    }

    /// Step `step` begins (the start barrier counts as heard at step 0),
    /// with the peer timeout of this step: `base` (the configured one
    /// scaled by the swarm's pace, [`consensus::Pace`]) times
    /// `2^backoff`. The pace only learns from peers that answered in time,
    /// so a peer slower than the timeout would never raise it: the backoff
    /// grows by one after a step in which a peer that missed an exchange
    /// (in it or the step before) was heard late, and falls by one after a
    /// step in which nobody missed one ([`MAX_BACKOFF`]). A hung peer sends
    /// nothing and raises nothing.
    pub fn begin_step(&mut self, step: u64, base: Duration) {
        let behind = self
            .step_late
            .iter()
            .any(|i| self.step_missed.contains(i) || self.prev_missed.contains(i));
        if behind {
            self.backoff = (self.backoff + 1).min(MAX_BACKOFF);
        } else if self.step_missed.is_empty() {
            self.backoff = self.backoff.saturating_sub(1);
        }
        self.prev_missed = std::mem::take(&mut self.step_missed);
        self.step_late.clear();
        self.step = step;
        self.timeout = base.saturating_mul(1 << self.backoff);
    }

    /// The peer timeout of the current step.
    pub fn timeout(&self) -> Duration {
        self.timeout
    }

    /// `ids` were expected in an exchange and did not complete it.
    pub fn missed(&mut self, ids: impl IntoIterator<Item = u32>) {
        for i in ids {
            self.missed.insert(i);
            self.step_missed.insert(i);
        }
    }

    /// Of `silent`, the peers worth waiting for beyond the round timeout:
    /// alive in `mission`, not already missing from their previous
    /// exchange, and heard in this step or the previous one. A peer that
    /// answered last time and is late now is busy (a loaded core); one
    /// that missed its last exchange too, or has not been heard for a
    /// while, is hung or out of reach (a partition), and waiting
    /// `peer_timeout_ms` for it in every round would only make this
    /// agent's component fall behind the lockstep simulator while the
    /// heartbeat deadline runs anyway.
    pub fn worth_waiting_for(
        &self,
        mission: &dyn AgentPresence,
        silent: &BTreeSet<u32>,
    ) -> BTreeSet<u32> {
        let fresh: BTreeSet<u32> = silent
            .iter()
            .copied()
            .filter(|i| !self.missed.contains(i))
            .filter(|i| self.heard_step.get(i).is_none_or(|k| k + 1 >= self.step))
            .collect();
        if fresh.is_empty() {
            return fresh;
        }
        alive_agents(mission, &fresh)
    }

    /// Of the peers in `absent` (expected but not heard this step), those
    /// whose node is not alive in `mission`, those absent for
    /// [`ABSENT_STEPS`] steps in a row, and those absent for two steps in
    /// a row that have been silent (or absent) for the peer timeout. The
    /// time rule needs two steps: one step with the rows of everybody
    /// else missing after a stall of this agent or of the machine (24
    /// agents on 2 cores under outside load stalled for 4 s once) is not
    /// a loss — two agents dropped the 22 others that way and flew on
    /// alone. The step rule catches a peer whose round messages still
    /// arrive now and then (it is a neighbour of somebody by stale
    /// positions) but whose group summary never does: the two groups of a
    /// split that drifted out of r_com of each other would otherwise fly
    /// on as one swarm that cannot agree, and converge on the same goal.
    /// Lists the mission's nodes only when `absent` is non-empty (a
    /// directory scan).
    pub fn suspects(
        &mut self,
        mission: &dyn AgentPresence,
        absent: &BTreeSet<u32>,
    ) -> BTreeSet<u32> {
        let now = self.now();
        self.absent_since.retain(|i, _| absent.contains(i));
        for i in absent {
            self.absent_since.entry(*i).or_insert((now, 0)).1 += 1;
        }
        if absent.is_empty() {
            return BTreeSet::new();
        }
        let alive = mission.alive_agents(absent);
        absent
            .iter()
            .copied()
            .filter(|i| {
                let gone = alive.as_ref().is_some_and(|a| !a.contains(i));
                suspect(gone, self.absent_since[i].1, self.timed_out(*i, now))
            })
            .collect()
    }

    /// Whether absent peer `i` has been silent, or absent, for the peer
    /// timeout at `now` on this agent's clock (a peer heard late, behind
    /// not hung, only by its silence).
    fn timed_out(&self, i: u32, now: Duration) -> bool {
        let silent = self
            .last_heard
            .get(&i)
            .is_none_or(|t| now.saturating_sub(*t) >= self.timeout);
        let behind = self.late_step.get(&i).is_some_and(|k| k + 1 >= self.step);
        let absent_long = self
            .absent_since
            .get(&i)
            .is_some_and(|(since, _)| now.saturating_sub(*since) >= self.timeout);
        silent || (absent_long && !behind)
    }
}

/// The rule of [`PeerWatch::suspects`] for one absent peer: its node is
/// gone, or it has been absent for `steps` steps in a row — two with the
/// peer timeout passed (`timed_out`: silent, or absent, that long), or
/// [`ABSENT_STEPS`] whatever the time.
fn suspect(gone: bool, steps: u32, timed_out: bool) -> bool {
    gone || (steps >= 2 && timed_out) || steps >= ABSENT_STEPS
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_peer_heard_late_doubles_the_timeout_a_hung_one_does_not() {
        let base = Duration::from_secs(1);
        let mut w = PeerWatch::new(0..3, base, Rc::new(consensus::SystemClock::new()));
        w.begin_step(1, base);
        // Peer 2 misses an exchange and sends nothing: hung, no backoff.
        w.missed([2]);
        w.begin_step(2, base);
        assert_eq!(w.timeout(), base);
        // Its envelopes of step 2 arrive in step 3: behind, alive.
        w.missed([2]);
        w.begin_step(3, base);
        w.heard_late([2]);
        assert!(!w.missed.contains(&2), "waited for again");
        w.begin_step(4, base);
        assert_eq!(w.timeout(), 2 * base);
        // Late again after missing again: doubled again, up to the cap.
        for k in 5..20 {
            w.missed([2]);
            w.heard_late([2]);
            w.begin_step(k, base);
        }
        assert_eq!(w.timeout(), base * (1 << MAX_BACKOFF));
        // Steps in which nobody misses an exchange bring it back down (the
        // first settles step 19, in which it was late again).
        for k in 20..=20 + u64::from(MAX_BACKOFF) {
            w.begin_step(k, base);
        }
        assert_eq!(w.timeout(), base);
        // Unknown ids are ignored.
        w.heard_late([9]);
        assert!(!w.step_late.contains(&9));
    }

    /// A clock set by hand: the agent's awake time.
    struct Manual(std::cell::Cell<u64>);

    impl Clock for Manual {
        fn now_us(&self) -> u64 {
            self.0.get()
        }
    }

    #[test]
    fn silence_is_measured_on_the_agents_clock_not_the_wall_clock() {
        let base = Duration::from_millis(1);
        let clock = Rc::new(Manual(std::cell::Cell::new(0)));
        let mut w = PeerWatch::new(0..3, base, clock.clone());
        w.begin_step(1, base);
        w.heard([1, 2]);
        // Wall time passes while this agent waits for a CPU: its clock
        // stands still, and nobody has been silent for the timeout.
        std::thread::sleep(3 * base);
        assert!(!w.timed_out(2, w.now()));
        // The same span of awake time: peer 2 has been silent that long.
        clock.0.set(1_000);
        assert!(w.timed_out(2, w.now()));
        assert!(!w.timed_out(2, Duration::from_micros(999)));
        // Heard again: silent for no time.
        w.heard([2]);
        assert!(!w.timed_out(2, w.now()));
    }

    #[test]
    fn one_step_missing_after_a_stall_is_not_a_loss() {
        // Silent past the timeout, but only this step: a stall.
        assert!(!suspect(false, 1, true));
        // The next step too: hung or gone.
        assert!(suspect(false, 2, true));
        // Absent two steps within the timeout: still waiting.
        assert!(!suspect(false, 2, false));
        // Absent ABSENT_STEPS steps: suspected whatever the time.
        assert!(!suspect(false, ABSENT_STEPS - 1, false));
        assert!(suspect(false, ABSENT_STEPS, false));
        // A dead node at once.
        assert!(suspect(true, 1, false));
    }

    /// Liveness answers scripted for the rules below (the transports'
    /// own answers are tested on real processes in `crates/bus/tests`).
    struct Alive(Option<BTreeSet<u32>>);

    impl AgentPresence for Alive {
        fn alive_agents(&self, ids: &BTreeSet<u32>) -> Option<BTreeSet<u32>> {
            self.0
                .as_ref()
                .map(|a| a.intersection(ids).copied().collect())
        }
    }

    #[test]
    fn a_dead_peer_is_suspected_at_once_a_live_one_only_by_its_absence() {
        let base = Duration::from_secs(60);
        let mut w = PeerWatch::new(0..4, base, Rc::new(consensus::SystemClock::new()));
        let three_dead = Alive(Some(BTreeSet::from([0, 1, 2])));
        let both = BTreeSet::from([2, 3]);
        w.begin_step(1, base);
        // Silent in a round: only the live one is worth waiting for.
        assert_eq!(w.worth_waiting_for(&three_dead, &both), BTreeSet::from([2]));
        // Absent from the step: the dead one is dropped at once, the live
        // one after ABSENT_STEPS steps in a row (the timeout is far off).
        for step in 1..u64::from(ABSENT_STEPS) {
            w.begin_step(step, base);
            assert_eq!(
                w.suspects(&three_dead, &both),
                BTreeSet::from([3]),
                "step {step}"
            );
        }
        w.begin_step(u64::from(ABSENT_STEPS), base);
        assert_eq!(w.suspects(&three_dead, &both), both);
        // A transport that cannot tell takes nobody for dead.
        let mut w = PeerWatch::new(0..4, base, Rc::new(consensus::SystemClock::new()));
        w.begin_step(1, base);
        assert_eq!(alive_agents(&Alive(None), &both), both);
        assert_eq!(w.worth_waiting_for(&Alive(None), &both), both);
        assert!(w.suspects(&Alive(None), &both).is_empty());
    }
}
