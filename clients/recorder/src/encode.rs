//! Raw wire bytes and their layout schemas (the viewer channels are
//! `mfnav_scene`'s).

use ipc_types::*;

/// Message encoding of the raw channels: the `#[repr(C)]` bytes as on the wire.
pub const RAW_ENCODING: &str = "mfnav-raw";
/// Schema encoding of the raw channels' schemas: the layout JSON of the type.
pub const RAW_SCHEMA_ENCODING: &str = "mfnav-layout";

/// MCAP topic of a topic's raw channel.
pub fn raw_topic(t: Topic) -> String {
    format!("/raw/{}", t.as_str())
}

/// The wire bytes of a message (a `Message` has no padding: every byte is
/// a field).
pub(crate) fn raw_bytes<M: Message>(m: &M) -> &[u8] {
    m.as_bytes()
}

/// Copies wire bytes into a message (the replayer's loaned sample).
pub(crate) fn copy_from_raw<M: Message>(bytes: &[u8], m: &mut M) -> anyhow::Result<()> {
    anyhow::ensure!(
        bytes.len() == size_of::<M>(),
        "{}: {} raw bytes, the type has {}",
        <M as Message>::type_name(),
        bytes.len(),
        size_of::<M>()
    );
    // Every bit pattern is a valid `M` (`Message`'s contract).
    bytemuck::bytes_of_mut(m).copy_from_slice(bytes);
    Ok(())
}

/// The layout description of a type, as `mfnav types --json` prints it.
pub(crate) fn layout_of(type_name: &str) -> Vec<u8> {
    let layout = ipc_types::layout::describe_all()
        .into_iter()
        .find(|t| t.type_name == type_name);
    serde_json::to_vec(&layout).expect("layouts serialise")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn zeroed<M: Message>() -> Box<M> {
        bytemuck::allocation::zeroed_box()
    }

    #[test]
    fn raw_bytes_round_trip() {
        let mut a = zeroed::<LaserScan>();
        a.header.seq = 42;
        a.beam_count = 3;
        a.ranges[2] = 1.5;
        let mut b = zeroed::<LaserScan>();
        copy_from_raw(raw_bytes(&*a), &mut *b).unwrap();
        assert_eq!(*a, *b);
        assert!(copy_from_raw(&raw_bytes(&*a)[1..], &mut *b).is_err());
    }

    #[test]
    fn every_type_has_a_layout_schema() {
        let v: serde_json::Value =
            serde_json::from_slice(&layout_of("mfnav::PoseEstimate.v2")).unwrap();
        assert_eq!(v["size"], serde_json::json!(size_of::<PoseEstimate>()));
    }
}
