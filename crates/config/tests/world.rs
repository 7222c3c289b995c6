//! Procedural forest and `world.json`.

use config::{Obstacle, WorldSpec, parse};

fn forest_text(count: usize, seed: u64) -> String {
    format!(
        "[mission]\nname = \"f\"\nseed = {seed}\nstart = [17.5, 5.0, 1.57]\ngoal = [17.5, 40.0, 1.57]\n\
         [world]\nmin = [0.0, 0.0, 0.0]\nmax = [35.0, 45.0, 8.0]\n\
         [[world.obstacles]]\ntype = \"box\"\ncenter = [10.0, 20.0, 4.0]\nsize = [4.0, 6.0, 8.0]\nyaw_deg = 30.0\n\
         [world.random_forest]\ncount = {count}\nradius = [0.15, 0.4]\narea_min = [5.0, 8.0]\n\
         area_max = [30.0, 38.0]\nkeep_clear = [[17.5, 5.0, 2.5], [17.5, 40.0, 2.5], [17.5, 20.0, 3.0]]\n"
    )
}

fn trunks(w: &WorldSpec) -> Vec<([f64; 2], f64, f64)> {
    w.obstacles
        .iter()
        .filter_map(|o| match *o {
            Obstacle::Cylinder {
                center,
                radius,
                height,
            } => Some((center, radius, height)),
            _ => None,
        })
        .collect()
}

#[test]
fn same_seed_same_world_different_seed_different_world() {
    let a = parse(&forest_text(40, 1), "a").unwrap().world().unwrap();
    let b = parse(&forest_text(40, 1), "b").unwrap().world().unwrap();
    let c = parse(&forest_text(40, 2), "c").unwrap().world().unwrap();
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert_eq!(a.obstacles.len(), 41);
    assert_eq!(c.obstacles.len(), 41);
    // with_seed regenerates the same way.
    let d = parse(&forest_text(40, 1), "d")
        .unwrap()
        .with_seed(2)
        .unwrap();
    assert_eq!(d.world().unwrap(), c);
}

#[test]
fn forest_respects_area_radii_keep_clear_and_min_gap() {
    let s = parse(&forest_text(150, 7), "f").unwrap();
    let w = s.world().unwrap();
    // Explicit obstacle first, unchanged.
    assert_eq!(w.obstacles[0], s.world.obstacles[0]);
    let t = trunks(&w);
    assert_eq!(t.len(), 150);
    let keep = [[17.5, 5.0, 2.5], [17.5, 40.0, 2.5], [17.5, 20.0, 3.0]];
    for (i, &(c, r, h)) in t.iter().enumerate() {
        assert_eq!(h, 8.0, "full world height");
        assert!((0.15..=0.4).contains(&r));
        assert!((5.0..=30.0).contains(&c[0]) && (8.0..=38.0).contains(&c[1]));
        for k in keep {
            let d = ((c[0] - k[0]).powi(2) + (c[1] - k[1]).powi(2)).sqrt();
            assert!(
                d >= k[2] + r - 1e-12,
                "trunk {i} enters keep-clear disc {k:?}"
            );
        }
        for (j, &(cj, rj, _)) in t.iter().enumerate().skip(i + 1) {
            let d = ((c[0] - cj[0]).powi(2) + (c[1] - cj[1]).powi(2)).sqrt();
            assert!(
                d - r - rj >= 1.0 - 1e-12,
                "trunks {i}, {j}: gap {}",
                d - r - rj
            );
        }
        // Box of 4 × 6 yawed 30° about (10, 20): the gap to its footprint,
        // brute force over its outline.
        let (sn, cs) = 30f64.to_radians().sin_cos();
        let mut gap = f64::INFINITY;
        for k in 0..=400 {
            let u = k as f64 / 400.0;
            for (lx, ly) in [
                (-2.0 + 4.0 * u, -3.0),
                (-2.0 + 4.0 * u, 3.0),
                (-2.0, -3.0 + 6.0 * u),
                (2.0, -3.0 + 6.0 * u),
            ] {
                let (x, y) = (10.0 + cs * lx - sn * ly, 20.0 + sn * lx + cs * ly);
                gap = gap.min(((c[0] - x).powi(2) + (c[1] - y).powi(2)).sqrt() - r);
            }
        }
        assert!(gap >= 1.0 - 0.02, "trunk {i} is {gap} m from the box");
    }
}

#[test]
fn min_gap_key_changes_spacing() {
    let text = forest_text(30, 3).replace("keep_clear", "min_gap = 3.0\nkeep_clear");
    let w = parse(&text, "f").unwrap().world().unwrap();
    let t = trunks(&w);
    for i in 0..t.len() {
        for j in i + 1..t.len() {
            let d = ((t[i].0[0] - t[j].0[0]).powi(2) + (t[i].0[1] - t[j].0[1]).powi(2)).sqrt();
            assert!(d - t[i].1 - t[j].1 >= 3.0 - 1e-12);
        }
    }
}

#[test]
fn world_json_matches_design_schema() {
    let text = "[mission]\nname = \"j\"\nstart = [5.0, 2.0, 1.5]\ngoal = [5.0, 18.0, 1.5]\n\
        [vehicle]\nradius = 0.25\n\
        [world]\nmin = [0.0, 0.0, 0.0]\nmax = [10.0, 20.0, 5.0]\nground = false\n\
        [[world.obstacles]]\ntype = \"cylinder\"\ncenter = [1.0, 10.0]\nradius = 0.3\nheight = 4.0\n\
        [[world.obstacles]]\ntype = \"box\"\ncenter = [8.0, 10.0, 1.0]\nsize = [1.0, 2.0, 2.0]\n\
        [[world.obstacles]]\ntype = \"sphere\"\ncenter = [5.0, 10.0, 4.0]\nradius = 0.5\n";
    let w = parse(text, "j").unwrap().world().unwrap();
    let json = w.to_json();
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let top: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    let mut top_sorted = top.clone();
    top_sorted.sort();
    assert_eq!(
        top_sorted,
        ["ground", "max", "min", "obstacles", "vehicle_radius"]
    );
    assert_eq!(v["min"], serde_json::json!([0.0, 0.0, 0.0]));
    assert_eq!(v["max"], serde_json::json!([10.0, 20.0, 5.0]));
    assert_eq!(v["ground"], serde_json::json!(false));
    assert_eq!(v["vehicle_radius"], serde_json::json!(0.25));
    let obs = v["obstacles"].as_array().unwrap();
    assert_eq!(
        obs[0],
        serde_json::json!({"type": "cylinder", "center": [1.0, 10.0], "radius": 0.3, "height": 4.0})
    );
    assert_eq!(
        obs[1],
        serde_json::json!({"type": "box", "center": [8.0, 10.0, 1.0], "size": [1.0, 2.0, 2.0], "yaw_deg": 0.0})
    );
    assert_eq!(
        obs[2],
        serde_json::json!({"type": "sphere", "center": [5.0, 10.0, 4.0], "radius": 0.5})
    );
    assert_eq!(WorldSpec::from_json(&json).unwrap(), w);
}

#[test]
fn forest_world_json_round_trips() {
    let w = parse(&forest_text(60, 5), "f").unwrap().world().unwrap();
    let back = WorldSpec::from_json(&w.to_json()).unwrap();
    assert_eq!(back, w);
}
