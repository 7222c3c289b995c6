//! Direction decision (§3.3) on the example of Table 3.1 / Fig. 3.15.
//!
//! Three UAVs, Θ = 45° … 135° in 9° steps, α = 90°, R_det = 3 m,
//! w_a = w_d = 1. With a step of 1.5 m the team turns to 45°; with 1.0 m it
//! goes straight on.
//!
//! `cargo run -p formation --example direction`

use formation::direction::{
    DirectionParams, angle_costs, angle_to_goal, best_heading, cost_sum, obstacle_costs, waypoint,
};
use formation::nalgebra::Vector3;

fn main() {
    let center = Vector3::new(5.0, 2.0, 0.0);
    let goal = Vector3::new(5.0, 8.0, 0.0);
    let alpha = angle_to_goal(&center, &goal);
    let headings: Vec<f64> = (0..11)
        .map(|k| (45.0 + 9.0 * k as f64).to_radians())
        .collect();
    // d_Θ of each UAV (m), as printed in the thesis.
    let d = [
        vec![
            3.0, 1.57, 1.43, 1.34, 1.28, 1.27, 1.29, 1.34, 1.43, 1.57, 1.80,
        ],
        vec![3.0; 11],
        vec![3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 2.20, 1.70, 1.41],
    ];
    for step in [1.5, 1.0] {
        let p = DirectionParams {
            w_a: 1.0,
            w_d: 1.0,
            r_det: 3.0,
            step_length: step,
            ..DirectionParams::default()
        };
        println!("step length {step} m");
        // Each UAV prices its headings (eq. 3-4); after Alg. 3.1 every UAV
        // holds all rows and sums them (eq. 3-5).
        let rows: Vec<Vec<f64>> = d
            .iter()
            .map(|di| angle_costs(&obstacle_costs(di, &p), &headings, alpha, p.w_a))
            .collect();
        for (i, r) in rows.iter().enumerate() {
            println!("  c_{}   = {}", i + 1, fmt(r));
        }
        let sum = cost_sum(&rows);
        println!("  c_sum = {}", fmt(&sum));
        match best_heading(&sum, &headings, alpha) {
            Some(j) => {
                let w = waypoint(&center, headings[j], step);
                println!(
                    "  θ* = {:.0}°, waypoint ({:.2}, {:.2})",
                    headings[j].to_degrees(),
                    w.x,
                    w.y
                );
            }
            None => println!("  every heading blocked: hold"),
        }
    }
}

fn fmt(r: &[f64]) -> String {
    let v: Vec<String> = r.iter().map(|c| format!("{c:5.2}")).collect();
    v.join(" ")
}
