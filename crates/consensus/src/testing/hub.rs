//! Broadcast over `std::sync::mpsc`: `send` clones the envelope to every
//! other endpoint.

use std::collections::BTreeMap;
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::time::Duration;

use crate::wire::Envelope;
use crate::{Link, LinkError};

/// Factory of connected endpoints.
pub struct Hub;

impl Hub {
    /// One endpoint per id; every endpoint reaches every other one.
    /// `max_message_len` is what each endpoint reports to the protocols.
    pub fn endpoints(ids: &[u32], max_message_len: usize) -> Vec<HubLink> {
        let (txs, rxs): (Vec<Sender<Envelope>>, Vec<Receiver<Envelope>>) =
            ids.iter().map(|_| channel()).unzip();
        rxs.into_iter()
            .enumerate()
            .map(|(k, rx)| HubLink {
                id: ids[k],
                rx,
                peers: ids
                    .iter()
                    .zip(&txs)
                    .filter(|(id, _)| **id != ids[k])
                    .map(|(id, tx)| (*id, tx.clone()))
                    .collect(),
                max_message_len,
            })
            .collect()
    }
}

/// One agent's endpoint of a [`Hub`].
pub struct HubLink {
    id: u32,
    rx: Receiver<Envelope>,
    peers: BTreeMap<u32, Sender<Envelope>>,
    max_message_len: usize,
}

impl HubLink {
    /// The id this endpoint was made for.
    pub fn id(&self) -> u32 {
        self.id
    }
}

impl Link for HubLink {
    /// Clones `env` to every other endpoint; endpoints already dropped
    /// (their agent finished) are skipped.
    fn send(&mut self, env: &Envelope) -> Result<(), LinkError> {
        for tx in self.peers.values() {
            let _ = tx.send(env.clone());
        }
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Envelope>, LinkError> {
        match self.rx.recv_timeout(timeout) {
            Ok(env) => Ok(Some(env)),
            Err(RecvTimeoutError::Timeout) => Ok(None),
            // All senders gone: nothing can ever arrive.
            Err(RecvTimeoutError::Disconnected) => Ok(None),
        }
    }

    fn max_message_len(&self) -> usize {
        self.max_message_len
    }
}
