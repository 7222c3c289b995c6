//! The iceoryx2 building blocks every service of a mission is made of
//! (DESIGN §6):
//!
//! * publish-subscribe over `[u8]` with `AllocationStrategy::Static` and a
//!   sized `initial_max_slice_len`, history 0;
//! * an event service of the same name whose notifier fires after each
//!   send, and whose listener's socket is polled for a blocking receive
//!   with timeout (no busy spin); or, for the services whose receivers
//!   wait for a known number of senders (the swarm bus, the beacons), a
//!   [`Doorbell`] rung after each send instead
//!   ([`MissionNode::rung_outbox`], [`MissionNode::rung_inbox`]).
//!
//! All limits come from one [`ServiceSettings`] (defaults defined once, in
//! its `Default`), turned into one [`ChannelSpec`] per service kind, so
//! every process opens every service with identical settings.
//!
//! # Shared memory
//!
//! iceoryx2 preallocates, per publisher, `max_subscribers × (buffer +
//! borrowed) + history + loaned` samples of `initial_max_slice_len` bytes
//! (plus a small per-sample header), see
//! [`ChannelSpec::publisher_reservation_bytes`]. With the defaults
//! (swarm: 136 subscribers, buffer 4, borrowed 1, 8 KiB; sense: 10
//! subscribers, buffer 2, 96 KiB; cmd: 10 subscribers, buffer 4, 256 B):
//!
//! | agents in the mission | swarm | sense | cmd | total |
//! |---|---|---|---|---|
//! | 6, limits for 128 (`default()`) | 31.9 MiB | 17.4 MiB | 0.07 MiB | 49.4 MiB |
//! | 96, limits for 128 (`default()`) | 510.8 MiB | 279.0 MiB | 1.2 MiB | 790.9 MiB |
//! | 6, `for_agents(6)` | 3.3 MiB | 17.4 MiB | 0.07 MiB | 20.8 MiB |
//! | 96, `for_agents(96)` | 390.8 MiB | 279.0 MiB | 1.2 MiB | 670.9 MiB |
//!
//! (test `port::tests::reservation_table` recomputes these). The files are
//! created sparse on tmpfs (ftruncate); resident use was not measured.

use std::cell::Cell;
use std::sync::Arc;
use std::time::{Duration, Instant};

use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;

use crate::doorbell::{Bell, Doorbell};
use crate::error::{OpenError, RecvError, SendError};
use crate::mission::MissionId;
use crate::role::Role;

/// The iceoryx2 service variant of every port (inter-process,
/// single-threaded ports: they are not `Send`).
pub type Svc = ipc::Service;

type PubSubFactory = iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, [u8], ()>;

/// A received sample of raw bytes.
pub(crate) type RawSample = Sample<Svc, [u8], ()>;

/// A publisher of raw bytes.
type RawPublisher = Publisher<Svc, [u8], ()>;

/// Largest number of agents a mission may have (DESIGN §8: `uavs` 1 ..= 128).
pub const MAX_AGENTS: usize = 128;

/// Samples a subscriber may hold at once: the ports copy/decode a sample
/// and drop it before taking the next.
pub const SUBSCRIBER_BORROWED: usize = 1;

/// Samples a publisher may loan at once (it writes and sends one).
pub const PUBLISHER_LOANED: usize = 1;

