//! The whole planning step of one agent at n = 6 on a forest-like scan
//! (16 rings × 360 azimuths within 4 m: trunks + ground), split into its
//! stages: direction costs, own IRIS region, optimization + assignment.
//!
//! `cargo bench -p formation --bench step`

use criterion::{Criterion, criterion_group, criterion_main};
use formation::direction;
use formation::nalgebra::Vector3;
use formation::shape::{self, Frame, ShapeKind};
use formation::step::{self, Member, PlannerParams};
use std::hint::black_box;

/// Ray casts of a 16 × 360 lidar at `o` against vertical cylinders
/// `(x, y, r)` and the ground z = 0, hits within 4 m.
fn scan(o: &Vector3<f64>, trunks: &[(f64, f64, f64)]) -> Vec<Vector3<f64>> {
    let mut out = Vec::new();
    for ch in 0..16 {
        let el = (-30.0 + 60.0 * ch as f64 / 15.0_f64).to_radians();
        for k in 0..360 {
            let az = (k as f64).to_radians();
            let d = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
            let mut best = 4.0;
            if d.z < 0.0 {
                best = f64::min(best, -o.z / d.z);
            }
            for &(x, y, r) in trunks {
                let (px, py) = (o.x - x, o.y - y);
                let a = d.x * d.x + d.y * d.y;
                let b = 2.0 * (px * d.x + py * d.y);
                let c = px * px + py * py - r * r;
                let disc = b * b - 4.0 * a * c;
                if a > 0.0 && disc >= 0.0 {
                    let t = (-b - disc.sqrt()) / (2.0 * a);
                    if t > 0.0 {
                        best = f64::min(best, t);
                    }
                }
            }
            if best < 4.0 {
                out.push(o + d * best);
            }
        }
    }
    out
}

fn params() -> PlannerParams {
    PlannerParams::table_4_1(
        Vector3::new(17.5, 40.0, 1.57),
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(35.0, 45.0, 8.0),
    )
}

fn bench(c: &mut Criterion) {
    let p = params();
    let trunks = [
        (15.3, 13.0, 0.3),
        (20.1, 12.4, 0.35),
        (17.4, 15.5, 0.4),
        (13.9, 9.5, 0.2),
        (21.0, 8.8, 0.25),
    ];
    let center = Vector3::new(17.5, 10.0, 1.57);
    let frame = Frame::towards(&center, &p.goal).unwrap();
    let positions = shape::vertices(ShapeKind::Polygon, 6, &center, 1.4, 0.0, &frame);
    let scans: Vec<Vec<Vector3<f64>>> = positions.iter().map(|q| scan(q, &trunks)).collect();
    let members: Vec<Member> = positions
        .iter()
        .zip(&scans)
        .enumerate()
        .map(|(i, (q, s))| {
            let r = direction::ranges(s, q, &p.headings, &p.direction);
            Member {
                id: i as u32,
                position: *q,
                obstacle: direction::obstacle_costs(&r, &p.direction),
                passage: None,
                velocity: Vector3::zeros(),
            }
        })
        .collect();
    let own = &scans[0];
    eprintln!("scan of agent 0: {} points", own.len());
    let mut g = c.benchmark_group("step_n6_forest");
    g.bench_function("costs", |b| {
        b.iter(|| {
            let r = direction::ranges(black_box(own), &positions[0], &p.headings, &p.direction);
            direction::obstacle_costs(&r, &p.direction)
        })
    });
    let dir = step::direction_step(&members, true, None, false, &p);
    g.bench_function("direction_split", |b| {
        b.iter(|| step::direction_step(black_box(&members), true, None, false, &p))
    });
    g.bench_function("iris", |b| {
        b.iter(|| {
            step::own_region(black_box(own), &[], 0.7, &positions[0], &dir.waypoint, &p).unwrap()
        })
    });
    let region = step::own_region(own, &[], 0.7, &positions[0], &dir.waypoint, &p).unwrap();
    g.bench_function("optimize_assign", |b| {
        b.iter(|| step::formation_step(black_box(&members), &dir, &region, None, true, &p))
    });
    g.bench_function("whole_step", |b| {
        b.iter(|| {
            let r = direction::ranges(black_box(own), &positions[0], &p.headings, &p.direction);
            let _row = direction::obstacle_costs(&r, &p.direction);
            let dir = step::direction_step(&members, true, None, false, &p);
            let region = step::own_region(own, &[], 0.7, &positions[0], &dir.waypoint, &p).unwrap();
            step::formation_step(&members, &dir, &region, None, true, &p)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
