//! Linear bottleneck assignment (§3.7) on random UAV → target distances.
//!
//! `cargo bench -p formation --bench assign`

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use formation::assign::{bottleneck_assignment, distance_matrix};
use formation::nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `n` UAVs and `n` targets uniformly in a 20 × 20 × 4 m box.
fn instance(n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pt = || {
        Vector3::new(
            rng.random_range(0.0..20.0),
            rng.random_range(0.0..20.0),
            rng.random_range(0.0..4.0),
        )
    };
    let uavs: Vec<_> = (0..n).map(|_| pt()).collect();
    let targets: Vec<_> = (0..n).map(|_| pt()).collect();
    distance_matrix(&uavs, &targets)
}

fn lbap(c: &mut Criterion) {
    let mut group = c.benchmark_group("lbap");
    for n in [6, 24, 100] {
        let cost = instance(n, n as u64);
        group.bench_with_input(BenchmarkId::from_parameter(n), &cost, |b, cost| {
            b.iter(|| bottleneck_assignment(std::hint::black_box(cost)).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, lbap);
criterion_main!(benches);
