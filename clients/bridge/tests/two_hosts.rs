//! Two hosts joined by the Zenoh bridge, as real processes.
//!
//! Host A runs the paper's course as a realtime stack (`mfnav up`) and a
//! bridge sending `pose` and `scan` out; host B runs a bridge taking them
//! in. Each host has an iceoryx2 root of its own (`MFNAV_ICEORYX2_CONFIG`),
//! so B's processes can only see what came over Zenoh. Where the test may
//! create network namespaces (root), the hosts are two of them joined by a
//! veth pair with the test's own addresses; elsewhere they share the
//! loopback interface.
//!
//! `mfnav echo --receive-time` on both hosts gives every sample's arrival on
//! this machine's one monotonic clock, so the bridge's added latency is B's
//! arrival minus A's, per sequence number; `mfnav record` on B writes 5 s of
//! both topics to an MCAP file meanwhile. Then the remote bridge is killed,
//! and later (a new one running) the link is cut; A's rates and its
//! scan -> cmd_vel latency must not change. The machine's own stalls (a
//! [`StallProbe`] in this process sees them too) are left out of that
//! latency and counted.

use mfnav_testkit::{Child, StallProbe, unique_namespace, workspace_binary};
use serde_json::Value;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn now_ns() -> u64 {
    mfnav_plumbing::monotonic_ns()
}

/// Two network namespaces joined by a veth pair, removed on drop.
struct NetPair {
    names: [String; 2],
    /// Host A's side of the link, in A's namespace.
    link_a: String,
}

