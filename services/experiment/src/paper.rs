//! The paper's own figures (Demura & Komoriya, section 4, Tables 3 and 4).

use serde::{Deserialize, Serialize};

/// Number of waypoints of the paper's course (Table 1). The paper's columns
/// are shown next to a report only when its course has this many waypoints.
pub const PAPER_WAYPOINT_COUNT: usize = 10;

/// Table 3, Feedback OFF: (mu, sigma) of the self-position error per waypoint, metres.
pub const TABLE3_OFF: [(f64, f64); 10] = [
    (0.18, 0.14),
    (0.81, 0.46),
    (0.56, 0.37),
    (1.20, 0.49),
    (1.47, 0.65),
    (2.11, 0.98),
    (2.13, 1.30),
    (2.06, 0.59),
    (1.96, 1.36),
    (3.21, 3.27),
];
/// Table 3, Feedback ON: (mu, sigma) of the self-position error per waypoint, metres.
pub const TABLE3_ON: [(f64, f64); 10] = [
    (0.18, 0.08),
    (0.51, 0.21),
    (0.45, 0.26),
    (0.98, 0.24),
    (1.26, 0.34),
    (2.06, 0.58),
    (1.63, 0.56),
    (2.00, 0.31),
    (1.42, 0.43),
    (1.55, 0.62),
];
/// Table 4, Feedback OFF: (mu, sigma) of the waypoint estimation error per waypoint, metres.
pub const TABLE4_OFF: [(f64, f64); 10] = [
    (0.32, 0.10),
    (0.63, 0.37),
    (0.69, 0.41),
    (1.20, 0.40),
    (1.61, 0.69),
    (2.22, 1.02),
    (1.81, 0.84),
    (1.99, 0.61),
    (1.50, 0.73),
    (2.92, 2.41),
];
/// Table 4, Feedback ON: (mu, sigma) of the waypoint estimation error per waypoint, metres.
pub const TABLE4_ON: [(f64, f64); 10] = [
    (0.30, 0.12),
    (0.45, 0.17),
    (0.52, 0.30),
    (1.05, 0.24),
    (1.32, 0.43),
    (2.22, 0.60),
    (1.55, 0.48),
    (1.96, 0.35),
    (1.40, 0.45),
    (1.79, 0.68),
];

/// What the paper says about the average rows' sigma, which is not the mean
/// of the per-waypoint sigmas (see [`PaperMode::loc_error_std_m`]).
pub const PAPER_AVERAGE_NOTE: &str = "The paper's average row: mu is the mean of the per-waypoint means; \
sigma is the population standard deviation of the per-waypoint means (the spread along the course), \
not the mean of the per-waypoint sigmas: 0.86/0.62 (Table 3) and 0.76/0.63 (Table 4) are reproduced \
only that way. Compare it with `*_std_across_waypoints_m`; `*_std_m` is the mean of the per-waypoint sigmas.";

/// One waypoint row of the paper's Tables 3 and 4.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PaperWaypoint {
    /// Waypoint number, 1-based as in the paper.
    pub index: usize,
    /// Table 3 mu, metres.
    pub loc_mean_m: f64,
    /// Table 3 sigma, metres.
    pub loc_std_m: f64,
    /// Table 4 mu, metres.
    pub wp_mean_m: f64,
    /// Table 4 sigma, metres.
    pub wp_std_m: f64,
}

/// The paper's figures for one feedback mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperMode {
    /// Runs (10).
    pub trials: usize,
    /// Runs that finished the course (OFF 7, ON 10).
    pub finished: usize,
    /// Table 3 average row mu, metres.
    pub loc_error_mean_m: f64,
    /// Table 3 average row sigma as printed, metres: the population standard
    /// deviation of the per-waypoint means (see [`PAPER_AVERAGE_NOTE`]).
    pub loc_error_std_m: f64,
    /// Table 4 average row mu, metres.
    pub wp_error_mean_m: f64,
    /// Table 4 average row sigma as printed, metres (as for Table 3).
    pub wp_error_std_m: f64,
    /// Mean of the paper's per-waypoint Table 3 sigmas (how this crate's
    /// `loc_error_std_m` is defined), metres.
    pub loc_error_mean_of_std_m: f64,
    /// Mean of the paper's per-waypoint Table 4 sigmas, metres.
    pub wp_error_mean_of_std_m: f64,
    /// The rows of Tables 3 and 4.
    pub per_waypoint: Vec<PaperWaypoint>,
}

/// The paper's figures for both modes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperFigures {
    /// Feedback ON.
    pub on: PaperMode,
    /// Feedback OFF.
    pub off: PaperMode,
    /// How the paper's average rows are defined.
    pub note: String,
}

impl PaperFigures {
    /// The figures of the paper (Tables 3 and 4, section 4.2).
    pub fn new() -> Self {
        Self {
            on: paper_mode(&TABLE3_ON, &TABLE4_ON, 10, (1.20, 0.62), (1.26, 0.63)),
            off: paper_mode(&TABLE3_OFF, &TABLE4_OFF, 7, (1.57, 0.86), (1.49, 0.76)),
            note: PAPER_AVERAGE_NOTE.to_owned(),
        }
    }

    /// The figures of one mode.
    pub fn mode(&self, feedback: bool) -> &PaperMode {
        if feedback { &self.on } else { &self.off }
    }
}

impl Default for PaperFigures {
    fn default() -> Self {
        Self::new()
    }
}

fn paper_mode(
    loc: &[(f64, f64); 10],
    wp: &[(f64, f64); 10],
    finished: usize,
    loc_avg: (f64, f64),
    wp_avg: (f64, f64),
) -> PaperMode {
    let mean_of = |v: &[(f64, f64); 10]| v.iter().map(|s| s.1).sum::<f64>() / v.len() as f64;
    PaperMode {
        trials: 10,
        finished,
        loc_error_mean_m: loc_avg.0,
        loc_error_std_m: loc_avg.1,
        wp_error_mean_m: wp_avg.0,
        wp_error_std_m: wp_avg.1,
        loc_error_mean_of_std_m: round2(mean_of(loc)),
        wp_error_mean_of_std_m: round2(mean_of(wp)),
        per_waypoint: loc
            .iter()
            .zip(wp)
            .enumerate()
            .map(|(i, (l, w))| PaperWaypoint {
                index: i + 1,
                loc_mean_m: l.0,
                loc_std_m: l.1,
                wp_mean_m: w.0,
                wp_std_m: w.1,
            })
            .collect(),
    }
}

fn round2(x: f64) -> f64 {
    (x * 100.0).round() / 100.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::population_std;

    #[test]
    fn the_papers_average_rows_are_the_mean_and_spread_of_the_waypoint_means() {
        for (table, avg) in [
            (&TABLE3_OFF, (1.57, 0.86)),
            (&TABLE3_ON, (1.20, 0.62)),
            (&TABLE4_OFF, (1.49, 0.76)),
            (&TABLE4_ON, (1.26, 0.63)),
        ] {
            let means: Vec<f64> = table.iter().map(|s| s.0).collect();
            let mu = means.iter().sum::<f64>() / 10.0;
            assert!((mu - avg.0).abs() < 0.006, "{mu} vs {}", avg.0);
            let spread = population_std(&means).unwrap();
            assert!((spread - avg.1).abs() < 0.006, "{spread} vs {}", avg.1);
        }
        let p = PaperFigures::new();
        assert_eq!(p.off.finished, 7);
        assert_eq!(p.on.per_waypoint[9].loc_mean_m, 1.55);
        assert_eq!(p.off.loc_error_mean_of_std_m, 0.96);
    }
}
