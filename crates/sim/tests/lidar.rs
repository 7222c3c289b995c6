//! Lidar ranges against hand geometry (tolerance 1 mm).

use std::f64::consts::PI;

use sim::lidar::{ray_box, ray_cylinder, ray_ground, ray_sphere};
use sim::nalgebra::{Vector2, Vector3};
use sim::{ControllerParams, Lidar, LidarParams, Obstacle, Sim, VehicleParams, World};

const TOL: f64 = 1e-3;

fn empty(ground: bool) -> World {
    World {
        min: Vector3::new(-20.0, -20.0, 0.0),
        max: Vector3::new(20.0, 20.0, 10.0),
        ground,
        obstacles: vec![],
    }
}

fn dir(az_deg: f64, el_deg: f64) -> Vector3<f64> {
    let (a, e) = (az_deg.to_radians(), el_deg.to_radians());
    Vector3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin())
}

/// The scan point closest to the ray `origin + t·dir`, with its distance.
fn point_on_ray(points: &[Vector3<f64>], o: &Vector3<f64>, d: &Vector3<f64>) -> Option<f64> {
    points
        .iter()
        .filter(|p| ((*p - o) - d * (*p - o).dot(d)).norm() < 1e-9 && (*p - o).dot(d) > 0.0)
        .map(|p| (p - o).norm())
        .next()
}

#[test]
fn ray_functions_match_hand_geometry() {
    let o = Vector3::new(0.0, 0.0, 1.0);
    // Cylinder r = 0.5 at (3, 0): front at x = 2.5; at 20° up the xy path
    // is the same, so t = 2.5 / cos 20°.
    let c = Vector2::new(3.0, 0.0);
    let t = ray_cylinder(&o, &dir(0.0, 0.0), &c, 0.5, 8.0, 10.0).unwrap();
    assert!((t - 2.5).abs() < TOL);
    let t = ray_cylinder(&o, &dir(0.0, 20.0), &c, 0.5, 8.0, 10.0).unwrap();
    assert!((t - 2.5 / 20f64.to_radians().cos()).abs() < TOL);
    // Azimuth 5°: t = 3 cos 5° − √(0.25 − 9 sin² 5°).
    let a = 5f64.to_radians();
    let t = ray_cylinder(&o, &dir(5.0, 0.0), &c, 0.5, 8.0, 10.0).unwrap();
    assert!((t - (3.0 * a.cos() - (0.25 - 9.0 * a.sin().powi(2)).sqrt())).abs() < TOL);
    // Short tree (h = 1.2): the 20° ray passes over its front edge
    // (z = 1 + 2.5 tan 20° = 1.91) and its top cap (z = 1.2 reached at
    // xy 0.55, before the tree): a miss.
    assert!(ray_cylinder(&o, &dir(0.0, 20.0), &c, 0.5, 1.2, 10.0).is_none());
    // Looking down on the cap of a 0.5 m tree from above its axis, 1 m up.
    let top = Vector3::new(3.0, 0.0, 1.5);
    let t = ray_cylinder(&top, &-Vector3::z(), &c, 0.5, 0.5, 10.0).unwrap();
    assert!((t - 1.0).abs() < TOL);

    // Box 1 × 2 × 2 at (3, 0, 1): front face x = 2.5.
    let (bc, bs) = (Vector3::new(3.0, 0.0, 1.0), Vector3::new(1.0, 2.0, 2.0));
    let t = ray_box(&o, &dir(0.0, 0.0), &bc, &bs, 0.0, 10.0).unwrap();
    assert!((t - 2.5).abs() < TOL);
    // Unit cube footprint yawed 45°: the face with outward normal
    // (−1, 1)/√2 is the line y − x = √2/2 − 3; the ray at azimuth a hits it
    // at t = (3 − √2/2) / (cos a − sin a).
    let cube = Vector3::new(1.0, 1.0, 2.0);
    // (Azimuth 0 would graze the vertical edge exactly: not a fair test.)
    // The face ends at the corner (3, √2/2), azimuth atan(0.2357) = 13.26°;
    // by symmetry negative azimuths meet the mirror face at |a|.
    for a_deg in [-10.0_f64, 5.0, 10.0, 13.0] {
        let a = a_deg.abs().to_radians();
        let t = ray_box(&o, &dir(a_deg, 0.0), &bc, &cube, PI / 4.0, 10.0).unwrap();
        let expect = (3.0 - 0.5f64.sqrt()) / (a.cos() - a.sin());
        assert!((t - expect).abs() < TOL, "az {a_deg}: {t} vs {expect}");
    }
    assert!(ray_box(&o, &dir(14.0, 0.0), &bc, &cube, PI / 4.0, 10.0).is_none());

    // Sphere r = 0.5 at (3, 0, 1): t = 3 cos e − √(0.25 − 9 sin² e).
    let sc = Vector3::new(3.0, 0.0, 1.0);
    for e_deg in [0.0_f64, 5.0, -8.0] {
        let e = e_deg.to_radians();
        let t = ray_sphere(&o, &dir(0.0, e_deg), &sc, 0.5, 10.0).unwrap();
        let expect = 3.0 * e.cos() - (0.25 - 9.0 * e.sin().powi(2)).sqrt();
        assert!((t - expect).abs() < TOL);
    }
    assert!(ray_sphere(&o, &dir(0.0, 20.0), &sc, 0.5, 10.0).is_none());

    // Ground from 1 m at −20°: t = 1 / sin 20°.
    let t = ray_ground(&o, &dir(37.0, -20.0), 10.0).unwrap();
    assert!((t - 1.0 / 20f64.to_radians().sin()).abs() < TOL);
    assert!(ray_ground(&o, &dir(0.0, 0.0), 10.0).is_none());
    // Beyond t_max: no hit.
    assert!(ray_ground(&o, &dir(0.0, -10.0), 4.0).is_none());
    assert!(ray_cylinder(&o, &dir(0.0, 0.0), &c, 0.5, 8.0, 2.4).is_none());
}

