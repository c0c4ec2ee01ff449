//! The self-position particle filter (the paper's STEP 1; Thrun et al.,
//! Probabilistic Robotics, Table 8.2 "MCL", with AMCL's extensions).

use crate::field::{BeamSet, LikelihoodField};
use crate::motion::OdomStep;
use crate::params::{MotionParams, PoseFilterParams};
use crate::resample::{
    Normalized, effective_sample_size, kld_bound, low_variance_indices, normalize,
};
use mfnav_geom::{Gaussian2, Point2, Pose2, normalize_angle};
use mfnav_world::{Cell, OccupancyGrid};
use nalgebra::{Matrix3, Vector3};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use std::cell::{OnceCell, RefCell};
use std::collections::{HashMap, HashSet};

/// One self-position hypothesis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseParticle {
    /// Pose in the map frame.
    pub pose: Pose2,
    /// Normalised importance weight.
    pub weight: f64,
    /// This hypothesis's odometry scale factors.
    pub scale: OdomScale,
}

/// The systematic odometry error a particle assumes: the true motion is the
/// odometry's translation times `trans` and its rotation times `rot` (see
/// `MotionParams::scale_sigma`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdomScale {
    /// Distance scale factor.
    pub trans: f64,
    /// Rotation scale factor.
    pub rot: f64,
}

impl Default for OdomScale {
    /// No scale error.
    fn default() -> Self {
        Self {
            trans: 1.0,
            rot: 1.0,
        }
    }
}

/// Scale factors are kept within this band around 1 (a random walk must not
/// reach zero or a sign change).
const SCALE_BAND: f64 = 0.5;

/// What one resampling did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ResampleOutcome {
    /// Particle count after resampling.
    pub particles: usize,
    /// Particles injected at random free-space poses (AMCL recovery).
    pub injected: usize,
}

/// What one [`PoseFilter::correct_progressive`] did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ProgressiveOutcome {
    /// Number of tempered stages (1 = the plain re-weighting sufficed).
    pub stages: usize,
    /// Effective sample size the full likelihood would have left in one step.
    pub ess_single_step: f64,
    /// Random particles injected by the resamplings.
    pub injected: usize,
}

/// The self-position particle filter.
#[derive(Debug, Clone)]
pub struct PoseFilter {
    params: PoseFilterParams,
    motion: MotionParams,
    /// Factor on the motion model's heading standard deviations
    /// ([`PoseFilter::set_heading_noise_scale`]).
    heading_noise_scale: f64,
    particles: Vec<PoseParticle>,
    rng: Xoshiro256PlusPlus,
    w_slow: f64,
    w_fast: f64,
    free: Vec<Point2>,
    free_half_cell: f64,
    /// Report the heaviest cluster instead of the whole set (see
    /// [`PoseFilter::set_cluster_estimate`]).
    cluster_estimate: bool,
    /// The estimate of the current particles, computed on first use after a
    /// change (every method that moves or re-weights particles clears it).
    summary: OnceCell<Summary>,
    /// The sine and cosine of each particle's heading, by index, kept
    /// between the passes that need them (see [`HeadingTrig`]).
    trig: RefCell<Vec<HeadingTrig>>,
}

/// The sine and cosine of a particle's heading, and the heading (as bits)
/// they were computed for. Between two motion updates a particle's heading
/// does not change (a feedback's resampling copies particles, its roughening
/// and the drift removal move positions only), but the estimate and each
/// feedback's likelihood need its sine and cosine again: they are computed
/// once per heading and reused wherever the bits still match, so every
/// result is the bits `yaw.sin_cos()` gives.
#[derive(Debug, Clone, Copy)]
struct HeadingTrig {
    yaw: u64,
    sin: f64,
    cos: f64,
}

impl HeadingTrig {
    /// No heading yet (NaN's own sine and cosine, so even a particle with
    /// exactly that NaN heading gets the right values).
    const NONE: HeadingTrig = HeadingTrig {
        yaw: 0x7ff8_0000_0000_0000,
        sin: f64::NAN,
        cos: f64::NAN,
    };

    fn refresh(&mut self, yaw: f64) {
        if yaw.to_bits() != self.yaw {
            (self.sin, self.cos) = yaw.sin_cos();
            self.yaw = yaw.to_bits();
        }
    }
}

/// Mean, covariance and weight of the particles the estimate is made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Weighted mean pose (circular mean for yaw).
    pub mean: Pose2,
    /// Weighted covariance of (x, y, yaw) about `mean`, yaw wrapped.
    pub cov: [[f64; 3]; 3],
    /// Share of the total weight in the particles summarised (1 for the
    /// whole set; below 1 when the heaviest cluster is reported: a low
    /// share means competing hypotheses).
    pub weight: f64,
}

impl PoseFilter {
    /// A filter with `params.particles` particles at the origin, seeded.
    pub fn new(params: PoseFilterParams, motion: MotionParams, seed: u64) -> Self {
        let n = params.particles.max(1);
        Self {
            params,
            motion,
            heading_noise_scale: 1.0,
            particles: vec![
                PoseParticle {
                    pose: Pose2::default(),
                    weight: 1.0 / n as f64,
                    scale: OdomScale::default(),
                };
                n
            ],
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
            w_slow: 0.0,
            w_fast: 0.0,
            free: Vec::new(),
            free_half_cell: 0.0,
            cluster_estimate: false,
            summary: OnceCell::new(),
            trig: RefCell::new(Vec::new()),
        }
    }

