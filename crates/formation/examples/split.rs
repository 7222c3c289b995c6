//! Split and merge decisions (§3.4).
//!
//! Split: the hexagon of Table 3.2 with the best angles of Table 3.3 splits
//! into UAVs 1-3 (right) and 4-6 (left). Merge: two triangles side by side
//! after a trunk merge when their outlines are within s_pref of each other
//! and both turn towards the centre line.
//!
//! `cargo run -p formation --example split`

use formation::nalgebra::Vector2;
use formation::shape::ShapeKind;
use formation::split_merge::{
    GroupOutline, GroupState, merge_decision, merge_distance, sigma, split_decision,
};

fn main() {
    let goal = Vector2::new(0.0, 7.0);
    let positions = [
        Vector2::new(1.5, 0.0),
        Vector2::new(0.75, -1.3),
        Vector2::new(0.75, 1.3),
        Vector2::new(-0.75, -1.3),
        Vector2::new(-1.5, 0.0),
        Vector2::new(-0.75, 1.3),
    ];
    let best: Vec<Option<f64>> = [70.0f64, 75.0, 65.0, 105.0, 110.0, 115.0]
        .iter()
        .map(|d| Some(d.to_radians()))
        .collect();
    for (i, p) in positions.iter().enumerate() {
        println!(
            "UAV {}: σ = {:6.2}, θ* = {:.0}°",
            i + 1,
            sigma(&Vector2::zeros(), &goal, p),
            best[i].unwrap_or(f64::NAN).to_degrees()
        );
    }
    match split_decision(&positions, &goal, &best) {
        Some(s) => println!(
            "split: right = {:?}, left = {:?} (1-based)",
            s.right.iter().map(|i| i + 1).collect::<Vec<_>>(),
            s.left.iter().map(|i| i + 1).collect::<Vec<_>>()
        ),
        None => println!("no split"),
    }

    let triangle = GroupOutline {
        kind: ShapeKind::Polygon,
        members: 3,
        size: 1.4,
    };
    let threshold = merge_distance(1.4, &triangle, &triangle);
    println!("\nmerge distance for two triangles of 1.4 m: {threshold:.3} m");
    for d in [4.0, 3.0] {
        let groups = [
            GroupState {
                center: Vector2::new(-d / 2.0, 0.0),
                heading: Some(80f64.to_radians()),
                sees_other: true,
                passing: Default::default(),
            },
            GroupState {
                center: Vector2::new(d / 2.0, 0.0),
                heading: Some(100f64.to_radians()),
                sees_other: true,
                passing: Default::default(),
            },
        ];
        let merge = merge_decision(
            &groups,
            &Vector2::zeros(),
            &Vector2::new(0.0, 20.0),
            threshold,
        );
        println!("centres {d} m apart, turning inwards: merge = {merge}");
    }
}
