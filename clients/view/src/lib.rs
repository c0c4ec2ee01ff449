//! `mfnav view`: a live view of a running stack for Foxglove.
//!
//! A separate process that subscribes to a stack's topics like any
//! third-party process and serves them with Foxglove's WebSocket protocol
//! (the SDK's own server), as the scene of [`mfnav_scene`]: the map (sent to
//! every viewer that subscribes to it), the scan, the frame tree
//! `map -> odom -> base_link -> laser`, the pose and its covariance, both
//! particle sets (downsampled), the nominal and corrected waypoints with
//! their ellipses and walls, the believed and the true path, and the
//! odometry, commands and navigator status as JSON.
//!
//! It never slows the stack: its subscribers have the stack's
//! overwrite-oldest buffers (a late view loses old samples, the publisher
//! never waits), a channel nobody watches is not even built, and the
//! server drops the oldest queued messages of a slow viewer.

#![forbid(unsafe_code)]

use anyhow::Context as _;
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{ChannelBuilder, Context, RawChannel, Schema, WebSocketServer};
use ipc_types::*;
use mfnav_plumbing::{Control, Stack, WaitLoop};
use mfnav_scene::{ComposeOptions, Composer, SceneFiles, SceneMessage, topics};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Arguments of `mfnav view`.
#[derive(clap::Args, Debug, Clone)]
pub struct ViewArgs {
    /// Namespace of the stack.
    #[arg(long, default_value = DEFAULT_NAMESPACE)]
    pub namespace: String,
    /// Address to serve on (`0.0.0.0` for other machines).
    #[arg(long, default_value = "127.0.0.1")]
    pub host: String,
    /// TCP port (0: any free one, printed on start).
    #[arg(long, default_value_t = 8765)]
    pub port: u16,
    /// The stack's map (ROS map_server YAML), drawn as a grid.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// The stack's waypoint file: the wall each waypoint is measured from
    /// (its `wall_yaw`, else found in the map) is drawn with it.
    #[arg(long)]
    pub waypoints: Option<PathBuf>,
    /// At most this many particles per set in a message (0: all).
    #[arg(long, default_value_t = 500)]
    pub max_particles: usize,
    /// Stop after this many seconds (default: until SIGINT/SIGTERM).
    #[arg(long)]
    pub duration_s: Option<f64>,
    /// Only load the map and waypoint files, then exit (what `mfnav up
    /// --check` runs).
    #[arg(long)]
    pub check: bool,
}

/// `mfnav-view` as a process of a stack (`mfnav up --view` runs it through
/// `mfnav run-process mfnav-view ...`): its arguments are [`ViewArgs`].
pub fn run_from<I, T>(args: I) -> anyhow::Result<std::process::ExitCode>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    #[derive(clap::Parser)]
    #[command(name = "mfnav-view")]
    struct Cli {
        #[command(flatten)]
        view: ViewArgs,
    }
    use clap::Parser as _;
    mfnav_plumbing::init_logging();
    view(Cli::parse_from(args).view).map(|()| std::process::ExitCode::SUCCESS)
}

/// What the server's listener hands to the loop: a new viewer subscribed to
/// a latched channel (the map, the static transforms), which it sends to
/// that viewer only.
type Latched = Arc<Mutex<Vec<(foxglove::SinkId, &'static str)>>>;

struct OnSubscribe {
    latched: Latched,
}

impl ServerListener for OnSubscribe {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        let topic = match channel.topic() {
            t if t == topics::MAP => topics::MAP,
            t if t == topics::TF_STATIC => topics::TF_STATIC,
            _ => return,
        };
        if let Some(sink) = client.sink_id()
            && let Ok(mut pending) = self.latched.lock()
        {
            pending.push((sink, topic));
        }
    }
}

/// The server's channels by topic.
struct Channels {
    by_topic: BTreeMap<&'static str, Arc<RawChannel>>,
}

impl Channels {
    fn open(ctx: &Arc<Context>) -> anyhow::Result<Self> {
        let mut by_topic = BTreeMap::new();
        for spec in mfnav_scene::channels() {
            let schema = Schema::new(spec.schema_name, spec.schema_encoding, spec.schema);
            let ch = ChannelBuilder::new(spec.topic)
                .message_encoding(spec.message_encoding)
                .schema(schema)
                .context(ctx)
                .build_raw()
                .with_context(|| format!("creating the view channel {}", spec.topic))?;
            by_topic.insert(spec.topic, ch);
        }
        Ok(Self { by_topic })
    }

    fn send(&self, m: &SceneMessage, to: Option<foxglove::SinkId>) {
        if let Some(ch) = self.by_topic.get(m.topic) {
            let meta = foxglove::PartialMetadata {
                log_time: Some(m.stamp_ns),
            };
            ch.log_with_meta_to_sink(&m.data, meta, to);
        }
    }
}

