//! ROS 1 message decoding for the few message types the stack consumes.
//!
//! ROS 1 serialization (ROS wiki `roscpp/Overview/MessagesSerializationAndAdaptingTypes`
//! and `msg`): fields in declaration order, little-endian, no padding;
//! `string` and variable arrays are a `u32` length followed by the elements;
//! fixed arrays (`float64[36]`) have no length; `time` is `u32` seconds and
//! `u32` nanoseconds. `std_msgs/Header` is `seq: u32, stamp: time, frame_id: string`.

use mfnav_geom::{OdomSample, Pose2, Scan};

/// Type name of `sensor_msgs/LaserScan`.
pub const LASER_SCAN: &str = "sensor_msgs/LaserScan";
/// Type name of `nav_msgs/Odometry`.
pub const ODOMETRY: &str = "nav_msgs/Odometry";
/// Type name of `tf2_msgs/TFMessage` (used by `/tf` and `/tf_static`).
pub const TF_MESSAGE: &str = "tf2_msgs/TFMessage";

/// A message whose bytes do not match its type.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("byte {offset} of the message: {what}")]
pub struct MsgError {
    /// Offset inside the serialized message.
    pub offset: usize,
    /// What is wrong.
    pub what: String,
}

/// A `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Header {
    /// Sequence number.
    pub seq: u32,
    /// Stamp, nanoseconds since the epoch.
    pub stamp_ns: u64,
    /// Frame of the data.
    pub frame_id: String,
}

/// A `sensor_msgs/LaserScan` converted to the stack's [`Scan`] (mount left
/// at identity: the mount comes from the transforms, see
/// [`StaticTransform`]), with its frame.
#[derive(Debug, Clone, PartialEq)]
pub struct LaserScanMsg {
    /// The message header.
    pub header: Header,
    /// The scan; `seq` and `stamp_ns` come from the header.
    pub scan: Scan,
}

/// A `nav_msgs/Odometry` converted to the stack's [`OdomSample`], with its frames.
#[derive(Debug, Clone, PartialEq)]
pub struct OdometryMsg {
    /// The message header (`frame_id` is the odometry frame).
    pub header: Header,
    /// Frame the pose is of (usually `base_link`).
    pub child_frame_id: String,
    /// The sample: planar pose (yaw from the quaternion), forward speed
    /// `twist.linear.x`, yaw rate `twist.angular.z`.
    pub sample: OdomSample,
}

/// One `geometry_msgs/TransformStamped` projected onto the plane.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticTransform {
    /// Parent frame.
    pub parent: String,
    /// Child frame.
    pub child: String,
    /// Child pose in the parent frame (yaw from the quaternion).
    pub pose: Pose2,
}

/// A little-endian cursor over a serialized message.
struct Cur<'a> {
    b: &'a [u8],
    p: usize,
}

