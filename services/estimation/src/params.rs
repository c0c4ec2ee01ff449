//! Configuration of the estimator, as read from the `[estimator]` TOML config.
//!
//! Defaults come in named [`Profile`]s, one per kind of robot: the `profile`
//! key of `[estimator]` picks the base values (`wheel-odometry` when absent)
//! and every other key overrides one of them. Each sub-table is
//! `deny_unknown_fields`: an unknown key is an error that names it. The
//! values, and the measurements behind them, are documented on each field
//! and in `services/estimation/README.md`.

use serde::{Deserialize, Serialize};

/// Which sensors correct the self-position particle filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Odometry only (plus GNSS when enabled, plus the waypoint feedback when
    /// `feedback = true`): the paper's experiment. Default.
    #[default]
    DeadReckoning,
    /// LIDAR likelihood field against an occupancy grid map (AMCL's default
    /// model), plus GNSS and waypoint feedback when enabled. Needs a map.
    LidarMap,
}

/// A named set of defaults for one kind of robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Profile {
    /// A robot whose heading and distance both come from its wheels: heading
    /// errors of degrees per turn, distance errors of a few per cent, both
    /// systematic. Default. The values hold on the two Radish logs (5 seeds)
    /// and the ten-building suite (3 seeds) without per-log changes; see
    /// [`EstimatorParams::wheel_odometry`].
    #[default]
    WheelOdometry,
    /// The paper's wheelchair: wheel odometry for distance, a fibre-optic
    /// gyro for heading (heading drift about 0.1 deg per minute). The paper's
    /// experiment (`mfnav experiment` in dead-reckoning mode) is calibrated
    /// with it; see [`EstimatorParams::fog_wheelchair`].
    FogWheelchair,
}

/// Everything the [`Estimator`](crate::Estimator) is configured with.
///
/// Read from TOML through [`EstimatorParams::from_table`]: the `profile` key
/// chooses the base values, the other keys override them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "toml::Table")]
pub struct EstimatorParams {
    /// The profile the defaults came from (`wheel-odometry` when absent).
    pub profile: Profile,
    /// `dead-reckoning` (default) or `lidar-map`.
    pub mode: Mode,
    /// Mutual feedback from the waypoint filter into the pose filter
    /// (paper section 3.3). Default `true`. When `false` the waypoint filter
    /// still runs (the corrected waypoint is still produced for steering and
    /// switching) but the pose filter never hears from it.
    pub feedback: bool,
    /// The self-position particle filter.
    pub pose: PoseFilterParams,
    /// Odometry motion model, gating and plausibility checks.
    pub motion: MotionParams,
    /// LIDAR likelihood-field correction (used in `lidar-map` mode).
    pub lidar: LikelihoodParams,
    /// GNSS correction.
    pub gnss: GnssParams,
    /// Waypoint particle filter and its geometric measurement.
    pub waypoint: WaypointParams,
    /// Time sanity of the input streams.
    pub time: crate::stamps::TimeParams,
    /// Localisation health and the LOST flag (`lidar-map` mode).
    pub health: HealthParams,
}

impl Default for EstimatorParams {
    /// The [`Profile::WheelOdometry`] defaults.
    fn default() -> Self {
        Self::wheel_odometry()
    }
}

impl EstimatorParams {
    /// The defaults of `profile`.
    pub fn for_profile(profile: Profile) -> Self {
        match profile {
            Profile::WheelOdometry => Self::wheel_odometry(),
            Profile::FogWheelchair => Self::fog_wheelchair(),
        }
    }

    /// The [`Profile::WheelOdometry`] defaults: every sub-table's `Default`.
    pub fn wheel_odometry() -> Self {
        Self {
            profile: Profile::WheelOdometry,
            mode: Mode::DeadReckoning,
            feedback: true,
            pose: PoseFilterParams::default(),
            motion: MotionParams::default(),
            lidar: LikelihoodParams::default(),
            gnss: GnssParams::default(),
            waypoint: WaypointParams::default(),
            time: crate::stamps::TimeParams::default(),
            health: HealthParams::default(),
        }
    }

