//! IRIS on the 2-D example of thesis §3.5 (Tables 3.6 and 3.7): bounds
//! 0-10 m × 0-7 m, three rectangular obstacles, waypoint (5, 4). Prints the
//! region rows `aᵀ x ≤ b` (eq. 3-11), the inscribed ellipse and the volume
//! (area) after each IRIS iteration.
//!
//! `cargo run -p formation --example iris`

use formation::nalgebra::Vector2;
use formation::region::{IrisSettings, Obstacles, Polytope, iris, remove_redundant};

fn main() {
    // Table 3.7: centre (x, y), width (X), length (Y).
    let table = [
        (2.5, 3.5, 1.0, 5.0),
        (5.5, 5.5, 1.0, 1.0),
        (7.5, 3.5, 1.0, 5.0),
    ];
    let polytopes = table
        .iter()
        .map(|&(cx, cy, w, l)| {
            let (hw, hl) = (w / 2.0, l / 2.0);
            vec![
                Vector2::new(cx - hw, cy - hl),
                Vector2::new(cx + hw, cy - hl),
                Vector2::new(cx + hw, cy + hl),
                Vector2::new(cx - hw, cy + hl),
            ]
        })
        .collect();
    let obstacles = Obstacles {
        points: Vec::new(),
        polytopes,
    };
    let bounds = Polytope::from_box(&Vector2::new(0.0, 0.0), &Vector2::new(10.0, 7.0));
    let waypoint = Vector2::new(5.0, 4.0);

    match iris(&waypoint, &obstacles, &bounds, &IrisSettings::default()) {
        Ok(region) => {
            let rows = remove_redundant(&region.polytope, 1e-9);
            println!(
                "{} rows ({} before redundancy removal):",
                rows.len(),
                region.polytope.len()
            );
            for (a, b) in rows.a.iter().zip(&rows.b) {
                println!("  [{:8.4} {:8.4}] x ≤ {:8.4}", a.x, a.y, b);
            }
            let e = &region.ellipsoid;
            println!(
                "ellipse centre ({:.3}, {:.3}), L = {:.3?}",
                e.center.x, e.center.y, e.l
            );
            println!("areas per iteration: {:.4?}", region.volumes);
        }
        Err(e) => eprintln!("IRIS failed: {e}"),
    }
}
