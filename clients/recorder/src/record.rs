//! `mfnav record`: the stack's topics into an MCAP file.

use crate::encode::*;
use anyhow::Context;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::ipc;
use ipc_types::*;
use mfnav_plumbing::{Control, LoopEvent, Stack, Subscriber, WaitLoop};
use mfnav_scene::{ComposeOptions, Composer, SceneFiles, SceneMessage};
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
    /// the file, samples per topic, their total, malformed samples dropped,
    /// samples missed per topic (overwritten before the recorder took them).
    #[arg(long, value_name = "PATH")]
    pub json: Option<PathBuf>,
    /// The stack's map (ROS map_server YAML): written as a `foxglove.Grid`
    /// on `/map` and attached (YAML and image) to the file.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// The stack's waypoint file: attached, and the walls of the waypoints
    /// drawn from it.
    #[arg(long)]
    pub waypoints: Option<PathBuf>,
    /// The MCAP log time of a message: its own stamp (`stamp`, the default:
    /// a simulated run plays back at simulated time) or the recorder's wall
    /// clock at receipt (`wall`).
    #[arg(long, value_enum, default_value_t = LogTime::Stamp)]
    pub log_time: LogTime,
    /// Chunk compression.
    #[arg(long, value_enum, default_value_t = ChunkCompression::Zstd)]
    pub compression: ChunkCompression,
    /// At most this many particles per set on the viewer channels (0: all;
    /// the raw channel always has every particle).
    #[arg(long, default_value_t = 500)]
    pub max_particles: usize,
    /// `KEY=VALUE` written into the file's `mfnav` metadata record (seed,
    /// descriptor, ...); repeatable.
    #[arg(long = "meta", value_name = "KEY=VALUE", value_parser = parse_meta)]
    pub meta: Vec<(String, String)>,
    /// Only check the output path and the map and waypoint files, then exit
    /// (what `mfnav up --check` runs).
    #[arg(long)]
    pub check: bool,
}

impl RecordArgs {
    /// Records every topic of `namespace` into `output` with the defaults of
    /// the command line, until SIGINT/SIGTERM.
    pub fn new(output: impl Into<PathBuf>, namespace: &str) -> Self {
        Self {
            output: output.into(),
            namespace: namespace.into(),
            topics: Vec::new(),
            duration_s: None,
            idle_stop_s: None,
            max_messages: None,
            json: None,
            map: None,
            waypoints: None,
            log_time: LogTime::Stamp,
            compression: ChunkCompression::Zstd,
            max_particles: 500,
            meta: Vec::new(),
            check: false,
        }
    }
}

/// Which clock gives a message's MCAP log time.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LogTime {
    /// The message's stamp.
    #[default]
    Stamp,
    /// The recorder's wall clock at receipt.
    Wall,
}

/// Compression of the MCAP chunks.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ChunkCompression {
    /// zstd at its default level.
    #[default]
    Zstd,
    /// None.
    None,
}

fn parse_meta(s: &str) -> Result<(String, String), String> {
    match s.split_once('=') {
        Some((k, v)) if !k.trim().is_empty() => Ok((k.trim().to_string(), v.to_string())),
        _ => Err(format!("{s:?}: expected KEY=VALUE")),
    }
}

/// What a recording holds.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecordSummary {
    /// Samples written per topic.
    pub per_topic: BTreeMap<String, u64>,
    /// Malformed samples dropped (failed `validate()`).
    pub dropped: u64,
    /// Per topic with losses: samples the stack published that never reached
    /// the file, overwritten in the recorder's buffer while it was behind
    /// (gaps in the publishers' sequence numbers).
    pub missed: BTreeMap<String, u64>,
}

/// One sample taken from shared memory, to be encoded and written by the
/// writer thread (the wait loop only copies, so it keeps up with the stack).
struct Pending {
    raw_channel: u16,
    topic: Topic,
    seq: u64,
    stamp_ns: u64,
    /// Wall clock at receipt, nanoseconds since the Unix epoch.
    received_ns: u64,
    msg: Box<dyn Encodable + Send>,
}

/// How a topic's samples enter the scene (a [`Composer`] method).
type Compose<M> = fn(&mut Composer, &M, &mut Vec<SceneMessage>);

trait Encodable {
    fn raw(&self) -> &[u8];
    fn compose(&self, composer: &mut Composer, out: &mut Vec<SceneMessage>);
}

struct Held<M: Message> {
    m: Box<M>,
    compose: Compose<M>,
}

