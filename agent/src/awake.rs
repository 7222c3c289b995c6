//! The agent's own clock for timeouts: wall time less the time this
//! thread waited to run (issue 16, "slow is not dead").
//!
//! A starved agent (a loaded host, or `--throttle` at 1 % of a core)
//! that measures a peer's silence on the wall clock takes its own stall
//! for the peer's: it leaves a round after the timeout although the
//! peer's envelopes were waiting in its inbox the whole time, misses rows,
//! and then declares live peers lost. Linux counts, per thread, the time
//! it was runnable but not running — waiting in a run queue behind other
//! processes, or throttled by a CFS quota — as `run_delay`, the second
//! field of `/proc/thread-self/schedstat` (ns). This clock reads
//!
//! ```text
//! awake(t) = wall(t) − run_delay(t)
//! ```
//!
//! the time this thread could have listened: on a CPU, or asleep in a
//! wait that a message would end at once. A peer silent for the peer
//! timeout of awake time was silent while this agent listened. Where the
//! file cannot be read, `run_delay` is 0 and the clock is the wall clock.
//!
//! The file is read at most every [`REFRESH`] of wall time: a stall
//! shows up at the first reading after it, and between readings the
//! clock runs with the wall clock. It never goes backwards.

use consensus::Clock;
use std::cell::Cell;
use std::fs::File;
use std::os::unix::fs::FileExt;
use std::time::{Duration, Instant};

/// Wall time between two readings of `run_delay`.
pub const REFRESH: Duration = Duration::from_micros(500);

/// Wall time less the run-queue delay of the thread that made it.
#[derive(Debug)]
pub struct AwakeClock {
    origin: Instant,
    /// `/proc/thread-self/schedstat` of the creating thread, kept open.
    schedstat: Option<File>,
    /// Wall µs of the last reading of the file, and `run_delay` then
    /// (µs since construction).
    read_at: Cell<(u64, u64)>,
    delay0_us: u64,
    /// The last value returned (the clock never decreases).
    last: Cell<u64>,
}

impl AwakeClock {
    /// A clock of the calling thread, origin now. Timeouts must be
    /// measured on the thread that made it.
    pub fn new() -> Self {
        let schedstat = File::open("/proc/thread-self/schedstat").ok();
        let delay0_us = schedstat.as_ref().and_then(run_delay_us).unwrap_or(0);
        Self {
            origin: Instant::now(),
            schedstat,
            read_at: Cell::new((0, 0)),
            delay0_us,
            last: Cell::new(0),
        }
    }

    /// Whether the run-queue delay is read (the clock discounts stalls).
    pub fn discounts_stalls(&self) -> bool {
        self.schedstat.is_some()
    }

    /// Time this thread waited to run since construction.
    pub fn stalled(&self) -> Duration {
        self.refresh(self.wall_now_us(), true);
        Duration::from_micros(self.read_at.get().1)
    }

    fn wall_now_us(&self) -> u64 {
        u64::try_from(self.origin.elapsed().as_micros()).unwrap_or(u64::MAX)
    }

    /// Reads `run_delay` again if [`REFRESH`] has passed (or `force`).
    fn refresh(&self, wall: u64, force: bool) {
        let (at, _) = self.read_at.get();
        let due = force || wall.saturating_sub(at) >= REFRESH.as_micros() as u64;
        if !due {
            return;
        }
        if let Some(d) = self.schedstat.as_ref().and_then(run_delay_us) {
            self.read_at
                .set((wall, d.saturating_sub(self.delay0_us).min(wall)));
        }
    }
}

impl Default for AwakeClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for AwakeClock {
    fn now_us(&self) -> u64 {
        let wall = self.wall_now_us();
        self.refresh(wall, false);
        let awake = wall.saturating_sub(self.read_at.get().1);
        let now = awake.max(self.last.get());
        self.last.set(now);
        now
    }

    fn wall_us(&self) -> Option<u64> {
        consensus::SystemClock::new().wall_us()
    }
}

/// `run_delay` (µs) from an open `schedstat` file: its second field, ns.
fn run_delay_us(f: &File) -> Option<u64> {
    let mut buf = [0u8; 96];
    let n = f.read_at(&mut buf, 0).ok()?;
    parse_run_delay_us(std::str::from_utf8(&buf[..n]).ok()?)
}

/// The second field of a `schedstat` line (`on_cpu_ns run_delay_ns
/// timeslices`), in µs.
fn parse_run_delay_us(line: &str) -> Option<u64> {
    let ns: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(ns / 1_000)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_second_schedstat_field_is_the_run_delay() {
        assert_eq!(parse_run_delay_us("925055 112762 2\n"), Some(112));
        assert_eq!(parse_run_delay_us("925055\n"), None);
        assert_eq!(parse_run_delay_us("a b c"), None);
    }

    /// Pins the calling thread to `cpu`.
    fn pin(cpu: usize) {
        // SAFETY: a zeroed cpu_set_t is a valid empty set; the call reads it.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(cpu, &mut set);
            assert_eq!(
                libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set),
                0
            );
        }
    }

    /// The first CPU this process may run on.
    fn first_cpu() -> usize {
        // SAFETY: as in `pin`; the call writes the set.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set);
            (0..libc::CPU_SETSIZE as usize)
                .find(|c| libc::CPU_ISSET(*c, &set))
                .unwrap_or(0)
        }
    }

    #[test]
    fn time_spent_waiting_behind_other_threads_is_not_awake_time() {
        // This thread and three busy ones on one CPU: the scheduler runs
        // each about a quarter of the time, so this thread is runnable
        // but waiting about three quarters of the wall time.
        let cpu = first_cpu();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let busy: Vec<_> = (0..3)
            .map(|_| {
                let stop = stop.clone();
                std::thread::spawn(move || {
                    pin(cpu);
                    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                        std::hint::spin_loop();
                    }
                })
            })
            .collect();
        let main = std::thread::spawn(move || {
            pin(cpu);
            let c = AwakeClock::new();
            assert!(
                c.discounts_stalls(),
                "/proc/thread-self/schedstat unreadable"
            );
            let wall = Instant::now();
            let mut last = c.now_us();
            while wall.elapsed() < Duration::from_millis(400) {
                let now = c.now_us();
                assert!(now >= last, "backwards: {last} → {now}");
                last = now;
            }
            let awake = c.now_us();
            (awake, c.stalled(), wall.elapsed())
        });
        let (awake, stalled, wall) = main.join().unwrap();
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        for b in busy {
            b.join().unwrap();
        }
        let (awake_s, wall_s) = (awake as f64 / 1e6, wall.as_secs_f64());
        assert!(
            awake_s <= 0.6 * wall_s,
            "awake {awake_s} s of {wall_s} s wall (stalled {stalled:?})"
        );
        assert!(stalled.as_secs_f64() >= 0.3 * wall_s, "stalled {stalled:?}");
        // The two readings are up to a refresh apart.
        assert!(awake_s + stalled.as_secs_f64() <= wall_s + 2e-3);
    }
}
