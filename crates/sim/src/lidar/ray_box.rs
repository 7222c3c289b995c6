//! Ray vs box rotated about z (yaw), analytic slabs in the box frame.

use nalgebra::Vector3;

use crate::world::to_box_frame;

/// First `t ∈ [0, t_max]` on the surface of the box
/// `{ c + Rz(yaw) u : |u_i| ≤ s_i / 2 }`.
///
/// In the box frame (`o' = R(−yaw)(o − c)`, `d' = R(−yaw) d`) each axis
/// gives the slab interval `t ∈ [(−h_i − o'_i)/d'_i, (h_i − o'_i)/d'_i]`
/// (sorted); the ray is inside the box on `[max lows, min highs]`. Entry if
/// it is ≥ 0, else the exit (hollow surface, from inside).
pub fn ray_box(
    origin: &Vector3<f64>,
    dir: &Vector3<f64>,
    center: &Vector3<f64>,
    size: &Vector3<f64>,
    yaw: f64,
    t_max: f64,
) -> Option<f64> {
    let o = to_box_frame(origin - center, yaw);
    let d = to_box_frame(*dir, yaw);
    let h = size * 0.5;
    let mut lo = f64::NEG_INFINITY;
    let mut hi = f64::INFINITY;
    for i in 0..3 {
        if d[i].abs() < 1e-15 {
            if o[i].abs() > h[i] {
                return None;
            }
        } else {
            let t1 = (-h[i] - o[i]) / d[i];
            let t2 = (h[i] - o[i]) / d[i];
            lo = lo.max(t1.min(t2));
            hi = hi.min(t1.max(t2));
        }
    }
    if lo > hi || hi < 0.0 {
        return None;
    }
    let t = if lo >= 0.0 { lo } else { hi };
    (t <= t_max).then_some(t)
}
