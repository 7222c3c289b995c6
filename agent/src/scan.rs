//! Sensing (DESIGN §3 step 1): the own scan minus the bodies of the live
//! members of the own group; everything else is an obstacle.

use formation::nalgebra::Vector3;

/// Scan points (world frame) farther than `clearance` from every position
/// in `members` (the own group's UAV centres, own position included).
pub fn obstacle_points(scan: &[[f32; 3]], members: &[Vector3<f64>], clearance: f64) -> Vec<Vector3<f64>> {
    let c2 = clearance * clearance;
    scan.iter()
        .map(|p| Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .filter(|p| members.iter().all(|m| (p - m).norm_squared() > c2))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn member_bodies_are_removed_others_kept() {
        let scan = [[1.0, 0.0, 0.0], [1.25, 0.0, 0.0], [3.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0]];
        let members = [Vector3::new(1.0, 0.1, 0.0)];
        let kept = obstacle_points(&scan, &members, 0.35);
        assert_eq!(kept, vec![Vector3::new(3.0, 0.0, 0.0)]);
        let kept = obstacle_points(&scan, &[], 0.35);
        assert_eq!(kept.len(), 3);
    }
}
