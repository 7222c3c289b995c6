//! The planner's parameters from the scenario (one place).

use config::{Scenario, Shape};
use formation::direction::{DirectionParams, uniform_headings};
use formation::nalgebra::Vector3;
use formation::optimize::{SqpSettings, Weights};
use formation::region::IrisSettings;
use formation::shape::ShapeKind;
use formation::step::PlannerParams;

/// Safety margin added to the body radius when the region is shrunk (m).
pub const MARGIN: f64 = 0.1;

/// [`PlannerParams`] of a scenario.
pub fn planner(s: &Scenario) -> PlannerParams {
    PlannerParams {
        headings: uniform_headings(s.planner.angles as usize),
        direction: DirectionParams {
            w_a: s.weights.w_a,
            w_d: s.weights.w_d,
            w_h: s.weights.w_h,
            r_det: s.sensing.r_det,
            step_length: s.planner.step_length,
            // The vertical extent of the flat formation (body + margin):
            // a floor or roof outside it does not block a heading.
            slab_half_height: s.vehicle.radius + MARGIN,
            inflate: s.vehicle.radius + MARGIN,
        },
        goal: Vector3::from(s.mission.goal),
        preferred: shape(s.formation.shape),
        switching: s.formation.switching,
        switch_cost: s.formation.switch_cost,
        s_pref: s.formation.s_pref,
        s_lower: s.formation.s_lower,
        theta_pref: s.formation.theta_pref,
        theta_max: s.formation.theta_max,
        weights: Weights {
            w_t: s.weights.w_t,
            w_s: s.weights.w_s,
            w_r: s.weights.w_r,
        },
        shrink: s.vehicle.radius + MARGIN,
        split_merge: s.planner.split_merge,
        sqp: SqpSettings::default(),
        iris: IrisSettings::default(),
        world_min: Vector3::from(s.world.min),
        world_max: Vector3::from(s.world.max),
        // worldsim flies every UAV with the controller's defaults.
        brake_accel: controller(s).a_max_xy,
        assign_slack: s.safety.assign_slack,
        transition_separation: s.safety.d_sep(s.vehicle.radius),
    }
}

/// The dead-end escape's settings (`planner.progress_m`,
/// `planner.progress_steps`, `planner.map_cell`, `planner.guide_ahead_m`).
pub fn escape(s: &Scenario) -> formation::guide::EscapeSettings {
    formation::guide::EscapeSettings {
        progress: formation::guide::ProgressSettings {
            progress_m: s.planner.progress_m,
            progress_steps: s.planner.progress_steps,
        },
        cell: s.planner.map_cell,
        guide_ahead: s.planner.guide_ahead_m,
        ..Default::default()
    }
}

/// The lidar worldsim gives every UAV (`sensing.*`; range `R_det`).
pub fn lidar(s: &Scenario) -> sim::LidarParams {
    sim::LidarParams {
        channels: s.sensing.lidar_channels as usize,
        vfov_deg: s.sensing.lidar_vfov_deg,
        points_per_channel: s.sensing.lidar_points_per_channel as usize,
        range: s.sensing.r_det,
    }
}

/// The controller worldsim flies every UAV with (its defaults at the
/// scenario's v_pref): the nominal velocity of a position target is its
/// position loop.
pub fn controller(s: &Scenario) -> sim::quadrotor::ControllerParams {
    sim::quadrotor::ControllerParams {
        v_pref: s.vehicle.v_pref,
        ..Default::default()
    }
}

/// The separation filter's settings (issue 12): `safety.d_sep`, body
/// radius + `safety.margin` from obstacle points, braking at 3/4 of the
/// controller's deceleration after a setpoint period plus the velocity
/// loop's lag (0.15 s; the safe stops in the forest reach full
/// deceleration about 0.1 s after the setpoint), others braking at most at
/// the controller's limit.
pub fn safety(s: &Scenario) -> formation::safety::SafetySettings {
    let c = controller(s);
    let r = s.vehicle.radius;
    formation::safety::SafetySettings {
        d_sep: s.safety.d_sep(r),
        point_clearance: r + s.safety.margin,
        passive_clearance: 2.0 * r + s.safety.margin,
        brake_accel: 0.75 * c.a_max_xy,
        other_brake_accel: c.a_max_xy,
        reaction_s: s.planning_period() / f64::from(s.setpoint_ticks()) + 0.15,
        lookahead_s: 0.1,
        v_max: c.v_pref,
        v_max_z: c.v_max_z,
    }
}

/// The formation crate's shape of a config shape.
pub fn shape(s: Shape) -> ShapeKind {
    match s {
        Shape::Polygon => ShapeKind::Polygon,
        Shape::Lattice => ShapeKind::Lattice,
    }
}
