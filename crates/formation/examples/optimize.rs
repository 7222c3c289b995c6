//! Fig. 3.23 (§3.6): four UAVs in a square, region x ∈ [1, 3], y ∈ [2, 6],
//! z ∈ [0, 4], waypoint (2, 3.5, 2), s_pref = 2.5, 1.5 ≤ s ≤ 2.5.
//! Run: `cargo run -p formation --example optimize`.

use formation::optimize::{
    FormationInput, Formulation, SqpSettings, Weights, optimize_formation_in,
};
use formation::region::Polytope;
use formation::shape::{Frame, ShapeKind};
use nalgebra::Vector3;

fn main() {
    let region = Polytope::from_box(&Vector3::new(1.0, 2.0, 0.0), &Vector3::new(3.0, 6.0, 4.0));
    for (w_t, w_s, w_r) in [(1.0, 1.0, 0.2), (1.0, 0.2, 1.0)] {
        let input = FormationInput {
            kind: ShapeKind::Polygon,
            n: 4,
            frame: Frame::from_heading(std::f64::consts::FRAC_PI_2),
            waypoint: Vector3::new(2.0, 3.5, 2.0),
            region: &region,
            shrink: 0.0,
            weights: Weights { w_t, w_s, w_r },
            s_pref: 2.5,
            s_lower: 1.5,
            theta_pref: 0.0,
            theta_max: 1.2,
            switch_cost: 0.0,
            preferred: ShapeKind::Polygon,
            prev_rotation: 0.0,
        };
        for form in [Formulation::Reduced, Formulation::Vertices] {
            match optimize_formation_in(&input, &SqpSettings::default(), form) {
                Ok(s) => {
                    println!(
                        "w = ({w_t}, {w_s}, {w_r}) {form:?}: s = {:.4} m, θ = {:.4} rad, J = {:.5}",
                        s.size, s.rotation, s.cost
                    );
                    for v in &s.vertices {
                        println!("    ({:.3}, {:.3}, {:.3})", v.x, v.y, v.z);
                    }
                }
                Err(e) => println!("w = ({w_t}, {w_s}, {w_r}) {form:?}: {e}"),
            }
        }
    }
}
