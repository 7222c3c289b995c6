//! Target assignment (§3.7) on the example of Tables 3.8-3.10.
//!
//! Four UAVs sit on T₃, T₁, T₄, T₂ and move to T'₁ … T'₄. The linear
//! bottleneck assignment keeps the order (UAV1 → T'₃, UAV2 → T'₁,
//! UAV3 → T'₄, UAV4 → T'₂) with a longest path of 6.08 m.
//!
//! `cargo run -p formation --example assign`

use formation::assign::{bottleneck_assignment, distance_matrix};
use formation::nalgebra::Vector3;

fn main() {
    let p = |x, y| Vector3::new(x, y, 0.0);
    let uavs = [p(5.0, 6.0), p(10.0, 1.0), p(10.0, 6.0), p(5.0, 1.0)];
    let targets = [p(9.0, 7.0), p(6.0, 7.0), p(6.0, 10.0), p(9.0, 10.0)];
    let cost = distance_matrix(&uavs, &targets);
    println!("C =");
    for row in &cost {
        let r: Vec<String> = row.iter().map(|c| format!("{c:5.2}")).collect();
        println!("  {}", r.join(" "));
    }
    match bottleneck_assignment(&cost) {
        Ok(a) => {
            for (i, j) in a.target_of.iter().enumerate() {
                println!("UAV {} -> T'{} ({:.2} m)", i + 1, j + 1, cost[i][*j]);
            }
            println!("bottleneck {:.2} m, total {:.2} m", a.bottleneck, a.total);
        }
        Err(e) => println!("no assignment: {e}"),
    }
}
