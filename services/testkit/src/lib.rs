//! Helpers for the workspace's process-level tests (a dev-dependency only:
//! nothing in a production path links it).
//!
//! - [`unique_namespace`]: every test that touches shared memory uses its
//!   own namespace, so tests run in parallel without seeing each other.
//! - [`workspace_binary`]: the path of a binary of any workspace package,
//!   built first if it is missing or out of date, so `cargo test` of one
//!   package (or the README's test command on a fresh clone) finds the
//!   processes it starts.
//! - [`Child`]: a child process whose stdout lines are captured and which is
//!   stopped when the test ends early, so no process outlives its test.
//! - [`StallProbe`]: the moments the whole machine stood still (a virtual
//!   machine's vCPUs taken by its host), so a test that bounds a latency
//!   can tell them from a stall its processes caused.

#![forbid(unsafe_code)]

use mfnav_plumbing::{ChildProcess, SpawnOptions};
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// A namespace no other test (or test run) uses: `t<pid>-<n>-<nanos>-<tag>`.
pub fn unique_namespace(tag: &str) -> String {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    format!("t{}-{n}-{nanos}-{tag}", std::process::id())
}

/// The target directory and profile the running test executable was built
/// in (`target/<profile>/deps/<test>`).
fn target_profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test executable's path");
    exe.parent()
        .and_then(Path::parent)
        .expect("a test executable lives in target/<profile>/deps")
        .to_path_buf()
}

/// The binary `name` of a workspace package, next to the test's profile
/// directory. Built with cargo (once per test process, for the test's
/// profile) so that a test never runs a stale or missing binary: `cargo
/// test` builds only the binaries of the package under test. Set
/// `MFNAV_BIN_DIR` to use prebuilt binaries from another directory instead.
pub fn workspace_binary(name: &str) -> PathBuf {
    if let Some(dir) = std::env::var_os("MFNAV_BIN_DIR") {
        let path = PathBuf::from(dir).join(name);
        assert!(path.is_file(), "MFNAV_BIN_DIR has no {}", path.display());
        return path;
    }
    let profile_dir = target_profile_dir();
    static BUILT: Mutex<Option<HashSet<String>>> = Mutex::new(None);
    let mut built = BUILT.lock().unwrap_or_else(|e| e.into_inner());
    let built = built.get_or_insert_with(HashSet::new);
    if !built.contains(name) {
        build(name, &profile_dir);
        built.insert(name.to_string());
    }
    profile_dir.join(name)
}

/// `cargo build --bin name` for the profile of `profile_dir`, into the
/// target directory it belongs to.
fn build(name: &str, profile_dir: &Path) {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let target_dir = profile_dir.parent().expect("target/<profile>");
    let mut cmd = Command::new(cargo);
    // `--workspace`: the bin belongs to another package than this one.
    cmd.args(["build", "--workspace"])
        .arg("--bin")
        .arg(name)
        .arg("--target-dir")
        .arg(target_dir)
        .current_dir(env!("CARGO_MANIFEST_DIR"));
    match profile_dir.file_name().and_then(|p| p.to_str()) {
        Some("debug") | None => {}
        Some("release") => {
            cmd.arg("--release");
        }
        Some(other) => {
            cmd.args(["--profile", other]);
        }
    }
    if let Ok(extra) = std::env::var("CARGO_BUILD_ARGS") {
        cmd.args(extra.split_whitespace());
    }
    let status = cmd
        .status()
        .unwrap_or_else(|e| panic!("cannot run cargo to build {name}: {e}"));
    assert!(
        status.success(),
        "cargo build --bin {name} failed: {status}"
    );
}

/// A child process of a test: stdout captured line by line, stderr
/// inherited, stopped (SIGTERM, then SIGKILL) when dropped.
pub struct Child(ChildProcess);

impl Child {
    /// Starts `cmd`.
    pub fn spawn(name: &str, cmd: Command) -> std::io::Result<Child> {
        let options = SpawnOptions {
            capture_stdout: true,
            ..SpawnOptions::default()
        };
        ChildProcess::spawn(name, cmd, &options).map(Child)
    }
}