    /// Runs `f` on the particles and the sine and cosine of each one's
    /// heading (index for index), the kept values where a heading has not
    /// changed, fresh ones elsewhere.
    fn with_heading_trig<R>(&self, f: impl FnOnce(&[PoseParticle], &[HeadingTrig]) -> R) -> R {
        let mut trig = self.trig.borrow_mut();
        trig.resize(self.particles.len(), HeadingTrig::NONE);
        for (t, p) in trig.iter_mut().zip(&self.particles) {
            t.refresh(p.pose.yaw);
        }
        f(&self.particles, &trig)
    }

    /// Estimate from the heaviest cluster of particles rather than from the
    /// whole set (AMCL reports its heaviest cluster too). With random
    /// particles injected over the map, or a second hypothesis in a similar
    /// corridor, the mean of the whole set lies between the hypotheses, in no
    /// place the robot can be: 5 % of the particles 30 m away move it 1.5 m.
    /// Clusters are the connected components of the occupied cells of a
    /// (`kld_bin_xy`, `kld_bin_xy`, `kld_bin_yaw`) histogram, 26-connected,
    /// yaw wrapping.
    pub fn set_cluster_estimate(&mut self, on: bool) {
        self.cluster_estimate = on;
        self.changed();
    }

    /// Forgets the cached estimate (the particles changed).
    fn changed(&mut self) {
        self.summary = OnceCell::new();
    }

    /// Remembers the free cells of `map` for global initialisation and
    /// random-particle injection.
    pub fn set_free_space(&mut self, map: &OccupancyGrid) {
        self.free = (0..map.height)
            .flat_map(|r| (0..map.width).map(move |c| (c, r)))
            .filter(|&(c, r)| map.get(c, r) == Cell::Free)
            .map(|(c, r)| map.cell_center(c, r))
            .collect();
        self.free_half_cell = 0.5 * map.resolution;
    }