    /// The [`Profile::FogWheelchair`] defaults: the wheel-odometry ones with
    /// the motion noise of a gyro-stabilised heading and the filter size the
    /// paper's experiment was calibrated with (`deploy/config/stack.toml`):
    /// `alpha1..4` = 0.002, 0.0002, 0.2, 0.005 (heading noise two orders
    /// below wheel odometry's), no odometry-scale state (the simulated
    /// wheelchair's scale error is what the waypoint feedback corrects in the
    /// paper's experiment), 2000 particles, `sigma_hit` 0.2 m (the simulated
    /// UTM-30LX on a 5 cm grid), no random-particle recovery, `jump_margin`
    /// 0.05.
    pub fn fog_wheelchair() -> Self {
        let mut p = Self::wheel_odometry();
        p.profile = Profile::FogWheelchair;
        p.pose.particles = 2000;
        p.pose.alpha_slow = 0.0;
        p.pose.alpha_fast = 0.0;
        p.motion.alpha1 = 0.002;
        p.motion.alpha2 = 0.0002;
        p.motion.alpha3 = 0.2;
        p.motion.alpha4 = 0.005;
        p.motion.jump_margin = 0.05;
        p.motion.scale_sigma = 0.0;
        p.motion.rotation_scale_sigma = 0.0;
        p.motion.lying_share = 0.0;
        p.lidar.sigma_hit = 0.2;
        p
    }

    /// Builds the parameters from an `[estimator]` table: the defaults of its
    /// `profile`, overridden key by key. Unknown keys and values of the wrong
    /// type are errors naming the key (`motion.alpha1: ...`).
    pub fn from_table(table: toml::Table) -> Result<Self, String> {
        let profile = match table.get("profile") {
            None => Profile::default(),
            Some(v) => Profile::deserialize(v.clone()).map_err(|e| format!("profile: {e}"))?,
        };
        let mut merged = toml::Table::try_from(Self::for_profile(profile))
            .map_err(|e| format!("defaults of profile {profile:?}: {e}"))?;
        overlay(&mut merged, table, "")?;
        let f = Fields::deserialize(merged).map_err(|e| e.to_string())?;
        let Fields {
            profile,
            mode,
            feedback,
            pose,
            motion,
            lidar,
            gnss,
            waypoint,
            time,
            health,
        } = f;
        Ok(Self {
            profile,
            mode,
            feedback,
            pose,
            motion,
            lidar,
            gnss,
            waypoint,
            time,
            health,
        })
    }
}

impl TryFrom<toml::Table> for EstimatorParams {
    type Error = String;
    fn try_from(table: toml::Table) -> Result<Self, String> {
        Self::from_table(table)
    }
}

/// The fields of [`EstimatorParams`] as read once the profile's defaults and
/// the file's keys are merged (every key present).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Fields {
    profile: Profile,
    mode: Mode,
    feedback: bool,
    pose: PoseFilterParams,
    motion: MotionParams,
    lidar: LikelihoodParams,
    gnss: GnssParams,
    waypoint: WaypointParams,
    time: crate::stamps::TimeParams,
    health: HealthParams,
}

/// Writes `user`'s keys over `base` (recursively for tables). A key `base`
/// does not have is unknown; a value of another type than the default's is
/// wrong (an integer where a float is expected is accepted).
fn overlay(base: &mut toml::Table, user: toml::Table, path: &str) -> Result<(), String> {
    for (key, value) in user {
        let here = if path.is_empty() {
            key.clone()
        } else {
            format!("{path}.{key}")
        };
        let Some(slot) = base.get_mut(&key) else {
            let known: Vec<&str> = base.keys().map(String::as_str).collect();
            return Err(format!(
                "unknown key `{here}` (expected one of: {})",
                known.join(", ")
            ));
        };
        match (slot, value) {
            (toml::Value::Table(b), toml::Value::Table(u)) => overlay(b, u, &here)?,
            (slot @ toml::Value::Float(_), toml::Value::Integer(i)) => {
                *slot = toml::Value::Float(i as f64)
            }
            (slot, value) if slot.same_type(&value) => *slot = value,
            (slot, value) => {
                return Err(format!(
                    "`{here}`: expected {}, found {} ({value})",
                    slot.type_str(),
                    value.type_str()
                ));
            }
        }
    }
    Ok(())
}

