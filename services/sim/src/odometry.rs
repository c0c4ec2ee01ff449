//! Dead-reckoning error model: what wheel encoders and a gyro report for a
//! true motion.
//!
//! Per run (drawn once from the seed), systematic errors:
//! - a common distance scale error `k_s ~ N(0, scale_sigma)` (tyre
//!   compression under load, floor surface, slip that does not average out);
//! - per-wheel scale errors `k_l, k_r ~ N(0, wheel_scale_sigma)` (unequal
//!   tyre radii). They add `(k_l + k_r) / 2` to the distance scale and, when
//!   the heading comes from the wheels, a heading bias of `(k_r - k_l) / b`
//!   radians per metre travelled (`b` the track width; Borenstein & Feng,
//!   "Measurement and correction of systematic odometry errors in mobile
//!   robots", IEEE T-RA 12(6), 1996);
//! - a gyro bias `b_g ~ N(0, gyro_bias_sigma)` rad/s and a gyro scale error
//!   `k_g ~ N(0, gyro_scale_sigma)`.
//!
//! Per step, random errors that grow with the square root of the motion
//! (independent increments, as in the odometry model of Thrun, Burgard & Fox,
//! Probabilistic Robotics, ch. 5.4): distance noise with standard deviation
//! `distance_noise * sqrt(|ds|)`, heading noise `rotation_noise * sqrt(|dth|)
//! + heading_noise_per_metre * sqrt(|ds|)`, and the gyro's angle random walk
//! `gyro_noise * sqrt(dt)`.

use crate::robot::integrate_increment;
use mfnav_geom::Pose2;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Where the odometry heading comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum HeadingSource {
    /// Integrated gyro rate (the paper's robot has a fibre-optic gyro).
    #[default]
    Gyro,
    /// Difference of the wheel travels divided by the track width.
    Wheels,
}

/// One named set of dead-reckoning error parameters (standard deviations).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseProfile {
    /// Heading from the gyro or from the wheels.
    pub heading_source: HeadingSource,
    /// Per-run common distance scale error, fraction (0.01 = 1 %).
    pub scale_sigma: f64,
    /// Per-run scale error of each wheel, fraction.
    pub wheel_scale_sigma: f64,
    /// Per-run gyro bias, rad/s.
    pub gyro_bias_sigma: f64,
    /// Per-run gyro scale factor error, fraction.
    pub gyro_scale_sigma: f64,
    /// Random distance error, metres per sqrt(metre) travelled.
    pub distance_noise: f64,
    /// Random heading error, radians per sqrt(radian) turned.
    pub rotation_noise: f64,
    /// Random heading error from slip while driving, radians per sqrt(metre).
    pub heading_noise_per_metre: f64,
    /// Gyro angle random walk, radians per sqrt(second).
    pub gyro_noise: f64,
}

impl Default for NoiseProfile {
    /// The `ideal` profile: no error at all.
    fn default() -> Self {
        Self {
            heading_source: HeadingSource::Gyro,
            scale_sigma: 0.0,
            wheel_scale_sigma: 0.0,
            gyro_bias_sigma: 0.0,
            gyro_scale_sigma: 0.0,
            distance_noise: 0.0,
            rotation_noise: 0.0,
            heading_noise_per_metre: 0.0,
            gyro_noise: 0.0,
        }
    }
}

impl NoiseProfile {
    /// The calibrated `paper` profile, the same numbers as
    /// `deploy/noise-profiles.toml` (see the reasoning there).
    pub fn paper() -> Self {
        Self {
            heading_source: HeadingSource::Gyro,
            scale_sigma: 0.043,
            wheel_scale_sigma: 0.01,
            gyro_bias_sigma: 5.0e-5,
            gyro_scale_sigma: 0.003,
            distance_noise: 0.02,
            rotation_noise: 0.005,
            heading_noise_per_metre: 0.0005,
            gyro_noise: 5.0e-5,
        }
    }

    fn validate(&self) -> Result<(), (&'static str, f64)> {
        for (k, v) in [
            ("scale_sigma", self.scale_sigma),
            ("wheel_scale_sigma", self.wheel_scale_sigma),
            ("gyro_bias_sigma", self.gyro_bias_sigma),
            ("gyro_scale_sigma", self.gyro_scale_sigma),
            ("distance_noise", self.distance_noise),
            ("rotation_noise", self.rotation_noise),
            ("heading_noise_per_metre", self.heading_noise_per_metre),
            ("gyro_noise", self.gyro_noise),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((k, v));
            }
        }
        Ok(())
    }
}

/// Why a noise profile file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum NoiseProfileError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The TOML is malformed or has an unknown key (the message names it).
    #[error("{path}: {message}")]
    Toml {
        /// The file.
        path: PathBuf,
        /// The parser's message, naming the key and location.
        message: String,
    },
    /// A value is negative or not finite.
    #[error("{path}: profiles.{profile}.{key}: {value} must be finite and >= 0")]
    BadValue {
        /// The file.
        path: PathBuf,
        /// The profile.
        profile: String,
        /// The key.
        key: &'static str,
        /// The value found.
        value: f64,
    },
    /// The requested profile is not in the file.
    #[error("{path}: no profile `{name}` (have: {available})")]
    UnknownProfile {
        /// The file.
        path: PathBuf,
        /// The requested name.
        name: String,
        /// The names in the file, comma separated.
        available: String,
    },
}

