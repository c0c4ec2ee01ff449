//! The scene as a stream of encoded messages: what the live view sends and
//! the recorder writes.

use crate::json;
use crate::scene::{self, map_to_odom};
use crate::walls::WallHints;
use crate::{Trail, frames, topics};
use foxglove::Encode;
use foxglove::messages::{FrameTransforms, Grid, PoseInFrame, PosesInFrame, SceneUpdate};
use ipc_types::{
    GnssFix, GroundTruth, LaserScan, NavStatus, Odometry, ParticleCloud, Pose2D, PoseEstimate,
    VelocityCommand, WaypointStates,
};
use mfnav_world::OccupancyGrid;
use serde_json::Value;
use std::collections::VecDeque;

/// A viewer channel: its topic and how its messages are encoded.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSpec {
    /// Topic, e.g. `/scan`.
    pub topic: &'static str,
    /// Message encoding (`protobuf` or `json`).
    pub message_encoding: &'static str,
    /// Schema name (`foxglove.LaserScan`, `mfnav.Odometry`).
    pub schema_name: String,
    /// Schema encoding (`protobuf`: a FileDescriptorSet; `jsonschema`).
    pub schema_encoding: String,
    /// The schema.
    pub schema: Vec<u8>,
}

/// One encoded viewer message.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneMessage {
    /// Its channel's topic (one of [`channels`]).
    pub topic: &'static str,
    /// Its stamp (the source message's), nanoseconds.
    pub stamp_ns: u64,
    /// The encoded message.
    pub data: Vec<u8>,
}

fn foxglove_spec<T: Encode>(topic: &'static str) -> ChannelSpec {
    let schema = T::get_schema().expect("Foxglove's schemas have a schema");
    ChannelSpec {
        topic,
        message_encoding: "protobuf",
        schema_name: schema.name,
        schema_encoding: schema.encoding,
        schema: schema.data.into_owned(),
    }
}

fn json_spec(topic: &'static str, title: &str, sample: Value) -> ChannelSpec {
    ChannelSpec {
        topic,
        message_encoding: "json",
        schema_name: title.into(),
        schema_encoding: "jsonschema".into(),
        schema: json::schema_of(title, &sample),
    }
}

/// mfnav's own JSON channels (topics without a Foxglove schema).
pub mod json_topics {
    /// `mfnav.Odometry`.
    pub const ODOM: &str = "/odom";
    /// `mfnav.GnssFix`.
    pub const GNSS: &str = "/gnss";
    /// `mfnav.VelocityCommand`.
    pub const CMD_VEL: &str = "/cmd_vel";
    /// `mfnav.NavStatus`.
    pub const NAV_STATUS: &str = "/nav_status";
    /// `mfnav.WaypointStates`.
    pub const WAYPOINT_STATES: &str = "/waypoint_states";
}

/// Every viewer channel of the scene.
pub fn channels() -> Vec<ChannelSpec> {
    use ipc_types::*;
    // A zeroed message: the JSON renderers only read counted parts.
    fn sample<M: Message>() -> Box<M> {
        bytemuck::allocation::zeroed_box()
    }
    let mut waypoints = sample::<WaypointStates>();
    waypoints.count = 1;
    vec![
        foxglove_spec::<Grid>(topics::MAP),
        foxglove_spec::<foxglove::messages::LaserScan>(topics::SCAN),
        foxglove_spec::<FrameTransforms>(topics::TF),
        foxglove_spec::<FrameTransforms>(topics::TF_STATIC),
        foxglove_spec::<PoseInFrame>(topics::POSE),
        foxglove_spec::<SceneUpdate>(topics::POSE_COVARIANCE),
        foxglove_spec::<PoseInFrame>(topics::GROUND_TRUTH),
        foxglove_spec::<PosesInFrame>(topics::PARTICLES),
        foxglove_spec::<PosesInFrame>(topics::WAYPOINT_PARTICLES),
        foxglove_spec::<SceneUpdate>(topics::WAYPOINTS),
        foxglove_spec::<PosesInFrame>(topics::PATH),
        foxglove_spec::<PosesInFrame>(topics::PATH_TRUTH),
        json_spec(
            json_topics::ODOM,
            "mfnav.Odometry",
            json::odometry(&sample::<Odometry>()),
        ),
        json_spec(
            json_topics::GNSS,
            "mfnav.GnssFix",
            json::gnss(&sample::<GnssFix>()),
        ),
        json_spec(
            json_topics::CMD_VEL,
            "mfnav.VelocityCommand",
            json::velocity_command(&sample::<VelocityCommand>()),
        ),
        json_spec(
            json_topics::NAV_STATUS,
            "mfnav.NavStatus",
            json::nav_status(&sample::<NavStatus>()),
        ),
        json_spec(
            json_topics::WAYPOINT_STATES,
            "mfnav.WaypointStates",
            json::waypoint_states(&waypoints),
        ),
    ]
}

