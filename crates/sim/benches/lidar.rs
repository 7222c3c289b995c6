//! One 16 × 360 scan in a 40-tree forest with 5 other UAVs nearby.

use criterion::{Criterion, criterion_group, criterion_main};
use sim::nalgebra::{Vector2, Vector3};
use sim::{Lidar, LidarParams, Obstacle, World};

/// 40 trees on a jittered 8 × 5 grid over 5..30 × 8..38 m (deterministic).
fn forest() -> World {
    let mut obstacles = Vec::new();
    for i in 0..8 {
        for j in 0..5 {
            let k = (i * 5 + j) as f64;
            let jitter = Vector2::new((k * 1.7).sin(), (k * 2.3).cos()) * 0.8;
            obstacles.push(Obstacle::Cylinder {
                center: Vector2::new(5.0 + 3.5 * i as f64, 8.0 + 7.5 * j as f64) + jitter,
                radius: 0.15 + 0.25 * (0.5 + 0.5 * (k * 0.9).sin()),
                height: 8.0,
            });
        }
    }
    World {
        min: Vector3::zeros(),
        max: Vector3::new(35.0, 45.0, 8.0),
        ground: true,
        obstacles,
    }
}

fn bench(c: &mut Criterion) {
    let world = forest();
    let lidar = Lidar::new(LidarParams::default()).expect("default lidar");
    let origin = Vector3::new(17.5, 14.0, 1.57);
    let others: Vec<Vector3<f64>> = (0..5)
        .map(|k| origin + Vector3::new(1.4 * (k as f64).cos(), 1.4 * (k as f64).sin(), 0.0))
        .collect();
    let mut out = Vec::new();
    c.bench_function("scan_16x360_forest40", |b| {
        b.iter(|| {
            lidar.scan_world_into(&world, &origin, &others, 0.2, &mut out);
            out.len()
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