    /// The particles.
    pub fn particles(&self) -> &[PoseParticle] {
        &self.particles
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// True when there are no particles (never, after construction).
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// Draws `params.particles` particles from `N(mean, cov)` (x, y, yaw),
    /// with uniform weights. A positive semi-definite `cov` is accepted (a
    /// zero covariance puts every particle on `mean`); negative eigenvalues
    /// are clamped to zero.
    pub fn init_gaussian(&mut self, mean: Pose2, cov: [[f64; 3]; 3]) {
        self.changed();
        let n = self.params.particles.max(1);
        let l = sqrt_psd(cov);
        self.particles = (0..n)
            .map(|_| {
                let rng = &mut self.rng;
                let z = Vector3::new(
                    StandardNormal.sample(rng),
                    StandardNormal.sample(rng),
                    StandardNormal.sample(rng),
                );
                let d = l * z;
                PoseParticle {
                    pose: Pose2::new(
                        mean.x + d[0],
                        mean.y + d[1],
                        normalize_angle(mean.yaw + d[2]),
                    ),
                    weight: 1.0 / n as f64,
                    scale: self.prior_scale(),
                }
            })
            .collect();
        self.w_slow = 0.0;
        self.w_fast = 0.0;
    }

    /// Global initialisation: particles uniform over the free space given to
    /// [`PoseFilter::set_free_space`], yaw uniform. Returns false (and does
    /// nothing) when no free space is known.
    pub fn init_uniform(&mut self) -> bool {
        if self.free.is_empty() {
            return false;
        }
        self.changed();
        let n = self.params.particles.max(1);
        self.particles = (0..n)
            .map(|_| PoseParticle {
                pose: self.random_free_pose(),
                weight: 1.0 / n as f64,
                scale: self.prior_scale(),
            })
            .collect();
        self.w_slow = 0.0;
        self.w_fast = 0.0;
        true
    }

    /// A scale drawn from the prior `N(1, scale_sigma)` (per factor).
    fn prior_scale(&mut self) -> OdomScale {
        let (st, sr) = (self.motion.scale_sigma, self.motion.rotation_scale_sigma);
        let mut draw = |sigma: f64| {
            if sigma > 0.0 {
                let z: f64 = StandardNormal.sample(&mut self.rng);
                (1.0 + sigma * z).clamp(1.0 - SCALE_BAND, 1.0 + SCALE_BAND)
            } else {
                1.0
            }
        };
        OdomScale {
            trans: draw(st),
            rot: draw(sr),
        }
    }

    fn random_free_pose(&mut self) -> Pose2 {
        let c = self.free[self.rng.random_range(0..self.free.len())];
        let h = self.free_half_cell;
        Pose2::new(
            c.x + self.rng.random_range(-h..h),
            c.y + self.rng.random_range(-h..h),
            normalize_angle(
                self.rng
                    .random_range(-std::f64::consts::PI..std::f64::consts::PI),
            ),
        )
    }

    /// Motion update: every particle moves by its own noisy sample of `step`
    /// (Table 5.6) scaled by its own odometry scale, and its scale takes a
    /// random-walk step.
    pub fn predict(&mut self, step: &OdomStep) {
        self.changed();
        let rng = &mut self.rng;
        let walk = self.motion.scale_walk * step.trans.sqrt();
        let (walk_t, walk_r) = (
            if self.motion.scale_sigma > 0.0 {
                walk
            } else {
                0.0
            },
            if self.motion.rotation_scale_sigma > 0.0 {
                walk
            } else {
                0.0
            },
        );
        let lying = self.motion.lying_share.clamp(0.0, 1.0);
        for p in &mut self.particles {
            // A share of the set does not believe the odometry's distance
            // (see `MotionParams::lying_share`); only that draw's factor, not
            // the particle's own scale state, is replaced.
            let scale = if lying > 0.0 && rng.random::<f64>() < lying {
                OdomScale {
                    trans: rng.random_range(-1.0..=3.0),
                    rot: p.scale.rot,
                }
            } else {
                p.scale
            };
            p.pose = step.sample_scaled(p.pose, scale, rng);
            if walk_t > 0.0 {
                let z: f64 = StandardNormal.sample(rng);
                p.scale.trans =
                    (p.scale.trans + walk_t * z).clamp(1.0 - SCALE_BAND, 1.0 + SCALE_BAND);
            }
            if walk_r > 0.0 {
                let z: f64 = StandardNormal.sample(rng);
                p.scale.rot = (p.scale.rot + walk_r * z).clamp(1.0 - SCALE_BAND, 1.0 + SCALE_BAND);
            }
        }
    }

    /// Weighted mean of the particles' odometry scale factors: what the
    /// filter has learnt about the odometry's systematic error.
    pub fn scale_mean(&self) -> OdomScale {
        let mut m = OdomScale {
            trans: 0.0,
            rot: 0.0,
        };
        let mut total = 0.0;
        for p in &self.particles {
            m.trans += p.weight * p.scale.trans;
            m.rot += p.weight * p.scale.rot;
            total += p.weight;
        }
        if total > 0.0 {
            OdomScale {
                trans: m.trans / total,
                rot: m.rot / total,
            }
        } else {
            OdomScale::default()
        }
    }

    /// Motion update for the relative odometry motion `delta` (old robot
    /// frame).
    pub fn predict_delta(&mut self, delta: Pose2) {
        let step = if self.heading_noise_scale == 1.0 {
            OdomStep::new(delta, &self.motion)
        } else {
            let k2 = self.heading_noise_scale * self.heading_noise_scale;
            let motion = MotionParams {
                alpha1: self.motion.alpha1 * k2,
                alpha2: self.motion.alpha2 * k2,
                ..self.motion.clone()
            };
            OdomStep::new(delta, &motion)
        };
        self.predict(&step);
    }

    /// Scales the heading noise of the motion model (the standard
    /// deviations from `alpha1` and `alpha2`) by `k` from now on; 1 is the
    /// configured model.
    pub fn set_heading_noise_scale(&mut self, k: f64) {
        self.heading_noise_scale = if k.is_finite() && k > 0.0 { k } else { 1.0 };
    }

    /// Adds independent Gaussian noise to every particle (kidnap handling).
    pub fn spread(&mut self, sigma_xy: f64, sigma_yaw: f64) {
        self.changed();
        let rng = &mut self.rng;
        for p in &mut self.particles {
            let nx: f64 = StandardNormal.sample(rng);
            let ny: f64 = StandardNormal.sample(rng);
            let nt: f64 = StandardNormal.sample(rng);
            p.pose = Pose2::new(
                p.pose.x + sigma_xy * nx,
                p.pose.y + sigma_xy * ny,
                normalize_angle(p.pose.yaw + sigma_yaw * nt),
            );
        }
    }

    /// LIDAR correction with the likelihood field: each weight is multiplied
    /// by the scan likelihood `q` (computed as `ln q`, applied relative to
    /// the best particle so that nothing underflows), then normalised.
    /// Updates the recovery averages (AMCL `w_slow`, `w_fast`) with the
    /// weighted mean per-beam likelihood `q^(1/beams)` (AMCL uses `q`
    /// itself, which for the product form is not representable).
    pub fn weigh_lidar(&mut self, field: &LikelihoodField, beams: &BeamSet) -> Normalized {
        let ll: Vec<f64> = self
            .particles
            .iter()
            .map(|p| field.weigh(p.pose, beams))
            .collect();
        let k = beams.len().max(1) as f64;
        let w_avg: f64 = self
            .particles
            .iter()
            .zip(&ll)
            .map(|(p, l)| p.weight * (l / k).exp())
            .sum();
        let norm = self.apply_log(&ll);
        if !norm.collapsed {
            self.update_recovery_averages(w_avg);
        }
        norm
    }

    /// Multiplies each weight by `exp(loglik(pose) - max loglik)` and
    /// normalises. Subtracting the maximum keeps a measurement that all
    /// particles explain badly from underflowing every weight to zero.
    pub fn reweight_log(&mut self, loglik: impl Fn(Pose2) -> f64) -> Normalized {
        let ll: Vec<f64> = self.particles.iter().map(|p| loglik(p.pose)).collect();
        self.apply_log(&ll)
    }

    fn apply_log(&mut self, ll: &[f64]) -> Normalized {
        let max = ll
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max);
        for (p, l) in self.particles.iter_mut().zip(ll) {
            p.weight *= if max.is_finite() && l.is_finite() {
                (l - max).exp()
            } else {
                0.0
            };
        }
        self.normalize_weights()
    }

