//! Timeouts that follow the swarm's measured pace (issue 16: slow is not
//! dead). Beyond the thesis, which assumes instant, lossless rounds.
//!
//! A fixed `comms.peer_timeout_ms` tuned for six agents on shared memory
//! takes a live agent for a dead one as soon as a step of the whole swarm
//! is slower than it: 48 agents on 2 cores need 1–3 s of wall time per
//! step, rows of live members went missing for some members and not for
//! others, and the decisions diverged (491 disagreements in one flight).
//! [`Pace`] keeps the last [`Pace::WINDOW`] samples of how long the swarm
//! made this process wait for a peer that *did* answer (the slowest
//! completed neighbour of a round, [`crate::ExchangeReport::slowest_us`];
//! worldsim: the last answer of a tick). A hung or dead peer never
//! answers, so it does not inflate the pace; a swarm that is slow
//! everywhere does. A configured timeout is scaled up to
//!
//! ```text
//! timeout = max(configured, factor · max(recent samples))
//! ```
//!
//! so a swarm that is slow everywhere is waited for, while a hung peer is
//! still dropped after `factor` times the slowest recent wait. With six
//! agents (waits of tens of ms) the configured value is what applies.
//! `factor = 0` keeps the configured timeouts.

use std::collections::VecDeque;
use std::time::Duration;

/// The slowest of the last [`Pace::WINDOW`] samples, and the timeouts it
/// scales.
#[derive(Clone, Debug)]
pub struct Pace {
    recent: VecDeque<Duration>,
    factor: f64,
}

impl Pace {
    /// Samples remembered (one per step: a slow step raises the timeouts
    /// for this many steps, then is forgotten).
    pub const WINDOW: usize = 20;

    /// No sample yet; `factor` ≥ 0 (non-finite or negative: 0).
    pub fn new(factor: f64) -> Self {
        Self {
            recent: VecDeque::with_capacity(Self::WINDOW),
            factor: if factor.is_finite() && factor > 0.0 {
                factor
            } else {
                0.0
            },
        }
    }

    /// One sample: a live peer made this process wait `d`.
    pub fn record(&mut self, d: Duration) {
        if self.recent.len() == Self::WINDOW {
            self.recent.pop_front();
        }
        self.recent.push_back(d);
    }

    /// The slowest recent sample (zero before the first).
    pub fn slowest(&self) -> Duration {
        self.recent.iter().copied().max().unwrap_or(Duration::ZERO)
    }

    /// The median recent sample ([`upper_median`]; zero before the first).
    pub fn typical(&self) -> Duration {
        upper_median(self.recent.iter().copied()).unwrap_or(Duration::ZERO)
    }

    /// `clamp(factor · typical, floor, cap)`, or `cap` before the first
    /// sample or with `factor = 0`: a wait that follows a measured round
    /// trip down from a configured bound (the retransmission timeout of a
    /// lossy link, issue 15). The median, not the slowest: a round that
    /// waited for a retransmission must not raise the timeout that
    /// triggers the next one (with the slowest, 3 × one such round hit
    /// the cap at once and the forest under 2 % loss was no faster).
    pub fn bounded(&self, floor: Duration, cap: Duration) -> Duration {
        if self.factor == 0.0 || self.recent.is_empty() {
            return cap;
        }
        self.typical()
            .mul_f64(self.factor)
            .clamp(floor.min(cap), cap)
    }

    /// `max(configured, factor · slowest)`.
    pub fn scale(&self, configured: Duration) -> Duration {
        if self.factor == 0.0 {
            return configured;
        }
        configured.max(self.slowest().mul_f64(self.factor))
    }
}

/// The median of `values`, the upper one of an even count (`None` when
/// empty): the samples of a [`Pace`], and what an agent records of an
/// exchange's round latencies.
pub fn upper_median<T: Ord>(values: impl IntoIterator<Item = T>) -> Option<T> {
    let mut v: Vec<T> = values.into_iter().collect();
    v.sort_unstable();
    let mid = v.len() / 2;
    v.into_iter().nth(mid)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(v: u64) -> Duration {
        Duration::from_millis(v)
    }

    #[test]
    fn fast_swarms_keep_the_configured_timeout_slow_ones_scale_it() {
        let mut p = Pace::new(4.0);
        assert_eq!(p.scale(ms(1000)), ms(1000));
        for _ in 0..5 {
            p.record(ms(40));
        }
        // 4 · 40 ms < 1 s.
        assert_eq!(p.scale(ms(1000)), ms(1000));
        p.record(ms(2500));
        assert_eq!(p.slowest(), ms(2500));
        assert_eq!(p.scale(ms(1000)), ms(10_000));
    }

    #[test]
    fn a_slow_period_is_forgotten_after_the_window() {
        let mut p = Pace::new(3.0);
        p.record(ms(900));
        for _ in 0..Pace::WINDOW - 1 {
            p.record(ms(10));
        }
        assert_eq!(p.scale(ms(100)), ms(2700));
        p.record(ms(10));
        assert_eq!(p.slowest(), ms(10));
        assert_eq!(p.scale(ms(100)), ms(100));
    }

    #[test]
    fn factor_zero_or_invalid_keeps_the_configured_timeout() {
        for f in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let mut p = Pace::new(f);
            p.record(ms(5000));
            assert_eq!(p.scale(ms(1000)), ms(1000), "factor {f}");
        }
    }

    #[test]
    fn bounded_follows_the_round_trip_between_floor_and_cap() {
        let (floor, cap) = (ms(20), ms(200));
        let mut p = Pace::new(3.0);
        assert_eq!(
            p.bounded(floor, cap),
            cap,
            "no sample: the configured bound"
        );
        p.record(ms(25));
        assert_eq!(p.bounded(floor, cap), ms(75));
        p.record(ms(30));
        p.record(ms(400));
        assert_eq!(p.typical(), ms(30));
        assert_eq!(p.bounded(floor, cap), ms(90), "the median, not the slowest");
        let mut q = Pace::new(3.0);
        q.record(ms(1));
        assert_eq!(q.bounded(floor, cap), floor);
        q.record(ms(500));
        q.record(ms(500));
        assert_eq!(q.bounded(floor, cap), cap);
        assert_eq!(Pace::new(0.0).bounded(floor, cap), cap);
    }
}
