//! Ray vs the ground plane z = 0.

use nalgebra::Vector3;

/// `t = −o_z / d_z` for a downward ray from above the ground
/// (`o_z ≥ 0`, `d_z < 0`), if `t ≤ t_max`.
pub fn ray_ground(origin: &Vector3<f64>, dir: &Vector3<f64>, t_max: f64) -> Option<f64> {
    if dir.z >= 0.0 || origin.z < 0.0 {
        return None;
    }
    let t = -origin.z / dir.z;
    (t <= t_max).then_some(t)
}
