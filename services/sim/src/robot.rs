//! The robot: footprint, limits, differential-drive kinematics, collision.

use mfnav_geom::{Point2, Pose2, Twist, normalize_angle};
use mfnav_world::{Cell, OccupancyGrid};
use serde::{Deserialize, Serialize};

/// Geometry and limits of a differential-drive robot. The defaults are the
/// paper's wheelchair (Kensei-Chan 3 on a YAMAHA JW-Active, Table 2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotParams {
    /// Footprint length along x, metres (paper: 1.13).
    pub length: f64,
    /// Footprint width along y, metres (paper: 0.64).
    pub width: f64,
    /// Centre of the footprint rectangle in `base_link`, metres (default: the
    /// footprint is centred on `base_link`).
    pub footprint_center: Point2,
    /// Distance between the drive wheels, metres (JW-Active: about 0.56).
    pub track_width: f64,
    /// Largest forward speed, m/s (paper: 1.1).
    pub max_linear: f64,
    /// Largest reverse speed (a positive number), m/s.
    pub max_reverse: f64,
    /// Largest yaw rate, rad/s.
    pub max_angular: f64,
    /// Largest linear acceleration (and deceleration), m/s^2.
    pub max_linear_accel: f64,
    /// Largest angular acceleration, rad/s^2.
    pub max_angular_accel: f64,
}

impl Default for RobotParams {
    fn default() -> Self {
        Self {
            length: 1.13,
            width: 0.64,
            footprint_center: Point2::new(0.0, 0.0),
            track_width: 0.56,
            max_linear: 1.1,
            max_reverse: 0.3,
            max_angular: 1.2,
            max_linear_accel: 0.8,
            max_angular_accel: 2.0,
        }
    }
}

impl RobotParams {
    /// Clamps `cmd` to the velocity limits, then to what the acceleration
    /// limits allow from the current velocity `current` within `dt` seconds.
    /// Non-finite commands are treated as a stop.
    pub fn limit(&self, cmd: Twist, current: Twist, dt: f64) -> Twist {
        let v = if cmd.linear.is_finite() {
            cmd.linear
        } else {
            0.0
        };
        let w = if cmd.angular.is_finite() {
            cmd.angular
        } else {
            0.0
        };
        let v = v.clamp(-self.max_reverse, self.max_linear);
        let w = w.clamp(-self.max_angular, self.max_angular);
        let dt = if dt.is_finite() { dt.max(0.0) } else { 0.0 };
        let dv = self.max_linear_accel * dt;
        let dw = self.max_angular_accel * dt;
        Twist::new(
            v.clamp(current.linear - dv, current.linear + dv),
            w.clamp(current.angular - dw, current.angular + dw),
        )
    }

    /// Corners of the footprint in the map frame for the robot at `pose`
    /// (front-left, rear-left, rear-right, front-right).
    pub fn footprint_corners(&self, pose: Pose2) -> [Point2; 4] {
        let (hl, hw) = (0.5 * self.length, 0.5 * self.width);
        let c = self.footprint_center;
        [(hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)]
            .map(|(x, y)| pose.transform_point(Point2::new(c.x + x, c.y + y)))
    }

    /// True when the footprint at `pose` overlaps an occupied cell. The
    /// rectangle (outline and interior) is sampled at no more than the grid
    /// resolution, so no occupied cell can slip between samples. Unknown
    /// cells and the outside of the map do not collide (leaving the map is
    /// detected separately).
    pub fn collides(&self, grid: &OccupancyGrid, pose: Pose2) -> bool {
        if !pose.is_finite() {
            return true;
        }
        let step = grid.resolution.max(1e-3);
        let nx = (self.length / step).ceil().max(1.0) as usize;
        let ny = (self.width / step).ceil().max(1.0) as usize;
        let c = self.footprint_center;
        for i in 0..=nx {
            let x = c.x - 0.5 * self.length + self.length * i as f64 / nx as f64;
            for j in 0..=ny {
                let y = c.y - 0.5 * self.width + self.width * j as f64 / ny as f64;
                if grid.at(pose.transform_point(Point2::new(x, y))) == Cell::Occupied {
                    return true;
                }
            }
        }
        false
    }
}