/// Limits of every service of a mission. All processes of a mission must
/// use equal settings: iceoryx2 refuses to open a service whose limits are
/// below the requested ones.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceSettings {
    /// Agents the limits are sized for (1 ..= [`MAX_AGENTS`]).
    pub max_agents: usize,
    /// Participants beyond the agents: worldsim, launcher, recorders,
    /// tests, tools (nodes / ports).
    pub extra_participants: usize,
    /// Swarm bus: samples queued per publisher→subscriber connection. In
    /// lockstep a sender is at most one round ahead of a receiver (it
    /// needs the receiver's message to finish its round), so two rounds of
    /// envelopes plus a heartbeat fit in 4 when a round is one envelope.
    /// In real time the others go on without a starved receiver and its
    /// queue overflows (the oldest dropped): the agent's rounds then
    /// retransmit (`agent::swarm_link::MayLose`).
    pub swarm_buffer: usize,
    /// Swarm bus: largest encoded envelope (bytes). One full cost row of
    /// 360 bins (≤ 360 × 11 B) plus the header fits in 8 KiB.
    pub swarm_slice_len: usize,
    /// `sense/<id>`: samples queued per connection (the agent reads the
    /// newest each step; lockstep sends one per step).
    pub sense_buffer: usize,
    /// `sense/<id>`: largest encoded [`crate::SenseMsg`] (bytes); a
    /// 16 × 360 scan is 69 120 B of points.
    pub sense_slice_len: usize,
    /// `cmd/<id>`: samples queued per connection.
    pub cmd_buffer: usize,
    /// `cmd/<id>`: largest encoded [`crate::CommandMsg`] (bytes).
    pub cmd_slice_len: usize,
    /// `beacon`: samples queued per connection (a receiver reads every
    /// beacon of a setpoint period before the next; the oldest is dropped
    /// on overflow, only the latest of a peer matters).
    pub beacon_buffer: usize,
    /// `beacon`: largest encoded [`crate::BeaconMsg`] (bytes).
    pub beacon_slice_len: usize,
}

impl Default for ServiceSettings {
    fn default() -> Self {
        Self {
            max_agents: MAX_AGENTS,
            extra_participants: 8,
            swarm_buffer: 4,
            swarm_slice_len: 8 * 1024,
            sense_buffer: 2,
            sense_slice_len: 96 * 1024,
            cmd_buffer: 4,
            cmd_slice_len: 256,
            beacon_buffer: 4,
            beacon_slice_len: 256,
        }
    }
}

/// Limits of one service (publish-subscribe + its event service).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelSpec {
    /// Publishers (and notifiers of the event service).
    pub max_publishers: usize,
    /// Subscribers.
    pub max_subscribers: usize,
    /// Nodes that may open the service.
    pub max_nodes: usize,
    /// Samples queued per publisher→subscriber connection.
    pub buffer: usize,
    /// Largest payload (bytes), the publishers' `initial_max_slice_len`.
    pub slice_len: usize,
    /// Notifiers of the event service.
    pub max_notifiers: usize,
    /// Listeners of the event service.
    pub max_listeners: usize,
}

impl ChannelSpec {
    /// Samples one publisher preallocates:
    /// `max_subscribers × (buffer + borrowed) + history (0) + loaned`.
    pub fn samples_per_publisher(&self) -> usize {
        self.max_subscribers * (self.buffer + SUBSCRIBER_BORROWED) + PUBLISHER_LOANED
    }

    /// Shared memory one publisher reserves (bytes, payload only):
    /// [`ChannelSpec::samples_per_publisher`] × `slice_len`.
    pub fn publisher_reservation_bytes(&self) -> usize {
        self.samples_per_publisher() * self.slice_len
    }
}

/// Shared memory a mission reserves (bytes, payload only), per service kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MemoryEstimate {
    /// Swarm bus: one publisher per agent.
    pub swarm: usize,
    /// `sense/<id>`: one publisher (worldsim) per UAV.
    pub sense: usize,
    /// `cmd/<id>`: one publisher (the agent) per UAV.
    pub cmd: usize,
    /// `beacon`: one publisher per agent.
    pub beacon: usize,
}

impl MemoryEstimate {
    /// Sum of all services (bytes).
    pub fn total(&self) -> usize {
        self.swarm + self.sense + self.cmd + self.beacon
    }
}

impl ServiceSettings {
    /// The defaults with every limit sized for `n` agents instead of
    /// [`MAX_AGENTS`] (much less shared memory for small swarms). All
    /// processes of the mission must then use the same `n`.
    pub fn for_agents(n: usize) -> Self {
        Self {
            max_agents: n,
            ..Self::default()
        }
    }

