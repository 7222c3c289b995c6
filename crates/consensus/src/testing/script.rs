//! A single-agent link that replays a fixed sequence of envelopes.

use std::collections::VecDeque;
use std::time::Duration;

use crate::wire::Envelope;
use crate::{Link, LinkError};

/// `recv` pops the next scripted envelope, or returns `None` (as after a
/// timeout) when the script is exhausted; `send` records.
#[derive(Default)]
pub struct ScriptLink {
    /// Envelopes still to deliver, in order.
    pub incoming: VecDeque<Envelope>,
    /// Everything sent, in order.
    pub sent: Vec<Envelope>,
    /// Reported [`Link::max_message_len`] (`usize::MAX` when 0).
    pub max_message_len: usize,
    /// What each [`Link::recv_awaiting`] was told it awaits, in order.
    pub awaited: Vec<usize>,
}

impl ScriptLink {
    /// A link that will deliver `incoming` in order.
    pub fn new(incoming: impl IntoIterator<Item = Envelope>) -> Self {
        Self {
            incoming: incoming.into_iter().collect(),
            sent: Vec::new(),
            max_message_len: 0,
            awaited: Vec::new(),
        }
    }
}

impl Link for ScriptLink {
    fn send(&mut self, env: &Envelope) -> Result<(), LinkError> {
        self.sent.push(env.clone());
        Ok(())
    }

    fn recv(&mut self, _timeout: Duration) -> Result<Option<Envelope>, LinkError> {
        Ok(self.incoming.pop_front())
    }

    fn recv_awaiting(
        &mut self,
        timeout: Duration,
        awaited: usize,
    ) -> Result<Option<Envelope>, LinkError> {
        self.awaited.push(awaited);
        self.recv(timeout)
    }

    fn max_message_len(&self) -> usize {
        if self.max_message_len == 0 {
            usize::MAX
        } else {
            self.max_message_len
        }
    }
}
