//! One `optimize_formation` for n = 6 in a region of 40 rows (a box plus 34
//! random cuts near the waypoint that the nominal hexagon violates).
//! Run: `cargo bench -p formation --bench optimize`.

use criterion::{Criterion, criterion_group, criterion_main};
use formation::optimize::{FormationInput, SqpSettings, Weights, optimize_formation};
use formation::region::Polytope;
use formation::shape::{Frame, ShapeKind};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

/// A 40-row region around `w`: box ±(3, 3, 2) and 34 cuts at 1.1 … 2.6 m.
fn region(seed: u64, w: &Vector3<f64>) -> Polytope<3> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut p = Polytope::from_box(
        &(w - Vector3::new(3.0, 3.0, 2.0)),
        &(w + Vector3::new(3.0, 3.0, 2.0)),
    );
    while p.len() < 40 {
        let a = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-0.4..0.4),
        );
        if a.norm() > 0.3 {
            let a = a.normalize();
            p.push(a, a.dot(w) + rng.random_range(1.1..2.6));
        }
    }
    p
}

fn bench(c: &mut Criterion) {
    let w = Vector3::new(17.5, 12.0, 2.0);
    let regions: Vec<Polytope<3>> = (0..8).map(|s| region(s, &w)).collect();
    let input = |r| FormationInput {
        kind: ShapeKind::Polygon,
        n: 6,
        frame: Frame::from_heading(std::f64::consts::FRAC_PI_2),
        waypoint: w,
        region: r,
        shrink: 0.2,
        weights: Weights {
            w_t: 1.0,
            w_s: 0.5,
            w_r: 0.45,
        },
        s_pref: 1.4,
        s_lower: 1.0,
        theta_pref: 0.0,
        theta_max: 1.2,
        switch_cost: 2.0,
        preferred: ShapeKind::Polygon,
        prev_rotation: 0.0,
    };
    let settings = SqpSettings::default();
    for (k, r) in regions.iter().enumerate() {
        let sol = optimize_formation(&input(r), &settings);
        match &sol {
            Ok(s) => eprintln!(
                "region {k}: J = {:.5}, s = {:.4}, θ = {:.4}, converged = {}",
                s.cost, s.size, s.rotation, s.converged
            ),
            Err(e) => eprintln!("region {k}: {e}"),
        }
    }
    let mut g = c.benchmark_group("optimize_formation");
    for (k, r) in regions.iter().enumerate().take(4) {
        g.bench_function(format!("n6_rows40_{k}"), |b| {
            b.iter(|| optimize_formation(black_box(&input(r)), &settings))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