/// Moves `pose` by the constant body twist `twist` for `dt` seconds, exactly
/// (along the circular arc of radius `v / w`; a straight line when `w` is
/// (near) zero). Thrun, Burgard & Fox, Probabilistic Robotics (2005),
/// eq. 5.9 (the velocity motion model without noise).
pub fn integrate(pose: Pose2, twist: Twist, dt: f64) -> Pose2 {
    let (v, w) = (twist.linear, twist.angular);
    let th = pose.yaw;
    let dth = w * dt;
    if dth.abs() < 1e-9 {
        // Second-order expansion of the arc; exact in the limit w -> 0.
        let mid = th + 0.5 * dth;
        return Pose2::new(
            pose.x + v * dt * mid.cos(),
            pose.y + v * dt * mid.sin(),
            normalize_angle(th + dth),
        );
    }
    let r = v / w;
    Pose2::new(
        pose.x + r * ((th + dth).sin() - th.sin()),
        pose.y - r * ((th + dth).cos() - th.cos()),
        normalize_angle(th + dth),
    )
}

/// Moves `pose` by a travelled arc length `ds` and a heading change `dth`
/// (the odometry increment form of [`integrate`]).
pub fn integrate_increment(pose: Pose2, ds: f64, dth: f64) -> Pose2 {
    integrate(pose, Twist::new(ds, dth), 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn integrates_known_commands_exactly() {
        // Straight line.
        let p = integrate(Pose2::new(1.0, 2.0, FRAC_PI_2), Twist::new(0.5, 0.0), 4.0);
        assert!((p.x - 1.0).abs() < 1e-12 && (p.y - 4.0).abs() < 1e-12);
        // Quarter circle of radius 2 to the left from the origin facing +x.
        let p = integrate(Pose2::default(), Twist::new(1.0, 0.5), PI);
        assert!((p.x - 2.0).abs() < 1e-12, "{p:?}");
        assert!((p.y - 2.0).abs() < 1e-12, "{p:?}");
        assert!((p.yaw - FRAC_PI_2).abs() < 1e-12);
        // A full circle returns to the start.
        let p = integrate(
            Pose2::new(3.0, -1.0, 0.3),
            Twist::new(0.7, -0.35),
            2.0 * PI / 0.35,
        );
        assert!((p.x - 3.0).abs() < 1e-9 && (p.y + 1.0).abs() < 1e-9);
        // Turning on the spot.
        let p = integrate(Pose2::new(1.0, 1.0, 0.0), Twist::new(0.0, 1.0), 1.0);
        assert!((p.x - 1.0).abs() < 1e-12 && (p.yaw - 1.0).abs() < 1e-12);
        // Splitting a step changes nothing.
        let a = integrate(Pose2::default(), Twist::new(0.9, 0.4), 1.0);
        let h = integrate(Pose2::default(), Twist::new(0.9, 0.4), 0.5);
        let b = integrate(h, Twist::new(0.9, 0.4), 0.5);
        assert!((a.x - b.x).abs() < 1e-12 && (a.y - b.y).abs() < 1e-12);
    }

    #[test]
    fn limits_velocity_and_acceleration() {
        let r = RobotParams::default();
        let t = r.limit(Twist::new(5.0, -9.0), Twist::new(1.1, -1.2), 0.02);
        assert_eq!(t, Twist::new(1.1, -1.2));
        let t = r.limit(Twist::new(1.0, 0.0), Twist::ZERO, 0.1);
        assert!((t.linear - 0.08).abs() < 1e-12);
        let t = r.limit(Twist::new(f64::NAN, 0.0), Twist::ZERO, 0.1);
        assert_eq!(t, Twist::ZERO);
    }

    #[test]
    fn footprint_collides_with_walls() {
        let mut g = OccupancyGrid::new(100, 100, 0.05, Pose2::new(-2.5, -2.5, 0.0), Cell::Free);
        // A wall at x in [1.0, 1.05).
        for r in 0..100 {
            g.set(70, r, Cell::Occupied);
        }
        let robot = RobotParams::default();
        // Front at x = 0.565 + x0.
        assert!(!robot.collides(&g, Pose2::new(0.4, 0.0, 0.0)));
        assert!(robot.collides(&g, Pose2::new(0.45, 0.0, 0.0)));
        // Rotated by 90 degrees the robot is only 0.32 m half wide.
        assert!(!robot.collides(&g, Pose2::new(0.65, 0.0, FRAC_PI_2)));
        assert!(robot.collides(&g, Pose2::new(0.70, 0.0, FRAC_PI_2)));
    }
}
