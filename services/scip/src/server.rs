//! Thin servers around [`UrgEmulator`]: a TCP listener (one client at a
//! time, like the UTM-30LX-EW) and a pseudo-terminal (like the USB
//! UTM-30LX at /dev/ttyACM*), each driven by one thread that paces the scans
//! from the emulator's own schedule ([`UrgEmulator::next_wake`]).
//!
//! Host time for the emulator is seconds since an `epoch` given at start;
//! give the same epoch to [`crate::UrgClient::with_epoch`] to compare the
//! client's host stamps with the emulator's clock.

use std::fs::File;
use std::io::{self, ErrorKind, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::os::fd::AsFd;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::emulator::{Fault, UrgEmulator};
use crate::sys;

/// The longest the server thread waits before looking at the stop flag.
const MAX_WAIT: Duration = Duration::from_millis(20);

/// Shared access to a running emulator.
#[derive(Clone)]
pub struct EmulatorHandle {
    emulator: Arc<Mutex<UrgEmulator>>,
    epoch: Instant,
}

impl EmulatorHandle {
    fn new(emulator: UrgEmulator, epoch: Instant) -> EmulatorHandle {
        EmulatorHandle {
            emulator: Arc::new(Mutex::new(emulator)),
            epoch,
        }
    }

    /// The host time origin.
    pub fn epoch(&self) -> Instant {
        self.epoch
    }

    /// The current host time, s since the epoch.
    pub fn now(&self) -> f64 {
        self.epoch.elapsed().as_secs_f64()
    }

    /// Locks the emulator (a poisoned lock is recovered: the emulator's
    /// state stays consistent between calls).
    pub fn lock(&self) -> MutexGuard<'_, UrgEmulator> {
        self.emulator.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Injects a fault now.
    pub fn inject(&self, fault: Fault) {
        let now = self.now();
        self.lock().inject(fault, now);
    }
}

/// Serves an emulator over TCP; stops when dropped.
pub struct TcpEmulatorServer {
    addr: SocketAddr,
    handle: EmulatorHandle,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl TcpEmulatorServer {
    /// Listens on `bind` (e.g. `127.0.0.1:0`) and serves `emulator`, host
    /// time counted from `epoch`.
    pub fn spawn(
        emulator: UrgEmulator,
        bind: SocketAddr,
        epoch: Instant,
    ) -> io::Result<TcpEmulatorServer> {
        let listener = TcpListener::bind(bind)?;
        let addr = listener.local_addr()?;
        let handle = EmulatorHandle::new(emulator, epoch);
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let handle = handle.clone();
            let stop = stop.clone();
            std::thread::Builder::new()
                .name("urg-emulator-tcp".into())
                .spawn(move || {
                    for stream in listener.incoming() {
                        if stop.load(Ordering::SeqCst) {
                            break;
                        }
                        if let Ok(stream) = stream {
                            serve_tcp(stream, &handle, &stop);
                        }
                    }
                })?
        };
        Ok(TcpEmulatorServer {
            addr,
            handle,
            stop,
            thread: Some(thread),
        })
    }

    /// The address listened on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The emulator.
    pub fn emulator(&self) -> &EmulatorHandle {
        &self.handle
    }

    /// Stops the server thread and waits for it.
    pub fn shutdown(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        // Wake a blocking accept.
        let _ = TcpStream::connect_timeout(&self.addr, Duration::from_millis(200));
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for TcpEmulatorServer {
    fn drop(&mut self) {
        self.shutdown();
    }
}

fn wait_for(handle: &EmulatorHandle) -> Duration {
    let now = handle.now();
    let wake = handle.lock().next_wake();
    match wake {
        Some(w) if w > now => Duration::from_secs_f64(w - now).min(MAX_WAIT),
        // Due already: at once (the floor below).
        Some(_) => Duration::ZERO,
        None => MAX_WAIT,
    }
    .max(Duration::from_micros(50))
}

/// Runs the emulator for one TCP client until it leaves, a fault drops it,
/// or the server stops.
fn serve_tcp(mut stream: TcpStream, handle: &EmulatorHandle, stop: &AtomicBool) {
    handle.lock().connection_reset();
    let _ = stream.set_nodelay(true);
    let _ = stream.set_write_timeout(Some(Duration::from_secs(1)));
    let mut buf = [0u8; 1024];
    while !stop.load(Ordering::SeqCst) {
        let (out, drop) = {
            let now = handle.now();
            let mut e = handle.lock();
            e.poll(now);
            (e.take_output(), e.take_drop_request())
        };
        if drop {
            let _ = stream.shutdown(Shutdown::Both);
            break;
        }
        if !out.is_empty() && stream.write_all(&out).is_err() {
            break;
        }
        // Not the socket's read timeout: see `sys::wait_readable`.
        match sys::wait_readable(stream.as_fd(), Some(wait_for(handle))) {
            Ok(true) => {}
            Ok(false) => continue,
            Err(_) => break,
        }
        match stream.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => {
                let now = handle.now();
                handle.lock().receive(&buf[..n], now);
            }
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(_) => break,
        }
    }
    handle.lock().connection_reset();
}

/// Writes what the non-blocking master takes; the rest is dropped. `false`
/// on a real error.
fn write_some(master: &mut File, mut out: &[u8]) -> bool {
    while !out.is_empty() {
        match master.write(out) {
            Ok(0) => return true,
            Ok(n) => out = &out[n..],
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) if e.kind() == ErrorKind::WouldBlock => return true,
            Err(_) => return false,
        }
    }
    true
}

/// Serves an emulator on a pseudo-terminal; stops when dropped.
pub struct PtyEmulatorServer {
    path: PathBuf,
    handle: EmulatorHandle,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl PtyEmulatorServer {
    /// Creates a pseudo-terminal and serves `emulator` on its master side;
    /// clients open [`PtyEmulatorServer::path`] as a serial device.
    pub fn spawn(emulator: UrgEmulator, epoch: Instant) -> io::Result<PtyEmulatorServer> {
        let (master, path) = sys::open_pty()?;
        // Keep one slave descriptor open for the server's lifetime: the
        // master then never sees a hang-up between client sessions, and the
        // line is in raw mode before any client opens it.
        let slave = File::options().read(true).write(true).open(&path)?;
        sys::set_raw(slave.as_fd())?;
        // Non-blocking: output nobody reads is dropped (as a serial line
        // would lose it) instead of blocking the thread.
        sys::set_nonblocking(master.as_fd())?;
        let mut master = File::from(master);
        let handle = EmulatorHandle::new(emulator, epoch);
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let handle = handle.clone();
            let stop = stop.clone();
            std::thread::Builder::new()
                .name("urg-emulator-pty".into())
                .spawn(move || {
                    let _slave = slave;
                    let mut buf = [0u8; 1024];
                    while !stop.load(Ordering::SeqCst) {
                        let out = {
                            let now = handle.now();
                            let mut e = handle.lock();
                            e.poll(now);
                            // A serial line cannot be dropped.
                            let _ = e.take_drop_request();
                            e.take_output()
                        };
                        if !out.is_empty() && !write_some(&mut master, &out) {
                            break;
                        }
                        match sys::wait_readable(master.as_fd(), Some(wait_for(&handle))) {
                            Ok(true) => match master.read(&mut buf) {
                                Ok(0) => break,
                                Ok(n) => {
                                    let now = handle.now();
                                    handle.lock().receive(&buf[..n], now);
                                }
                                Err(e)
                                    if matches!(
                                        e.kind(),
                                        ErrorKind::Interrupted | ErrorKind::WouldBlock
                                    ) => {}
                                Err(_) => break,
                            },
                            Ok(false) => {}
                            Err(_) => break,
                        }
                    }
                })?
        };
        Ok(PtyEmulatorServer {
            path,
            handle,
            stop,
            thread: Some(thread),
        })
    }

    /// The slave device to open as a serial port.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The emulator.
    pub fn emulator(&self) -> &EmulatorHandle {
        &self.handle
    }

    /// Stops the server thread and waits for it.
    pub fn shutdown(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for PtyEmulatorServer {
    fn drop(&mut self) {
        self.shutdown();
    }
}
