//! One error enum per operation family: opening ports, sending, receiving.
//! Variants carry the transport's error text (iceoryx2's errors are enums
//! without payload, Zenoh's are boxed; the text names the cause).

use crate::mission::MissionError;
use crate::wire::EncodeError;

/// Why a node, service or port could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The mission id is invalid.
    #[error(transparent)]
    Mission(#[from] MissionError),
    /// The [`crate::ServiceSettings`] are inconsistent (the reason).
    #[error("invalid service settings: {0}")]
    Settings(String),
    /// The doorbell file of a service could not be opened or mapped
    /// ([`crate::doorbell`]).
    #[error("doorbell {path}: {reason}")]
    Doorbell {
        /// Its shared-memory name.
        path: String,
        /// What failed.
        reason: String,
    },
    /// A name (node, service) was rejected by iceoryx2.
    #[error("invalid iceoryx2 name {name:?}: {reason}")]
    Name {
        /// The offending name.
        name: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// The iceoryx2 node could not be created.
    #[error("cannot create node {name:?}: {reason}")]
    Node {
        /// Node name.
        name: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// A service could not be opened or created (e.g. created by another
    /// process with smaller limits: every process must use the same
    /// settings).
    #[error("cannot open service {service:?}: {reason}")]
    Service {
        /// Service name.
        service: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// A port (publisher, subscriber, notifier, listener) could not be
    /// created, e.g. because the service's port limit is reached.
    #[error("cannot create {port} on {service:?}: {reason}")]
    Port {
        /// Which port kind.
        port: &'static str,
        /// Service name.
        service: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// The WaitSet could not be created.
    #[error("cannot create waitset: {0}")]
    WaitSet(String),
    /// The transport is not built into this binary (a cargo feature).
    #[error(
        "the {0} transport is not built into this binary; rebuild with --features swarm-tests/zenoh (workspace) or --features zenoh (one binary)"
    )]
    Unavailable(crate::transport::Transport),
    /// The Zenoh configuration (file or endpoints) was rejected.
    #[error("zenoh configuration: {0}")]
    ZenohConfig(String),
    /// A Zenoh session, publisher, subscriber or token could not be
    /// declared (Zenoh's reason).
    #[error("zenoh: cannot {what}: {reason}")]
    Zenoh {
        /// What was being opened.
        what: String,
        /// Zenoh's reason.
        reason: String,
    },
}

impl OpenError {
    /// `map_err` for an iceoryx2 service named `service`.
    pub(crate) fn service<E: std::fmt::Display>(service: &str) -> impl FnOnce(E) -> Self {
        let service = service.to_string();
        move |e| Self::Service {
            service,
            reason: e.to_string(),
        }
    }

    /// `map_err` for an iceoryx2 port of kind `port` on `service`.
    pub(crate) fn port<E: std::fmt::Display>(
        port: &'static str,
        service: &str,
    ) -> impl FnOnce(E) -> Self {
        let service = service.to_string();
        move |e| Self::Port {
            port,
            service,
            reason: e.to_string(),
        }
    }
}

/// Why a message could not be sent.
#[derive(Debug, thiserror::Error)]
pub enum SendError {
    /// The message could not be encoded.
    #[error(transparent)]
    Encode(#[from] EncodeError),
    /// The encoded message is longer than the service's slice limit.
    #[error("message of {len} bytes exceeds the service limit of {max} bytes")]
    TooLarge {
        /// Encoded length (bytes).
        len: usize,
        /// The publisher's `initial_max_slice_len` (bytes).
        max: usize,
    },
    /// No shared-memory sample could be loaned (iceoryx2's reason).
    #[error("cannot loan a sample: {0}")]
    Loan(String),
    /// The sample could not be delivered (iceoryx2's reason).
    #[error("cannot deliver the sample: {0}")]
    Deliver(String),
    /// The wake-up event could not be sent (iceoryx2's reason).
    #[error("cannot notify listeners: {0}")]
    Notify(String),
    /// Zenoh refused the publication (its reason).
    #[error("cannot publish: {0}")]
    Publish(String),
}

/// Why receiving failed (a malformed message is never an error: it is
/// dropped and counted).
#[derive(Debug, thiserror::Error)]
pub enum RecvError {
    /// Taking a sample from a subscriber failed (iceoryx2's reason).
    #[error("cannot receive a sample: {0}")]
    Receive(String),
    /// Waiting for the wake-up event failed (iceoryx2's reason).
    #[error("cannot wait for events: {0}")]
    Wait(String),
}
