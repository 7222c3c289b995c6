//! Properties and known answers of the region module (§3.5, IRIS).

use formation::nalgebra::{SVector, Vector2, Vector3};
use formation::region::{
    Ellipsoid, IrisRegion, IrisSettings, MvieObjective, Obstacles, Polytope, RegionError, iris,
    remove_redundant,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Vertices of the axis-aligned box `lo..hi`.
fn box_vertices<const D: usize>(
    lo: &SVector<f64, D>,
    hi: &SVector<f64, D>,
) -> Vec<SVector<f64, D>> {
    (0..1usize << D)
        .map(|m| SVector::from_fn(|k, _| if m >> k & 1 == 1 { hi[k] } else { lo[k] }))
        .collect()
}

/// Unit vectors spread over the sphere (2-D: circle) for boundary samples.
fn directions<const D: usize>(rng: &mut ChaCha8Rng, n: usize) -> Vec<SVector<f64, D>> {
    let mut out: Vec<SVector<f64, D>> = (0..D)
        .flat_map(|k| {
            let mut e = SVector::<f64, D>::zeros();
            e[k] = 1.0;
            [e, -e]
        })
        .collect();
    while out.len() < n {
        let v = SVector::<f64, D>::from_fn(|_, _| rng.random_range(-1.0..1.0));
        if v.norm() > 1e-3 && v.norm() <= 1.0 {
            out.push(v / v.norm());
        }
    }
    out
}

/// The properties every IRIS result must have (DESIGN §4).
fn check_region<const D: usize>(
    r: &IrisRegion<D>,
    seed: &SVector<f64, D>,
    obstacles: &Obstacles<D>,
    bounds: &Polytope<D>,
    rng: &mut ChaCha8Rng,
) {
    let p = &r.polytope;
    // bounds rows are part of the result
    for (a, b) in bounds.a.iter().zip(&bounds.b) {
        assert!(p.a.iter().zip(&p.b).any(|(x, y)| x == a && y == b));
    }
    // seed inside
    assert!(p.slack(seed) >= 0.0, "seed slack {}", p.slack(seed));
    // no obstacle point strictly inside: some row is violated by ≥ 0
    for q in &obstacles.points {
        assert!(p.slack(q) <= 0.0, "point {q:?} inside by {}", p.slack(q));
    }
    // polytope obstacles: one row has every vertex on its far side, and
    // random interior samples are outside
    for vs in &obstacles.polytopes {
        let separated =
            p.a.iter()
                .zip(&p.b)
                .any(|(a, b)| vs.iter().all(|v| a.dot(v) >= *b));
        assert!(separated, "obstacle {vs:?} not separated by a single row");
        for _ in 0..20 {
            let mut w: Vec<f64> = vs.iter().map(|_| rng.random_range(0.0..1.0)).collect();
            let s: f64 = w.iter().sum();
            w.iter_mut().for_each(|x| *x /= s);
            let x = vs
                .iter()
                .zip(&w)
                .fold(SVector::<f64, D>::zeros(), |acc, (v, l)| acc + v * *l);
            assert!(p.slack(&x) <= 1e-12);
        }
    }
    // inscribed ellipsoid inside the polytope (boundary samples)
    let e: &Ellipsoid<D> = &r.ellipsoid;
    for u in directions::<D>(rng, 200) {
        let x = e.l * u + e.center;
        assert!(
            p.slack(&x) >= -1e-9,
            "ellipsoid boundary outside by {}",
            -p.slack(&x)
        );
    }
    // volumes never shrink, one per iteration, last one is the ellipsoid's
    assert_eq!(r.volumes.len(), r.iterations);
    assert!(r.iterations >= 1);
    for w in r.volumes.windows(2) {
        assert!(w[1] >= w[0] * (1.0 - 1e-9), "volumes {:?}", r.volumes);
    }
    assert!((r.volumes.last().unwrap() - e.volume()).abs() <= 1e-12 * e.volume());
}

fn random_instance<const D: usize>(
    rng: &mut ChaCha8Rng,
) -> (SVector<f64, D>, Obstacles<D>, Polytope<D>) {
    let size = 10.0;
    let bounds = Polytope::from_box(&SVector::zeros(), &SVector::repeat(size));
    let seed = SVector::<f64, D>::from_fn(|_, _| rng.random_range(2.0..8.0));
    let n_points = rng.random_range(0..300);
    let mut points = Vec::new();
    while points.len() < n_points {
        let q = SVector::<f64, D>::from_fn(|_, _| rng.random_range(-1.0..size + 1.0));
        if (q - seed).norm() > 0.2 {
            points.push(q);
        }
    }
    let n_boxes = rng.random_range(0..6);
    let mut polytopes = Vec::new();
    while polytopes.len() < n_boxes {
        let lo = SVector::<f64, D>::from_fn(|_, _| rng.random_range(0.0..size));
        let hi = lo + SVector::<f64, D>::from_fn(|_, _| rng.random_range(0.2..3.0));
        let inflated = Polytope::from_box(&(lo.add_scalar(-0.1)), &hi.add_scalar(0.1));
        if !inflated.contains(&seed, 0.0) {
            polytopes.push(box_vertices(&lo, &hi));
        }
    }
    (seed, Obstacles { points, polytopes }, bounds)
}

fn random_properties<const D: usize>(seed0: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed0);
    for _ in 0..25 {
        let (seed, obstacles, bounds) = random_instance::<D>(&mut rng);
        let r = iris(&seed, &obstacles, &bounds, &IrisSettings::default()).unwrap();
        check_region(&r, &seed, &obstacles, &bounds, &mut rng);
    }
}

