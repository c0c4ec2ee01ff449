use mfnav_logeval::*;
fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let raw = source::load_raw_log(&a[1])?;
    let rel = mfnav_logs::relations::load_relations(&a[2])?;
    let od = source::odometry_trajectory(&raw, 61..raw.scans.len(), mfnav_geom::Pose2::default());
    let s = mfnav_logs::relations::evaluate_relations(&od, &rel, &cli::relation_params());
    let t0 = raw.scans[0].stamp_ns;
    let mut bins = vec![(0.0, 0usize); 50];
    for e in &s.errors { let r = rel[e.index]; let k = raw.scans.partition_point(|x| x.stamp_ns < r.stamp1_ns); bins[k / 50].0 += e.translation; bins[k/50].1 += 1; }
    for (i, b) in bins.iter().enumerate() { if b.1 > 0 { println!("scans {:5}..: {:3} rel mean {:.3}", i * 50, b.1, b.0 / b.1 as f64); } }
    let _ = t0;
    // odometry jumps
    for w in raw.odom.windows(2) { let d = w[0].pose.between(w[1].pose); let dt = (w[1].stamp_ns - w[0].stamp_ns) as f64 * 1e-9; if d.x.hypot(d.y) > 0.5 || d.yaw.abs() > 0.5 { println!("odom jump at {} dt {:.2}: {:?}", w[1].seq, dt, d); } }
    Ok(())
}
