//! `mfnav echo TOPIC`: typed printing of a topic.

use anyhow::{Context, bail};
use ipc_types::*;
use mfnav_plumbing::{Control, LoopEvent, Stack, Subscriber, WaitLoop};
use serde_json::{Value, json};

/// Arguments of `mfnav echo`.
#[derive(clap::Args)]
pub struct EchoArgs {
    /// Topic: scan, odom, gnss, pose, waypoints, particles, cmd_vel, nav_status, ground_truth.
    topic: String,
    /// Namespace of the stack.
    #[arg(long, default_value = DEFAULT_NAMESPACE)]
    namespace: String,
    /// One JSON object per line instead of text.
    #[arg(long)]
    json: bool,
    /// Stop after this many samples.
    #[arg(long)]
    count: Option<u64>,
    /// Print only these fields (repeatable): a dotted path into the sample
    /// as `--json` shows it, array elements by index (`pose.x`,
    /// `covariance.0`, `waypoints.2.corrected`).
    #[arg(long = "field", value_name = "PATH")]
    fields: Vec<String>,
    /// Add `received_ns`: this host's CLOCK_MONOTONIC when the sample was
    /// taken from shared memory (two echoes of one topic, on the two ends
    /// of a bridge, give the bridge's added latency per sequence number).
    #[arg(long)]
    receive_time: bool,
}

/// The value at a dotted `path` of `v` (`None` when there is none).
fn select<'a>(v: &'a Value, path: &str) -> Option<&'a Value> {
    path.split('.').try_fold(v, |v, key| match v {
        Value::Object(map) => map.get(key),
        Value::Array(items) => key.parse::<usize>().ok().and_then(|i| items.get(i)),
        _ => None,
    })
}

/// The sample restricted to `fields`: an object of path -> value for
/// `--json`, the values separated by spaces for text; a path the sample
/// does not have is an error naming it and the fields it has.
fn project(v: &Value, fields: &[String], json: bool) -> anyhow::Result<String> {
    let mut picked = Vec::with_capacity(fields.len());
    for f in fields {
        let Some(x) = select(v, f) else {
            let top: Vec<&str> = v
                .as_object()
                .map(|m| m.keys().map(String::as_str).collect())
                .unwrap_or_default();
            bail!(
                "no field {f:?} in the sample; its fields: {}",
                top.join(", ")
            );
        };
        picked.push((f.clone(), x.clone()));
    }
    Ok(if json {
        Value::Object(picked.into_iter().collect()).to_string()
    } else {
        // In the order asked for.
        picked
            .iter()
            .map(|(_, x)| match x {
                Value::String(s) => s.clone(),
                other => other.to_string(),
            })
            .collect::<Vec<_>>()
            .join(" ")
    })
}

fn pose_json(p: &Pose2D) -> Value {
    json!({"x": p.x, "y": p.y, "yaw": p.yaw})
}

/// A JSON rendering of each message type (counts respected, big arrays summarised).
trait Render: Message + Sized {
    fn render(&self) -> Value;
}

