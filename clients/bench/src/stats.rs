//! Latency statistics from an HdrHistogram.

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

/// Percentiles of one latency distribution, nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Stats {
    /// Median.
    pub p50_ns: u64,
    /// 90th percentile.
    pub p90_ns: u64,
    /// 99th percentile.
    pub p99_ns: u64,
    /// 99.9th percentile.
    pub p999_ns: u64,
    /// Largest sample.
    pub max_ns: u64,
    /// Recorded samples (warm-up excluded).
    pub samples: u64,
}

/// A histogram of nanosecond samples (1 ns to 100 s, 3 significant digits).
pub fn histogram(samples: &[u64]) -> Histogram<u64> {
    let mut h =
        Histogram::<u64>::new_with_bounds(1, 100_000_000_000, 3).expect("valid histogram bounds");
    for &s in samples {
        h.saturating_record(s.max(1));
    }
    h
}

impl Stats {
    /// The statistics of `h`.
    pub fn of(h: &Histogram<u64>) -> Stats {
        Stats {
            p50_ns: h.value_at_quantile(0.50),
            p90_ns: h.value_at_quantile(0.90),
            p99_ns: h.value_at_quantile(0.99),
            p999_ns: h.value_at_quantile(0.999),
            max_ns: h.max(),
            samples: h.len(),
        }
    }

    /// The statistics of raw samples.
    pub fn of_samples(samples: &[u64]) -> Stats {
        Stats::of(&histogram(samples))
    }

    /// True when the percentiles never decrease and the max bounds them
    /// (within HdrHistogram's bucket precision).
    pub fn is_monotone(&self) -> bool {
        self.p50_ns <= self.p90_ns
            && self.p90_ns <= self.p99_ns
            && self.p99_ns <= self.p999_ns
            && self.p999_ns <= self.max_ns + self.max_ns / 500 + 1
    }
}

/// Points `(nines, latency_ns)` of the percentile distribution, for plots:
/// `nines = log10(1 / (1 - q))` (0 = median is 0.3, 99% = 2, 99.9% = 3).
pub fn percentile_curve(h: &Histogram<u64>) -> Vec<(f64, u64)> {
    if h.is_empty() {
        return Vec::new();
    }
    let max_nines = (h.len() as f64).log10().max(1.0);
    let steps = 60;
    (0..=steps)
        .map(|i| {
            let nines = max_nines * i as f64 / steps as f64;
            let q = 1.0 - 10f64.powf(-nines);
            (nines, h.value_at_quantile(q.clamp(0.0, 1.0)))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_uniform_ramp() {
        let v: Vec<u64> = (1..=10_000).collect();
        let s = Stats::of_samples(&v);
        assert_eq!(s.samples, 10_000);
        assert!((s.p50_ns as i64 - 5000).abs() <= 10);
        assert!((s.p99_ns as i64 - 9900).abs() <= 10);
        assert!(s.is_monotone());
        assert!(s.max_ns >= 9990);
    }

    #[test]
    fn curve_is_non_decreasing() {
        let v: Vec<u64> = (0..5000).map(|i| 1000 + (i * 7919) % 3000).collect();
        let c = percentile_curve(&histogram(&v));
        assert!(c.windows(2).all(|w| w[0].1 <= w[1].1));
    }
}
