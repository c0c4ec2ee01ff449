//! A recorder kept off the CPU while the stack publishes loses samples (the
//! stack's publishers overwrite the oldest in a full buffer and never wait):
//! `mfnav record` says how many, per topic, and they are exactly the gaps in
//! the sequence numbers of the file it wrote.

mod common;

use common::*;
use ipc_types::Odometry;
use mfnav_plumbing::Stack;
use mfnav_testkit::{Child, unique_namespace};
use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Sequence numbers of the raw odometry samples in a recording, in file order.
fn recorded_seqs(bytes: &[u8]) -> Vec<u64> {
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == mfnav_recorder::raw_topic(ipc_types::Topic::Odom))
        .map(|m| u64::from_ne_bytes(m.data[..8].try_into().unwrap()))
        .collect()
}

#[test]
fn samples_lost_while_the_recorder_was_stopped_are_reported() {
    let ns = unique_namespace("rec-missed");
    let dir = std::env::temp_dir().join(unique_namespace("mcap-missed"));
    std::fs::create_dir_all(&dir).unwrap();
    let (file, json) = (dir.join("run.mcap"), dir.join("summary.json"));

    let stack = Stack::open(&ns, "test-publisher").unwrap();
    let odom = stack.publisher::<Odometry>().unwrap();
    let mut cmd = Command::new(bin("mfnav"));
    cmd.args(["record", "--namespace", &ns, "--topics", "odom", "--output"])
        .arg(&file)
        .arg("--json")
        .arg(&json)
        .env("RUST_LOG", "warn");
    let mut recorder = Child::spawn("recorder", cmd).unwrap();
    let deadline = Instant::now() + Duration::from_secs(30);
    while odom.subscriber_count() == 0 {
        assert!(Instant::now() < deadline, "the recorder never subscribed");
        std::thread::sleep(Duration::from_millis(10));
    }

    // Odometry at about 1 kHz from a thread of the test.
    let stop = Arc::new(AtomicBool::new(false));
    let stop_publisher = stop.clone();
    let ns_publisher = ns.clone();
    drop(odom);
    let publisher = std::thread::spawn(move || {
        let stack = Stack::open(&ns_publisher, "test-odometry").unwrap();
        let odom = stack.publisher::<Odometry>().unwrap();
        let mut sent = 0u64;
        while !stop_publisher.load(Ordering::Relaxed) {
            odom.publish_with(|m| m.header.stamp_ns = sent * 1_000_000)
                .unwrap();
            sent += 1;
            std::thread::sleep(Duration::from_millis(1));
        }
        sent
    });
    std::thread::sleep(Duration::from_millis(500));
    // Stopped for a second: far more samples than the recorder's buffer
    // (`max_subscriber_buffer`, 128 for odometry) holds.
    recorder.signal(libc::SIGSTOP);
    std::thread::sleep(Duration::from_secs(1));
    recorder.signal(libc::SIGCONT);
    std::thread::sleep(Duration::from_millis(500));
    stop.store(true, Ordering::Relaxed);
    let sent = publisher.join().unwrap();
    // Let the recorder take the last samples before it is told to end.
    std::thread::sleep(Duration::from_millis(300));
    let status = recorder.terminate(Duration::from_secs(20));
    assert!(status.success(), "mfnav record exited with {status}");

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let seqs = recorded_seqs(&std::fs::read(&file).unwrap());
    assert!(
        seqs.windows(2).all(|w| w[0] < w[1]),
        "odometry out of order in the file"
    );
    let gaps: u64 = seqs.windows(2).map(|w| w[1] - w[0] - 1).sum();
    let missed = summary["missed"]["odom"].as_u64().unwrap_or(0);
    eprintln!(
        "sent {sent}, recorded {} (seq {}..={}), missed {missed}, gaps in the file {gaps}",
        seqs.len(),
        seqs[0],
        seqs[seqs.len() - 1]
    );
    assert!(
        missed > 0,
        "a recorder stopped for 1 s of 1 kHz odometry must have missed samples: {summary}"
    );
    assert_eq!(
        missed, gaps,
        "the reported losses are not the gaps in the recorded sequence numbers"
    );
    assert_eq!(summary["samples"]["odom"].as_u64(), Some(seqs.len() as u64));
    let _ = std::fs::remove_dir_all(&dir);
}
