//! Sensing (DESIGN §3 step 1): the own scan minus the bodies of the live
//! members of the own group; everything else is an obstacle.
//!
//! An agent knows the other members' positions only as of the previous
//! step's consensus, and they have moved since, towards the targets that
//! every member computed alike. So a member's body is somewhere on the
//! segment from its last agreed position to its last target: points within
//! `clearance` of that segment are its body, not an obstacle.

use formation::nalgebra::Vector3;
use formation::segment::point_segment_distance as segment_distance;

/// Scan points (world frame) farther than `clearance` from every member
/// body segment `(last position, last target)` (own body included).
pub fn obstacle_points(
    scan: &[[f32; 3]],
    members: &[(Vector3<f64>, Vector3<f64>)],
    clearance: f64,
) -> Vec<Vector3<f64>> {
    scan.iter()
        .map(|p| Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .filter(|p| {
            members
                .iter()
                .all(|(a, b)| segment_distance(p, a, b) > clearance)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn member_bodies_are_removed_others_kept() {
        let scan = [
            [1.0, 0.0, 0.0],
            [1.25, 0.0, 0.0],
            [3.0, 0.0, 0.0],
            [f32::NAN, 0.0, 0.0],
            [2.0, 0.25, 0.0],
        ];
        let at = Vector3::new(1.0, 0.1, 0.0);
        let kept = obstacle_points(&scan, &[(at, at)], 0.35);
        assert_eq!(
            kept,
            vec![Vector3::new(3.0, 0.0, 0.0), Vector3::new(2.0, 0.25, 0.0)]
        );
        // A member moving from (1, 0.1) to (2, 0.1) may be anywhere on the way.
        let kept = obstacle_points(&scan, &[(at, Vector3::new(2.0, 0.1, 0.0))], 0.35);
        assert_eq!(kept, vec![Vector3::new(3.0, 0.0, 0.0)]);
        assert_eq!(obstacle_points(&scan, &[], 0.35).len(), 4);
    }
}
