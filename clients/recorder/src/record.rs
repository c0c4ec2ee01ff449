//! `mfnav record`: the stack's topics into an MCAP file.

use crate::encode::*;
use anyhow::Context;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::ipc;
use ipc_types::*;
use mfnav_plumbing::{Control, LoopEvent, Stack, Subscriber, WaitLoop};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::PathBuf;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Arguments of `mfnav record`.
#[derive(clap::Args, Debug, Clone)]
pub struct RecordArgs {
    /// Output MCAP file.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Namespace of the stack.
    #[arg(long, default_value = DEFAULT_NAMESPACE)]
    pub namespace: String,
    /// Topics to record, comma-separated (default: all).
    #[arg(long, value_delimiter = ',')]
    pub topics: Vec<String>,
    /// Stop after this many seconds (default: until SIGINT/SIGTERM).
    #[arg(long)]
    pub duration_s: Option<f64>,
    /// Stop once nothing arrived for this many seconds after the first sample.
    #[arg(long)]
    pub idle_stop_s: Option<f64>,
    /// Stop after this many samples in all.
    #[arg(long)]
    pub max_messages: Option<u64>,
    /// Also write what was recorded as JSON here (`-`: standard output):
    /// the file, samples per topic, their total, malformed samples dropped.
    #[arg(long, value_name = "PATH")]
    pub json: Option<PathBuf>,
}

/// What a recording holds.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecordSummary {
    /// Samples written per topic.
    pub per_topic: BTreeMap<String, u64>,
    /// Malformed samples dropped (failed `validate()`).
    pub dropped: u64,
}

/// One sample taken from shared memory, to be encoded and written by the
/// writer thread (the wait loop only copies, so it keeps up with the stack).
struct Pending {
    raw_channel: u16,
    topic: Topic,
    seq: u64,
    stamp_ns: u64,
    /// Wall clock at receipt, nanoseconds since the Unix epoch (the MCAP log time).
    received_ns: u64,
    msg: Box<dyn Encodable + Send>,
}

type Render<M> = fn(&M, &Channels) -> Vec<(u16, Value)>;

/// The channel ids of one topic (plus the shared `/tf`).
#[derive(Clone, Copy)]
struct Channels {
    viewer: u16,
    tf: u16,
}

trait Encodable {
    fn raw(&self) -> &[u8];
    fn viewer(&self) -> Vec<(u16, Value)>;
}

struct Held<M: Message> {
    m: Box<M>,
    render: Render<M>,
    channels: Channels,
}

impl<M: Message> Encodable for Held<M> {
    fn raw(&self) -> &[u8] {
        raw_bytes(&*self.m)
    }
    fn viewer(&self) -> Vec<(u16, Value)> {
        (self.render)(&self.m, &self.channels)
    }
}

trait AnyTap {
    fn listener(&self) -> &Listener<ipc::Service>;
    fn drain(&self, out: &mut Vec<Pending>) -> anyhow::Result<()>;
    fn dropped(&self) -> u64;
}

struct Tap<M: Message> {
    sub: Subscriber<M>,
    raw_channel: u16,
    channels: Channels,
    render: Render<M>,
}

impl<M: Message + Send> AnyTap for Tap<M> {
    fn listener(&self) -> &Listener<ipc::Service> {
        self.sub.listener()
    }
    fn drain(&self, out: &mut Vec<Pending>) -> anyhow::Result<()> {
        self.sub.drain(|m| {
            // A heap copy of the sample (no large value on the stack).
            let mut copy = zeroed::<M>();
            bytemuck::bytes_of_mut(&mut *copy).copy_from_slice(m.as_bytes());
            out.push(Pending {
                raw_channel: self.raw_channel,
                topic: M::TOPIC,
                seq: m.header().seq,
                stamp_ns: m.header().stamp_ns,
                received_ns: wall_ns(),
                msg: Box::new(Held::<M> {
                    m: copy,
                    render: self.render,
                    channels: self.channels,
                }),
            });
        })?;
        Ok(())
    }
    fn dropped(&self) -> u64 {
        self.sub.dropped()
    }
}

/// Causal order of the pipeline: inputs before the outputs computed from them.
const CAUSAL_ORDER: [Topic; 9] = [
    Topic::Odom,
    Topic::Gnss,
    Topic::GroundTruth,
    Topic::Scan,
    Topic::Waypoints,
    Topic::Pose,
    Topic::Particles,
    Topic::CmdVel,
    Topic::NavStatus,
];