#[test]
fn scan_sees_a_cylinder_at_exact_ranges() {
    let mut world = empty(false);
    world.obstacles.push(Obstacle::Cylinder {
        center: Vector2::new(3.0, 0.0),
        radius: 0.5,
        height: 8.0,
    });
    let lidar = Lidar::new(LidarParams {
        channels: 3,
        vfov_deg: [-20.0, 20.0],
        points_per_channel: 360,
        range: 4.0,
    })
    .unwrap();
    let o = Vector3::new(0.0, 0.0, 1.0);
    let pts = lidar.scan_world(&world, &o, &[], 0.2);
    // Azimuths with |a| < asin(0.5 / 3) = 9.59° meet the side, −9°..9°, at
    // horizontal distance t_xy; a ring at elevation e is there at height
    // 1 + t_xy tan e, a hit iff within [0, 8] (the +20° ring always is; the
    // −20° ring passes under the trunk's foot where t_xy > 1 / tan 20°).
    let mut expected = 0;
    for a_deg in -9..=9 {
        let a = (a_deg as f64).to_radians();
        let t_xy = 3.0 * a.cos() - (0.25 - 9.0 * a.sin().powi(2)).sqrt();
        for e_deg in [-20.0_f64, 0.0, 20.0] {
            let e = e_deg.to_radians();
            let z = 1.0 + t_xy * e.tan();
            let got = point_on_ray(&pts, &o, &dir(a_deg as f64, e_deg));
            if (0.0..=8.0).contains(&z) {
                expected += 1;
                let t = got.expect("hit");
                assert!((t - t_xy / e.cos()).abs() < TOL);
            } else {
                assert!(got.is_none(), "az {a_deg} el {e_deg}: under the trunk");
            }
        }
    }
    assert_eq!(expected, 55); // ±9° miss on the −20° ring
    assert_eq!(pts.len(), expected);
}