    /// Checks the settings before anything is opened.
    pub fn validate(&self) -> Result<(), OpenError> {
        let bad = |m: String| Err(OpenError::Settings(m));
        if !(1..=MAX_AGENTS).contains(&self.max_agents) {
            return bad(format!(
                "max_agents = {} not in 1..={MAX_AGENTS}",
                self.max_agents
            ));
        }
        for (name, v) in [
            ("swarm_buffer", self.swarm_buffer),
            ("sense_buffer", self.sense_buffer),
            ("cmd_buffer", self.cmd_buffer),
            ("beacon_buffer", self.beacon_buffer),
        ] {
            if v == 0 {
                return bad(format!("{name} must be at least 1"));
            }
        }
        for (name, v) in [
            ("swarm_slice_len", self.swarm_slice_len),
            ("sense_slice_len", self.sense_slice_len),
            ("cmd_slice_len", self.cmd_slice_len),
            ("beacon_slice_len", self.beacon_slice_len),
        ] {
            if !(64..=crate::wire::MAX_ENCODED_LEN).contains(&v) {
                return bad(format!(
                    "{name} = {v} not in 64..={}",
                    crate::wire::MAX_ENCODED_LEN
                ));
            }
        }
        Ok(())
    }

    fn participants(&self) -> usize {
        self.max_agents + self.extra_participants
    }

    /// The swarm bus: every agent publishes and subscribes.
    pub fn swarm(&self) -> ChannelSpec {
        let p = self.participants();
        ChannelSpec {
            max_publishers: p,
            max_subscribers: p,
            max_nodes: p,
            buffer: self.swarm_buffer,
            slice_len: self.swarm_slice_len,
            max_notifiers: p,
            max_listeners: p,
        }
    }

    /// `beacon`: every agent publishes its state each setpoint period and
    /// subscribes to everyone's (one hop, like the swarm bus).
    pub fn beacon(&self) -> ChannelSpec {
        ChannelSpec {
            buffer: self.beacon_buffer,
            slice_len: self.beacon_slice_len,
            ..self.swarm()
        }
    }

    /// `sense/<id>`: worldsim publishes, the agent (and observers) subscribe.
    pub fn sense(&self) -> ChannelSpec {
        let p = 2 + self.extra_participants;
        ChannelSpec {
            max_publishers: p,
            max_subscribers: p,
            max_nodes: p,
            buffer: self.sense_buffer,
            slice_len: self.sense_slice_len,
            max_notifiers: p,
            max_listeners: p,
        }
    }

    /// `cmd/<id>`: the agent publishes, worldsim subscribes; the event
    /// service `cmd` is shared by all agents so worldsim waits on one
    /// listener for any command.
    pub fn cmd(&self) -> ChannelSpec {
        let p = 2 + self.extra_participants;
        ChannelSpec {
            max_publishers: p,
            max_subscribers: p,
            max_nodes: self.participants(),
            buffer: self.cmd_buffer,
            slice_len: self.cmd_slice_len,
            max_notifiers: self.participants(),
            max_listeners: p,
        }
    }

    /// Shared memory reserved by a mission of `agents` agents (one swarm
    /// publisher per agent, one sense and one cmd publisher per UAV).
    pub fn memory_estimate(&self, agents: usize) -> MemoryEstimate {
        MemoryEstimate {
            swarm: agents * self.swarm().publisher_reservation_bytes(),
            sense: agents * self.sense().publisher_reservation_bytes(),
            cmd: agents * self.cmd().publisher_reservation_bytes(),
            beacon: agents * self.beacon().publisher_reservation_bytes(),
        }
    }
}

/// An iceoryx2 node of one mission, named after its [`Role`]
/// (`agent-3`, `worldsim`, …). Ports are opened from it.
#[derive(Debug)]
pub struct MissionNode {
    node: Node<Svc>,
    mission: MissionId,
    role: Role,
    settings: ServiceSettings,
}

