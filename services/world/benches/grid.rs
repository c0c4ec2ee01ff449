//! Speed of the grid geometry the simulator and the estimator lean on.

use mfnav_geom::{Point2, Pose2};
use mfnav_world::{Cell, OccupancyGrid};

fn main() {
    divan::main();
}

/// A 40 m x 40 m room at 0.05 m (800 x 800 cells) with a wall border and
/// scattered pillars.
fn room() -> OccupancyGrid {
    let n = 800;
    let mut g = OccupancyGrid::new(n, n, 0.05, Pose2::new(-20.0, -20.0, 0.0), Cell::Free);
    for i in 0..n {
        for k in [0, n - 1] {
            g.set(i, k, Cell::Occupied);
            g.set(k, i, Cell::Occupied);
        }
    }
    for c in (50..n - 50).step_by(97) {
        for r in (50..n - 50).step_by(89) {
            for d in 0..6 {
                g.set(c + d, r, Cell::Occupied);
                g.set(c, r + d, Cell::Occupied);
            }
        }
    }
    g
}

/// 1081 rays in all directions from the centre, 30 m range.
#[divan::bench]
fn raycast_1081(bencher: divan::Bencher) {
    let g = room();
    bencher.bench_local(|| {
        let mut sum = 0.0;
        for i in 0..1081 {
            let a = i as f64 * (2.0 * std::f64::consts::PI / 1081.0);
            sum += g
                .raycast(divan::black_box(Point2::new(0.3, 0.7)), a, 30.0)
                .unwrap_or(0.0);
        }
        sum
    });
}

/// Exact EDT of 640 000 cells.
#[divan::bench]
fn distance_field_800x800(bencher: divan::Bencher) {
    let g = room();
    bencher.bench_local(|| divan::black_box(&g).distance_field());
}