#[test]
fn scan_sees_boxes_spheres_and_ground() {
    let mut world = empty(true);
    world.obstacles.push(Obstacle::Box {
        center: Vector3::new(3.0, 0.0, 1.0),
        size: Vector3::new(1.0, 1.0, 2.0),
        yaw: PI / 4.0,
    });
    world.obstacles.push(Obstacle::Sphere {
        center: Vector3::new(-3.0, 0.0, 1.0),
        radius: 0.5,
    });
    let lidar = Lidar::new(LidarParams::default()).unwrap(); // 16 × 360, ±30°, 4 m
    let o = Vector3::new(0.0, 0.0, 1.0);
    let pts = lidar.scan_world(&world, &o, &[], 0.2);
    // Yawed box, horizontal ring? 16 rings over ±30° have no 0° ring: the
    // ring at +2° (−30 + 8·4) sees the face at t_xy / cos 2°.
    let e = 2.0_f64;
    for a_deg in [-10.0_f64, 5.0, 10.0, 13.0] {
        let a = a_deg.abs().to_radians();
        let t_xy = (3.0 - 0.5f64.sqrt()) / (a.cos() - a.sin());
        let t = point_on_ray(&pts, &o, &dir(a_deg, e)).expect("box hit");
        assert!((t - t_xy / e.to_radians().cos()).abs() < TOL);
    }
    // Sphere behind (azimuth 180°), ring −2°.
    let el = (-2.0_f64).to_radians();
    let expect = 3.0 * el.cos() - (0.25 - 9.0 * el.sin().powi(2)).sqrt();
    let t = point_on_ray(&pts, &o, &dir(180.0, -2.0)).expect("sphere hit");
    assert!((t - expect).abs() < TOL);
    // Ground at azimuth 90° on the −30° ring: 1 / sin 30° = 2 m.
    let t = point_on_ray(&pts, &o, &dir(90.0, -30.0)).expect("ground hit");
    assert!((t - 2.0).abs() < TOL);
    // Rings with 1 / sin|e| > 4 m (|e| < 14.48°) see no ground at 90°.
    assert!(point_on_ray(&pts, &o, &dir(90.0, -14.0)).is_none());
    // Nothing beyond range.
    assert!(pts.iter().all(|p| (p - o).norm() <= 4.0 + 1e-12));
}

#[test]
fn nothing_beyond_range() {
    let mut world = empty(false);
    world.obstacles.push(Obstacle::Cylinder {
        center: Vector2::new(4.7, 0.0),
        radius: 0.5,
        height: 8.0,
    }); // surface at 4.2 m
    let lidar = Lidar::new(LidarParams::default()).unwrap();
    let pts = lidar.scan_world(&world, &Vector3::new(0.0, 0.0, 1.0), &[], 0.2);
    assert!(pts.is_empty());
    let near = Lidar::new(LidarParams {
        range: 4.3,
        ..LidarParams::default()
    })
    .unwrap();
    assert!(
        !near
            .scan_world(&world, &Vector3::new(0.0, 0.0, 1.0), &[], 0.2)
            .is_empty()
    );
}

#[test]
fn every_ray_returns_inside_a_closed_box() {
    let mut world = empty(false);
    world.obstacles.push(Obstacle::Box {
        center: Vector3::new(0.0, 0.0, 2.0),
        size: Vector3::new(4.0, 5.0, 3.0),
        yaw: 0.3,
    });
    let params = LidarParams {
        range: 100.0,
        ..LidarParams::default()
    };
    let lidar = Lidar::new(params.clone()).unwrap();
    let pts = lidar.scan_world(&world, &Vector3::new(0.2, -0.1, 2.0), &[], 0.2);
    assert_eq!(pts.len(), params.channels * params.points_per_channel);
    assert_eq!(lidar.ray_count(), 16 * 360);
    // Every point is on the box's surface.
    for p in &pts {
        assert!(world.obstacles[0].signed_distance(p).abs() < 1e-9);
    }
}

