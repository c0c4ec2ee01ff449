//! Raw logs as scans plus odometry, whatever the container.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context;
use mfnav_geom::{OdomSample, Pose2, Scan};
use mfnav_logs::bag_log::{BagReadOptions, read_bag};
use mfnav_logs::carmen::{CarmenLog, CarmenParams, read_carmen};

/// Which container a log came in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LogFormat {
    /// ROS 1 bag.
    Bag,
    /// CARMEN text log (plain or gzip).
    Carmen,
}

/// A raw log: scans and odometry in time order.
#[derive(Debug, Clone)]
pub struct RawLog {
    /// The file.
    pub path: PathBuf,
    /// Its container.
    pub format: LogFormat,
    /// Laser scans, in the order they were recorded.
    pub scans: Vec<Scan>,
    /// Odometry samples, in time order. For a CARMEN log without `ODOM`
    /// lines (the Radish `.clf` files) these are the laser lines' odometry
    /// poses, one per scan at the scan's stamp.
    pub odom: Vec<OdomSample>,
    /// True when [`RawLog::odom`] was taken from the laser lines.
    pub odom_from_laser: bool,
    /// Messages not converted, counted by topic (bags) or message name (CARMEN).
    pub skipped: BTreeMap<String, usize>,
}

impl RawLog {
    /// Time from the first to the last scan, seconds.
    pub fn duration_s(&self) -> f64 {
        match (self.scans.first(), self.scans.last()) {
            (Some(a), Some(b)) => b.stamp_ns.saturating_sub(a.stamp_ns) as f64 * 1e-9,
            _ => 0.0,
        }
    }
}

/// True when `path` names a ROS bag (by extension, else by the `#ROSBAG` magic).
pub fn is_bag(path: &Path) -> bool {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("bag"))
    {
        return true;
    }
    let mut magic = [0u8; 8];
    std::fs::File::open(path)
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut magic))
        .is_ok()
        && magic.starts_with(b"#ROSBAG")
}

/// Reads a ROS 1 bag or a CARMEN log (`.clf`, `.log`, `.gz`).
pub fn load_raw_log(path: impl AsRef<Path>) -> anyhow::Result<RawLog> {
    let path = path.as_ref();
    if is_bag(path) {
        let log = read_bag(path, &BagReadOptions::default())
            .with_context(|| format!("reading bag {}", path.display()))?;
        Ok(RawLog {
            path: path.to_path_buf(),
            format: LogFormat::Bag,
            scans: log.scans,
            odom: log.odom,
            odom_from_laser: false,
            skipped: log.skipped,
        })
    } else {
        let log = read_carmen(path, CarmenParams::default())
            .with_context(|| format!("reading CARMEN log {}", path.display()))?;
        Ok(carmen_to_raw(path, log))
    }
}

/// A CARMEN log as a [`RawLog`] (odometry from the laser lines when the log
/// has no `ODOM` lines).
pub fn carmen_to_raw(path: &Path, log: CarmenLog) -> RawLog {
    let odom_from_laser = log.odom.is_empty();
    let odom = if odom_from_laser {
        log.lasers
            .iter()
            .enumerate()
            .map(|(i, l)| OdomSample {
                seq: i as u64,
                stamp_ns: l.scan.stamp_ns,
                pose: l.odom_pose,
                linear: 0.0,
                angular: 0.0,
            })
            .collect()
    } else {
        log.odom.iter().map(|o| o.sample).collect()
    };
    RawLog {
        path: path.to_path_buf(),
        format: LogFormat::Carmen,
        scans: log.lasers.into_iter().map(|l| l.scan).collect(),
        odom,
        odom_from_laser,
        skipped: log.skipped,
    }
}

/// The odometry trajectory over the scans `range` of `log`, carried into the
/// map frame so that it starts at `initial` (only relative motion is kept:
/// the odometry frame is not the map frame). One pose per odometry sample
/// from the last sample at or before the first scan to the last sample at or
/// before the last scan.
pub fn odometry_trajectory(
    log: &RawLog,
    range: std::ops::Range<usize>,
    initial: Pose2,
) -> Vec<(u64, Pose2)> {
    let Some(first) = log.scans.get(range.start) else {
        return Vec::new();
    };
    let last = &log.scans[range.end.clamp(range.start + 1, log.scans.len()) - 1];
    let (t0, t1) = (first.stamp_ns, last.stamp_ns);
    let start = log
        .odom
        .partition_point(|o| o.stamp_ns <= t0)
        .saturating_sub(1);
    let Some(reference) = log.odom.get(start) else {
        return Vec::new();
    };
    let to_map = initial.compose(reference.pose.inverse());
    log.odom[start..]
        .iter()
        .take_while(|o| o.stamp_ns <= t1)
        .map(|o| (o.stamp_ns.max(t0), to_map.compose(o.pose)))
        .collect()
}