/// Particle set size, resampling and recovery of the self-position filter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PoseFilterParams {
    /// Number of particles when KLD adaptation is off, and the initial number
    /// when it is on. Default 5000 (AMCL's `max_particles`; the CPU per update
    /// at 60 beams is in the README's benchmark table).
    pub particles: usize,
    /// Resample when the effective sample size `1 / sum(w^2)` falls below
    /// this fraction of the particle count. Default 0.5.
    pub resample_ess_ratio: f64,
    /// KLD-adaptive particle count (Fox 2003). Default `false`.
    pub kld: bool,
    /// Lower bound of the KLD-adaptive count (AMCL `min_particles`). Default 500.
    pub min_particles: usize,
    /// Upper bound of the KLD-adaptive count (AMCL `max_particles`). Default 5000.
    pub max_particles: usize,
    /// KLD bound epsilon (AMCL `kld_err`). Default 0.01.
    pub kld_err: f64,
    /// Upper standard normal quantile used by the KLD bound (AMCL `kld_z`,
    /// used directly as the quantile like AMCL does). Default 0.99.
    pub kld_z: f64,
    /// KLD histogram bin size in x and y, metres (AMCL: 0.5). Default 0.5.
    pub kld_bin_xy: f64,
    /// KLD histogram bin size in yaw, radians (AMCL: 10 deg). Default 0.1745.
    pub kld_bin_yaw: f64,
    /// Augmented MCL (Thrun et al., Table 8.3; AMCL `recovery_alpha_slow`):
    /// rate of the long-term average of the per-beam likelihood. 0 disables
    /// the recovery. Needs a map (particles are injected over free space).
    /// Default 0.001 (the book's example value).
    pub alpha_slow: f64,
    /// Augmented MCL (AMCL `recovery_alpha_fast`): rate of the short-term
    /// average. Random poses are injected with probability
    /// `max(0, 1 - w_fast / w_slow)` per particle at resampling. Default 0.1.
    pub alpha_fast: f64,
}

impl Default for PoseFilterParams {
    fn default() -> Self {
        Self {
            particles: 5000,
            resample_ess_ratio: 0.5,
            kld: false,
            min_particles: 500,
            max_particles: 5000,
            kld_err: 0.01,
            kld_z: 0.99,
            kld_bin_xy: 0.5,
            kld_bin_yaw: 10f64.to_radians(),
            alpha_slow: 0.001,
            alpha_fast: 0.1,
        }
    }
}