/// How the scene is thinned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComposeOptions {
    /// At most this many particles per set (0: all).
    pub max_particles: usize,
    /// At most one waypoint scene per this many nanoseconds of stamps.
    pub waypoints_period_ns: u64,
    /// At most one path per this many nanoseconds of stamps.
    pub path_period_ns: u64,
    /// A path keeps a pose every this many metres...
    pub path_step_m: f64,
    /// ... and at most this many.
    pub path_max_len: usize,
}

impl Default for ComposeOptions {
    fn default() -> Self {
        Self {
            max_particles: 500,
            waypoints_period_ns: 200_000_000,
            path_period_ns: 500_000_000,
            path_step_m: 0.05,
            path_max_len: 20_000,
        }
    }
}

/// Odometry poses kept to match a pose estimate's `odom_seq`.
const ODOM_HISTORY: usize = 128;

/// Turns the stack's wire messages into the scene's encoded messages,
/// keeping what spans messages: the map, the laser mount, the odometry a
/// pose was computed from, the paths, the rate limits.
pub struct Composer {
    opts: ComposeOptions,
    map: Option<Grid>,
    hints: WallHints,
    odom: VecDeque<(u64, Pose2D)>,
    mount: Option<FrameTransforms>,
    path: Trail,
    path_truth: Trail,
    last_path_ns: [Option<u64>; 2],
    last_waypoints_ns: Option<u64>,
    wanted: Box<dyn Fn(&str) -> bool + Send>,
}

fn encode<T: Encode>(topic: &'static str, stamp_ns: u64, msg: &T) -> SceneMessage {
    let mut data = Vec::with_capacity(msg.encoded_len().unwrap_or(256));
    msg.encode(&mut data)
        .unwrap_or_else(|_| unreachable!("protobuf encoding into a Vec cannot fail"));
    SceneMessage {
        topic,
        stamp_ns,
        data,
    }
}

fn encode_json(topic: &'static str, stamp_ns: u64, v: &Value) -> SceneMessage {
    SceneMessage {
        topic,
        stamp_ns,
        data: serde_json::to_vec(v).expect("JSON values serialise"),
    }
}

/// Whether `period` has passed since `last` (or nothing was sent yet, or
/// time went backwards: a replay restarted).
fn due(last: &mut Option<u64>, now: u64, period: u64) -> bool {
    let ok = last.is_none_or(|l| now < l || now - l >= period);
    if ok {
        *last = Some(now);
    }
    ok
}

impl Composer {
    /// A composer for a stack on `map` (drawn, when given) with the wall
    /// normals of its course.
    pub fn new(map: Option<&OccupancyGrid>, hints: WallHints, opts: ComposeOptions) -> Self {
        Self {
            opts,
            map: map.map(|m| scene::grid(m, 0)),
            hints,
            odom: VecDeque::with_capacity(ODOM_HISTORY),
            mount: None,
            path: Trail::new(opts.path_step_m, opts.path_max_len),
            path_truth: Trail::new(opts.path_step_m, opts.path_max_len),
            last_path_ns: [None, None],
            last_waypoints_ns: None,
            wanted: Box::new(|_| true),
        }
    }

    /// Only topics for which `wanted` is true are built (the live view
    /// skips the channels nobody watches); state is kept up to date anyway.
    pub fn set_wanted(&mut self, wanted: impl Fn(&str) -> bool + Send + 'static) {
        self.wanted = Box::new(wanted);
    }

