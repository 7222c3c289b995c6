//! Closed-loop tests of the rigid body + cascade, in simulated time.

use sim::nalgebra::Vector3;
use sim::quadrotor::{Mixer, RotorLayout};
use sim::{ControllerParams, LidarParams, Sim, SimError, VehicleParams, World};

fn open_world() -> World {
    World {
        min: Vector3::new(-50.0, -50.0, 0.0),
        max: Vector3::new(50.0, 50.0, 20.0),
        ground: true,
        obstacles: vec![],
    }
}

fn one_uav(start: Vector3<f64>) -> Sim {
    Sim::new(
        open_world(),
        &[start],
        VehicleParams::default(),
        ControllerParams::default(),
        LidarParams::default(),
    )
    .expect("valid sim")
}

/// Maximum distance from `p0` over `seconds` of simulated flight.
fn drift(sim: &mut Sim, seconds: f64) -> f64 {
    let p0 = sim.states()[0].position;
    let end = sim.time() + seconds;
    let mut worst: f64 = 0.0;
    while sim.time() < end - 1e-12 {
        sim.step();
        worst = worst.max((sim.states()[0].position - p0).norm());
    }
    worst
}

#[test]
fn hover_from_rest_in_air_drifts_less_than_5_cm() {
    // Start at rest in the air (rotors at hover speed), target = start;
    // settle 2 s, then measure 10 s.
    let start = Vector3::new(1.0, 2.0, 1.57);
    let mut sim = one_uav(start);
    sim.advance(2.0).unwrap();
    let d = drift(&mut sim, 10.0);
    assert!(d < 0.05, "drift {d} m");
    assert!((sim.states()[0].position - start).norm() < 0.05);
    assert!(sim.collisions().is_empty());
}

#[test]
fn hover_after_take_off_drifts_less_than_5_cm() {
    // Start on the ground with rotors stopped, take off to 1.57 m, settle
    // 8 s, then measure 10 s.
    let mut sim = one_uav(Vector3::new(0.0, 0.0, 0.0));
    assert_eq!(sim.states()[0].rotor_speeds, [0.0; 4]);
    let goal = Vector3::new(0.0, 0.0, 1.57);
    sim.set_target(0, goal).unwrap();
    sim.advance(8.0).unwrap();
    assert!((sim.states()[0].position - goal).norm() < 0.05);
    let d = drift(&mut sim, 10.0);
    assert!(d < 0.05, "drift {d} m");
    assert!(sim.collisions().is_empty(), "{:?}", sim.collisions());
}

#[test]
fn resting_on_ground_stays_there() {
    let mut sim = one_uav(Vector3::new(3.0, 4.0, 0.0));
    sim.advance(3.0).unwrap();
    let s = &sim.states()[0];
    assert_eq!(s.position, Vector3::new(3.0, 4.0, 0.0));
    assert_eq!(s.velocity, Vector3::zeros());
    assert!(sim.collisions().is_empty());
}

#[test]
fn no_falling_through_the_ground() {
    // Commanded 1 m below the ground from 0.5 m up: it lands and stays at
    // z = 0 (and that counts as a ground collision, once).
    let mut sim = one_uav(Vector3::new(0.0, 0.0, 0.5));
    sim.set_target(0, Vector3::new(0.0, 0.0, -1.0)).unwrap();
    let mut min_z = f64::INFINITY;
    while sim.time() < 5.0 {
        sim.step();
        min_z = min_z.min(sim.states()[0].position.z);
    }
    assert_eq!(min_z, 0.0);
    assert_eq!(sim.collisions().len(), 1);
    assert_eq!(sim.collisions()[0].kind, sim::CollisionKind::Ground);
}

struct StepStats {
    settle: f64,
    overshoot: f64,
    peak_speed: f64,
}

/// Step of `dist` along unit `axis` from rest at 2 m: last time the error
/// entered the 0.1 m ball for good, overshoot past the goal along the axis,
/// peak speed (horizontal norm for horizontal steps, |v_z| for vertical).
fn step_response(axis: Vector3<f64>, dist: f64, seconds: f64) -> StepStats {
    let start = Vector3::new(0.0, 0.0, 2.0);
    let goal = start + axis * dist;
    let mut sim = one_uav(start);
    sim.set_target(0, goal).unwrap();
    let mut stats = StepStats {
        settle: f64::NAN,
        overshoot: f64::NEG_INFINITY,
        peak_speed: 0.0,
    };
    let mut inside_since: Option<f64> = None;
    while sim.time() < seconds {
        sim.step();
        let s = &sim.states()[0];
        stats.overshoot = stats.overshoot.max((s.position - start).dot(&axis) - dist);
        let speed = if axis.z == 0.0 {
            s.velocity.xy().norm()
        } else {
            s.velocity.z.abs()
        };
        stats.peak_speed = stats.peak_speed.max(speed);
        if (s.position - goal).norm() <= 0.1 {
            inside_since.get_or_insert(sim.time());
        } else {
            inside_since = None;
        }
    }
    stats.settle = inside_since.unwrap_or(f64::INFINITY);
    stats
}

