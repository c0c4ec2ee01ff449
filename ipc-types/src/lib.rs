//! Every message that crosses an mfnav process boundary, and the names of
//! the services that carry them.
//!
//! Each message is a `#[repr(C)]` plain-old-data struct that iceoryx2 can
//! place in shared memory as is (`ZeroCopySend`): fixed-capacity arrays with a
//! count field, no pointers, no `Vec`, no `String`. Every type carries an
//! explicit, versioned type name (`mfnav::LaserScan.v1`) that iceoryx2 checks
//! when a port opens a service, so a process built against another layout is
//! refused instead of reading garbage.
//!
//! Units and frames follow ROS REP-103 and REP-105 (metres, radians, seconds;
//! x forward, y left, yaw counter-clockwise; poses of `base_link` in `map` or
//! `odom`), and the fields mirror the ROS messages a robotics user knows
//! (`sensor_msgs/LaserScan`, `nav_msgs/Odometry`,
//! `geometry_msgs/PoseWithCovarianceStamped`, `geometry_msgs/Twist`).
//!
//! A receiver must call [`Message::validate`] before using a sample: a count
//! above capacity, a NaN pose or a non-finite covariance is a typed
//! [`ValidationError`], never an out-of-bounds index.
//!
//! The layout is a contract with other languages. [`layout::describe_all`]
//! gives a machine-readable description of every type (`mfnav types --json`),
//! tests pin it against `ipc-types/layout.json`, and other-language mirrors are
//! tested against the same description. A layout change is a protocol change:
//! bump the version in the type name.

pub mod layout;
mod messages;
mod topics;
mod validate;

pub use messages::*;
pub use topics::{DEFAULT_NAMESPACE, NamespaceError, Qos, Topic, service_name, validate_namespace};
pub use validate::ValidationError;

/// A message type that travels over an mfnav service.
///
/// # Safety
///
/// Implementors must be `#[repr(C)]` structs made only of integers, floats and
/// arrays or structs of them, so that the all-zero bit pattern is a valid
/// value. The plumbing relies on this to initialise large samples in place in
/// shared memory instead of building them on the stack.
pub unsafe trait Message:
    iceoryx2::prelude::ZeroCopySend + core::fmt::Debug + 'static
{
    /// The topic this type is published on.
    const TOPIC: Topic;

    /// Checks that the sample can be used safely (counts within capacity,
    /// finite poses and covariances, known enum values).
    fn validate(&self) -> Result<(), ValidationError>;

    /// The common header (sequence number and stamp).
    fn header(&self) -> &Header;

    /// The common header, for the publisher to stamp.
    fn header_mut(&mut self) -> &mut Header;

    /// The versioned type name iceoryx2 uses to check compatibility.
    fn type_name() -> &'static str {
        // SAFETY: `type_name` of the ZeroCopySend derive only returns a string literal.
        unsafe { <Self as iceoryx2::prelude::ZeroCopySend>::type_name() }
    }
}
