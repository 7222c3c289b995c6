//! Ray vs ball `{ |x − c| ≤ r }`.

use nalgebra::Vector3;

/// First `t ∈ [0, t_max]` with `|o + t d − c| = r` (`d` unit): with
/// `m = o − c`, `b = m·d`, `k = |m|² − r²`, the roots are `−b ∓ √(b² − k)`.
/// The surface is hollow: from inside, the exit point is returned.
pub fn ray_sphere(
    origin: &Vector3<f64>,
    dir: &Vector3<f64>,
    center: &Vector3<f64>,
    radius: f64,
    t_max: f64,
) -> Option<f64> {
    let m = origin - center;
    let b = m.dot(dir);
    let k = m.norm_squared() - radius * radius;
    let disc = b * b - k;
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    [-b - sq, -b + sq]
        .into_iter()
        .find(|t| *t >= 0.0)
        .filter(|t| *t <= t_max)
}
