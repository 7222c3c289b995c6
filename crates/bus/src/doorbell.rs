//! A doorbell beside an iceoryx2 publish-subscribe service: one futex word
//! per receiver in a small shared-memory file of the mission, so that a
//! sender wakes a receiver only when that receiver sleeps *and* has got
//! all the envelopes it said it needs.
//!
//! iceoryx2's event service (`ipc::Service`) wakes a listener by one Unix
//! datagram per listener and notification: `n − 1` `sendto`s per envelope,
//! and a listener woken for each envelope of a round although it cannot
//! finish the round before the last one. Profiled at n = 6
//! (BENCHMARKS.md, 2026-12-24), the notifications, draining their
//! datagrams and the wake-ups were most of the swarm bus's CPU. Its
//! semaphore event would skip the system call for a receiver that is not
//! sleeping, but its timed wait on the monotonic clock polls with
//! `nanosleep`.
//!
//! # Protocol
//!
//! Slot `r` (the receiving agent's id) holds three 32-bit counters:
//! `seq`, the number of rings so far (the futex word); `want`, the `seq`
//! the sleeper needs; `sleepers`, how many wait on it now.
//!
//! * **Ring** (after the sample is published): `new = ++seq`; if
//!   `sleepers > 0` and `new − want ≥ 0` (wrapping), `futex_wake`.
//! * **Wait** for `k` rings after a mark `m` (the `seq` read *before* the
//!   receiver last looked at its subscribers): `want = m + k`,
//!   `sleepers += 1`, then while `seq − m < k`: `futex_wait(seq, seen)`;
//!   then `sleepers −= 1`.
//!
//! All operations are sequentially consistent, so either the ringer sees
//! the sleeper (and wakes it once `want` is reached) or the sleeper sees
//! the ring before it sleeps; `futex_wait` itself returns at once when
//! `seq` moved since it was read. A receiver therefore never sleeps past
//! its `k`-th ring after the mark, nor past its timeout. With `k = 1` it
//! wakes for every envelope, as with iceoryx2's listener; a consensus
//! round passes the number of neighbours it still waits for
//! ([`consensus::Link::recv_awaiting`]), a lower bound on the envelopes it
//! needs, so it sleeps through the ones before.
//!
//! Used by the swarm bus and the beacons (each waits for a known number
//! of peers). The file is `/dev/shm/<mission file prefix>doorbell.<service>`, so it
//! is listed and removed with the mission's iceoryx2 files
//! ([`crate::mission_files`], [`crate::remove_mission_files`]). A
//! process killed while it slept leaves `sleepers` raised: ringers then
//! make a needless `futex_wake` for that slot until its owner opens it
//! again, which resets it.

use std::ffi::CString;
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering::SeqCst};
use std::time::{Duration, Instant};

use crate::error::{OpenError, RecvError};
use crate::mission::MissionId;

/// Bytes per slot: one cache line, so that rings of different receivers
/// do not contend.
const SLOT_BYTES: usize = 64;

#[repr(C)]
struct Slot {
    seq: AtomicU32,
    want: AtomicU32,
    sleepers: AtomicU32,
}

/// A mapped doorbell file of one service: `slots` receivers.
#[derive(Debug)]
pub(crate) struct Doorbell {
    base: *mut u8,
    slots: usize,
    path: String,
}

// SAFETY: the mapping is shared memory accessed only through atomics.
unsafe impl Send for Doorbell {}
// SAFETY: as above.
unsafe impl Sync for Doorbell {}