impl MissionNode {
    /// Creates the node `role` in `mission` (iceoryx2 file prefix of the
    /// mission, signal handling left to the process).
    pub fn open(mission: &str, role: Role, settings: ServiceSettings) -> Result<Self, OpenError> {
        settings.validate()?;
        let mission = MissionId::new(mission)?;
        let config = mission.iceoryx_config()?;
        let name_str = role.node_name();
        let name = NodeName::new(&name_str).map_err(|e| OpenError::Name {
            name: name_str.clone(),
            reason: format!("{e:?}"),
        })?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Svc>()
            .map_err(|e| OpenError::Node {
                name: name_str,
                reason: e.to_string(),
            })?;
        Ok(Self {
            node,
            mission,
            role,
            settings,
        })
    }

    /// The mission.
    pub fn mission(&self) -> &MissionId {
        &self.mission
    }

    /// The role the node was named after.
    pub fn role(&self) -> &Role {
        &self.role
    }

    /// The settings every service is opened with.
    pub fn settings(&self) -> &ServiceSettings {
        &self.settings
    }

    fn service_name(&self, tail: &str) -> Result<(String, ServiceName), OpenError> {
        let full = self.mission.service_name(tail);
        let name = ServiceName::new(&full).map_err(|e| OpenError::Name {
            name: full.clone(),
            reason: format!("{e:?}"),
        })?;
        Ok((full, name))
    }

    fn pubsub(&self, tail: &str, spec: &ChannelSpec) -> Result<(String, PubSubFactory), OpenError> {
        let (full, name) = self.service_name(tail)?;
        let factory = self
            .node
            .service_builder(&name)
            .publish_subscribe::<[u8]>()
            .history_size(0)
            .subscriber_max_buffer_size(spec.buffer)
            .subscriber_max_borrowed_samples(SUBSCRIBER_BORROWED)
            .max_publishers(spec.max_publishers)
            .max_subscribers(spec.max_subscribers)
            .max_nodes(spec.max_nodes)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(OpenError::service(&full))?;
        Ok((full, factory))
    }

    fn event(
        &self,
        tail: &str,
        spec: &ChannelSpec,
    ) -> Result<
        (
            String,
            iceoryx2::service::port_factory::event::PortFactory<Svc>,
        ),
        OpenError,
    > {
        let (full, name) = self.service_name(tail)?;
        let factory = self
            .node
            .service_builder(&name)
            .event()
            .max_notifiers(spec.max_notifiers)
            .max_listeners(spec.max_listeners)
            .max_nodes(spec.max_nodes)
            .event_id_max_value(self.settings.participants())
            .open_or_create()
            .map_err(OpenError::service(&full))?;
        Ok((full, factory))
    }

    /// A publisher on `tail` plus a notifier on the event service `event_tail`.
    pub(crate) fn outbox(
        &self,
        tail: &str,
        event_tail: &str,
        spec: &ChannelSpec,
    ) -> Result<Outbox, OpenError> {
        let publisher = self.publisher(tail, spec)?;
        let (event_service, event) = self.event(event_tail, spec)?;
        let notifier = event
            .notifier_builder()
            .create()
            .map_err(OpenError::port("notifier", &event_service))?;
        Ok(Outbox {
            publisher,
            wake: Ring::Notifier(Box::new(notifier)),
            max_len: spec.slice_len,
        })
    }

    /// A publisher on `tail` that rings the [`Doorbell`] of `tail` instead
    /// of notifying an event service; `own` is the sender's own slot (not
    /// rung), if it has one.
    pub(crate) fn rung_outbox(
        &self,
        tail: &str,
        spec: &ChannelSpec,
        own: Option<usize>,
    ) -> Result<Outbox, OpenError> {
        let publisher = self.publisher(tail, spec)?;
        let bell = Doorbell::open(&self.mission, tail, self.settings.participants())?;
        Ok(Outbox {
            publisher,
            wake: Ring::Doorbell(bell, own),
            max_len: spec.slice_len,
        })
    }