/// IRIS with the dense barrier MVIE (default) and with clarabel's conic
/// solve (the reference) on the same random instances: the same number of
/// rounds and the same ellipsoid volumes within 1e-5 relative (each round's
/// planes depend on the previous ellipsoid, so the MVIE's 1e-7 differences
/// carry over).
#[test]
fn iris_barrier_and_clarabel_agree() {
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let conic = IrisSettings {
        mvie_objective: MvieObjective::GeoMean,
        solver_tol: 1e-10,
        solver_max_iter: 200,
        ..IrisSettings::default()
    };
    for case in 0..25 {
        let (seed, obstacles, bounds) = random_instance::<3>(&mut rng);
        let barrier = IrisSettings {
            mvie_objective: MvieObjective::Barrier,
            ..IrisSettings::default()
        };
        let fast = iris(&seed, &obstacles, &bounds, &barrier).unwrap();
        let reference = iris(&seed, &obstacles, &bounds, &conic).unwrap();
        check_region(&fast, &seed, &obstacles, &bounds, &mut rng);
        assert_eq!(fast.iterations, reference.iterations, "case {case}");
        for (f, r) in fast.volumes.iter().zip(&reference.volumes) {
            assert!(((f - r) / r).abs() <= 1e-5, "case {case}: {f} vs {r}");
        }
    }
}

#[test]
fn iris_random_2d_properties() {
    random_properties::<2>(7);
}

#[test]
fn iris_random_3d_properties() {
    random_properties::<3>(11);
}

#[test]
fn iris_random_properties_many_iterations() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let settings = IrisSettings {
        max_iterations: 10,
        volume_tol: 0.0,
        ..IrisSettings::default()
    };
    for _ in 0..20 {
        let (seed, obstacles, bounds) = random_instance::<2>(&mut rng);
        let r = iris(&seed, &obstacles, &bounds, &settings).unwrap();
        check_region(&r, &seed, &obstacles, &bounds, &mut rng);
    }
}

/// Walls of thickness 0.5 around the void `lo..hi`, overlapping at the corners.
fn walls<const D: usize>(lo: &SVector<f64, D>, hi: &SVector<f64, D>) -> Vec<Vec<SVector<f64, D>>> {
    let mut out = Vec::new();
    for k in 0..D {
        for upper in [false, true] {
            let mut wl = lo.add_scalar(-0.5);
            let mut wh = hi.add_scalar(0.5);
            if upper {
                wl[k] = hi[k];
            } else {
                wh[k] = lo[k];
            }
            out.push(box_vertices(&wl, &wh));
        }
    }
    out
}

/// The void's faces `±x_k ≤ ±(hi|lo)_k` in canonical order must be the
/// region's non-redundant rows.
fn void_known_answer<const D: usize>(
    lo: SVector<f64, D>,
    hi: SVector<f64, D>,
    seed: SVector<f64, D>,
) {
    let obstacles = Obstacles {
        points: Vec::new(),
        polytopes: walls(&lo, &hi),
    };
    let bounds = Polytope::from_box(&lo.add_scalar(-3.0), &hi.add_scalar(3.0));
    let r = iris(&seed, &obstacles, &bounds, &IrisSettings::default()).unwrap();
    let rows = remove_redundant(&r.polytope, 1e-9);
    assert_eq!(rows.len(), 2 * D, "{rows:?}");
    let want = Polytope::from_box(&lo, &hi);
    for (a, b) in want.a.iter().zip(&want.b) {
        let hit = rows
            .a
            .iter()
            .zip(&rows.b)
            .any(|(x, y)| (x - a).amax() < 1e-3 && (y - b).abs() < 1e-3);
        assert!(hit, "face {a:?} ≤ {b} missing from {rows:?}");
    }
}

