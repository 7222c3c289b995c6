//! Distance from a point to a segment, the one geometric query the body
//! filter, the path checks and the closest approach of two flights share.

use nalgebra::Vector3;

/// `min_{t ∈ [0, 1]} ‖p − (a + t (b − a))‖`: the distance from `p` to the
/// segment `[a, b]` (to `a` when the segment is a point).
pub fn point_segment_distance(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inside_beyond_and_degenerate() {
        let (a, b) = (Vector3::new(0.0, 0.0, 0.0), Vector3::new(2.0, 0.0, 0.0));
        let d = |x: f64, y: f64| point_segment_distance(&Vector3::new(x, y, 0.0), &a, &b);
        assert_eq!(d(1.0, 0.5), 0.5);
        assert_eq!(d(-3.0, 4.0), 5.0); // beyond a: distance to a
        assert_eq!(d(5.0, 4.0), 5.0); // beyond b: distance to b
        assert_eq!(
            point_segment_distance(&Vector3::new(3.0, 4.0, 0.0), &a, &a),
            5.0
        );
    }
}
