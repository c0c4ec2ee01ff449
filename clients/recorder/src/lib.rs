//! Recording and replay of an mfnav stack's topics in MCAP files.
//!
//! [`record`] subscribes to the stack's topics (as any third-party process
//! would: it never slows a publisher, a full buffer drops its oldest sample)
//! and writes one MCAP file (zstd chunks by default) with:
//!
//! - the **scene**, on viewer channels: what `mfnav view` shows live, from
//!   the same conversion ([`mfnav_scene`]): the map as a `foxglove.Grid` (with
//!   `--map`), the scan, the frame tree `map -> odom -> base_link -> laser`
//!   on `/tf` and `/tf_static`, the pose and its covariance, the particles
//!   (downsampled), the waypoints with their ellipses and walls, the paths,
//!   in Foxglove's protobuf schemas; odometry, commands and status in
//!   mfnav's own JSON schemas;
//! - a **raw channel** `/raw/<topic>` per topic, the message's exact wire
//!   bytes (message encoding `mfnav-raw`, schema named by the versioned type
//!   name, whose data is the type's layout from `mfnav types --json`), so
//!   that replay is lossless;
//! - a metadata record `mfnav` (recorder version, namespace, wire types,
//!   map and waypoint files, the user's `--meta KEY=VALUE`: seed,
//!   descriptor...) and the map and waypoint files as attachments.
//!
//! The log time of a message is its stamp (a simulated run plays back at
//! simulated time; `--log-time wall` for the recorder's clock); publish
//! time is always the stamp.
//!
//! [`replay`] publishes the raw channels of a recording back into a
//! namespace, with their original sequence numbers, at the recorded speed,
//! faster (`--speed`), as fast as possible (`--fast`), or in lockstep
//! (`--lockstep`: after each scan it waits for the pose that answers it, so
//! an estimator re-run on a recording produces the same poses as live).
//!
//! Replay paces by log time. Pacing waits on iceoryx2 wait-set timers;
//! nothing sleeps or polls.
//!
//! The `mfnav record` / `mfnav replay` commands call [`record`] and [`replay`]
//! with their [`RecordArgs`] / [`ReplayArgs`].

#![forbid(unsafe_code)]

mod encode;
mod record;
mod replay;

pub use encode::{RAW_ENCODING, RAW_SCHEMA_ENCODING, raw_topic};
pub use record::{
    ChunkCompression, LogTime, RecordArgs, RecordSummary, record, record_with_summary, run_from,
};
pub use replay::{
    RecordingCheck, ReplayArgs, ReplaySummary, check_recording, replay, replay_with_summary,
};

/// Parses a comma-separated topic list (empty: all topics).
pub(crate) fn parse_topics(names: &[String]) -> anyhow::Result<Vec<ipc_types::Topic>> {
    if names.is_empty() {
        return Ok(ipc_types::Topic::ALL.to_vec());
    }
    names
        .iter()
        .map(|n| {
            ipc_types::Topic::parse(n.trim()).ok_or_else(|| {
                anyhow::anyhow!(
                    "unknown topic {n:?}; known: {}",
                    ipc_types::Topic::ALL
                        .iter()
                        .map(|t| t.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })
        })
        .collect()
}
