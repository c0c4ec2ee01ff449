//! A Linux `timerfd` the iceoryx2 `WaitSet` can wait on, and the monotonic
//! clock it runs on.
//!
//! The `WaitSet`'s own intervals and timeouts go through `epoll_wait`, whose
//! timeout is whole milliseconds (iceoryx2 rounds up): a 40 Hz simulation
//! clock ticked up to a millisecond late, and a predictive wake-up could not
//! aim at a moment 50 us before a sample. A timerfd expires on a nanosecond
//! deadline (an hrtimer without timer slack) and wakes the same epoll.

use crate::PlumbingError;
use iceoryx2_bb_posix::file_descriptor::{FileDescriptor, FileDescriptorBased};
use iceoryx2_bb_posix::file_descriptor_set::SynchronousMultiplexing;
use std::time::Duration;

/// `CLOCK_MONOTONIC` in nanoseconds: the clock of the loop's timerfd deadlines,
/// of `std::time::Instant` on Linux, and of the bench's stamps.
#[allow(unsafe_code)]
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always
    // exists on Linux, so the call cannot fail.
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// A non-blocking `CLOCK_MONOTONIC` timerfd, closed on drop.
#[derive(Debug)]
pub(crate) struct TimerFd {
    fd: FileDescriptor,
}

fn timespec(ns: u64) -> libc::timespec {
    libc::timespec {
        tv_sec: (ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (ns % 1_000_000_000) as libc::c_long,
    }
}

impl TimerFd {
    /// A disarmed timer.
    #[allow(unsafe_code)]
    pub(crate) fn new() -> Result<Self, PlumbingError> {
        // SAFETY: plain syscall with constant flags; the result is checked.
        let raw = unsafe {
            libc::timerfd_create(
                libc::CLOCK_MONOTONIC,
                libc::TFD_NONBLOCK | libc::TFD_CLOEXEC,
            )
        };
        let fd = FileDescriptor::new(raw).ok_or_else(|| {
            PlumbingError::Wait(format!(
                "timerfd_create failed: {}",
                std::io::Error::last_os_error()
            ))
        })?;
        Ok(Self { fd })
    }

    #[allow(unsafe_code)]
    fn settime(&self, flags: i32, first_ns: u64, interval_ns: u64) -> Result<(), PlumbingError> {
        let spec = libc::itimerspec {
            it_interval: timespec(interval_ns),
            it_value: timespec(first_ns),
        };
        // SAFETY: the descriptor is a timerfd owned by `self`; `spec` is a
        // valid itimerspec and the old value is not asked for.
        let rc = unsafe {
            libc::timerfd_settime(self.fd.native_handle(), flags, &spec, std::ptr::null_mut())
        };
        if rc != 0 {
            return Err(PlumbingError::Wait(format!(
                "timerfd_settime failed: {}",
                std::io::Error::last_os_error()
            )));
        }
        Ok(())
    }

    /// Expires every `period`, the first time one period from now.
    pub(crate) fn arm_periodic(&self, period: Duration) -> Result<(), PlumbingError> {
        // A zero it_value would disarm the timer.
        let ns = (period.as_nanos() as u64).max(1);
        self.settime(0, ns, ns)
    }

    /// Expires once at the monotonic time `at_ns` (at once if it is past).
    pub(crate) fn arm_at(&self, at_ns: u64) -> Result<(), PlumbingError> {
        self.settime(libc::TFD_TIMER_ABSTIME, at_ns.max(1), 0)
    }

    /// Stops the timer.
    pub(crate) fn disarm(&self) -> Result<(), PlumbingError> {
        self.settime(0, 0, 0)
    }

    /// Consumes the expirations since the last call (0 if none).
    #[allow(unsafe_code)]
    pub(crate) fn clear(&self) -> u64 {
        let mut count = 0u64;
        // SAFETY: reads 8 bytes into a u64 from a non-blocking timerfd owned
        // by `self`; EAGAIN (nothing expired) leaves `count` at 0.
        let n = unsafe {
            libc::read(
                self.fd.native_handle(),
                (&mut count as *mut u64).cast(),
                std::mem::size_of::<u64>(),
            )
        };
        if n == 8 { count } else { 0 }
    }
}

impl FileDescriptorBased for TimerFd {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.fd
    }
}

impl SynchronousMultiplexing for TimerFd {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_one_shot_timer_expires_after_its_deadline_and_not_before() {
        let t = TimerFd::new().unwrap();
        let start = monotonic_ns();
        t.arm_at(start + 2_000_000).unwrap();
        assert_eq!(t.clear(), 0, "expired before its deadline");
        while t.clear() == 0 {
            assert!(monotonic_ns() - start < 1_000_000_000, "never expired");
            std::hint::spin_loop();
        }
        assert!(monotonic_ns() - start >= 2_000_000);
        t.disarm().unwrap();
    }
}
