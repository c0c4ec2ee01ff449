//! A stopped subscriber (SIGSTOP for seconds) does not slow the stack: in a
//! realtime run the pose rate and the scan -> pose delay, measured by another
//! subscriber, stay as they were, before, during and after the stop.

mod common;

use common::*;
use ipc_types::{LaserScan, PoseEstimate, VelocityCommand, WaypointStates};
use mfnav_plumbing::{Control, LoopEvent, Stack, WaitLoop};
use mfnav_testkit::{Child, unique_namespace};
use std::collections::HashMap;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

#[derive(Default)]
struct Observed {
    scans: HashMap<u64, Instant>,
    poses: Vec<(u64, u64, Instant)>, // (seq, scan_seq, received)
}

/// Pose rate (Hz) and scan -> pose delays (ms, sorted) of the poses received in `[a, b)`.
fn window(o: &Observed, a: Instant, b: Instant) -> (f64, Vec<f64>) {
    let in_window: Vec<_> = o
        .poses
        .iter()
        .filter(|(_, _, t)| *t >= a && *t < b)
        .collect();
    let rate = in_window.len() as f64 / (b - a).as_secs_f64();
    let mut delays: Vec<f64> = in_window
        .iter()
        .filter_map(|(_, k, t)| o.scans.get(k).map(|s| (*t - *s).as_secs_f64() * 1e3))
        .collect();
    delays.sort_by(|x, y| x.partial_cmp(y).unwrap());
    (rate, delays)
}