#[test]
fn horizontal_5_m_step_is_fast_without_overshoot_or_overspeed() {
    let v_pref = ControllerParams::default().v_pref;
    assert_eq!(v_pref, 1.6);
    let bound = 1.3 * (5.0 / v_pref) + 2.0; // 6.06 s
    for axis in [Vector3::x(), Vector3::new(-0.6, 0.8, 0.0)] {
        let st = step_response(axis, 5.0, 15.0);
        assert!(st.settle <= bound, "settle {} s > {bound}", st.settle);
        assert!(
            st.overshoot < 0.5,
            "overshoot {} m (10 % of 5 m)",
            st.overshoot
        );
        assert!(st.peak_speed <= 1.05 * v_pref, "peak {} m/s", st.peak_speed);
        // It does actually fly at (nearly) the preferred speed.
        assert!(st.peak_speed > 0.95 * v_pref, "peak {} m/s", st.peak_speed);
    }
}

#[test]
fn vertical_1_m_steps_up_and_down() {
    let v_max_z = ControllerParams::default().v_max_z;
    for axis in [Vector3::z(), -Vector3::z()] {
        let st = step_response(axis, 1.0, 8.0);
        assert!(
            st.settle <= 1.3 * (1.0 / v_max_z) + 2.0,
            "settle {}",
            st.settle
        );
        assert!(st.overshoot < 0.1, "overshoot {}", st.overshoot);
        assert!(st.peak_speed <= 1.05 * v_max_z, "peak {}", st.peak_speed);
    }
}

#[test]
fn mixer_reproduces_a_feasible_wrench() {
    let p = VehicleParams::default();
    let layout = RotorLayout::x_config(p.arm_length);
    let mixer = Mixer::new(&p, &layout);
    // Pure collective: 4 N shared equally, 1 N per rotor.
    let f = mixer.thrusts(4.0, &Vector3::zeros());
    for fi in f {
        assert!((fi - 1.0).abs() < 1e-12);
    }
    // Roll torque 0.1 N·m: τ_x = Σ y_i f_i with |y_i| = 0.2275/√2, so the
    // left rotors (y > 0) carry 0.1 / (4 · 0.16087) = 0.15541 N more than
    // 2.5 N and the right ones as much less.
    let d = 0.2275 / 2f64.sqrt();
    let df = 0.1 / (4.0 * d);
    let f = mixer.thrusts(10.0, &Vector3::new(0.1, 0.0, 0.0));
    for (i, fi) in f.iter().enumerate() {
        let sign = layout.positions[i].y.signum();
        assert!((fi - (2.5 + sign * df)).abs() < 1e-12, "rotor {i}: {fi}");
    }
    // Round trip through the rotor model.
    let w = mixer.rotor_speeds(9.0, &Vector3::new(0.02, -0.03, 0.01));
    let (t, tau) = layout.wrench(&p, &w);
    assert!((t - 9.0).abs() < 1e-9);
    assert!((tau - Vector3::new(0.02, -0.03, 0.01)).norm() < 1e-9);
}

#[test]
fn mixer_saturates_within_rotor_limits() {
    let p = VehicleParams::default();
    let mixer = Mixer::new(&p, &RotorLayout::x_config(p.arm_length));
    for f in mixer.thrusts(100.0, &Vector3::new(5.0, -5.0, 1.0)) {
        assert!((0.0..=p.max_thrust).contains(&f));
    }
    for f in mixer.thrusts(f64::NAN, &Vector3::zeros()) {
        assert_eq!(f, 0.0);
    }
}

#[test]
fn invalid_parameters_are_rejected() {
    let bad_mass = VehicleParams {
        mass: -1.0,
        ..VehicleParams::default()
    };
    let r = Sim::new(
        open_world(),
        &[Vector3::zeros()],
        bad_mass,
        ControllerParams::default(),
        LidarParams::default(),
    );
    assert!(matches!(
        r,
        Err(SimError::InvalidParameter { name: "mass", .. })
    ));
    let heavy = VehicleParams {
        mass: 2.0,
        ..VehicleParams::default()
    };
    assert!(heavy.validate().is_err()); // 4 × 4.179 N < 2 kg × g
    let nan_gain = ControllerParams {
        kp_vel_xy: f64::NAN,
        ..ControllerParams::default()
    };
    assert!(nan_gain.validate().is_err());
    let mut sim = one_uav(Vector3::new(0.0, 0.0, 1.0));
    assert!(matches!(
        sim.set_target(3, Vector3::zeros()),
        Err(SimError::NoSuchUav { id: 3, count: 1 })
    ));
    assert!(sim.set_target(0, Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
    assert!(sim.advance(-1.0).is_err());
    assert!(sim.advance(f64::INFINITY).is_err());
}