    fn wants(&self, topic: &str) -> bool {
        (self.wanted)(topic)
    }

    /// The map, stamped `stamp_ns` (none without a map).
    pub fn map_message(&self, stamp_ns: u64) -> Option<SceneMessage> {
        let mut g = self.map.clone()?;
        g.timestamp = Some(scene::timestamp(stamp_ns));
        Some(encode(topics::MAP, stamp_ns, &g))
    }

    /// The static transforms (the laser mount), once a scan has told it.
    pub fn static_transforms(&self) -> Option<SceneMessage> {
        let m = self.mount.as_ref()?;
        let stamp = m.transforms[0]
            .timestamp
            .map(|t| t.total_nanos())
            .unwrap_or(0);
        Some(encode(topics::TF_STATIC, stamp, m))
    }

    /// A scan: the `foxglove.LaserScan`, and the static transform when the
    /// mount is new or moved.
    pub fn scan(&mut self, m: &LaserScan, out: &mut Vec<SceneMessage>) {
        let mount = scene::laser_mount(m);
        let moved = self.mount.as_ref().is_none_or(|old| {
            old.transforms[0].translation != mount.transforms[0].translation
                || old.transforms[0].rotation != mount.transforms[0].rotation
        });
        if moved {
            self.mount = Some(mount);
            if self.wants(topics::TF_STATIC) {
                out.extend(self.static_transforms());
            }
        }
        if self.wants(topics::SCAN) {
            out.push(encode(
                topics::SCAN,
                m.header.stamp_ns,
                &scene::laser_scan(m),
            ));
        }
    }

    /// Odometry: `odom -> base_link`, and its JSON.
    pub fn odometry(&mut self, m: &Odometry, out: &mut Vec<SceneMessage>) {
        if self.odom.len() == ODOM_HISTORY {
            self.odom.pop_front();
        }
        self.odom.push_back((m.header.seq, m.pose));
        let s = m.header.stamp_ns;
        if self.wants(topics::TF) {
            let tf = FrameTransforms {
                transforms: vec![scene::transform(
                    s,
                    frames::ODOM,
                    frames::BASE_LINK,
                    &m.pose,
                )],
            };
            out.push(encode(topics::TF, s, &tf));
        }
        if self.wants(json_topics::ODOM) {
            out.push(encode_json(json_topics::ODOM, s, &json::odometry(m)));
        }
    }

    /// A pose estimate: the pose, its ellipse, `map -> odom` (from the
    /// odometry it was computed from; without odometry, `map -> odom` is
    /// the identity and `odom -> base_link` the pose), the believed path.
    pub fn pose(&mut self, m: &PoseEstimate, out: &mut Vec<SceneMessage>) {
        let s = m.header.stamp_ns;
        if self.wants(topics::POSE) {
            out.push(encode(
                topics::POSE,
                s,
                &scene::pose_in_frame(s, frames::MAP, &m.pose),
            ));
        }
        if self.wants(topics::POSE_COVARIANCE) {
            out.push(encode(
                topics::POSE_COVARIANCE,
                s,
                &scene::pose_covariance(m),
            ));
        }
        if self.wants(topics::TF) {
            let odom = self
                .odom
                .iter()
                .rev()
                .find(|(seq, _)| *seq == m.odom_seq)
                .or(self.odom.back());
            let transforms = match odom {
                Some((_, o)) => vec![scene::transform(
                    s,
                    frames::MAP,
                    frames::ODOM,
                    &map_to_odom(&m.pose, o),
                )],
                None => vec![
                    scene::transform(s, frames::MAP, frames::ODOM, &Pose2D::default()),
                    scene::transform(s, frames::ODOM, frames::BASE_LINK, &m.pose),
                ],
            };
            out.push(encode(topics::TF, s, &FrameTransforms { transforms }));
        }
        self.path.push(s, &m.pose);
        if self.wants(topics::PATH) && due(&mut self.last_path_ns[0], s, self.opts.path_period_ns) {
            out.push(encode(topics::PATH, s, &self.path.to_poses()));
        }
    }