fn pct(v: &[f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn last_seq(lines: &[String]) -> Option<u64> {
    lines
        .iter()
        .rev()
        .find_map(|l| serde_json::from_str::<serde_json::Value>(l).ok()?["seq"].as_u64())
}

/// The last seq each stopped victim printed, once it is all in: every
/// victim is in the stopped state (`T` in /proc/PID/stat) and the counts
/// have not changed for half a second.
fn settled_after_stop(victims: &mut [Child]) -> Vec<Option<u64>> {
    let deadline = Instant::now() + Duration::from_secs(10);
    for v in victims.iter() {
        while Instant::now() < deadline {
            let stat =
                std::fs::read_to_string(format!("/proc/{}/stat", v.pid())).unwrap_or_default();
            let state = stat
                .rsplit_once(')')
                .and_then(|(_, rest)| rest.split_whitespace().next());
            if state == Some("T") {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    let mut last: Vec<Option<u64>> = victims.iter_mut().map(|v| last_seq(v.lines())).collect();
    let mut since = Instant::now();
    while since.elapsed() < Duration::from_millis(500) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
        let now: Vec<Option<u64>> = victims.iter_mut().map(|v| last_seq(v.lines())).collect();
        if now != last {
            (last, since) = (now, Instant::now());
        }
    }
    last
}

#[test]
fn a_stopped_subscriber_does_not_slow_the_pipeline() {
    let ns = unique_namespace("sigstop");
    let probe = Stack::open(&ns, "test-probe").unwrap();
    let _est = Child::spawn("estimator", estimator(&ns)).unwrap();
    let _nav = Child::spawn("navigator", navigator(&ns)).unwrap();
    wait_for_publisher::<WaypointStates>(&probe, Duration::from_secs(30));
    wait_for_publisher::<VelocityCommand>(&probe, Duration::from_secs(30));

    // The subscribers that will be stopped: typed echo of the big scans and of the poses.
    let echo = |topic: &str| {
        let mut c = Command::new(bin("mfnav"));
        c.args(["echo", topic, "--json", "--namespace", &ns]);
        c
    };
    let mut victims = vec![
        Child::spawn("echo-scan", echo("scan")).unwrap(),
        Child::spawn("echo-pose", echo("pose")).unwrap(),
    ];

    // The observer: receipt times of scans and poses.
    let observed = Arc::new(Mutex::new(Observed::default()));
    let stop = Arc::new(AtomicBool::new(false));
    let (o2, s2, ns2) = (observed.clone(), stop.clone(), ns.clone());
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let observer = std::thread::spawn(move || {
        let stack = Stack::open(&ns2, "test-observer").unwrap();
        let scans = stack.subscriber::<LaserScan>().unwrap();
        let poses = stack.subscriber::<PoseEstimate>().unwrap();
        ready_tx.send(()).unwrap();
        let mut waits = WaitLoop::new();
        let scan_in = waits.input(scans.listener(), None);
        let pose_in = waits.input(poses.listener(), None);
        waits.timer(Duration::from_millis(50));
        waits
            .run(|event| {
                let now = Instant::now();
                let mut o = o2.lock().unwrap();
                if event == LoopEvent::Ready(scan_in) || event == LoopEvent::Ready(pose_in) {
                    scans
                        .drain(|m| {
                            o.scans.insert(m.header.seq, now);
                        })
                        .unwrap();
                    poses
                        .drain(|m| o.poses.push((m.header.seq, m.scan_seq, now)))
                        .unwrap();
                }
                if s2.load(Ordering::Relaxed) {
                    Control::Stop
                } else {
                    Control::Continue
                }
            })
            .unwrap();
    });
    ready_rx.recv().unwrap();
    // The observer is in before the world starts (the sim waits for the estimator).
    let mut driver = Child::spawn("sim", sim(&ns, "realtime", 16.0, 1)).unwrap();

    let t0 = {
        let end = Instant::now() + Duration::from_secs(30);
        loop {
            if let Some((_, _, t)) = observed.lock().unwrap().poses.first() {
                break *t;
            }
            assert!(Instant::now() < end, "no pose within 30 s");
            std::thread::sleep(Duration::from_millis(20));
        }
    };
    let at = |s: f64| t0 + Duration::from_secs_f64(s);
    let sleep_until = |t: Instant| std::thread::sleep(t.saturating_duration_since(Instant::now()));

    sleep_until(at(5.0));
    for v in &victims {
        v.signal(libc::SIGSTOP);
    }
    // A line a victim wrote just before the stop may still be in the pipe or
    // in the test's reader thread: let it arrive before taking the count
    // (seen in CI: a line read after the count looked printed while stopped).
    let before_stop = settled_after_stop(&mut victims);
    sleep_until(at(11.0));
    let during_stop: Vec<Option<u64>> = victims.iter_mut().map(|v| last_seq(v.lines())).collect();
    for v in &victims {
        v.signal(libc::SIGCONT);
    }
    sleep_until(at(14.0));
    stop.store(true, Ordering::Relaxed);
    observer.join().unwrap();

    let o = observed.lock().unwrap();
    let (base_rate, base_delay) = window(&o, at(1.0), at(5.0));
    let (stop_rate, stop_delay) = window(&o, at(5.5), at(11.0));
    let (after_rate, after_delay) = window(&o, at(11.5), at(14.0));
    eprintln!(
        "pose rate Hz: before {base_rate:.1}, stopped {stop_rate:.1}, resumed {after_rate:.1}; \
         scan->pose delay ms p50/p95: before {:.2}/{:.2}, stopped {:.2}/{:.2}, resumed {:.2}/{:.2}",
        pct(&base_delay, 0.5),
        pct(&base_delay, 0.95),
        pct(&stop_delay, 0.5),
        pct(&stop_delay, 0.95),
        pct(&after_delay, 0.5),
        pct(&after_delay, 0.95),
    );
    assert!(
        base_rate > 30.0,
        "the realtime stack should run near 40 Hz, got {base_rate:.1}"
    );
    assert!(
        (stop_rate - base_rate).abs() <= 0.1 * base_rate,
        "pose rate changed while a subscriber was stopped: {base_rate:.1} -> {stop_rate:.1} Hz"
    );
    assert!(
        (after_rate - base_rate).abs() <= 0.1 * base_rate,
        "pose rate changed after the subscriber resumed: {base_rate:.1} -> {after_rate:.1} Hz"
    );
    let limit = |base: f64| (2.0 * base).max(base + 10.0);
    assert!(
        pct(&stop_delay, 0.5) <= limit(pct(&base_delay, 0.5)),
        "median scan->pose delay grew while a subscriber was stopped"
    );
    assert!(
        pct(&stop_delay, 0.95) <= limit(pct(&base_delay, 0.95)),
        "p95 scan->pose delay grew while a subscriber was stopped"
    );
    // Every scan of the stopped window was answered.
    let stopped_poses: Vec<_> = o
        .poses
        .iter()
        .filter(|p| p.2 >= at(5.5) && p.2 < at(11.0))
        .collect();
    for w in stopped_poses.windows(2) {
        assert_eq!(
            w[1].0,
            w[0].0 + 1,
            "the observer lost a pose while a subscriber was stopped"
        );
    }
    drop(o);

    // The stopped processes printed nothing while stopped, and go on after
    // SIGCONT (which interrupts their wait; only SIGINT/SIGTERM end it).
    let after_resume: Vec<Option<u64>> = victims.iter_mut().map(|v| last_seq(v.lines())).collect();
    let status = driver.terminate(Duration::from_secs(10));
    eprintln!("sim driver: {status}");
    for i in 0..victims.len() {
        assert!(
            before_stop[i].is_some(),
            "victim {i} received nothing before SIGSTOP"
        );
        assert_eq!(
            during_stop[i], before_stop[i],
            "victim {i} printed while stopped"
        );
        assert!(
            after_resume[i] > during_stop[i],
            "victim {i} did not continue after SIGCONT: {:?} -> {:?}",
            during_stop[i],
            after_resume[i]
        );
    }
}
