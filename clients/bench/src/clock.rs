//! `CLOCK_MONOTONIC`, the clock every process of the machine shares.

/// Nanoseconds on `CLOCK_MONOTONIC` (comparable across processes): the
/// plumbing's clock, which its wait loop's timers run on too.
pub use mfnav_plumbing::monotonic_ns as now_ns;

#[cfg(test)]
mod tests {
    #[test]
    fn monotonic_clock_advances() {
        let a = super::now_ns();
        let b = super::now_ns();
        assert!(b >= a && a > 0);
    }
}
