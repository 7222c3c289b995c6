use formation::nalgebra::{Vector2, Vector3};
use formation::region::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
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

fn main() {
    let (seed, points, bounds) = forest();
    eprintln!("{} points", points.len());
    let obs = Obstacles {
        points,
        polytopes: Vec::new(),
    };
    for o in [MvieObjective::LogDet, MvieObjective::GeoMean] {
        let s = IrisSettings {
            mvie_objective: o,
            ..IrisSettings::default()
        };
        let r = iris(&seed, &obs, &bounds, &s).unwrap();
        let n = 200;
        let t = std::time::Instant::now();
        for _ in 0..n {
            iris(&seed, &obs, &bounds, &s).unwrap();
        }
        let ti = t.elapsed() / n;
        let t = std::time::Instant::now();
        for _ in 0..n {
            mvie(&r.polytope, &s.mvie_settings()).unwrap();
        }
        let tm = t.elapsed() / n;
        eprintln!(
            "{o:?}: iris {ti:?} one mvie {tm:?} rows {}",
            r.polytope.len()
        );
    }
}
