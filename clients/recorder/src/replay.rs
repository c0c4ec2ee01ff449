//! `mfnav replay`: an MCAP recording back into the topics.

use crate::encode::*;
use anyhow::{Context, bail};
use ipc_types::*;
use mfnav_plumbing::{
    Answer, AnswerWait, Control, LoopExit, Publisher, Stack, Subscriber, WaitLoop,
};
use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Arguments of `mfnav replay`.
#[derive(clap::Args, Debug, Clone)]
pub struct ReplayArgs {
    /// The MCAP recording (made by `mfnav record`).
    pub input: PathBuf,
    /// Namespace to publish into.
    #[arg(long, default_value = DEFAULT_NAMESPACE)]
    pub namespace: String,
    /// Topics to replay, comma-separated (default: every recorded topic).
    /// Re-running an estimator: `--topics scan,odom`.
    #[arg(long, value_delimiter = ',')]
    pub topics: Vec<String>,
    /// Speed factor over the recorded timing (2: twice as fast).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// As fast as possible (no timing).
    #[arg(long)]
    pub fast: bool,
    /// After each scan, wait for the pose that answers it (by scan sequence
    /// number) before going on; implies `--fast`. Deterministic re-estimation.
    #[arg(long)]
    pub lockstep: bool,
    /// Lockstep: how long to wait for the pose answering a scan.
    #[arg(long, default_value_t = 10_000)]
    pub answer_timeout_ms: u64,
    /// Before the first sample, wait for this many subscribers on every
    /// replayed topic.
    #[arg(long, default_value_t = 0)]
    pub wait_for_subscribers: usize,
    /// How long to wait for those subscribers.
    #[arg(long, default_value_t = 30_000)]
    pub start_timeout_ms: u64,
    /// After the last sample, keep the publishers this long before leaving
    /// (samples a subscriber has not taken yet go away with their publisher).
    #[arg(long, default_value_t = 1000)]
    pub linger_ms: u64,
    /// Also write what was published as JSON here (`-`: standard output):
    /// samples per topic, their total, whether a signal cut it short.
    #[arg(long, value_name = "PATH")]
    pub json: Option<std::path::PathBuf>,
}

/// What a replay did.
#[derive(Debug, Clone, Default)]
pub struct ReplaySummary {
    /// Samples published per topic.
    pub published: BTreeMap<String, u64>,
    /// Lockstep: every pose received while waiting for answers, in order.
    pub poses: Vec<PoseEstimate>,
    /// True when SIGINT/SIGTERM cut the replay short.
    pub interrupted: bool,
}

trait AnyPub {
    fn publish_raw(&self, seq: u64, bytes: &[u8]) -> anyhow::Result<()>;
    fn subscriber_count(&self) -> usize;
    fn type_name(&self) -> &'static str;
}

