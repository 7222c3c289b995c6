//! Link faults in user space (issue 15): delay, jitter and loss on the
//! receiving side of any [`Link`], reproducible from a seed.
//!
//! This machine's kernel has no `sch_netem`, so a radio's imperfections
//! are modelled here, over whichever transport carries the swarm
//! (iceoryx2 or Zenoh). Every message that reaches the receiver is, with
//! probability `loss`, dropped (a seeded Bernoulli draw); otherwise it is
//! held back for
//!
//! ```text
//! τ = max(0, delay + jitter · u),   u ~ U(−1, 1)
//! ```
//!
//! in a timed queue ([`DelayQueue`]), so that a jittered message can
//! overtake an earlier one, as on a real network. Drawing per receiver
//! makes losses independent between receivers, as on a broadcast radio.
//! The draws come from one ChaCha stream per (seed, agent, stream), so the
//! sequence of fates a receiver deals out is the same in every run with
//! that seed.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::{Envelope, Link, LinkError};

/// `--link-faults "delay=20ms,jitter=5ms,loss=2%[,seed=S]"`: the
/// impairment of every agent's swarm traffic (rounds and beacons).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct LinkFaults {
    /// Mean one-way delay added on receipt.
    pub delay: Duration,
    /// Half-width of the uniform spread around `delay`.
    pub jitter: Duration,
    /// Probability that a message is dropped (0 ≤ loss ≤ 0.5).
    pub loss: f64,
    /// Seed of the draws (default 0).
    pub seed: u64,
}

/// Why a `--link-faults` text was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LinkFaultsError {
    /// A `key=value` item that is not one of the four keys.
    #[error("unknown item {0:?} (delay=, jitter=, loss=, seed=)")]
    Unknown(String),
    /// A value that does not parse or is out of range.
    #[error("{key}={value}: {why}")]
    Value {
        /// The key.
        key: &'static str,
        /// The value as written.
        value: String,
        /// What is expected.
        why: &'static str,
    },
}

/// Longest delay or jitter accepted (a second: anything longer is an
/// outage, which the fault injection models with `--stop`).
const MAX_DELAY: Duration = Duration::from_secs(1);
/// Largest loss accepted: beyond a half, no round completes in useful time.
const MAX_LOSS: f64 = 0.5;

fn duration(key: &'static str, value: &str) -> Result<Duration, LinkFaultsError> {
    let bad = |why| LinkFaultsError::Value {
        key,
        value: value.to_string(),
        why,
    };
    let (number, scale) = if let Some(v) = value.strip_suffix("ms") {
        (v, 1e-3)
    } else if let Some(v) = value.strip_suffix("us") {
        (v, 1e-6)
    } else if let Some(v) = value.strip_suffix('s') {
        (v, 1.0)
    } else {
        return Err(bad("a duration with its unit: 20ms, 500us or 0.1s"));
    };
    let s = number
        .trim()
        .parse::<f64>()
        .ok()
        .filter(|s| s.is_finite() && *s >= 0.0)
        .ok_or_else(|| bad("a non-negative number before the unit"))?
        * scale;
    let d = Duration::from_secs_f64(s);
    if d > MAX_DELAY {
        return Err(bad("at most 1s"));
    }
    Ok(d)
}

impl std::str::FromStr for LinkFaults {
    type Err = LinkFaultsError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let mut f = LinkFaults {
            delay: Duration::ZERO,
            jitter: Duration::ZERO,
            loss: 0.0,
            seed: 0,
        };
        for item in text.split(',').map(str::trim).filter(|i| !i.is_empty()) {
            let Some((key, value)) = item.split_once('=') else {
                return Err(LinkFaultsError::Unknown(item.to_string()));
            };
            let value = value.trim();
            match key.trim() {
                "delay" => f.delay = duration("delay", value)?,
                "jitter" => f.jitter = duration("jitter", value)?,
                "loss" => {
                    let bad = |why| LinkFaultsError::Value {
                        key: "loss",
                        value: value.to_string(),
                        why,
                    };
                    let (number, scale) = match value.strip_suffix('%') {
                        Some(v) => (v, 0.01),
                        None => (value, 1.0),
                    };
                    f.loss = number
                        .trim()
                        .parse::<f64>()
                        .ok()
                        .map(|p| p * scale)
                        .filter(|p| (0.0..=MAX_LOSS).contains(p))
                        .ok_or_else(|| bad("a percentage 0%..50% (or a fraction 0..0.5)"))?;
                }
                "seed" => {
                    f.seed = value.parse().map_err(|_| LinkFaultsError::Value {
                        key: "seed",
                        value: value.to_string(),
                        why: "a whole number ≥ 0",
                    })?;
                }
                _ => return Err(LinkFaultsError::Unknown(item.to_string())),
            }
        }
        Ok(f)
    }
}

