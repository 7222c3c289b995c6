//! One-hop latency of the swarm bus between two processes: a blocking
//! ping-pong of small envelopes; the reported time is one round trip
//! (two hops). The bench binary re-executes itself as the echo peer.

use std::time::{Duration, Instant};

use bus::{ServiceSettings, SwarmLink, mission_hash, remove_mission_files};
use consensus::{Envelope, PROTOCOL_VERSION, Payload, Phase};
use criterion::{Criterion, criterion_group};

const ECHO: &str = "BUS_BENCH_ECHO";

fn envelope(mission: &str, sender: u32, step: u64) -> Envelope {
    Envelope {
        version: PROTOCOL_VERSION,
        mission: mission_hash(mission),
        step,
        phase: Phase::Decision,
        round: 1,
        sender,
        group: 0,
        position: [0.0; 3],
        sent_us: 0,
        payload: Payload::Decision(step),
    }
}

fn echo(mission: &str) {
    let mut link = SwarmLink::open(mission, 1, ServiceSettings::for_agents(2)).unwrap();
    loop {
        // Announce until the first ping arrives (history 0), then echo.
        match link.recv_envelope(Duration::from_millis(20)).unwrap() {
            Some(e) if e.step == u64::MAX => return,
            Some(e) => link.send_envelope(&envelope(mission, 1, e.step)).unwrap(),
            None => link.send_envelope(&envelope(mission, 1, 0)).unwrap(),
        }
    }
}

fn one_hop(c: &mut Criterion) {
    let mission = format!("bench-{}", std::process::id());
    let mut link = SwarmLink::open(&mission, 0, ServiceSettings::for_agents(2)).unwrap();
    let mut child = std::process::Command::new(std::env::current_exe().unwrap())
        .env(ECHO, &mission)
        .spawn()
        .unwrap();
    // Wait until the peer is connected both ways.
    let end = Instant::now() + Duration::from_secs(10);
    loop {
        assert!(Instant::now() < end, "echo peer did not connect");
        link.send_envelope(&envelope(&mission, 0, 1)).unwrap();
        if let Some(e) = link.recv_envelope(Duration::from_millis(20)).unwrap()
            && e.step == 1
        {
            break;
        }
    }
    let mut step = 2;
    c.bench_function("swarm_round_trip_2_processes", |b| {
        b.iter(|| {
            step += 1;
            link.send_envelope(&envelope(&mission, 0, step)).unwrap();
            loop {
                let e = link.recv_envelope(Duration::from_secs(5)).unwrap().unwrap();
                if e.step == step {
                    break;
                }
            }
        })
    });
    link.send_envelope(&envelope(&mission, 0, u64::MAX))
        .unwrap();
    child.wait().unwrap();
    drop(link);
    remove_mission_files(&mission).unwrap();
}

criterion_group!(benches, one_hop);

fn main() {
    if let Ok(mission) = std::env::var(ECHO) {
        echo(&mission);
        return;
    }
    benches();
    criterion::Criterion::default()
        .configure_from_args()
        .final_summary();
}
