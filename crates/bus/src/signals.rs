//! SIGTERM / SIGINT set a flag that a process polls between waits, so
//! the process leaves through its normal exit path and iceoryx2 removes its
//! shared memory. SIGCONT sets another: a process that was stopped
//! (SIGSTOP) learns that it was, once it runs again.

use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);
static CONTINUED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

extern "C" fn on_continue(_: libc::c_int) {
    CONTINUED.store(true, Ordering::SeqCst);
}

/// Installs the handlers for SIGTERM, SIGINT and SIGCONT.
pub fn install() {
    // SAFETY: the handlers only store to atomics, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(
            libc::SIGCONT,
            on_continue as *const () as libc::sighandler_t,
        );
    }
}

/// True once the process was continued after a stop (SIGCONT).
pub fn continued() -> bool {
    CONTINUED.load(Ordering::SeqCst)
}

/// True once a termination signal arrived.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}