impl Doorbell {
    /// Opens (creating it if needed) the doorbell of `service` in
    /// `mission`, with room for `slots` receivers. Every process must use
    /// the same `slots` (the settings' participants): a file found smaller
    /// is grown (zero-filled), never shrunk.
    pub(crate) fn open(
        mission: &MissionId,
        service: &str,
        slots: usize,
    ) -> Result<Arc<Self>, OpenError> {
        let path = format!("/{}doorbell.{service}", mission.file_prefix());
        let fail = |what: &str| OpenError::Doorbell {
            path: path.clone(),
            reason: format!("{what}: {}", std::io::Error::last_os_error()),
        };
        let cpath = CString::new(path.clone()).map_err(|_| OpenError::Doorbell {
            path: path.clone(),
            reason: "NUL in the name".into(),
        })?;
        let len = slots.max(1) * SLOT_BYTES;
        // SAFETY: a valid C string; the descriptor is closed below.
        let fd = unsafe { libc::shm_open(cpath.as_ptr(), libc::O_CREAT | libc::O_RDWR, 0o600) };
        if fd < 0 {
            return Err(fail("shm_open"));
        }
        let close = |e| {
            // SAFETY: fd is open and ours.
            unsafe { libc::close(fd) };
            e
        };
        // SAFETY: fstat into a zeroed struct on an open descriptor.
        let mut st: libc::stat = unsafe { std::mem::zeroed() };
        if unsafe { libc::fstat(fd, &mut st) } != 0 {
            return Err(close(fail("fstat")));
        }
        if (st.st_size as usize) < len
            // SAFETY: grows the file; shared memory is zero-filled.
            && unsafe { libc::ftruncate(fd, len as libc::off_t) } != 0
        {
            return Err(close(fail("ftruncate")));
        }
        // SAFETY: maps `len` bytes of the file, shared between processes.
        let base = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                len,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                fd,
                0,
            )
        };
        let mapped = base != libc::MAP_FAILED;
        let err = (!mapped).then(|| fail("mmap"));
        // SAFETY: the mapping keeps the memory; the descriptor is not needed.
        unsafe { libc::close(fd) };
        if let Some(e) = err {
            return Err(e);
        }
        Ok(Arc::new(Self {
            base: base.cast(),
            slots: slots.max(1),
            path,
        }))
    }

    fn slot(&self, r: usize) -> &Slot {
        assert!(r < self.slots, "doorbell slot {r} of {}", self.slots);
        // SAFETY: in bounds of the mapping, 64-byte aligned (page-aligned
        // base), and `Slot` is made of atomics only.
        unsafe { &*self.base.add(r * SLOT_BYTES).cast::<Slot>() }
    }

    /// Rings every slot but `except` (the sender's own): see the module
    /// docs. A system call only for a receiver that sleeps and has got
    /// what it waits for.
    pub(crate) fn ring_all(&self, except: Option<usize>) {
        for r in (0..self.slots).filter(|&r| Some(r) != except) {
            let s = self.slot(r);
            let new = s.seq.fetch_add(1, SeqCst).wrapping_add(1);
            if s.sleepers.load(SeqCst) != 0 && reached(new, s.want.load(SeqCst)) {
                futex_wake(&s.seq);
            }
        }
    }

    /// A receiver's handle on slot `r`.
    pub(crate) fn receiver(self: &Arc<Self>, r: usize) -> Result<Bell, OpenError> {
        if r >= self.slots {
            return Err(OpenError::Doorbell {
                path: self.path.clone(),
                reason: format!("slot {r} but the doorbell has {}", self.slots),
            });
        }
        self.slot(r).sleepers.store(0, SeqCst);
        Ok(Bell {
            bell: Arc::clone(self),
            slot: r,
        })
    }
}

impl Drop for Doorbell {
    fn drop(&mut self) {
        // SAFETY: unmaps exactly what `open` mapped.
        unsafe { libc::munmap(self.base.cast(), self.slots * SLOT_BYTES) };
    }
}

/// `seq` has reached `want` (wrapping: within 2³¹ rings).
fn reached(seq: u32, want: u32) -> bool {
    (seq.wrapping_sub(want) as i32) >= 0
}

/// One receiver's slot of a [`Doorbell`].
#[derive(Debug)]
pub(crate) struct Bell {
    bell: Arc<Doorbell>,
    slot: usize,
}

impl Bell {
    /// The ring count now; read it before looking for samples, and wait
    /// from it.
    pub(crate) fn mark(&self) -> u32 {
        self.bell.slot(self.slot).seq.load(SeqCst)
    }

    /// Sleeps until `k ≥ 1` rings after `mark` or `timeout` (`None`: no
    /// limit); a signal ends the wait early (the caller looks again).
    pub(crate) fn wait(
        &self,
        mark: u32,
        k: u32,
        timeout: Option<Duration>,
    ) -> Result<(), RecvError> {
        let k = k.max(1);
        let s = self.bell.slot(self.slot);
        let deadline = timeout.and_then(|t| Instant::now().checked_add(t));
        s.want.store(mark.wrapping_add(k), SeqCst);
        s.sleepers.fetch_add(1, SeqCst);
        let result = loop {
            let seen = s.seq.load(SeqCst);
            if seen.wrapping_sub(mark) >= k {
                break Ok(());
            }
            // Without a limit (or one beyond the clock's range) the wait
            // is one of at most a second: a futex wait without a timeout
            // is restarted after a signal handler (SA_RESTART), one with a
            // timeout ends with EINTR, as `ppoll` does.
            let left = match deadline {
                None => NO_LIMIT_SLICE,
                Some(d) => match d.checked_duration_since(Instant::now()) {
                    Some(l) if !l.is_zero() => l,
                    _ => break Ok(()),
                },
            };
            match futex_wait(&s.seq, seen, left) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => break Ok(()),
                Err(e) => break Err(RecvError::Wait(format!("futex wait: {e}"))),
            }
        };
        s.sleepers.fetch_sub(1, SeqCst);
        result
    }
}

