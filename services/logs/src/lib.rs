//! Recorded robot logs for mfnav: readers, the benchmark metric, and maps.
//!
//! This is the pure part of the log tooling (issue 10): no shared memory, no
//! clock, no threads. The replay driver, `mfnav map build` and
//! `mfnav eval-log` are thin layers over it, and tests use it directly.
//!
//! - [`bag`]: the ROS 1 bag container, format 2.0 (bag header, chunks with
//!   `none`, `bz2` or `lz4` compression, connections, message data, index
//!   data, chunk info), [`bag::Bag`]; and [`bag_log::read_bag`], which turns
//!   `sensor_msgs/LaserScan` and `nav_msgs/Odometry` messages into
//!   [`mfnav_geom::Scan`] and [`mfnav_geom::OdomSample`] (stamps from the
//!   message headers, odometry yaw from the quaternion, laser mount from
//!   `/tf_static`) and counts everything else by topic.
//! - [`rosmsg`]: ROS 1 serialization of those messages.
//! - [`carmen`]: CARMEN logs (`ODOM`, `FLASER`, `ROBOTLASER1`; comments and
//!   other messages skipped and counted), plain or gzip-compressed.
//! - [`relations`]: the Freiburg benchmark's ground-truth relation files and
//!   its relative pose error metric (Kümmerle et al. 2009).
//! - [`mapping`]: log-odds occupancy grid mapping by ray casting from scans
//!   with known poses, and matching corrected CARMEN scans to raw ones by
//!   their range readings; [`mapping::build_and_save_map`] writes the map
//!   in the map_server format.
//!
//! Every reader checks its input and reports a bad file as an error naming
//! the file and the byte offset (bags) or the line and field (text logs);
//! none panics on bad input.
//!
//! ```no_run
//! use mfnav_logs::bag_log::{BagReadOptions, read_bag};
//! use mfnav_logs::relations::{RelationParams, evaluate_relations, load_relations};
//!
//! let log = read_bag("intel.bag", &BagReadOptions::default())?;
//! let odometry: Vec<_> = log.odom.iter().map(|o| (o.stamp_ns, o.pose)).collect();
//! let relations = load_relations("intel.relations")?;
//! let score = evaluate_relations(&odometry, &relations, &RelationParams::default());
//! println!("dead reckoning: {:.3} m, {:.2} deg", score.trans_mean, score.rot_mean.to_degrees());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Sources of the formats
//!
//! - ROS bag format 2.0: ROS wiki, `Bags/Format/2.0`; the chunk compression
//!   formats are bzip2 streams and LZ4 frames (`roslz4`).
//! - ROS 1 message serialization: ROS wiki, `roscpp/Overview/MessagesSerializationAndAdaptingTypes`,
//!   and the message definitions stored in the bag itself
//!   (`sensor_msgs/LaserScan`, `nav_msgs/Odometry`, `tf2_msgs/TFMessage`).
//! - CARMEN log format: the header comment written by the CARMEN logger
//!   (`carmen/src/logger`), repeated at the top of the Radish `.clf` files.
//! - Relations and metric: R. Kümmerle, B. Steder, C. Dornhege, M. Ruhnke,
//!   G. Grisetti, C. Stachniss, A. Kleiner, "On measuring the accuracy of SLAM
//!   algorithms", Autonomous Robots 27(4), 2009, and its benchmark files.
//!
//! # Crates used, and why not a bag crate
//!
//! The container reader is this crate's own code. The maintained crate on
//! crates.io for it, `rosbag` 0.6.3, was checked and does not serve: it
//! slices its memory map with `index_pos` taken unchecked from the file
//! header, so a truncated bag panics instead of failing; it panics on index
//! records with left-over bytes; its errors carry no byte offset; it
//! memory-maps the file (undefined behaviour if the file changes underneath)
//! and uses `from_utf8_unchecked` on field names; and it pulls in C
//! libraries (`bzip2-sys`, `lz4-sys`). The format is small (six record types),
//! so owning it costs a few hundred lines. Decompression uses pure-Rust
//! crates: `bzip2` 0.6 (on `libbz2-rs-sys`) for bz2 chunks, `lz4_flex` (frame
//! format) for lz4 chunks, and `flate2` for gzip-compressed CARMEN logs.
//! Occupancy grids are `mfnav_world::OccupancyGrid`, written in the
//! map_server format by `mfnav_world::save_map` ([`mapping::build_and_save_map`]).

#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod bag;
pub mod bag_log;
pub mod carmen;
mod events;
pub mod mapping;
pub mod raw;
pub mod relations;
pub mod rosmsg;

pub use events::{LogEvent, merge_events};
