//! What a bridge does with bad samples from the network, as real processes:
//! this test is a Zenoh peer that puts samples on a bridge's key, and the
//! bridge (`mfnav bridge --in pose`) must publish only the good one into
//! the stack (`mfnav echo` there sees exactly that one) and count the rest:
//! another layout's tag, no tag, a wrong length, a pose that fails
//! `validate`.

use ipc_types::{Message, PoseEstimate, with_message_type};
use mfnav_bridge::wire::{TypeTag, key_expr};
use mfnav_testkit::{Child, unique_namespace, workspace_binary};
use serde_json::Value;
use std::process::Command;
use std::time::{Duration, Instant};
use zenoh::Wait as _;

#[test]
fn bad_samples_from_the_network_are_counted_and_never_published() {
    let mfnav = workspace_binary("mfnav");
    let ns = unique_namespace("refusals");
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut bridge = Command::new(&mfnav);
    bridge
        .args([
            "bridge",
            "--namespace",
            &ns,
            "--in",
            "pose",
            "--listen",
            &endpoint,
        ])
        .args(["--no-multicast", "--report-s", "0", "--json"])
        .env("RUST_LOG", "error");
    let mut bridge = Child::spawn("bridge", bridge).unwrap();
    let mut echo = Command::new(&mfnav);
    echo.args([
        "echo",
        "pose",
        "--namespace",
        &ns,
        "--json",
        "--field",
        "seq",
    ]);
    let mut echo = Child::spawn("echo", echo).unwrap();

    let mut config = zenoh::Config::default();
    config
        .insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    config
        .insert_json5("connect/endpoints", &format!("[\"{endpoint}\"]"))
        .unwrap();
    let session = zenoh::open(config).wait().unwrap();
    let publisher = session
        .declare_publisher(key_expr(&ns, ipc_types::Topic::Pose))
        .wait()
        .unwrap();
    let start = Instant::now();
    while !publisher.matching_status().wait().unwrap().matching() {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "the bridge's subscriber never matched"
        );
        std::thread::sleep(Duration::from_millis(20));
    }

    let tag = TypeTag::of::<PoseEstimate>();
    let mut good = <PoseEstimate as bytemuck::Zeroable>::zeroed();
    good.header.seq = 7;
    let mut nan = good;
    nan.header.seq = 8;
    nan.pose.x = f64::NAN;
    let mut older = tag.clone();
    older.type_name = "mfnav::PoseEstimate.v1".into();
    let scan_tag = with_message_type!(ipc_types::Topic::Scan, M => TypeTag::of::<M>());
    let bytes = |m: &PoseEstimate| m.as_bytes().to_vec();
    let sends: Vec<(Vec<u8>, Option<String>)> = vec![
        (bytes(&good), Some(older.encode())),
        (bytes(&good), Some(scan_tag.encode())),
        (bytes(&good), None),
        (bytes(&good)[..100].to_vec(), Some(tag.encode())),
        (bytes(&nan), Some(tag.encode())),
        // Last, so that everything before it was handled when it shows up.
        (bytes(&good), Some(tag.encode())),
    ];
    for (payload, attachment) in sends {
        let put = publisher.put(payload);
        match attachment {
            Some(a) => put.attachment(a.into_bytes()).wait(),
            None => put.wait(),
        }
        .unwrap();
    }
    let shown = echo.wait_for_line(Duration::from_secs(30), |l| l.contains("\"seq\""));
    assert_eq!(
        shown.as_deref(),
        Some("{\"seq\":7}"),
        "the good pose was not published"
    );
    // Nothing else comes through.
    assert!(
        echo.wait_for_line(Duration::from_millis(500), |l| l.contains("\"seq\""))
            .is_none(),
        "{:?}",
        echo.lines()
    );
    let status = bridge.terminate(Duration::from_secs(5));
    assert!(status.success(), "the bridge did not end cleanly: {status}");
    let last: Value = bridge
        .lines()
        .iter()
        .rev()
        .find_map(|l| serde_json::from_str::<Value>(l).ok())
        .expect("a final status line");
    assert_eq!(last["final"], true, "{last}");
    let pose = &last["in"]["pose"];
    assert_eq!(pose["published"], 1, "{last}");
    assert_eq!(pose["wrong_type"], 4, "{last}");
    assert_eq!(pose["malformed"], 1, "{last}");
}
