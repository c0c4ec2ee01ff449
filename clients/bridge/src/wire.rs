//! What travels over Zenoh: the key expression of a topic and the type tag
//! that goes with every sample.
//!
//! The payload is the message's bytes exactly as they are in shared memory
//! (`Message::as_bytes`): a receiver on the same architecture reads them
//! back without decoding, and `mfnav_client`'s mirrors (Python) read them as
//! they read shared memory. Since both ends trust that layout, every sample
//! carries in its Zenoh attachment a tag with the versioned type name, the
//! size and a fingerprint of the field layout; a receiver built against
//! another layout refuses the sample and names both tags.

use ipc_types::layout::{TypeLayout, describe_all};
use ipc_types::{Message, Topic};

/// The first part of every key expression of the project.
pub const KEY_ROOT: &str = "mfnav";

/// The Zenoh key expression of `topic` in `namespace`: `mfnav/<namespace>/<topic>`
/// (a namespace with `/` gives more key chunks, which Zenoh allows).
pub fn key_expr(namespace: &str, topic: Topic) -> String {
    format!("{KEY_ROOT}/{namespace}/{}", topic.as_str())
}

/// The identity of a message layout: versioned type name, size in bytes and
/// a fingerprint of the field layout (nested structs included).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TypeTag {
    /// The versioned type name (`mfnav::PoseEstimate.v2`).
    pub type_name: String,
    /// `size_of` the message, bytes: the payload length.
    pub size: usize,
    /// FNV-1a (64 bit) of every field's name, offset, size, element type and
    /// count, recursively through nested structs.
    pub layout: u64,
}

/// Why a sample's tag is not the receiver's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TagError {
    /// The sample carries no attachment (not sent by an mfnav bridge).
    #[error("no type tag (not sent by an mfnav bridge?); this end expects {expected}")]
    Missing {
        /// This end's tag, as text.
        expected: String,
    },
    /// The attachment is not a tag.
    #[error("unreadable type tag {found:?}; this end expects {expected}")]
    Unreadable {
        /// The attachment, lossily as text.
        found: String,
        /// This end's tag, as text.
        expected: String,
    },
    /// The tag names another type or layout.
    #[error(
        "the sender has {remote}, this end {local}: the two were built against different message layouts"
    )]
    Mismatch {
        /// The sender's tag, as text.
        remote: String,
        /// This end's tag, as text.
        local: String,
    },
    /// The payload is not as long as the tag says.
    #[error("the payload has {found} bytes, {type_name} has {expected}")]
    Length {
        /// The type of the tag.
        type_name: String,
        /// Bytes received.
        found: usize,
        /// Bytes of the type.
        expected: usize,
    },
}

impl TypeTag {
    /// The tag of message type `M`.
    pub fn of<M: Message>() -> Self {
        let layouts = describe_all();
        let name = <M as Message>::type_name();
        let mut hash = Fnv1a::new();
        let root = layouts
            .iter()
            .find(|l| l.type_name == name)
            .expect("every message type is described in ipc_types::layout");
        hash_layout(root, &layouts, &mut hash);
        Self {
            type_name: name.to_string(),
            size: core::mem::size_of::<M>(),
            layout: hash.finish(),
        }
    }

    /// The tag as sent: `<type name>;<size>;<fingerprint, 16 hex digits>`.
    pub fn encode(&self) -> String {
        format!("{};{};{:016x}", self.type_name, self.size, self.layout)
    }

    /// Reads a tag written by [`TypeTag::encode`].
    pub fn decode(text: &str) -> Option<Self> {
        let mut parts = text.split(';');
        let type_name = parts.next()?.to_string();
        let size = parts.next()?.parse().ok()?;
        let layout = u64::from_str_radix(parts.next()?, 16).ok()?;
        if parts.next().is_some() || type_name.is_empty() {
            return None;
        }
        Some(Self {
            type_name,
            size,
            layout,
        })
    }

