//! Topic names, the namespace that prefixes them, and their buffer settings.

use serde::Serialize;

/// The namespace used when none is configured.
pub const DEFAULT_NAMESPACE: &str = "mfnav";

/// Every stream of the stack. The service name is `<namespace>/<topic>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Topic {
    /// Laser scans from a LIDAR driver.
    Scan,
    /// Wheel/gyro odometry from the base driver.
    Odom,
    /// GNSS fixes, already projected into the map frame.
    Gnss,
    /// The estimator's fused self-position.
    Pose,
    /// The estimator's corrected waypoints.
    Waypoints,
    /// Particle sets, for viewers.
    Particles,
    /// Velocity commands from the navigator.
    CmdVel,
    /// The navigator's state.
    NavStatus,
    /// True pose, where known (simulation, logs with ground truth).
    GroundTruth,
}

/// Buffer and port limits of one service.
///
/// Every process opens a service with the same settings (they come from the
/// message type), so whichever process comes first creates it compatibly for
/// all. Safe overflow is always on: a full subscriber buffer drops its oldest
/// sample, so a slow or stopped subscriber can never block a publisher.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Qos {
    /// Samples a subscriber can hold before the oldest is overwritten.
    pub subscriber_buffer: usize,
    /// The service's largest subscriber buffer: what a recorder, which must
    /// keep every sample, asks for (a lockstep stack runs tens of times
    /// faster than realtime, so 16 scans are about 16 ms of its run, and a
    /// recorder kept off a loaded CPU that long lost one). Ordinary
    /// subscribers take `subscriber_buffer`.
    pub max_subscriber_buffer: usize,
    /// Samples delivered to a subscriber that connects late.
    pub history: usize,
    /// Publishers allowed at once.
    pub max_publishers: usize,
    /// Subscribers allowed at once.
    pub max_subscribers: usize,
}

impl Topic {
    /// All topics, in pipeline order.
    pub const ALL: [Topic; 9] = [
        Topic::Scan,
        Topic::Odom,
        Topic::Gnss,
        Topic::GroundTruth,
        Topic::Pose,
        Topic::Waypoints,
        Topic::Particles,
        Topic::CmdVel,
        Topic::NavStatus,
    ];

    /// The topic's name, the last part of its service name.
    pub fn as_str(self) -> &'static str {
        match self {
            Topic::Scan => "scan",
            Topic::Odom => "odom",
            Topic::Gnss => "gnss",
            Topic::Pose => "pose",
            Topic::Waypoints => "waypoints",
            Topic::Particles => "particles",
            Topic::CmdVel => "cmd_vel",
            Topic::NavStatus => "nav_status",
            Topic::GroundTruth => "ground_truth",
        }
    }

    /// Parses a topic name as written in descriptors and on the command line.
    pub fn parse(name: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| t.as_str() == name)
    }

    /// The buffer settings of the topic's service.
    pub fn qos(self) -> Qos {
        match self {
            // Odometry comes at 50 Hz or more and is integrated in order:
            // keep a deeper buffer so a busy estimator loses none of it.
            Topic::Odom => Qos {
                subscriber_buffer: 64,
                max_subscriber_buffer: 128,
                history: 0,
                max_publishers: 2,
                max_subscribers: 8,
            },
            // Particle clouds are large (hundreds of KiB); viewers only
            // want the newest.
            Topic::Particles => Qos {
                subscriber_buffer: 2,
                max_subscriber_buffer: 2,
                history: 1,
                max_publishers: 2,
                max_subscribers: 8,
            },
            // The status changes rarely; late joiners get the last one.
            Topic::NavStatus => Qos {
                subscriber_buffer: 8,
                max_subscriber_buffer: 8,
                history: 1,
                max_publishers: 2,
                max_subscribers: 8,
            },
            // A restarted estimator re-initialises from the last pose it
            // published: keep one sample of history. The waypoint states are
            // published with every pose, so a reader of both gets the same
            // slack on each (with a shallower waypoint buffer, a reader that
            // falls a few cycles behind kept every pose but lost waypoints);
            // late joiners get the last one.
            Topic::Pose | Topic::Waypoints => Qos {
                subscriber_buffer: 16,
                max_subscriber_buffer: 64,
                history: 1,
                max_publishers: 2,
                max_subscribers: 8,
            },
            Topic::Scan | Topic::Gnss | Topic::CmdVel | Topic::GroundTruth => Qos {
                subscriber_buffer: 16,
                max_subscriber_buffer: 64,
                history: 0,
                max_publishers: 2,
                max_subscribers: 8,
            },
        }
    }
}

impl std::fmt::Display for Topic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Why a namespace is not usable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NamespaceError {
    /// The namespace is empty.
    #[error("the namespace is empty")]
    Empty,
    /// The namespace is too long for an iceoryx2 service name.
    #[error("namespace {0:?} is longer than 200 characters")]
    TooLong(String),
    /// The namespace has a character outside `[A-Za-z0-9_.-]` (and `/` between parts).
    #[error("namespace {0:?} may only use letters, digits, '_', '-', '.' and '/' between parts")]
    BadCharacter(String),
}

/// Checks that `ns` can prefix service names.
pub fn validate_namespace(ns: &str) -> Result<(), NamespaceError> {
    if ns.is_empty() {
        return Err(NamespaceError::Empty);
    }
    if ns.len() > 200 {
        return Err(NamespaceError::TooLong(ns.to_string()));
    }
    let ok_chars = ns
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '/'));
    if !ok_chars || ns.starts_with('/') || ns.ends_with('/') || ns.contains("//") {
        return Err(NamespaceError::BadCharacter(ns.to_string()));
    }
    Ok(())
}

/// The iceoryx2 service name of `topic` in `namespace`: `<namespace>/<topic>`.
pub fn service_name(namespace: &str, topic: Topic) -> String {
    format!("{namespace}/{}", topic.as_str())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topic_names_round_trip() {
        for t in Topic::ALL {
            assert_eq!(Topic::parse(t.as_str()), Some(t));
        }
        assert_eq!(service_name("mfnav", Topic::CmdVel), "mfnav/cmd_vel");
    }

    #[test]
    fn namespaces_are_checked() {
        assert!(validate_namespace("mfnav").is_ok());
        assert!(validate_namespace("test-1/run.2").is_ok());
        assert_eq!(validate_namespace(""), Err(NamespaceError::Empty));
        assert!(validate_namespace("a b").is_err());
        assert!(validate_namespace("/abs").is_err());
        assert!(validate_namespace("a//b").is_err());
    }
}
