//! A second, kernel-socket implementation of [`consensus::Link`]: Unix
//! datagram sockets on the local host, the baseline the iceoryx2 swarm bus
//! ([`crate::SwarmLink`]) is benchmarked against (`launcher bench
//! consensus`).
//!
//! Agent `i` of mission `m` binds `<dir>/<i>.sock` with
//! `dir = `[`socket_dir`]`(m)`. [`Link::send`] encodes the envelope once
//! ([`crate::wire`], the same bincode bytes as on the swarm bus) and sends
//! one datagram to each of the other `n − 1` agents over a socket connected
//! to that agent (a connected Unix datagram socket reports the *receiver's*
//! queue in `poll(POLLOUT)`, so a full receiver is waited for, not spun on).
//! While waiting for a full receiver it keeps draining its own socket into
//! a local queue, so two agents sending to each other can never deadlock.
//! Nothing is lost: a datagram is either queued at the receiver or the
//! send waits (up to [`SEND_TIMEOUT`], then a transport error).
//!
//! Received datagrams are filtered as on the swarm bus and counted in
//! [`SocketRejects`]: longer than the limit, not a decodable envelope,
//! another protocol version, another mission, or the own id.
//!
//! A peer that has not bound yet (or has exited) is skipped by `send` and
//! counted in [`SocketLink::unreachable`]; a start barrier that repeats its
//! announcements (as the agents' does) covers late joiners.

use std::collections::VecDeque;
use std::io::ErrorKind;
use std::os::fd::AsRawFd;
use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[cfg(test)]
use consensus::PROTOCOL_VERSION;
use consensus::{Envelope, Link, LinkError};

use crate::mission::{MissionError, MissionId, mission_hash};
use crate::swarm::{RejectCounts, classify};
use crate::wire;

/// Longest a send waits for full receivers before it fails.
pub const SEND_TIMEOUT: Duration = Duration::from_secs(10);

/// Default datagram limit (bytes): the swarm bus's slice length, so that
/// both transports split a round's message into the same parts.
pub const DEFAULT_MAX_LEN: usize = 8 * 1024;

/// Bytes kept free below the datagram limit in [`Link::max_message_len`]
/// (the same slack as [`crate::swarm::HEADER_SLACK`]).
pub const HEADER_SLACK: usize = crate::swarm::HEADER_SLACK;

/// Why a socket link could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum SocketError {
    /// The mission id is invalid.
    #[error(transparent)]
    Mission(#[from] MissionError),
    /// The agent id is not below the number of agents.
    #[error("agent id {id} but the mission has {n} agents")]
    BadId {
        /// The id.
        id: u32,
        /// Agents in the mission.
        n: u32,
    },
    /// The datagram limit is below 256 bytes.
    #[error("datagram limit {0} B is below 256 B")]
    BadLimit(usize),
    /// Creating the directory or binding the socket failed.
    #[error("{path}: {reason}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The OS error.
        reason: String,
    },
}

/// Dropped datagrams per reason: the swarm bus's counters (the same
/// checks, [`crate::swarm::RejectCounts`]).
pub type SocketRejects = RejectCounts;

/// The directory of a mission's sockets: `<tmp>/fc-sock-<mission>`.
pub fn socket_dir(mission: &str) -> Result<PathBuf, MissionError> {
    let id = MissionId::new(mission)?;
    Ok(std::env::temp_dir().join(format!("fc-sock-{}", id.as_str())))
}

/// Removes the socket directory of `mission` and everything in it (after
/// every agent has exited or been killed). `Ok(false)` when it did not
/// exist.
pub fn remove_socket_dir(mission: &str) -> std::io::Result<bool> {
    let dir = socket_dir(mission).map_err(std::io::Error::other)?;
    match std::fs::remove_dir_all(&dir) {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == ErrorKind::NotFound => Ok(false),
        Err(e) => Err(e),
    }
}

fn socket_path(dir: &Path, id: u32) -> PathBuf {
    dir.join(format!("{id}.sock"))
}

struct Peer {
    id: u32,
    path: PathBuf,
    sock: Option<UnixDatagram>,
}

/// One agent's Unix-datagram link to the other agents of its mission.
pub struct SocketLink {
    me: u32,
    mission: u64,
    path: PathBuf,
    rx: UnixDatagram,
    peers: Vec<Peer>,
    pending: VecDeque<Envelope>,
    buf: Vec<u8>,
    max_len: usize,
    rejected: SocketRejects,
    unreachable: u64,
}