    /// Re-weights by `exp(loglik)` and resamples, by progressive correction
    /// (Oudjane & Musso 2000; Musso, Oudjane & Le Gland 2001) when the
    /// likelihood is too peaked for the particle set: the likelihood is
    /// applied in tempered stages `exp(beta_k loglik)`, `sum beta_k = 1`, each
    /// `beta_k` the largest (by bisection) that keeps the effective sample
    /// size above `min_ess_ratio` of the count; after each stage but the last
    /// the set is resampled and roughened (Gordon, Salmond & Smith 1993:
    /// Gaussian jitter of `roughening * range * N^(-1/3)` along each of
    /// `directions`, unit position directions). Only `directions` are
    /// jittered, so a likelihood that constrains only those moves the set
    /// only along them. Ends with a resampling. `loglik` gets each particle's
    /// pose and `pose.yaw.sin_cos()` (kept by the filter between passes).
    pub fn correct_progressive(
        &mut self,
        loglik: impl Fn(Pose2, (f64, f64)) -> f64,
        directions: &[Point2],
        min_ess_ratio: f64,
        max_stages: usize,
        roughening: f64,
    ) -> ProgressiveOutcome {
        let mut out = ProgressiveOutcome::default();
        let mut remaining = 1.0f64;
        let target = min_ess_ratio.clamp(0.0, 1.0) * self.particles.len() as f64;
        let w0: Vec<f64> = self.particles.iter().map(|p| p.weight).collect();
        // The bisection evaluates the tempered weights up to 31 times per
        // stage: one buffer serves every evaluation.
        let mut scratch = Vec::with_capacity(w0.len());
        let mut w_cur = w0;
        for stage in 0..max_stages.max(1) {
            let ll: Vec<f64> = self.with_heading_trig(|particles, trig| {
                particles
                    .iter()
                    .zip(trig)
                    .map(|(p, t)| loglik(p.pose, (t.sin, t.cos)))
                    .collect()
            });
            let max = ll
                .iter()
                .copied()
                .filter(|v| v.is_finite())
                .fold(f64::NEG_INFINITY, f64::max);
            if !max.is_finite() {
                break;
            }
            if stage == 0 {
                out.ess_single_step = tempered_ess(&mut scratch, &w_cur, &ll, max, 1.0);
            }
            let last = stage + 1 == max_stages.max(1);
            // In the first stage all of the likelihood remains: its ESS is
            // the single-step one just computed.
            let all_remaining_fits = last
                || if stage == 0 {
                    out.ess_single_step >= target
                } else {
                    tempered_ess(&mut scratch, &w_cur, &ll, max, remaining) >= target
                };
            let beta = if all_remaining_fits {
                remaining
            } else {
                let (mut lo, mut hi) = (0.0, remaining);
                for _ in 0..30 {
                    let mid = 0.5 * (lo + hi);
                    if tempered_ess(&mut scratch, &w_cur, &ll, max, mid) >= target {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                lo.max(remaining * 1e-3)
            };
            if stage == 0 && all_remaining_fits {
                // The whole likelihood in one step: the buffer holds the
                // single-step weights, `w0 exp(ll - max)` normalised, which
                // are the bits `apply_log(ll)` would compute again.
                self.changed();
                for (p, w) in self.particles.iter_mut().zip(&scratch) {
                    p.weight = *w;
                }
            } else {
                let scaled: Vec<f64> = ll.iter().map(|l| beta * l).collect();
                self.apply_log(&scaled);
            }
            let r = self.resample();
            out.injected += r.injected;
            out.stages = stage + 1;
            remaining -= beta;
            if remaining <= 1e-9 {
                break;
            }
            self.roughen(directions, roughening);
            w_cur = self.particles.iter().map(|p| p.weight).collect();
        }
        out
    }

    /// Gaussian jitter along each unit direction, `k * range * N^(-1/3)`
    /// (range of the particle positions projected on the direction).
    fn roughen(&mut self, directions: &[Point2], k: f64) {
        self.changed();
        if k <= 0.0 || self.particles.is_empty() {
            return;
        }
        let n = self.particles.len() as f64;
        for d in directions {
            let (lo, hi) =
                self.particles
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                        let t = d.dot(p.pose.position());
                        (lo.min(t), hi.max(t))
                    });
            let sigma = k * (hi - lo) * n.powf(-1.0 / 3.0);
            if sigma.is_nan() || sigma <= 0.0 {
                continue;
            }
            let rng = &mut self.rng;
            for p in &mut self.particles {
                let z: f64 = StandardNormal.sample(rng);
                p.pose.x += sigma * z * d.x;
                p.pose.y += sigma * z * d.y;
            }
        }
    }

    /// Multiplies each weight by `lik(pose)` (a plain likelihood, may be
    /// zero) and normalises, recovering to uniform weights on a collapse.
    pub fn reweight(&mut self, lik: impl Fn(Pose2) -> f64) -> Normalized {
        for p in &mut self.particles {
            p.weight *= lik(p.pose);
        }
        self.normalize_weights()
    }

    fn normalize_weights(&mut self) -> Normalized {
        self.changed();
        let mut w: Vec<f64> = self.particles.iter().map(|p| p.weight).collect();
        let n = normalize(&mut w);
        for (p, v) in self.particles.iter_mut().zip(w) {
            p.weight = v;
        }
        n
    }

    fn update_recovery_averages(&mut self, w_avg: f64) {
        if !w_avg.is_finite() || w_avg <= 0.0 {
            return;
        }
        let (a_s, a_f) = (self.params.alpha_slow, self.params.alpha_fast);
        if a_s <= 0.0 || a_f <= 0.0 {
            return;
        }
        // AMCL pf_update_sensor.
        if self.w_slow == 0.0 {
            self.w_slow = w_avg;
        } else {
            self.w_slow += a_s * (w_avg - self.w_slow);
        }
        if self.w_fast == 0.0 {
            self.w_fast = w_avg;
        } else {
            self.w_fast += a_f * (w_avg - self.w_fast);
        }
    }

