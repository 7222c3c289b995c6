//! Fault injection (issue 5): `--kill`, `--stop`, `--throttle` and `--flood`.
//!
//! * `--kill ID@step:K` SIGKILLs agent `ID` (or `worldsim`) as soon as
//!   worldsim reports that it has simulated step `K`; `ID@t:SECONDS` at the
//!   first step whose simulated end time is ≥ SECONDS.
//! * `--stop ID@step:K[:for=SECONDS]` SIGSTOPs instead, and SIGCONTs after
//!   SECONDS of wall time (never, without `for`; every stopped child is
//!   continued before the mission's processes are terminated).
//! * `--throttle ID@step:K:cpu=P%[:for=SECONDS]` limits agent `ID`'s
//!   process to P % of one core ([`crate::throttle`]), lifted after
//!   SECONDS of wall time (never, without `for`): a slow agent, alive.
//! * `--diverge ID@merge` makes agent `ID` report a decision digest other
//!   than the one it computed at its first merge (the agent applies it).
//! * `--flood R` publishes about R hostile samples per second on the swarm
//!   bus from a foreign node ([`Flood`]).

use anyhow::{Result, bail};
use bus::{Bus, BusOptions};
use consensus::{CostRow, Envelope, PROTOCOL_VERSION, Payload, Phase};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Which process a fault hits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// Agent with this id.
    Agent(u32),
    /// The simulator.
    Worldsim,
}

/// When it hits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum At {
    /// Once worldsim has simulated this step.
    Step(u64),
    /// Once the simulated time reaches this (s).
    Time(f64),
}

/// What it does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    /// SIGKILL.
    Kill,
    /// SIGSTOP, then SIGCONT after this much wall time (if given).
    Stop(Option<Duration>),
    /// Limit the agent's process to this share of one core (in (0, 1]),
    /// lifted after this much wall time (if given): slow, not dead
    /// ([`crate::throttle`]).
    Throttle(f64, Option<Duration>),
}

/// Which flag a spec came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flag {
    /// `--kill ID@WHEN`.
    Kill,
    /// `--stop ID@WHEN[:for=SECONDS]`.
    Stop,
    /// `--throttle ID@WHEN:cpu=P%[:for=SECONDS]` (agents only).
    Throttle,
}

impl Flag {
    fn name(self) -> &'static str {
        match self {
            Self::Kill => "--kill",
            Self::Stop => "--stop",
            Self::Throttle => "--throttle",
        }
    }
}

/// One `--kill` / `--stop` / `--throttle` argument.
#[derive(Clone, Debug, PartialEq)]
pub struct Fault {
    /// The argument as given.
    pub spec: String,
    /// Who.
    pub target: Target,
    /// When.
    pub at: At,
    /// What.
    pub action: Action,
}

impl Fault {
    /// Parses `ID@step:K` or `ID@t:SECONDS`, then for `--stop` an optional
    /// `:for=SECONDS`, for `--throttle` a `:cpu=P%` (0 < P ≤ 100) and an
    /// optional `:for=SECONDS`, for a mission of `uavs` agents.
    pub fn parse(spec: &str, flag: Flag, uavs: usize) -> Result<Self> {
        let name = flag.name();
        let Some((id, when)) = spec.split_once('@') else {
            bail!("{name} {spec}: expected ID@step:K or ID@t:SECONDS");
        };
        let target = match id {
            "worldsim" if flag == Flag::Throttle => {
                bail!("{name} {spec}: only agents are throttled")
            }
            "worldsim" => Target::Worldsim,
            _ => Target::Agent(
                agent_id(id, uavs)
                    .map_err(|e| anyhow::anyhow!("{name} {spec}: {e} (nor worldsim)"))?,
            ),
        };
        let mut parts = when.split(':');
        let kind = parts.next().unwrap_or_default();
        let value = parts.next().unwrap_or_default();
        let at =
            match kind {
                "step" => At::Step(value.parse().map_err(|_| {
                    anyhow::anyhow!("{name} {spec}: step '{value}' is not a number")
                })?),
                "t" => match value.parse::<f64>() {
                    Ok(t) if t.is_finite() && t >= 0.0 => At::Time(t),
                    _ => bail!("{name} {spec}: time '{value}' is not a non-negative number"),
                },
                _ => bail!("{name} {spec}: expected step:K or t:SECONDS after '@'"),
            };
        let share = match flag {
            Flag::Throttle => {
                let p = parts
                    .next()
                    .and_then(|f| f.strip_prefix("cpu="))
                    .and_then(|f| f.strip_suffix('%'))
                    .map(str::parse::<f64>);
                match p {
                    Some(Ok(p)) if p > 0.0 && p <= 100.0 => Some(p / 100.0),
                    _ => bail!("{name} {spec}: expected :cpu=P% with 0 < P <= 100 after the time"),
                }
            }
            _ => None,
        };
        let resume = match parts.next() {
            None => None,
            Some(f) if flag != Flag::Kill => match f.strip_prefix("for=").map(str::parse::<f64>) {
                Some(Ok(s)) if s.is_finite() && s >= 0.0 => Some(Duration::from_secs_f64(s)),
                _ => bail!("{name} {spec}: expected :for=SECONDS, got ':{f}'"),
            },
            Some(f) => bail!("{name} {spec}: unexpected ':{f}'"),
        };
        if parts.next().is_some() {
            bail!("{name} {spec}: too many ':' fields");
        }
        Ok(Self {
            spec: spec.to_string(),
            target,
            at,
            action: match (flag, share) {
                (Flag::Kill, _) => Action::Kill,
                (Flag::Stop, _) => Action::Stop(resume),
                (Flag::Throttle, share) => Action::Throttle(share.unwrap_or(1.0), resume),
            },
        })
    }

