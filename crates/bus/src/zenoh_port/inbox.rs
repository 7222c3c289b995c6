//! The two halves every Zenoh port is made of: a publisher with the
//! service's size limit, and a subscriber whose samples wait in one
//! bounded queue per key expression — per sender, since every sender
//! publishes on a key of its own (`swarm/<id>`, `beacon/<id>`,
//! `cmd/<id>`). As iceoryx2's per-publisher buffers with safe overflow, a
//! full queue drops its own oldest sample, so a flooding sender can evict
//! only its own samples, never another's, and a full queue never blocks
//! Zenoh's threads. Keys beyond the first [`Inbox::open`]`(…, max_keys)`
//! are dropped whole.

use std::collections::{BTreeMap, VecDeque};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use zenoh::Wait;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::Locality;

use crate::error::{OpenError, RecvError, SendError};

/// Sending half: one publisher, messages up to `max_len` bytes.
#[derive(Debug)]
pub(crate) struct Outbox {
    publisher: Publisher<'static>,
    max_len: usize,
}

impl Outbox {
    /// Declares a publisher on `key` (express: not batched, for latency;
    /// remote subscribers only). `congestion`: `Block` waits for room in
    /// a peer's transmit queue (the swarm bus: a round's message must
    /// reach every member, or the members decide on different views),
    /// `Drop` drops the sample for that peer (periodic state, resent).
    pub(crate) fn open(
        session: &zenoh::Session,
        key: String,
        max_len: usize,
        congestion: CongestionControl,
    ) -> Result<Self, OpenError> {
        let publisher = session
            .declare_publisher(key.clone())
            .congestion_control(congestion)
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

/// The queues of one subscriber, filled by Zenoh's callback.
#[derive(Debug, Default)]
struct Queues {
    by_key: BTreeMap<String, VecDeque<Vec<u8>>>,
    /// The key after which the next take starts (round robin).
    last: Option<String>,
}

#[derive(Debug)]
struct Shared {
    queues: Mutex<Queues>,
    ready: Condvar,
    per_key: usize,
    max_keys: usize,
}

impl Shared {
    fn push(&self, key: &str, bytes: Vec<u8>) {
        let Ok(mut q) = self.queues.lock() else {
            return;
        };
        if !q.by_key.contains_key(key) && q.by_key.len() >= self.max_keys {
            return;
        }
        let ring = q.by_key.entry(key.to_owned()).or_default();
        if ring.len() >= self.per_key {
            ring.pop_front();
        }
        ring.push_back(bytes);
        drop(q);
        self.ready.notify_all();
    }

    /// One sample, taken round robin over the keys.
    fn take(q: &mut Queues) -> Option<(String, Vec<u8>)> {
        let start = q.last.clone();
        let key = q
            .by_key
            .iter()
            .filter(|(_, r)| !r.is_empty())
            .map(|(k, _)| k)
            .find(|k| start.as_ref().is_none_or(|s| k.as_str() > s.as_str()))
            .or_else(|| q.by_key.iter().find(|(_, r)| !r.is_empty()).map(|(k, _)| k))?
            .clone();
        let bytes = q.by_key.get_mut(&key)?.pop_front()?;
        q.last = Some(key.clone());
        Some((key, bytes))
    }
}

/// Receiving half: one subscriber (its key usually a wildcard) and a queue
/// per key.
#[derive(Debug)]
pub(crate) struct Inbox {
    shared: Arc<Shared>,
    _subscriber: Subscriber<()>,
}

impl Inbox {
    /// Declares a subscriber on `key`, keeping up to `per_key` samples of
    /// each of at most `max_keys` keys.
    pub(crate) fn open(
        session: &zenoh::Session,
        key: String,
        per_key: usize,
        max_keys: usize,
    ) -> Result<Self, OpenError> {
        let shared = Arc::new(Shared {
            queues: Mutex::new(Queues::default()),
            ready: Condvar::new(),
            per_key: per_key.max(1),
            max_keys: max_keys.max(1),
        });
        let fill = shared.clone();
        let subscriber = session
            .declare_subscriber(key.clone())
            .callback(move |s| {
                fill.push(s.key_expr().as_str(), s.payload().to_bytes().into_owned())
            })
            .wait()
            .map_err(|e| OpenError::Zenoh {
                what: format!("declare a subscriber on {key}"),
                reason: e.to_string(),
            })?;
        Ok(Self {
            shared,
            _subscriber: subscriber,
        })
    }

    /// Offers samples to `accept` (key expression, payload) until it
    /// returns `Some`, blocking while every queue is empty; `None` once
    /// `timeout` has passed.
    pub(crate) fn recv_with<T>(
        &self,
        timeout: Duration,
        mut accept: impl FnMut(&str, &[u8]) -> Option<T>,
    ) -> Result<Option<T>, RecvError> {
        let deadline = Instant::now().checked_add(timeout);
        loop {
            let mut q = self.shared.queues.lock().map_err(poisoned)?;
            loop {
                if let Some((key, bytes)) = Shared::take(&mut q) {
                    drop(q);
                    if let Some(v) = accept(&key, &bytes) {
                        return Ok(Some(v));
                    }
                    break;
                }
                match deadline {
                    None => q = self.shared.ready.wait(q).map_err(poisoned)?,
                    Some(d) => {
                        let now = Instant::now();
                        if now >= d {
                            return Ok(None);
                        }
                        q = self
                            .shared
                            .ready
                            .wait_timeout(q, d - now)
                            .map_err(poisoned)?
                            .0;
                    }
                }
            }
        }
    }
}

/// A panicking Zenoh callback poisoned the queues' lock.
fn poisoned<E>(_: E) -> RecvError {
    RecvError::Receive("the receive queue's lock is poisoned".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shared(per_key: usize, max_keys: usize) -> Shared {
        Shared {
            queues: Mutex::new(Queues::default()),
            ready: Condvar::new(),
            per_key,
            max_keys,
        }
    }

    #[test]
    fn a_flooding_key_evicts_only_its_own_samples() {
        let s = shared(2, 2);
        s.push("k/a", vec![1]);
        for i in 0..100 {
            s.push("k/flood", vec![i]);
        }
        s.push("k/third", vec![9]); // beyond max_keys: dropped
        let mut q = s.queues.lock().unwrap();
        let mut got = Vec::new();
        while let Some(x) = Shared::take(&mut q) {
            got.push(x);
        }
        // Round robin: a's sample is not behind the flood.
        assert_eq!(
            got,
            [
                ("k/a".to_string(), vec![1]),
                ("k/flood".to_string(), vec![98]),
                ("k/flood".to_string(), vec![99]),
            ]
        );
    }
}
