//! Replay keeps the recorded timing (scaled by `--speed`), or goes as fast as
//! possible, and delivers the recorded samples unchanged with their sequence numbers.

use ipc_types::Odometry;
use mfnav_plumbing::{Control, Stack, WaitLoop};
use mfnav_recorder::{RecordArgs, ReplayArgs};
use mfnav_testkit::unique_namespace;
use std::time::{Duration, Instant};

const N: u64 = 40;
const PERIOD: Duration = Duration::from_millis(25);

fn replay_into(file: &std::path::Path, speed: f64, fast: bool) -> (Duration, Vec<Odometry>) {
    let ns = unique_namespace("timed-out");
    // The sink receives while the replay runs (a publisher's samples go with it).
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let ns2 = ns.clone();
    let sink = std::thread::spawn(move || {
        let stack = Stack::open(&ns2, "test-sink").unwrap();
        let sub = stack.subscriber::<Odometry>().unwrap();
        ready_tx.send(()).unwrap();
        let mut got = Vec::new();
        let mut waits = WaitLoop::new();
        waits.input(sub.listener(), None);
        waits.timer(Duration::from_millis(100));
        let give_up = Instant::now() + Duration::from_secs(20);
        waits
            .run(|_| {
                sub.drain(|m| got.push(*m)).unwrap();
                if got.len() as u64 >= N || Instant::now() > give_up {
                    Control::Stop
                } else {
                    Control::Continue
                }
            })
            .unwrap();
        got
    });
    ready_rx.recv().unwrap();
    let started = Instant::now();
    let s = mfnav_recorder::replay_with_summary(ReplayArgs {
        input: file.to_path_buf(),
        namespace: ns,
        topics: Vec::new(),
        speed,
        fast,
        lockstep: false,
        answer_timeout_ms: 1000,
        wait_for_subscribers: 1,
        start_timeout_ms: 10_000,
        linger_ms: 300,
        json: None,
    })
    .unwrap();
    // Without the linger at the end (300 ms).
    let elapsed = started.elapsed().saturating_sub(Duration::from_millis(300));
    assert_eq!(s.published["odom"], N);
    (elapsed, sink.join().unwrap())
}

#[test]
fn replay_follows_the_recorded_timing_scaled_or_goes_as_fast_as_possible() {
    let dir = std::env::temp_dir().join(unique_namespace("timed"));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("odom.mcap");

    let ns = unique_namespace("timed-in");
    let stack = Stack::open(&ns, "test-source").unwrap();
    let odom = stack.publisher::<Odometry>().unwrap();
    let args = RecordArgs {
        topics: vec!["odom".into()],
        duration_s: Some(30.0),
        idle_stop_s: Some(0.5),
        ..RecordArgs::new(file.clone(), &ns)
    };
    let recorder = std::thread::spawn(move || mfnav_recorder::record_with_summary(args));
    let end = Instant::now() + Duration::from_secs(10);
    while odom.subscriber_count() < 1 {
        assert!(Instant::now() < end, "the recorder did not subscribe");
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut sent = Vec::new();
    for i in 0..N {
        odom.publish_with(|m| {
            m.header.stamp_ns = i * PERIOD.as_nanos() as u64;
            m.pose.x = i as f64 * 0.1;
            m.linear = 0.5;
            m.pose_covariance[0] = 1e-3 * i as f64;
        })
        .unwrap();
        sent.push(i);
        std::thread::sleep(PERIOD);
    }
    let summary = recorder.join().unwrap().unwrap();
    assert_eq!(summary.per_topic["odom"], N);

    let span = PERIOD * (N - 1) as u32;
    let (t_half, got) = replay_into(&file, 2.0, false);
    assert!(
        t_half >= span / 2 - Duration::from_millis(50)
            && t_half <= span / 2 + Duration::from_millis(400),
        "speed 2 over a {span:?} recording took {t_half:?}"
    );
    let (t_fast, got_fast) = replay_into(&file, 1.0, true);
    assert!(t_fast < span / 4, "--fast took {t_fast:?}");
    for g in [&got, &got_fast] {
        assert_eq!(g.len() as u64, N);
        for (i, m) in g.iter().enumerate() {
            let i = i as u64;
            assert_eq!(m.header.seq, i);
            assert_eq!(m.header.stamp_ns, i * PERIOD.as_nanos() as u64);
            assert_eq!(m.pose.x, i as f64 * 0.1);
            assert_eq!(m.pose_covariance[0], 1e-3 * i as f64);
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