#[test]
fn another_uav_is_seen_and_the_scanner_is_not() {
    let starts = [Vector3::new(0.0, 0.0, 1.0), Vector3::new(2.0, 0.0, 1.0)];
    let sim = Sim::new(
        empty(false),
        &starts,
        VehicleParams::default(),
        ControllerParams::default(),
        LidarParams {
            channels: 3,
            vfov_deg: [-10.0, 10.0],
            ..LidarParams::default()
        },
    )
    .unwrap();
    let pts = sim.scan(0).unwrap();
    // Body sphere r = 0.2 at 2 m: the horizontal ray at azimuth 0 returns 1.8.
    let t = point_on_ray(&pts, &starts[0], &dir(0.0, 0.0)).expect("UAV 1 seen");
    assert!((t - 1.8).abs() < TOL);
    // Every return lies on UAV 1's body sphere (none from UAV 0 itself).
    assert!(!pts.is_empty());
    for p in &pts {
        assert!(((p - starts[1]).norm() - 0.2).abs() < 1e-9);
    }
    let back = sim.scan(1).unwrap();
    let t = point_on_ray(&back, &starts[1], &dir(180.0, 0.0)).expect("UAV 0 seen");
    assert!((t - 1.8).abs() < TOL);
    assert!(sim.scan(2).is_err());
}

/// Cross-check of the analytic box and sphere casts against parry3d's
/// (f32) shapes on pseudo-random rays.
#[test]
fn analytic_casts_agree_with_parry() {
    use parry3d::na::{Isometry3 as Iso, Point3 as P, Vector3 as V};
    use parry3d::query::{Ray, RayCast};
    use parry3d::shape::{Ball, Cuboid};
    let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut rnd = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let (c, size, yaw) = (
        Vector3::new(0.5, -0.3, 1.0),
        Vector3::new(1.2, 0.8, 1.6),
        0.7,
    );
    let cuboid = Cuboid::new(V::new(0.6, 0.4, 0.8));
    let iso = Iso::new(V::new(0.5, -0.3, 1.0), V::new(0.0, 0.0, 0.7));
    let ball = Ball::new(0.9);
    let ball_iso = Iso::translation(0.5, -0.3, 1.0);
    let mut hits = 0;
    for _ in 0..2000 {
        let o = Vector3::new(3.0 * rnd(), 3.0 * rnd(), 1.0 + 3.0 * rnd());
        // Aim near the shapes so that most rays are hits.
        let aim = c + Vector3::new(rnd(), rnd(), rnd());
        let d = (aim - o).normalize();
        let ray = Ray::new(
            P::new(o.x as f32, o.y as f32, o.z as f32),
            V::new(d.x as f32, d.y as f32, d.z as f32),
        );
        let ours = ray_box(&o, &d, &c, &size, yaw, 10.0);
        let theirs = cuboid.cast_ray(&iso, &ray, 10.0, false);
        match (ours, theirs) {
            (Some(a), Some(b)) => {
                assert!((a - b as f64).abs() < 1e-4, "{a} vs {b}");
                hits += 1;
            }
            (None, None) => {}
            (a, b) => panic!("box disagreement {a:?} vs {b:?} at o={o:?} d={d:?}"),
        }
        let ours = ray_sphere(&o, &d, &c, 0.9, 10.0);
        let theirs = ball.cast_ray(&ball_iso, &ray, 10.0, false);
        match (ours, theirs) {
            (Some(a), Some(b)) => assert!((a - b as f64).abs() < 1e-4, "{a} vs {b}"),
            (None, None) => {}
            (a, b) => panic!("sphere disagreement {a:?} vs {b:?}"),
        }
    }
    assert!(hits > 200, "too few box hits ({hits}) to mean anything");
}