/// The longest single futex wait of a wait without a limit.
const NO_LIMIT_SLICE: Duration = Duration::from_secs(1);

/// `FUTEX_WAIT` on a shared word: returns when woken, when `*word !=
/// seen` (EAGAIN) or after `timeout` (ETIMEDOUT), all `Ok`; a signal
/// handler's interruption is `Err(Interrupted)`.
fn futex_wait(word: &AtomicU32, seen: u32, timeout: Duration) -> std::io::Result<()> {
    let ts = libc::timespec {
        tv_sec: timeout.as_secs().min(i32::MAX as u64) as libc::time_t,
        tv_nsec: libc::c_long::from(timeout.subsec_nanos() as i32),
    };
    let tsp: *const libc::timespec = &ts;
    // SAFETY: a valid, aligned futex word in shared memory; a valid
    // timespec.
    let r = unsafe {
        libc::syscall(
            libc::SYS_futex,
            word.as_ptr(),
            libc::FUTEX_WAIT,
            seen,
            tsp,
            std::ptr::null::<u32>(),
            0u32,
        )
    };
    if r == 0 {
        return Ok(());
    }
    let e = std::io::Error::last_os_error();
    match e.raw_os_error() {
        Some(libc::EAGAIN) | Some(libc::ETIMEDOUT) => Ok(()),
        _ => Err(e),
    }
}

