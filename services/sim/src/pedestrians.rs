//! Moving obstacles: pedestrians as discs walking back and forth on segments.

use mfnav_geom::Point2;
use serde::{Deserialize, Serialize};

/// A disc that walks from `a` to `b` and back at constant speed, forever.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pedestrian {
    /// One end of the walk, map frame.
    pub a: Point2,
    /// The other end of the walk, map frame.
    pub b: Point2,
    /// Walking speed, m/s (a typical pedestrian: 1.2-1.4).
    pub speed: f64,
    /// Radius of the disc the LIDAR sees, metres (a person's legs and body
    /// at scanner height: about 0.25).
    pub radius: f64,
    /// Time offset, seconds: where on the walk the pedestrian is at t = 0.
    #[serde(default)]
    pub phase: f64,
}

impl Pedestrian {
    /// Position at time `t` seconds (triangle wave along the segment).
    pub fn position(&self, t: f64) -> Point2 {
        let len = self.a.distance(self.b);
        if !(len > 1e-9 && self.speed.is_finite() && self.speed > 0.0 && t.is_finite()) {
            return self.a;
        }
        let s = ((t + self.phase) * self.speed).rem_euclid(2.0 * len);
        let f = if s <= len { s / len } else { 2.0 - s / len };
        self.a + (self.b - self.a).scale(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walks_back_and_forth() {
        let p = Pedestrian {
            a: Point2::new(0.0, 0.0),
            b: Point2::new(4.0, 0.0),
            speed: 1.0,
            radius: 0.25,
            phase: 0.0,
        };
        assert_eq!(p.position(0.0), Point2::new(0.0, 0.0));
        assert_eq!(p.position(1.0), Point2::new(1.0, 0.0));
        assert_eq!(p.position(4.0), Point2::new(4.0, 0.0));
        assert_eq!(p.position(5.0), Point2::new(3.0, 0.0));
        assert_eq!(p.position(9.0), Point2::new(1.0, 0.0));
        let still = Pedestrian { speed: 0.0, ..p };
        assert_eq!(still.position(3.0), p.a);
    }
}