    /// True once worldsim has simulated `step`, ending at time `t`.
    pub fn due(&self, step: u64, t: f64) -> bool {
        match self.at {
            At::Step(k) => step >= k,
            At::Time(s) => t >= s,
        }
    }
}

/// Every fault of a mission, in order of the command line.
pub fn parse_all(
    kill: &[String],
    stop: &[String],
    throttle: &[String],
    uavs: usize,
) -> Result<Vec<Fault>> {
    let mut out = Vec::new();
    for (specs, flag) in [
        (kill, Flag::Kill),
        (stop, Flag::Stop),
        (throttle, Flag::Throttle),
    ] {
        for s in specs {
            out.push(Fault::parse(s, flag, uavs)?);
        }
    }
    Ok(out)
}

/// The agents of `--diverge ID@merge` (the only time a digest fault takes
/// is the first merge: the agent itself applies it, in the step whose
/// merge test says merge).
pub fn parse_diverge(specs: &[String], uavs: usize) -> Result<BTreeSet<u32>> {
    let mut out = BTreeSet::new();
    for spec in specs {
        let Some((id, "merge")) = spec.split_once('@') else {
            bail!("--diverge {spec}: expected ID@merge");
        };
        out.insert(agent_id(id, uavs).map_err(|e| anyhow::anyhow!("--diverge {spec}: {e}"))?);
    }
    Ok(out)
}

/// The agent id `id` of a mission of `uavs` agents (`0 … uavs − 1`), or
/// why it is none; shared by every fault flag.
fn agent_id(id: &str, uavs: usize) -> Result<u32, String> {
    match id.parse::<u32>() {
        Ok(i) if (i as usize) < uavs => Ok(i),
        Ok(i) => Err(format!("agent {i} does not exist ({uavs} UAVs)")),
        Err(_) => Err(format!("'{id}' is not an agent id")),
    }
}

/// What kind of hostile sample the flood sends next (round robin).
const KINDS: [&str; 8] = [
    "random_bytes",
    "truncated",
    "wrong_version",
    "wrong_mission",
    "forged_sender",
    "nan_position",
    "huge_claim",
    "bad_plane",
];

/// Sender id the flood forges for non-members (no mission has it).
const FORGED: u32 = 100_000;

/// A thread publishing hostile samples on the swarm bus of a mission from
/// its own node (`flood`) on the mission's transport (`opts`), at about `rate` per second, aimed at
/// the step worldsim is in (`step`). Stopped and joined by [`Flood::stop`].
pub struct Flood {
    stop: Arc<AtomicBool>,
    handle: std::thread::JoinHandle<BTreeMap<String, u64>>,
}