    fn publisher(&self, tail: &str, spec: &ChannelSpec) -> Result<RawPublisher, OpenError> {
        let (service, factory) = self.pubsub(tail, spec)?;
        let publisher = factory
            .publisher_builder()
            .initial_max_slice_len(spec.slice_len)
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(PUBLISHER_LOANED)
            .create()
            .map_err(OpenError::port("publisher", &service))?;
        Ok(publisher)
    }

    /// Subscribers on every service of `tails` plus one listener on the
    /// event service `event_tail`, which their publishers notify.
    pub(crate) fn inbox(
        &self,
        tails: &[String],
        event_tail: &str,
        spec: &ChannelSpec,
    ) -> Result<Inbox, OpenError> {
        let subscribers = self.subscribers(tails, spec)?;
        let (event_service, event) = self.event(event_tail, spec)?;
        let listener = event
            .listener_builder()
            .create()
            .map_err(OpenError::port("listener", &event_service))?;
        // SAFETY: the descriptor stays valid while `listener` lives (the
        // Inbox owns both); it is only polled, never closed or read here.
        let fd = unsafe { listener.file_descriptor().native_handle() };
        Ok(Inbox {
            subscribers,
            wake: Wake::Listener(Box::new(listener), fd),
            next: Cell::new(0),
        })
    }

    /// A subscriber on `tail` woken by slot `slot` of the [`Doorbell`] of
    /// `tail` (see [`MissionNode::rung_outbox`]).
    pub(crate) fn rung_inbox(
        &self,
        tail: &str,
        spec: &ChannelSpec,
        slot: usize,
    ) -> Result<Inbox, OpenError> {
        let subscribers = self.subscribers(&[tail.to_owned()], spec)?;
        let slots = self.settings.participants();
        // An id beyond the mission's participants (a fault injector's
        // forged sender) has no slot: it looks every millisecond.
        let wake = if slot < slots {
            Wake::Doorbell(Doorbell::open(&self.mission, tail, slots)?.receiver(slot)?)
        } else {
            Wake::Poll
        };
        Ok(Inbox {
            subscribers,
            wake,
            next: Cell::new(0),
        })
    }

    fn subscribers(
        &self,
        tails: &[String],
        spec: &ChannelSpec,
    ) -> Result<Vec<Subscriber<Svc, [u8], ()>>, OpenError> {
        let mut subscribers = Vec::with_capacity(tails.len());
        for tail in tails {
            let (service, factory) = self.pubsub(tail, spec)?;
            subscribers.push(
                factory
                    .subscriber_builder()
                    .create()
                    .map_err(OpenError::port("subscriber", &service))?,
            );
        }
        Ok(subscribers)
    }
}

/// Sending half: a `[u8]` publisher and the notifier that wakes the
/// receivers after each sample.
#[derive(Debug)]
pub(crate) struct Outbox {
    publisher: RawPublisher,
    wake: Ring,
    max_len: usize,
}

/// How an [`Outbox`] wakes the receivers after a send.
#[derive(Debug)]
enum Ring {
    /// iceoryx2's event service: one datagram per listener.
    Notifier(Box<Notifier<Svc>>),
    /// A [`Doorbell`], all slots but the sender's own.
    Doorbell(Arc<Doorbell>, Option<usize>),
}

impl Outbox {
    /// Largest payload (bytes).
    pub(crate) fn max_len(&self) -> usize {
        self.max_len
    }

    /// The publisher's id (what receivers see as a sample's origin).
    pub(crate) fn id(&self) -> UniquePublisherId {
        self.publisher.id()
    }

