//! `mfnav bench --quick` end to end: every endpoint a real process, the real
//! stack processes for the pipeline; the JSON must be complete and sane.

use mfnav_bench::{BenchArgs, planned_periodic_runs, planned_runs};
use serde_json::Value;
use std::path::PathBuf;

fn bin_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_mfnav-bench-endpoint"))
        .parent()
        .expect("the endpoint binary has a directory")
        .to_path_buf()
}

/// Builds the stack's processes (and `mfnav`, whose bridge the bridge row
/// runs) next to the endpoint binary.
fn build_stack(dir: &std::path::Path) {
    for b in [
        "mfnav",
        "mfnav-sim-driver",
        "mfnav-estimator",
        "mfnav-navigator",
        "mfnav-urg-sim",
        "mfnav-urg-driver",
    ] {
        assert_eq!(mfnav_testkit::workspace_binary(b).parent(), Some(dir));
    }
}

fn u(v: &Value, key: &str) -> u64 {
    v.get(key)
        .and_then(Value::as_u64)
        .unwrap_or_else(|| panic!("{key} missing or not an integer in {v}"))
}

fn assert_sane_stats(v: &Value, what: &str) {
    let p = ["p50_ns", "p90_ns", "p99_ns", "p999_ns", "max_ns"].map(|k| u(v, k));
    assert!(u(v, "samples") > 0, "{what}: no samples");
    assert!(p[0] > 0, "{what}: a zero median");
    for w in p.windows(2) {
        // HdrHistogram reports bucket bounds: allow its 0.1 % precision at the max.
        assert!(
            w[0] <= w[1] + w[1] / 500 + 1,
            "{what}: percentiles not monotone: {p:?}"
        );
    }
    // Nothing on this machine takes a minute one way.
    assert!(p[4] < 60_000_000_000, "{what}: absurd max {}", p[4]);
}

/// The JSON row of one run's figure, and its name for messages.
fn entry<'a>(
    transports: &'a [Value],
    t: mfnav_bench::transport::Transport,
    p: mfnav_bench::payload::PayloadKind,
    pin: mfnav_bench::Pinning,
    method: &str,
) -> (String, &'a Value) {
    let what = format!("{t} {p} {} {method}", pin.as_str());
    let found = transports
        .iter()
        .find(|e| {
            e["name"] == t.as_str()
                && e["payload"] == p.as_str()
                && e["pinning"] == pin.as_str()
                && e["method"] == method
        })
        .unwrap_or_else(|| panic!("{what} missing from the JSON"));
    (what, found)
}

