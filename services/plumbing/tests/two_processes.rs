//! Two real processes exchange scans and odometry through the shared
//! plumbing, woken by events, in a namespace of their own.

use ipc_types::{LaserScan, Message, Odometry};
use mfnav_plumbing::{PlumbingError, Stack, list_services};
use mfnav_testkit::{Child, unique_namespace};
use std::process::Command;
use std::time::Duration;

const TALKER: &str = env!("CARGO_BIN_EXE_mfnav-loopback-talker");
const LISTENER: &str = env!("CARGO_BIN_EXE_mfnav-loopback-listener");

/// The listener in namespace `ns` with `extra` arguments, once it reports
/// its ports.
fn start_listener(ns: &str, extra: &[&str]) -> Child {
    let mut cmd = Command::new(LISTENER);
    cmd.args(["--namespace", ns]).args(extra);
    let mut listener = Child::spawn("listener", cmd).unwrap();
    assert!(
        listener
            .wait_for_line(Duration::from_secs(20), |l| l == "ready")
            .is_some(),
        "listener did not subscribe"
    );
    listener
}

/// The talker publishing `count` scans and odometry samples, one of each
/// every `period_ms`.
fn start_talker(ns: &str, count: u64, period_ms: u64) -> Child {
    let mut cmd = Command::new(TALKER);
    cmd.args(["--namespace", ns])
        .args(["--count", &count.to_string()])
        .args(["--period-ms", &period_ms.to_string()]);
    Child::spawn("talker", cmd).unwrap()
}

#[test]
fn scans_and_odometry_cross_between_processes_in_order() {
    let ns = unique_namespace("loopback");
    let mut listener = start_listener(&ns, &[]);
    // Stopped and resumed (SIGCONT interrupts its wait), it keeps running.
    listener.signal(libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(200));
    listener.signal(libc::SIGCONT);

    // 10 ms apart: the test is about order and content, and a 16-sample
    // buffer then leaves 160 ms for a listener that a loaded machine (or
    // the stop above) delays, where 2 ms left 32.
    let count = 40;
    let mut talker = start_talker(&ns, count, 10);

    let last_scan = format!("scan {} ", count - 1);
    assert!(
        listener
            .wait_for_line(Duration::from_secs(30), |l| l.starts_with(&last_scan))
            .is_some(),
        "the last scan never arrived"
    );
    let talker_status = talker.terminate(Duration::from_secs(10));
    let listener_status = listener.terminate(Duration::from_secs(10));
    // The reader thread may still be handing over the last lines.
    listener.wait_for_line(Duration::from_secs(5), |l| l.starts_with("summary"));
    let all = listener.lines().to_vec();

    assert!(
        talker_status.success(),
        "talker exited with {talker_status}"
    );
    assert!(
        listener_status.success(),
        "listener exited with {listener_status}"
    );

    // Content as the talker wrote it (the listener checked every beam itself).
    let odoms: Vec<_> = all.iter().filter(|l| l.starts_with("odom ")).collect();
    assert_eq!(odoms.len(), count as usize, "{odoms:?}");
    let scans: Vec<_> = all.iter().filter(|l| l.starts_with("scan ")).collect();
    for (k, line) in scans.iter().enumerate() {
        let f: Vec<&str> = line.split(' ').collect();
        let k = k as u64;
        assert_eq!(
            f[1].parse::<u64>().unwrap(),
            k,
            "scans out of order: {line}"
        );
        assert_eq!(f[2].parse::<u64>().unwrap(), k * 1_000_000);
        assert_eq!(f[3], "1081");
        assert_eq!(f[4].parse::<f32>().unwrap(), (k * 10_000) as f32 / 1000.0);
        assert_eq!(
            f[5].parse::<f32>().unwrap(),
            (k * 10_000 + 1080) as f32 / 1000.0
        );
    }
    let summary = all
        .iter()
        .find(|l| l.starts_with("summary"))
        .expect("summary line");
    assert!(summary.contains("dropped=0 errors=0"), "{summary}");
    // iceoryx2 reports SIGTERM as a termination or interrupt request; either
    // way the loop, not a signal's default action, ended the process.
    assert!(
        summary.contains("exit=Terminated") || summary.contains("exit=Interrupted"),
        "{summary}"
    );

    // Both processes released their ports: the services are gone.
    let left = list_services(&ns).unwrap();
    assert!(left.is_empty(), "services left behind: {left:?}");
}