impl<M: Message> Encodable for Held<M> {
    fn raw(&self) -> &[u8] {
        raw_bytes(&*self.m)
    }
    fn compose(&self, composer: &mut Composer, out: &mut Vec<SceneMessage>) {
        (self.compose)(composer, &self.m, out)
    }
}

trait AnyTap {
    fn listener(&self) -> &Listener<ipc::Service>;
    fn drain(&self, out: &mut Vec<Pending>) -> anyhow::Result<()>;
    fn dropped(&self) -> u64;
    fn missed(&self) -> u64;
    fn topic(&self) -> Topic;
}

struct Tap<M: Message> {
    sub: Subscriber<M>,
    raw_channel: u16,
    compose: Compose<M>,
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
                    compose: self.compose,
                }),
            });
        })?;
        Ok(())
    }
    fn dropped(&self) -> u64 {
        self.sub.dropped()
    }
    fn missed(&self) -> u64 {
        self.sub.missed()
    }
    fn topic(&self) -> Topic {
        M::TOPIC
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

fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// `mfnav-record` as a process of a stack (`mfnav up --record` runs it
/// through `mfnav run-process mfnav-record ...`): its arguments are
/// [`RecordArgs`].
pub fn run_from<I, T>(args: I) -> anyhow::Result<std::process::ExitCode>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    #[derive(clap::Parser)]
    #[command(name = "mfnav-record")]
    struct Cli {
        #[command(flatten)]
        record: RecordArgs,
    }
    use clap::Parser as _;
    mfnav_plumbing::init_logging();
    record(Cli::parse_from(args).record).map(|()| std::process::ExitCode::SUCCESS)
}