    /// The simulator's truth: its pose, `map -> base_link_truth`, the true path.
    pub fn ground_truth(&mut self, m: &GroundTruth, out: &mut Vec<SceneMessage>) {
        let s = m.header.stamp_ns;
        if self.wants(topics::GROUND_TRUTH) {
            out.push(encode(
                topics::GROUND_TRUTH,
                s,
                &scene::pose_in_frame(s, frames::MAP, &m.pose),
            ));
        }
        if self.wants(topics::TF) {
            let tf = FrameTransforms {
                transforms: vec![scene::transform(
                    s,
                    frames::MAP,
                    frames::BASE_LINK_TRUTH,
                    &m.pose,
                )],
            };
            out.push(encode(topics::TF, s, &tf));
        }
        self.path_truth.push(s, &m.pose);
        if self.wants(topics::PATH_TRUTH)
            && due(&mut self.last_path_ns[1], s, self.opts.path_period_ns)
        {
            out.push(encode(topics::PATH_TRUTH, s, &self.path_truth.to_poses()));
        }
    }

    /// Both particle sets, downsampled.
    pub fn particles(&mut self, m: &ParticleCloud, out: &mut Vec<SceneMessage>) {
        let s = m.header.stamp_ns;
        let max = self.opts.max_particles;
        if self.wants(topics::PARTICLES) {
            out.push(encode(topics::PARTICLES, s, &scene::pose_particles(m, max)));
        }
        if self.wants(topics::WAYPOINT_PARTICLES) {
            out.push(encode(
                topics::WAYPOINT_PARTICLES,
                s,
                &scene::waypoint_particles(m, max),
            ));
        }
    }

    /// The waypoints' scene and JSON states, at most once per
    /// `waypoints_period_ns`.
    pub fn waypoints(&mut self, m: &WaypointStates, out: &mut Vec<SceneMessage>) {
        let s = m.header.stamp_ns;
        if !due(
            &mut self.last_waypoints_ns,
            s,
            self.opts.waypoints_period_ns,
        ) {
            return;
        }
        if self.wants(topics::WAYPOINTS) {
            out.push(encode(
                topics::WAYPOINTS,
                s,
                &scene::waypoints(m, &self.hints),
            ));
        }
        if self.wants(json_topics::WAYPOINT_STATES) {
            out.push(encode_json(
                json_topics::WAYPOINT_STATES,
                s,
                &json::waypoint_states(m),
            ));
        }
    }

    /// A GNSS fix (JSON).
    pub fn gnss(&mut self, m: &GnssFix, out: &mut Vec<SceneMessage>) {
        if self.wants(json_topics::GNSS) {
            out.push(encode_json(
                json_topics::GNSS,
                m.header.stamp_ns,
                &json::gnss(m),
            ));
        }
    }

    /// A velocity command (JSON).
    pub fn velocity_command(&mut self, m: &VelocityCommand, out: &mut Vec<SceneMessage>) {
        if self.wants(json_topics::CMD_VEL) {
            out.push(encode_json(
                json_topics::CMD_VEL,
                m.header.stamp_ns,
                &json::velocity_command(m),
            ));
        }
    }

