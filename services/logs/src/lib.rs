//! Recorded robot logs for mfnav: readers, the benchmark metric and maps.

pub mod bag;
pub mod bag_log;
pub mod carmen;
pub mod mapping;
pub mod relations;
pub mod rosmsg;