/// SIGTERM and SIGINT taken by another thread of the process (the listener
/// blocks them in its loop's thread and keeps a second thread that does
/// not) still end the wait loop, with the loop's own exit. Without the
/// loop's look at the signal handler's record the listener waits on and is
/// killed after the grace period.
#[test]
fn a_signal_taken_by_another_thread_ends_the_loop() {
    for signal in [libc::SIGTERM, libc::SIGINT] {
        let ns = unique_namespace("otherthread");
        let mut listener = start_listener(&ns, &["--signals-on-another-thread"]);
        listener.signal(signal);
        let status = listener.wait_timeout(Duration::from_secs(10));
        let summary = listener.wait_for_line(Duration::from_secs(5), |l| l.starts_with("summary"));
        assert!(
            status.is_some_and(|s| s.success()),
            "signal {signal}: the listener did not end cleanly: {status:?}"
        );
        let summary = summary.expect("summary line");
        // iceoryx2's wait set reports either signal as a termination request
        // when it finds the record at the start of a wait, so either exit
        // says the loop, not the signal's default action, ended it.
        assert!(
            summary.contains("exit=Terminated") || summary.contains("exit=Interrupted"),
            "signal {signal}: {summary}"
        );
    }
}

#[test]
fn a_subscriber_of_the_wrong_type_gets_a_clear_error() {
    let ns = unique_namespace("wrongtype");
    let stack = Stack::open(&ns, "owner").unwrap();
    let _scan_pub = stack.publisher::<LaserScan>().unwrap();
    let other = Stack::open(&ns, "intruder").unwrap();
    // Odometry on the scan service.
    let err = other
        .subscriber_on::<Odometry>(&format!("{ns}/scan"), ipc_types::Topic::Scan)
        .err()
        .expect("opening with the wrong type must fail");
    match &err {
        PlumbingError::IncompatibleType {
            service,
            expected,
            existing,
        } => {
            assert_eq!(service, &format!("{ns}/scan"));
            assert_eq!(*expected, "mfnav::Odometry.v1");
            assert_eq!(existing, "mfnav::LaserScan.v1");
        }
        other => panic!("unexpected error {other:?}"),
    }
    let text = err.to_string();
    assert!(
        text.contains("mfnav::LaserScan.v1") && text.contains("mfnav::Odometry.v1"),
        "{text}"
    );
}

#[test]
fn malformed_samples_are_dropped_and_counted() {
    let ns = unique_namespace("malformed");
    let stack = Stack::open(&ns, "both").unwrap();
    let publisher = stack.publisher::<Odometry>().unwrap();
    let subscriber = stack.subscriber::<Odometry>().unwrap();
    publisher.publish_with(|m| m.pose.x = 1.0).unwrap();
    publisher.publish_with(|m| m.pose.x = f64::NAN).unwrap();
    publisher.publish_with(|m| m.pose.x = 3.0).unwrap();
    let mut xs = Vec::new();
    let counts = subscriber.drain(|m| xs.push(m.pose.x)).unwrap();
    assert_eq!(xs, vec![1.0, 3.0]);
    assert_eq!((counts.delivered, counts.dropped), (2, 1));
    assert_eq!(subscriber.dropped(), 1);
}