    /// The navigator's status (JSON).
    pub fn nav_status(&mut self, m: &NavStatus, out: &mut Vec<SceneMessage>) {
        if self.wants(json_topics::NAV_STATUS) {
            out.push(encode_json(
                json_topics::NAV_STATUS,
                m.header.stamp_ns,
                &json::nav_status(m),
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use foxglove::Decode;

    fn zeroed<M: ipc_types::Message>() -> Box<M> {
        bytemuck::allocation::zeroed_box()
    }

    fn topics_of(out: &[SceneMessage]) -> Vec<&'static str> {
        out.iter().map(|m| m.topic).collect()
    }

    #[test]
    fn every_composed_topic_has_a_channel_and_decodes() {
        let specs: Vec<_> = channels().into_iter().map(|c| c.topic).collect();
        let mut c = Composer::new(None, WallHints::default(), ComposeOptions::default());
        let mut out = Vec::new();
        let mut scan = zeroed::<LaserScan>();
        scan.beam_count = 3;
        scan.mount.x = 0.45;
        c.scan(&scan, &mut out);
        c.odometry(&zeroed::<Odometry>(), &mut out);
        c.pose(&zeroed::<PoseEstimate>(), &mut out);
        c.ground_truth(&zeroed::<GroundTruth>(), &mut out);
        c.particles(&zeroed::<ParticleCloud>(), &mut out);
        c.waypoints(&zeroed::<WaypointStates>(), &mut out);
        c.gnss(&zeroed::<GnssFix>(), &mut out);
        c.velocity_command(&zeroed::<VelocityCommand>(), &mut out);
        c.nav_status(&zeroed::<NavStatus>(), &mut out);
        for m in &out {
            assert!(specs.contains(&m.topic), "{} has no channel", m.topic);
        }
        // The static transform came with the first scan, and only then.
        assert_eq!(topics_of(&out[..2]), [topics::TF_STATIC, topics::SCAN]);
        let tf = FrameTransforms::decode(&out[0].data[..]).unwrap();
        assert_eq!(tf.transforms[0].child_frame_id, frames::LASER);
        assert_eq!(tf.transforms[0].translation.unwrap().x, 0.45);
        let mut again = Vec::new();
        c.scan(&scan, &mut again);
        assert_eq!(topics_of(&again), [topics::SCAN]);
        assert!(c.map_message(0).is_none(), "no map given");
    }

    #[test]
    fn map_to_odom_uses_the_odometry_the_pose_was_computed_from() {
        let mut c = Composer::new(None, WallHints::default(), ComposeOptions::default());
        let mut out = Vec::new();
        for seq in 0..3u64 {
            let mut o = zeroed::<Odometry>();
            o.header.seq = seq;
            o.pose.x = seq as f64;
            c.odometry(&o, &mut out);
        }
        let mut p = zeroed::<PoseEstimate>();
        p.odom_seq = 1;
        p.pose.x = 1.5;
        out.clear();
        c.pose(&p, &mut out);
        let tf = out.iter().find(|m| m.topic == topics::TF).unwrap();
        let tf = FrameTransforms::decode(&tf.data[..]).unwrap();
        assert_eq!(tf.transforms.len(), 1);
        assert_eq!(tf.transforms[0].parent_frame_id, frames::MAP);
        assert_eq!(tf.transforms[0].child_frame_id, frames::ODOM);
        // Odometry 1 is at x = 1, the pose at 1.5: odom sits 0.5 m ahead.
        assert!((tf.transforms[0].translation.unwrap().x - 0.5).abs() < 1e-12);
    }

    #[test]
    fn without_odometry_the_pose_places_base_link_itself() {
        let mut c = Composer::new(None, WallHints::default(), ComposeOptions::default());
        let mut out = Vec::new();
        c.pose(&zeroed::<PoseEstimate>(), &mut out);
        let tf = out.iter().find(|m| m.topic == topics::TF).unwrap();
        let tf = FrameTransforms::decode(&tf.data[..]).unwrap();
        let pairs: Vec<_> = tf
            .transforms
            .iter()
            .map(|t| (t.parent_frame_id.as_str(), t.child_frame_id.as_str()))
            .collect();
        assert_eq!(
            pairs,
            [
                (frames::MAP, frames::ODOM),
                (frames::ODOM, frames::BASE_LINK)
            ]
        );
    }

    #[test]
    fn unwanted_topics_are_not_built_and_waypoints_are_rate_limited() {
        let mut c = Composer::new(None, WallHints::default(), ComposeOptions::default());
        c.set_wanted(|t| t == topics::WAYPOINTS);
        let mut out = Vec::new();
        let mut w = zeroed::<WaypointStates>();
        for stamp_ms in [0u64, 100, 200, 250, 400] {
            w.header.stamp_ns = stamp_ms * 1_000_000;
            c.waypoints(&w, &mut out);
            c.pose(&zeroed::<PoseEstimate>(), &mut out);
        }
        // 0, 200 and 400 ms: one every 200 ms of stamps; nothing else asked for.
        assert_eq!(topics_of(&out), [topics::WAYPOINTS; 3]);
    }
}
