//! Ray vs another UAV's body: the ball of the vehicle radius at its centre.

use nalgebra::Vector3;

use super::ray_sphere::ray_sphere;

/// First hit `t ∈ [0, t_max]` on the body sphere of a UAV at `position`
/// with body `radius` (see [`ray_sphere`]).
pub fn ray_uav(
    origin: &Vector3<f64>,
    dir: &Vector3<f64>,
    position: &Vector3<f64>,
    radius: f64,
    t_max: f64,
) -> Option<f64> {
    ray_sphere(origin, dir, position, radius, t_max)
}
