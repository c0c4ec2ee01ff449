//! Recorded robot logs for mfnav: readers, the benchmark metric and maps.

pub mod bag;
pub mod bag_log;
pub mod rosmsg;
pub mod carmen;
pub mod relations;