impl Render for LaserScan {
    fn render(&self) -> Value {
        let r = self.ranges();
        let valid = r
            .iter()
            .filter(|v| v.is_finite() && **v >= self.range_min && **v <= self.range_max)
            .count();
        json!({"seq": self.header.seq, "stamp_ns": self.header.stamp_ns,
               "angle_min": self.angle_min, "angle_max": self.angle_max,
               "angle_increment": self.angle_increment, "range_min": self.range_min,
               "range_max": self.range_max, "beam_count": self.beam_count,
               "valid_beams": valid, "mount": pose_json(&self.mount), "ranges": r})
    }
}
impl Render for Odometry {
    fn render(&self) -> Value {
        json!({"seq": self.header.seq, "stamp_ns": self.header.stamp_ns,
               "pose": pose_json(&self.pose), "linear": self.linear, "angular": self.angular})
    }
}
impl Render for GnssFix {
    fn render(&self) -> Value {
        json!({"seq": self.header.seq, "stamp_ns": self.header.stamp_ns, "x": self.x, "y": self.y,
               "covariance": self.covariance, "fix_quality": self.fix_quality})
    }
}
impl Render for PoseEstimate {
    fn render(&self) -> Value {
        json!({"seq": self.header.seq, "stamp_ns": self.header.stamp_ns,
               "pose": pose_json(&self.pose), "covariance": self.covariance,
               "effective_sample_size": self.effective_sample_size,
               "particle_count": self.particle_count, "scan_seq": self.scan_seq,
               "odom_seq": self.odom_seq, "feedback_applied": self.feedback_applied(),
               "lost": self.lost(), "beam_match": self.beam_match,
               "hypothesis_weight": self.hypothesis_weight})
    }
}
impl Render for WaypointStates {
    fn render(&self) -> Value {
        let wps: Vec<Value> = self
            .valid()
            .iter()
            .map(|w| {
                json!({"nominal": [w.nominal_x, w.nominal_y],
                       "corrected": [w.corrected_x, w.corrected_y],
                       "covariance": w.covariance, "constraint": w.constraint, "status": w.status})
            })
            .collect();
        json!({"seq": self.header.seq, "stamp_ns": self.header.stamp_ns,
               "active_index": self.active_index, "count": self.count, "waypoints": wps})
    }
}
impl Render for ParticleCloud {
    fn render(&self) -> Value {
        json!({"seq": self.header.seq, "stamp_ns": self.header.stamp_ns,
               "pose_count": self.pose_count, "waypoint_count": self.waypoint_count,
               "waypoint_index": self.waypoint_index})
    }
}
impl Render for VelocityCommand {
    fn render(&self) -> Value {
        json!({"seq": self.header.seq, "stamp_ns": self.header.stamp_ns,
               "linear": self.linear, "angular": self.angular,
               "pose_seq": self.pose_seq, "scan_seq": self.scan_seq})
    }
}
impl Render for NavStatus {
    fn render(&self) -> Value {
        let state = NavState::from_code(self.state)
            .map(|s| format!("{s:?}"))
            .unwrap_or_default();
        json!({"seq": self.header.seq, "stamp_ns": self.header.stamp_ns, "state": state,
               "active_waypoint": self.active_waypoint,
               "distance_to_waypoint": self.distance_to_waypoint,
               "local_minima": self.local_minima, "stale_stops": self.stale_stops,
               "skip_request": self.skip_request})
    }
}
impl Render for GroundTruth {
    fn render(&self) -> Value {
        json!({"seq": self.header.seq, "stamp_ns": self.header.stamp_ns,
               "pose": pose_json(&self.pose), "linear": self.linear, "angular": self.angular,
               "world_state": self.world_state})
    }
}

fn text_line(v: &Value) -> String {
    match v {
        Value::Object(map) => map
            .iter()
            .filter(|(k, _)| *k != "ranges")
            .map(|(k, v)| format!("{k}={}", v))
            .collect::<Vec<_>>()
            .join(" "),
        other => other.to_string(),
    }
}