#[test]
fn quick_mode_writes_complete_and_sane_json() {
    let dir = bin_dir();
    build_stack(&dir);
    let out = std::env::temp_dir().join(format!("mfnav-bench-quick-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    let args = BenchArgs {
        quick: true,
        no_pipeline: false,
        json: Some(out.join("bench.json")),
        markdown: Some(out.join("bench.md")),
        plot: Some(out.join("bench.svg")),
        bin_dir: Some(dir),
        ..BenchArgs::default()
    };
    let planned = planned_runs(&args);
    let planned_periodic = planned_periodic_runs(&args);
    mfnav_bench::run(args.clone()).expect("the quick benchmark runs");

    let json: Value =
        serde_json::from_slice(&std::fs::read(out.join("bench.json")).unwrap()).unwrap();
    let transports = json["transports"].as_array().expect("a transports list");
    let two_cores = mfnav_plumbing::allowed_cpus().len() >= 2;
    let mut expected = 0;
    for (t, p, pin) in &planned {
        if *pin == mfnav_bench::Pinning::Separate && !two_cores {
            continue;
        }
        for method in ["half_rtt", "oneway"] {
            expected += 1;
            let (what, entry) = entry(transports, *t, *p, *pin, method);
            assert_eq!(entry["wakeup"], t.wakeup(), "{what}");
            assert!(
                u(entry, "payload_bytes") >= 8 * 1081,
                "{what}: payload_bytes"
            );
            assert_sane_stats(entry, &what);
            let per_side = 300;
            let want = if method == "half_rtt" {
                per_side
            } else {
                2 * per_side
            };
            assert_eq!(
                u(entry, "samples"),
                want,
                "{what}: warm-up excluded, all recorded"
            );
        }
    }
    for (t, p, pin) in &planned_periodic {
        if *pin == mfnav_bench::Pinning::Separate && !two_cores {
            continue;
        }
        expected += 1;
        let (what, entry) = entry(transports, *t, *p, *pin, "periodic");
        assert_eq!(entry["wakeup"], t.wakeup(), "{what}");
        assert_sane_stats(entry, &what);
        // Two seconds at 40 Hz, after one second of warm-up.
        assert_eq!(u(entry, "samples"), 80, "{what}");
    }
    // The receiver's CPU share on every row: a fraction of a core, a whole
    // one for the busy receivers (and a little more, with the kernel's share).
    for e in transports {
        let cpu = e["cpu_percent"].as_f64().unwrap_or_else(|| {
            panic!(
                "{} {} {}: no cpu_percent",
                e["name"], e["payload"], e["method"]
            )
        });
        assert!((0.0..=150.0).contains(&cpu), "{}: cpu {cpu}", e["name"]);
        if e["name"] == "plumbing-busy" && e["method"] == "periodic" && e["pinning"] == "separate" {
            // Against the event receiver of the same run, not an absolute
            // share: another task on the receiver's core halves a busy
            // loop's share, but a receiver that sleeps stays near 1 %.
            let event = transports
                .iter()
                .find(|o| {
                    o["name"] == "plumbing-event"
                        && o["method"] == "periodic"
                        && o["pinning"] == "separate"
                        && o["payload"] == e["payload"]
                })
                .and_then(|o| o["cpu_percent"].as_f64())
                .expect("an event row beside the busy one");
            assert!(
                cpu > 5.0 * event.max(1.0),
                "a busy receiver burns its core: {cpu} % against {event} % waiting on events"
            );
        }
    }
    assert!(
        planned_periodic
            .iter()
            .any(|(t, _, _)| t.as_str() == "plumbing-predictive"),
        "the quick run has the predictive row"
    );
    assert_eq!(transports.len(), expected, "no unexpected entries");
    // Every transport of the issue is present (UDP only where it fits).
    for name in [
        "plumbing-event",
        "plumbing-busy",
        "iceoryx2-event",
        "iceoryx2-busy",
        "uds-bincode",
        "udp-bincode",
        "zenoh-tcp",
        "zenoh-shm",
        "bridge",
    ] {
        assert!(
            transports.iter().any(|e| e["name"] == name),
            "{name} missing"
        );
    }
    // The bridge's added latency is checked against the bound.
    let targets = json["targets"].as_array().expect("a targets list");
    assert!(
        targets.iter().any(|t| t["target"]
            .as_str()
            .is_some_and(|s| s.starts_with("bridge p50 - plumbing-event p50"))),
        "no target for the bridge's added latency: {targets:?}"
    );
    assert!(
        !transports
            .iter()
            .any(|e| e["name"] == "udp-bincode" && e["payload"] != "scan1081"),
        "UDP only carries what fits one datagram"
    );

    {
        let runs = json["pipeline"]["runs"].as_array().expect("pipeline runs");
        let counts: Vec<(u64, &str)> = runs
            .iter()
            .map(|r| (u(r, "particles"), r["wake"].as_str().unwrap()))
            .collect();
        assert_eq!(
            counts,
            [500, 2000, 5000]
                .into_iter()
                .flat_map(|n| [(n, "event"), (n, "predictive")])
                .collect::<Vec<_>>()
        );
        for r in runs {
            let cpu = r["cpu_percent"].as_object().expect("cpu per process");
            for name in ["mfnav-sim-driver", "mfnav-estimator", "mfnav-navigator"] {
                let c = cpu[name]
                    .as_f64()
                    .unwrap_or_else(|| panic!("no cpu for {name}"));
                assert!((0.0..=150.0).contains(&c), "{name}: cpu {c}");
            }
            for stage in [
                "scan_to_pose",
                "pose_to_cmd",
                "scan_to_cmd",
                "scan_interval",
            ] {
                assert_sane_stats(
                    &r["stages"][stage],
                    &format!("{} particles {stage}", u(r, "particles")),
                );
            }
            // 40 Hz: consecutive scans about 25 ms apart.
            let p50 = u(&r["stages"]["scan_interval"], "p50_ns");
            assert!(
                (15_000_000..40_000_000).contains(&p50),
                "scan interval {p50}"
            );
        }
        for stage in ["scan_to_pose", "pose_to_cmd", "scan_to_cmd"] {
            assert!(json["pipeline"]["stage_definitions"][stage].is_string());
        }
    }

    {
        let d = &json["driver"];
        assert_sane_stats(d, "LIDAR driver");
        assert_eq!(u(d, "beams"), 1081);
        // The emulated UTM-30LX scans at 40 Hz; a driver that lost or
        // repeated scans would not show it.
        let hz = d["scan_hz"].as_f64().expect("scan_hz");
        // (Two seconds of a quick run: one late read moves the figure.)
        assert!((35.0..45.0).contains(&hz), "driver published {hz} scans/s");
    }

    let md = std::fs::read_to_string(out.join("bench.md")).unwrap();
    let cpu = json["machine"]["cpu"].as_str().unwrap();
    assert!(md.contains(cpu), "the Markdown names the CPU");
    assert!(md.contains("| plumbing-event | scan1081 |"));
    assert!(md.contains("| mfnav-urg-driver | 1081 |"));
    let svg = std::fs::read_to_string(out.join("bench.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("plumbing-event"));
    let _ = std::fs::remove_dir_all(&out);
}