impl<M: Message> AnyPub for Publisher<M> {
    fn publish_raw(&self, seq: u64, bytes: &[u8]) -> anyhow::Result<()> {
        let mut copy_error = None;
        // Keep the recorded sequence number (answers refer to it).
        self.set_next_seq(seq);
        self.publish_with(|m| {
            if let Err(e) = copy_from_raw(bytes, m) {
                copy_error = Some(e);
            }
        })?;
        match copy_error {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
    fn subscriber_count(&self) -> usize {
        Publisher::subscriber_count(self)
    }
    fn type_name(&self) -> &'static str {
        <M as Message>::type_name()
    }
}

fn publisher(stack: &Stack, topic: Topic) -> anyhow::Result<Box<dyn AnyPub>> {
    Ok(with_message_type!(topic, M => Box::new(stack.publisher::<M>()?)))
}

/// Waits `d` on a wait-set timer. False when SIGINT/SIGTERM ended the wait.
fn wait_for(d: Duration) -> anyhow::Result<bool> {
    if d.is_zero() {
        return Ok(true);
    }
    let mut waits = WaitLoop::new();
    waits.timer(d);
    Ok(waits.run(|_| Control::Stop)? == LoopExit::Stopped)
}

/// Replays a recording; see [`ReplayArgs`].
pub fn replay(args: ReplayArgs) -> anyhow::Result<()> {
    let json = args.json.as_ref().map(mfnav_output::Output::new);
    if let Some(out) = &json {
        out.check()?;
    }
    let s = replay_with_summary(args)?;
    let total: u64 = s.published.values().sum();
    eprintln!(
        "mfnav replay: published {total} samples ({}){}",
        crate::record::per_topic_text(&s.published),
        if s.interrupted { "; interrupted" } else { "" }
    );
    if let Some(out) = json {
        let v = serde_json::json!({
            "published": s.published, "total": total, "interrupted": s.interrupted,
            "poses_received": s.poses.len(),
        });
        out.write(format!("{v}\n"))?;
    }
    Ok(())
}

/// [`replay`], returning what was published (and, in lockstep, the poses).
pub fn replay_with_summary(args: ReplayArgs) -> anyhow::Result<ReplaySummary> {
    anyhow::ensure!(
        args.fast || args.lockstep || (args.speed.is_finite() && args.speed > 0.0),
        "--speed must be a positive number"
    );
    let bytes =
        std::fs::read(&args.input).with_context(|| format!("reading {}", args.input.display()))?;
    let recorded = recorded_channels(&bytes)?;
    let topics = select_topics(&args, &recorded)?;
    let stack = Stack::open(&args.namespace, "mfnav-replay")?;
    let mut pubs: HashMap<Topic, Box<dyn AnyPub>> = HashMap::new();
    for &t in &topics {
        let p = publisher(&stack, t)?;
        if let Some(schema) = recorded.get(&t)
            && schema != p.type_name()
        {
            bail!(
                "{}: topic {t} was recorded as {schema}, this build publishes {}",
                args.input.display(),
                p.type_name()
            );
        }
        pubs.insert(t, p);
    }
    let poses = if args.lockstep {
        Some(stack.subscriber::<PoseEstimate>()?)
    } else {
        None
    };
    let mut summary = ReplaySummary::default();
    let played = wait_for_subscribers(&args, &pubs)?
        && play(&args, &bytes, &pubs, poses.as_ref(), &mut summary)?
        && wait_for(Duration::from_millis(args.linger_ms))?;
    summary.interrupted = !played;
    Ok(summary)
}

/// Runs a call into the `mcap` reader, turning a panic into an error: the
/// reader (mcap 0.26) panics on some malformed chunks instead of returning
/// an error (found by `mfnav-fuzz`; see the crate's issue tracker for that
/// class of bug), and a bad file must never take the process down.
fn guarded<T>(what: &str, f: impl FnOnce() -> mcap::McapResult<T>) -> anyhow::Result<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => Ok(r?),
        Err(_) => bail!("the MCAP reader failed on {what}: the file is malformed"),
    }
}

/// Largest uncompressed chunk read, bytes. The recorder writes chunks of
/// about a megabyte (the largest message, a particle cloud, is 0.3 MB); the
/// bound is far above that and far below what a corrupt size field can say.
const MAX_CHUNK_BYTES: u64 = 256 << 20;

/// Reads every chunk of a file, bounded, before the `mcap` reader does: a
/// chunk may claim at most [`MAX_CHUNK_BYTES`] uncompressed, must
/// decompress (zstd, or stored) to exactly what it claims, and every record
/// in it must fit in it. The `mcap` reader (0.26) reserves whatever size a
/// chunk or a record inside it claims, before reading it, so a corrupt
/// length field would abort the process on the allocation (found by
/// `mfnav-fuzz` once zstd chunks were read); the linear reader used here
/// bounds every record by the buffer it reads.
fn check_chunks(bytes: &[u8]) -> anyhow::Result<()> {
    use mcap::read::LinearReader;
    let records = guarded("the file header", || LinearReader::new(bytes))?;
    let walk = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        for (i, record) in records.enumerate() {
            let record = record.with_context(|| format!("record {i}: the file is malformed"))?;
            let mcap::records::Record::Chunk { header, data } = record else {
                continue;
            };
            let claimed = header.uncompressed_size;
            if claimed > MAX_CHUNK_BYTES {
                bail!(
                    "record {i}: a chunk claims {claimed} uncompressed bytes (at most {MAX_CHUNK_BYTES} are read): the file is malformed"
                );
            }
            let plain: std::borrow::Cow<[u8]> = match header.compression.as_str() {
                "" => data,
                "zstd" => zstd::bulk::decompress(&data, claimed as usize)
                    .with_context(|| format!("record {i}: a zstd chunk does not decompress"))?
                    .into(),
                other => {
                    bail!("record {i}: chunk compression {other:?} is not read (zstd or none)")
                }
            };
            if plain.len() as u64 != claimed {
                bail!(
                    "record {i}: a chunk holds {} bytes, its header says {claimed}: the file is malformed",
                    plain.len()
                );
            }
            for (j, inner) in LinearReader::sans_magic(&plain).enumerate() {
                inner.with_context(|| {
                    format!("record {i}, chunk record {j}: the file is malformed")
                })?;
            }
        }
        Ok(())
    }));
    walk.unwrap_or_else(|_| bail!("the MCAP reader failed on a record: the file is malformed"))
}