impl std::fmt::Debug for SocketLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SocketLink")
            .field("me", &self.me)
            .field("path", &self.path)
            .field("peers", &self.peers.len())
            .finish()
    }
}

fn io_err(path: &Path, e: std::io::Error) -> SocketError {
    SocketError::Io {
        path: path.to_owned(),
        reason: e.to_string(),
    }
}

impl SocketLink {
    /// Binds agent `me`'s socket of `mission` with `n` agents (ids
    /// `0 .. n`) and a datagram limit of `max_len` bytes. A stale socket
    /// file of the same agent is replaced.
    pub fn open(mission: &str, me: u32, n: u32, max_len: usize) -> Result<Self, SocketError> {
        if me >= n {
            return Err(SocketError::BadId { id: me, n });
        }
        if max_len < 256 {
            return Err(SocketError::BadLimit(max_len));
        }
        let dir = socket_dir(mission)?;
        std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
        let path = socket_path(&dir, me);
        match std::fs::remove_file(&path) {
            Ok(()) => {}
            Err(e) if e.kind() == ErrorKind::NotFound => {}
            Err(e) => return Err(io_err(&path, e)),
        }
        let rx = UnixDatagram::bind(&path).map_err(|e| io_err(&path, e))?;
        rx.set_nonblocking(true).map_err(|e| io_err(&path, e))?;
        let peers = (0..n)
            .filter(|&j| j != me)
            .map(|id| Peer {
                id,
                path: socket_path(&dir, id),
                sock: None,
            })
            .collect();
        Ok(Self {
            me,
            mission: mission_hash(mission),
            path,
            rx,
            peers,
            pending: VecDeque::new(),
            buf: vec![0; max_len + 1],
            max_len,
            rejected: SocketRejects::default(),
            unreachable: 0,
        })
    }

    /// Dropped datagrams so far, per reason.
    pub fn rejected(&self) -> SocketRejects {
        self.rejected
    }

    /// Datagrams not sent because the peer's socket did not exist (not
    /// bound yet, or exited).
    pub fn unreachable(&self) -> u64 {
        self.unreachable
    }

    /// Reads every datagram waiting on the own socket into the pending
    /// queue (valid envelopes only).
    fn pump(&mut self) -> Result<(), LinkError> {
        while let Some(env) = self.try_recv()? {
            self.pending.push_back(env);
        }
        Ok(())
    }

    /// One datagram without waiting: `Ok(None)` when nothing is queued.
    /// Invalid datagrams are counted and skipped.
    fn try_recv(&mut self) -> Result<Option<Envelope>, LinkError> {
        loop {
            let len = match self.rx.recv(&mut self.buf) {
                Ok(len) => len,
                Err(e) if e.kind() == ErrorKind::WouldBlock => return Ok(None),
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(e) => return Err(LinkError::Transport(format!("recv: {e}"))),
            };
            match classify(&self.buf[..len], self.max_len, self.mission, self.me) {
                Ok(env) => return Ok(Some(env)),
                Err(r) => *r.counter(&mut self.rejected) += 1,
            }
        }
    }

    /// Connects to peer `k` if not yet connected; false when its socket
    /// does not exist.
    fn connect(&mut self, k: usize) -> Result<bool, LinkError> {
        let peer = &mut self.peers[k];
        if peer.sock.is_some() {
            return Ok(true);
        }
        let sock = UnixDatagram::unbound().map_err(|e| LinkError::Transport(e.to_string()))?;
        match sock.connect(&peer.path) {
            Ok(()) => {}
            Err(e) if gone(&e) => return Ok(false),
            Err(e) => {
                return Err(LinkError::Transport(format!(
                    "connect {}: {e}",
                    peer.path.display()
                )));
            }
        }
        sock.set_nonblocking(true)
            .map_err(|e| LinkError::Transport(e.to_string()))?;
        peer.sock = Some(sock);
        Ok(true)
    }
}

/// The peer's socket is not there (never bound, or closed).
fn gone(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        ErrorKind::NotFound | ErrorKind::ConnectionRefused | ErrorKind::ConnectionReset
    ) || e.raw_os_error() == Some(libc::ENOTCONN)
}

/// `poll(2)` on `fds` for at most `timeout`; retries on EINTR.
fn poll(fds: &mut [libc::pollfd], timeout: Duration) -> Result<(), LinkError> {
    let ms = timeout.as_millis().min(i32::MAX as u128) as i32;
    loop {
        // SAFETY: `fds` is a valid, exclusively borrowed slice of pollfd.
        let r = unsafe { libc::poll(fds.as_mut_ptr(), fds.len() as libc::nfds_t, ms) };
        if r >= 0 {
            return Ok(());
        }
        let e = std::io::Error::last_os_error();
        if e.kind() != ErrorKind::Interrupted {
            return Err(LinkError::Transport(format!("poll: {e}")));
        }
    }
}

