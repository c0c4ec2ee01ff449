//! Which thread takes SIGINT and SIGTERM.
//!
//! The kernel hands a process-directed signal to any thread that does not
//! block it. iceoryx2's handler only records the signal, and the thread it
//! ran on is the one whose wait is interrupted; [`crate::WaitLoop`] also
//! looks at the record on a slow tick, so a signal taken by another thread
//! (a library's worker) still ends the loop, within that tick.
//!
//! The handler is installed on first use; until then SIGINT and SIGTERM
//! have their default action and end the process at once, without
//! releasing its ports. [`crate::Stack::open`] installs it, so a process
//! that has its ports has the handler.

use iceoryx2_bb_posix::signal::{NonFatalFetchableSignal, SignalHandler};
use std::sync::atomic::{AtomicU8, Ordering};

/// A termination request found in the handler's record before a loop asked
/// for it: 0 none, 1 SIGINT, 2 SIGTERM.
static PENDING: AtomicU8 = AtomicU8::new(0);

/// Installs iceoryx2's SIGINT/SIGTERM handler now. A request it finds
/// already recorded is kept for the next [`crate::WaitLoop`].
pub fn install_termination_handler() {
    match SignalHandler::last_signal() {
        Some(NonFatalFetchableSignal::Interrupt) => PENDING.store(1, Ordering::SeqCst),
        Some(NonFatalFetchableSignal::Terminate) => PENDING.store(2, Ordering::SeqCst),
        _ => {}
    }
}

/// SIGINT or SIGTERM received since the last call (kept or recorded), if
/// any; other recorded signals are dropped.
pub(crate) fn take_termination() -> Option<NonFatalFetchableSignal> {
    match PENDING.swap(0, Ordering::SeqCst) {
        1 => Some(NonFatalFetchableSignal::Interrupt),
        2 => Some(NonFatalFetchableSignal::Terminate),
        _ => match SignalHandler::last_signal() {
            s @ Some(NonFatalFetchableSignal::Interrupt | NonFatalFetchableSignal::Terminate) => s,
            _ => None,
        },
    }
}

/// Runs `f` with SIGINT and SIGTERM blocked in this thread (threads started
/// in `f` inherit the mask), then restores the mask. A process that starts
/// a library's threads inside `f` keeps those signals for its own threads,
/// whose waits they then interrupt at once.
#[allow(unsafe_code)]
pub fn with_termination_signals_blocked<T>(f: impl FnOnce() -> T) -> T {
    // SAFETY: sigset_t is plain data, initialised by sigemptyset before use;
    // pthread_sigmask only changes this thread's signal mask, and the old
    // mask is put back unchanged.
    unsafe {
        let mut block: libc::sigset_t = std::mem::zeroed();
        let mut old: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut block);
        libc::sigaddset(&mut block, libc::SIGINT);
        libc::sigaddset(&mut block, libc::SIGTERM);
        libc::pthread_sigmask(libc::SIG_BLOCK, &block, &mut old);
        let result = f();
        libc::pthread_sigmask(libc::SIG_SETMASK, &old, std::ptr::null_mut());
        result
    }
}
