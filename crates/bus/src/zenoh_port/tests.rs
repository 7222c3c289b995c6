//! Two Zenoh sessions of one process on loopback, as two processes of a
//! mission would be: envelopes cross in both directions, hostile bytes
//! are dropped and counted per reason, the world services deliver, and a
//! closed session's token dies.

use std::time::{Duration, Instant};

use consensus::{Envelope, Link, PROTOCOL_VERSION, Payload, Phase};
use zenoh::Wait;

use super::*;
use crate::liveness::NodeLiveness;
use crate::mission::mission_hash;
use crate::port::ServiceSettings;
use crate::role::Role;
use crate::swarm::SWARM_SERVICE;
use crate::transport::{
    CommandSink, CommandSource, SenseSink, SenseSource, SwarmPort, ZenohOptions,
};
use crate::wire;
use crate::world::{CommandMsg, Motion, SenseMsg};

/// Longest any test waits for Zenoh to route (a failure, not a skip).
const ROUTE: Duration = Duration::from_secs(20);

fn unique(name: &str) -> String {
    format!("zt-{name}-{}", std::process::id())
}

fn envelope(mission: &str, sender: u32, step: u64) -> Envelope {
    Envelope {
        version: PROTOCOL_VERSION,
        mission: mission_hash(mission),
        step,
        phase: Phase::Decision,
        round: 1,
        sender,
        group: 0,
        position: [1.0, 2.0, 3.0],
        sent_us: 0,
        payload: Payload::Decision(step * 31 + u64::from(sender)),
    }
}

/// A node listening on a loopback port of its own, and one connected to it.
fn pair(mission: &str, roles: (Role, Role)) -> (ZenohNode, ZenohNode) {
    let settings = ServiceSettings::for_agents(4);
    // A port free right now (the launcher picks its endpoints the same way).
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .unwrap()
        .port();
    let at = format!("tcp/127.0.0.1:{port}");
    let a = ZenohNode::open(
        mission,
        roles.0,
        settings.clone(),
        &ZenohOptions {
            listen: vec![at.clone()],
            ..ZenohOptions::default()
        },
    )
    .unwrap();
    let b = ZenohNode::open(
        mission,
        roles.1,
        settings,
        &ZenohOptions {
            connect: vec![at],
            ..ZenohOptions::default()
        },
    )
    .unwrap();
    (a, b)
}

/// Sends `send()` until `recv()` yields something (declarations travel
/// asynchronously: a publication before the remote subscriber is known
/// is not delivered), at most [`ROUTE`].
fn until_routed<T>(mut send: impl FnMut(), mut recv: impl FnMut() -> Option<T>) -> T {
    let start = Instant::now();
    loop {
        send();
        if let Some(v) = recv() {
            return v;
        }
        assert!(start.elapsed() < ROUTE, "nothing routed within {ROUTE:?}");
    }
}