/// The named profiles of a TOML file (`[profiles.paper]`, `[profiles.ideal]`, ...).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct NoiseProfiles {
    /// Profiles by name.
    pub profiles: BTreeMap<String, NoiseProfile>,
    #[serde(skip)]
    path: PathBuf,
}

impl NoiseProfiles {
    /// Reads and validates a profile file. Unknown keys are errors.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, NoiseProfileError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| NoiseProfileError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses profile TOML text; `path` is only used in error messages.
    pub fn parse(text: &str, path: impl AsRef<Path>) -> Result<Self, NoiseProfileError> {
        let path = path.as_ref();
        let mut p: NoiseProfiles = toml::from_str(text).map_err(|e| NoiseProfileError::Toml {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
        for (name, prof) in &p.profiles {
            prof.validate()
                .map_err(|(key, value)| NoiseProfileError::BadValue {
                    path: path.to_owned(),
                    profile: name.clone(),
                    key,
                    value,
                })?;
        }
        p.path = path.to_owned();
        Ok(p)
    }

    /// The profile called `name`.
    pub fn get(&self, name: &str) -> Result<NoiseProfile, NoiseProfileError> {
        self.profiles
            .get(name)
            .copied()
            .ok_or_else(|| NoiseProfileError::UnknownProfile {
                path: self.path.clone(),
                name: name.to_owned(),
                available: self.profiles.keys().cloned().collect::<Vec<_>>().join(", "),
            })
    }
}

/// The systematic errors of one run, drawn once from a [`NoiseProfile`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SystematicErrors {
    /// Common distance scale error, fraction.
    pub scale: f64,
    /// Left wheel scale error, fraction.
    pub left: f64,
    /// Right wheel scale error, fraction.
    pub right: f64,
    /// Gyro bias, rad/s.
    pub gyro_bias: f64,
    /// Gyro scale error, fraction.
    pub gyro_scale: f64,
}

/// The odometry integrator of one run: turns true motion increments into
/// the dead-reckoned pose in the `odom` frame.
#[derive(Debug, Clone)]
pub struct Odometry {
    profile: NoiseProfile,
    track_width: f64,
    sys: SystematicErrors,
    pose: Pose2,
}

fn gauss<R: Rng + ?Sized>(rng: &mut R, sigma: f64) -> f64 {
    if sigma == 0.0 {
        return 0.0;
    }
    let z: f64 = StandardNormal.sample(rng);
    sigma * z
}

impl Odometry {
    /// Draws the systematic errors of a run from `profile` and starts the
    /// odometry at `start` (the `odom` frame coincides with the map at t = 0).
    pub fn new<R: Rng + ?Sized>(
        profile: NoiseProfile,
        track_width: f64,
        start: Pose2,
        rng: &mut R,
    ) -> Self {
        let sys = SystematicErrors {
            scale: gauss(rng, profile.scale_sigma),
            left: gauss(rng, profile.wheel_scale_sigma),
            right: gauss(rng, profile.wheel_scale_sigma),
            gyro_bias: gauss(rng, profile.gyro_bias_sigma),
            gyro_scale: gauss(rng, profile.gyro_scale_sigma),
        };
        Self {
            profile,
            track_width: if track_width > 0.0 { track_width } else { 0.5 },
            sys,
            pose: start,
        }
    }

    /// The systematic errors of this run.
    pub fn systematic(&self) -> SystematicErrors {
        self.sys
    }