fn echo<M: Render>(stack: &Stack, args: &EchoArgs) -> anyhow::Result<()> {
    let sub: Subscriber<M> = stack.subscriber::<M>()?;
    let mut waits = WaitLoop::new();
    waits.input(sub.listener(), None);
    let mut printed = 0u64;
    let limit = args.count.unwrap_or(u64::MAX);
    // Late joiners get the history of topics that keep one (waypoints, status).
    let handle = |printed: &mut u64| -> anyhow::Result<bool> {
        let mut bad_field = None;
        sub.drain(|m| {
            if *printed >= limit || bad_field.is_some() {
                return;
            }
            let received = mfnav_plumbing::monotonic_ns();
            let mut v = m.render();
            if args.receive_time {
                v["received_ns"] = json!(received);
            }
            if !args.fields.is_empty() {
                match project(&v, &args.fields, args.json) {
                    Ok(line) => println!("{line}"),
                    Err(e) => bad_field = Some(e),
                }
            } else if args.json {
                println!("{v}");
            } else {
                println!("{}", text_line(&v));
            }
            *printed += 1;
        })?;
        if let Some(e) = bad_field {
            return Err(e);
        }
        Ok(*printed >= limit)
    };
    if handle(&mut printed)? {
        return Ok(());
    }
    announce_wait(&sub);
    let mut failure = None;
    waits
        .run(|event| match event {
            LoopEvent::Ready(_) => match handle(&mut printed) {
                Ok(true) => Control::Stop,
                Ok(false) => Control::Continue,
                Err(e) => {
                    failure = Some(e);
                    Control::Stop
                }
            },
            _ => Control::Continue,
        })
        .context("wait loop")?;
    if sub.dropped() > 0 {
        eprintln!("mfnav echo: dropped {} malformed samples", sub.dropped());
    }
    if sub.missed() > 0 {
        eprintln!(
            "mfnav echo: missed {} samples (overwritten in its buffer while it was behind)",
            sub.missed()
        );
    }
    failure.map_or(Ok(()), Err)
}

/// Says on stderr what the command waits for when nothing publishes yet, so
/// a silent terminal is never a mystery.
fn announce_wait<M: Message>(sub: &Subscriber<M>) {
    if sub.publisher_count() == 0 {
        eprintln!(
            "waiting for a publisher on {} (no process publishes it yet)",
            sub.service()
        );
    }
}

fn parse_topic(name: &str) -> anyhow::Result<Topic> {
    match Topic::parse(name) {
        Some(t) => Ok(t),
        None => bail!(
            "unknown topic {name:?}; topics are: {}",
            Topic::ALL.map(|t| t.as_str()).join(", ")
        ),
    }
}

/// Runs `mfnav echo`.
pub fn run(args: EchoArgs) -> anyhow::Result<()> {
    let topic = parse_topic(&args.topic)?;
    let stack = Stack::open(&args.namespace, "mfnav-echo")?;
    with_message_type!(topic, M => echo::<M>(&stack, &args))
}

/// Arguments of `mfnav hz` (iceoryx2's own `iox2` tool lists services but
/// has no rate command in 0.10).
#[derive(clap::Args)]
pub struct HzArgs {
    /// Topic: scan, odom, gnss, pose, waypoints, particles, cmd_vel, nav_status, ground_truth.
    topic: String,
    /// Namespace of the stack.
    #[arg(long, default_value = DEFAULT_NAMESPACE)]
    namespace: String,
    /// Seconds per report.
    #[arg(long = "window-s", alias = "window", default_value_t = 1.0)]
    window: f64,
    /// Stop after this many reports.
    #[arg(long)]
    count: Option<u64>,
    /// One JSON object per report instead of text.
    #[arg(long)]
    json: bool,
}

/// Statistics of the intervals between consecutive samples' stamps, ms.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Intervals {
    min: f64,
    mean: f64,
    max: f64,
    std: f64,
}

fn interval_stats(stamps: &[u64]) -> Option<Intervals> {
    let d: Vec<f64> = stamps
        .windows(2)
        .map(|w| (w[1] as f64 - w[0] as f64) * 1e-6)
        .collect();
    if d.is_empty() {
        return None;
    }
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / d.len() as f64;
    Some(Intervals {
        min: d.iter().copied().fold(f64::INFINITY, f64::min),
        mean,
        max: d.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        std: var.sqrt(),
    })
}

