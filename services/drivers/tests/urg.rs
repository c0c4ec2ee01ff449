//! `mfnav-urg-driver` against `mfnav-urg-sim`, both as real processes over
//! real shared memory (each test in its own namespace) and a real TCP
//! socket or pseudo-terminal. The test plays the simulator: it publishes
//! the ground truth (a robot standing still in the test world) and checks
//! the driver's `LaserScan`s against the LIDAR model ray-cast from that
//! pose, through the faults the emulator injects.

use ipc_types::{GroundTruth, LaserScan};
use mfnav_geom::Pose2;
use mfnav_plumbing::bridge::pose_to_msg;
use mfnav_plumbing::{ChildProcess, SpawnOptions, Stack};
use mfnav_sim::{Lidar, LidarProfile};
use mfnav_testkit::unique_namespace;
use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const DRIVER: &str = env!("CARGO_BIN_EXE_mfnav-urg-driver");
const EMULATOR: &str = env!("CARGO_BIN_EXE_mfnav-urg-sim");

fn map() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/worlds/test-loop/map.yaml")
}

const START: Pose2 = Pose2 {
    x: 0.0,
    y: 0.0,
    yaw: std::f64::consts::FRAC_PI_2,
};

/// The emulator, serving on a free TCP port or a pty; returns the process
/// and the `tcp ADDR` / `pty PATH` it printed.
fn emulator(ns: &str, serve: &[&str], faults: &[&str]) -> (ChildProcess, String) {
    let mut args: Vec<&str> = serve.to_vec();
    if !faults.is_empty() {
        args.extend(["--fault-every-s", "2"]);
        // Longer than the driver's 500 ms stall timeout: reported.
        args.extend(["--stall-s", "0.7"]);
    }
    let faults = faults.join(",");
    if !faults.is_empty() {
        args.extend(["--faults", &faults]);
    }
    emulator_with(ns, &args)
}

/// The emulator with these arguments besides the namespace and the map.
fn emulator_with(ns: &str, args: &[&str]) -> (ChildProcess, String) {
    let mut cmd = Command::new(EMULATOR);
    cmd.args(["--namespace", ns, "--map"]).arg(map()).args(args);
    let opts = SpawnOptions {
        capture_stdout: true,
        ..SpawnOptions::default()
    };
    let mut child = ChildProcess::spawn("urg-sim", cmd, &opts).expect("the emulator starts");
    let line = child
        .wait_for_line(Duration::from_secs(30), |l| {
            l.starts_with("tcp ") || l.starts_with("pty ")
        })
        .expect("the emulator says where it serves");
    let at = line.split_once(' ').unwrap().1.to_string();
    (child, at)
}

fn driver(ns: &str, connect: &[&str], log: &Path) -> ChildProcess {
    let mut cmd = Command::new(DRIVER);
    cmd.args(["--namespace", ns, "--clock-from", "ground-truth"])
        .args(["--mount", "0.45,0,0", "--range-max", "30"])
        .args(connect);
    let opts = SpawnOptions {
        stderr_to: Some(log.to_path_buf()),
        ..SpawnOptions::default()
    };
    ChildProcess::spawn("urg-driver", cmd, &opts).expect("the driver starts")
}

/// What the test saw.
struct Seen {
    /// Per scan: arrival since start, stamp (ns), fraction of beams that
    /// agree with the noise-free ray cast within 0.2 m.
    scans: Vec<(Duration, u64, f64)>,
}

