//! One Alg. 3.1 exchange (m = 360 headings, Delta and Full) among n agents
//! on threads over the in-process hub, complete graph (d = 1) and a line
//! (d = n − 1). Measures protocol + channel cost, not iceoryx2.

use std::time::Duration;

use consensus::testing::Hub;
use consensus::{
    CostRow, Dissemination, Header, Inbox, MaxMerge, Membership, Phase, RoundCtx, SystemClock,
    run_exchange,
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
}

criterion_group!(benches, bench);
criterion_main!(benches);