impl Flood {
    /// Starts the thread (the node and port are created on it: iceoryx2
    /// ports are not `Send`). Over Zenoh `opts` connects to every process.
    pub fn start(mission: &str, rate: u32, step: Arc<AtomicU64>, opts: BusOptions) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let mission = mission.to_string();
        let handle = std::thread::spawn(move || {
            let mut sent: BTreeMap<String, u64> = BTreeMap::new();
            let node = match Bus::open(&mission, bus::Role::Other("flood".into()), &opts) {
                Ok(n) => n,
                Err(e) => {
                    eprintln!("launcher: flood: {e}");
                    return sent;
                }
            };
            let mut link = match node.swarm(FORGED) {
                Ok(l) => l,
                Err(e) => {
                    eprintln!("launcher: flood: {e}");
                    return sent;
                }
            };
            let hash = bus::mission_hash(&mission);
            let period = Duration::from_secs_f64(1.0 / f64::from(rate.max(1)));
            let mut rng = ChaCha8Rng::seed_from_u64(0x2545_f491_4f6c_dd1d);
            let mut k = 0usize;
            let mut next = Instant::now();
            while !flag.load(Ordering::Relaxed) {
                let kind = KINDS[k % KINDS.len()];
                k += 1;
                let bytes = hostile(kind, hash, step.load(Ordering::Relaxed), &mut rng);
                if link.send_raw(&bytes).is_ok() {
                    *sent.entry(kind.to_string()).or_default() += 1;
                }
                next += period;
                let now = Instant::now();
                if next > now {
                    std::thread::sleep(next - now);
                } else {
                    next = now;
                }
            }
            drop(link);
            drop(node);
            sent
        });
        Self { stop, handle }
    }

    /// Stops the thread; returns how many samples of each kind it sent.
    pub fn stop(self) -> BTreeMap<String, u64> {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap_or_default()
    }
}