/// Publishes the ground truth every 20 ms for `run` and collects the scans.
fn play(ns: &str, run: Duration) -> Seen {
    let stack = Stack::open(ns, "test-sim").unwrap();
    let truth = stack.publisher::<GroundTruth>().unwrap();
    let scans = stack.subscriber::<LaserScan>().unwrap();
    let grid = mfnav_world::load_map(map()).unwrap();
    let profile = LidarProfile {
        range_sigma: 0.0,
        ..LidarProfile::utm_30lx()
    };
    let expected = Lidar::new(profile.clone())
        .scan(
            &grid,
            START.compose(profile.mount),
            &mut Xoshiro256PlusPlus::seed_from_u64(1),
            &[],
        )
        .ranges;
    let t0 = Instant::now();
    let mut seen = Seen { scans: Vec::new() };
    while t0.elapsed() < run {
        let now = t0.elapsed();
        truth
            .publish_with(|m| {
                m.header.stamp_ns = now.as_nanos() as u64;
                m.pose = pose_to_msg(START);
            })
            .unwrap();
        scans
            .drain(|m| {
                let n = m.beam_count as usize;
                assert_eq!(n, expected.len(), "one beam per UTM-30LX step");
                assert_eq!(m.has_intensities, 1, "ME gives intensities");
                assert!((m.range_max - 30.0).abs() < 1e-6);
                assert!((m.mount.x - 0.45).abs() < 1e-9);
                let agree = m.ranges[..n]
                    .iter()
                    .zip(&expected)
                    .filter(|&(&got, &want)| {
                        let (g, w) = (got >= m.range_max, want >= profile.range_max as f32);
                        (g && w) || (!g && !w && (got - want).abs() < 0.2)
                    })
                    .count();
                seen.scans
                    .push((now, m.header.stamp_ns, agree as f64 / n as f64));
            })
            .unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    seen
}

impl Seen {
    /// Checks what every run must show: scans of the world as it is,
    /// stamped on the test's clock, in order.
    fn check(&self, at_least: usize) {
        assert!(
            self.scans.len() >= at_least,
            "{} scans, expected at least {at_least}",
            self.scans.len()
        );
        for (i, &(_, _, agree)) in self.scans.iter().enumerate() {
            assert!(
                agree > 0.9,
                "scan {i}: only {agree:.3} of the beams match the world"
            );
        }
        for w in self.scans.windows(2) {
            assert!(
                w[1].1 > w[0].1,
                "stamps go forward: {} then {}",
                w[0].1,
                w[1].1
            );
        }
        // Stamps are on the ground truth's clock (the test's), not the
        // driver's or the sensor's: within a (generous) half second of when
        // the scan was seen.
        let &(arrival, stamp, _) = self.scans.last().unwrap();
        let lag = arrival.as_secs_f64() - stamp as f64 * 1e-9;
        assert!(lag.abs() < 0.5, "stamp {stamp} ns seen at {arrival:?}");
    }

    /// The longest time without a scan after the first one.
    fn longest_gap(&self) -> Duration {
        self.scans
            .windows(2)
            .map(|w| w[1].0 - w[0].0)
            .max()
            .unwrap_or_default()
    }
}

fn log_path(ns: &str) -> PathBuf {
    std::env::temp_dir().join(format!("{ns}-urg-driver.log"))
}

/// Stops the driver with SIGTERM (it exits 0) and returns its log.
fn stop(mut driver: ChildProcess, mut emulator: ChildProcess, log: &Path) -> String {
    let status = driver.terminate(Duration::from_secs(10));
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let _ = std::fs::remove_file(log);
    assert!(
        status.success(),
        "driver exit {status:?} on SIGTERM:\n{text}"
    );
    let status = emulator.terminate(Duration::from_secs(10));
    assert!(status.success(), "emulator exit {status:?} on SIGTERM");
    text
}

#[test]
fn tcp_scans_are_the_simulated_world() {
    let ns = unique_namespace("urg-tcp");
    let (emu, addr) = emulator(&ns, &["--tcp", "127.0.0.1:0"], &[]);
    let log = log_path(&ns);
    let drv = driver(&ns, &["--tcp", &addr], &log);
    let seen = play(&ns, Duration::from_secs(6));
    let text = stop(drv, emu, &log);
    assert!(text.contains("LIDAR streaming"), "{text}");
    assert!(text.contains("UTM-30LX"), "the identity is logged: {text}");
    seen.check(40);
}

#[test]
fn pty_scans_are_the_simulated_world() {
    let ns = unique_namespace("urg-pty");
    let (emu, path) = emulator(&ns, &["--no-tcp", "--pty"], &[]);
    let log = log_path(&ns);
    let drv = driver(&ns, &["--serial", &path], &log);
    let seen = play(&ns, Duration::from_secs(6));
    let text = stop(drv, emu, &log);
    assert!(text.contains("LIDAR streaming"), "{text}");
    seen.check(40);
}

/// Each fault (one every 2 s) shows in the driver's log, and the scans come
/// back within 1 s of it (a stall: of its start; it lasts 0.7 s, 0.2 s
/// longer than the driver's stall timeout, so that a late wake-up of the
/// driver still sees it).
fn faults_reported_and_recovered(ns: &str, serve: &[&str], connect: &str, faults: &[(&str, &str)]) {
    let names: Vec<&str> = faults.iter().map(|f| f.0).collect();
    let (emu, at) = emulator(ns, serve, &names);
    let log = log_path(ns);
    let drv = driver(ns, &[connect, &at], &log);
    let run = Duration::from_secs(2 * faults.len() as u64 + 3);
    let seen = play(ns, run);
    let text = stop(drv, emu, &log);
    for (fault, report) in faults {
        assert!(
            text.contains(report),
            "fault {fault}: no {report:?} in the log:\n{text}"
        );
    }
    if names.contains(&"restart") {
        let streams = text.matches("LIDAR streaming").count();
        assert!(
            streams >= 3,
            "{streams} (re)connections for a drop and a restart:\n{text}"
        );
    }
    seen.check(100);
    eprintln!(
        "{connect}: longest time without a scan {:?}",
        seen.longest_gap()
    );
    assert!(
        seen.longest_gap() < Duration::from_secs(1),
        "a fault was not recovered from within 1 s: {:?} without a scan\n{text}",
        seen.longest_gap()
    );
    let &(last, _, _) = seen.scans.last().unwrap();
    assert!(
        run - last < Duration::from_secs(1),
        "scans stopped at {last:?}:\n{text}"
    );
}

#[test]
fn tcp_faults_are_reported_and_recovered() {
    let ns = unique_namespace("urg-tcp-faults");
    faults_reported_and_recovered(
        &ns,
        &["--tcp", "127.0.0.1:0"],
        "--tcp",
        &[
            ("drop", "closed the connection"),
            ("checksum", "check sum"),
            ("garble", "garbled stream"),
            ("stall", "no complete response"),
            ("status", "answered status 52"),
            // A restart drops the connection: the driver streams again.
            ("restart", "closed the connection"),
        ],
    );
}

#[test]
fn pty_faults_are_reported_and_recovered() {
    let ns = unique_namespace("urg-pty-faults");
    faults_reported_and_recovered(
        &ns,
        &["--no-tcp", "--pty"],
        "--serial",
        &[
            ("checksum", "check sum"),
            ("garble", "garbled stream"),
            ("stall", "no complete response"),
            ("status", "answered status 52"),
        ],
    );
}

/// The sensor's timer runs 5000 s ahead of the host and 100 ppm fast (a
/// crystal's tolerance is tens of ppm): once the driver's clock filter has
/// a 10 s baseline, every stamp is within 1 ms of the true time of the
/// scan's first step, which the emulator writes down on the same
/// (simulator's) clock. Without the drift estimate the error would pass
/// 1 ms 10 s in; without the latency removed it would be about 19 ms.
fn stamps_follow_the_sensor_clock(ns: &str, serve: &[&str], connect: &str) {
    let truth_file = std::env::temp_dir().join(format!("{ns}-scan-times.txt"));
    let truth_arg = truth_file.to_str().unwrap();
    let mut args = serve.to_vec();
    args.extend([
        "--clock-offset-ms",
        "5000000",
        "--clock-drift",
        "1e-4",
        "--scan-times",
        truth_arg,
    ]);
    let (emu, at) = emulator_with(ns, &args);
    let log = log_path(ns);
    let drv = driver(ns, &[connect, &at], &log);
    let seen = play(ns, Duration::from_secs(40));
    let text = stop(drv, emu, &log);
    seen.check(800);
    let mut truths: Vec<u64> = std::fs::read_to_string(&truth_file)
        .expect("the emulator wrote the scan times")
        .lines()
        .map(|l| l.parse().expect("one time per line"))
        .collect();
    let _ = std::fs::remove_file(&truth_file);
    truths.sort_unstable();
    let error_ms = |stamp: u64| {
        let i = truths.partition_point(|&t| t < stamp);
        let near = [i.checked_sub(1), Some(i)]
            .into_iter()
            .flatten()
            .filter_map(|j| truths.get(j))
            .map(|&t| stamp as f64 - t as f64)
            .fold(
                f64::INFINITY,
                |a: f64, b: f64| if b.abs() < a.abs() { b } else { a },
            );
        near * 1e-6
    };
    let first = seen.scans[0].0;
    let judged_scans: Vec<&(Duration, u64, f64)> = seen
        .scans
        .iter()
        .filter(|&&(at, _, _)| at - first > Duration::from_secs(15))
        .collect();
    let judged: Vec<f64> = judged_scans
        .iter()
        .map(|&&(_, stamp, _)| error_ms(stamp))
        .collect();
    assert!(judged.len() > 400, "{} scans judged", judged.len());
    let worst = judged.iter().map(|e| e.abs()).fold(0.0, f64::max);
    let mean = judged.iter().sum::<f64>() / judged.len() as f64;
    eprintln!(
        "{connect}: stamp error over {} scans: mean {mean:.3} ms, worst {worst:.3} ms",
        judged.len()
    );
    if worst >= 1.0 {
        // What tells a stamp off by a period from a scan the emulator kept
        // no time for: the truths on either side of each worst stamp.
        let mut by_error: Vec<(usize, f64)> = judged.iter().copied().enumerate().collect();
        by_error.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
        let mut worst_scans = String::new();
        for &(k, e) in by_error.iter().take(5) {
            let (at, stamp, _) = *judged_scans[k];
            let i = truths.partition_point(|&t| t < stamp);
            let rel = |j: Option<usize>| {
                j.and_then(|j| truths.get(j)).map_or("-".to_string(), |&t| {
                    format!("{:+.3}", (t as f64 - stamp as f64) * 1e-6)
                })
            };
            worst_scans.push_str(&format!(
                "\n  judged scan {k}, {:.3} s after the first scan: error {e:+.3} ms; truths at {} / {} ms from its stamp",
                (at - first).as_secs_f64(),
                rel(i.checked_sub(1)),
                rel(Some(i))
            ));
        }
        panic!(
            "worst stamp error {worst:.3} ms (mean {mean:.3}); the worst scans:{worst_scans}\n{text}"
        );
    }
    // The drift the driver logs at stop (its timer against the host's,
    // fitted over the whole run; the first estimate, over a 10 s baseline,
    // was seen 14 ppm off under load, 0.14 ms over those 10 s), against the
    // injected 100 ppm.
    let drift: f64 = text
        .rsplit("drift_ppm=")
        .next()
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no calibrated sensor clock in the log:\n{text}"));
    assert!(
        (drift - 100.0).abs() < 10.0,
        "drift {drift} ppm, injected 100:\n{text}"
    );
}

#[test]
fn tcp_stamps_follow_the_sensor_clock_offset_and_drift() {
    let ns = unique_namespace("urg-tcp-clock");
    stamps_follow_the_sensor_clock(&ns, &["--tcp", "127.0.0.1:0"], "--tcp");
}

#[test]
fn pty_stamps_follow_the_sensor_clock_offset_and_drift() {
    let ns = unique_namespace("urg-pty-clock");
    stamps_follow_the_sensor_clock(&ns, &["--no-tcp", "--pty"], "--serial");
}
