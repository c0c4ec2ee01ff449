//! The waypoint particle filter (the paper's STEP 2, eqs. 1-11) for the
//! active waypoint, in the believed map frame.
//!
//! - Initialisation (eqs. 1-3) and "motion" (eqs. 4-5): the particles are
//!   drawn around the nominal waypoint with the *self-position* covariance (the paper: both PDFs have the same shape
//!   because the waypoint error comes from the self-position error), not a
//!   fixed constant.
//! - Weights (eqs. 6, 11): a Gaussian around the measured position `D` in
//!   the constrained directions (the measured PDF `A`).
//! - Estimate (eqs. 7-8): the weighted mean; then low-variance resampling
//!   (eqs. 9-10: the new particles are spread again at the next cycle).
//! - The closed-form product of `A` with the prior `B = N(nominal,
//!   Sigma_pose)` (eq. 12) is computed alongside; the weighted particle mean
//!   is its Monte Carlo estimate.
//!
//! The filter also carries the waypoint's believed-frame offset from its
//! nominal position between measurements: with feedback off the pose error
//! persists, so the corrected waypoint must not snap back to the nominal one
//! when a scan has no measurement. With feedback on, the pose correction
//! moves the believed frame and the offset with it ([`WaypointFilter::shift`]).

use crate::constraint::WallMeasurement;
use crate::params::WaypointParams;
use crate::resample::{low_variance_indices, normalize};
use mfnav_geom::{Gaussian2, Point2};
use nalgebra::{Matrix2, Vector2};
use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use rand_distr::{Distribution, StandardNormal};

/// One waypoint hypothesis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaypointParticle {
    /// Position in the believed map frame.
    pub position: Point2,
    /// Normalised weight.
    pub weight: f64,
}

/// The waypoint particle filter of the active waypoint.
#[derive(Debug, Clone)]
pub struct WaypointFilter {
    params: WaypointParams,
    particles: Vec<WaypointParticle>,
    rng: Xoshiro256PlusPlus,
    nominal: Point2,
    offset: Point2,
    estimate: Gaussian2,
    product: Option<Gaussian2>,
}

impl WaypointFilter {
    /// A filter (not yet active on any waypoint), seeded.
    pub fn new(params: WaypointParams, seed: u64) -> Self {
        let s = params.min_sigma.max(1e-6);
        Self {
            params,
            particles: Vec::new(),
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
            nominal: Point2::default(),
            offset: Point2::default(),
            estimate: Gaussian2 {
                mean: Point2::default(),
                cov: [[s * s, 0.0], [0.0, s * s]],
            },
            product: None,
        }
    }

    /// Starts estimating the waypoint at `nominal` (eqs. 1-3), the
    /// self-position spread being `pose_cov` (position block).
    pub fn activate(&mut self, nominal: Point2, pose_cov: [[f64; 2]; 2]) {
        self.nominal = nominal;
        self.offset = Point2::default();
        self.product = None;
        self.draw(nominal, pose_cov);
        self.estimate = Gaussian2 {
            mean: nominal,
            cov: self.floored(pose_cov),
        };
    }

    /// Nominal position of the active waypoint.
    pub fn nominal(&self) -> Point2 {
        self.nominal
    }

    /// The current estimate (the corrected waypoint).
    pub fn estimate(&self) -> Gaussian2 {
        self.estimate
    }

    /// The closed-form product `A x B` of the last measurement (eq. 12).
    pub fn last_product(&self) -> Option<Gaussian2> {
        self.product
    }

    /// The particles.
    pub fn particles(&self) -> &[WaypointParticle] {
        &self.particles
    }

    fn floored(&self, c: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
        let f = self.params.min_sigma * self.params.min_sigma;
        let g = [
            [c[0][0] + f, 0.5 * (c[0][1] + c[1][0])],
            [0.5 * (c[0][1] + c[1][0]), c[1][1] + f],
        ];
        if Gaussian2::new(Point2::default(), g).is_ok() {
            g
        } else {
            let f = f.max(1e-12);
            [[f, 0.0], [0.0, f]]
        }
    }

