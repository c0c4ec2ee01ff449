//! Runs one trial on the paper's course and prints the per-waypoint errors.
use mfnav_trial::{StackConfig, Trial};
fn main() {
    let feedback = std::env::args().nth(1).map(|a| a != "off").unwrap_or(true);
    let seed: u64 = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let (map, wps, start) = mfnav_sim::course::paper_course();
    let mut cfg = StackConfig::default();
    cfg.estimator.feedback = feedback;
    let t0 = std::time::Instant::now();
    let r = Trial::new(&cfg, map, wps, start, seed).unwrap().run();
    println!(
        "outcome {:?} sim {:.1}s wall {:.2}s minima {} feedback cycles {}",
        r.outcome,
        r.sim_time_s,
        t0.elapsed().as_secs_f64(),
        r.local_minima,
        r.feedback_cycles
    );
    for w in &r.waypoints {
        println!(
            "wp{} t={:.1} loc={:.2} wp={:.2}",
            w.index + 1,
            w.time_s,
            w.loc_error_m,
            w.wp_error_m
        );
    }
    if let Some(p) = r.trajectory.last() {
        println!(
            "last truth {:?} believed {:?} active {}",
            p.truth, p.believed, p.active
        );
    }
}