    /// Effective sample size of the current weights.
    pub fn ess(&self) -> f64 {
        let s: f64 = self.particles.iter().map(|p| p.weight * p.weight).sum();
        if s > 0.0 { 1.0 / s } else { 0.0 }
    }

    /// True when the ESS is below `resample_ess_ratio` of the count.
    pub fn needs_resampling(&self) -> bool {
        self.ess() < self.params.resample_ess_ratio * self.particles.len() as f64
    }

    /// Low-variance resampling (Table 4.4) to a fixed count, or to the
    /// KLD-adaptive count (Fox 2003) when enabled, with AMCL's random
    /// injection (probability `max(0, 1 - w_fast / w_slow)` per particle)
    /// when free space is known and recovery is enabled. Weights become
    /// uniform.
    pub fn resample(&mut self) -> ResampleOutcome {
        self.resample_injecting(0.0)
    }

    /// [`Self::resample`] with at least `min_injection` (a share of the
    /// count) injected at random free-space poses, when free space is known.
    pub fn resample_injecting(&mut self, min_injection: f64) -> ResampleOutcome {
        self.resample_injecting_scored(min_injection, None)
    }

    /// [`Self::resample_injecting`]; with `scored = Some((loglik, k))` each
    /// injected particle is the best of `k` random free-space poses under
    /// `loglik` (the current scan's likelihood): a cheap stand-in for drawing
    /// injected poses from the measurement itself (the dual proposal of
    /// Mixture MCL, Thrun, Fox, Burgard & Dellaert 2001), which finds a
    /// kidnapped robot in a large map in seconds instead of waiting for a
    /// uniform draw to land near it.
    pub fn resample_injecting_scored(
        &mut self,
        min_injection: f64,
        scored: Option<(&dyn Fn(Pose2) -> f64, usize)>,
    ) -> ResampleOutcome {
        self.changed();
        let w: Vec<f64> = self.particles.iter().map(|p| p.weight).collect();
        let n = if self.params.kld {
            self.kld_count(&w)
        } else {
            self.params.particles.max(1)
        };
        let averaged = if self.w_slow > 0.0 {
            (1.0 - self.w_fast / self.w_slow).max(0.0)
        } else {
            0.0
        };
        let w_diff = if self.free.is_empty() {
            0.0
        } else {
            averaged.max(min_injection.clamp(0.0, 1.0))
        };
        let injected = if w_diff > 0.0 {
            (0..n).filter(|_| self.rng.random::<f64>() < w_diff).count()
        } else {
            0
        };
        let idx = low_variance_indices(&w, n - injected, &mut self.rng);
        // The copies keep their headings' sines and cosines.
        let trig = self.trig.get_mut();
        if trig.len() == self.particles.len() {
            *trig = idx.iter().map(|&i| trig[i]).collect();
        }
        let u = 1.0 / n as f64;
        let mut next: Vec<PoseParticle> = idx
            .into_iter()
            .map(|i| PoseParticle {
                pose: self.particles[i].pose,
                weight: u,
                scale: self.particles[i].scale,
            })
            .collect();
        for _ in 0..injected {
            let pose = match scored {
                Some((loglik, k)) if k > 1 => {
                    let mut best = self.random_free_pose();
                    let mut best_ll = loglik(best);
                    for _ in 1..k {
                        let c = self.random_free_pose();
                        let ll = loglik(c);
                        if ll > best_ll {
                            (best, best_ll) = (c, ll);
                        }
                    }
                    best
                }
                _ => self.random_free_pose(),
            };
            let scale = self.prior_scale();
            next.push(PoseParticle {
                pose,
                weight: u,
                scale,
            });
        }
        if averaged > 0.0 && !self.free.is_empty() {
            self.w_slow = 0.0;
            self.w_fast = 0.0;
        }
        self.particles = next;
        ResampleOutcome {
            particles: n,
            injected,
        }
    }

    /// KLD-sampling count (Fox 2003, Table 1): draw from the weighted set
    /// until the number of samples exceeds the bound for the number of
    /// occupied histogram bins, clamped to `[min_particles, max_particles]`.
    fn kld_count(&mut self, w: &[f64]) -> usize {
        let p = &self.params;
        let (lo, hi) = (
            p.min_particles.max(1),
            p.max_particles.max(p.min_particles.max(1)),
        );
        let mut cdf = Vec::with_capacity(w.len());
        let mut acc = 0.0;
        for v in w {
            acc += v;
            cdf.push(acc);
        }
        let mut bins = HashSet::new();
        let mut n = 0;
        while n < hi {
            let u = self.rng.random::<f64>() * acc;
            let i = cdf.partition_point(|c| *c < u).min(w.len() - 1);
            let q = self.particles[i].pose;
            bins.insert((
                (q.x / p.kld_bin_xy).floor() as i64,
                (q.y / p.kld_bin_xy).floor() as i64,
                (q.yaw / p.kld_bin_yaw).floor() as i64,
            ));
            n += 1;
            if n >= lo && n >= kld_bound(bins.len(), p.kld_err, p.kld_z) {
                break;
            }
        }
        n.clamp(lo, hi)
    }

    /// The estimate: mean, covariance and weight share of the whole set, or
    /// of its heaviest cluster (see [`PoseFilter::set_cluster_estimate`]).
    pub fn summary(&self) -> Summary {
        *self.summary.get_or_init(|| {
            let members = if self.cluster_estimate {
                self.heaviest_cluster()
            } else {
                Vec::new()
            };
            self.with_heading_trig(|particles, trig| summarize(particles, trig, &members))
        })
    }

