//! Region benches (§3.5): MVIE of a 30-facet 3-D polytope, IRIS in 2-D, and
//! IRIS in 3-D from a forest-like lidar scan (16 rings × 360 azimuths,
//! −30°..30°, range 4 m, vertical trunks + ground). The MVIE and the 3-D
//! IRIS run with the default dense barrier method and, as `…_clarabel`,
//! with the conic solve it replaced (the reference).

use criterion::{Criterion, criterion_group, criterion_main};
use formation::nalgebra::{Vector2, Vector3};
use formation::region::{
    IrisSettings, MvieObjective, MvieSettings, Obstacles, Polytope, iris, mvie, remove_redundant,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

/// 30 random tangent planes of the unit sphere.
fn polytope_30() -> Polytope<3> {
    let mut rng = ChaCha8Rng::seed_from_u64(30);
    let mut p = Polytope::new();
    while p.len() < 30 {
        let a = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if a.norm() > 0.1 && a.norm() <= 1.0 {
            p.push(a, a.norm() * rng.random_range(1.0..1.5));
        }
    }
    p
}

/// Lidar at `origin`: first hit of each ray with the ground (z = 0) or a
/// vertical cylinder `(cx, cy, r)`, within `range`.
fn forest_scan(origin: Vector3<f64>, trunks: &[(f64, f64, f64)], range: f64) -> Vec<Vector3<f64>> {
    let mut out = Vec::new();
    for ring in 0..16 {
        let el = (-30.0 + 60.0 * ring as f64 / 15.0_f64).to_radians();
        for az in 0..360 {
            let az = (az as f64).to_radians();
            let dir = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
            let mut t = if dir.z < 0.0 {
                -origin.z / dir.z
            } else {
                f64::INFINITY
            };
            for &(cx, cy, r) in trunks {
                // |o_xy + t d_xy − c|² = r²
                let (ox, oy) = (origin.x - cx, origin.y - cy);
                let a = dir.x * dir.x + dir.y * dir.y;
                let b = 2.0 * (ox * dir.x + oy * dir.y);
                let c = ox * ox + oy * oy - r * r;
                let disc = b * b - 4.0 * a * c;
                if a > 0.0 && disc >= 0.0 {
                    let t0 = (-b - disc.sqrt()) / (2.0 * a);
                    if t0 > 0.0 {
                        t = t.min(t0);
                    }
                }
            }
            if t <= range {
                out.push(origin + dir * t);
            }
        }
    }
    out
}

/// A dense stand: trunks of radius 0.2..0.45 m on a jittered 1.25 m grid,
/// with the waypoint 1.1 m ahead of the sensor kept clear.
fn forest() -> (Vector3<f64>, Vec<Vector3<f64>>, Polytope<3>) {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let origin = Vector3::new(0.0, 0.0, 1.5);
    let seed = Vector3::new(0.0, 1.1, 1.5);
    let mut trunks = Vec::new();
    for i in -4..=4 {
        for j in -4..=4 {
            let c = Vector2::new(
                1.25 * i as f64 + rng.random_range(-0.5..0.5),
                1.25 * j as f64 + rng.random_range(-0.5..0.5),
            );
            let r = rng.random_range(0.2..0.45);
            let clear = (c - origin.xy()).norm() > r + 0.5 && (c - seed.xy()).norm() > r + 0.6;
            if clear {
                trunks.push((c.x, c.y, r));
            }
        }
    }
    let points = forest_scan(origin, &trunks, 4.0);
    // sensing box around the sensor ∩ world (z ∈ [0, 8])
    let bounds = Polytope::from_box(&Vector3::new(-4.0, -4.0, 0.0), &Vector3::new(4.0, 4.0, 5.5));
    (seed, points, bounds)
}

fn benches(c: &mut Criterion) {
    let p30 = polytope_30();
    // The barrier method by its own name; the clarabel default beside it.
    let ms = MvieSettings {
        objective: MvieObjective::Barrier,
        ..MvieSettings::default()
    };
    let conic = MvieSettings {
        objective: MvieObjective::GeoMean,
        ..ms
    };
    c.bench_function("mvie_3d_30_facets", |b| {
        b.iter(|| mvie(black_box(&p30), &ms).unwrap())
    });
    c.bench_function("mvie_3d_30_facets_clarabel", |b| {
        b.iter(|| mvie(black_box(&p30), &conic).unwrap())
    });

    // 2-D: Table 3.7 obstacles as polytopes + 500 random points.
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let boxes = [
        (2.0, 1.0, 3.0, 6.0),
        (5.0, 5.0, 6.0, 6.0),
        (7.0, 1.0, 8.0, 6.0),
    ];
    let obs2 = Obstacles {
        points: (0..500)
            .map(|_| Vector2::new(rng.random_range(0.0..10.0), rng.random_range(0.0..7.0)))
            .filter(|p: &Vector2<f64>| (p - Vector2::new(5.0, 4.0)).norm() > 0.5)
            .collect(),
        polytopes: boxes
            .iter()
            .map(|&(x0, y0, x1, y1)| {
                vec![
                    Vector2::new(x0, y0),
                    Vector2::new(x1, y0),
                    Vector2::new(x1, y1),
                    Vector2::new(x0, y1),
                ]
            })
            .collect(),
    };
    let bounds2 = Polytope::from_box(&Vector2::new(0.0, 0.0), &Vector2::new(10.0, 7.0));
    let s = IrisSettings {
        mvie_objective: MvieObjective::Barrier,
        ..IrisSettings::default()
    };
    let seed2 = Vector2::new(5.0, 4.0);
    c.bench_function("iris_2d_500_points_3_boxes", |b| {
        b.iter(|| iris(black_box(&seed2), &obs2, &bounds2, &s).unwrap())
    });

    let (seed3, points, bounds3) = forest();
    let n = points.len();
    let obs3 = Obstacles {
        points,
        polytopes: Vec::new(),
    };
    let r = iris(&seed3, &obs3, &bounds3, &s).unwrap();
    eprintln!(
        "forest scan: {n} points, region {} rows, {} iterations, volumes {:?}",
        r.polytope.len(),
        r.iterations,
        r.volumes
    );
    c.bench_function("iris_3d_forest_scan", |b| {
        b.iter(|| iris(black_box(&seed3), &obs3, &bounds3, &s).unwrap())
    });
    let s_conic = IrisSettings {
        mvie_objective: MvieObjective::GeoMean,
        ..s
    };
    c.bench_function("iris_3d_forest_scan_clarabel", |b| {
        b.iter(|| iris(black_box(&seed3), &obs3, &bounds3, &s_conic).unwrap())
    });
    // The union of Alg. 3.4 before eq. 3-12's redundancy removal: the
    // 30-facet polytope, its box, and 10 rows implied by it (looser copies).
    let mut merged = polytope_30();
    for (a, b) in polytope_30().a.iter().zip(polytope_30().b.iter()).take(10) {
        merged.push(*a, b + 0.3);
    }
    let bx = Polytope::from_box(&Vector3::repeat(-3.0), &Vector3::repeat(3.0));
    for (a, b) in bx.a.iter().zip(&bx.b) {
        merged.push(*a, *b);
    }
    c.bench_function("remove_redundant_46_rows", |b| {
        b.iter(|| remove_redundant(black_box(&merged), 1e-9))
    });
}

criterion_group!(region, benches);
criterion_main!(region);
