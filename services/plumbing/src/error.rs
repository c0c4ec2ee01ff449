//! Errors of the plumbing, each naming the service it is about.

/// What went wrong while opening or using a port.
#[derive(Debug, thiserror::Error)]
pub enum PlumbingError {
    /// The namespace cannot prefix service names.
    #[error(transparent)]
    Namespace(#[from] ipc_types::NamespaceError),
    /// The iceoryx2 configuration file named by the environment could not
    /// be used.
    #[error("{0}")]
    Config(String),
    /// The iceoryx2 node could not be created.
    #[error("cannot create the iceoryx2 node {node:?}: {reason}")]
    Node {
        /// Node name.
        node: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// The service exists with another payload type.
    #[error(
        "service {service:?} carries {existing:?} but this process expects {expected:?}; \
         the two were built against different message layouts"
    )]
    IncompatibleType {
        /// Service name.
        service: String,
        /// Type name this process uses.
        expected: &'static str,
        /// Type name the service was created with.
        existing: String,
    },
    /// Any other failure to open a service or create a port.
    #[error("cannot open {what} of service {service:?}: {reason}")]
    Open {
        /// Service name.
        service: String,
        /// Which part failed (publish-subscribe service, event service, publisher, ...).
        what: &'static str,
        /// iceoryx2's reason.
        reason: String,
    },
    /// Sending or notifying failed.
    #[error("cannot publish on {service:?}: {reason}")]
    Send {
        /// Service name.
        service: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// Receiving failed.
    #[error("cannot receive from {service:?}: {reason}")]
    Receive {
        /// Service name.
        service: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// Another live process holds the namespace in this role.
    #[error(
        "namespace {namespace:?} is already run by {role} process {pid}; stop it or use another --namespace"
    )]
    Owned {
        /// The namespace.
        namespace: String,
        /// The role (for example `mfnav-up`).
        role: String,
        /// The process that holds it.
        pid: u32,
    },
    /// The wait set failed.
    #[error("wait set failure: {0}")]
    Wait(String),
}
