//! The one place where the scenario (crates/config) becomes a simulation
//! (crates/sim).

use anyhow::{Result, anyhow};
use config::Scenario;
use sim::nalgebra::Vector3;
use sim::{ControllerParams, LidarParams, Sim, VehicleParams, World};

/// The world actually flown (explicit obstacles + procedural forest).
pub fn world(s: &Scenario) -> Result<World> {
    let spec = s.world().map_err(|e| anyhow!("{e}"))?;
    Ok(World::from_spec(&spec))
}

/// Vehicle, controller and lidar parameters from the scenario.
pub fn params(s: &Scenario) -> (VehicleParams, ControllerParams, LidarParams) {
    let vehicle = VehicleParams {
        radius: s.vehicle.radius,
        physics_hz: f64::from(s.vehicle.physics_hz),
        ..Default::default()
    };
    let controller = ControllerParams {
        v_pref: s.vehicle.v_pref,
        ..Default::default()
    };
    let lidar = LidarParams {
        channels: s.sensing.lidar_channels as usize,
        vfov_deg: s.sensing.lidar_vfov_deg,
        points_per_channel: s.sensing.lidar_points_per_channel as usize,
        range: s.sensing.r_det,
    };
    (vehicle, controller, lidar)
}

/// The simulation at t = 0: every UAV hovering at its start vertex.
pub fn build_sim(s: &Scenario) -> Result<Sim> {
    let (vehicle, controller, lidar) = params(s);
    let starts: Vec<Vector3<f64>> = s.start_positions().into_iter().map(Vector3::from).collect();
    Sim::new(world(s)?, &starts, vehicle, controller, lidar).map_err(|e| anyhow!("{e}"))
}