impl<'a> Cur<'a> {
    fn err(&self, what: impl Into<String>) -> MsgError {
        MsgError {
            offset: self.p,
            what: what.into(),
        }
    }
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], MsgError> {
        let end = self.p.checked_add(n).filter(|&e| e <= self.b.len());
        match end {
            Some(e) => {
                let s = &self.b[self.p..e];
                self.p = e;
                Ok(s)
            }
            None => Err(self.err(format!(
                "{what} needs {n} bytes, {} left",
                self.b.len() - self.p
            ))),
        }
    }
    fn u32(&mut self, what: &str) -> Result<u32, MsgError> {
        let s = self.take(4, what)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn f32(&mut self, what: &str) -> Result<f32, MsgError> {
        Ok(f32::from_bits(self.u32(what)?))
    }
    fn f64(&mut self, what: &str) -> Result<f64, MsgError> {
        let s = self.take(8, what)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(s);
        Ok(f64::from_le_bytes(a))
    }
    fn time(&mut self, what: &str) -> Result<u64, MsgError> {
        let s = self.u32(what)? as u64;
        let at = self.p;
        let ns = self.u32(what)?;
        if ns >= 1_000_000_000 {
            return Err(MsgError {
                offset: at,
                what: format!("{what}: nanoseconds {ns} out of range"),
            });
        }
        Ok(s * 1_000_000_000 + ns as u64)
    }
    fn string(&mut self, what: &str) -> Result<String, MsgError> {
        let n = self.u32(what)? as usize;
        let at = self.p;
        let s = self.take(n, what)?;
        String::from_utf8(s.to_vec()).map_err(|_| MsgError {
            offset: at,
            what: format!("{what} is not UTF-8"),
        })
    }
    fn f32_array(&mut self, what: &str) -> Result<Vec<f32>, MsgError> {
        let n = self.u32(what)? as usize;
        let bytes = n
            .checked_mul(4)
            .ok_or_else(|| self.err(format!("{what}: length {n} overflows")))?;
        let s = self.take(bytes, what)?;
        Ok(s.chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    }
    fn header(&mut self) -> Result<Header, MsgError> {
        Ok(Header {
            seq: self.u32("header.seq")?,
            stamp_ns: self.time("header.stamp")?,
            frame_id: self.string("header.frame_id")?,
        })
    }
    /// `geometry_msgs/Quaternion` to yaw; errors on a zero or non-finite quaternion.
    fn quaternion_yaw(&mut self, what: &str) -> Result<f64, MsgError> {
        let at = self.p;
        let x = self.f64(what)?;
        let y = self.f64(what)?;
        let z = self.f64(what)?;
        let w = self.f64(what)?;
        let n2 = x * x + y * y + z * z + w * w;
        if !n2.is_finite() || n2 < 1e-12 {
            return Err(MsgError {
                offset: at,
                what: format!("{what} is not a rotation ({x}, {y}, {z}, {w})"),
            });
        }
        Ok(quaternion_to_yaw(x, y, z, w))
    }
    fn finish(&self) -> Result<(), MsgError> {
        if self.p == self.b.len() {
            Ok(())
        } else {
            Err(self.err(format!(
                "{} bytes left after the last field",
                self.b.len() - self.p
            )))
        }
    }
}

/// Yaw (rotation about z, radians) of the quaternion `(x, y, z, w)`, which
/// need not be normalised: `atan2(2 (w z + x y), 1 - 2 (y^2 + z^2))` on the
/// normalised quaternion.
pub fn quaternion_to_yaw(x: f64, y: f64, z: f64, w: f64) -> f64 {
    let n2 = x * x + y * y + z * z + w * w;
    (2.0 * (w * z + x * y)).atan2(n2 - 2.0 * (y * y + z * z))
}

/// Decodes a `sensor_msgs/LaserScan`.
pub fn decode_laser_scan(data: &[u8]) -> Result<LaserScanMsg, MsgError> {
    let mut c = Cur { b: data, p: 0 };
    let header = c.header()?;
    let angle_min = c.f32("angle_min")?;
    let _angle_max = c.f32("angle_max")?;
    let angle_increment = c.f32("angle_increment")?;
    let _time_increment = c.f32("time_increment")?;
    let scan_time = c.f32("scan_time")?;
    let range_min = c.f32("range_min")?;
    let range_max = c.f32("range_max")?;
    let ranges = c.f32_array("ranges")?;
    let intensities = c.f32_array("intensities")?;
    c.finish()?;
    Ok(LaserScanMsg {
        scan: Scan {
            seq: header.seq as u64,
            stamp_ns: header.stamp_ns,
            angle_min,
            angle_increment,
            range_min,
            range_max,
            scan_time,
            ranges,
            intensities,
            mount: Pose2::default(),
        },
        header,
    })
}

/// Decodes a `nav_msgs/Odometry` (header, child_frame_id,
/// `PoseWithCovariance`, `TwistWithCovariance`).
pub fn decode_odometry(data: &[u8]) -> Result<OdometryMsg, MsgError> {
    let mut c = Cur { b: data, p: 0 };
    let header = c.header()?;
    let child_frame_id = c.string("child_frame_id")?;
    let x = c.f64("pose.position.x")?;
    let y = c.f64("pose.position.y")?;
    let _z = c.f64("pose.position.z")?;
    let yaw = c.quaternion_yaw("pose.orientation")?;
    c.take(36 * 8, "pose.covariance")?;
    let linear = c.f64("twist.linear.x")?;
    c.take(16, "twist.linear.y/z")?;
    c.take(16, "twist.angular.x/y")?;
    let angular = c.f64("twist.angular.z")?;
    c.take(36 * 8, "twist.covariance")?;
    c.finish()?;
    Ok(OdometryMsg {
        sample: OdomSample {
            seq: header.seq as u64,
            stamp_ns: header.stamp_ns,
            pose: Pose2::new(x, y, yaw),
            linear,
            angular,
        },
        header,
        child_frame_id,
    })
}

/// Decodes a `tf2_msgs/TFMessage` (an array of `geometry_msgs/TransformStamped`).
pub fn decode_tf_message(data: &[u8]) -> Result<Vec<StaticTransform>, MsgError> {
    let mut c = Cur { b: data, p: 0 };
    let n = c.u32("transforms length")? as usize;
    // Each element is at least 4+8+4 (header) + 4 (child) + 56 bytes.
    if n > data.len() / 76 + 1 {
        return Err(c.err(format!("{n} transforms cannot fit in the message")));
    }
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let h = c.header()?;
        let child = c.string("child_frame_id")?;
        let x = c.f64("translation.x")?;
        let y = c.f64("translation.y")?;
        let _z = c.f64("translation.z")?;
        let yaw = c.quaternion_yaw("rotation")?;
        out.push(StaticTransform {
            parent: h.frame_id,
            child,
            pose: Pose2::new(x, y, yaw),
        });
    }
    c.finish()?;
    Ok(out)
}

/// Encoders used by the tests to make messages.
#[cfg(test)]
pub(crate) mod encode {
    use super::*;