fn hz<M: Message>(stack: &Stack, args: &HzArgs) -> anyhow::Result<()> {
    let sub: Subscriber<M> = stack.subscriber::<M>()?;
    announce_wait(&sub);
    let mut waits = WaitLoop::new();
    let input = waits.input(sub.listener(), None);
    let window = std::time::Duration::from_secs_f64(args.window.max(0.01));
    let timer = waits.timer(window);
    let mut stamps: Vec<u64> = Vec::new();
    let mut reports = 0u64;
    let mut since = std::time::Instant::now();
    waits.try_run(|event| -> anyhow::Result<Control> {
        if event == LoopEvent::Ready(input) {
            sub.drain(|m| stamps.push(m.header().stamp_ns))?;
        }
        if event != LoopEvent::Timer(timer) {
            return Ok(Control::Continue);
        }
        let wall = since.elapsed().as_secs_f64();
        let n = stamps.len();
        let intervals = interval_stats(&stamps);
        let stamped = intervals.filter(|i| i.mean > 0.0).map(|i| 1000.0 / i.mean);
        if args.json {
            let v = json!({
                "service": sub.service(), "samples": n, "wall_s": wall,
                "hz_wall": n as f64 / wall, "hz_stamps": stamped,
                "interval_ms": intervals.map(|i| json!({
                    "min": i.min, "mean": i.mean, "max": i.max, "std": i.std})),
                "malformed_dropped": sub.dropped(), "missed": sub.missed(),
            });
            println!("{v}");
        } else {
            let spread = intervals.map_or(String::new(), |i| {
                format!(
                    "; intervals min {:.2} mean {:.2} max {:.2} std {:.2} ms",
                    i.min, i.mean, i.max, i.std
                )
            });
            println!(
                "{}: {:.1} Hz wall, {} by stamps, {n} samples in {wall:.2} s{spread}, {} malformed dropped, {} missed",
                sub.service(),
                n as f64 / wall,
                stamped.map_or("-".to_string(), |r| format!("{r:.1} Hz")),
                sub.dropped(),
                sub.missed()
            );
        }
        stamps.clear();
        since = std::time::Instant::now();
        reports += 1;
        Ok(if args.count.is_some_and(|c| reports >= c) {
            Control::Stop
        } else {
            Control::Continue
        })
    })?;
    Ok(())
}

/// Runs `mfnav hz`.
pub fn run_hz(args: HzArgs) -> anyhow::Result<()> {
    let topic = parse_topic(&args.topic)?;
    let stack = Stack::open(&args.namespace, "mfnav-hz")?;
    with_message_type!(topic, M => hz::<M>(&stack, &args))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_selected_by_path() {
        let v = json!({"seq": 3, "pose": {"x": 1.5, "y": -2.0}, "covariance": [1.0, 2.0],
                       "state": "Driving"});
        let f = |paths: &[&str], json| {
            let paths: Vec<String> = paths.iter().map(|p| p.to_string()).collect();
            project(&v, &paths, json)
        };
        assert_eq!(f(&["pose.x", "covariance.1"], false).unwrap(), "1.5 2.0");
        assert_eq!(f(&["state"], false).unwrap(), "Driving");
        let picked: Value = serde_json::from_str(&f(&["seq", "pose.y"], true).unwrap()).unwrap();
        assert_eq!(picked, json!({"seq": 3, "pose.y": -2.0}));
        let e = f(&["pose.z"], false).unwrap_err().to_string();
        assert!(e.contains("pose.z") && e.contains("covariance"), "{e}");
        assert!(f(&["covariance.7"], false).is_err());
    }

    #[test]
    fn interval_statistics() {
        assert_eq!(interval_stats(&[5]), None);
        let i = interval_stats(&[0, 25_000_000, 50_000_000, 80_000_000]).unwrap();
        assert!((i.min - 25.0).abs() < 1e-9 && (i.max - 30.0).abs() < 1e-9);
        assert!((i.mean - 80.0 / 3.0).abs() < 1e-9);
        assert!(i.std > 2.0 && i.std < 2.5, "{i:?}");
    }
}
