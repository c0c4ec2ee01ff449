//! Raw logs as scans plus odometry, whatever the container.

use mfnav_geom::Pose2;

pub use mfnav_logs::raw::{LoadError, LogFormat, RawLog, carmen_to_raw, is_bag, load_raw_log};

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
