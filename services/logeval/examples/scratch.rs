use mfnav_logeval::*;
fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let raw = source::load_raw_log(&a[1])?;
    let cor = truth::load_corrected(&a[2])?;
    let c = truth::corrected_trajectory(&raw.scans, &cor, &Default::default())?;
    let od = source::odometry_trajectory(&raw, c[0].raw_index..raw.scans.len(), c[0].pose);
    let mut path = 0.0;
    for (k, cp) in c.iter().enumerate() {
        if k > 0 {
            path += cp.pose.position().distance(c[k - 1].pose.position());
        }
        if k % 10 != 0 || k > 200 {
            continue;
        }
        if let Some(e) = waypoints::lookup(&od, cp.stamp_ns) {
            println!(
                "{k:4} raw {:5} t {:.1} path {:.1} err {:.3} m {:.2} deg",
                cp.raw_index,
                (cp.stamp_ns - c[0].stamp_ns) as f64 * 1e-9,
                path,
                e.position().distance(cp.pose.position()),
                mfnav_geom::normalize_angle(e.yaw - cp.pose.yaw).to_degrees()
            );
        }
    }
    Ok(())
}
