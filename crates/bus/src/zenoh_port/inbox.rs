//! The two halves every Zenoh port is made of: a publisher with the
//! service's size limit, and a subscriber whose samples wait in a bounded
//! ring (the oldest is dropped when it is full, as iceoryx2's safe
//! overflow does; a full queue never blocks Zenoh's own threads).

use std::time::{Duration, Instant};

use zenoh::Wait;
use zenoh::handlers::{RingChannel, RingChannelHandler};
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::{Locality, Sample};

use crate::error::{OpenError, RecvError, SendError};

/// Sending half: one publisher, messages up to `max_len` bytes.
#[derive(Debug)]
pub(crate) struct Outbox {
    publisher: Publisher<'static>,
    max_len: usize,
}

impl Outbox {
    /// Declares a publisher on `key` (express: not batched, for latency;
    /// congestion: drop; remote subscribers only).
    pub(crate) fn open(
        session: &zenoh::Session,
        key: String,
        max_len: usize,
    ) -> Result<Self, OpenError> {
        let publisher = session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Drop)
            .express(true)
            .allowed_destination(Locality::Remote)
            .wait()
            .map_err(|e| OpenError::Zenoh {
                what: format!("declare a publisher on {key}"),
                reason: e.to_string(),
            })?;
        Ok(Self { publisher, max_len })
    }

    /// Largest payload (bytes).
    pub(crate) fn max_len(&self) -> usize {
        self.max_len
    }

    /// Publishes `bytes` as one sample.
    pub(crate) fn send(&self, bytes: &[u8]) -> Result<(), SendError> {
        if bytes.len() > self.max_len {
            return Err(SendError::TooLarge {
                len: bytes.len(),
                max: self.max_len,
            });
        }
        self.publisher
            .put(bytes.to_vec())
            .wait()
            .map_err(|e| SendError::Publish(e.to_string()))
    }
}

/// Receiving half: one subscriber (its key may be a wildcard) and a ring
/// of `capacity` samples.
#[derive(Debug)]
pub(crate) struct Inbox {
    subscriber: Subscriber<RingChannelHandler<Sample>>,
}

impl Inbox {
    /// Declares a subscriber on `key`.
    pub(crate) fn open(
        session: &zenoh::Session,
        key: String,
        capacity: usize,
    ) -> Result<Self, OpenError> {
        let subscriber = session
            .declare_subscriber(key.clone())
            .with(RingChannel::new(capacity.max(1)))
            .wait()
            .map_err(|e| OpenError::Zenoh {
                what: format!("declare a subscriber on {key}"),
                reason: e.to_string(),
            })?;
        Ok(Self { subscriber })
    }

    /// Offers samples to `accept` (key expression, payload) until it
    /// returns `Some`, blocking on the ring while it is empty; `None` once
    /// `timeout` has passed.
    pub(crate) fn recv_with<T>(
        &self,
        timeout: Duration,
        mut accept: impl FnMut(&str, &[u8]) -> Option<T>,
    ) -> Result<Option<T>, RecvError> {
        let deadline = Instant::now().checked_add(timeout);
        loop {
            let sample = match deadline {
                Some(d) => self.subscriber.recv_deadline(d),
                None => self.subscriber.recv().map(Some),
            }
            .map_err(|e| RecvError::Receive(e.to_string()))?;
            let Some(sample) = sample else {
                return Ok(None);
            };
            let payload = sample.payload().to_bytes();
            if let Some(v) = accept(sample.key_expr().as_str(), &payload) {
                return Ok(Some(v));
            }
        }
    }
}