/// One hostile sample of `kind` for the mission with hash `mission`, aimed
/// at the agents' current step (`world_step + 1`: worldsim reports a step
/// once it has simulated it).
fn hostile(kind: &str, mission: u64, world_step: u64, rng: &mut ChaCha8Rng) -> Vec<u8> {
    let step = world_step + 1;
    let env = |sender: u32, position: [f64; 3], payload: Payload| Envelope {
        version: PROTOCOL_VERSION,
        mission,
        step,
        phase: Phase::Costs,
        round: 1,
        sender,
        group: 0,
        position,
        sent_us: 0,
        payload,
    };
    let row = |robot: u32, position: [f64; 3]| CostRow {
        robot,
        position,
        bins: vec![(0, 1.0)],
    };
    let enc = |e: &Envelope| bus::wire::encode(e).unwrap_or_default();
    match kind {
        "random_bytes" => {
            let len = rng.random_range(1..=512);
            (0..len).map(|_| rng.random::<u8>()).collect()
        }
        "truncated" => {
            let mut b = enc(&env(
                FORGED,
                [1.0; 3],
                Payload::Costs(vec![row(0, [1.0; 3])]),
            ));
            let keep = rng.random_range(1..=(b.len() - 1).max(1));
            b.truncate(keep);
            b
        }
        "wrong_version" => {
            let mut e = env(0, [1.0; 3], Payload::Heartbeat);
            e.version = PROTOCOL_VERSION.wrapping_add(1);
            enc(&e)
        }
        "wrong_mission" => {
            let mut e = env(0, [1.0; 3], Payload::Heartbeat);
            e.mission = mission ^ 0x5a5a;
            enc(&e)
        }
        // A sender id that is no member of any group.
        "forged_sender" => enc(&env(
            FORGED,
            [1.0; 3],
            Payload::Costs(vec![row(FORGED, [1.0; 3])]),
        )),
        // A member's id with a NaN / ∞ position (header and row).
        "nan_position" => enc(&env(
            rng.random_range(0..3),
            [f64::NAN, f64::INFINITY, 0.0],
            Payload::Costs(vec![row(0, [f64::NAN; 3])]),
        )),
        // A Region payload whose length prefix claims 10⁹ hyperplanes.
        "huge_claim" => {
            let mut e = env(FORGED, [1.0; 3], Payload::Region(vec![]));
            e.phase = Phase::Region;
            let mut b = enc(&e);
            // The empty Vec's length is the last byte (varint 0): replace
            // it by the varint of 10⁹ (u32 marker 252 + 4 LE bytes).
            b.pop();
            b.push(252);
            b.extend_from_slice(&1_000_000_000u32.to_le_bytes());
            b.extend_from_slice(&[0u8; 64]);
            b
        }
        // Non-finite, non-unit hyperplanes from a member's id.
        _ => {
            let mut e = env(
                rng.random_range(0..3),
                [1.0; 3],
                Payload::Region(vec![[f64::NAN, 0.0, 0.0, 1.0], [3.0, 0.0, 0.0, 1e300]]),
            );
            e.phase = Phase::Region;
            enc(&e)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diverge_names_an_agent_at_its_merge() {
        let d = |s: &[&str]| parse_diverge(&s.iter().map(|x| x.to_string()).collect::<Vec<_>>(), 6);
        assert_eq!(d(&["4@merge", "1@merge"]).unwrap(), BTreeSet::from([1, 4]));
        for bad in ["6@merge", "4@step:3", "x@merge", "4"] {
            let e = d(&[bad]).unwrap_err().to_string();
            assert!(e.starts_with(&format!("--diverge {bad}: ")), "{e}");
        }
        // The agent id is judged as for every fault flag.
        let e = d(&["6@merge"]).unwrap_err().to_string();
        assert!(e.ends_with("agent 6 does not exist (6 UAVs)"), "{e}");
        let k = Fault::parse("6@step:1", Flag::Kill, 6)
            .unwrap_err()
            .to_string();
        assert!(k.contains("agent 6 does not exist (6 UAVs)"), "{k}");
        let k = Fault::parse("x@step:1", Flag::Kill, 6)
            .unwrap_err()
            .to_string();
        assert!(k.ends_with("'x' is not an agent id (nor worldsim)"), "{k}");
    }

    #[test]
    fn specs_parse_and_bad_ones_are_refused() {
        let f = Fault::parse("2@step:5", Flag::Kill, 6).unwrap();
        assert_eq!(
            (f.target, f.at, f.action),
            (Target::Agent(2), At::Step(5), Action::Kill)
        );
        let f = Fault::parse("worldsim@t:3.5", Flag::Kill, 6).unwrap();
        assert_eq!((f.target, f.at), (Target::Worldsim, At::Time(3.5)));
        let f = Fault::parse("1@step:4:for=2", Flag::Stop, 6).unwrap();
        assert_eq!(f.action, Action::Stop(Some(Duration::from_secs(2))));
        assert_eq!(
            Fault::parse("1@step:4", Flag::Stop, 6).unwrap().action,
            Action::Stop(None)
        );
        for bad in [
            "6@step:1",
            "x@step:1",
            "1@step:-1",
            "1@t:nan",
            "1@when:3",
            "1step:3",
            "1@step:3:for=2",
        ] {
            assert!(Fault::parse(bad, Flag::Kill, 6).is_err(), "{bad}");
        }
        assert!(Fault::parse("1@step:3:for=x", Flag::Stop, 6).is_err());
        assert!(Fault::parse("1@step:3:for=1:x", Flag::Stop, 6).is_err());
        assert!(f.due(4, 0.0) && !f.due(3, 100.0));
        assert!(Fault::parse("0@t:2", Flag::Kill, 1).unwrap().due(0, 2.0));
        let f = Fault::parse("3@step:10:cpu=5%:for=4", Flag::Throttle, 6).unwrap();
        assert_eq!(
            f.action,
            Action::Throttle(0.05, Some(Duration::from_secs(4)))
        );
        assert_eq!(
            Fault::parse("3@t:2:cpu=100%", Flag::Throttle, 6)
                .unwrap()
                .action,
            Action::Throttle(1.0, None)
        );
        for bad in [
            "3@step:10",
            "3@step:10:cpu=0%",
            "3@step:10:cpu=101%",
            "3@step:10:cpu=5",
            "3@step:10:for=2",
            "worldsim@step:1:cpu=5%",
            "3@step:10:cpu=5%:for=2:x",
        ] {
            assert!(Fault::parse(bad, Flag::Throttle, 6).is_err(), "{bad}");
        }
    }

    #[test]
    fn hostile_samples_never_decode_into_a_valid_member_message() {
        let mission = 77;
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for (k, kind) in KINDS.iter().cycle().take(800).enumerate() {
            let b = hostile(kind, mission, k as u64, &mut rng);
            let Ok(e) = bus::wire::decode::<Envelope>(&b) else {
                continue;
            };
            // What decodes is wrong in version, mission, sender or values.
            let finite = e.position.iter().all(|v| v.is_finite());
            let planes_ok = match &e.payload {
                Payload::Region(p) => p.iter().flatten().all(|v| v.is_finite()),
                _ => true,
            };
            assert!(
                e.version != PROTOCOL_VERSION
                    || e.mission != mission
                    || e.sender == FORGED
                    || !finite
                    || !planes_ok,
                "{kind}: {e:?}"
            );
        }
    }
}
