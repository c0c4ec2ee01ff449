//! LIDAR simulation speed: one UTM-30LX scan (1081 beams) on the paper's course.

use mfnav_geom::Pose2;
use mfnav_sim::{Lidar, LidarProfile, course::paper_course};
use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;

fn main() {
    divan::main();
}

/// One scan in the long corridor (beams up to 30 m) and one at a corner.
#[divan::bench(args = [(-24.09, 30.0, 1.5707963), (-21.35, 7.53, 3.14159)])]
fn utm_30lx_scan(bencher: divan::Bencher, (x, y, yaw): (f64, f64, f64)) {
    let (grid, _, _) = paper_course();
    let lidar = Lidar::new(LidarProfile::utm_30lx());
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let pose = Pose2::new(x, y, yaw);
    bencher.bench_local(|| lidar.scan(&grid, divan::black_box(pose), &mut rng, &[]));
}
