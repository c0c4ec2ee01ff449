//! Points and rigid 2-D transforms.

use serde::{Deserialize, Serialize};

/// Wraps an angle into `(-pi, pi]`.
pub fn normalize_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    // `a % 2pi` is `a` itself (exactly) when |a| < 2pi; skipping the
    // remainder there saves a libm `fmod` call in the filters' inner loops
    // and gives the same bits.
    let mut r = if a.abs() < 2.0 * PI {
        a
    } else {
        a % (2.0 * PI)
    };
    if r > PI {
        r -= 2.0 * PI;
    } else if r <= -PI {
        r += 2.0 * PI;
    }
    r
}

/// A point (or free vector) in a plane, metres.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point2 {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
}

impl Point2 {
    /// A point from its coordinates.
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }
    /// Euclidean length of the vector from the origin.
    pub fn norm(self) -> f64 {
        self.x.hypot(self.y)
    }
    /// Distance to another point.
    pub fn distance(self, other: Point2) -> f64 {
        (self - other).norm()
    }
    /// Dot product.
    pub fn dot(self, other: Point2) -> f64 {
        self.x * other.x + self.y * other.y
    }
    /// z component of the cross product (positive when `other` is to the left).
    pub fn cross(self, other: Point2) -> f64 {
        self.x * other.y - self.y * other.x
    }
    /// Unit vector in the same direction; `None` for a (near) zero vector.
    pub fn normalized(self) -> Option<Point2> {
        let n = self.norm();
        (n > 1e-12).then(|| Point2::new(self.x / n, self.y / n))
    }
    /// The vector rotated by +90 degrees.
    pub fn perp(self) -> Point2 {
        Point2::new(-self.y, self.x)
    }
    /// Scales the vector.
    pub fn scale(self, s: f64) -> Point2 {
        Point2::new(self.x * s, self.y * s)
    }
    /// True when both coordinates are finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

impl std::ops::Add for Point2 {
    type Output = Point2;
    fn add(self, o: Point2) -> Point2 {
        Point2::new(self.x + o.x, self.y + o.y)
    }
}

impl std::ops::Sub for Point2 {
    type Output = Point2;
    fn sub(self, o: Point2) -> Point2 {
        Point2::new(self.x - o.x, self.y - o.y)
    }
}

/// A planar pose: position and heading (yaw, radians, counter-clockwise).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// Heading, radians, in `(-pi, pi]` after [`Pose2::normalized`].
    pub yaw: f64,
}

impl Pose2 {
    /// A pose from its components.
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }
    /// The position part.
    pub fn position(self) -> Point2 {
        Point2::new(self.x, self.y)
    }
    /// The same pose with its yaw wrapped into `(-pi, pi]`.
    pub fn normalized(self) -> Pose2 {
        Pose2::new(self.x, self.y, normalize_angle(self.yaw))
    }
    /// `self * other`: `other` is expressed in the frame of `self`.
    pub fn compose(self, other: Pose2) -> Pose2 {
        let (s, c) = self.yaw.sin_cos();
        Pose2::new(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            normalize_angle(self.yaw + other.yaw),
        )
    }
    /// The inverse transform.
    pub fn inverse(self) -> Pose2 {
        let (s, c) = self.yaw.sin_cos();
        Pose2::new(
            -c * self.x - s * self.y,
            s * self.x - c * self.y,
            normalize_angle(-self.yaw),
        )
    }
    /// `self^-1 * other`: `other` expressed in the frame of `self`
    /// (the relative motion from `self` to `other`).
    pub fn between(self, other: Pose2) -> Pose2 {
        self.inverse().compose(other)
    }
    /// The pose a fraction `u` of the way from `self` to `other` (linear
    /// interpolation between two samples of a trajectory): the position
    /// along the straight line, the yaw along the shorter turn, normalised.
    pub fn interpolate(self, other: Pose2, u: f64) -> Pose2 {
        Pose2::new(
            self.x + u * (other.x - self.x),
            self.y + u * (other.y - self.y),
            normalize_angle(self.yaw + u * normalize_angle(other.yaw - self.yaw)),
        )
    }
    /// Maps a point from this pose's frame into the parent frame.
    pub fn transform_point(self, p: Point2) -> Point2 {
        self.frame().transform_point(p)
    }
    /// This pose with the sine and cosine of its heading computed once, to
    /// map many points ([`Frame2::transform_point`]).
    pub fn frame(self) -> Frame2 {
        let (sin, cos) = self.yaw.sin_cos();
        Frame2 {
            x: self.x,
            y: self.y,
            sin,
            cos,
        }
    }
    /// Maps a point from the parent frame into this pose's frame.
    pub fn inverse_transform_point(self, p: Point2) -> Point2 {
        let (s, c) = self.yaw.sin_cos();
        let dx = p.x - self.x;
        let dy = p.y - self.y;
        Point2::new(c * dx + s * dy, -s * dx + c * dy)
    }
    /// True when every component is finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }
}

/// A pose could not be parsed from `x,y,yaw`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParsePoseError(String);