/// Records until a stop condition or SIGINT/SIGTERM; see [`RecordArgs`].
pub fn record(args: RecordArgs) -> anyhow::Result<()> {
    let json = args.json.as_ref().map(mfnav_output::Output::new);
    if let Some(out) = &json {
        out.check()?;
    }
    let output = args.output.display().to_string();
    let check = args.check;
    let summary = record_with_summary(args)?;
    if check {
        return Ok(());
    }
    let total: u64 = summary.per_topic.values().sum();
    let missed = if summary.missed.is_empty() {
        String::new()
    } else {
        format!("; MISSED {}", per_topic_text(&summary.missed))
    };
    eprintln!(
        "mfnav record: {total} samples to {output} ({}); {} malformed dropped{missed}",
        per_topic_text(&summary.per_topic),
        summary.dropped
    );
    if let Some(out) = json {
        let v = serde_json::json!({
            "output": output, "samples": summary.per_topic, "total": total,
            "malformed_dropped": summary.dropped, "missed": summary.missed,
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
    // Inputs first: a bad map or waypoint file fails before the file exists.
    let scene = SceneFiles::load(args.map.as_deref(), args.waypoints.as_deref())?;
    let attachments = attachments_of(&args)?;
    if args.check {
        mfnav_output::Output::new(&args.output).check()?;
        return Ok(RecordSummary::default());
    }
    let file = std::fs::File::create(&args.output)
        .with_context(|| format!("creating {}", args.output.display()))?;
    let compression = match args.compression {
        ChunkCompression::Zstd => Some(mcap::Compression::Zstd),
        ChunkCompression::None => None,
    };
    let mut writer = mcap::WriteOptions::new()
        .compression(compression)
        .profile("")
        .library(concat!("mfnav-recorder ", env!("CARGO_PKG_VERSION")))
        .create(BufWriter::new(file))
        .context("starting the MCAP file")?;
    writer.write_metadata(&mcap::records::Metadata {
        name: "mfnav".into(),
        metadata: metadata_of(&args),
    })?;
    for (name, media_type, data) in &attachments {
        writer.attach(&mcap::Attachment {
            log_time: 0,
            create_time: wall_ns(),
            name: name.clone(),
            media_type: media_type.clone(),
            data: std::borrow::Cow::Borrowed(data),
        })?;
    }

    let stack = Stack::open(&args.namespace, "mfnav-record")?;
    let taps = open_taps(&stack, &mut writer, &topics)?;
    let composer = Composer::new(
        scene.map.as_ref(),
        scene.hints,
        ComposeOptions {
            max_particles: args.max_particles,
            ..Default::default()
        },
    );
    // The writer thread encodes and writes; the wait loop only copies out of
    // shared memory. Drain order is reversed causal order (taps are in it),
    // writing goes in causal order, so an output is never written before the
    // inputs that were sent before it.
    let (tx, rx) = std::sync::mpsc::channel::<Vec<Pending>>();
    let log_time = args.log_time;
    let writer_thread =
        std::thread::spawn(move || SceneWriter::new(writer, composer, log_time).write_all(rx));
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
    summary.missed = taps
        .iter()
        .filter(|t| t.missed() > 0)
        .map(|t| (t.topic().as_str().to_string(), t.missed()))
        .collect();
    if !summary.missed.is_empty() {
        tracing::warn!(
            missed = %per_topic_text(&summary.missed),
            "the recording lacks samples the stack published (the recorder fell behind)"
        );
    }
    Ok(summary)
}

/// The map and waypoint files a recording attaches (name, media type,
/// bytes): the map's YAML and image, the waypoint file.
fn attachments_of(args: &RecordArgs) -> anyhow::Result<Vec<(String, String, Vec<u8>)>> {
    let mut files: Vec<(PathBuf, &str)> = Vec::new();
    if let Some(p) = &args.map {
        files.push((p.clone(), "application/yaml"));
        let image = mfnav_world::map_image_path(p)?;
        let media = match image.extension().and_then(|e| e.to_str()) {
            Some("png") => "image/png",
            _ => "image/x-portable-graymap",
        };
        files.push((image, media));
    }
    if let Some(p) = &args.waypoints {
        files.push((p.clone(), "application/yaml"));
    }
    files
        .into_iter()
        .map(|(path, media)| {
            let data =
                std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
            Ok((path.display().to_string(), media.to_string(), data))
        })
        .collect()
}

/// The `mfnav` metadata record: what made the file, and the user's `--meta`.
fn metadata_of(args: &RecordArgs) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert(
        "recorder".into(),
        concat!("mfnav-recorder ", env!("CARGO_PKG_VERSION")).into(),
    );
    m.insert("namespace".into(), args.namespace.clone());
    m.insert(
        "log_time".into(),
        match args.log_time {
            LogTime::Stamp => "stamp",
            LogTime::Wall => "wall",
        }
        .into(),
    );
    m.insert(
        "wire_types".into(),
        ipc_types::layout::describe_all()
            .iter()
            .map(|t| t.type_name)
            .collect::<Vec<_>>()
            .join(","),
    );
    m.insert("started_unix_ns".into(), wall_ns().to_string());
    if let Some(p) = &args.map {
        m.insert("map".into(), p.display().to_string());
    }
    if let Some(p) = &args.waypoints {
        m.insert("waypoints".into(), p.display().to_string());
    }
    for (k, v) in &args.meta {
        m.insert(k.clone(), v.clone());
    }
    m
}

/// Opens a tap (subscriber and raw MCAP channel) for every topic to record,
/// in causal order reversed, so odometry (what a lockstep driver counts
/// subscribers on) is opened last, once everything else is.
fn open_taps(
    stack: &Stack,
    writer: &mut mcap::Writer<BufWriter<std::fs::File>>,
    topics: &[Topic],
) -> anyhow::Result<Vec<Box<dyn AnyTap>>> {
    let mut raw_schemas = BTreeMap::new();
    let mut taps: Vec<Box<dyn AnyTap>> = Vec::new();
    for topic in CAUSAL_ORDER
        .iter()
        .rev()
        .copied()
        .filter(|t| topics.contains(t))
    {
        let (w, s) = (&mut *writer, &mut raw_schemas);
        let tap: Box<dyn AnyTap> = match topic {
            Topic::Scan => tap::<LaserScan>(stack, w, s, Composer::scan)?,
            Topic::Pose => tap::<PoseEstimate>(stack, w, s, Composer::pose)?,
            Topic::GroundTruth => tap::<GroundTruth>(stack, w, s, Composer::ground_truth)?,
            Topic::Odom => tap::<Odometry>(stack, w, s, Composer::odometry)?,
            Topic::Gnss => tap::<GnssFix>(stack, w, s, Composer::gnss)?,
            Topic::Waypoints => tap::<WaypointStates>(stack, w, s, Composer::waypoints)?,
            Topic::Particles => tap::<ParticleCloud>(stack, w, s, Composer::particles)?,
            Topic::CmdVel => tap::<VelocityCommand>(stack, w, s, Composer::velocity_command)?,
            Topic::NavStatus => tap::<NavStatus>(stack, w, s, Composer::nav_status)?,
        };
        taps.push(tap);
    }
    Ok(taps)
}

/// The writer thread's state: the file, the scene, the viewer channels
/// opened so far.
struct SceneWriter {
    writer: mcap::Writer<BufWriter<std::fs::File>>,
    composer: Composer,
    log_time: LogTime,
    specs: BTreeMap<&'static str, mfnav_scene::ChannelSpec>,
    channels: BTreeMap<&'static str, u16>,
    last_wall_ns: u64,
    map_written: bool,
}

impl SceneWriter {
    fn new(
        writer: mcap::Writer<BufWriter<std::fs::File>>,
        composer: Composer,
        log_time: LogTime,
    ) -> Self {
        Self {
            writer,
            composer,
            log_time,
            specs: mfnav_scene::channels()
                .into_iter()
                .map(|c| (c.topic, c))
                .collect(),
            channels: BTreeMap::new(),
            last_wall_ns: 0,
            map_written: false,
        }
    }

    /// The id of a viewer channel, added on its first message.
    fn channel(&mut self, topic: &'static str) -> anyhow::Result<u16> {
        if let Some(id) = self.channels.get(topic) {
            return Ok(*id);
        }
        let spec = &self.specs[topic];
        let schema =
            self.writer
                .add_schema(&spec.schema_name, &spec.schema_encoding, &spec.schema)?;
        let id = self
            .writer
            .add_channel(schema, topic, spec.message_encoding, &BTreeMap::new())?;
        self.channels.insert(topic, id);
        Ok(id)
    }

    fn write_scene(&mut self, m: &SceneMessage, seq: u32, log_time: u64) -> anyhow::Result<()> {
        let channel_id = self.channel(m.topic)?;
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: seq,
            log_time,
            publish_time: m.stamp_ns,
        };
        self.writer.write_to_known_channel(&header, &m.data)?;
        Ok(())
    }

    /// Encodes and writes every batch, in order, then finishes the file.
    fn write_all(
        mut self,
        rx: std::sync::mpsc::Receiver<Vec<Pending>>,
    ) -> anyhow::Result<RecordSummary> {
        let mut summary = RecordSummary::default();
        let mut scene = Vec::new();
        for batch in rx {
            for p in batch {
                let log_time = match self.log_time {
                    LogTime::Stamp => p.stamp_ns,
                    LogTime::Wall => {
                        // Wall clock of receipt, never going back.
                        self.last_wall_ns = p.received_ns.max(self.last_wall_ns);
                        self.last_wall_ns
                    }
                };
                if !self.map_written {
                    // The map at the first message: it is there from the start.
                    self.map_written = true;
                    if let Some(mut map) = self.composer.map_message(p.stamp_ns) {
                        map.stamp_ns = p.stamp_ns;
                        self.write_scene(&map, 0, log_time)?;
                    }
                }
                let header = mcap::records::MessageHeader {
                    channel_id: p.raw_channel,
                    sequence: p.seq as u32,
                    log_time,
                    publish_time: p.stamp_ns,
                };
                self.writer.write_to_known_channel(&header, p.msg.raw())?;
                p.msg.compose(&mut self.composer, &mut scene);
                for m in scene.drain(..) {
                    // A scene message's stamp is its source's, or (a path)
                    // the newest pose's: the source's log time fits both.
                    self.write_scene(&m, p.seq as u32, log_time)?;
                }
                *summary
                    .per_topic
                    .entry(p.topic.as_str().to_string())
                    .or_default() += 1;
            }
        }
        self.writer.finish().context("finishing the MCAP file")?;
        Ok(summary)
    }
}

fn tap<M: Message + Send>(
    stack: &Stack,
    writer: &mut mcap::Writer<BufWriter<std::fs::File>>,
    raw_schemas: &mut BTreeMap<&'static str, u16>,
    compose: Compose<M>,
) -> anyhow::Result<Box<dyn AnyTap>> {
    let type_name = <M as Message>::type_name();
    let raw_schema = match raw_schemas.get(type_name) {
        Some(id) => *id,
        None => {
            let id = writer.add_schema(type_name, RAW_SCHEMA_ENCODING, &layout_of(type_name))?;
            raw_schemas.insert(type_name, id);
            id
        }
    };
    let mut meta = BTreeMap::new();
    meta.insert("mfnav_topic".to_string(), M::TOPIC.as_str().to_string());
    meta.insert("type_name".to_string(), type_name.to_string());
    meta.insert("size".to_string(), size_of::<M>().to_string());
    let raw_channel = writer.add_channel(raw_schema, &raw_topic(M::TOPIC), RAW_ENCODING, &meta)?;
    Ok(Box::new(Tap::<M> {
        // The deepest buffer the service allows: a recording keeps every sample.
        sub: stack.deep_subscriber::<M>()?,
        raw_channel,
        compose,
    }))
}

fn zeroed<M: Message>() -> Box<M> {
    bytemuck::allocation::zeroed_box()
}