    /// The current dead-reckoned pose in `odom`.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// Applies one true motion increment (arc length `ds`, heading change
    /// `dth`, over `dt` seconds); returns the measured `(ds, dth)`.
    pub fn step<R: Rng + ?Sized>(&mut self, ds: f64, dth: f64, dt: f64, rng: &mut R) -> (f64, f64) {
        let p = &self.profile;
        let b = self.track_width;
        // True wheel travels.
        let dl = ds - 0.5 * b * dth;
        let dr = ds + 0.5 * b * dth;
        let k = 1.0 + self.sys.scale;
        let ml = dl * k * (1.0 + self.sys.left);
        let mr = dr * k * (1.0 + self.sys.right);
        let mut mds = 0.5 * (ml + mr);
        mds += gauss(rng, p.distance_noise * ds.abs().sqrt());
        let mut mdth = match p.heading_source {
            HeadingSource::Wheels => (mr - ml) / b,
            HeadingSource::Gyro => {
                dth * (1.0 + self.sys.gyro_scale)
                    + self.sys.gyro_bias * dt
                    + gauss(rng, p.gyro_noise * dt.max(0.0).sqrt())
            }
        };
        mdth += gauss(
            rng,
            p.rotation_noise * dth.abs().sqrt() + p.heading_noise_per_metre * ds.abs().sqrt(),
        );
        self.pose = integrate_increment(self.pose, mds, mdth);
        (mds, mdth)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::Xoshiro256PlusPlus;

    fn std_dev(v: &[f64]) -> (f64, f64) {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
        (m, var.sqrt())
    }

    /// Drives 100 m straight at 1 m/s in 20 ms steps for many seeds and
    /// compares the spread of the distance scale and heading drift with the
    /// values the profile predicts.
    #[test]
    fn statistics_over_100_m_match_the_configured_values() {
        let prof = NoiseProfile::paper();
        let b = 0.56;
        let (dt, v, n_steps) = (0.02, 1.0, 5000);
        let mut scales = Vec::new();
        let mut headings = Vec::new();
        for seed in 0..400u64 {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut odo = Odometry::new(prof, b, Pose2::default(), &mut rng);
            let mut dist = 0.0;
            for _ in 0..n_steps {
                let (mds, _) = odo.step(v * dt, 0.0, dt, &mut rng);
                dist += mds;
            }
            scales.push(dist / 100.0 - 1.0);
            headings.push(odo.pose().yaw);
        }
        let (ms, ss) = std_dev(&scales);
        // Predicted: scale sigma from common and wheel terms, plus the random
        // distance noise over 100 m.
        let want_s = (prof.scale_sigma.powi(2)
            + 0.5 * prof.wheel_scale_sigma.powi(2)
            + (prof.distance_noise * 10.0 / 100.0).powi(2))
        .sqrt();
        assert!(ms.abs() < 3.0 * want_s / 20.0, "mean scale {ms}");
        assert!(
            (ss / want_s - 1.0).abs() < 0.15,
            "scale sd {ss} vs {want_s}"
        );
        let (mh, sh) = std_dev(&headings);
        let t = 100.0;
        let want_h = ((prof.gyro_bias_sigma * t).powi(2)
            + prof.gyro_noise.powi(2) * t
            + prof.heading_noise_per_metre.powi(2) * 100.0)
            .sqrt();
        assert!(mh.abs() < 3.0 * want_h / 20.0, "mean heading {mh}");
        assert!(
            (sh / want_h - 1.0).abs() < 0.15,
            "heading sd {sh} vs {want_h}"
        );
    }

    #[test]
    fn wheel_heading_bias_per_metre_matches_wheel_scales() {
        let prof = NoiseProfile {
            heading_source: HeadingSource::Wheels,
            wheel_scale_sigma: 0.005,
            ..NoiseProfile::default()
        };
        let mut headings = Vec::new();
        for seed in 0..400u64 {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut odo = Odometry::new(prof, 0.56, Pose2::default(), &mut rng);
            for _ in 0..1000 {
                odo.step(0.1, 0.0, 0.1, &mut rng);
            }
            let s = odo.systematic();
            // Exact per run: (k_r - k_l) / b rad per metre over 100 m.
            let want = (s.right - s.left) / 0.56 * 100.0;
            assert!((odo.pose().yaw - mfnav_geom::normalize_angle(want)).abs() < 1e-9);
            headings.push(odo.pose().yaw);
        }
        let (_, sh) = std_dev(&headings);
        let want = 0.005 * 2f64.sqrt() / 0.56 * 100.0;
        assert!((sh / want - 1.0).abs() < 0.15, "{sh} vs {want}");
    }

    #[test]
    fn ideal_profile_is_exact() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut odo = Odometry::new(
            NoiseProfile::default(),
            0.56,
            Pose2::new(1.0, 2.0, 0.5),
            &mut rng,
        );
        odo.step(1.0, 0.2, 1.0, &mut rng);
        let want = integrate_increment(Pose2::new(1.0, 2.0, 0.5), 1.0, 0.2);
        assert_eq!(odo.pose(), want);
    }

    #[test]
    fn profile_file_errors_name_file_and_key() {
        let e = NoiseProfiles::parse("[profiles.a]\nscale_sigmaa = 0.1\n", "n.toml").unwrap_err();
        let m = e.to_string();
        assert!(m.contains("n.toml") && m.contains("scale_sigmaa"), "{m}");
        let e = NoiseProfiles::parse("[profiles.a]\nscale_sigma = -0.1\n", "n.toml").unwrap_err();
        let m = e.to_string();
        assert!(m.contains("profiles.a.scale_sigma"), "{m}");
        let e = NoiseProfiles::parse("[profile.a]\n", "n.toml").unwrap_err();
        assert!(e.to_string().contains("profile"), "{e}");
        let p =
            NoiseProfiles::parse("[profiles.a]\nheading_source = \"wheels\"\n", "n.toml").unwrap();
        assert_eq!(p.get("a").unwrap().heading_source, HeadingSource::Wheels);
        let e = p.get("b").unwrap_err().to_string();
        assert!(
            e.contains("n.toml") && e.contains("`b`") && e.contains("a"),
            "{e}"
        );
    }

    #[test]
    fn shipped_profiles_load_and_paper_matches_code() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../deploy/noise-profiles.toml"
        );
        let p = NoiseProfiles::load(path).unwrap();
        assert_eq!(p.get("paper").unwrap(), NoiseProfile::paper());
        assert_eq!(p.get("ideal").unwrap(), NoiseProfile::default());
        assert!(p.get("cheap-odometry").is_ok());
    }
}