#[test]
fn publish_overwrite_hands_out_earlier_content_and_publish_with_zeros() {
    let ns = unique_namespace("overwrite");
    let stack = Stack::open(&ns, "both").unwrap();
    let publisher = stack.publisher::<Odometry>().unwrap();
    let subscriber = stack.subscriber::<Odometry>().unwrap();
    // Cycle through the publisher's chunks until one comes back.
    let mut seen_stale = false;
    for k in 1..200 {
        publisher
            .publish_overwrite(|m| {
                if m.linear != 0.0 {
                    seen_stale = true;
                }
                m.linear = k as f64;
                m.pose.x = k as f64;
            })
            .unwrap();
        let mut got = Vec::new();
        subscriber
            .drain(|m| got.push((m.linear, m.pose.x)))
            .unwrap();
        assert_eq!(got, vec![(k as f64, k as f64)]);
    }
    assert!(seen_stale, "no chunk was ever reused");
    // publish_with always starts from zero.
    publisher
        .publish_with(|m| assert_eq!(m.linear, 0.0))
        .unwrap();
}

/// The talker at 40 Hz, the listener waking with `wake`: every sample comes
/// once, in order, no wake-up finds an empty buffer, and the polling never
/// starves a deadline (notifications still reset it).
fn every_sample_once_with(wake: &str) {
    let ns = unique_namespace(&format!("wake-{wake}"));
    let mut listener = start_listener(&ns, &["--wake", wake, "--deadline-ms", "1000"]);
    let count = 80;
    let mut talker = start_talker(&ns, count, 25);
    let last_scan = format!("scan {} ", count - 1);
    assert!(
        listener
            .wait_for_line(Duration::from_secs(60), |l| l.starts_with(&last_scan))
            .is_some(),
        "the last scan never arrived ({wake})"
    );
    let during: Vec<String> = listener.lines().to_vec();
    assert!(talker.terminate(Duration::from_secs(10)).success());
    assert!(
        listener.terminate(Duration::from_secs(10)).success(),
        "{wake}"
    );
    listener.wait_for_line(Duration::from_secs(5), |l| l.starts_with("summary"));
    let all = listener.lines().to_vec();
    assert!(
        !during.iter().any(|l| l.starts_with("deadline-missed")),
        "{wake}: a deadline was missed while samples flowed"
    );
    for kind in ["odom", "scan"] {
        let seqs: Vec<u64> = all
            .iter()
            .filter(|l| l.starts_with(&format!("{kind} ")))
            .map(|l| l.split(' ').nth(1).unwrap().parse().unwrap())
            .collect();
        assert_eq!(seqs, (0..count).collect::<Vec<u64>>(), "{wake}: {kind}");
    }
    let summary = all
        .iter()
        .find(|l| l.starts_with("summary"))
        .expect("summary line");
    assert!(
        summary.contains("empty=0 dropped=0 errors=0"),
        "{wake}: {summary}"
    );
}

#[test]
fn predictive_wake_up_delivers_every_sample_once_in_order() {
    every_sample_once_with("predictive");
}

#[test]
fn adaptive_wake_up_delivers_every_sample_once_in_order() {
    every_sample_once_with("adaptive");
}

#[test]
fn busy_wake_up_delivers_every_sample_once_in_order() {
    every_sample_once_with("busy");
}

#[test]
fn a_held_sample_is_replaced_by_the_newest_without_exceeding_the_borrows() {
    let ns = unique_namespace("replace");
    let stack = Stack::open(&ns, "both").unwrap();
    let publisher = stack.publisher::<Odometry>().unwrap();
    let subscriber = stack.subscriber::<Odometry>().unwrap();
    publisher.publish_with(|m| m.pose.x = 1.0).unwrap();
    let mut held = subscriber.next().unwrap();
    assert_eq!(held.as_ref().map(|s| s.pose.x), Some(1.0));
    // Three queued while one is held: receiving them all before letting the
    // held one go would borrow three samples (iceoryx2 allows two).
    for x in [2.0, 3.0, 4.0] {
        publisher.publish_with(|m| m.pose.x = x).unwrap();
    }
    assert!(subscriber.replace_with_latest(&mut held).unwrap());
    assert_eq!(held.as_ref().map(|s| s.pose.x), Some(4.0));
    // Nothing new: the held sample stays.
    assert!(!subscriber.replace_with_latest(&mut held).unwrap());
    assert_eq!(held.as_ref().map(|s| s.pose.x), Some(4.0));
}