#[test]
fn envelopes_cross_and_hostile_bytes_are_dropped_and_counted() {
    let mission = unique("swarm");
    let (a, b) = pair(&mission, (Role::Agent(0), Role::Agent(1)));
    let mut la = a.swarm(0).unwrap();
    let mut lb = b.swarm(1).unwrap();
    // Step 0: routing probes, skipped below.
    until_routed(
        || la.send_envelope(&envelope(&mission, 0, 0)).unwrap(),
        || lb.recv_envelope(Duration::from_millis(50)).unwrap(),
    );
    until_routed(
        || lb.send_envelope(&envelope(&mission, 1, 0)).unwrap(),
        || la.recv_envelope(Duration::from_millis(50)).unwrap(),
    );
    let valid = envelope(&mission, 0, 10);
    la.send(&valid).unwrap();
    let next = |l: &mut ZenohSwarmLink| loop {
        let e = l.recv_envelope(ROUTE).unwrap().expect("an envelope");
        if e.step != 0 {
            break e;
        }
    };
    assert_eq!(next(&mut lb), valid);
    let back = envelope(&mission, 1, 11);
    Link::send(&mut lb, &back).unwrap();
    assert_eq!(next(&mut la), back);
    assert_eq!(lb.rejected().total(), 0);

    // Hostile bytes from a raw publisher of a's session on a key of its
    // own, without a size limit, then a valid marker on the same key: one
    // key's samples are taken in order, so once the marker is in every
    // hostile sample has been looked at.
    let raw = a
        .session()
        .declare_publisher(format!("{}/raw", a.key(SWARM_SERVICE)))
        .wait()
        .unwrap();
    let good = wire::encode(&valid).unwrap();
    let mut decode_bad: Vec<Vec<u8>> = vec![vec![]];
    decode_bad.extend((1..good.len()).step_by(7).map(|cut| good[..cut].to_vec()));
    decode_bad.push(vec![PROTOCOL_VERSION as u8, 255, 1, 2, 3, 4, 5, 6, 7]);
    let mut trailing = good.clone();
    trailing.push(0);
    decode_bad.push(trailing);
    let mut wrong_version = valid.clone();
    wrong_version.version = PROTOCOL_VERSION + 1;
    let hostile: Vec<Vec<u8>> = decode_bad
        .iter()
        .cloned()
        .chain([
            wire::encode(&wrong_version).unwrap(),
            wire::encode(&envelope("other-mission", 0, 12)).unwrap(),
            wire::encode(&envelope(&mission, 1, 13)).unwrap(), // b's own id
            vec![0u8; ServiceSettings::for_agents(4).swarm_slice_len + 1],
        ])
        .collect();
    for bytes in &hostile {
        raw.put(bytes.clone()).wait().unwrap();
    }
    let marker = envelope(&mission, 0, 14);
    raw.put(wire::encode(&marker).unwrap()).wait().unwrap();
    assert_eq!(next(&mut lb), marker);
    let r = lb.rejected();
    assert_eq!(r.decode, decode_bad.len() as u64, "{r:?}");
    assert_eq!(
        (r.version, r.mission, r.own, r.oversized),
        (1, 1, 1, 1),
        "{r:?}"
    );
    assert_eq!(r.total(), hostile.len() as u64);
    assert_eq!(SwarmPort::rejected(&lb), r);
    // Sending beyond the limit is refused before anything is published.
    assert!(matches!(
        la.send_raw(&[0u8; 9000]),
        Err(crate::error::SendError::TooLarge { .. })
    ));
    assert_eq!(la.max_message_len(), 8 * 1024 - crate::swarm::HEADER_SLACK);
}

#[test]
fn world_services_deliver_and_drop_foreign_samples() {
    let mission = unique("world");
    let (w, g) = pair(&mission, (Role::Worldsim, Role::Agent(2)));
    let sink = w.sense_sink(2).unwrap();
    let mut source = g.sense_source(2).unwrap();
    let msg = SenseMsg {
        step: 3,
        tick: 0,
        t: 0.5,
        id: 2,
        position: [1.0, 2.0, 3.0],
        velocity: [0.0; 3],
        scan: vec![[1.0, 2.0, 3.0]; 5760],
    };
    let got = until_routed(
        || sink.send(&msg).unwrap(),
        || source.recv(Duration::from_millis(50)).unwrap(),
    );
    assert_eq!(got, msg, "a full 16 × 360 scan crosses");
    assert_eq!(source.rejected(), 0);

    let mut cmds = w.command_source(&[2]).unwrap();
    let cmd = CommandMsg {
        step: 3,
        tick: 0,
        id: 2,
        motion: Motion::Hold,
    };
    let own = g.command_sink(2).unwrap();
    let got = until_routed(
        || own.send(&cmd).unwrap(),
        || cmds.recv(Duration::from_millis(50)).unwrap(),
    );
    assert_eq!(got.id, 2);
    // Another UAV's key, and a command naming another UAV on this key.
    let other = g.command_sink(3).unwrap();
    other
        .send(&CommandMsg {
            id: 3,
            ..cmd.clone()
        })
        .unwrap();
    own.send(&CommandMsg {
        id: 5,
        ..cmd.clone()
    })
    .unwrap();
    let marker = CommandMsg {
        step: 4,
        ..cmd.clone()
    };
    own.send(&marker).unwrap();
    loop {
        let m = cmds.recv(ROUTE).unwrap().expect("the marker");
        if m.step == 4 {
            break;
        }
    }
    // The other key's sample arrived before the marker (one link, in
    // order) and may still be queued: look at everything queued.
    assert_eq!(cmds.recv(Duration::ZERO).unwrap(), None);
    assert_eq!(cmds.rejected(), 2);
}