/// Serves the view until SIGINT/SIGTERM (or `--duration-s`).
pub fn view(args: ViewArgs) -> anyhow::Result<()> {
    let files = SceneFiles::load(args.map.as_deref(), args.waypoints.as_deref())?;
    let opts = ComposeOptions {
        max_particles: args.max_particles,
        ..Default::default()
    };
    if args.check {
        return Ok(());
    }
    let mut composer = Composer::new(files.map.as_ref(), files.hints, opts);

    let stack = Stack::open(&args.namespace, "mfnav-view")?;
    let scan = stack.subscriber::<LaserScan>()?;
    let odom = stack.subscriber::<Odometry>()?;
    let pose = stack.subscriber::<PoseEstimate>()?;
    let truth = stack.subscriber::<GroundTruth>()?;
    let particles = stack.subscriber::<ParticleCloud>()?;
    let waypoints = stack.subscriber::<WaypointStates>()?;
    let gnss = stack.subscriber::<GnssFix>()?;
    let cmd = stack.subscriber::<VelocityCommand>()?;
    let status = stack.subscriber::<NavStatus>()?;

    let ctx = Context::new();
    let channels = Arc::new(Channels::open(&ctx)?);
    let latched: Latched = Arc::default();
    let server = WebSocketServer::new()
        .name(format!("mfnav-view {}", args.namespace))
        .bind(args.host.clone(), args.port)
        .context(&ctx)
        .listener(Arc::new(OnSubscribe {
            latched: latched.clone(),
        }))
        .start_blocking()
        .with_context(|| format!("serving on {}:{}", args.host, args.port))?;
    // Machine-readable for scripts and tests: the port really bound.
    println!(
        "mfnav view: ws://{}:{} (namespace {})",
        args.host,
        server.port(),
        args.namespace
    );
    {
        let channels = channels.clone();
        composer
            .set_wanted(move |topic| channels.by_topic.get(topic).is_some_and(|c| c.has_sinks()));
    }

    let mut waits = WaitLoop::new();
    for l in [
        scan.listener(),
        odom.listener(),
        pose.listener(),
        truth.listener(),
        particles.listener(),
        waypoints.listener(),
        gnss.listener(),
        cmd.listener(),
        status.listener(),
    ] {
        waits.input(l, None);
    }
    // Latched sends and the duration are checked at least this often.
    waits.timer(Duration::from_millis(50));
    let started = std::time::Instant::now();
    let mut out: Vec<SceneMessage> = Vec::new();
    let mut last_stamp = 0u64;
    let mut failure: Option<anyhow::Error> = None;
    let exit = waits.run(|_| {
        let result = (|| -> anyhow::Result<()> {
            // Inputs before the outputs computed from them, as they were sent.
            odom.drain(|m| composer.odometry(m, &mut out))?;
            gnss.drain(|m| composer.gnss(m, &mut out))?;
            truth.drain(|m| composer.ground_truth(m, &mut out))?;
            scan.drain(|m| composer.scan(m, &mut out))?;
            waypoints.drain(|m| composer.waypoints(m, &mut out))?;
            pose.drain(|m| composer.pose(m, &mut out))?;
            particles.drain(|m| composer.particles(m, &mut out))?;
            cmd.drain(|m| composer.velocity_command(m, &mut out))?;
            status.drain(|m| composer.nav_status(m, &mut out))?;
            Ok(())
        })();
        if let Err(e) = result {
            failure = Some(e);
            return Control::Stop;
        }
        for m in out.drain(..) {
            last_stamp = last_stamp.max(m.stamp_ns);
            channels.send(&m, None);
        }
        let pending: Vec<_> = latched
            .lock()
            .map(|mut p| p.drain(..).collect())
            .unwrap_or_default();
        for (sink, topic) in pending {
            let m = match topic {
                t if t == topics::MAP => composer.map_message(last_stamp),
                _ => composer.static_transforms(),
            };
            if let Some(m) = m {
                channels.send(&m, Some(sink));
            }
        }
        if args
            .duration_s
            .is_some_and(|d| started.elapsed().as_secs_f64() >= d)
        {
            return Control::Stop;
        }
        Control::Continue
    });
    server.stop().wait_blocking();
    if let Some(e) = failure {
        return Err(e.context("mfnav view failed"));
    }
    let exit = exit?;
    // (malformed dropped, overwritten before read) of each subscriber.
    let counts = [
        (scan.dropped(), scan.missed()),
        (odom.dropped(), odom.missed()),
        (pose.dropped(), pose.missed()),
        (truth.dropped(), truth.missed()),
        (particles.dropped(), particles.missed()),
        (waypoints.dropped(), waypoints.missed()),
        (gnss.dropped(), gnss.missed()),
        (cmd.dropped(), cmd.missed()),
        (status.dropped(), status.missed()),
    ];
    let dropped: u64 = counts.iter().map(|c| c.0).sum();
    let missed: u64 = counts.iter().map(|c| c.1).sum();
    eprintln!(
        "mfnav view: stopped ({exit:?}); {dropped} malformed samples dropped, {missed} missed"
    );
    Ok(())
}