impl std::fmt::Display for ParsePoseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:?} is not a pose: expected three finite numbers x,y,yaw",
            self.0
        )
    }
}

impl std::error::Error for ParsePoseError {}

impl std::str::FromStr for Pose2 {
    type Err = ParsePoseError;

    /// Parses `x,y,yaw` (metres, metres, radians; spaces allowed), as the
    /// command lines take start poses.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = || ParsePoseError(s.to_string());
        let v: Vec<f64> = s
            .split(',')
            .map(|p| p.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| err())?;
        match v[..] {
            [x, y, yaw] if v.iter().all(|c| c.is_finite()) => Ok(Pose2::new(x, y, yaw)),
            _ => Err(err()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses_parse_from_x_y_yaw() {
        assert_eq!(
            "1, -2.5,0.25".parse::<Pose2>(),
            Ok(Pose2::new(1.0, -2.5, 0.25))
        );
        for bad in ["1,2", "1,2,3,4", "1,x,3", "1,2,nan", "1,inf,0", ""] {
            assert!(bad.parse::<Pose2>().is_err(), "{bad:?} parsed");
        }
    }

    fn close(a: Pose2, b: Pose2) -> bool {
        (a.x - b.x).abs() < 1e-12
            && (a.y - b.y).abs() < 1e-12
            && normalize_angle(a.yaw - b.yaw).abs() < 1e-12
    }

    #[test]
    fn compose_with_inverse_is_identity() {
        let p = Pose2::new(1.5, -2.0, 2.7);
        assert!(close(p.compose(p.inverse()), Pose2::default()));
        assert!(close(p.inverse().compose(p), Pose2::default()));
    }

    #[test]
    fn between_recovers_relative_motion() {
        let a = Pose2::new(3.0, 1.0, 0.5);
        let d = Pose2::new(0.7, -0.2, 0.1);
        assert!(close(a.between(a.compose(d)), d));
    }

    #[test]
    fn point_transform_round_trip() {
        let p = Pose2::new(-1.0, 4.0, -1.2);
        let q = Point2::new(0.3, 2.0);
        let r = p.inverse_transform_point(p.transform_point(q));
        assert!((r.x - q.x).abs() < 1e-12 && (r.y - q.y).abs() < 1e-12);
    }

    #[test]
    fn normalize_angle_wraps_into_half_open_interval() {
        use std::f64::consts::PI;
        assert!((normalize_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((normalize_angle(-PI) - PI).abs() < 1e-12);
        assert!((normalize_angle(0.25) - 0.25).abs() < 1e-15);
    }

    /// The shortcut for |a| < 2pi must give the bits the plain remainder
    /// gives: every seeded run's figures depend on it.
    #[test]
    fn normalize_angle_shortcut_gives_the_remainders_bits() {
        use std::f64::consts::PI;
        let plain = |a: f64| {
            let mut r = a % (2.0 * PI);
            if r > PI {
                r -= 2.0 * PI;
            } else if r <= -PI {
                r += 2.0 * PI;
            }
            r
        };
        let tau = 2.0 * PI;
        let mut edges = vec![
            0.0,
            -0.0,
            PI,
            -PI,
            tau,
            -tau,
            f64::from_bits(tau.to_bits() - 1),
            -f64::from_bits(tau.to_bits() - 1),
            f64::from_bits(tau.to_bits() + 1),
            1e-300,
            7.0 * PI,
            -1e6,
        ];
        // A deterministic sweep of [-4pi, 4pi].
        edges.extend((0..20_001).map(|k| -2.0 * tau + 4.0 * tau * k as f64 / 20_000.0));
        for a in edges {
            assert_eq!(normalize_angle(a).to_bits(), plain(a).to_bits(), "{a:e}");
        }
        assert!(normalize_angle(f64::NAN).is_nan());
        assert!(normalize_angle(f64::INFINITY).is_nan());
    }
}

/// A pose prepared for mapping many points from its frame into the parent
/// frame ([`Pose2::frame`]): the sine and cosine of the heading are computed
/// once instead of once per point. [`Pose2::transform_point`] is this type's
/// [`Frame2::transform_point`], so both give the same bits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame2 {
    x: f64,
    y: f64,
    sin: f64,
    cos: f64,
}

impl Frame2 {
    /// Maps a point from this frame into the parent frame.
    pub fn transform_point(&self, p: Point2) -> Point2 {
        let (s, c) = (self.sin, self.cos);
        Point2::new(self.x + c * p.x - s * p.y, self.y + s * p.x + c * p.y)
    }
}

/// A velocity command or measurement for a differential drive
/// (`geometry_msgs/Twist` restricted to the plane).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Forward velocity, m/s (negative drives backwards).
    pub linear: f64,
    /// Yaw rate, rad/s, counter-clockwise positive.
    pub angular: f64,
}

impl Twist {
    /// A twist from its components.
    pub const fn new(linear: f64, angular: f64) -> Self {
        Self { linear, angular }
    }
    /// The zero command (stop).
    pub const ZERO: Twist = Twist::new(0.0, 0.0);
}