    /// Mean pose of the estimate ([`PoseFilter::summary`]).
    pub fn mean(&self) -> Pose2 {
        self.summary().mean
    }

    /// Position of the estimate ([`PoseFilter::summary`]'s mean). When the
    /// summary is not cached and the estimate is the whole set's, only the
    /// position sums are formed (no heading, no covariance): the same sums
    /// in the same order as [`PoseFilter::summary`], so the same bits, at a
    /// fraction of the cost.
    pub fn mean_position(&self) -> Point2 {
        if let Some(s) = self.summary.get() {
            return s.mean.position();
        }
        if self.cluster_estimate {
            return self.summary().mean.position();
        }
        let (mut x, mut y, mut w) = (0.0, 0.0, 0.0);
        for p in &self.particles {
            x += p.weight * p.pose.x;
            y += p.weight * p.pose.y;
            w += p.weight;
        }
        if w <= 0.0 || !w.is_finite() {
            return Pose2::default().position();
        }
        Point2::new(x, y)
    }

    /// Covariance of the estimate ([`PoseFilter::summary`]).
    pub fn covariance(&self) -> [[f64; 3]; 3] {
        self.summary().cov
    }

    /// Indices of the particles of the heaviest cluster.
    fn heaviest_cluster(&self) -> Vec<usize> {
        let (bxy, byaw) = (self.params.kld_bin_xy, self.params.kld_bin_yaw);
        let yaw_bins = ((2.0 * std::f64::consts::PI / byaw).ceil() as i64).max(1);
        let key = |q: Pose2| {
            (
                (q.x / bxy).floor() as i64,
                (q.y / bxy).floor() as i64,
                (((q.yaw + std::f64::consts::PI) / byaw).floor() as i64).rem_euclid(yaw_bins),
            )
        };
        // Bin -> (total weight, cluster id).
        let mut bins: HashMap<(i64, i64, i64), (f64, usize)> = HashMap::new();
        for p in &self.particles {
            bins.entry(key(p.pose)).or_insert((0.0, usize::MAX)).0 += p.weight;
        }
        let keys: Vec<_> = bins.keys().copied().collect();
        let mut cluster_weight = Vec::new();
        let mut stack = Vec::new();
        for k in keys {
            if bins[&k].1 != usize::MAX {
                continue;
            }
            let id = cluster_weight.len();
            let mut total = 0.0;
            bins.get_mut(&k).expect("key from the map").1 = id;
            stack.push(k);
            while let Some((x, y, t)) = stack.pop() {
                total += bins[&(x, y, t)].0;
                for dx in -1..=1 {
                    for dy in -1..=1 {
                        for dt in -1..=1 {
                            let n = (x + dx, y + dy, (t + dt).rem_euclid(yaw_bins));
                            if let Some(b) = bins.get_mut(&n)
                                && b.1 == usize::MAX
                            {
                                b.1 = id;
                                stack.push(n);
                            }
                        }
                    }
                }
            }
            cluster_weight.push(total);
        }
        let best = cluster_weight
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map_or(0, |(i, _)| i);
        (0..self.particles.len())
            .filter(|&i| bins[&key(self.particles[i].pose)].1 == best)
            .collect()
    }

    /// The position marginal as a Gaussian, its covariance floored at
    /// `min_sigma^2` on the diagonal so that it is always positive definite.
    pub fn position_gaussian(&self, min_sigma: f64) -> Gaussian2 {
        let m = self.mean();
        let c = self.covariance();
        let f = min_sigma * min_sigma;
        let cov = [[c[0][0] + f, c[0][1]], [c[1][0], c[1][1] + f]];
        Gaussian2::new(m.position(), cov).unwrap_or(Gaussian2 {
            mean: m.position(),
            cov: [[f.max(1e-12), 0.0], [0.0, f.max(1e-12)]],
        })
    }

    /// Translates every particle's position by `v`.
    pub fn translate(&mut self, v: Point2) {
        self.changed();
        for p in &mut self.particles {
            p.pose.x += v.x;
            p.pose.y += v.y;
        }
    }

    /// Effective sample size of arbitrary normalised weights (re-export).
    pub fn ess_of(w: &[f64]) -> f64 {
        effective_sample_size(w)
    }
}

/// The effective sample size of the weights `w0 exp(beta (ll - max))`,
/// normalised into `buf` (left there); a non-finite log-likelihood weighs 0.
fn tempered_ess(buf: &mut Vec<f64>, w0: &[f64], ll: &[f64], max: f64, beta: f64) -> f64 {
    buf.clear();
    buf.extend(w0.iter().zip(ll).map(|(w, l)| {
        if l.is_finite() {
            w * (beta * (l - max)).exp()
        } else {
            0.0
        }
    }));
    normalize(buf);
    effective_sample_size(buf)
}