impl std::fmt::Display for LinkFaults {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        write!(
            f,
            "delay={}ms,jitter={}ms,loss={}%,seed={}",
            ms(self.delay),
            ms(self.jitter),
            self.loss * 100.0,
            self.seed
        )
    }
}

impl TryFrom<String> for LinkFaults {
    type Error = LinkFaultsError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<LinkFaults> for String {
    fn from(f: LinkFaults) -> Self {
        f.to_string()
    }
}

impl LinkFaults {
    /// Whether a message can be lost (then rounds must retransmit).
    pub fn loses(&self) -> bool {
        self.loss > 0.0
    }

    /// The fates one receiver deals out: stream `stream` of agent `id`.
    pub fn impairment(&self, id: u32, stream: u32) -> Impairment {
        // SplitMix64 of (seed, id, stream): distinct, well-mixed ChaCha seeds.
        let mut z = self.seed ^ (u64::from(id) << 32 | u64::from(stream));
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        Impairment {
            faults: *self,
            rng: ChaCha8Rng::seed_from_u64(z),
            counts: Arc::default(),
        }
    }
}

/// Messages an [`Impairment`] let through and dropped, readable while the
/// decorated link is owned elsewhere (a shared handle).
#[derive(Debug, Default)]
pub struct ImpairCounts {
    passed: AtomicU64,
    dropped: AtomicU64,
}

impl ImpairCounts {
    /// Messages delivered (after their delay).
    pub fn passed(&self) -> u64 {
        self.passed.load(Ordering::Relaxed)
    }
    /// Messages dropped by the loss draw.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

/// One receiver's stream of fates: drop, or deliver after a delay.
#[derive(Debug)]
pub struct Impairment {
    faults: LinkFaults,
    rng: ChaCha8Rng,
    counts: Arc<ImpairCounts>,
}

impl Impairment {
    /// The fate of the next message: `None` (dropped) or its delay.
    pub fn fate(&mut self) -> Option<Duration> {
        if self.faults.loss > 0.0 && self.rng.random_bool(self.faults.loss) {
            self.counts.dropped.fetch_add(1, Ordering::Relaxed);
            return None;
        }
        self.counts.passed.fetch_add(1, Ordering::Relaxed);
        let f = &self.faults;
        if f.jitter.is_zero() {
            return Some(f.delay);
        }
        let u: f64 = self.rng.random_range(-1.0..=1.0);
        let s = f.delay.as_secs_f64() + f.jitter.as_secs_f64() * u;
        Some(Duration::from_secs_f64(s.max(0.0)))
    }

    /// The shared counters.
    pub fn counts(&self) -> Arc<ImpairCounts> {
        Arc::clone(&self.counts)
    }

    /// The faults it draws from.
    pub fn faults(&self) -> &LinkFaults {
        &self.faults
    }
}

/// Messages held back until their release time; the earliest first, and
/// among equal times the first pushed.
#[derive(Debug)]
pub struct DelayQueue<T> {
    heap: BinaryHeap<Reverse<(Instant, u64, Slot<T>)>>,
    pushed: u64,
}

/// A queued item, ignored by the ordering (time and sequence decide).
#[derive(Debug)]
struct Slot<T>(T);

impl<T> PartialEq for Slot<T> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}
impl<T> Eq for Slot<T> {}
impl<T> PartialOrd for Slot<T> {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl<T> Ord for Slot<T> {
    fn cmp(&self, _: &Self) -> std::cmp::Ordering {
        std::cmp::Ordering::Equal
    }
}

impl<T> Default for DelayQueue<T> {
    fn default() -> Self {
        Self {
            heap: BinaryHeap::new(),
            pushed: 0,
        }
    }
}

impl<T> DelayQueue<T> {
    /// Holds `item` until `release`.
    pub fn push(&mut self, release: Instant, item: T) {
        self.heap.push(Reverse((release, self.pushed, Slot(item))));
        self.pushed += 1;
    }