/// The messages of a recording, in file order, each read under [`guarded`].
fn messages(
    bytes: &[u8],
) -> anyhow::Result<impl Iterator<Item = anyhow::Result<mcap::Message<'static>>> + '_> {
    check_chunks(bytes)?;
    let mut stream = guarded("the file header", || mcap::MessageStream::new(bytes))?;
    let mut failed = false;
    Ok(std::iter::from_fn(move || {
        if failed {
            return None;
        }
        let next = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| stream.next()));
        match next {
            Ok(Some(Ok(m))) => Some(Ok(m)),
            Ok(Some(Err(e))) => {
                failed = true;
                Some(Err(e.into()))
            }
            Ok(None) => None,
            Err(_) => {
                failed = true;
                Some(Err(anyhow::anyhow!(
                    "the MCAP reader failed on a record: the file is malformed"
                )))
            }
        }
    }))
}

/// What [`check_recording`] found in a recording.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordingCheck {
    /// Raw samples per topic that decode into their type and validate.
    pub valid: BTreeMap<String, u64>,
    /// Raw samples that do not (wrong size, failed `validate()`).
    pub invalid: u64,
    /// Messages on other channels (viewer JSON, transforms).
    pub other: u64,
}

/// Reads a whole recording as the replay does (summary, channels, every
/// message) and decodes each raw sample into its type without publishing
/// anything: a corrupt file is an error that names what is wrong, a sample
/// that does not validate is counted.
pub fn check_recording(bytes: &[u8]) -> anyhow::Result<RecordingCheck> {
    // The summary section must parse too (the replay reads its channels).
    recorded_channels(bytes)?;
    let mut check = RecordingCheck::default();
    for message in messages(bytes)? {
        let message = message?;
        let topic = message
            .channel
            .metadata
            .get("mfnav_topic")
            .and_then(|t| Topic::parse(t));
        let Some(topic) = topic.filter(|_| message.channel.message_encoding == RAW_ENCODING) else {
            check.other += 1;
            continue;
        };
        header_seq(&message.data)?;
        let ok = with_message_type!(topic, M => {
            <M as Message>::from_bytes(&message.data).is_some_and(|m| m.validate().is_ok())
        });
        if ok {
            *check.valid.entry(topic.to_string()).or_default() += 1;
        } else {
            check.invalid += 1;
        }
    }
    Ok(check)
}

/// The raw channels of a recording: topic -> the type name it was recorded as.
fn recorded_channels(bytes: &[u8]) -> anyhow::Result<HashMap<Topic, String>> {
    let mut recorded = HashMap::new();
    if let Some(summary) = guarded("the summary section", || mcap::Summary::read(bytes))? {
        for ch in summary.channels.values() {
            if ch.message_encoding == RAW_ENCODING
                && let Some(t) = ch.metadata.get("mfnav_topic").and_then(|t| Topic::parse(t))
            {
                let schema = ch
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default();
                recorded.insert(t, schema);
            }
        }
    }
    Ok(recorded)
}

/// The topics to replay: those asked for (each must be recorded), else
/// every recorded one, in pipeline order.
fn select_topics(
    args: &ReplayArgs,
    recorded: &HashMap<Topic, String>,
) -> anyhow::Result<Vec<Topic>> {
    let wanted = crate::parse_topics(&args.topics)?;
    if args.topics.is_empty() {
        let mut ts: Vec<Topic> = recorded.keys().copied().collect();
        ts.sort_by_key(|t| Topic::ALL.iter().position(|a| a == t));
        return Ok(ts);
    }
    for t in &wanted {
        if !recorded.is_empty() && !recorded.contains_key(t) {
            bail!("{} has no raw channel for topic {t}", args.input.display());
        }
    }
    Ok(wanted)
}

