//! Scans and odometry of a log interleaved in time, as a replay sends them.

use mfnav_geom::{OdomSample, Scan};

use crate::bag_log::BagLog;
use crate::carmen::CarmenLog;

/// One measurement of a log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LogEvent<'a> {
    /// A laser scan.
    Scan(&'a Scan),
    /// An odometry sample.
    Odom(&'a OdomSample),
}

impl LogEvent<'_> {
    /// The measurement's stamp, nanoseconds.
    pub fn stamp_ns(&self) -> u64 {
        match self {
            LogEvent::Scan(s) => s.stamp_ns,
            LogEvent::Odom(o) => o.stamp_ns,
        }
    }
}

/// Interleaves scans and odometry by stamp (a stable sort: equal stamps keep
/// their input order, odometry before a scan of the same stamp so the scan
/// can be paired with the motion up to it).
pub fn merge_events<'a>(
    scans: impl IntoIterator<Item = &'a Scan>,
    odom: impl IntoIterator<Item = &'a OdomSample>,
) -> Vec<LogEvent<'a>> {
    let mut v: Vec<LogEvent<'a>> = odom.into_iter().map(LogEvent::Odom).collect();
    v.extend(scans.into_iter().map(LogEvent::Scan));
    v.sort_by_key(|e| (e.stamp_ns(), matches!(e, LogEvent::Scan(_))));
    v
}

impl BagLog {
    /// Scans and odometry interleaved by header stamp (see [`merge_events`]).
    pub fn events(&self) -> Vec<LogEvent<'_>> {
        merge_events(&self.scans, &self.odom)
    }
}

impl CarmenLog {
    /// Scans and odometry interleaved by stamp (see [`merge_events`]).
    pub fn events(&self) -> Vec<LogEvent<'_>> {
        merge_events(
            self.lasers.iter().map(|l| &l.scan),
            self.odom.iter().map(|o| &o.sample),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odometry_goes_first_on_equal_stamps() {
        let scans: Vec<Scan> = [5, 10]
            .iter()
            .map(|&t| Scan {
                stamp_ns: t,
                ..Scan::default()
            })
            .collect();
        let odom: Vec<OdomSample> = [0, 5, 7, 12]
            .iter()
            .map(|&t| OdomSample {
                stamp_ns: t,
                ..OdomSample::default()
            })
            .collect();
        let e = merge_events(&scans, &odom);
        let kinds: Vec<(u64, bool)> = e
            .iter()
            .map(|e| (e.stamp_ns(), matches!(e, LogEvent::Scan(_))))
            .collect();
        assert_eq!(
            kinds,
            vec![
                (0, false),
                (5, false),
                (5, true),
                (7, false),
                (10, true),
                (12, false)
            ]
        );
    }
}
