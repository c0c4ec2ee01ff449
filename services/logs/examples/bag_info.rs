//! Prints a summary of a ROS bag: connections, message counts, time span,
//! and how long reading took. `cargo run -p mfnav-logs --example bag_info -- FILE.bag`

use std::time::Instant;

use mfnav_logs::bag_log::{BagReadOptions, read_bag};

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: bag_info FILE.bag");
        std::process::exit(2);
    };
    let t = Instant::now();
    match read_bag(&path, &BagReadOptions::default()) {
        Ok(log) => {
            let dt = t.elapsed();
            println!("{path}: {} messages read in {dt:?}", log.messages);
            println!("  scans {} (frame {:?})", log.scans.len(), log.scan_frame);
            println!("  odom  {} (frames {:?})", log.odom.len(), log.odom_frames);
            println!("  skipped {:?}", log.skipped);
            let back = |v: &[u64]| v.windows(2).filter(|w| w[1] < w[0]).count();
            let s: Vec<u64> = log.scans.iter().map(|s| s.stamp_ns).collect();
            let o: Vec<u64> = log.odom.iter().map(|s| s.stamp_ns).collect();
            let worst = |v: &[u64]| {
                v.windows(2)
                    .map(|w| w[0].saturating_sub(w[1]))
                    .max()
                    .unwrap_or(0) as f64
                    * 1e-9
            };
            println!(
                "  stamps going back: scans {} (worst {:.3} s), odom {} (worst {:.3} s)",
                back(&s),
                worst(&s),
                back(&o),
                worst(&o)
            );
        }
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    }
}