    /// The earliest item whose release time is at or before `now`.
    pub fn pop_due(&mut self, now: Instant) -> Option<T> {
        if self.next_due()? > now {
            return None;
        }
        self.heap.pop().map(|Reverse((_, _, Slot(item)))| item)
    }

    /// The earliest release time held.
    pub fn next_due(&self) -> Option<Instant> {
        self.heap.peek().map(|Reverse((t, _, _))| *t)
    }

    /// Items held.
    pub fn len(&self) -> usize {
        self.heap.len()
    }

    /// Whether nothing is held.
    pub fn is_empty(&self) -> bool {
        self.heap.is_empty()
    }
}

/// Receives through an [`Impairment`] and a [`DelayQueue`]: the next
/// message of `inner` (a closure `recv(timeout)`) whose delay has passed,
/// or `None` after `timeout`. Polls `inner` at least once, so a zero
/// timeout drains what has arrived.
pub fn recv_impaired<T, E>(
    fates: &mut Impairment,
    queue: &mut DelayQueue<T>,
    timeout: Duration,
    mut inner: impl FnMut(Duration) -> Result<Option<T>, E>,
) -> Result<Option<T>, E> {
    let deadline = Instant::now() + timeout;
    loop {
        let now = Instant::now();
        if let Some(item) = queue.pop_due(now) {
            return Ok(Some(item));
        }
        let until = queue.next_due().map_or(deadline, |t| t.min(deadline));
        match inner(until.saturating_duration_since(now))? {
            Some(item) => match fates.fate() {
                None => {}
                Some(d) if d.is_zero() && queue.is_empty() => return Ok(Some(item)),
                Some(d) => queue.push(Instant::now() + d, item),
            },
            None if Instant::now() >= deadline => return Ok(queue.pop_due(Instant::now())),
            None => {}
        }
    }
}

/// A [`Link`] whose receipts suffer [`LinkFaults`]; sending is unchanged
/// (each receiver draws its own fates).
#[derive(Debug)]
pub struct Impaired<L> {
    inner: L,
    fates: Impairment,
    queue: DelayQueue<Envelope>,
}

impl<L: Link> Impaired<L> {
    /// Decorates `inner` with the fates of `fates`.
    pub fn new(inner: L, fates: Impairment) -> Self {
        Self {
            inner,
            fates,
            queue: DelayQueue::default(),
        }
    }

    /// The decorated link.
    pub fn inner(&self) -> &L {
        &self.inner
    }

    /// The decorated link, mutably (to send past the impairment).
    pub fn inner_mut(&mut self) -> &mut L {
        &mut self.inner
    }