    /// Checks a received sample (its attachment and payload length) against
    /// this, the receiver's, tag.
    pub fn check(&self, attachment: Option<&[u8]>, payload_len: usize) -> Result<(), TagError> {
        let expected = self.encode();
        let Some(bytes) = attachment else {
            return Err(TagError::Missing { expected });
        };
        let text = String::from_utf8_lossy(bytes);
        let Some(remote) = TypeTag::decode(&text) else {
            return Err(TagError::Unreadable {
                found: text.into_owned(),
                expected,
            });
        };
        if &remote != self {
            return Err(TagError::Mismatch {
                remote: remote.to_string(),
                local: self.to_string(),
            });
        }
        if payload_len != self.size {
            return Err(TagError::Length {
                type_name: self.type_name.clone(),
                found: payload_len,
                expected: self.size,
            });
        }
        Ok(())
    }
}

impl std::fmt::Display for TypeTag {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} ({} bytes, layout {:016x})",
            self.type_name, self.size, self.layout
        )
    }
}

fn hash_layout(layout: &TypeLayout, all: &[TypeLayout], hash: &mut Fnv1a) {
    hash.write(layout.type_name.as_bytes());
    hash.write(&(layout.size as u64).to_le_bytes());
    hash.write(&(layout.align as u64).to_le_bytes());
    for f in &layout.fields {
        hash.write(f.name.as_bytes());
        for n in [f.offset, f.size, f.count] {
            hash.write(&(n as u64).to_le_bytes());
        }
        hash.write(f.element_type.as_bytes());
        if let Some(nested) = all.iter().find(|l| l.name == f.element_type) {
            hash_layout(nested, all, hash);
        }
    }
}

/// 64-bit FNV-1a (Fowler, Noll, Vo; the parameters of
/// <http://www.isthe.com/chongo/tech/comp/fnv/>): small, stable across
/// builds and platforms, enough to tell two layouts apart (not a defence
/// against a forged tag).
struct Fnv1a(u64);

impl Fnv1a {
    fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= u64::from(*b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        // A separator, so that ("ab", "c") and ("a", "bc") differ.
        self.0 ^= 0xff;
        self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::{LaserScan, ParticleCloud, PoseEstimate, with_message_type};

    #[test]
    fn keys_follow_the_namespace_and_topic() {
        assert_eq!(key_expr("mfnav", Topic::Pose), "mfnav/mfnav/pose");
        assert_eq!(
            key_expr("robot1/a", Topic::CmdVel),
            "mfnav/robot1/a/cmd_vel"
        );
    }

    #[test]
    fn a_tag_round_trips_and_every_topic_has_its_own() {
        let mut seen = std::collections::HashSet::new();
        for t in Topic::ALL {
            let tag = with_message_type!(t, M => TypeTag::of::<M>());
            assert_eq!(TypeTag::decode(&tag.encode()), Some(tag.clone()));
            assert!(
                seen.insert(tag.layout),
                "{t}: fingerprint shared with another type"
            );
        }
        let scan = TypeTag::of::<LaserScan>();
        assert_eq!(scan.size, core::mem::size_of::<LaserScan>());
        assert!(
            scan.check(Some(scan.encode().as_bytes()), scan.size)
                .is_ok()
        );
    }

    #[test]
    fn another_layout_is_refused_naming_both() {
        let pose = TypeTag::of::<PoseEstimate>();
        let mut older = pose.clone();
        older.type_name = "mfnav::PoseEstimate.v1".into();
        older.layout ^= 1;
        let e = pose
            .check(Some(older.encode().as_bytes()), pose.size)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("PoseEstimate.v1") && e.contains("PoseEstimate.v2"),
            "{e}"
        );
        // Same name, another field layout (a change without a version bump).
        let mut moved = pose.clone();
        moved.layout = moved.layout.wrapping_add(7);
        assert!(matches!(
            pose.check(Some(moved.encode().as_bytes()), pose.size),
            Err(TagError::Mismatch { .. })
        ));
        assert!(matches!(
            pose.check(None, pose.size),
            Err(TagError::Missing { .. })
        ));
        assert!(matches!(
            pose.check(Some(b"garbage"), pose.size),
            Err(TagError::Unreadable { .. })
        ));
        let e = pose
            .check(Some(pose.encode().as_bytes()), pose.size - 8)
            .unwrap_err();
        assert!(matches!(e, TagError::Length { found: 144, .. }), "{e}");
        let cloud = TypeTag::of::<ParticleCloud>();
        assert!(
            pose.check(Some(cloud.encode().as_bytes()), cloud.size)
                .is_err()
        );
    }
}