#[test]
fn a_sample_taken_by_polling_is_handed_out_once_in_order_beside_a_held_one() {
    let ns = unique_namespace("poll");
    let stack = Stack::open(&ns, "both").unwrap();
    let publisher = stack.publisher::<Odometry>().unwrap();
    let subscriber = stack.subscriber::<Odometry>().unwrap();
    assert!(!subscriber.poll(), "nothing published yet");
    publisher.publish_with(|m| m.pose.x = 1.0).unwrap();
    let mut held = subscriber.next().unwrap();
    assert_eq!(held.as_ref().map(|s| s.pose.x), Some(1.0));
    // Polling while one is held takes the second iceoryx2 allows; polling
    // again keeps it (no third borrow) and it counts as pending.
    for x in [2.0, 3.0, 4.0] {
        publisher.publish_with(|m| m.pose.x = x).unwrap();
    }
    assert!(subscriber.poll());
    assert!(subscriber.poll());
    assert!(subscriber.has_samples());
    assert_eq!(
        subscriber.received(),
        1,
        "a polled sample is not received yet"
    );
    // The polled one comes first, without a third borrow beside `held`.
    let second = subscriber.next().unwrap();
    assert_eq!(second.as_ref().map(|s| s.pose.x), Some(2.0));
    held = second;
    assert!(subscriber.replace_with_latest(&mut held).unwrap());
    assert_eq!(held.as_ref().map(|s| s.pose.x), Some(4.0));
    assert!(!subscriber.poll() && !subscriber.has_samples());
    // Oldest first, whether taken by polling or still in the buffer.
    for x in [5.0, 6.0] {
        publisher.publish_with(|m| m.pose.x = x).unwrap();
    }
    assert!(subscriber.poll());
    let mut seen = Vec::new();
    let drained = subscriber.drain(|m| seen.push(m.pose.x)).unwrap();
    assert_eq!(seen, [5.0, 6.0]);
    assert_eq!(drained.delivered, 2);
    assert_eq!(subscriber.received(), 6);
    assert_eq!(subscriber.dropped(), 0);
}

#[test]
fn samples_overwritten_in_a_full_buffer_are_counted_as_missed() {
    let ns = unique_namespace("missed");
    let stack = Stack::open(&ns, "slow-reader").unwrap();
    let first = stack.publisher::<Odometry>().unwrap();
    let subscriber = stack.subscriber::<Odometry>().unwrap();
    let buffer = Odometry::TOPIC.qos().subscriber_buffer as u64;
    // The first sample read sets where the count starts (a subscriber that
    // joins late has not missed what came before it).
    first.publish_with(|_| {}).unwrap();
    assert_eq!(subscriber.drain(|_| {}).unwrap().delivered, 1);
    // More than the buffer holds before the subscriber reads again:
    // iceoryx2 keeps the newest `buffer` samples and overwrites the rest.
    let sent = buffer + 25;
    for k in 0..sent {
        first.publish_with(|m| m.pose.x = k as f64).unwrap();
    }
    let mut xs = Vec::new();
    subscriber.drain(|m| xs.push(m.pose.x)).unwrap();
    assert_eq!(xs.len() as u64, buffer);
    assert_eq!(xs[0], 25.0, "the oldest samples are the ones overwritten");
    assert_eq!(subscriber.missed(), 25);
    assert_eq!(subscriber.received(), buffer + 1);

    // A second publisher counts from its own start; read in time, nothing
    // more is missed, whatever the interleaving.
    let second = stack.publisher::<Odometry>().unwrap();
    for _ in 0..3 {
        first.publish_with(|_| {}).unwrap();
        second.publish_with(|_| {}).unwrap();
        subscriber.drain(|_| {}).unwrap();
    }
    assert_eq!(subscriber.missed(), 25);
    // A malformed sample is dropped, not missed.
    first.publish_with(|m| m.pose.x = f64::NAN).unwrap();
    first.publish_with(|_| {}).unwrap();
    subscriber.drain(|_| {}).unwrap();
    assert_eq!((subscriber.missed(), subscriber.dropped()), (25, 1));
}