    /// What the impairment let through and dropped.
    pub fn counts(&self) -> Arc<ImpairCounts> {
        self.fates.counts()
    }
}

impl<L: Link> Link for Impaired<L> {
    fn send(&mut self, env: &Envelope) -> Result<(), LinkError> {
        self.inner.send(env)
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Envelope>, LinkError> {
        let inner = &mut self.inner;
        recv_impaired(&mut self.fates, &mut self.queue, timeout, |t| inner.recv(t))
    }

    fn max_message_len(&self) -> usize {
        self.inner.max_message_len()
    }

    fn may_lose(&self) -> bool {
        self.fates.faults.loses() || self.inner.may_lose()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_text_form_parses_and_round_trips() {
        let f: LinkFaults = "delay=20ms,jitter=5ms,loss=2%,seed=7".parse().unwrap();
        assert_eq!(f.delay, Duration::from_millis(20));
        assert_eq!(f.jitter, Duration::from_millis(5));
        assert!((f.loss - 0.02).abs() < 1e-12);
        assert_eq!(f.seed, 7);
        assert_eq!(f.to_string().parse::<LinkFaults>().unwrap(), f);
        // Order free, seed optional, fractions and other units accepted.
        let g: LinkFaults = " loss=0.1 , delay=0.5s".parse().unwrap();
        assert_eq!(g.delay, Duration::from_millis(500));
        assert!((g.loss - 0.1).abs() < 1e-12);
        assert_eq!((g.jitter, g.seed), (Duration::ZERO, 0));
        assert!(!"delay=1ms".parse::<LinkFaults>().unwrap().loses());
    }

    #[test]
    fn bad_text_is_refused_with_the_item() {
        for (text, needle) in [
            ("delay=20", "unit"),
            ("delay=-3ms", "non-negative"),
            ("delay=2s", "at most"),
            ("loss=60%", "0%..50%"),
            ("loss=abc", "0%..50%"),
            ("seed=-1", "whole number"),
            ("lag=3ms", "unknown"),
            ("delay", "unknown"),
        ] {
            let e = text.parse::<LinkFaults>().unwrap_err().to_string();
            assert!(e.contains(needle), "{text}: {e}");
        }
    }

    #[test]
    fn fates_repeat_with_the_seed_and_differ_between_receivers() {
        let f: LinkFaults = "delay=20ms,jitter=5ms,loss=10%,seed=3".parse().unwrap();
        let draw = |id, stream| {
            let mut i = f.impairment(id, stream);
            (0..2000).map(|_| i.fate()).collect::<Vec<_>>()
        };
        let a = draw(1, 0);
        assert_eq!(a, draw(1, 0));
        assert_ne!(a, draw(2, 0));
        assert_ne!(a, draw(1, 1));
        let dropped = a.iter().filter(|x| x.is_none()).count();
        // 10 % of 2000: 200, binomial σ ≈ 13.4; ±5σ.
        assert!((133..=267).contains(&dropped), "{dropped}");
        let delays: Vec<f64> = a.iter().flatten().map(|d| d.as_secs_f64() * 1e3).collect();
        assert!(
            delays.iter().all(|d| (15.0..=25.0).contains(d)),
            "{delays:?}"
        );
        let mean = delays.iter().sum::<f64>() / delays.len() as f64;
        // Uniform ±5 ms: σ of the mean of 1800 ≈ 0.07 ms.
        assert!((mean - 20.0).abs() < 0.35, "{mean}");
        let mut i = f.impairment(1, 0);
        for _ in 0..100 {
            i.fate();
        }
        let c = i.counts();
        assert_eq!(c.passed() + c.dropped(), 100);
    }

    #[test]
    fn the_queue_releases_by_time_then_by_order() {
        let t0 = Instant::now();
        let mut q = DelayQueue::default();
        q.push(t0 + Duration::from_millis(30), "late");
        q.push(t0 + Duration::from_millis(10), "first");
        q.push(t0 + Duration::from_millis(10), "second");
        assert_eq!(q.pop_due(t0), None);
        assert_eq!(q.next_due(), Some(t0 + Duration::from_millis(10)));
        let t = t0 + Duration::from_millis(20);
        assert_eq!(q.pop_due(t), Some("first"));
        assert_eq!(q.pop_due(t), Some("second"));
        assert_eq!(q.pop_due(t), None);
        assert_eq!(q.len(), 1);
        assert_eq!(q.pop_due(t0 + Duration::from_millis(30)), Some("late"));
        assert!(q.is_empty());
    }

    #[test]
    fn receipts_come_late_and_exactly_the_seeded_ones_are_lost() {
        let f: LinkFaults = "delay=15ms,loss=30%,seed=11".parse().unwrap();
        // The fates a fresh impairment of the same seed deals out.
        let mut oracle = f.impairment(4, 0);
        let kept: Vec<u32> = (0..40).filter(|_| oracle.fate().is_some()).collect();
        assert!(kept.len() < 40 && kept.len() > 10, "{kept:?}");

        let mut fates = f.impairment(4, 0);
        let mut queue = DelayQueue::default();
        let mut source = (0..40u32).collect::<std::collections::VecDeque<_>>();
        let t0 = Instant::now();
        // A zero timeout drains the source into the queue and returns
        // nothing: every kept message is still 15 ms away.
        let got = recv_impaired(&mut fates, &mut queue, Duration::ZERO, |_| {
            Ok::<_, ()>(source.pop_front())
        });
        if t0.elapsed() < Duration::from_millis(15) {
            assert_eq!(got, Ok(None));
        }
        let mut received = Vec::new();
        if let Ok(Some(x)) = got {
            received.push(x);
        }
        while let Ok(Some(x)) =
            recv_impaired(&mut fates, &mut queue, Duration::from_millis(100), |_| {
                Ok::<_, ()>(source.pop_front())
            })
        {
            // Never before its delay (a lower bound holds on a busy machine).
            assert!(t0.elapsed() >= Duration::from_millis(15));
            received.push(x);
        }
        assert_eq!(received, kept);
        let c = fates.counts();
        assert_eq!(
            (c.passed(), c.dropped()),
            (kept.len() as u64, 40 - kept.len() as u64)
        );
    }
}
