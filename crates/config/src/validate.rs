//! Validation rules (DESIGN §8): everything is checked before any process
//! starts. Each rule yields the dotted key it is about and what is wrong.

use std::f64::consts::FRAC_PI_2;

use crate::schema::{Obstacle, Scenario, Shape};
use crate::world::WorldSpec;
use formation::nalgebra::Vector3;
use formation::shape::{self, Frame, ShapeKind};

/// A broken rule: (dotted key, message).
pub(crate) type Violation = (String, String);

type Check = Result<(), Violation>;

fn fail(key: impl Into<String>, msg: impl Into<String>) -> Check {
    Err((key.into(), msg.into()))
}

fn positive(key: &str, v: f64) -> Check {
    if v > 0.0 {
        Ok(())
    } else {
        fail(key, format!("must be > 0, got {v:?}"))
    }
}

fn non_negative(key: &str, v: f64) -> Check {
    if v >= 0.0 {
        Ok(())
    } else {
        fail(key, format!("must be ≥ 0, got {v:?}"))
    }
}

fn at_least<T: PartialOrd + std::fmt::Display>(key: &str, v: T, lo: T) -> Check {
    if v >= lo {
        Ok(())
    } else {
        fail(key, format!("must be ≥ {lo}, got {v}"))
    }
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// `lo < hi` in every axis, reported on `hi_key`.
fn ordered(lo_key: &str, lo: &[f64], hi_key: &str, hi: &[f64]) -> Check {
    for (i, (l, h)) in lo.iter().zip(hi).enumerate() {
        if l >= h {
            return fail(
                hi_key,
                format!(
                    "must be > {lo_key} in every axis; {}: {l:?} ≥ {h:?}",
                    AXES[i]
                ),
            );
        }
    }
    Ok(())
}

/// Every rule of the scenario except those that need the generated world.
pub(crate) fn check_values(s: &Scenario) -> Check {
    check_mission(s)?;
    check_finite(s)?;
    check_formation(s)?;
    check_weights(s)?;
    check_planner_sensing(s)?;
    check_comms_vehicle_run(s)?;
    check_world(s)
}

/// NaN or ±∞ anywhere numeric.
fn check_finite(s: &Scenario) -> Check {
    let value = toml::Value::try_from(s).map_err(|e| (String::new(), e.to_string()))?;
    walk_finite(&value, "")
}

fn walk_finite(v: &toml::Value, path: &str) -> Check {
    match v {
        toml::Value::Float(f) if !f.is_finite() => fail(path, format!("must be finite, got {f:?}")),
        toml::Value::Table(t) => t.iter().try_for_each(|(k, v)| {
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            walk_finite(v, &p)
        }),
        toml::Value::Array(a) => a
            .iter()
            .enumerate()
            .try_for_each(|(i, v)| walk_finite(v, &format!("{path}[{i}]"))),
        _ => Ok(()),
    }
}

fn check_mission(s: &Scenario) -> Check {
    let m = &s.mission;
    if m.name.is_empty()
        || !m
            .name
            .bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-')
    {
        return fail(
            "mission.name",
            format!("must match [a-z0-9-]+, got {:?}", m.name),
        );
    }
    if !(1..=128).contains(&m.uavs) {
        return fail(
            "mission.uavs",
            format!("must be in 1 ..= 128, got {}", m.uavs),
        );
    }
    if m.seed > i64::MAX as u64 {
        return fail(
            "mission.seed",
            format!("must be ≤ {} (a TOML integer), got {}", i64::MAX, m.seed),
        );
    }
    positive("mission.goal_tolerance", m.goal_tolerance)?;
    at_least("mission.max_steps", m.max_steps, 1)
}

fn check_formation(s: &Scenario) -> Check {
    let f = &s.formation;
    positive("formation.s_lower", f.s_lower)?;
    if f.s_lower > f.s_pref {
        return fail(
            "formation.s_lower",
            format!(
                "must be ≤ formation.s_pref ({:?}), got {:?}",
                f.s_pref, f.s_lower
            ),
        );
    }
    if !(f.theta_max > 0.0 && f.theta_max <= FRAC_PI_2) {
        return fail(
            "formation.theta_max",
            format!("must be in (0, π/2] rad, got {:?}", f.theta_max),
        );
    }
    if f.theta_pref.abs() > f.theta_max {
        return fail(
            "formation.theta_pref",
            format!(
                "|theta_pref| must be ≤ formation.theta_max ({:?}), got {:?}",
                f.theta_max, f.theta_pref
            ),
        );
    }
    non_negative("formation.switch_cost", f.switch_cost)
}

fn check_weights(s: &Scenario) -> Check {
    let w = &s.weights;
    non_negative("weights.w_a", w.w_a)?;
    non_negative("weights.w_d", w.w_d)?;
    non_negative("weights.w_t", w.w_t)?;
    non_negative("weights.w_s", w.w_s)?;
    non_negative("weights.w_r", w.w_r)?;
    non_negative("weights.w_h", w.w_h)
}

fn check_planner_sensing(s: &Scenario) -> Check {
    let (p, se) = (&s.planner, &s.sensing);
    positive("sensing.r_det", se.r_det)?;
    positive("planner.step_length", p.step_length)?;
    if p.step_length >= se.r_det {
        return fail(
            "planner.step_length",
            format!(
                "must be < sensing.r_det ({:?}), got {:?}",
                se.r_det, p.step_length
            ),
        );
    }
    at_least("planner.angles", p.angles, 4)?;
    positive("planner.progress_m", p.progress_m)?;
    if !(p.guide_ahead_m >= 0.0 && p.guide_ahead_m.is_finite()) {
        return fail(
            "planner.guide_ahead_m",
            format!("must be finite and ≥ 0, got {:?}", p.guide_ahead_m),
        );
    }
    if !(p.map_cell >= 0.05 && p.map_cell <= 5.0) {
        return fail(
            "planner.map_cell",
            format!("must be within 0.05 … 5 m, got {:?}", p.map_cell),
        );
    }
    at_least("sensing.lidar_channels", se.lidar_channels, 1)?;
    at_least(
        "sensing.lidar_points_per_channel",
        se.lidar_points_per_channel,
        1,
    )?;
    let [lo, hi] = se.lidar_vfov_deg;
    if !(lo < hi && lo >= -90.0 && hi <= 90.0) {
        return fail(
            "sensing.lidar_vfov_deg",
            format!("must be [lo, hi] with −90 ≤ lo < hi ≤ 90 degrees, got [{lo:?}, {hi:?}]"),
        );
    }
    positive("sensing.lidar_hz", se.lidar_hz)
}

/// `comms.transport` must be built into this binary; the Zenoh keys only
/// mean something with Zenoh.
fn check_transport(c: &crate::schema::Comms) -> Check {
    // This crate's `zenoh` feature goes with the bus crate's
    // (`bus::is_built`, which this crate does not depend on).
    let built = match c.transport {
        crate::schema::Transport::Iceoryx2 => true,
        crate::schema::Transport::Zenoh => cfg!(feature = "zenoh"),
    };
    if !built {
        return fail(
            "comms.transport",
            format!(
                "\"{}\" is not built into this binary; build with the zenoh feature \
                 (cargo build --workspace --release --bins --features swarm-tests/zenoh)",
                c.transport.as_str()
            ),
        );
    }
    if c.transport != crate::schema::Transport::Zenoh {
        if c.zenoh_config.is_some() {
            return fail(
                "comms.zenoh_config",
                "only with comms.transport = \"zenoh\"",
            );
        }
        if c.zenoh_scouting {
            return fail(
                "comms.zenoh_scouting",
                "only with comms.transport = \"zenoh\"",
            );
        }
    }
    if let Some(p) = &c.zenoh_config
        && !p.is_file()
    {
        return fail(
            "comms.zenoh_config",
            format!("{}: no such file", p.display()),
        );
    }
    Ok(())
}

fn check_comms_vehicle_run(s: &Scenario) -> Check {
    let (c, v, r) = (&s.comms, &s.vehicle, &s.run);
    positive("comms.r_com", c.r_com)?;
    at_least("comms.round_timeout_ms", c.round_timeout_ms, 1)?;
    at_least("comms.peer_timeout_ms", c.peer_timeout_ms, 1)?;
    check_transport(c)?;
    if !(c.pace_factor.is_finite() && (0.0..=100.0).contains(&c.pace_factor)) {
        return fail(
            "comms.pace_factor",
            format!(
                "must be in 0 ..= 100 (0: fixed timeouts), got {:?}",
                c.pace_factor
            ),
        );
    }
    positive("vehicle.v_pref", v.v_pref)?;
    positive("vehicle.radius", v.radius)?;
    at_least("vehicle.physics_hz", v.physics_hz, 100)?;
    if !(10.0..=100.0).contains(&v.setpoint_hz) {
        return fail(
            "vehicle.setpoint_hz",
            format!("must be in 10 ..= 100 Hz, got {:?}", v.setpoint_hz),
        );
    }
    let sf = &s.safety;
    if let Some(d) = sf.d_sep
        && !(d.is_finite() && d >= 2.0 * v.radius)
    {
        return fail(
            "safety.d_sep",
            format!(
                "must be ≥ 2 · vehicle.radius ({:?}), got {d:?}",
                2.0 * v.radius
            ),
        );
    }
    non_negative("safety.margin", sf.margin)?;
    non_negative("safety.assign_slack", sf.assign_slack)?;
    positive("run.realtime_factor", r.realtime_factor)?;
    positive("run.timeout_s", r.timeout_s)
}

fn check_world(s: &Scenario) -> Check {
    let w = &s.world;
    ordered("world.min", &w.min, "world.max", &w.max)?;
    for (i, o) in w.obstacles.iter().enumerate() {
        let key = |k: &str| format!("world.obstacles[{i}].{k}");
        match o {
            Obstacle::Cylinder { radius, height, .. } => {
                positive(&key("radius"), *radius)?;
                positive(&key("height"), *height)?;
            }
            Obstacle::Box { size, .. } => {
                for (a, v) in size.iter().enumerate() {
                    positive(&format!("{}[{a}]", key("size")), *v)?;
                }
            }
            Obstacle::Sphere { radius, .. } => positive(&key("radius"), *radius)?,
        }
    }
    let Some(f) = &w.random_forest else {
        return Ok(());
    };
    const RF: &str = "world.random_forest";
    if f.count > crate::schema::RandomForest::MAX_COUNT {
        return fail(
            format!("{RF}.count"),
            format!("must be ≤ 10000, got {}", f.count),
        );
    }
    positive(&format!("{RF}.radius[0]"), f.radius[0])?;
    if f.radius[0] > f.radius[1] {
        return fail(
            format!("{RF}.radius"),
            format!(
                "must be [lo, hi] with lo ≤ hi, got [{:?}, {:?}]",
                f.radius[0], f.radius[1]
            ),
        );
    }
    non_negative(&format!("{RF}.min_gap"), f.min_gap)?;
    ordered(
        &format!("{RF}.area_min"),
        &f.area_min,
        &format!("{RF}.area_max"),
        &f.area_max,
    )?;
    for (key, corner) in [("area_min", f.area_min), ("area_max", f.area_max)] {
        for a in 0..2 {
            if corner[a] < w.min[a] || corner[a] > w.max[a] {
                return fail(
                    format!("{RF}.{key}"),
                    format!(
                        "must lie inside the world ({}: [{:?}, {:?}]), got {:?}",
                        AXES[a], w.min[a], w.max[a], corner
                    ),
                );
            }
        }
    }
    for (i, k) in f.keep_clear.iter().enumerate() {
        non_negative(&format!("{RF}.keep_clear[{i}][2]"), k[2])?;
    }
    Ok(())
}

/// UAV positions of the initial formation: preferred shape, size s_pref,
/// rotation theta_pref, forward axis from start towards goal (+y when they
/// coincide horizontally), from `formation::shape` (eq. 3-1 … 3-3):
/// `xᵢ = c + s (aᵢ r(θ) + bᵢ f)`.
pub(crate) fn start_formation(s: &Scenario) -> Vec<[f64; 3]> {
    let c = Vector3::from(s.mission.start);
    let frame = Frame::towards(&c, &Vector3::from(s.mission.goal))
        .unwrap_or_else(|| Frame::from_heading(FRAC_PI_2));
    let kind = match s.formation.shape {
        Shape::Polygon => ShapeKind::Polygon,
        Shape::Lattice => ShapeKind::Lattice,
    };
    shape::vertices(
        kind,
        s.mission.uavs,
        &c,
        s.formation.s_pref,
        s.formation.theta_pref,
        &frame,
    )
    .into_iter()
    .map(Into::into)
    .collect()
}

/// Name of obstacle `i` of the generated world for messages.
fn obstacle_name(s: &Scenario, i: usize) -> String {
    let explicit = s.world.obstacles.len();
    if i < explicit {
        format!("world.obstacles[{i}]")
    } else {
        format!("world.random_forest trunk {}", i - explicit)
    }
}

/// Why the body sphere at `p` does not fit the world, if it does not.
fn misfit(s: &Scenario, world: &WorldSpec, p: [f64; 3]) -> Option<String> {
    let r = s.vehicle.radius;
    for a in 0..3 {
        if p[a] < world.min[a] + r || p[a] > world.max[a] - r {
            return Some(format!(
                "{} = {:?} is outside the world bounds [{:?}, {:?}] shrunk by vehicle.radius {r:?}",
                AXES[a], p[a], world.min[a], world.max[a]
            ));
        }
    }
    let ground = world.min[2];
    world
        .obstacles
        .iter()
        .position(|o| o.distance(ground, p) < r)
        .map(|i| {
            format!(
                "is inside {} (inflated by vehicle.radius {r:?})",
                obstacle_name(s, i)
            )
        })
}

/// Start and goal centres, and every UAV of the start formation, must lie in
/// the bounds and outside every (radius-inflated) obstacle of `world`.
pub(crate) fn check_start_goal(s: &Scenario, world: &WorldSpec) -> Check {
    let fmt = |p: [f64; 3]| format!("[{:?}, {:?}, {:?}]", p[0], p[1], p[2]);
    for (key, p) in [
        ("mission.start", s.mission.start),
        ("mission.goal", s.mission.goal),
    ] {
        if let Some(why) = misfit(s, world, p) {
            return fail(key, format!("centre {}: {why}", fmt(p)));
        }
    }
    for (i, p) in start_formation(s).into_iter().enumerate() {
        if let Some(why) = misfit(s, world, p) {
            return fail(
                "mission.start",
                format!(
                    "the start formation ({} UAVs, {:?}, s_pref {:?}) does not fit: UAV {i} at {}: {why}",
                    s.mission.uavs,
                    s.formation.shape,
                    s.formation.s_pref,
                    fmt(p)
                ),
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Table 3.2's hexagon (s = 1.5 around the origin, goal on +y).
    #[test]
    fn start_formation_reproduces_table_3_2() {
        let s = crate::parse(
            "[mission]\nname='t'\nstart=[0.0,0.0,2.0]\ngoal=[0.0,7.0,2.0]\n\
             [formation]\ns_pref=1.5\n[world]\nmin=[-5.0,-5.0,0.0]\nmax=[5.0,10.0,4.0]\n",
            "t",
        )
        .unwrap();
        assert_eq!(s.mission.uavs, 6);
        let v = start_formation(&s);
        let table = [
            [1.5, 0.0],
            [0.75, -1.3],
            [0.75, 1.3],
            [-0.75, -1.3],
            [-1.5, 0.0],
            [-0.75, 1.3],
        ];
        for p in table {
            assert!(
                v.iter()
                    .any(|q| (q[0] - p[0]).abs() < 0.005 && (q[1] - p[1]).abs() < 0.005),
                "{p:?} missing from {v:?}"
            );
        }
    }
}