#[test]
fn iris_void_2d_is_the_box() {
    void_known_answer(
        Vector2::new(1.0, 2.0),
        Vector2::new(3.0, 5.0),
        Vector2::new(1.5, 3.0),
    );
}

#[test]
fn iris_void_3d_is_the_box() {
    void_known_answer(
        Vector3::new(1.0, 2.0, 0.5),
        Vector3::new(3.0, 5.0, 2.0),
        Vector3::new(2.5, 2.5, 1.0),
    );
}

/// Table 3.7: obstacles as `[x0, x1] × [y0, y1]` from centre, width (X), length (Y).
fn table_3_7_obstacles() -> Vec<Vec<Vector2<f64>>> {
    [
        (2.5, 3.5, 1.0, 5.0),
        (5.5, 5.5, 1.0, 1.0),
        (7.5, 3.5, 1.0, 5.0),
    ]
    .iter()
    .map(|&(cx, cy, w, l)| {
        box_vertices(
            &Vector2::new(cx - w / 2.0, cy - l / 2.0),
            &Vector2::new(cx + w / 2.0, cy + l / 2.0),
        )
    })
    .collect()
}

#[test]
fn table_3_6_iris_example() {
    let mut rng = ChaCha8Rng::seed_from_u64(36);
    let bounds = Polytope::from_box(&Vector2::new(0.0, 0.0), &Vector2::new(10.0, 7.0));
    let waypoint = Vector2::new(5.0, 4.0);
    let all = Obstacles {
        points: Vec::new(),
        polytopes: table_3_7_obstacles(),
    };
    let r = iris(&waypoint, &all, &bounds, &IrisSettings::default()).unwrap();
    check_region(&r, &waypoint, &all, &bounds, &mut rng);

    // Per UAV (detection radius 1.9 m): UAV 1 sees obstacle 1, UAV 2 sees
    // obstacle 3, UAV 3 sees obstacle 2. The union (eq. 3-12) keeps the
    // waypoint and excludes every obstacle.
    let seen = [vec![0usize], vec![2], vec![1]];
    let mut union = Polytope::new();
    for s in &seen {
        let obs = Obstacles {
            points: Vec::new(),
            polytopes: s.iter().map(|&k| all.polytopes[k].clone()).collect(),
        };
        let ri = iris(&waypoint, &obs, &bounds, &IrisSettings::default()).unwrap();
        check_region(&ri, &waypoint, &obs, &bounds, &mut rng);
        union.a.extend(ri.polytope.a.iter().copied());
        union.b.extend(ri.polytope.b.iter().copied());
    }
    let merged = remove_redundant(&union, 1e-9);
    assert!(merged.slack(&waypoint) > 0.0);
    for vs in &all.polytopes {
        for _ in 0..50 {
            let t = Vector2::new(rng.random_range(0.0..1.0), rng.random_range(0.0..1.0));
            let x = vs[0] + (vs[3] - vs[0]).component_mul(&t);
            assert!(merged.slack(&x) <= 1e-12);
        }
    }
}

#[test]
fn table_3_6_uav3_region_has_y_le_5() {
    // Obstacle 2 ([5, 6] × [5, 6]) alone: its nearest point to the waypoint
    // (5, 4), and to the centre (5, 2.5) of the next ellipse in the metric of
    // that axis-aligned ellipse, is (5, 5) with normal (0, 1), so the region
    // is the bounds cut by y ≤ 5 (A₂, b₂ of the thesis).
    let bounds = Polytope::from_box(&Vector2::new(0.0, 0.0), &Vector2::new(10.0, 7.0));
    let obs = Obstacles {
        points: Vec::new(),
        polytopes: vec![table_3_7_obstacles()[1].clone()],
    };
    let r = iris(
        &Vector2::new(5.0, 4.0),
        &obs,
        &bounds,
        &IrisSettings::default(),
    )
    .unwrap();
    let rows = remove_redundant(&r.polytope, 1e-9);
    assert_eq!(rows.len(), 4, "{rows:?}");
    let hit = rows
        .a
        .iter()
        .zip(&rows.b)
        .any(|(a, b)| (a - Vector2::new(0.0, 1.0)).amax() < 1e-6 && (b - 5.0).abs() < 1e-6);
    assert!(hit, "{rows:?}");
    // the ellipse of [0, 10] × [0, 5]: half-axes 5 and 2.5
    let m = r.ellipsoid.l * r.ellipsoid.l.transpose();
    assert!(
        (m[(0, 0)] - 25.0).abs() < 1e-3 && (m[(1, 1)] - 6.25).abs() < 1e-3,
        "{m}"
    );
}