impl Link for SocketLink {
    /// One datagram to every other agent; waits (draining the own socket
    /// meanwhile) while a receiver's queue is full.
    fn send(&mut self, env: &Envelope) -> Result<(), LinkError> {
        let bytes = wire::encode_envelope(env).map_err(|e| LinkError::Transport(e.to_string()))?;
        if bytes.len() > self.max_len {
            return Err(LinkError::Transport(format!(
                "envelope of {} B above the datagram limit {} B",
                bytes.len(),
                self.max_len
            )));
        }
        let mut todo: Vec<usize> = Vec::with_capacity(self.peers.len());
        for k in 0..self.peers.len() {
            if self.connect(k)? {
                todo.push(k);
            } else {
                self.unreachable += 1;
            }
        }
        let deadline = Instant::now() + SEND_TIMEOUT;
        loop {
            let mut blocked = Vec::new();
            for k in todo {
                let Some(sock) = &self.peers[k].sock else {
                    continue;
                };
                match sock.send(&bytes) {
                    Ok(_) => {}
                    Err(e) if e.kind() == ErrorKind::WouldBlock => blocked.push(k),
                    Err(e) if e.kind() == ErrorKind::Interrupted => blocked.push(k),
                    Err(e) if gone(&e) => {
                        self.peers[k].sock = None;
                        self.unreachable += 1;
                    }
                    Err(e) => {
                        return Err(LinkError::Transport(format!(
                            "send to agent {}: {e}",
                            self.peers[k].id
                        )));
                    }
                }
            }
            if blocked.is_empty() {
                return Ok(());
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(LinkError::Transport(format!(
                    "{} receivers full for {SEND_TIMEOUT:?}",
                    blocked.len()
                )));
            }
            // Wait for a receiver to make room or for our own socket to
            // fill; drain it, so that a peer blocked on us can go on.
            let mut fds = vec![libc::pollfd {
                fd: self.rx.as_raw_fd(),
                events: libc::POLLIN,
                revents: 0,
            }];
            for &k in &blocked {
                if let Some(s) = &self.peers[k].sock {
                    fds.push(libc::pollfd {
                        fd: s.as_raw_fd(),
                        events: libc::POLLOUT,
                        revents: 0,
                    });
                }
            }
            poll(&mut fds, (deadline - now).min(Duration::from_millis(50)))?;
            self.pump()?;
            todo = blocked;
        }
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Envelope>, LinkError> {
        if let Some(env) = self.pending.pop_front() {
            return Ok(Some(env));
        }
        let deadline = Instant::now().checked_add(timeout);
        loop {
            if let Some(env) = self.try_recv()? {
                return Ok(Some(env));
            }
            let remaining = match deadline {
                None => Duration::from_secs(3600),
                Some(d) => {
                    let now = Instant::now();
                    if now >= d {
                        return Ok(None);
                    }
                    d - now
                }
            };
            let mut fds = [libc::pollfd {
                fd: self.rx.as_raw_fd(),
                events: libc::POLLIN,
                revents: 0,
            }];
            // poll's resolution is 1 ms: round up so a short timeout waits.
            poll(&mut fds, remaining.max(Duration::from_millis(1)))?;
        }
    }

    /// The datagram limit minus [`HEADER_SLACK`].
    fn max_message_len(&self) -> usize {
        self.max_len - HEADER_SLACK
    }
}

impl std::ops::Drop for SocketLink {
    /// Unlinks the own socket file; removes the directory when it is the
    /// last one.
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
        if let Some(dir) = self.path.parent() {
            let _ = std::fs::remove_dir(dir);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use consensus::{CostRow, Payload, Phase};

    fn env(mission: &str, sender: u32, step: u64, payload: Payload) -> Envelope {
        Envelope {
            version: PROTOCOL_VERSION,
            mission: mission_hash(mission),
            step,
            phase: Phase::Costs,
            round: 1,
            sender,
            group: 0,
            position: [1.0, 2.0, 3.0],
            sent_us: 0,
            payload,
        }
    }

    fn unique(name: &str) -> String {
        format!("sock-{name}-{}", std::process::id())
    }

    #[test]
    fn broadcast_reaches_every_other_agent_once() {
        let m = unique("bcast");
        let mut links: Vec<SocketLink> = (0..3)
            .map(|i| SocketLink::open(&m, i, 3, DEFAULT_MAX_LEN).unwrap())
            .collect();
        let row = CostRow {
            robot: 1,
            position: [0.5, 0.0, 1.0],
            bins: vec![(3, 1.5), (359, f64::INFINITY)],
        };
        let sent = env(&m, 1, 7, Payload::Costs(vec![row]));
        links[1].send(&sent).unwrap();
        for k in [0usize, 2] {
            let got = links[k].recv(Duration::from_secs(5)).unwrap();
            assert_eq!(got.as_ref(), Some(&sent), "agent {k}");
            assert_eq!(links[k].recv(Duration::ZERO).unwrap(), None);
        }
        // The sender does not hear itself.
        assert_eq!(links[1].recv(Duration::from_millis(5)).unwrap(), None);
        assert_eq!(links[1].unreachable(), 0);
        let dir = socket_dir(&m).unwrap();
        drop(links);
        assert!(!dir.exists(), "{} left behind", dir.display());
    }

    #[test]
    fn foreign_and_own_datagrams_are_counted_not_returned() {
        let m = unique("filter");
        let mut a = SocketLink::open(&m, 0, 2, DEFAULT_MAX_LEN).unwrap();
        let raw = UnixDatagram::unbound().unwrap();
        let path = socket_path(&socket_dir(&m).unwrap(), 0);
        let mut wrong_version = env(&m, 1, 1, Payload::Heartbeat);
        wrong_version.version += 1;
        let bad: Vec<Vec<u8>> = vec![
            vec![],
            vec![PROTOCOL_VERSION as u8, 255, 1, 2],
            wire::encode(&wrong_version).unwrap(),
            wire::encode(&env("other", 1, 1, Payload::Heartbeat)).unwrap(),
            wire::encode(&env(&m, 0, 1, Payload::Heartbeat)).unwrap(),
            vec![0; DEFAULT_MAX_LEN + 1],
        ];
        for b in &bad {
            raw.send_to(b, &path).unwrap();
        }
        let good = env(&m, 1, 2, Payload::Decision(9));
        raw.send_to(&wire::encode(&good).unwrap(), &path).unwrap();
        assert_eq!(a.recv(Duration::from_secs(5)).unwrap(), Some(good));
        let r = a.rejected();
        assert_eq!(
            (r.decode, r.version, r.mission, r.own, r.oversized),
            (2, 1, 1, 1, 1)
        );
        // Peer 1 never bound: skipped and counted.
        a.send(&env(&m, 0, 3, Payload::Heartbeat)).unwrap();
        assert_eq!(a.unreachable(), 1);
    }

    #[test]
    fn full_receivers_do_not_deadlock_two_senders() {
        // Both agents send more datagrams than a receive queue holds
        // (net.unix.max_dgram_qlen, 10 by default) before reading: each
        // send drains the own socket while it waits, so both finish and
        // every datagram arrives once, in order.
        let m = unique("full");
        let k = 200u64;
        let mut b = SocketLink::open(&m, 1, 2, DEFAULT_MAX_LEN).unwrap();
        let mut a = SocketLink::open(&m, 0, 2, DEFAULT_MAX_LEN).unwrap();
        let mission = m.clone();
        let t = std::thread::spawn(move || {
            for s in 0..k {
                b.send(&env(&mission, 1, s, Payload::Decision(s))).unwrap();
            }
            let got: Vec<u64> = (0..k)
                .map(|_| b.recv(Duration::from_secs(10)).unwrap().unwrap().step)
                .collect();
            (got, b)
        });
        for s in 0..k {
            a.send(&env(&m, 0, s, Payload::Decision(s))).unwrap();
        }
        let got: Vec<u64> = (0..k)
            .map(|_| a.recv(Duration::from_secs(10)).unwrap().unwrap().step)
            .collect();
        let (got_b, _b) = t.join().unwrap();
        let expected: Vec<u64> = (0..k).collect();
        assert_eq!(got, expected);
        assert_eq!(got_b, expected);
    }

    #[test]
    fn bad_arguments_are_errors() {
        assert!(matches!(
            SocketLink::open("x", 3, 3, DEFAULT_MAX_LEN),
            Err(SocketError::BadId { id: 3, n: 3 })
        ));
        assert!(matches!(
            SocketLink::open("x", 0, 3, 100),
            Err(SocketError::BadLimit(100))
        ));
        assert!(matches!(
            SocketLink::open("a/b", 0, 3, DEFAULT_MAX_LEN),
            Err(SocketError::Mission(_))
        ));
    }
}