fn causal_rank(t: Topic) -> usize {
    CAUSAL_ORDER
        .iter()
        .position(|c| *c == t)
        .unwrap_or(CAUSAL_ORDER.len())
}

struct Schemas {
    raw: BTreeMap<&'static str, u16>,
}

fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// Records until a stop condition or SIGINT/SIGTERM; see [`RecordArgs`].
pub fn record(args: RecordArgs) -> anyhow::Result<()> {
    let json = args.json.as_ref().map(mfnav_output::Output::new);
    if let Some(out) = &json {
        out.check()?;
    }
    let output = args.output.display().to_string();
    let summary = record_with_summary(args)?;
    let total: u64 = summary.per_topic.values().sum();
    eprintln!(
        "mfnav record: {total} samples to {output} ({}); {} malformed dropped",
        per_topic_text(&summary.per_topic),
        summary.dropped
    );
    if let Some(out) = json {
        let v = serde_json::json!({
            "output": output, "samples": summary.per_topic, "total": total,
            "malformed_dropped": summary.dropped,
        });
        out.write(format!("{v}\n"))?;
    }
    Ok(())
}

/// `scan 400, odom 500`: counts per topic for a summary line.
pub(crate) fn per_topic_text(counts: &BTreeMap<String, u64>) -> String {
    if counts.is_empty() {
        return "nothing".into();
    }
    counts
        .iter()
        .map(|(t, n)| format!("{t} {n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// [`record`], returning what was written.
pub fn record_with_summary(args: RecordArgs) -> anyhow::Result<RecordSummary> {
    let topics = crate::parse_topics(&args.topics)?;
    let file = std::fs::File::create(&args.output)
        .with_context(|| format!("creating {}", args.output.display()))?;
    let mut writer = mcap::WriteOptions::new()
        .compression(None)
        .profile("")
        .library(concat!("mfnav-recorder ", env!("CARGO_PKG_VERSION")))
        .create(BufWriter::new(file))
        .context("starting the MCAP file")?;

    let stack = Stack::open(&args.namespace, "mfnav-record")?;
    let scan_schema = writer.add_schema(
        "foxglove.LaserScan",
        "jsonschema",
        &foxglove_laser_scan_schema(),
    )?;
    let pif_schema = writer.add_schema(
        "foxglove.PoseInFrame",
        "jsonschema",
        &foxglove_pose_in_frame_schema(),
    )?;
    let tf_schema = writer.add_schema(
        "foxglove.FrameTransform",
        "jsonschema",
        &foxglove_frame_transform_schema(),
    )?;
    let tf = writer.add_channel(tf_schema, "/tf", "json", &BTreeMap::new())?;

    let taps = open_taps(&stack, &mut writer, &topics, [scan_schema, pif_schema], tf)?;
    // The writer thread encodes and writes; the wait loop only copies out of
    // shared memory. Drain order is reversed causal order (taps are in it),
    // writing goes in causal order, so an output is never written before the
    // inputs that were sent before it.
    let (tx, rx) = std::sync::mpsc::channel::<Vec<Pending>>();
    let writer_thread = std::thread::spawn(move || write_all(writer, rx));
    let pass = || -> anyhow::Result<Vec<Pending>> {
        let mut per_tap: Vec<Vec<Pending>> = Vec::with_capacity(taps.len());
        for tap in &taps {
            let mut out = Vec::new();
            tap.drain(&mut out)?;
            per_tap.push(out);
        }
        let mut batch: Vec<Pending> = per_tap.into_iter().rev().flatten().collect();
        // A pass may also catch what the producers sent while it drained
        // (odometry of the next tick after the scan it drained). Within a
        // pass, order by stamp, ties in causal order (the sort is stable, so
        // each topic stays in sequence): a tick's odometry is stamped at or
        // before its scan, the next tick's after.
        batch.sort_by_key(|p| (p.stamp_ns, causal_rank(p.topic)));
        Ok(batch)
    };

    let mut waits = WaitLoop::new();
    for tap in &taps {
        waits.input(tap.listener(), None);
    }
    waits.timer(Duration::from_millis(100));
    let started = Instant::now();
    let mut last_sample: Option<Instant> = None;
    let mut total = 0u64;
    let mut failure = None;
    tracing::info!(namespace = %args.namespace, output = %args.output.display(), "recording");
    waits.run(|event| {
        match pass() {
            Ok(batch) => {
                let n = batch.len() as u64;
                total += n;
                if n > 0 {
                    last_sample = Some(Instant::now());
                    if tx.send(batch).is_err() {
                        // The writer failed; its error is reported below.
                        return Control::Stop;
                    }
                }
            }
            Err(e) => {
                failure = Some(e);
                return Control::Stop;
            }
        }
        if matches!(event, LoopEvent::Timer(_)) || args.max_messages.is_some() {
            let timed_out = args
                .duration_s
                .is_some_and(|d| started.elapsed().as_secs_f64() >= d);
            let idle = match (args.idle_stop_s, last_sample) {
                (Some(d), Some(t)) => t.elapsed().as_secs_f64() >= d,
                _ => false,
            };
            let full = args.max_messages.is_some_and(|m| total >= m);
            if timed_out || idle || full {
                return Control::Stop;
            }
        }
        Control::Continue
    })?;
    if let Some(e) = failure {
        return Err(e.context("recording failed"));
    }
    let rest = pass()?;
    if !rest.is_empty() {
        let _ = tx.send(rest);
    }
    drop(tx);
    let mut summary = writer_thread
        .join()
        .map_err(|_| anyhow::anyhow!("the MCAP writer thread panicked"))??;
    summary.dropped = taps.iter().map(|t| t.dropped()).sum();
    Ok(summary)
}

/// Opens a tap (subscriber and MCAP channels) for every topic to record,
/// in causal order reversed, so odometry (what a lockstep driver counts
/// subscribers on) is opened last, once everything else is.
fn open_taps(
    stack: &Stack,
    writer: &mut mcap::Writer<BufWriter<std::fs::File>>,
    topics: &[Topic],
    [scan_schema, pif_schema]: [u16; 2],
    tf: u16,
) -> anyhow::Result<Vec<Box<dyn AnyTap>>> {
    let no_meta = BTreeMap::new();
    let mut schemas = Schemas {
        raw: BTreeMap::new(),
    };
    let writer = &mut *writer;
    let mut taps: Vec<Box<dyn AnyTap>> = Vec::new();
    for topic in CAUSAL_ORDER
        .iter()
        .rev()
        .copied()
        .filter(|t| topics.contains(t))
    {
        let tap: Box<dyn AnyTap> = match topic {
            Topic::Scan => {
                let viewer =
                    writer.add_channel(scan_schema, &viewer_topic(topic), "json", &no_meta)?;
                tap::<LaserScan>(stack, writer, &mut schemas, viewer, tf, |m, c| {
                    vec![(c.viewer, scan_json(m))]
                })?
            }
            Topic::Pose => {
                let viewer =
                    writer.add_channel(pif_schema, &viewer_topic(topic), "json", &no_meta)?;
                tap::<PoseEstimate>(stack, writer, &mut schemas, viewer, tf, |m, c| {
                    let s = m.header.stamp_ns;
                    vec![
                        (c.viewer, pose_in_frame_json(s, "map", &m.pose)),
                        (c.tf, transform_json(s, "map", "base_link", &m.pose)),
                    ]
                })?
            }
            Topic::GroundTruth => {
                let viewer =
                    writer.add_channel(pif_schema, &viewer_topic(topic), "json", &no_meta)?;
                tap::<GroundTruth>(stack, writer, &mut schemas, viewer, tf, |m, c| {
                    let s = m.header.stamp_ns;
                    vec![
                        (c.viewer, pose_in_frame_json(s, "map", &m.pose)),
                        (c.tf, transform_json(s, "map", "base_link_truth", &m.pose)),
                    ]
                })?
            }
            Topic::Odom => own::<Odometry>(stack, writer, &mut schemas, tf, "mfnav.Odometry")?,
            Topic::Gnss => own::<GnssFix>(stack, writer, &mut schemas, tf, "mfnav.GnssFix")?,
            Topic::Waypoints => {
                own::<WaypointStates>(stack, writer, &mut schemas, tf, "mfnav.WaypointStates")?
            }
            Topic::Particles => {
                own::<ParticleCloud>(stack, writer, &mut schemas, tf, "mfnav.ParticleCloud")?
            }
            Topic::CmdVel => {
                own::<VelocityCommand>(stack, writer, &mut schemas, tf, "mfnav.VelocityCommand")?
            }
            Topic::NavStatus => {
                own::<NavStatus>(stack, writer, &mut schemas, tf, "mfnav.NavStatus")?
            }
        };
        taps.push(tap);
    }
    Ok(taps)
}

/// The writer thread: encodes and writes every batch, in order, then
/// finishes the file.
fn write_all(
    mut writer: mcap::Writer<BufWriter<std::fs::File>>,
    rx: std::sync::mpsc::Receiver<Vec<Pending>>,
) -> anyhow::Result<RecordSummary> {
    let mut summary = RecordSummary::default();
    let mut last_log_time = 0u64;
    for batch in rx {
        for p in batch {
            let log_time = p.received_ns.max(last_log_time);
            last_log_time = log_time;
            let header = |channel_id| mcap::records::MessageHeader {
                channel_id,
                sequence: p.seq as u32,
                log_time,
                publish_time: p.stamp_ns,
            };
            writer.write_to_known_channel(&header(p.raw_channel), p.msg.raw())?;
            for (ch, v) in p.msg.viewer() {
                let json = serde_json::to_vec(&v).expect("JSON values serialise");
                writer.write_to_known_channel(&header(ch), &json)?;
            }
            *summary
                .per_topic
                .entry(p.topic.as_str().to_string())
                .or_default() += 1;
        }
    }
    writer.finish().context("finishing the MCAP file")?;
    Ok(summary)
}

fn tap<M: Message + Send>(
    stack: &Stack,
    writer: &mut mcap::Writer<BufWriter<std::fs::File>>,
    schemas: &mut Schemas,
    viewer: u16,
    tf: u16,
    render: Render<M>,
) -> anyhow::Result<Box<dyn AnyTap>> {
    let type_name = <M as Message>::type_name();
    let raw_schema = match schemas.raw.get(type_name) {
        Some(id) => *id,
        None => {
            let id = writer.add_schema(type_name, RAW_SCHEMA_ENCODING, &layout_of(type_name))?;
            schemas.raw.insert(type_name, id);
            id
        }
    };
    let mut meta = BTreeMap::new();
    meta.insert("mfnav_topic".to_string(), M::TOPIC.as_str().to_string());
    meta.insert("type_name".to_string(), type_name.to_string());
    meta.insert("size".to_string(), size_of::<M>().to_string());
    let raw_channel = writer.add_channel(raw_schema, &raw_topic(M::TOPIC), RAW_ENCODING, &meta)?;
    Ok(Box::new(Tap::<M> {
        sub: stack.subscriber::<M>()?,
        raw_channel,
        channels: Channels { viewer, tf },
        render,
    }))
}

/// A tap whose viewer channel uses mfnav's own JSON schema, inferred from a
/// sample with one element in every array.
fn own<M: Message + Send + OwnSample>(
    stack: &Stack,
    writer: &mut mcap::Writer<BufWriter<std::fs::File>>,
    schemas: &mut Schemas,
    tf: u16,
    title: &str,
) -> anyhow::Result<Box<dyn AnyTap>> {
    let sample = M::sample().own_json();
    let schema = writer.add_schema(title, "jsonschema", &own_schema(title, &sample))?;
    let viewer = writer.add_channel(schema, &viewer_topic(M::TOPIC), "json", &BTreeMap::new())?;
    tap::<M>(stack, writer, schemas, viewer, tf, |m, c| {
        vec![(c.viewer, M::own_json(m))]
    })
}

/// A zeroed message with one element in each counted array, for schema inference.
trait OwnSample: Sized {
    fn sample() -> Box<Self>;
    fn own_json(&self) -> Value;
}

fn zeroed<M: Message>() -> Box<M> {
    bytemuck::allocation::zeroed_box()
}

macro_rules! own_sample {
    ($ty:ty, $render:ident $(, $count:ident)*) => {
        impl OwnSample for $ty {
            fn sample() -> Box<Self> {
                #[allow(unused_mut)]
                let mut m = zeroed::<$ty>();
                $(m.$count = 1;)*
                m
            }
            fn own_json(&self) -> Value {
                $render(self)
            }
        }
    };
}
own_sample!(Odometry, odom_json);
own_sample!(GnssFix, gnss_json);
own_sample!(WaypointStates, waypoints_json, count);
own_sample!(ParticleCloud, particles_json, pose_count, waypoint_count);
own_sample!(VelocityCommand, cmd_json);
own_sample!(NavStatus, status_json);
