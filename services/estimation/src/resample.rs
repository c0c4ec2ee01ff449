//! Weight bookkeeping shared by both particle filters: normalisation with
//! collapse recovery, effective sample size and low-variance resampling.

use rand::{Rng, RngExt};

/// What [`normalize`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normalized {
    /// Sum of the weights before normalisation (the total likelihood mass,
    /// used by AMCL's `w_slow`/`w_fast` recovery).
    pub total: f64,
    /// True when every weight was zero or the sum was not finite, and the
    /// weights were reset to uniform.
    pub collapsed: bool,
}

/// Normalises `w` to sum one. Non-finite or negative entries count as zero.
/// If nothing is left (all weights collapsed), the weights become uniform
/// and `collapsed` is set: the result is never NaN.
pub fn normalize(w: &mut [f64]) -> Normalized {
    let mut total = 0.0;
    for v in w.iter_mut() {
        if !(v.is_finite() && *v > 0.0) {
            *v = 0.0;
        }
        total += *v;
    }
    if w.is_empty() {
        return Normalized {
            total: 0.0,
            collapsed: true,
        };
    }
    if !(total.is_finite() && total > 0.0) {
        let u = 1.0 / w.len() as f64;
        w.fill(u);
        return Normalized {
            total: 0.0,
            collapsed: true,
        };
    }
    let inv = 1.0 / total;
    for v in w.iter_mut() {
        *v *= inv;
    }
    Normalized {
        total,
        collapsed: false,
    }
}

/// Effective sample size `1 / sum(w_i^2)` of normalised weights
/// (Liu 1996; Thrun et al. section 4.3.4).
pub fn effective_sample_size(w: &[f64]) -> f64 {
    let s: f64 = w.iter().map(|v| v * v).sum();
    if s > 0.0 { 1.0 / s } else { 0.0 }
}

/// Low-variance (systematic) resampling, Thrun et al., Probabilistic
/// Robotics, Table 4.4: one random offset `r in [0, 1/n)`, then the `n`
/// evenly spaced pointers `r + m/n` walk the cumulative weights. Returns the
/// indices of the chosen particles, in non-decreasing order. `w` must be
/// normalised.
pub fn low_variance_indices<R: Rng + ?Sized>(w: &[f64], n: usize, rng: &mut R) -> Vec<usize> {
    if w.is_empty() || n == 0 {
        return Vec::new();
    }
    let step = 1.0 / n as f64;
    let r = rng.random::<f64>() * step;
    let last = w.len() - 1;
    // Written into a sized buffer, not pushed: a push may call the
    // allocator, which would keep the running sum out of a register.
    let mut out = vec![0; n];
    let mut c = w[0];
    let mut i = 0;
    for (m, slot) in out.iter_mut().enumerate() {
        let u = r + m as f64 * step;
        while u > c && i < last {
            i += 1;
            c += w[i];
        }
        *slot = i;
    }
    out
}

/// The KLD bound of Fox (2003), eq. 11: the number of samples needed so that,
/// with probability `1 - delta`, the K-L distance between the sample-based
/// estimate and the true posterior stays below `err`, when the samples
/// occupy `k` histogram bins; `z` is the upper `1 - delta` quantile of the
/// standard normal.
pub fn kld_bound(k: usize, err: f64, z: f64) -> usize {
    if k <= 1 {
        return 1;
    }
    let k1 = (k - 1) as f64;
    let a = 2.0 / (9.0 * k1);
    let b = 1.0 - a + a.sqrt() * z;
    (k1 / (2.0 * err) * b * b * b).ceil() as usize
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::Xoshiro256PlusPlus;

    #[test]
    fn normalize_recovers_from_collapse_without_nan() {
        let mut w = vec![0.0, f64::NAN, 0.0, -1.0];
        let n = normalize(&mut w);
        assert!(n.collapsed);
        assert!(w.iter().all(|v| (*v - 0.25).abs() < 1e-15));
        let mut w = vec![1.0, 3.0];
        let n = normalize(&mut w);
        assert!(!n.collapsed);
        assert_eq!(n.total, 4.0);
        assert_eq!(w, vec![0.25, 0.75]);
    }

    #[test]
    fn resampling_keeps_n_and_is_unbiased() {
        // Expected number of copies of particle i is n * w_i. Over many
        // repetitions the mean count must match to within a few standard errors.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut w: Vec<f64> = (0..50).map(|i| ((i * 37) % 11 + 1) as f64).collect();
        normalize(&mut w);
        let n = 200;
        let reps = 4000;
        let mut counts = vec![0usize; w.len()];
        for _ in 0..reps {
            let idx = low_variance_indices(&w, n, &mut rng);
            assert_eq!(idx.len(), n);
            assert!(idx.windows(2).all(|p| p[0] <= p[1]));
            for i in idx {
                counts[i] += 1;
            }
        }
        for (i, &c) in counts.iter().enumerate() {
            let mean = c as f64 / reps as f64;
            let expect = n as f64 * w[i];
            // Systematic resampling: each count is floor or ceil of n*w_i, so
            // the per-rep variance is at most 1/4.
            let se = (0.25 / reps as f64).sqrt();
            assert!(
                (mean - expect).abs() < 5.0 * se + 1e-9,
                "particle {i}: mean copies {mean}, expected {expect}"
            );
        }
    }

    #[test]
    fn effective_sample_size_of_uniform_is_n() {
        let w = vec![0.1; 10];
        assert!((effective_sample_size(&w) - 10.0).abs() < 1e-9);
        let w = vec![1.0, 0.0, 0.0];
        assert!((effective_sample_size(&w) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn kld_bound_grows_with_bins() {
        assert!(kld_bound(2, 0.01, 0.99) < kld_bound(20, 0.01, 0.99));
        assert!(kld_bound(200, 0.01, 0.99) > 5000);
    }
}
