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
use std::collections::HashSet;

/// One self-position hypothesis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseParticle {
    /// Pose in the map frame.
    pub pose: Pose2,
    /// Normalised importance weight.
    pub weight: f64,
}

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
    particles: Vec<PoseParticle>,
    rng: Xoshiro256PlusPlus,
    w_slow: f64,
    w_fast: f64,
    free: Vec<Point2>,
    free_half_cell: f64,
}

impl PoseFilter {
    /// A filter with `params.particles` particles at the origin, seeded.
    pub fn new(params: PoseFilterParams, motion: MotionParams, seed: u64) -> Self {
        let n = params.particles.max(1);
        Self {
            params,
            motion,
            particles: vec![
                PoseParticle {
                    pose: Pose2::default(),
                    weight: 1.0 / n as f64,
                };
                n
            ],
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
            w_slow: 0.0,
            w_fast: 0.0,
            free: Vec::new(),
            free_half_cell: 0.0,
        }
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
        let n = self.params.particles.max(1);
        let l = sqrt_psd(cov);
        let rng = &mut self.rng;
        self.particles = (0..n)
            .map(|_| {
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
        let n = self.params.particles.max(1);
        self.particles = (0..n)
            .map(|_| PoseParticle {
                pose: self.random_free_pose(),
                weight: 1.0 / n as f64,
            })
            .collect();
        self.w_slow = 0.0;
        self.w_fast = 0.0;
        true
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
    /// (Table 5.6).
    pub fn predict(&mut self, step: &OdomStep) {
        let rng = &mut self.rng;
        for p in &mut self.particles {
            p.pose = step.sample(p.pose, rng);
        }
    }

    /// Motion update for the relative odometry motion `delta` (old robot
    /// frame).
    pub fn predict_delta(&mut self, delta: Pose2) {
        let step = OdomStep::new(delta, &self.motion);
        self.predict(&step);
    }

    /// Adds independent Gaussian noise to every particle (kidnap handling).
    pub fn spread(&mut self, sigma_xy: f64, sigma_yaw: f64) {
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
    /// only along them. Ends with a resampling.
    pub fn correct_progressive(
        &mut self,
        loglik: impl Fn(Pose2) -> f64,
        directions: &[Point2],
        min_ess_ratio: f64,
        max_stages: usize,
        roughening: f64,
    ) -> ProgressiveOutcome {
        let mut out = ProgressiveOutcome::default();
        let mut remaining = 1.0f64;
        let target = min_ess_ratio.clamp(0.0, 1.0) * self.particles.len() as f64;
        let w0: Vec<f64> = self.particles.iter().map(|p| p.weight).collect();
        let ess_with = |w0: &[f64], ll: &[f64], max: f64, beta: f64| {
            let mut w: Vec<f64> = w0
                .iter()
                .zip(ll)
                .map(|(w, l)| {
                    if l.is_finite() {
                        w * (beta * (l - max)).exp()
                    } else {
                        0.0
                    }
                })
                .collect();
            normalize(&mut w);
            effective_sample_size(&w)
        };
        let mut w_cur = w0;
        for stage in 0..max_stages.max(1) {
            let ll: Vec<f64> = self.particles.iter().map(|p| loglik(p.pose)).collect();
            let max = ll
                .iter()
                .copied()
                .filter(|v| v.is_finite())
                .fold(f64::NEG_INFINITY, f64::max);
            if !max.is_finite() {
                break;
            }
            if stage == 0 {
                out.ess_single_step = ess_with(&w_cur, &ll, max, 1.0);
            }
            let last = stage + 1 == max_stages.max(1);
            let beta = if last || ess_with(&w_cur, &ll, max, remaining) >= target {
                remaining
            } else {
                let (mut lo, mut hi) = (0.0, remaining);
                for _ in 0..30 {
                    let mid = 0.5 * (lo + hi);
                    if ess_with(&w_cur, &ll, max, mid) >= target {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                lo.max(remaining * 1e-3)
            };
            let scaled: Vec<f64> = ll.iter().map(|l| beta * l).collect();
            self.apply_log(&scaled);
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
        let w: Vec<f64> = self.particles.iter().map(|p| p.weight).collect();
        let n = if self.params.kld {
            self.kld_count(&w)
        } else {
            self.params.particles.max(1)
        };
        let w_diff = if self.w_slow > 0.0 && !self.free.is_empty() {
            (1.0 - self.w_fast / self.w_slow).max(0.0)
        } else {
            0.0
        };
        let injected = if w_diff > 0.0 {
            (0..n).filter(|_| self.rng.random::<f64>() < w_diff).count()
        } else {
            0
        };
        let idx = low_variance_indices(&w, n - injected, &mut self.rng);
        let u = 1.0 / n as f64;
        let mut next: Vec<PoseParticle> = idx
            .into_iter()
            .map(|i| PoseParticle {
                pose: self.particles[i].pose,
                weight: u,
            })
            .collect();
        for _ in 0..injected {
            let pose = self.random_free_pose();
            next.push(PoseParticle { pose, weight: u });
        }
        if w_diff > 0.0 {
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

    /// Weighted mean pose (circular mean for yaw).
    pub fn mean(&self) -> Pose2 {
        let (mut x, mut y, mut s, mut c) = (0.0, 0.0, 0.0, 0.0);
        for p in &self.particles {
            x += p.weight * p.pose.x;
            y += p.weight * p.pose.y;
            let (ps, pc) = p.pose.yaw.sin_cos();
            s += p.weight * ps;
            c += p.weight * pc;
        }
        Pose2::new(x, y, s.atan2(c))
    }

    /// Weighted covariance of (x, y, yaw) about the weighted mean; yaw
    /// differences are wrapped.
    pub fn covariance(&self) -> [[f64; 3]; 3] {
        let m = self.mean();
        let mut c = Matrix3::zeros();
        for p in &self.particles {
            let d = Vector3::new(
                p.pose.x - m.x,
                p.pose.y - m.y,
                normalize_angle(p.pose.yaw - m.yaw),
            );
            c += p.weight * d * d.transpose();
        }
        let mut out = [[0.0; 3]; 3];
        for (r, row) in out.iter_mut().enumerate() {
            for (k, v) in row.iter_mut().enumerate() {
                *v = 0.5 * (c[(r, k)] + c[(k, r)]);
            }
        }
        out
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
        let out = prog.correct_progressive(ll, &[Point2::new(1.0, 0.0)], 0.3, 8, 0.2);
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