/// Mean and covariance of the particles `members` (all when empty).
/// `trig` holds the sine and cosine of each particle's heading.
fn summarize(particles: &[PoseParticle], trig: &[HeadingTrig], members: &[usize]) -> Summary {
    let all: Vec<usize>;
    let whole_set = members.is_empty();
    let members = if whole_set {
        all = (0..particles.len()).collect();
        &all
    } else {
        members
    };
    let (mut x, mut y, mut s, mut c, mut w) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &i in members {
        let p = &particles[i];
        x += p.weight * p.pose.x;
        y += p.weight * p.pose.y;
        let (ps, pc) = (trig[i].sin, trig[i].cos);
        s += p.weight * ps;
        c += p.weight * pc;
        w += p.weight;
    }
    let total: f64 = particles.iter().map(|p| p.weight).sum();
    if w <= 0.0 || !w.is_finite() {
        return Summary {
            mean: Pose2::default(),
            cov: [[0.0; 3]; 3],
            weight: 0.0,
        };
    }
    // The whole set's weights are normalised already: dividing by their sum
    // (1 up to rounding) would change the last bits of every figure.
    let norm = if whole_set { 1.0 } else { w };
    let m = Pose2::new(x / norm, y / norm, s.atan2(c));
    let mut cov = Matrix3::zeros();
    // The heading's deviation, kept for runs of copies (a resampling puts
    // a particle's copies side by side).
    let mut last_yaw: Option<(u64, f64)> = None;
    for &i in members {
        let p = &particles[i];
        let dyaw = match last_yaw {
            Some((bits, d)) if bits == p.pose.yaw.to_bits() => d,
            _ => {
                let d = normalize_angle(p.pose.yaw - m.yaw);
                last_yaw = Some((p.pose.yaw.to_bits(), d));
                d
            }
        };
        let d = Vector3::new(p.pose.x - m.x, p.pose.y - m.y, dyaw);
        // `w / 1.0` is `w`: the whole set's sum skips a division each.
        let k = if whole_set { p.weight } else { p.weight / norm };
        cov += k * d * d.transpose();
    }
    let mut out = [[0.0; 3]; 3];
    for (r, row) in out.iter_mut().enumerate() {
        for (k, v) in row.iter_mut().enumerate() {
            *v = 0.5 * (cov[(r, k)] + cov[(k, r)]);
        }
    }
    Summary {
        mean: m,
        cov: out,
        weight: if total > 0.0 { w / total } else { 0.0 },
    }
}

