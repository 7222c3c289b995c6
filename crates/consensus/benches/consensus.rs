//! One Alg. 3.1 exchange (m = 360 headings, Delta and Full) among n agents
//! on threads over the in-process hub, complete graph (d = 1) and a line
//! (d = n − 1). Measures protocol + channel cost, not iceoryx2.
//!
//! And the round context every agent builds before each exchange
//! (`RoundCtx::new`: the §3.1.7 graph, its neighbours and the diameter
//! `d`) for a one-hop group and a 1 m hexagonal lattice at r_com 1.05 m.
//!
//! And one agent's Alg. 3.4 union in a one-hop exchange (`union_absorb`):
//! its own rows, then every other agent's payload of 20–60 random planes
//! and the six world bounds, then the round's end, as `launcher bench
//! consensus` feeds it (the protocol's CPU, without a link).

use std::time::Duration;

use consensus::testing::Hub;
use consensus::{
    CostRow, Dissemination, Header, HyperplaneUnion, Inbox, MaxMerge, Membership, Payload, Phase,
    Protocol, RoundCtx, RowCap, SystemClock, run_exchange,
};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};

/// A row with an obstacle in 60 of 360 bins.
fn row(i: u32, pos: [f64; 3]) -> CostRow {
    // 6k + i (mod 360) are distinct for k < 60.
    let mut bins: Vec<(u16, f64)> = (0..60u16)
        .map(|k| ((k * 6 + (i % 360) as u16) % 360, 1.0 + f64::from(k)))
        .collect();
    bins.sort_by_key(|b| b.0);
    CostRow {
        robot: i,
        position: pos,
        bins,
    }
}

fn exchange(n: u32, spacing: f64, mode: Dissemination) {
    let members: Vec<(u32, [f64; 3])> = (0..n)
        .map(|i| (i, [i as f64 * spacing, 0.0, 0.0]))
        .collect();
    let ids: Vec<u32> = members.iter().map(|m| m.0).collect();
    let membership = Membership::new(members.clone());
    let links = Hub::endpoints(&ids, 64 * 1024);
    std::thread::scope(|s| {
        for (&(id, pos), mut link) in members.iter().zip(links) {
            let (membership, ids) = (&membership, &ids);
            s.spawn(move || {
                let clock = SystemClock::new();
                let header = Header {
                    mission: 1,
                    step: 1,
                    phase: Phase::Costs,
                    me: id,
                    group: 0,
                    position: pos,
                };
                let ctx =
                    RoundCtx::new(header, membership, 1.5, Duration::from_secs(5), &clock).unwrap();
                let mut m = MaxMerge::new(row(id, pos), 360, ids.iter().copied(), mode).unwrap();
                run_exchange(&mut link, &ctx, &mut m, &mut Inbox::default()).unwrap();
                assert!(m.missing().is_empty());
            });
        }
    });
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("alg_3_1_exchange");
    g.sample_size(20);
    for n in [6u32, 24] {
        for (name, mode) in [
            ("delta", Dissemination::Delta),
            ("full", Dissemination::Full),
        ] {
            g.bench_with_input(
                BenchmarkId::new(format!("complete_{name}"), n),
                &n,
                |b, &n| b.iter(|| exchange(n, 0.01, mode)),
            );
            g.bench_with_input(BenchmarkId::new(format!("line_{name}"), n), &n, |b, &n| {
                b.iter(|| exchange(n, 1.0, mode))
            });
        }
    }
    g.finish();

    let mut g = c.benchmark_group("round_ctx");
    let clock = SystemClock::new();
    for n in [6u32, 24, 96] {
        for (name, spacing, r_com) in [("one_hop", 1.0, 1000.0), ("lattice", 1.0, 1.05)] {
            let membership = Membership::new(lattice(n, spacing));
            let header = Header {
                mission: 1,
                step: 1,
                phase: Phase::Costs,
                me: n / 2,
                group: 0,
                position: [0.0; 3],
            };
            g.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
                b.iter(|| {
                    RoundCtx::new(header, &membership, r_com, Duration::from_secs(5), &clock)
                        .unwrap()
                        .rounds
                })
            });
        }
    }
    g.finish();

    let mut g = c.benchmark_group("union_absorb");
    for n in [24u32, 96] {
        let own: Vec<Vec<[f64; 4]>> = (0..n)
            .map(|i| planes(i, 20 + (i as usize * 7) % 41))
            .collect();
        let cap = RowCap {
            max_rows: 66 * n as usize,
            reference: [0.0; 3],
        };
        g.bench_with_input(BenchmarkId::new("one_hop", n), &n, |b, _| {
            b.iter(|| {
                let mut u = HyperplaneUnion::new(&own[0], Dissemination::Delta, 0.0, cap).unwrap();
                for rows in &own[1..] {
                    u.absorb(1, &Payload::Region(rows.clone())).unwrap();
                }
                u.end_round(1);
                u.rows().len()
            })
        });
    }
    g.finish();
}

/// Agent `i`'s `k` planes 1–3 m around a point of its own, by a small
/// deterministic generator, and the six world bounds every agent shares,
/// sorted as the union sends them.
fn planes(i: u32, k: usize) -> Vec<[f64; 4]> {
    let mut s = 0x9E37_79B9_7F4A_7C15u64 ^ u64::from(i);
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let c = [f64::from(i), 0.5 * f64::from(i % 7), 1.0];
    let mut rows: Vec<[f64; 4]> = (0..k)
        .map(|_| {
            let z = 2.0 * next() - 1.0;
            let phi = std::f64::consts::TAU * next();
            let r = (1.0 - z * z).sqrt();
            let a = [r * phi.cos(), r * phi.sin(), z];
            let b = a[0] * c[0] + a[1] * c[1] + a[2] * c[2] + 1.0 + 2.0 * next();
            [a[0], a[1], a[2], b]
        })
        .collect();
    for (axis, sign, b) in [
        (0, 1.0, 200.0),
        (0, -1.0, 10.0),
        (1, 1.0, 200.0),
        (1, -1.0, 10.0),
        (2, 1.0, 8.0),
        (2, -1.0, 0.0),
    ] {
        let mut r = [0.0; 4];
        r[axis] = sign;
        r[3] = b;
        rows.push(r);
    }
    // As a sender sends them: in the union's canonical order.
    rows.sort_by(|p, q| {
        p.iter()
            .zip(q)
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    rows
}

/// `n` agents on a hexagonal lattice of `spacing` m, rows of 10.
fn lattice(n: u32, spacing: f64) -> Vec<(u32, [f64; 3])> {
    (0..n)
        .map(|i| {
            let (r, c) = (f64::from(i / 10), f64::from(i % 10));
            let x = (c + 0.5 * (r % 2.0)) * spacing;
            (i, [x, r * spacing * 0.75f64.sqrt(), 0.0])
        })
        .collect()
}

criterion_group!(benches, bench);
criterion_main!(benches);