/// Odometry motion model (Thrun et al., Probabilistic Robotics, Table 5.6,
/// parameterised like AMCL's `diff` model) and the odometry checks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotionParams {
    /// Rotation noise from rotation (AMCL `odom_alpha1`). Default 0.1: wheel
    /// odometry turns with errors of degrees per turn; with the gyro
    /// profile's 0.002 the filter loses track at the first fast turns of the
    /// MIT log.
    pub alpha1: f64,
    /// Rotation noise from translation, rad^2/m^2 (AMCL `odom_alpha2`).
    /// Default 0.05.
    pub alpha2: f64,
    /// Translation noise from translation (AMCL `odom_alpha3`). Default 0.2,
    /// AMCL's.
    pub alpha3: f64,
    /// Translation noise from rotation, m^2/rad^2 (AMCL `odom_alpha4`).
    /// Default 0.02.
    pub alpha4: f64,
    /// Standard deviation of the odometry's distance scale error, as a
    /// fraction (0.03 = 3 %). Each particle carries its own scale factor,
    /// drawn from `N(1, scale_sigma)` at initialisation and applied to every
    /// translation it integrates: a systematic error is modelled as what it
    /// is, so the spread along a corridor the scan does not constrain grows
    /// with the distance driven like the real error does (independent
    /// per-step noise grows with its square root only, and the set
    /// collapses). Wherever the scan constrains the position, particles of
    /// the wrong scale die out and the filter learns the robot's scale.
    /// 0 disables. Default 0.03.
    pub scale_sigma: f64,
    /// Standard deviation of the odometry's rotation scale error (wheel-base
    /// error, gyro scale), as a fraction; per particle like `scale_sigma`.
    /// 0 disables. Default 0.03.
    pub rotation_scale_sigma: f64,
    /// Random walk of the per-particle scale factors, per square-root metre
    /// driven (tyre wear, load, floor changes make the scale drift). Default
    /// 0.002.
    pub scale_walk: f64,
    /// Translation since the last filter update that triggers a motion
    /// update (AMCL `update_min_d`), metres. Default 0.2.
    pub update_min_d: f64,
    /// Rotation since the last filter update that triggers a motion update
    /// (AMCL `update_min_a`), radians. Default pi/6.
    pub update_min_a: f64,
    /// Fastest physically possible speed, m/s. An odometry step longer than
    /// `max_speed * dt + jump_margin` is a kidnap. Default 2.0 (the paper's
    /// wheelchair drives at most 1.1 m/s).
    pub max_speed: f64,
    /// Fastest physically possible yaw rate, rad/s. Default 4.0.
    pub max_yaw_rate: f64,
    /// Slack added to the allowed step (quantisation, timestamp jitter),
    /// metres and radians. Default 0.4: the MIT odometry has glitches of
    /// 0.8 m (real jumps, caught) and steps of up to 0.3 m more than its
    /// stamps allow at its fastest (not jumps).
    pub jump_margin: f64,
    /// Shortest time over which a step is judged, seconds: odometry stamped
    /// on arrival comes in bursts (samples 0.3 ms apart carrying a period's
    /// motion each), whose own stamps would make every step a jump.
    /// Default 0.2.
    pub jump_window_s: f64,
    /// Longest gap from the last odometry sample to a scan's stamp that is
    /// bridged by the odometry's recent velocity, seconds (`lidar-map`
    /// mode). AMCL looks the odometry up at the scan's stamp (tf
    /// interpolation); a process cannot wait for the next sample without
    /// adding an odometry period to every cycle's latency, so the motion up
    /// to the stamp is extrapolated and the next sample corrects what the
    /// extrapolation got wrong. Default 0.15 (above the 0.1 s period of
    /// 10 Hz wheel odometry). 0 weighs the scan at the last sample.
    pub extrapolate_s: f64,
    /// Share of the particles whose translation at a motion update is the
    /// odometry's scaled by a factor drawn uniformly from [-1, 3] instead of
    /// the noise model's: odometry that lies (wheels slipping while the robot
    /// stands, a robot backing up while its odometry counts forward) puts
    /// the robot where no Gaussian around the reported motion reaches, and
    /// these particles let the scan overrule it (`lidar-map` mode only:
    /// without a map nothing sorts them out). The factor's mean is 1: in
    /// a direction the scan does not constrain (a corridor) they widen the
    /// set without dragging it (a factor in [-1, 1] made the estimate lag
    /// 5 % behind in the corridor test). Default 0.05 (250 of 5000). 0
    /// disables.
    pub lying_share: f64,
    /// Standard deviation of the position spread added on a kidnap, metres.
    /// Default 2.0.
    pub kidnap_sigma_xy: f64,
    /// Standard deviation of the yaw spread added on a kidnap, radians.
    /// Default 0.5.
    pub kidnap_sigma_yaw: f64,
}

impl Default for MotionParams {
    fn default() -> Self {
        Self {
            alpha1: 0.1,
            alpha2: 0.05,
            alpha3: 0.2,
            alpha4: 0.02,
            scale_sigma: 0.03,
            rotation_scale_sigma: 0.03,
            scale_walk: 0.002,
            update_min_d: 0.2,
            update_min_a: std::f64::consts::PI / 6.0,
            max_speed: 2.0,
            max_yaw_rate: 4.0,
            jump_margin: 0.4,
            jump_window_s: 0.2,
            extrapolate_s: 0.15,
            lying_share: 0.05,
            kidnap_sigma_xy: 2.0,
            kidnap_sigma_yaw: 0.5,
        }
    }
}

/// How the per-beam likelihoods `pz` of one scan are combined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BeamCombination {
    /// Thrun et al., Table 6.3: `q = prod pz` (evaluated as `sum ln pz` over
    /// a precomputed log field). Sharper than AMCL's form, so it pulls the
    /// estimate harder against biased odometry; `max_beams` bounds the
    /// over-confidence of treating beams as independent. Default.
    #[default]
    Product,
    /// AMCL's ad-hoc `q = 1 + sum pz^3` (`amcl_laser.cpp`), robust to
    /// unmodelled obstacles but weak.
    AmclCubes,
}

