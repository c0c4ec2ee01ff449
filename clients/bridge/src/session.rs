//! The Zenoh session of a bridge, from its descriptor's `[zenoh]` settings.

use crate::config::ZenohSettings;
use anyhow::Context as _;

/// The Zenoh configuration the settings describe: Zenoh's defaults (or the
/// named JSON5 file) with mode, endpoints, scouting and shared memory laid
/// over them. Congested links drop instead of blocking (see
/// [`crate::outbound`]).
pub fn zenoh_config(s: &ZenohSettings) -> anyhow::Result<zenoh::Config> {
    let mut c = match &s.config {
        Some(path) => zenoh::Config::from_file(path)
            .map_err(|e| anyhow::anyhow!("{}: not a Zenoh configuration: {e}", path.display()))?,
        None => zenoh::Config::default(),
    };
    let mut set = |key: &str, value: String| {
        c.insert_json5(key, &value)
            .map_err(|e| anyhow::anyhow!("zenoh setting {key} = {value}: {e}"))
    };
    set("mode", json(&s.mode.as_str()))?;
    if !s.listen.is_empty() {
        set("listen/endpoints", json(&s.listen))?;
    }
    if !s.connect.is_empty() {
        set("connect/endpoints", json(&s.connect))?;
    }
    if let Some(on) = s.multicast_scouting {
        set("scouting/multicast/enabled", json(&on))?;
    }
    set("transport/shared_memory/enabled", json(&s.shared_memory))?;
    Ok(c)
}

/// Opens the session.
pub fn open(s: &ZenohSettings) -> anyhow::Result<zenoh::Session> {
    use zenoh::Wait as _;
    let config = zenoh_config(s)?;
    zenoh::open(config)
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| {
            format!(
                "cannot open the Zenoh session (mode {}, listen {:?}, connect {:?})",
                s.mode.as_str(),
                s.listen,
                s.connect
            )
        })
}

/// A value as JSON (JSON5's subset) for `insert_json5`.
fn json<T: serde::Serialize + ?Sized>(v: &T) -> String {
    serde_json::to_string(v).expect("plain values serialise")
}
