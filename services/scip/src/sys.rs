//! The crate's only unsafe code: termios raw mode, `poll`, and pseudo-terminal
//! creation, through `libc`.
//!
//! Every function takes or returns owned/borrowed descriptors from `std`, so
//! the rest of the crate stays safe code.
#![allow(unsafe_code)]

use std::ffi::CStr;
use std::io;
use std::os::fd::{AsRawFd, BorrowedFd, FromRawFd, OwnedFd};
use std::path::PathBuf;
use std::time::Duration;

fn check(ret: libc::c_int) -> io::Result<libc::c_int> {
    if ret < 0 {
        Err(io::Error::last_os_error())
    } else {
        Ok(ret)
    }
}

/// Puts a terminal into raw mode (`cfmakeraw`: no echo, no line editing, no
/// character translation, 8 data bits), with reads returning as soon as one
/// byte is there, and discards whatever was queued in both directions.
pub fn set_raw(fd: BorrowedFd<'_>) -> io::Result<()> {
    let raw = fd.as_raw_fd();
    // SAFETY: `termios` is a plain C struct for which all-zero bytes are a
    // valid value; tcgetattr overwrites it completely on success.
    let mut tio: libc::termios = unsafe { std::mem::zeroed() };
    // SAFETY: `raw` is an open descriptor borrowed for the duration of the
    // call and `tio` is a valid, writable termios.
    check(unsafe { libc::tcgetattr(raw, &mut tio) })?;
    // SAFETY: `tio` is a valid termios obtained from tcgetattr.
    unsafe { libc::cfmakeraw(&mut tio) };
    tio.c_cflag |= libc::CLOCAL | libc::CREAD;
    tio.c_cc[libc::VMIN] = 1;
    tio.c_cc[libc::VTIME] = 0;
    // SAFETY: as above; `tio` is fully initialised.
    check(unsafe { libc::tcsetattr(raw, libc::TCSANOW, &tio) })?;
    // SAFETY: `raw` is an open terminal descriptor.
    check(unsafe { libc::tcflush(raw, libc::TCIOFLUSH) })?;
    Ok(())
}

/// Waits until `fd` is readable (or hung up: a read then reports it) or the
/// timeout passes; `Ok(false)` on timeout. `None` waits without limit.
///
/// `ppoll` takes the timeout in nanoseconds (a high-resolution timer), so
/// an emulated sensor that waits for its next scan sends it on time, not
/// on the next millisecond or scheduler tick (`poll`'s milliseconds and a
/// socket's `SO_RCVTIMEO` jiffies would shift every scan by a varying
/// fraction of that, which a driver's clock filter then sees as jitter).
pub fn wait_readable(fd: BorrowedFd<'_>, timeout: Option<Duration>) -> io::Result<bool> {
    let ts = timeout.map(|t| libc::timespec {
        tv_sec: t.as_secs().min(libc::time_t::MAX as u64) as libc::time_t,
        tv_nsec: t.subsec_nanos() as libc::c_long,
    });
    let ts_ptr = ts
        .as_ref()
        .map_or(std::ptr::null(), |t| t as *const libc::timespec);
    let mut pfd = libc::pollfd {
        fd: fd.as_raw_fd(),
        events: libc::POLLIN,
        revents: 0,
    };
    loop {
        // SAFETY: `pfd` is one valid pollfd and the count passed is 1; the
        // descriptor is borrowed for the duration of the call; `ts_ptr` is
        // null or points to `ts`, alive for the call; a null signal mask
        // leaves the thread's mask as it is.
        let ret = unsafe { libc::ppoll(&mut pfd, 1, ts_ptr, std::ptr::null()) };
        if ret < 0 {
            let e = io::Error::last_os_error();
            if e.kind() == io::ErrorKind::Interrupted {
                continue;
            }
            return Err(e);
        }
        return Ok(ret > 0);
    }
}

/// Opens a new pseudo-terminal pair: the master descriptor and the path of
/// the slave device (`posix_openpt`, `grantpt`, `unlockpt`, `ptsname_r`).
pub fn open_pty() -> io::Result<(OwnedFd, PathBuf)> {
    // SAFETY: posix_openpt takes only flags and returns a new descriptor or
    // -1.
    let fd = check(unsafe { libc::posix_openpt(libc::O_RDWR | libc::O_NOCTTY | libc::O_CLOEXEC) })?;
    // SAFETY: `fd` was just returned by posix_openpt, is open, and is owned
    // by nothing else; OwnedFd takes over closing it.
    let master = unsafe { OwnedFd::from_raw_fd(fd) };
    // SAFETY: `master` is an open pty master descriptor.
    check(unsafe { libc::grantpt(master.as_raw_fd()) })?;
    // SAFETY: as above.
    check(unsafe { libc::unlockpt(master.as_raw_fd()) })?;
    let mut buf = [0 as libc::c_char; 128];
    // SAFETY: `buf` is writable for `buf.len()` bytes; ptsname_r writes a
    // NUL-terminated name into it or fails.
    let ret = unsafe { libc::ptsname_r(master.as_raw_fd(), buf.as_mut_ptr(), buf.len()) };
    if ret != 0 {
        return Err(io::Error::from_raw_os_error(ret));
    }
    // SAFETY: ptsname_r succeeded, so `buf` holds a NUL-terminated string.
    let name = unsafe { CStr::from_ptr(buf.as_ptr()) };
    let path = PathBuf::from(name.to_string_lossy().into_owned());
    Ok((master, path))
}

/// Makes reads and writes on `fd` return `WouldBlock` instead of blocking.
pub fn set_nonblocking(fd: BorrowedFd<'_>) -> io::Result<()> {
    let raw = fd.as_raw_fd();
    // SAFETY: F_GETFL on an open descriptor takes no pointer argument.
    let flags = check(unsafe { libc::fcntl(raw, libc::F_GETFL) })?;
    // SAFETY: F_SETFL with an integer flag set; no pointers involved.
    check(unsafe { libc::fcntl(raw, libc::F_SETFL, flags | libc::O_NONBLOCK) })?;
    Ok(())
}