/// Waits for `--wait-for-subscribers` on every replayed topic; false when
/// SIGINT/SIGTERM came first.
fn wait_for_subscribers(
    args: &ReplayArgs,
    pubs: &HashMap<Topic, Box<dyn AnyPub>>,
) -> anyhow::Result<bool> {
    if args.wait_for_subscribers == 0 {
        return Ok(true);
    }
    let end = Instant::now() + Duration::from_millis(args.start_timeout_ms);
    loop {
        let missing: Vec<String> = pubs
            .iter()
            .filter(|(_, p)| p.subscriber_count() < args.wait_for_subscribers)
            .map(|(t, _)| t.to_string())
            .collect();
        if missing.is_empty() {
            return Ok(true);
        }
        if Instant::now() > end {
            bail!(
                "fewer than {} subscribers on {} after {} ms",
                args.wait_for_subscribers,
                missing.join(", "),
                args.start_timeout_ms
            );
        }
        if !wait_for(Duration::from_millis(10))? {
            return Ok(false);
        }
    }
}

/// Publishes every recorded sample of the replayed topics, timed or in
/// lockstep; false when SIGINT/SIGTERM cut it short.
fn play(
    args: &ReplayArgs,
    bytes: &[u8],
    pubs: &HashMap<Topic, Box<dyn AnyPub>>,
    poses: Option<&Subscriber<PoseEstimate>>,
    summary: &mut ReplaySummary,
) -> anyhow::Result<bool> {
    let timed = !(args.fast || args.lockstep);
    let mut clock: Option<(u64, Instant)> = None;
    for message in messages(bytes)? {
        let message = message?;
        if message.channel.message_encoding != RAW_ENCODING {
            continue;
        }
        let Some(topic) = message
            .channel
            .metadata
            .get("mfnav_topic")
            .and_then(|t| Topic::parse(t))
        else {
            continue;
        };
        let Some(publisher) = pubs.get(&topic) else {
            continue;
        };
        if timed {
            let (t0, w0) = *clock.get_or_insert((message.log_time, Instant::now()));
            let offset = message.log_time.saturating_sub(t0) as f64 / args.speed;
            let due = w0 + Duration::from_nanos(offset as u64);
            if !wait_for(due.saturating_duration_since(Instant::now()))? {
                return Ok(false);
            }
        }
        let seq = header_seq(&message.data)?;
        publisher
            .publish_raw(seq, &message.data)
            .with_context(|| format!("replaying {topic} sample {seq}"))?;
        *summary.published.entry(topic.to_string()).or_default() += 1;
        if let (Some(poses), Topic::Scan) = (poses, topic)
            && !await_answer(args, poses, seq, summary)?
        {
            return Ok(false);
        }
    }
    Ok(true)
}

/// Lockstep: waits for the pose that answers scan `seq` (every pose seen
/// goes into the summary); false when SIGINT/SIGTERM came first.
fn await_answer(
    args: &ReplayArgs,
    poses: &Subscriber<PoseEstimate>,
    seq: u64,
    summary: &mut ReplaySummary,
) -> anyhow::Result<bool> {
    let mut wait = AnswerWait::new(Duration::from_millis(args.answer_timeout_ms), None);
    wait.sent(seq);
    let mut check =
        |summary: &mut ReplaySummary| wait.poll(poses, |p| p.scan_seq, |p| summary.poses.push(*p));
    // The answer may already be queued.
    let mut answer = check(summary)?;
    if matches!(answer, Answer::Pending) {
        let mut waits = WaitLoop::new();
        waits.input(poses.listener(), None);
        waits.timer(Duration::from_millis(20));
        let exit = waits.try_run(|_| -> anyhow::Result<Control> {
            answer = check(summary)?;
            Ok(if matches!(answer, Answer::Pending) {
                Control::Continue
            } else {
                Control::Stop
            })
        })?;
        if exit != LoopExit::Stopped {
            return Ok(false);
        }
    }
    match answer {
        Answer::Answered(_) => Ok(true),
        _ => bail!(
            "lockstep: no pose answered scan {seq} within {} ms (is an estimator running in namespace {}?)",
            args.answer_timeout_ms,
            args.namespace
        ),
    }
}

/// The header's sequence number: the first 8 bytes of every message.
fn header_seq(raw: &[u8]) -> anyhow::Result<u64> {
    let head: [u8; 8] = raw
        .get(..8)
        .and_then(|b| b.try_into().ok())
        .context("a raw sample shorter than its header")?;
    Ok(u64::from_ne_bytes(head))
}