/// `FUTEX_WAKE` of every waiter on a shared word.
fn futex_wake(word: &AtomicU32) {
    // SAFETY: a valid, aligned futex word in shared memory.
    unsafe {
        libc::syscall(
            libc::SYS_futex,
            word.as_ptr(),
            libc::FUTEX_WAKE,
            i32::MAX,
            std::ptr::null::<libc::timespec>(),
            std::ptr::null::<u32>(),
            0u32,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicBool;

    fn mission(name: &str) -> MissionId {
        MissionId::new(&format!("bell-{name}-{}", std::process::id())).unwrap()
    }

    fn remove(m: &MissionId) {
        let p = format!("/dev/shm/{}doorbell.t", m.file_prefix());
        std::fs::remove_file(p).unwrap();
    }

    #[test]
    fn wraps_compare_as_counts() {
        assert!(reached(5, 5));
        assert!(reached(6, 5));
        assert!(!reached(4, 5));
        assert!(reached(2, u32::MAX - 1)); // wrapped past
        assert!(!reached(u32::MAX, 2));
    }

    #[test]
    fn a_wait_ends_at_its_kth_ring_not_before() {
        let m = mission("kth");
        let a = Doorbell::open(&m, "t", 4).unwrap();
        let b = Doorbell::open(&m, "t", 4).unwrap(); // a second mapping
        let rx = a.receiver(2).unwrap();
        let mark = rx.mark();
        // Two rings of three arrive before the wait: it must still sleep
        // until the timeout.
        b.ring_all(Some(0));
        b.ring_all(Some(0));
        let t = Instant::now();
        rx.wait(mark, 3, Some(Duration::from_millis(50))).unwrap();
        assert!(t.elapsed() >= Duration::from_millis(50), "woke early");
        assert_eq!(rx.mark().wrapping_sub(mark), 2);
        // The slot excluded is not rung.
        let own = a.receiver(0).unwrap();
        let m0 = own.mark();
        b.ring_all(Some(0));
        assert_eq!(own.mark(), m0);
        // The third ring ends the wait at once (it came before the wait).
        rx.wait(mark, 3, None).unwrap();
        drop((a, b, rx, own));
        remove(&m);
    }

    #[test]
    fn a_sleeper_is_woken_by_the_ring_it_needs_from_another_thread() {
        let m = mission("wake");
        let bell = Doorbell::open(&m, "t", 2).unwrap();
        let rx = bell.receiver(1).unwrap();
        let ringer = Doorbell::open(&m, "t", 2).unwrap();
        for k in [1u32, 4] {
            let mark = rx.mark();
            let done = Arc::new(AtomicBool::new(false));
            let (r, d) = (Arc::clone(&ringer), Arc::clone(&done));
            let h = std::thread::spawn(move || {
                for _ in 1..k {
                    r.ring_all(Some(0));
                }
                // The last ring only once the receiver sleeps (or is about
                // to): a lost wake-up would leave it asleep for the whole
                // minute below.
                while r.slot(1).sleepers.load(SeqCst) == 0 {
                    std::thread::yield_now();
                }
                r.ring_all(Some(0));
                while !d.load(SeqCst) {
                    std::thread::yield_now();
                }
            });
            let t = Instant::now();
            rx.wait(mark, k, Some(Duration::from_secs(60))).unwrap();
            done.store(true, SeqCst);
            h.join().unwrap();
            assert!(rx.mark().wrapping_sub(mark) >= k);
            assert!(
                t.elapsed() < Duration::from_secs(30),
                "slept to the timeout"
            );
        }
        drop((bell, rx, ringer));
        remove(&m);
    }

    #[test]
    fn no_wake_up_is_lost_in_many_rounds_of_racing_ringers() {
        // Rounds as a consensus round has them: four ringers (separate
        // mappings, as separate processes have) ring once each, the
        // receiver waits for all four (and in every other round for the
        // first two only) from a mark read before the round. A lost
        // wake-up would leave it asleep for the 10 s timeout.
        use std::sync::Barrier;
        let m = mission("race");
        let rx_bell = Doorbell::open(&m, "t", 6).unwrap();
        let rx = rx_bell.receiver(5).unwrap();
        let ringers = 4;
        let rounds = 3000;
        let start = Arc::new(Barrier::new(ringers + 1));
        let hs: Vec<_> = (0..ringers)
            .map(|i| {
                let bell = Doorbell::open(&m, "t", 6).unwrap();
                let start = Arc::clone(&start);
                std::thread::spawn(move || {
                    for r in 0..rounds {
                        start.wait();
                        if (r + i) % 3 == 0 {
                            std::thread::yield_now();
                        }
                        bell.ring_all(Some(i));
                    }
                })
            })
            .collect();
        let mut slowest = Duration::ZERO;
        for r in 0..rounds {
            let mark = rx.mark();
            start.wait();
            let k = if r % 2 == 0 { 4 } else { 2 };
            let t = Instant::now();
            rx.wait(mark, k, Some(Duration::from_secs(10))).unwrap();
            slowest = slowest.max(t.elapsed());
            assert!(rx.mark().wrapping_sub(mark) >= k, "round {r}: woke early");
            // The rest of the round's rings before the next mark.
            while rx.mark().wrapping_sub(mark) < 4 {
                std::thread::yield_now();
            }
        }
        for h in hs {
            h.join().unwrap();
        }
        assert!(
            slowest < Duration::from_secs(5),
            "a wait lasted {slowest:?}"
        );
        drop((rx_bell, rx));
        remove(&m);
    }

    #[test]
    fn a_signal_handler_ends_a_wait_early() {
        use std::os::unix::thread::JoinHandleExt;
        // A handler installed as the agents install theirs (signal-hook:
        // SA_RESTART), and a wait without a limit that only the signal
        // ends (a futex wait without a timeout would be restarted).
        let flag = Arc::new(AtomicBool::new(false));
        signal_hook::flag::register(libc::SIGUSR2, Arc::clone(&flag)).unwrap();
        let m = mission("signal");
        let bell = Doorbell::open(&m, "t", 1).unwrap();
        let rx = bell.receiver(0).unwrap();
        let h = std::thread::spawn(move || rx.wait(rx.mark(), 1, None).unwrap());
        while bell.slot(0).sleepers.load(SeqCst) == 0 {
            std::thread::yield_now();
        }
        // Signal until the waiter has returned (one may arrive just
        // before it enters the futex wait), for at most 30 s.
        let t = Instant::now();
        while !h.is_finished() && t.elapsed() < Duration::from_secs(30) {
            // SAFETY: the thread is alive (not joined yet).
            unsafe { libc::pthread_kill(h.as_pthread_t(), libc::SIGUSR2) };
            std::thread::sleep(Duration::from_millis(20));
        }
        assert!(h.is_finished(), "the wait outlived 30 s of signals");
        h.join().unwrap();
        assert!(flag.load(SeqCst));
        drop(bell);
        remove(&m);
    }

    #[test]
    fn a_slot_outside_the_file_is_refused() {
        let m = mission("slot");
        let bell = Doorbell::open(&m, "t", 3).unwrap();
        assert!(bell.receiver(2).is_ok());
        assert!(matches!(bell.receiver(3), Err(OpenError::Doorbell { .. })));
        drop(bell);
        remove(&m);
    }
}