const ADDR_A: &str = "10.77.0.1";
const ADDR_B: &str = "10.77.0.2";

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("ip: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

impl NetPair {
    /// Creates the pair, or says why it cannot (no privileges, no `ip`).
    fn create() -> Result<Self, String> {
        let tag = format!("mfnb{}", std::process::id());
        let pair = NetPair {
            names: [format!("{tag}a"), format!("{tag}b")],
            link_a: "mfnva".into(),
        };
        let [a, b] = &pair.names;
        ip(&["netns", "add", a])?;
        // From here on, dropping `pair` removes what was made.
        ip(&["netns", "add", b])?;
        ip(&[
            "-n", a, "link", "add", "mfnva", "type", "veth", "peer", "name", "mfnvb", "netns", b,
        ])?;
        ip(&[
            "-n",
            a,
            "addr",
            "add",
            &format!("{ADDR_A}/30"),
            "dev",
            "mfnva",
        ])?;
        ip(&[
            "-n",
            b,
            "addr",
            "add",
            &format!("{ADDR_B}/30"),
            "dev",
            "mfnvb",
        ])?;
        for (ns, dev) in [(a, "mfnva"), (b, "mfnvb")] {
            ip(&["-n", ns, "link", "set", dev, "up"])?;
            ip(&["-n", ns, "link", "set", "lo", "up"])?;
        }
        Ok(pair)
    }

    fn cut(&self) -> Result<(), String> {
        ip(&["-n", &self.names[0], "link", "set", &self.link_a, "down"])
    }
}

impl Drop for NetPair {
    fn drop(&mut self) {
        for n in &self.names {
            let _ = ip(&["netns", "del", n]);
        }
    }
}

/// One host: its iceoryx2 root and, with a [`NetPair`], its network namespace.
struct Host {
    iceoryx2_config: PathBuf,
    netns: Option<String>,
}

impl Host {
    fn new(dir: &Path, name: &str, netns: Option<String>) -> Self {
        let config =
            mfnav_plumbing::write_own_iceoryx2_root(dir, &format!("iceoryx2-{name}")).unwrap();
        Host {
            iceoryx2_config: config,
            netns,
        }
    }

    fn command(&self, program: &Path) -> Command {
        let mut c = match &self.netns {
            Some(ns) => {
                let mut c = Command::new("ip");
                c.args(["netns", "exec", ns]).arg(program);
                c
            }
            None => Command::new(program),
        };
        c.env(mfnav_plumbing::ICEORYX2_CONFIG_ENV, &self.iceoryx2_config);
        c.env("RUST_LOG", "warn");
        c
    }
}

/// Arrival times (ns) of one topic at one echo, by a sequence field.
fn arrivals(echo: &mut Child, key: &str) -> HashMap<u64, u64> {
    echo.lines()
        .iter()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .filter_map(|v| Some((v[key].as_u64()?, v["received_ns"].as_u64()?)))
        .collect()
}

fn echo(host: &Host, mfnav: &Path, ns: &str, topic: &str, key: &str) -> Child {
    let mut c = host.command(mfnav);
    c.args(["echo", topic, "--namespace", ns, "--json", "--receive-time"])
        .args(["--field", key, "--field", "received_ns"]);
    Child::spawn(&format!("echo {topic}"), c).unwrap()
}

fn percentile(mut v: Vec<f64>, q: f64) -> f64 {
    assert!(!v.is_empty(), "no samples");
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Arrivals within [from, to) per second.
fn rate(a: &HashMap<u64, u64>, from: u64, to: u64) -> f64 {
    let n = a.values().filter(|t| (from..to).contains(*t)).count();
    n as f64 / ((to - from) as f64 * 1e-9)
}

/// scan -> cmd_vel latency (ms) of the commands that arrived in [from, to),
/// leaving out those whose scan -> command interval overlaps a stall of the
/// whole machine; also how many were left out.
fn pipeline_ms(
    scans: &HashMap<u64, u64>,
    cmds: &HashMap<u64, u64>,
    (from, to): (u64, u64),
    machine: &StallProbe,
) -> (Vec<f64>, usize) {
    let intervals: Vec<(u64, u64)> = cmds
        .iter()
        .filter(|(_, t)| (from..to).contains(*t))
        .filter_map(|(seq, t)| Some((*scans.get(seq)?, *t)))
        .collect();
    let kept: Vec<f64> = intervals
        .iter()
        .filter(|(scan, cmd)| !machine.overlaps(*scan, *cmd))
        .map(|(scan, cmd)| (*cmd as f64 - *scan as f64) * 1e-6)
        .collect();
    let left_out = intervals.len() - kept.len();
    (kept, left_out)
}

#[test]
fn a_remote_host_gets_pose_and_scan_through_bridges_and_losing_it_leaves_the_stack_alone() {
    // 10 ms: the probe's 1 ms sleeps overshoot by well under a millisecond
    // with the stack running; the machine's stalls seen here are 18-100 ms.
    let machine = StallProbe::start(Duration::from_millis(10));
    let mfnav = workspace_binary("mfnav");
    for b in ["mfnav-estimator", "mfnav-navigator", "mfnav-sim-driver"] {
        workspace_binary(b);
    }
    let ns = unique_namespace("bridge");
    let dir = std::env::temp_dir().join(&ns);
    std::fs::create_dir_all(&dir).unwrap();
    // MFNAV_TEST_LOOPBACK=1 runs the loopback variant where namespaces work.
    let net = match std::env::var_os("MFNAV_TEST_LOOPBACK").map_or_else(NetPair::create, |_| {
        Err("MFNAV_TEST_LOOPBACK is set".into())
    }) {
        Ok(n) => Some(n),
        Err(e) => {
            eprintln!(
                "no network namespaces here ({e}): the two hosts share the loopback interface"
            );
            None
        }
    };
    let (a, b) = match &net {
        Some(n) => (
            Host::new(&dir, "a", Some(n.names[0].clone())),
            Host::new(&dir, "b", Some(n.names[1].clone())),
        ),
        None => (Host::new(&dir, "a", None), Host::new(&dir, "b", None)),
    };
    // A free port on loopback; in the namespaces any port is free.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let addr_a = if net.is_some() { ADDR_A } else { "127.0.0.1" };
    let endpoint = format!("tcp/{addr_a}:{port}");

    // Host A: the stack and its bridge.
    let mut up = a.command(&mfnav);
    up.arg("up")
        .arg(repo().join("deploy/fmt-course-realtime.toml"))
        .args(["--namespace", &ns, "--quiet"]);
    let _stack = Child::spawn("stack", up).unwrap();
    let bridge_a_cmd = || {
        let mut c = a.command(&mfnav);
        c.args([
            "bridge",
            "--namespace",
            &ns,
            "--out",
            "pose",
            "--out",
            "scan",
        ])
        .args(["--listen", &endpoint, "--no-multicast", "--report-s", "0"]);
        c
    };
    let mut bridge_a = Child::spawn("bridge A", bridge_a_cmd()).unwrap();
    let bridge_b = || {
        let mut c = b.command(&mfnav);
        c.args(["bridge", "--namespace", &ns, "--in", "pose", "--in", "scan"])
            .args(["--connect", &endpoint, "--no-multicast", "--report-s", "0"]);
        Child::spawn("bridge B", c).unwrap()
    };
    let mut remote = bridge_b();

    let mut a_scan = echo(&a, &mfnav, &ns, "scan", "seq");
    let mut a_pose = echo(&a, &mfnav, &ns, "pose", "seq");
    let mut a_cmd = echo(&a, &mfnav, &ns, "cmd_vel", "scan_seq");
    let mut b_scan = echo(&b, &mfnav, &ns, "scan", "seq");
    let mut b_pose = echo(&b, &mfnav, &ns, "pose", "seq");

    // Up when poses arrive on B.
    assert!(
        b_pose
            .wait_for_line(Duration::from_secs(60), |l| l.contains("received_ns"))
            .is_some(),
        "no pose reached host B within 60 s"
    );
    let settle = |d: f64| std::thread::sleep(Duration::from_secs_f64(d));
    settle(1.0);
    // `mfnav record` on the remote host, through its bridge, during phase 1.
    let recording = dir.join("remote.mcap");
    let record_json = dir.join("remote-record.json");
    let mut recorder = {
        let mut c = b.command(&mfnav);
        c.arg("record")
            .arg("-o")
            .arg(&recording)
            .args([
                "--namespace",
                &ns,
                "--topics",
                "scan,pose",
                "--duration-s",
                "5",
            ])
            .arg("--json")
            .arg(&record_json);
        Child::spawn("record on B", c).unwrap()
    };
    let p1 = (now_ns(), {
        settle(8.0);
        now_ns()
    });
    let recorded = recorder.wait_timeout(Duration::from_secs(20));
    assert!(
        recorded.is_some_and(|s| s.success()),
        "mfnav record on host B: {recorded:?}"
    );

    // Kill the remote bridge.
    remote.signal(libc::SIGKILL);
    settle(0.5);
    let p2 = (now_ns(), {
        settle(6.0);
        now_ns()
    });

    // A new remote bridge, then the link cut under it.
    remote = bridge_b();
    let back = Instant::now();
    loop {
        let n = arrivals(&mut b_scan, "seq")
            .values()
            .filter(|t| **t > p2.1)
            .count();
        if n >= 20 {
            break;
        }
        assert!(
            back.elapsed() < Duration::from_secs(30),
            "a restarted bridge B gets no scans"
        );
        settle(0.2);
    }
    match &net {
        Some(n) => n.cut().unwrap(),
        // On loopback, the nearest to a dead link: the remote bridge stops
        // reading (its socket fills, A's sends congest).
        None => remote.signal(libc::SIGSTOP),
    }
    settle(0.5);
    let p3 = (now_ns(), {
        settle(6.0);
        now_ns()
    });
    if net.is_none() {
        remote.signal(libc::SIGCONT);
    }

    let a_scans = arrivals(&mut a_scan, "seq");
    let a_poses = arrivals(&mut a_pose, "seq");
    let a_cmds = arrivals(&mut a_cmd, "scan_seq");
    let b_scans = arrivals(&mut b_scan, "seq");
    let b_poses = arrivals(&mut b_pose, "seq");

    // What B's recorder wrote: 5 s of both topics at the stack's 40 Hz.
    let summary: Value = serde_json::from_slice(&std::fs::read(&record_json).unwrap()).unwrap();
    for topic in ["scan", "pose"] {
        let n = summary["samples"][topic].as_u64().unwrap_or(0);
        assert!(n >= 180, "B recorded {n} {topic} samples in 5 s: {summary}");
    }
    assert_eq!(summary["malformed_dropped"], 0, "{summary}");
    assert!(
        std::fs::metadata(&recording).unwrap().len() > 100_000,
        "{summary}"
    );

    // Phase 1: B gets (nearly) every sample A has, with little added latency.
    let mut report = vec![format!(
        "mfnav record on B, 5 s: {} scans, {} poses",
        summary["samples"]["scan"], summary["samples"]["pose"]
    )];
    let mut failures: Vec<String> = Vec::new();
    let mut check = |ok: bool, what: String| {
        if !ok {
            failures.push(what);
        }
    };
    for (topic, local, far) in [("scan", &a_scans, &b_scans), ("pose", &a_poses, &b_poses)] {
        let in_p1: Vec<(&u64, &u64)> = local
            .iter()
            .filter(|(_, t)| (p1.0..p1.1).contains(*t))
            .collect();
        let added_us: Vec<f64> = in_p1
            .iter()
            .filter_map(|(seq, t)| Some((*far.get(seq)? as f64 - **t as f64) * 1e-3))
            .collect();
        let got = added_us.len() as f64 / in_p1.len() as f64;
        let p50 = percentile(added_us.clone(), 0.5);
        let p99 = percentile(added_us, 0.99);
        let (rate_a, rate_b) = (rate(local, p1.0, p1.1), rate(far, p1.0, p1.1));
        report.push(format!(
            "{topic}: A {rate_a:.1} Hz, B {rate_b:.1} Hz, {:.1} % reached B; added latency p50 {p50:.0} us, p99 {p99:.0} us",
            got * 100.0
        ));
        check(
            rate_a > 36.0,
            format!("{topic}: the stack runs at {rate_a:.1} Hz, not 40"),
        );
        check(
            got >= 0.98,
            format!(
                "{topic}: only {:.1} % of A's samples reached B",
                got * 100.0
            ),
        );
        // The goal is 200 us; on this machine class Zenoh alone
        // needs more at 40 Hz on idle cores (README, "Beyond one host"), so
        // the test checks that nothing queues or batches samples (which
        // would show tens of milliseconds) and reports the figure.
        check(
            p50 <= 5000.0,
            format!("{topic}: the bridges add {p50:.0} us at the median (> 5 ms: queued?)"),
        );
    }

    // Phases 2 and 3: the local stack is unchanged.
    let (pipe1, out1) = pipeline_ms(&a_scans, &a_cmds, p1, &machine);
    let (p99_1, n1) = (percentile(pipe1.clone(), 0.99), pipe1.len());
    for (what, p) in [("remote bridge killed", p2), ("link cut", p3)] {
        let scan_hz = rate(&a_scans, p.0, p.1);
        let pose_hz = rate(&a_poses, p.0, p.1);
        let (pipe, left_out) = pipeline_ms(&a_scans, &a_cmds, p, &machine);
        let p99 = percentile(pipe.clone(), 0.99);
        report.push(format!(
            "{what}: A scan {scan_hz:.1} Hz, pose {pose_hz:.1} Hz, scan->cmd_vel p99 {p99:.2} ms ({} cmds, {left_out} left out for a machine stall; with the remote host {p99_1:.2} ms, {n1} cmds, {out1} left out)",
            pipe.len()
        ));
        check(
            scan_hz > 36.0 && pose_hz > 36.0,
            format!("{what}: A's rates fell: scan {scan_hz:.1} Hz, pose {pose_hz:.1} Hz"),
        );
        // Not a speed figure (those are `mfnav bench`'s), a stall detector:
        // a stack blocked by its bridge would show tens of ms. A stall of
        // the whole machine shows the same, so the commands it delayed are
        // left out; there are a few in a run (one stall delays 2-4), and a
        // machine that stalls under a tenth of the commands cannot be told
        // from a bridge that does.
        check(
            left_out * 10 <= pipe.len(),
            format!(
                "{what}: the machine stalled during {left_out} of {} commands: too noisy to judge the stack",
                pipe.len() + left_out
            ),
        );
        check(
            p99 <= 2.0 * p99_1 + 2.0,
            format!(
                "{what}: scan->cmd_vel p99 {p99:.2} ms against {p99_1:.2} ms with the remote host"
            ),
        );
    }
    let stalls = machine.stalls();
    report.push(format!(
        "machine stalls seen by the test process (> 10 ms): {} (longest {:.0} ms)",
        stalls.len(),
        stalls
            .iter()
            .map(|(a, b)| (b - a) as f64 * 1e-6)
            .fold(0.0, f64::max)
    ));
    let mode = if net.is_some() {
        "two network namespaces (veth)"
    } else {
        "loopback"
    };
    eprintln!("bridge test over {mode}:\n  {}", report.join("\n  "));
    // Both bridges end cleanly on SIGTERM (traffic flowing on A's side).
    for (name, bridge) in [("bridge A", &mut bridge_a), ("bridge B", &mut remote)] {
        let status = bridge.terminate(Duration::from_secs(5));
        check(
            status.success(),
            format!("{name} did not end cleanly on SIGTERM: {status}"),
        );
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
