//! Which thread takes SIGINT and SIGTERM.
//!
//! The kernel hands a process-directed signal to any thread that does not
//! block it. iceoryx2's handler only records the signal, and the thread it
//! ran on is the one whose wait is interrupted; [`crate::WaitLoop`] also
//! looks at the record on a slow tick, so a signal taken by another thread
//! (a library's worker) still ends the loop, within that tick.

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