/// LIDAR likelihood-field model (Thrun et al. section 6.4; AMCL
/// `likelihood_field`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LikelihoodParams {
    /// Weight of the Gaussian hit term (AMCL `laser_z_hit`). Default 0.95.
    pub z_hit: f64,
    /// Weight of the uniform random term (AMCL `laser_z_rand`). Default 0.05.
    pub z_rand: f64,
    /// Standard deviation of the hit term, metres (AMCL `laser_sigma_hit`).
    /// Default 0.3: maps built from real logs (5 cm cells, walls a few cells
    /// thick) and the beams of a SICK LMS are coarser than a simulated
    /// Hokuyo; 0.2 lets the product of 60 beams over-commit on them.
    pub sigma_hit: f64,
    /// Distance at which the distance field saturates, metres (AMCL
    /// `laser_likelihood_max_dist`). Default 2.0.
    pub max_dist: f64,
    /// Beams used per update, evenly spread over the valid beams (AMCL
    /// `laser_max_beams`). Default 60.
    pub max_beams: usize,
    /// Longest range used, metres; 0 means the scan's `range_max`
    /// (AMCL `laser_max_range`). Default 0.0.
    pub max_range: f64,
    /// `product` (default) or `amcl-cubes`.
    pub combine: BeamCombination,
}

impl Default for LikelihoodParams {
    fn default() -> Self {
        Self {
            z_hit: 0.95,
            z_rand: 0.05,
            sigma_hit: 0.3,
            max_dist: 2.0,
            max_beams: 60,
            max_range: 0.0,
            combine: BeamCombination::Product,
        }
    }
}

/// GNSS fix correction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GnssParams {
    /// Use GNSS fixes. Default `false`.
    pub enabled: bool,
    /// Squared Mahalanobis distance beyond which a fix is rejected as an
    /// outlier (chi-square, 2 dof, 99.9 %). Default 13.8.
    pub gate: f64,
}

impl Default for GnssParams {
    fn default() -> Self {
        Self {
            enabled: false,
            gate: 13.8,
        }
    }
}

