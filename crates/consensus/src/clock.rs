//! Injected clock (STYLE: the protocol never reads the wall clock itself),
//! so round times are deterministic in tests and real in flight.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// A monotonic clock in microseconds.
pub trait Clock {
    /// Microseconds since an arbitrary fixed origin; never decreases.
    fn now_us(&self) -> u64;

    /// The host's wall clock (µs since the Unix epoch), shared by the
    /// processes of one host, or `None` (the default) when there is none.
    /// Only stamped on envelopes and compared by receivers for the round
    /// latency ([`crate::ExchangeReport::latency_us`]); deadlines use
    /// [`Clock::now_us`].
    fn wall_us(&self) -> Option<u64> {
        None
    }
}

/// The host's monotonic clock ([`Instant`]), origin at construction.
#[derive(Clone, Copy, Debug)]
pub struct SystemClock {
    origin: Instant,
}

impl SystemClock {
    /// A clock whose origin is now.
    pub fn new() -> Self {
        Self {
            origin: Instant::now(),
        }
    }
}

impl Default for SystemClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for SystemClock {
    fn now_us(&self) -> u64 {
        u64::try_from(self.origin.elapsed().as_micros()).unwrap_or(u64::MAX)
    }

    fn wall_us(&self) -> Option<u64> {
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .ok()?;
        u64::try_from(t.as_micros()).ok()
    }
}

/// A deterministic clock that advances by `tick_us` on every reading (for
/// tests: round times become a count of readings, and a deadline is always
/// reached after finitely many readings).
#[derive(Debug)]
pub struct TickClock {
    now: AtomicU64,
    tick_us: u64,
}

impl TickClock {
    /// Starts at 0 and advances `tick_us` per [`Clock::now_us`] call.
    pub fn new(tick_us: u64) -> Self {
        Self {
            now: AtomicU64::new(0),
            tick_us,
        }
    }
}

impl Clock for TickClock {
    fn now_us(&self) -> u64 {
        self.now.fetch_add(self.tick_us, Ordering::Relaxed)
    }
}
