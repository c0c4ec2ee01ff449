//! How fast the robot's heading really drifts, learnt from the heading the
//! walls measure (dead reckoning).
//!
//! The motion model's heading noise (`alpha1`, `alpha2`) is set for the
//! worst odometry a robot may have: wheel odometry whose heading drifts by
//! tens of degrees between two walls (the Intel log). A robot whose
//! odometry is better carries a spread far wider than its real error (24 deg
//! after 4 m against 2.6 deg of error, in one simulated building), and in
//! dead reckoning the mean of particles that wide lies inside the arc they
//! cover, metres from any pose the robot can have; wide gates let wrong
//! walls in too.
//!
//! Each waypoint's first heading measurement tells how far the prediction
//! since the last fix was off: with innovation `r`, measurement variance
//! `sd^2` and predicted variance `P`, the normalised innovation
//! `q = (r^2 - sd^2) / P` is 1 on average when the model is right (the
//! innovation test of adaptive filtering, Mehra 1970). Heading drift is
//! heavy-tailed (a wheel slips at one turn, not a little at every one), so
//! the learner keeps the *largest* `q` seen, not the mean, and narrows the
//! model only as far as a prior of `PRIOR_WAYPOINTS` waypoints at `q = 1`
//! allows: the factor on the model's heading standard deviations is
//! `sqrt(max(q_max, n0 / (n0 + n)))` after `n` waypoints, at most 1 (the
//! configured model) and at least `MIN_SCALE`. One waypoint whose heading
//! was as far off as the model predicts restores the configured model for
//! good. Measured (building suite and real logs, README): Freiburg 101 ON
//! 16.24 -> 14.24 m (OFF 15.77), Intel unchanged (6.96 / 6.94 m); a mean
//! instead of the maximum, with a prior of one waypoint, gave Freiburg 101
//! 11.71 m but Intel 7.47 m.

/// Least factor on the configured heading noise (the learnt model never
/// narrows below 30 % of the configured spread: a robot that has shown
/// good odometry for a long time may still meet a slippery floor).
pub const MIN_SCALE: f64 = 0.3;

/// Weight of the prior (the configured model is right), in waypoints.
pub const PRIOR_WAYPOINTS: f64 = 3.0;

/// The running estimate.
#[derive(Debug, Clone, Default)]
pub struct HeadingNoiseLearner {
    /// The waypoint whose first measurement was taken last.
    learned_for: Option<usize>,
    /// The largest normalised innovation, relative to the configured model.
    largest: f64,
    /// Waypoints learnt from.
    count: f64,
}

impl HeadingNoiseLearner {
    /// Takes the heading innovation `r` (radians) of waypoint `waypoint`'s
    /// first heading measurement (later ones are ignored: after the first,
    /// the filter has been corrected by the same wall), with measurement
    /// standard deviation `sd` and the filter's predicted heading variance
    /// `predicted_var`, predicted with the heading noise this learner has
    /// set so far ([`HeadingNoiseLearner::scale`]). Returns the new scale
    /// when it learnt from the measurement.
    pub fn observe(&mut self, waypoint: usize, r: f64, sd: f64, predicted_var: f64) -> Option<f64> {
        if self.learned_for == Some(waypoint) {
            return None;
        }
        self.learned_for = Some(waypoint);
        if !(predicted_var > 0.0 && r.is_finite() && sd.is_finite()) {
            return None;
        }
        let scale = self.scale();
        // The variance the configured model would have predicted (the
        // motion since the last fix dominates it).
        let configured = predicted_var / (scale * scale);
        let q = (r * r - sd * sd).max(0.0) / configured;
        self.largest = self.largest.max(q);
        self.count += 1.0;
        Some(self.scale())
    }

    /// The factor on the configured heading standard deviations.
    pub fn scale(&self) -> f64 {
        let prior = PRIOR_WAYPOINTS / (PRIOR_WAYPOINTS + self.count);
        self.largest.max(prior).sqrt().clamp(MIN_SCALE, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_errors_narrow_the_model_as_the_waypoints_add_up() {
        let mut l = HeadingNoiseLearner::default();
        assert_eq!(l.scale(), 1.0);
        // A 1 deg error where the model predicted a 20 deg spread.
        let var = 20f64.to_radians().powi(2);
        let k1 = l.observe(0, 1f64.to_radians(), 0.0, var).unwrap();
        assert!((k1 - (3.0f64 / 4.0).sqrt()).abs() < 1e-12, "{k1}");
        // The same waypoint again: ignored.
        assert_eq!(l.observe(0, 0.5, 0.0, var), None);
        let mut k = k1;
        for w in 1..30 {
            k = l.observe(w, 1f64.to_radians(), 0.0, var * k * k).unwrap();
        }
        assert!((k - (3.0f64 / 33.0).sqrt()).abs() < 1e-12, "{k}");
    }

    #[test]
    fn one_error_as_large_as_predicted_restores_the_model() {
        let mut l = HeadingNoiseLearner::default();
        let var = 0.04;
        for w in 0..10 {
            l.observe(w, 0.01, 0.0, var * l.scale().powi(2));
        }
        let k = l.scale();
        assert!(k < 0.5, "{k}");
        // The model, narrowed to k, predicted k^2 var: an error of the
        // configured model's size.
        l.observe(10, var.sqrt(), 0.0, var * k * k);
        assert_eq!(l.scale(), 1.0);
        for w in 11..100 {
            l.observe(w, 0.0, 0.0, var);
        }
        assert_eq!(l.scale(), 1.0);
    }

    #[test]
    fn measurement_noise_is_not_taken_for_drift_and_bad_input_is_ignored() {
        let mut l = HeadingNoiseLearner::default();
        let var = 0.04;
        // An innovation no larger than the measurement's own noise.
        l.observe(0, 0.1, 0.2, var);
        assert!((l.scale() - 0.75f64.sqrt()).abs() < 1e-12);
        assert_eq!(l.observe(1, f64::NAN, 0.1, var), None);
        assert_eq!(l.observe(2, 0.1, 0.1, 0.0), None);
        assert!(l.scale().is_finite());
    }
}