    /// Copies `bytes` into one sample, sends it and notifies the listeners.
    pub(crate) fn send(&self, bytes: &[u8]) -> Result<(), SendError> {
        if bytes.len() > self.max_len {
            return Err(SendError::TooLarge {
                len: bytes.len(),
                max: self.max_len,
            });
        }
        let sample = self
            .publisher
            .loan_slice_uninit(bytes.len())
            .map_err(|e| SendError::Loan(e.to_string()))?;
        sample
            .write_from_slice(bytes)
            .send()
            .map_err(|e| SendError::Deliver(e.to_string()))?;
        match &self.wake {
            Ring::Notifier(n) => {
                n.notify().map_err(|e| SendError::Notify(e.to_string()))?;
            }
            Ring::Doorbell(bell, own) => bell.ring_all(*own),
        }
        Ok(())
    }
}

/// Receiving half: subscribers and the listener their publishers notify,
/// whose socket is `poll`ed for a blocking receive (one system call per
/// wait; a WaitSet attachment cost two `epoll_ctl`s and a read of
/// `/proc/sys/fs/epoll/max_user_watches` per wait).
#[derive(Debug)]
pub(crate) struct Inbox {
    subscribers: Vec<Subscriber<Svc, [u8], ()>>,
    wake: Wake,
    next: Cell<usize>,
}

/// What an [`Inbox`] sleeps on.
#[derive(Debug)]
enum Wake {
    /// iceoryx2's listener and its Unix datagram socket (readable while a
    /// notification is pending).
    Listener(Box<Listener<Svc>>, i32),
    /// A slot of a [`Doorbell`].
    Doorbell(Bell),
    /// No slot: a look every [`POLL_PERIOD`].
    Poll,
}

/// How often an inbox without a doorbell slot looks for samples.
const POLL_PERIOD: Duration = Duration::from_millis(1);

impl Inbox {
    /// Takes one sample from any subscriber (round robin), if there is one.
    fn take(&self) -> Result<Option<(usize, RawSample)>, RecvError> {
        let n = self.subscribers.len();
        let start = self.next.get();
        for k in 0..n {
            let i = (start + k) % n;
            if let Some(sample) = self.subscribers[i]
                .receive()
                .map_err(|e| RecvError::Receive(e.to_string()))?
            {
                self.next.set((i + 1) % n);
                return Ok(Some((i, sample)));
            }
        }
        Ok(None)
    }

    /// Offers samples to `accept` (subscriber index, sample) until it
    /// returns `Some`, blocking while there is nothing to read; `None`
    /// once `timeout` has passed. `awaited` (≥ 1) is a lower bound on the
    /// samples the caller needs before it can make progress: an inbox on
    /// a [`Doorbell`] sleeps until that many have been sent (or the
    /// timeout), one on a listener wakes for each.
    ///
    /// Pending samples are taken without any system call. On a listener,
    /// only when none is left are the pending events cleared
    /// (`try_wait`), the subscribers looked at once more, and the
    /// listener's socket polled; on a doorbell, the ring count is read
    /// before the subscribers are looked at and the wait counts from it.
    /// Lost wake-ups cannot happen either way: a sample sent after the
    /// last look leaves its event pending (the poll returns at once) or
    /// has moved the ring count (the futex wait returns at once).
    pub(crate) fn recv_with<T>(
        &self,
        timeout: Duration,
        awaited: u32,
        mut accept: impl FnMut(usize, &RawSample) -> Option<T>,
    ) -> Result<Option<T>, RecvError> {
        let deadline = Instant::now().checked_add(timeout);
        loop {
            let mark = match &self.wake {
                Wake::Doorbell(bell) => bell.mark(),
                Wake::Listener(..) | Wake::Poll => 0,
            };
            while let Some((i, sample)) = self.take()? {
                if let Some(v) = accept(i, &sample) {
                    return Ok(Some(v));
                }
            }
            if let Wake::Listener(listener, _) = &self.wake {
                listener
                    .try_wait(|_| {})
                    .map_err(|e| RecvError::Wait(e.to_string()))?;
                while let Some((i, sample)) = self.take()? {
                    if let Some(v) = accept(i, &sample) {
                        return Ok(Some(v));
                    }
                }
            }
            let remaining = match deadline {
                None => None,
                Some(d) => {
                    let now = Instant::now();
                    if now >= d {
                        return Ok(None);
                    }
                    Some(d - now)
                }
            };
            match &self.wake {
                Wake::Listener(_, fd) => wait_readable(*fd, remaining)?,
                Wake::Doorbell(bell) => bell.wait(mark, awaited, remaining)?,
                Wake::Poll => {
                    std::thread::sleep(remaining.map_or(POLL_PERIOD, |r| r.min(POLL_PERIOD)))
                }
            }
        }
    }
}