/// Waypoint particle filter (paper eqs. 1-11) and the geometric measurement
/// (paper section 3.2.2, Figs. 2 and 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WaypointParams {
    /// Particles of the waypoint filter. Default 500.
    pub particles: usize,
    /// Smallest standard deviation of the waypoint particle spread, metres
    /// (the spread otherwise follows the self-position spread). Default 0.02.
    pub min_sigma: f64,
    /// Standard deviation of the measured position `D` along each
    /// constrained direction (the measured PDF `A`, eq. 11), metres. Default 0.05.
    pub measurement_sigma: f64,
    /// Scan points farther than `d + search_margin` from the waypoint are not
    /// considered wall points, metres. Default 1.5.
    pub search_margin: f64,
    /// The search radius grows by this many standard deviations of the
    /// self-position (largest axis): the larger the pose error may be, the
    /// farther from the waypoint the wall may appear. Default 3.0.
    pub search_sigmas: f64,
    /// Radius of the wall segment grown around the nearest point, metres.
    /// Default 0.75.
    pub segment_radius: f64,
    /// Least number of points in a fitted wall segment. Default 6.
    pub min_points: usize,
    /// Least length of a fitted wall segment, metres. Default 0.5: the arc
    /// of a person (radius up to about 0.6 m) stays within `inlier_dist` of
    /// a chord for less than that, so people do not pass as walls.
    pub min_length: f64,
    /// RANSAC inlier distance, metres. Default 0.05.
    pub inlier_dist: f64,
    /// Least inlier fraction for the segment to count as straight. Default 0.8.
    pub min_inlier_ratio: f64,
    /// Largest RMS residual of the least-squares refit, metres. Default 0.04.
    pub max_rms: f64,
    /// RANSAC iterations. Default 40.
    pub ransac_iterations: usize,
    /// Largest deviation from perpendicular of the two lines of a corner,
    /// radians. Default 0.35 (20 deg).
    pub corner_tolerance: f64,
    /// A wall waypoint with a `wall_yaw` takes only a fitted segment whose
    /// normal is within this angle (plus three heading standard deviations)
    /// of that direction, or of its opposite (the far side of a corridor),
    /// radians: a wall crossing the waypoint's (the corridor's end, seen
    /// before its corner) would move the pose along the corridor and shrink
    /// the spread there, so that the next corner is gated out as
    /// implausible. Default 0.5 (29 deg): between the heading error of the
    /// own wall seen from a drifting pose (up to about 20 deg on the Radish
    /// logs) and the crossing walls of buildings (85-95 deg on MIT CSAIL)
    /// and of the oblique test worlds (40-75 deg). Measured with 10 feedback
    /// seeds, dead reckoning: MIT 1.86 m without the gate, 2.01 / 1.84 /
    /// 1.86 m at 0.35 / 0.5 / 0.8; Intel 11.33 m without, 10.76 / 10.37 /
    /// 10.69 m; the oblique worlds' robots stop failing at corners.
    pub wall_angle_gate: f64,
    /// The wall ahead (issue item "a wall ahead"): the end wall of the next
    /// corner waypoint (the active one while it is farther than
    /// `max_robot_distance`, or the one after an active wall waypoint, at
    /// any distance) is measured up to this distance and fixes the position
    /// along the corridor, which side walls never do; metres, 0 turns it
    /// off. Default 100.0, beyond any indoor LIDAR: the sensor's own range
    /// decides (a wall it does not see gives no measurement). On the
    /// paper's course (UTM-30LX, 30 m) it takes feedback ON from 0.154 to
    /// 0.075 m average, waypoint 6 from 0.81 to 0.02 m.
    pub wall_ahead_range: f64,
    /// No measurement while the believed robot is farther than this from the
    /// waypoint, metres. Default 6.0.
    pub max_robot_distance: f64,
    /// No feedback into the pose (the waypoint's own or the wall ahead)
    /// while the self-position's largest standard deviation exceeds this,
    /// metres (counted in `feedback_too_uncertain`; the waypoint filter
    /// still takes the measurement, as with the feedback off). A
    /// wall tells which way the pose is wrong only while the pose is known
    /// well enough to tell which wall in the scan is the waypoint's; beyond
    /// that the nearest wall that passes the gates is a guess, and the
    /// feedback's resampling picks the particles whose headings agree with
    /// the guess, collapsing the spread around it. Default 5.0. In the
    /// building suite (dead reckoning, waypoints every 4 m where a wall is
    /// near, drive seed 1, 3 feedback seeds) the drives reach waypoints
    /// 30-40 m off after 100 m without one; with no limit one such wall
    /// took a 30 m sigma down to 0.2 m with the pose still 33 m off, and
    /// feedback ON was worse than OFF in Acapulco (18.1 against 17.0 m) and
    /// FHW (9.5 against 8.9 m). At 2 / 3 / 5 m neither is worse, at 10 m
    /// FHW is again (9.45 m); 2-3 m give up part of the gains elsewhere
    /// (Orebro 8.7 m with no limit, 9.4 / 9.6 / 8.7 m at 2 / 3 / 5 m;
    /// Infinite Corridor 0.98 m, 1.48 / 1.09 / 1.05 m). Position feedback
    /// only (`heading_feedback` off) in these figures. On the
    /// Radish logs 5 m gives MIT 1.75 m, Intel 10.02 m (no limit: 1.82,
    /// 10.06 m). The paper's course and the oblique worlds never come near it.
    pub max_pose_sigma: f64,
    /// The feedback re-weighting is applied in tempered stages when in one
    /// step it would leave an effective sample size below this fraction of
    /// the particles (progressive correction). Default 0.3.
    pub feedback_min_ess: f64,
    /// Most tempered stages of one feedback. Default 8.
    pub feedback_max_stages: usize,
    /// Roughening factor between the stages (Gordon et al. 1993: jitter of
    /// `roughening * range * N^(-1/3)` along the constrained directions).
    /// Default 0.2.
    pub roughening: f64,
    /// Plausibility gate: a measured `D` farther from the nominal waypoint,
    /// along the constrained directions, than this many standard deviations
    /// of the pose uncertainty (plus `gate_floor`) is rejected. Default 4.0.
    pub gate_sigmas: f64,
    /// Standard deviation added to the pose uncertainty in the gate, so that
    /// an over-confident pose filter still accepts corrections, metres.
    /// Default 0.5.
    pub gate_floor: f64,
    /// Heading from walls (`paper+heading`): when the waypoint gives its
    /// wall's map direction (`wall_yaw`), the wall fitted in the scan also
    /// measures the robot's heading (the far side of a corridor too, half a
    /// turn away), and the feedback applies a heading Gaussian beside the
    /// position product of eq. 12. `false` is the paper's feedback
    /// (`paper`: position only; a waypoint file without `wall_yaw` gets it
    /// anyway). Default true: a robot without the paper's fibre-optic gyro
    /// drifts in heading, and a wall 20 deg off in the believed frame puts
    /// the measured waypoint in the wrong place. Measured at the defaults
    /// (dead reckoning, 3 feedback seeds), `paper` against `paper+heading`:
    /// building suite (drive seed 1) CSAIL 1.73 / 1.15 m, Infinite Corridor
    /// 1.05 / 0.74 m, Orebro 8.72 / 7.21 m, Seattle 0.59 / 0.35 m, FHW
    /// 8.85 / 8.27 m, Belgioioso 9.49 / 9.39 m, Freiburg 101 16.23 / 16.10 m
    /// (both worse than OFF, 14.86 m); MIT CSAIL 1.75 / 1.96 m, Intel
    /// 10.02 / 9.96 m.
    pub heading_feedback: bool,
    /// Standard deviation of a wall's heading measurement beyond what the
    /// line fit gives (`sqrt(12) rms / (length sqrt(inliers))`), radians.
    /// Default 0.02 (about 1 deg: walls are not perfectly straight).
    pub heading_sigma: f64,
    /// Heading gate: a heading measurement farther from the believed heading
    /// than this many standard deviations of the pose's heading spread and
    /// the measurement together is rejected (and counted), radians of
    /// floor added to the spread. Default 0.1.
    pub heading_gate_floor: f64,
    /// Largest angle between a fitted wall's normal and the waypoint's
    /// `wall_yaw` (seen from the believed pose) for the wall to give a
    /// heading, radians; beyond it the fitted line is another wall and only
    /// its distance is used. On MIT CSAIL the waypoints' own walls came
    /// within 15 deg, the far side of a corridor at 160-180 deg and crossing
    /// walls at 85-95 deg. Default 0.35 (20 deg).
    pub heading_gate_max: f64,
}

