//! Two-dimensional Gaussians and their closed-form product.
//!
//! The mutual feedback of the method (Demura & Komoriya, eq. 12) multiplies the
//! measured waypoint PDF `A` with the prior PDF `B`. For Gaussians the product
//! is again Gaussian, most simply written in information form
//! (`Lambda = Sigma^-1`, `eta = Lambda mu`): informations add. The
//! information form also represents a measurement that constrains only one
//! direction (a single wall): its information matrix has rank one.

use crate::Point2;
use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

/// Why a Gaussian could not be formed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GaussianError {
    /// The covariance is not symmetric positive definite or not finite.
    NotPositiveDefinite,
}

impl std::error::Error for GaussianError {}

impl std::fmt::Display for GaussianError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GaussianError::NotPositiveDefinite => {
                write!(f, "covariance is not finite and positive definite")
            }
        }
    }
}

/// A 2-D normal distribution `N(mean, cov)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gaussian2 {
    /// Mean, metres.
    pub mean: Point2,
    /// Covariance `[[sxx, sxy], [sxy, syy]]`, square metres.
    pub cov: [[f64; 2]; 2],
}

impl Gaussian2 {
    /// A Gaussian from mean and covariance; the covariance must be finite and
    /// positive definite.
    pub fn new(mean: Point2, cov: [[f64; 2]; 2]) -> Result<Self, GaussianError> {
        let g = Gaussian2 { mean, cov };
        if !mean.is_finite() || !g.is_positive_definite() {
            return Err(GaussianError::NotPositiveDefinite);
        }
        Ok(g)
    }

    /// An axis-aligned Gaussian with standard deviations `sx`, `sy`.
    pub fn axis_aligned(mean: Point2, sx: f64, sy: f64) -> Result<Self, GaussianError> {
        Self::new(mean, [[sx * sx, 0.0], [0.0, sy * sy]])
    }

    /// The covariance as an nalgebra matrix.
    pub fn cov_matrix(&self) -> Matrix2<f64> {
        Matrix2::new(
            self.cov[0][0],
            self.cov[0][1],
            self.cov[1][0],
            self.cov[1][1],
        )
    }

    fn is_positive_definite(&self) -> bool {
        let c = self.cov;
        c.iter().flatten().all(|v| v.is_finite())
            && (c[0][1] - c[1][0]).abs() <= 1e-9 * (c[0][0].abs() + c[1][1].abs() + 1e-300)
            && c[0][0] > 0.0
            && c[0][0] * c[1][1] - c[0][1] * c[1][0] > 0.0
    }

    /// Information matrix `Sigma^-1`.
    pub fn information(&self) -> Matrix2<f64> {
        self.cov_matrix()
            .try_inverse()
            .expect("constructor guarantees a positive definite covariance")
    }

    /// Density at `p` (normalised).
    pub fn pdf(&self, p: Point2) -> f64 {
        let det = self.cov[0][0] * self.cov[1][1] - self.cov[0][1] * self.cov[1][0];
        (-0.5 * self.mahalanobis_sq(p)).exp() / (2.0 * std::f64::consts::PI * det.sqrt())
    }

    /// Squared Mahalanobis distance of `p` from the mean.
    pub fn mahalanobis_sq(&self, p: Point2) -> f64 {
        let d = Vector2::new(p.x - self.mean.x, p.y - self.mean.y);
        (d.transpose() * self.information() * d)[(0, 0)]
    }

    /// Product with a (possibly rank-deficient) measurement given in
    /// information form: `information` (symmetric, positive semi-definite)
    /// and the measured mean `at`. Directions with zero information are left
    /// as they were, which is how a single wall constrains only its normal.
    pub fn fuse_information(
        &self,
        information: Matrix2<f64>,
        at: Point2,
    ) -> Result<Gaussian2, GaussianError> {
        let la = self.information();
        let lsum = la + information;
        let cov = lsum
            .try_inverse()
            .ok_or(GaussianError::NotPositiveDefinite)?;
        let eta =
            la * Vector2::new(self.mean.x, self.mean.y) + information * Vector2::new(at.x, at.y);
        let mean = cov * eta;
        // Symmetrise against rounding.
        let sxy = 0.5 * (cov[(0, 1)] + cov[(1, 0)]);
        Gaussian2::new(
            Point2::new(mean[0], mean[1]),
            [[cov[(0, 0)], sxy], [sxy, cov[(1, 1)]]],
        )
    }

    /// Closed-form product of two Gaussian densities (renormalised), paper eq. 12.
    pub fn product(&self, other: &Gaussian2) -> Result<Gaussian2, GaussianError> {
        self.fuse_information(other.information(), other.mean)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn product_of_equal_isotropic_gaussians_halves_variance() {
        let a = Gaussian2::axis_aligned(Point2::new(0.0, 0.0), 1.0, 1.0).unwrap();
        let b = Gaussian2::axis_aligned(Point2::new(2.0, 0.0), 1.0, 1.0).unwrap();
        let p = a.product(&b).unwrap();
        assert!((p.mean.x - 1.0).abs() < 1e-12);
        assert!((p.cov[0][0] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn product_is_never_wider_than_either_factor() {
        let a = Gaussian2::new(Point2::new(0.3, -1.0), [[2.0, 0.7], [0.7, 1.0]]).unwrap();
        let b = Gaussian2::new(Point2::new(-0.5, 0.4), [[0.4, -0.1], [-0.1, 3.0]]).unwrap();
        let p = a.product(&b).unwrap();
        // Sigma_a - Sigma_p must be positive semi-definite, same for b.
        for f in [a, b] {
            let d = f.cov_matrix() - p.cov_matrix();
            let ev = d.symmetric_eigenvalues();
            assert!(ev.iter().all(|&e| e >= -1e-12), "{ev:?}");
        }
    }

    #[test]
    fn rank_one_information_moves_mean_only_along_its_direction() {
        let prior = Gaussian2::axis_aligned(Point2::new(0.0, 0.0), 1.0, 1.0).unwrap();
        // Information only along x.
        let info = Matrix2::new(4.0, 0.0, 0.0, 0.0);
        let p = prior.fuse_information(info, Point2::new(1.0, 5.0)).unwrap();
        assert!((p.mean.x - 0.8).abs() < 1e-12);
        assert!(p.mean.y.abs() < 1e-12);
        assert!((p.cov[1][1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn rejects_non_positive_definite() {
        assert!(Gaussian2::new(Point2::default(), [[1.0, 2.0], [2.0, 1.0]]).is_err());
        assert!(Gaussian2::new(Point2::default(), [[f64::NAN, 0.0], [0.0, 1.0]]).is_err());
    }
}
