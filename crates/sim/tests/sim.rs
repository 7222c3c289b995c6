//! Collision detection, clearance and recording of the whole simulation.

use sim::nalgebra::{Vector2, Vector3};
use sim::{CollisionKind, ControllerParams, LidarParams, Obstacle, Sim, VehicleParams, World};

const R: f64 = 0.2; // default body radius
const DT: f64 = 1e-3; // default physics step

fn world(obstacles: Vec<Obstacle>) -> World {
    World {
        min: Vector3::new(-20.0, -20.0, 0.0),
        max: Vector3::new(20.0, 20.0, 10.0),
        ground: true,
        obstacles,
    }
}

fn sim(world: World, starts: &[Vector3<f64>]) -> Sim {
    Sim::new(
        world,
        starts,
        VehicleParams::default(),
        ControllerParams::default(),
        LidarParams::default(),
    )
    .expect("valid sim")
}

#[test]
fn flight_into_a_trunk_is_reported_at_the_first_step_inside() {
    let (c, rc) = (Vector2::new(5.0, 0.0), 0.3);
    let trunk = Obstacle::Cylinder {
        center: c,
        radius: rc,
        height: 8.0,
    };
    let mut s = sim(world(vec![trunk]), &[Vector3::new(0.0, 0.0, 1.5)]);
    s.set_target(0, Vector3::new(10.0, 0.0, 1.5)).unwrap();
    // Reference from the trajectory itself: distance of the body centre to
    // the trunk's side, |p_xy − c| − r_c (the UAV stays well below the top).
    let mut prev_gap = f64::INFINITY;
    let mut first: Option<(f64, f64)> = None; // (step time, crossing time)
    while s.time() < 8.0 {
        s.step();
        let p = s.states()[0].position;
        let gap = (p.xy() - c).norm() - rc;
        if first.is_none() && gap < R {
            // Linear interpolation of the surface crossing inside the step.
            let frac = (prev_gap - R) / (prev_gap - gap);
            first = Some((s.time(), s.time() - DT + frac * DT));
        }
        prev_gap = gap;
    }
    let (t_step, t_cross) = first.expect("the UAV reached the trunk");
    let ev = s.collisions();
    assert_eq!(ev.len(), 1, "{ev:?}");
    assert_eq!(ev[0].uav, 0);
    assert_eq!(ev[0].kind, CollisionKind::Obstacle { index: 0 });
    assert!((ev[0].t - t_step).abs() < 1e-9, "{} vs {t_step}", ev[0].t);
    assert!(ev[0].t >= t_cross && ev[0].t - t_cross <= DT);
    // It flew through the trunk's axis: the deepest penetration is
    // r + r_c (centre on the axis) to within the lateral wobble.
    assert!(
        (ev[0].penetration - (R + rc)).abs() < 0.02,
        "{}",
        ev[0].penetration
    );
    // At ≤ 1.6 m/s from rest, reaching x = 4.5 takes more than 4.5 / 1.6 s.
    assert!(
        ev[0].t > 4.5 / 1.6 && ev[0].t < 4.5 / 1.6 + 1.5,
        "{}",
        ev[0].t
    );
    assert!(s.min_obstacle_clearance() < -(R + rc) + 0.02);
}

#[test]
fn head_on_uavs_are_reported_once_at_the_first_step_closer_than_2r() {
    let a = Vector3::new(0.0, 0.0, 1.5);
    let b = Vector3::new(6.0, 0.0, 1.5);
    let mut s = sim(world(vec![]), &[a, b]);
    s.set_target(0, b).unwrap();
    s.set_target(1, a).unwrap();
    let mut first = None;
    let mut min_d = f64::INFINITY;
    while s.time() < 10.0 {
        s.step();
        let st = s.states();
        let d = (st[0].position - st[1].position).norm();
        min_d = min_d.min(d);
        if first.is_none() && d < 2.0 * R {
            first = Some(s.time());
        }
    }
    let t_first = first.expect("they met");
    let ev = s.collisions();
    assert_eq!(ev.len(), 1, "{ev:?}");
    assert_eq!(
        (ev[0].uav, ev[0].kind),
        (0, CollisionKind::Uav { other: 1 })
    );
    assert!((ev[0].t - t_first).abs() < 1e-9);
    assert!((ev[0].penetration - (2.0 * R - min_d)).abs() < 1e-12);
    assert!(ev[0].penetration > 0.39); // they pass (almost) through each other
    assert_eq!(s.min_separation(), min_d);
    // Symmetric flights meet in the middle, x = 3 − r.
    assert!(ev[0].t > (3.0 - R) / 1.6);
}