#[test]
fn iris_point_cloud_box_void() {
    // Lidar-like points on the faces of [0, 2] × [0, 1] × [0, 1]: the
    // region stays inside the box and contains its inner part.
    let mut points = Vec::new();
    let n = 20;
    for i in 0..=n {
        for j in 0..=n {
            let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
            for (x, y, z) in [
                (0.0, s, t),
                (2.0, s, t),
                (2.0 * s, 0.0, t),
                (2.0 * s, 1.0, t),
                (2.0 * s, t, 0.0),
                (2.0 * s, t, 1.0),
            ] {
                points.push(Vector3::new(x, y, z));
            }
        }
    }
    let obstacles = Obstacles {
        points,
        polytopes: Vec::new(),
    };
    let bounds = Polytope::from_box(&Vector3::repeat(-1.0), &Vector3::repeat(3.0));
    let seed = Vector3::new(0.7, 0.5, 0.5);
    let r = iris(&seed, &obstacles, &bounds, &IrisSettings::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    check_region(&r, &seed, &obstacles, &bounds, &mut rng);
    // the ellipsoid of the box has half-axes (1, 0.5, 0.5) and volume
    // 4/3 π · 0.25; the sampled walls allow nearly that
    let full = 4.0 / 3.0 * std::f64::consts::PI * 0.25;
    assert!(r.ellipsoid.volume() > 0.8 * full && r.ellipsoid.volume() <= full * (1.0 + 1e-6));
}

#[test]
fn iris_errors() {
    let bounds = Polytope::from_box(&Vector2::new(0.0, 0.0), &Vector2::new(4.0, 4.0));
    let s = IrisSettings::default();
    let seed = Vector2::new(1.0, 1.0);
    let at_seed = Obstacles {
        points: vec![Vector2::new(3.0, 3.0), seed],
        polytopes: Vec::new(),
    };
    assert_eq!(
        iris(&seed, &at_seed, &bounds, &s),
        Err(RegionError::SeedInObstacle)
    );
    let around = Obstacles {
        points: Vec::new(),
        polytopes: vec![box_vertices(
            &Vector2::new(0.5, 0.5),
            &Vector2::new(1.5, 2.0),
        )],
    };
    assert_eq!(
        iris(&seed, &around, &bounds, &s),
        Err(RegionError::SeedInObstacle)
    );
    let none = Obstacles::default();
    assert_eq!(
        iris(&Vector2::new(5.0, 1.0), &none, &bounds, &s),
        Err(RegionError::SeedOutsideBounds)
    );
    assert!(matches!(
        iris(&Vector2::new(f64::NAN, 1.0), &none, &bounds, &s),
        Err(RegionError::NonFinite(_))
    ));
    let nan_pt = Obstacles {
        points: vec![Vector2::new(f64::NAN, 0.0)],
        polytopes: Vec::new(),
    };
    assert!(matches!(
        iris(&seed, &nan_pt, &bounds, &s),
        Err(RegionError::NonFinite(_))
    ));
    assert_eq!(
        iris(&seed, &none, &Polytope::new(), &s),
        Err(RegionError::Unbounded)
    );
    let bad = IrisSettings {
        initial_radius: -1.0,
        ..s
    };
    assert!(matches!(
        iris(&seed, &none, &bounds, &bad),
        Err(RegionError::InvalidSettings(_))
    ));
    let bad = IrisSettings {
        max_iterations: 0,
        ..s
    };
    assert!(matches!(
        iris(&seed, &none, &bounds, &bad),
        Err(RegionError::InvalidSettings(_))
    ));
    // no obstacles: the bounds themselves
    let r = iris(&seed, &none, &bounds, &s).unwrap();
    assert_eq!(r.polytope, bounds);
    assert!((r.ellipsoid.volume() - 4.0 * std::f64::consts::PI).abs() < 1e-4);
}
