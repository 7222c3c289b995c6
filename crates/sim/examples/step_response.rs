//! Prints the 5 m horizontal and 1 m vertical step responses of the default
//! vehicle and controller (settling time, overshoot, peak speed), and how
//! many simulated seconds 6 UAVs run per wall-clock second.

use sim::nalgebra::Vector3;
use sim::{ControllerParams, LidarParams, Sim, VehicleParams, World};

fn world() -> World {
    World {
        min: Vector3::new(-50.0, -50.0, 0.0),
        max: Vector3::new(50.0, 50.0, 20.0),
        ground: true,
        obstacles: vec![],
    }
}

fn step(axis: Vector3<f64>, dist: f64) {
    let start = Vector3::new(0.0, 0.0, 2.0);
    let goal = start + axis * dist;
    let mut s = Sim::new(
        world(),
        &[start],
        VehicleParams::default(),
        ControllerParams::default(),
        LidarParams::default(),
    )
    .expect("sim");
    s.set_target(0, goal).expect("id");
    let (mut peak_speed, mut max_along, mut reached): (f64, f64, Option<f64>) = (0.0, 0.0, None);
    let mut max_cross: f64 = 0.0;
    while s.time() < 15.0 {
        s.step();
        let st = &s.states()[0];
        let along = (st.position - start).dot(&axis);
        max_along = max_along.max(along);
        max_cross = max_cross.max(((st.position - start) - axis * along).norm());
        let v = st.velocity - axis * st.velocity.dot(&axis);
        let _ = v;
        peak_speed = peak_speed.max(st.velocity.xy().norm().max(st.velocity.z.abs()));
        let err = (st.position - goal).norm();
        if err <= 0.1 && reached.is_none() {
            reached = Some(s.time());
        }
        if err > 0.1 {
            reached = None;
        }
    }
    println!(
        "step {dist} m along {:?}: within 0.1 m for good at {:?} s, overshoot {:.4} m, peak speed {:.4} m/s, max cross-axis {:.4} m",
        axis.as_slice(),
        reached,
        max_along - dist,
        peak_speed,
        max_cross
    );
}

fn main() {
    step(Vector3::x(), 5.0);
    step(Vector3::new(1.0, 1.0, 0.0).normalize(), 5.0);
    step(Vector3::z(), 1.0);
    step(-Vector3::z(), 1.0);
    let starts: Vec<Vector3<f64>> = (0..6).map(|k| Vector3::new(k as f64, 0.0, 1.5)).collect();
    let mut s = Sim::new(
        world(),
        &starts,
        VehicleParams::default(),
        ControllerParams::default(),
        LidarParams::default(),
    )
    .expect("sim");
    for (i, p) in starts.iter().enumerate() {
        s.set_target(i, p + Vector3::new(0.0, 20.0, 0.0))
            .expect("id");
    }
    let wall = std::time::Instant::now();
    s.advance(30.0).expect("advance");
    let secs = wall.elapsed().as_secs_f64();
    println!(
        "6 UAVs: 30 sim-s in {secs:.3} wall-s = {:.0} sim-s per wall-s",
        30.0 / secs
    );
}