    /// Draws the particle set around `center` with covariance `cov`.
    fn draw(&mut self, center: Point2, cov: [[f64; 2]; 2]) {
        let c = self.floored(cov);
        let m = Matrix2::new(c[0][0], c[0][1], c[1][0], c[1][1]);
        let l = m
            .cholesky()
            .map(|ch| ch.l())
            .unwrap_or_else(Matrix2::identity);
        let n = self.params.particles.max(1);
        let rng = &mut self.rng;
        self.particles = (0..n)
            .map(|_| {
                let z = Vector2::new(StandardNormal.sample(rng), StandardNormal.sample(rng));
                let d = l * z;
                WaypointParticle {
                    position: Point2::new(center.x + d[0], center.y + d[1]),
                    weight: 1.0 / n as f64,
                }
            })
            .collect();
    }

    /// A cycle without measurement: the waypoint does not move; particles
    /// are drawn around its held believed-frame position (nominal plus the
    /// offset the pose filter has not absorbed) with the current
    /// self-position covariance.
    pub fn predict(&mut self, pose_cov: [[f64; 2]; 2]) {
        let center = self.nominal + self.offset;
        self.draw(center, pose_cov);
        self.estimate = Gaussian2 {
            mean: center,
            cov: self.floored(pose_cov),
        };
    }

    /// A cycle with measurement: particles drawn from the prior
    /// `B = N(nominal, pose_cov)` (eqs. 4-5), weighted by the measured PDF
    /// `A` (eqs. 6, 11), weighted mean (eqs. 7-8), low-variance resampling;
    /// the closed-form product `A x B` (eq. 12) is kept alongside. The
    /// weighted mean is the Monte Carlo estimate of the product's mean; if
    /// the particles miss `D` entirely, the closed form is used. Returns the
    /// new estimate.
    pub fn update(&mut self, m: &WallMeasurement, pose_cov: [[f64; 2]; 2]) -> Gaussian2 {
        self.draw(self.nominal, pose_cov);
        let info = Matrix2::new(
            m.information[0][0],
            m.information[0][1],
            m.information[1][0],
            m.information[1][1],
        );
        let d = m.measured;
        let ll: Vec<f64> = self
            .particles
            .iter()
            .map(|p| {
                let v = Vector2::new(p.position.x - d.x, p.position.y - d.y);
                -0.5 * (v.transpose() * info * v)[(0, 0)]
            })
            .collect();
        let max = ll.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut w: Vec<f64> = self
            .particles
            .iter()
            .zip(&ll)
            .map(|(p, l)| p.weight * (l - max).exp())
            .collect();
        let norm = normalize(&mut w);
        for (p, v) in self.particles.iter_mut().zip(&w) {
            p.weight = *v;
        }
        let prior = Gaussian2 {
            mean: self.nominal,
            cov: self.floored(pose_cov),
        };
        let product = prior.fuse_information(info, d).ok();
        self.product = product;
        // Eqs. 7-8: the weighted mean. If the particles missed `D` entirely
        // (collapse), fall back to the closed form.
        let mean = if norm.collapsed {
            product.map_or(d, |g| g.mean)
        } else {
            self.particles
                .iter()
                .fold(Point2::default(), |a, p| a + p.position.scale(p.weight))
        };
        let cov = product.map_or(prior.cov, |g| g.cov);
        self.estimate = Gaussian2 { mean, cov };
        self.offset = mean - self.nominal;
        // Low-variance resampling.
        let idx = low_variance_indices(&w, self.particles.len(), &mut self.rng);
        let u = 1.0 / idx.len().max(1) as f64;
        self.particles = idx
            .into_iter()
            .map(|i| WaypointParticle {
                position: self.particles[i].position,
                weight: u,
            })
            .collect();
        self.estimate
    }

    /// The believed frame moved by `v` (the pose feedback shifted the
    /// self-position by `v`): the waypoint's believed position moves with it.
    pub fn shift(&mut self, v: Point2) {
        self.offset = self.offset + v;
        self.estimate.mean = self.estimate.mean + v;
        for p in &mut self.particles {
            p.position = p.position + v;
        }
    }

    /// Feedback the other way (paper section 3.3): the narrowed
    /// self-position spread sets the spread of the waypoint particles
    /// (eqs. 9-10) and of the estimate.
    pub fn follow_pose_spread(&mut self, pose_cov: [[f64; 2]; 2]) {
        let mean = self.estimate.mean;
        self.draw(mean, pose_cov);
        self.estimate.cov = self.floored(pose_cov);
    }
}