impl std::ops::Deref for Child {
    type Target = ChildProcess;
    fn deref(&self) -> &ChildProcess {
        &self.0
    }
}

impl std::ops::DerefMut for Child {
    fn deref_mut(&mut self) -> &mut ChildProcess {
        &mut self.0
    }
}

/// Watches for stalls of the whole machine from a thread of the test process.
///
/// The thread sleeps 1 ms at a time on the monotonic clock
/// ([`mfnav_plumbing::monotonic_ns`], the clock the processes stamp with) and
/// records every wake-up that comes later than `threshold`. The test process
/// shares nothing with the processes under test but the machine, so when it
/// too stood still, the machine did (on the 2-core VMs this project tests on,
/// the host takes both vCPUs for 20-100 ms a few times a minute, seen at
/// random moments of a test, whatever the processes do). A stall the
/// processes cause themselves (one blocking another over shared memory, a
/// lock) does not stop this thread, so a latency bound that leaves out only
/// the intervals that overlap a recorded stall still catches it.
pub struct StallProbe {
    stalls: Arc<Mutex<Vec<(u64, u64)>>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl StallProbe {
    /// Starts the watching thread; a wake-up later than `threshold` after
    /// the previous one is recorded as a stall.
    pub fn start(threshold: Duration) -> Self {
        let stalls = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let threshold_ns = threshold.as_nanos() as u64;
        let thread = {
            let (stalls, stop) = (stalls.clone(), stop.clone());
            std::thread::Builder::new()
                .name("stall-probe".into())
                .spawn(move || {
                    let mut last = mfnav_plumbing::monotonic_ns();
                    while !stop.load(Ordering::Relaxed) {
                        std::thread::sleep(Duration::from_millis(1));
                        let now = mfnav_plumbing::monotonic_ns();
                        record_if_late(&stalls, last, now, threshold_ns);
                        last = now;
                    }
                })
                .expect("a thread for the stall probe")
        };
        StallProbe {
            stalls,
            stop,
            thread: Some(thread),
        }
    }

    /// The stalls seen so far, as `[from, to)` intervals of monotonic ns.
    pub fn stalls(&self) -> Vec<(u64, u64)> {
        self.stalls.lock().unwrap().clone()
    }

    /// Whether the interval `[from_ns, to_ns]` overlaps a stall seen so far.
    pub fn overlaps(&self, from_ns: u64, to_ns: u64) -> bool {
        self.stalls
            .lock()
            .unwrap()
            .iter()
            .any(|&(a, b)| a <= to_ns && from_ns <= b)
    }
}

/// Records `[last, now)` as a stall when the wake-up came later than the
/// threshold.
fn record_if_late(stalls: &Mutex<Vec<(u64, u64)>>, last: u64, now: u64, threshold_ns: u64) {
    if now.saturating_sub(last) > threshold_ns {
        stalls.lock().unwrap().push((last, now));
    }
}

impl Drop for StallProbe {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_late_wake_up_is_a_stall_and_the_intervals_overlapping_it_are_found() {
        // The threshold is far above anything a test machine does, so the
        // thread itself records nothing; the stall is recorded by hand.
        let probe = StallProbe::start(Duration::from_secs(5));
        std::thread::sleep(Duration::from_millis(20));
        assert!(probe.stalls().is_empty(), "{:?}", probe.stalls());
        record_if_late(&probe.stalls, 1_000, 1_900, 1_000);
        assert!(probe.stalls().is_empty(), "900 ns is under the threshold");
        record_if_late(&probe.stalls, 1_000, 2_000, 999);
        assert_eq!(probe.stalls(), vec![(1_000, 2_000)]);
        assert!(probe.overlaps(500, 1_000));
        assert!(probe.overlaps(1_500, 1_600));
        assert!(probe.overlaps(1_900, 5_000));
        assert!(!probe.overlaps(2_001, 5_000));
        assert!(!probe.overlaps(0, 999));
    }
}
