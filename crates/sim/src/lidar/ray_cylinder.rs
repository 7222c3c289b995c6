//! Ray vs vertical cylinder `{ |x_xy − c| ≤ r, 0 ≤ z ≤ h }`, analytic.

use nalgebra::{Vector2, Vector3};

/// First `t ∈ [0, t_max]` on the cylinder's surface.
///
/// Side: with `m = o_xy − c`, `a = |d_xy|²`, `b = m·d_xy`,
/// `k = |m|² − r²`, the roots `(−b ∓ √(b² − a k)) / a` count when
/// `0 ≤ z ≤ h` there. Caps: `t = (z_cap − o_z) / d_z` for z_cap ∈ {0, h}
/// count when `|x_xy − c| ≤ r` there. The least non-negative candidate
/// wins (hollow surface: from inside, the exit point).
pub fn ray_cylinder(
    origin: &Vector3<f64>,
    dir: &Vector3<f64>,
    center: &Vector2<f64>,
    radius: f64,
    height: f64,
    t_max: f64,
) -> Option<f64> {
    let mut best = f64::INFINITY;
    let m = origin.xy() - center;
    let dxy = dir.xy();
    let a = dxy.norm_squared();
    let r2 = radius * radius;
    if a > 1e-18 {
        let b = m.dot(&dxy);
        let k = m.norm_squared() - r2;
        let disc = b * b - a * k;
        if disc >= 0.0 {
            let sq = disc.sqrt();
            for t in [(-b - sq) / a, (-b + sq) / a] {
                let z = origin.z + t * dir.z;
                if t >= 0.0 && t < best && (0.0..=height).contains(&z) {
                    best = t;
                }
            }
        }
    }
    if dir.z != 0.0 {
        for zc in [0.0, height] {
            let t = (zc - origin.z) / dir.z;
            if t >= 0.0 && t < best && (m + dxy * t).norm_squared() <= r2 {
                best = t;
            }
        }
    }
    (best <= t_max).then_some(best)
}