#[test]
fn a_closed_session_is_dead_to_the_others() {
    let mission = unique("alive");
    let (a, b) = pair(&mission, (Role::Agent(0), Role::Worldsim));
    let presence = b.presence();
    let state = |role: &Role| {
        presence
            .list()
            .into_iter()
            .find(|n| n.role.as_ref() == Some(role))
            .map(|n| (n.state, n.pid))
    };
    let wait_for = |role: Role, want: NodeLiveness| {
        let start = Instant::now();
        while state(&role).map(|s| s.0) != Some(want) {
            assert!(start.elapsed() < ROUTE, "{role:?} never {want:?}");
            std::thread::sleep(Duration::from_millis(5));
        }
    };
    wait_for(Role::Agent(0), NodeLiveness::Alive);
    assert_eq!(
        state(&Role::Agent(0)).unwrap().1,
        Some(std::process::id() as i32)
    );
    drop(a);
    wait_for(Role::Agent(0), NodeLiveness::Dead);
}

#[test]
fn session_config_takes_endpoints_files_and_refuses_bad_ones() {
    use super::node::session_config;
    let opts = ZenohOptions {
        listen: vec!["tcp/127.0.0.1:7447".into()],
        connect: vec!["tcp/127.0.0.1:7448".into(), "udp/127.0.0.1:7449".into()],
        ..ZenohOptions::default()
    };
    let c = session_config(&opts).unwrap();
    let get = |c: &zenoh::Config, key: &str| c.get_json(key).unwrap();
    assert_eq!(get(&c, "mode"), "\"peer\"");
    assert_eq!(get(&c, "listen/endpoints"), "[\"tcp/127.0.0.1:7447\"]");
    assert!(get(&c, "connect/endpoints").contains("udp/127.0.0.1:7449"));
    assert_eq!(get(&c, "scouting/multicast/enabled"), "false");
    let dir = std::env::temp_dir().join(unique("cfg"));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("peer.json5");
    std::fs::write(
        &good,
        "{ mode: \"peer\", scouting: { multicast: { enabled: true } } }",
    )
    .unwrap();
    let bad = dir.join("bad.json5");
    std::fs::write(&bad, "{ mode: ").unwrap();
    let from_file = ZenohOptions {
        config_file: Some(good),
        ..opts.clone()
    };
    let c = session_config(&from_file).unwrap();
    // Multicast scouting stays off unless asked for, whatever the file
    // says; the options' endpoints replace the file's.
    assert_eq!(get(&c, "scouting/multicast/enabled"), "false");
    assert_eq!(get(&c, "listen/endpoints"), "[\"tcp/127.0.0.1:7447\"]");
    let asked = ZenohOptions {
        scouting: true,
        ..from_file.clone()
    };
    assert_eq!(
        get(
            &session_config(&asked).unwrap(),
            "scouting/multicast/enabled"
        ),
        "true"
    );
    // No file, no endpoints: loopback only.
    let lo = session_config(&ZenohOptions::default()).unwrap();
    assert_eq!(get(&lo, "listen/endpoints"), "[\"tcp/127.0.0.1:0\"]");
    let e = session_config(&ZenohOptions {
        config_file: Some(bad),
        ..opts.clone()
    })
    .unwrap_err();
    assert!(matches!(e, crate::error::OpenError::ZenohConfig(_)), "{e}");
    let e = session_config(&ZenohOptions {
        listen: vec!["not an endpoint".into()],
        ..ZenohOptions::default()
    })
    .unwrap_err();
    assert!(matches!(e, crate::error::OpenError::ZenohConfig(_)), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
