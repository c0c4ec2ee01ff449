//! Calibration of the `paper` noise profile against the paper's feedback-OFF
//! column (Table 3): the TRUE robot drives the course (pursuit on the true
//! pose, no estimator), and the odometry error is measured at each waypoint.
//!
//! Run with `cargo test -p mfnav-sim --test dead_reckoning_calibration --
//! --nocapture` to print the table.

use mfnav_sim::calibration::dead_reckoning_table;
use mfnav_sim::course::paper_course;
use mfnav_sim::{NoiseProfiles, SimParams};

/// Paper, Table 3, Feedback OFF, mean error at WP1..WP10 (m).
const PAPER_OFF: [f64; 10] = [0.18, 0.81, 0.56, 1.20, 1.47, 2.11, 2.13, 2.06, 1.96, 3.21];

#[test]
fn paper_profile_reproduces_the_feedback_off_dead_reckoning_error() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../deploy/noise-profiles.toml"
    );
    let noise = NoiseProfiles::load(path).unwrap().get("paper").unwrap();
    let params = SimParams {
        noise,
        ..SimParams::default()
    };
    let (grid, wps, start) = paper_course();
    let seeds: u64 = std::env::var("MFNAV_CALIB_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    let table = dead_reckoning_table(&params, &grid, &wps, start, 0..seeds);
    println!("WP   sim mean  sim sd   n    paper mean");
    for (i, (m, s, n)) in table.iter().enumerate() {
        println!(
            "{:2}   {m:8.2}  {s:6.2}  {n:4}   {:6.2}",
            i + 1,
            PAPER_OFF[i]
        );
    }
    let mean = table.iter().map(|t| t.0).sum::<f64>() / table.len() as f64;
    let sd = table.iter().map(|t| t.1).sum::<f64>() / table.len() as f64;
    println!("mean {mean:.2} (paper 1.57), mean sd {sd:.2} (paper 0.86)");
    assert!(
        table.iter().all(|t| t.2 as u64 == seeds),
        "every run must reach every waypoint"
    );
    assert!((1.35..=1.8).contains(&mean), "mean {mean}");
    // Growing along the course: the last three well above the first three.
    let first = (table[0].0 + table[1].0 + table[2].0) / 3.0;
    let last = (table[7].0 + table[8].0 + table[9].0) / 3.0;
    assert!(last > 2.0 * first, "{first} -> {last}");
    assert!(table[0].0 < 0.5 && table[9].0 > 2.0);
}
