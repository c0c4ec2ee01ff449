//! LIDAR simulation speed: one UTM-30LX scan (1081 beams) on the paper's course.

use mfnav_geom::Pose2;
use mfnav_sim::{Lidar, LidarProfile, course::paper_course};
use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;

fn main() {
    divan::main();
}

/// One scan in the long corridor looking along it (beams up to 30 m), and
/// one at a corner (WP2, looking at the end wall).
#[divan::bench(args = ["long-corridor", "corner"])]
fn utm_30lx_scan(bencher: divan::Bencher, place: &str) {
    let (x, y, yaw) = match place {
        "long-corridor" => (-24.09, 30.0, std::f64::consts::FRAC_PI_2),
        _ => (-21.35, 7.53, std::f64::consts::PI),
    };
    let (grid, _, _) = paper_course();
    let lidar = Lidar::new(LidarProfile::utm_30lx());
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let pose = Pose2::new(x, y, yaw);
    bencher.bench_local(|| lidar.scan(&grid, divan::black_box(pose), &mut rng, &[]));
}