#[test]
fn clean_flight_reports_nothing_and_clearance_matches_geometry() {
    // Trunk axis 1 m beside the straight path y = 0: at x = 5 the body's
    // clearance is 1 − r_c − r = 0.5 m; everywhere else it is larger.
    let trunk = Obstacle::Cylinder {
        center: Vector2::new(5.0, 1.0),
        radius: 0.3,
        height: 8.0,
    };
    let starts = [Vector3::new(0.0, 0.0, 1.5), Vector3::new(0.0, -1.0, 1.5)];
    let mut s = sim(world(vec![trunk]), &starts);
    s.set_target(0, Vector3::new(10.0, 0.0, 1.5)).unwrap();
    s.set_target(1, Vector3::new(10.0, -1.0, 1.5)).unwrap();
    s.advance(12.0).unwrap();
    assert!(s.collisions().is_empty(), "{:?}", s.collisions());
    let expected = 1.0 - 0.3 - R;
    assert!(
        (s.min_obstacle_clearance() - expected).abs() < 2e-3,
        "{}",
        s.min_obstacle_clearance()
    );
    // Parallel flight 1 m apart: separation stays 1 m to within wobble.
    assert!(
        (s.min_separation() - 1.0).abs() < 2e-3,
        "{}",
        s.min_separation()
    );
    assert!((s.states()[0].position - Vector3::new(10.0, 0.0, 1.5)).norm() < 0.05);
}

#[test]
fn landing_after_take_off_is_a_ground_collision_take_off_is_not() {
    let mut s = sim(world(vec![]), &[Vector3::zeros()]);
    s.set_target(0, Vector3::new(0.0, 0.0, 1.0)).unwrap();
    s.advance(5.0).unwrap();
    assert!(s.collisions().is_empty());
    s.set_target(0, Vector3::new(0.0, 0.0, -0.5)).unwrap();
    let mut first = None;
    while s.time() < 10.0 {
        s.step();
        if first.is_none() && s.states()[0].position.z < 0.05 {
            first = Some(s.time());
        }
    }
    let ev = s.collisions();
    assert_eq!(ev.len(), 1, "{ev:?}");
    assert_eq!(ev[0].kind, CollisionKind::Ground);
    assert_eq!(Some(ev[0].t), first);
    assert!((ev[0].penetration - 0.05).abs() < 1e-12); // resting at z = 0
}

#[test]
fn samples_are_at_50_hz_for_every_uav() {
    let starts = [Vector3::new(0.0, 0.0, 1.0), Vector3::new(2.0, 0.0, 1.0)];
    let mut s = sim(world(vec![]), &starts);
    s.advance(1.0).unwrap();
    let samples = s.take_samples();
    assert_eq!(samples.len(), 2 * 51); // t = 0, 0.02, …, 1.00
    for (k, pair) in samples.chunks(2).enumerate() {
        for (i, smp) in pair.iter().enumerate() {
            assert_eq!(smp.uav, i);
            assert!((smp.t - 0.02 * k as f64).abs() < 1e-12);
        }
    }
    assert!(s.take_samples().is_empty());
    s.advance(0.1).unwrap();
    assert_eq!(s.take_samples().len(), 2 * 5);
    assert_eq!(s.steps(), 1100);
}

#[test]
fn runs_are_bit_identical() {
    let run = || {
        let trunk = Obstacle::Cylinder {
            center: Vector2::new(3.0, 0.5),
            radius: 0.3,
            height: 8.0,
        };
        let starts = [Vector3::new(0.0, 0.0, 0.0), Vector3::new(0.0, 1.0, 1.0)];
        let mut s = sim(world(vec![trunk]), &starts);
        s.set_target(0, Vector3::new(6.0, 0.3, 1.2)).unwrap();
        s.set_target(1, Vector3::new(6.0, 0.0, 1.2)).unwrap();
        s.advance(6.0).unwrap();
        (
            s.take_samples(),
            s.collisions().to_vec(),
            s.scan(0).unwrap(),
        )
    };
    assert_eq!(run(), run());
}