/// A square root `L` (with `L L^T = cov`) of a symmetric positive
/// semi-definite 3x3 matrix, by eigen-decomposition (negative eigenvalues
/// from rounding are clamped to zero).
fn sqrt_psd(cov: [[f64; 3]; 3]) -> Matrix3<f64> {
    let m = Matrix3::from_fn(|r, c| {
        let v = 0.5 * (cov[r][c] + cov[c][r]);
        if v.is_finite() { v } else { 0.0 }
    });
    let e = m.symmetric_eigen();
    let d = Matrix3::from_diagonal(&e.eigenvalues.map(|v| v.max(0.0).sqrt()));
    e.eigenvectors * d
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filter(n: usize) -> PoseFilter {
        let p = PoseFilterParams {
            particles: n,
            ..PoseFilterParams::default()
        };
        PoseFilter::new(p, MotionParams::default(), 11)
    }

    fn assert_normalised(f: &PoseFilter) {
        let s: f64 = f.particles().iter().map(|p| p.weight).sum();
        assert!((s - 1.0).abs() < 1e-9, "sum {s}");
        assert!(
            f.particles()
                .iter()
                .all(|p| p.weight.is_finite() && p.weight >= 0.0)
        );
        assert!(f.particles().iter().all(|p| p.pose.is_finite()));
    }

    #[test]
    fn gaussian_init_matches_requested_moments() {
        let mut f = filter(5000);
        let cov = [[0.25, 0.05, 0.0], [0.05, 0.09, 0.0], [0.0, 0.0, 0.01]];
        f.init_gaussian(Pose2::new(1.0, -2.0, 0.3), cov);
        assert_normalised(&f);
        let m = f.mean();
        assert!((m.x - 1.0).abs() < 0.03 && (m.y + 2.0).abs() < 0.03);
        let c = f.covariance();
        for r in 0..3 {
            for k in 0..3 {
                assert!((c[r][k] - cov[r][k]).abs() < 0.03, "{c:?}");
            }
        }
        // Zero covariance: every particle on the mean.
        f.init_gaussian(Pose2::new(1.0, 2.0, 0.0), [[0.0; 3]; 3]);
        assert!(
            f.particles()
                .iter()
                .all(|p| p.pose == Pose2::new(1.0, 2.0, 0.0))
        );
    }

    /// The feedback takes the position alone where it used to take the
    /// whole summary: the figures of every seeded run stay the same only if
    /// the bits do.
    #[test]
    fn mean_position_has_the_summarys_bits() {
        for cluster in [false, true] {
            let mut f = filter(700);
            f.set_cluster_estimate(cluster);
            f.init_gaussian(
                Pose2::new(3.0, -1.0, 2.9),
                [[0.4, 0.1, 0.0], [0.1, 0.2, 0.0], [0.0, 0.0, 0.3]],
            );
            f.predict_delta(Pose2::new(0.3, 0.01, 0.05));
            f.reweight_log(|p| -0.5 * (p.x - 3.2).powi(2) / 0.05);
            let fresh = f.mean_position();
            let full = f.mean().position();
            assert_eq!(
                (fresh.x.to_bits(), fresh.y.to_bits()),
                (full.x.to_bits(), full.y.to_bits()),
                "cluster estimate {cluster}"
            );
            // And from the cache.
            assert_eq!(f.mean_position(), full);
        }
    }

    /// The kept sines and cosines of the headings give the summary fresh
    /// ones give, bit for bit, through the steps that copy, move, turn and
    /// inject particles.
    #[test]
    fn kept_heading_trig_gives_the_fresh_summary() {
        let fresh = |f: &PoseFilter| {
            let trig: Vec<HeadingTrig> = f
                .particles()
                .iter()
                .map(|p| {
                    let mut t = HeadingTrig::NONE;
                    t.refresh(p.pose.yaw);
                    t
                })
                .collect();
            summarize(f.particles(), &trig, &[])
        };
        let same = |a: Summary, b: Summary| {
            let bits = |s: Summary| {
                let mut v = vec![s.mean.x, s.mean.y, s.mean.yaw, s.weight];
                v.extend(s.cov.iter().flatten());
                v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            };
            assert_eq!(bits(a), bits(b));
        };
        let mut f = filter(900);
        f.init_gaussian(
            Pose2::new(1.0, 2.0, 3.1),
            [[0.3, 0.0, 0.0], [0.0, 0.3, 0.0], [0.0, 0.0, 0.2]],
        );
        same(f.summary(), fresh(&f));
        f.predict_delta(Pose2::new(0.3, 0.0, 0.1));
        same(f.summary(), fresh(&f));
        f.correct_progressive(
            |p, (s, c)| -0.5 * ((p.x - 1.2) / 0.02).powi(2) - (s - 0.05).abs() - c.abs(),
            &[Point2::new(1.0, 0.0)],
            0.5,
            4,
            0.2,
        );
        same(f.summary(), fresh(&f));
        f.translate(Point2::new(0.1, -0.2));
        same(f.summary(), fresh(&f));
        f.spread(0.1, 0.3);
        same(f.summary(), fresh(&f));
        f.resample();
        same(f.summary(), fresh(&f));
    }

    #[test]
    fn weights_stay_normalised_through_every_step() {
        let mut f = filter(300);
        f.init_gaussian(
            Pose2::default(),
            [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.05]],
        );
        assert_normalised(&f);
        f.predict_delta(Pose2::new(0.3, 0.01, 0.05));
        assert_normalised(&f);
        f.reweight_log(|p| -0.5 * (p.x * p.x) / 1e-6);
        assert_normalised(&f);
        f.resample();
        assert_normalised(&f);
        f.spread(1.0, 0.2);
        assert_normalised(&f);
        // A likelihood that is zero everywhere collapses: recover, no NaN.
        let n = f.reweight(|_| 0.0);
        assert!(n.collapsed);
        assert_normalised(&f);
        let n = f.reweight(|_| f64::NAN);
        assert!(n.collapsed);
        assert_normalised(&f);
    }

    #[test]
    fn progressive_correction_keeps_diversity_for_a_peaked_likelihood() {
        // Prior x ~ N(0, 1); a measurement x = 2.5 with sigma 0.02: in one
        // step only a handful of particles survive.
        let ll = |p: Pose2| -0.5 * (p.x - 2.5).powi(2) / 0.0004;
        let cov = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.01]];
        let mut one = filter(2000);
        one.init_gaussian(Pose2::default(), cov);
        one.reweight_log(ll);
        one.resample();
        let mut prog = filter(2000);
        prog.init_gaussian(Pose2::default(), cov);
        let ys0: HashSet<u64> = prog
            .particles()
            .iter()
            .map(|p| p.pose.y.to_bits())
            .collect();
        let out = prog.correct_progressive(|p, _| ll(p), &[Point2::new(1.0, 0.0)], 0.3, 8, 0.2);
        assert!(out.stages > 1 && out.ess_single_step < 20.0, "{out:?}");
        assert_normalised(&prog);
        let distinct = |f: &PoseFilter| {
            let mut xs: Vec<u64> = f.particles().iter().map(|p| p.pose.x.to_bits()).collect();
            xs.sort_unstable();
            xs.dedup();
            xs.len()
        };
        assert!(
            distinct(&prog) > 5 * distinct(&one),
            "{} vs {}",
            distinct(&prog),
            distinct(&one)
        );
        // Posterior mean ~ (1 * 2.5 + 0.0004 * 0) / 1.0004 = 2.499.
        assert!((prog.mean().x - 2.5).abs() < 0.05, "{:?}", prog.mean());
        // Only x was roughened: every y is one of the prior's.
        assert!(
            prog.particles()
                .iter()
                .all(|p| ys0.contains(&p.pose.y.to_bits()))
        );
    }

    #[test]
    fn kld_count_adapts_to_spread() {
        let p = PoseFilterParams {
            particles: 2000,
            kld: true,
            min_particles: 100,
            max_particles: 5000,
            ..PoseFilterParams::default()
        };
        let mut f = PoseFilter::new(p, MotionParams::default(), 5);
        f.init_gaussian(
            Pose2::default(),
            [[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-4]],
        );
        let tight = f.resample().particles;
        f.init_gaussian(
            Pose2::default(),
            [[25.0, 0.0, 0.0], [0.0, 25.0, 0.0], [0.0, 0.0, 3.0]],
        );
        let wide = f.resample().particles;
        // A tight cloud at the origin straddles 2 x 2 x 2 bins: the bound is a
        // few hundred samples.
        assert!(tight < 1000, "tight {tight}");
        assert!(wide >= 4000, "wide {wide}");
        assert_eq!(f.len(), wide);
    }

    #[test]
    fn uniform_init_covers_free_space_only() {
        let mut m = OccupancyGrid::new(20, 10, 0.5, Pose2::default(), Cell::Occupied);
        for c in 2..6 {
            for r in 3..5 {
                m.set(c, r, Cell::Free);
            }
        }
        let mut f = filter(500);
        assert!(!f.init_uniform());
        f.set_free_space(&m);
        assert!(f.init_uniform());
        assert!(f.particles().iter().all(|p| m.is_free(p.pose.position())));
        assert_normalised(&f);
    }
}