impl Default for WaypointParams {
    fn default() -> Self {
        Self {
            particles: 500,
            min_sigma: 0.02,
            measurement_sigma: 0.05,
            search_margin: 1.5,
            search_sigmas: 3.0,
            segment_radius: 0.75,
            min_points: 6,
            min_length: 0.5,
            inlier_dist: 0.05,
            min_inlier_ratio: 0.8,
            max_rms: 0.04,
            ransac_iterations: 40,
            corner_tolerance: 0.35,
            wall_angle_gate: 0.5,
            wall_ahead_range: 100.0,
            max_robot_distance: 6.0,
            max_pose_sigma: 5.0,
            feedback_min_ess: 0.3,
            feedback_max_stages: 8,
            roughening: 0.2,
            gate_sigmas: 4.0,
            gate_floor: 0.5,
            heading_feedback: true,
            heading_sigma: 0.02,
            heading_gate_floor: 0.1,
            heading_gate_max: 0.35,
        }
    }
}

/// Localisation health (`lidar-map` mode): the share of the scan's beams the
/// map explains at the estimated pose, smoothed over scans, and the LOST flag
/// with hysteresis. Published in every pose; the navigator slows down when
/// the share is low and stops while LOST.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HealthParams {
    /// A beam matches when its end point lies within this distance of an
    /// occupied cell, metres. Default 0.3 (one `sigma_hit`). Must be below
    /// `lidar.max_dist`.
    pub match_dist: f64,
    /// Weight of the newest scan in the smoothed share (exponential
    /// average). Default 0.2: about five scans, so one scan blocked by a
    /// passer-by does not raise the flag.
    pub smoothing: f64,
    /// LOST is raised when the smoothed share falls below this. Default 0.6:
    /// a localised filter scores 0.93-1.0 on the MIT CSAIL log and 0.78-1.0
    /// on the cluttered Intel log (lowest smoothed value over the run, 5000
    /// particles, 60 beams), a filter at a wrong pose in a simulated loop of
    /// halls 0.4-0.7.
    pub lost_below: f64,
    /// LOST is cleared when the smoothed share rises above this. Default 0.8
    /// (above what the wrong poses of the simulated loop reach).
    pub found_above: f64,
    /// While LOST, at least this share of the particles is replaced by
    /// random free-space poses at every LIDAR update (sensor resetting,
    /// Lenser & Veloso 2000), whatever the augmented-MCL averages say: those
    /// restart after an injection (as in AMCL) and soon take a lost filter's
    /// likelihood as the normal level. Default 0.05 (250 of 5000 particles
    /// per update). 0 leaves recovery to the averages alone.
    pub lost_injection: f64,
}

impl Default for HealthParams {
    fn default() -> Self {
        Self {
            match_dist: 0.3,
            smoothing: 0.2,
            lost_below: 0.6,
            found_above: 0.8,
            lost_injection: 0.05,
        }
    }
}