    fn header(out: &mut Vec<u8>, seq: u32, stamp_ns: u64, frame: &str) {
        out.extend_from_slice(&seq.to_le_bytes());
        out.extend_from_slice(&((stamp_ns / 1_000_000_000) as u32).to_le_bytes());
        out.extend_from_slice(&((stamp_ns % 1_000_000_000) as u32).to_le_bytes());
        string(out, frame);
    }
    fn string(out: &mut Vec<u8>, s: &str) {
        out.extend_from_slice(&(s.len() as u32).to_le_bytes());
        out.extend_from_slice(s.as_bytes());
    }

    /// A LaserScan message for `scan`.
    pub(crate) fn laser_scan(scan: &Scan, frame: &str) -> Vec<u8> {
        let mut o = Vec::new();
        header(&mut o, scan.seq as u32, scan.stamp_ns, frame);
        let angle_max =
            scan.angle_min + scan.angle_increment * (scan.ranges.len().max(1) - 1) as f32;
        for v in [
            scan.angle_min,
            angle_max,
            scan.angle_increment,
            0.0,
            scan.scan_time,
            scan.range_min,
            scan.range_max,
        ] {
            o.extend_from_slice(&v.to_le_bytes());
        }
        for a in [&scan.ranges, &scan.intensities] {
            o.extend_from_slice(&(a.len() as u32).to_le_bytes());
            for v in a.iter() {
                o.extend_from_slice(&v.to_le_bytes());
            }
        }
        o
    }

    /// An Odometry message for `s`.
    pub(crate) fn odometry(s: &OdomSample) -> Vec<u8> {
        let mut o = Vec::new();
        header(&mut o, s.seq as u32, s.stamp_ns, "odom");
        string(&mut o, "base_link");
        let (sz, cz) = (s.pose.yaw / 2.0).sin_cos();
        for v in [s.pose.x, s.pose.y, 0.0, 0.0, 0.0, sz, cz] {
            o.extend_from_slice(&v.to_le_bytes());
        }
        o.extend(std::iter::repeat_n(0u8, 36 * 8));
        for v in [s.linear, 0.0, 0.0, 0.0, 0.0, s.angular] {
            o.extend_from_slice(&v.to_le_bytes());
        }
        o.extend(std::iter::repeat_n(0u8, 36 * 8));
        o
    }

    /// A TFMessage with one transform.
    pub(crate) fn tf(parent: &str, child: &str, p: Pose2) -> Vec<u8> {
        let mut o = 1u32.to_le_bytes().to_vec();
        header(&mut o, 0, 0, parent);
        string(&mut o, child);
        let (sz, cz) = (p.yaw / 2.0).sin_cos();
        for v in [p.x, p.y, 0.0, 0.0, 0.0, sz, cz] {
            o.extend_from_slice(&v.to_le_bytes());
        }
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn laser_scan_round_trips_and_rejects_every_truncation() {
        let scan = Scan {
            seq: 7,
            stamp_ns: 1_134_864_629_895_181_894,
            angle_min: -1.5,
            angle_increment: 0.01,
            range_min: 0.0,
            range_max: 80.0,
            scan_time: 0.2,
            ranges: vec![1.0, 2.5, 80.0],
            intensities: vec![],
            mount: Pose2::default(),
        };
        let b = encode::laser_scan(&scan, "laser");
        let m = decode_laser_scan(&b).unwrap();
        assert_eq!(m.scan, scan);
        assert_eq!(m.header.frame_id, "laser");
        for cut in 0..b.len() {
            assert!(decode_laser_scan(&b[..cut]).is_err());
        }
        let mut longer = b.clone();
        longer.push(0);
        let e = decode_laser_scan(&longer).unwrap_err();
        assert!(e.what.contains("1 bytes left"), "{e}");
    }

    #[test]
    fn odometry_yaw_comes_from_the_quaternion() {
        for yaw in [0.0, 0.5, -2.0, 3.1] {
            let s = OdomSample {
                seq: 3,
                stamp_ns: 5_000_000_001,
                pose: Pose2::new(576.5, -1.25, yaw),
                linear: 0.3,
                angular: -0.1,
            };
            let m = decode_odometry(&encode::odometry(&s)).unwrap();
            assert_eq!(m.child_frame_id, "base_link");
            assert_eq!(m.sample.pose.x, s.pose.x);
            assert!((m.sample.pose.yaw - yaw).abs() < 1e-12);
            assert_eq!((m.sample.linear, m.sample.angular), (0.3, -0.1));
        }
    }

    #[test]
    fn yaw_of_an_unnormalised_quaternion() {
        let (s, c) = (0.6f64 / 2.0).sin_cos();
        assert!((quaternion_to_yaw(0.0, 0.0, 3.0 * s, 3.0 * c) - 0.6).abs() < 1e-12);
    }

    #[test]
    fn tf_message_decodes() {
        let t = decode_tf_message(&encode::tf("base_link", "laser", Pose2::new(0.1, 0.0, 0.2)))
            .unwrap();
        assert_eq!(t.len(), 1);
        assert_eq!(
            (t[0].parent.as_str(), t[0].child.as_str()),
            ("base_link", "laser")
        );
        assert!((t[0].pose.yaw - 0.2).abs() < 1e-12);
    }
}