/// Blocks until the listener's socket `fd` is readable (a notification is
/// pending) or `timeout` passes (`None`: no limit); a signal ends the
/// wait early (the caller looks again).
fn wait_readable(fd: i32, timeout: Option<Duration>) -> Result<(), RecvError> {
    let mut fds = [libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    }];
    let ts = timeout.map(|t| libc::timespec {
        tv_sec: t.as_secs().min(i32::MAX as u64) as libc::time_t,
        tv_nsec: libc::c_long::from(t.subsec_nanos() as i32),
    });
    let tsp = ts.as_ref().map_or(std::ptr::null(), |t| t as *const _);
    // SAFETY: one valid pollfd, a valid (or null) timespec, no sigmask.
    let r = unsafe { libc::ppoll(fds.as_mut_ptr(), 1, tsp, std::ptr::null()) };
    if r < 0 {
        let e = std::io::Error::last_os_error();
        if e.kind() != std::io::ErrorKind::Interrupted {
            return Err(RecvError::Wait(format!("ppoll: {e}")));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const MIB: f64 = 1024.0 * 1024.0;

    #[test]
    fn reservation_formula() {
        let s = ServiceSettings::default();
        // 136 subscribers × (4 + 1) + 1 loaned = 681 samples of 8 KiB.
        assert_eq!(s.swarm().samples_per_publisher(), 681);
        assert_eq!(s.swarm().publisher_reservation_bytes(), 681 * 8192);
        // 10 × (2 + 1) + 1 = 31 samples of 96 KiB.
        assert_eq!(s.sense().publisher_reservation_bytes(), 31 * 96 * 1024);
        // 10 × (4 + 1) + 1 = 51 samples of 256 B.
        assert_eq!(s.cmd().publisher_reservation_bytes(), 51 * 256);
        let small = ServiceSettings::for_agents(6);
        // 14 × 5 + 1 = 71 samples.
        assert_eq!(small.swarm().samples_per_publisher(), 71);
    }

    #[test]
    fn reservation_table() {
        let rows = [
            (6, ServiceSettings::default(), 681 * 8192 * 6),
            (96, ServiceSettings::default(), 681 * 8192 * 96),
            (6, ServiceSettings::for_agents(6), 71 * 8192 * 6),
            (96, ServiceSettings::for_agents(96), 521 * 8192 * 96),
        ];
        for (n, s, swarm) in rows {
            let m = s.memory_estimate(n);
            assert_eq!(m.swarm, swarm);
            assert_eq!(m.sense, n * 31 * 96 * 1024);
            assert_eq!(m.cmd, n * 51 * 256);
            println!(
                "N = {n:3}, limits for {:3}: swarm {:7.1} MiB, sense {:6.1} MiB, cmd {:4.2} MiB, total {:7.1} MiB",
                s.max_agents,
                m.swarm as f64 / MIB,
                m.sense as f64 / MIB,
                m.cmd as f64 / MIB,
                m.total() as f64 / MIB
            );
        }
    }

    #[test]
    fn settings_are_validated() {
        assert!(ServiceSettings::default().validate().is_ok());
        assert!(ServiceSettings::for_agents(0).validate().is_err());
        assert!(ServiceSettings::for_agents(129).validate().is_err());
        let s = ServiceSettings {
            swarm_buffer: 0,
            ..Default::default()
        };
        assert!(s.validate().is_err());
        let s = ServiceSettings {
            sense_slice_len: 10,
            ..Default::default()
        };
        assert!(s.validate().is_err());
    }
}
