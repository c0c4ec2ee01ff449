//! Record a lockstep run, replay its scans and odometry into a fresh
//! namespace with only an estimator, and get the recorded poses back bit for bit.

mod common;

use common::*;
use foxglove::Decode;
use ipc_types::{PoseEstimate, Topic, VelocityCommand, WaypointStates};
use mfnav_plumbing::Stack;
use mfnav_recorder::{RAW_ENCODING, RecordArgs, ReplayArgs, raw_topic};
use mfnav_scene::topics;
use mfnav_testkit::{Child, unique_namespace};
use std::collections::BTreeMap;
use std::time::Duration;

/// Raw samples of one MCAP topic, by sequence number.
fn raw_by_seq(bytes: &[u8], topic: &str) -> BTreeMap<u64, Vec<u8>> {
    let mut out = BTreeMap::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == topic {
            assert_eq!(m.channel.message_encoding, RAW_ENCODING);
            let seq = u64::from_ne_bytes(m.data[..8].try_into().unwrap());
            assert!(
                out.insert(seq, m.data.to_vec()).is_none(),
                "{topic}: seq {seq} twice"
            );
        }
    }
    out
}

fn pose_bytes(p: &PoseEstimate) -> Vec<u8> {
    // SAFETY: PoseEstimate is repr(C) without padding (layout test).
    unsafe {
        std::slice::from_raw_parts(
            (p as *const PoseEstimate).cast::<u8>(),
            size_of::<PoseEstimate>(),
        )
    }
    .to_vec()
}

#[test]
fn replayed_scans_and_odometry_reproduce_the_recorded_poses_bit_for_bit() {
    let dir = std::env::temp_dir().join(unique_namespace("mcap"));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("run.mcap");

    // --- live lockstep run, recorded
    let ns = unique_namespace("rec-live");
    let probe = Stack::open(&ns, "test-probe").unwrap();
    let mut est = Child::spawn("estimator", estimator(&ns)).unwrap();
    let mut nav = Child::spawn("navigator", navigator(&ns)).unwrap();
    wait_for_publisher::<WaypointStates>(&probe, Duration::from_secs(30));
    wait_for_publisher::<VelocityCommand>(&probe, Duration::from_secs(30));
    let rec_args = RecordArgs {
        duration_s: Some(120.0),
        idle_stop_s: Some(1.5),
        ..RecordArgs::new(file.clone(), &ns)
    };
    let recorder = std::thread::spawn(move || mfnav_recorder::record_with_summary(rec_args));
    // Odometry subscribers: the estimator and the recorder.
    let mut driver = Child::spawn("sim", sim(&ns, "lockstep", 3.0, 2)).unwrap();
    let status = driver
        .wait_timeout(Duration::from_secs(120))
        .expect("the sim driver ends");
    assert_eq!(
        status.code(),
        Some(5),
        "the sim should stop at its time limit"
    );
    est.terminate(Duration::from_secs(10));
    nav.terminate(Duration::from_secs(10));
    let summary = recorder.join().unwrap().expect("recording");
    eprintln!("recorded: {summary:?}");

    let bytes = std::fs::read(&file).unwrap();
    let scans = raw_by_seq(&bytes, &raw_topic(Topic::Scan));
    let odoms = raw_by_seq(&bytes, &raw_topic(Topic::Odom));
    let poses = raw_by_seq(&bytes, &raw_topic(Topic::Pose));
    assert!(scans.len() >= 100, "only {} scans recorded", scans.len());
    assert_eq!(
        scans.keys().copied().collect::<Vec<_>>(),
        (0..scans.len() as u64).collect::<Vec<_>>(),
        "scans lost"
    );
    assert_eq!(
        odoms.keys().copied().collect::<Vec<_>>(),
        (0..odoms.len() as u64).collect::<Vec<_>>(),
        "odometry lost"
    );
    assert_eq!(poses.len(), scans.len(), "one pose per scan");

    // Viewer channels with the standard schemas are there too.
    let mcap_summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let schema_of = |topic: &str| {
        mcap_summary
            .channels
            .values()
            .find(|c| c.topic == topic)
            .and_then(|c| {
                c.schema
                    .as_ref()
                    .map(|s| (s.name.clone(), c.message_encoding.clone()))
            })
    };
    assert_eq!(
        schema_of(topics::SCAN),
        Some(("foxglove.LaserScan".into(), "protobuf".into()))
    );
    assert_eq!(
        schema_of(topics::POSE),
        Some(("foxglove.PoseInFrame".into(), "protobuf".into()))
    );
    assert_eq!(
        schema_of(topics::GROUND_TRUTH),
        Some(("foxglove.PoseInFrame".into(), "protobuf".into()))
    );
    assert_eq!(
        schema_of(topics::TF),
        Some(("foxglove.FrameTransforms".into(), "protobuf".into()))
    );
    assert_eq!(
        schema_of("/odom"),
        Some(("mfnav.Odometry".into(), "json".into()))
    );
    assert_eq!(
        schema_of(&raw_topic(Topic::Scan)).map(|s| s.0),
        Some("mfnav::LaserScan.v1".into())
    );
    // A viewer message decodes as its schema.
    let first_scan = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .find(|m| m.channel.topic == topics::SCAN)
        .unwrap();
    let scan = foxglove::messages::LaserScan::decode(&first_scan.data[..]).unwrap();
    assert_eq!(scan.frame_id, "laser");
    assert_eq!(scan.ranges.len(), 1081);

    // --- replay scan + odom into a fresh namespace with only an estimator
    let ns2 = unique_namespace("rec-replay");
    let probe2 = Stack::open(&ns2, "test-probe").unwrap();
    let mut est2 = Child::spawn("estimator-replay", estimator(&ns2)).unwrap();
    wait_for_publisher::<WaypointStates>(&probe2, Duration::from_secs(30));
    let replayed = mfnav_recorder::replay_with_summary(ReplayArgs {
        input: file.clone(),
        namespace: ns2.clone(),
        topics: vec!["scan".into(), "odom".into()],
        speed: 1.0,
        fast: false,
        lockstep: true,
        answer_timeout_ms: 20_000,
        wait_for_subscribers: 1,
        start_timeout_ms: 30_000,
        linger_ms: 0,
        json: None,
    })
    .expect("lockstep replay");
    est2.terminate(Duration::from_secs(10));
    assert_eq!(replayed.published["scan"], scans.len() as u64);
    assert_eq!(replayed.published["odom"], odoms.len() as u64);
    let mut again: BTreeMap<u64, Vec<u8>> = BTreeMap::new();
    for p in &replayed.poses {
        again.insert(p.header.seq, pose_bytes(p));
    }
    assert_eq!(again.len(), poses.len());
    for (seq, live) in &poses {
        assert!(again[seq] == *live, "pose {seq} differs after replay");
    }
    std::fs::remove_dir_all(&dir).ok();
}
