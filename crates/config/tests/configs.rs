//! Every file in `configs/` parses and validates, and each file's geometric
//! claims (in its comments and in configs/README.md) hold. The geometry here
//! is computed independently of the crate (axis-aligned boxes, cylinders).

use std::path::{Path, PathBuf};

use config::{Obstacle, Scenario, Shape, load};

fn configs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

fn scenario(name: &str) -> Scenario {
    load(&configs_dir().join(name)).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn every_file_parses_validates_and_generates_its_world() {
    let mut n = 0;
    for entry in std::fs::read_dir(configs_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let s = load(&path).unwrap_or_else(|e| panic!("{e}"));
            let w = s.world().unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(w.min, s.world.min);
            let stem = path.file_stem().unwrap().to_str().unwrap();
            assert_eq!(s.mission.name, stem, "mission.name matches the file name");
            n += 1;
        }
    }
    assert!(n >= 6, "found {n} scenario files");
}

#[test]
fn built_in_forest_is_the_file() {
    let file = std::fs::read_to_string(configs_dir().join("forest.toml")).unwrap();
    assert_eq!(config::FOREST_TOML, file);
    assert_eq!(Scenario::forest().unwrap(), scenario("forest.toml"));
}

/// Table 4.1, and the scenario's start/goal.
#[test]
fn forest_has_table_4_1_parameters() {
    let s = scenario("forest.toml");
    let w = &s.weights;
    assert_eq!(
        (w.w_a, w.w_d, w.w_t, w.w_s, w.w_r),
        (3.0, 4.0, 1.0, 0.5, 0.45)
    );
    assert_eq!((s.formation.s_pref, s.formation.s_lower), (1.4, 1.0));
    assert_eq!(s.sensing.r_det, 4.0);
    assert_eq!(s.vehicle.v_pref, 1.6);
    assert_eq!(s.planner.step_length, 1.1);
    assert_eq!(s.mission.start, [17.5, 5.0, 1.57]);
    assert_eq!(s.mission.goal, [17.5, 40.0, 1.57]);
    assert_eq!(s.mission.uavs, 6);
    assert_eq!((s.world.min, s.world.max), ([0.0; 3], [35.0, 45.0, 8.0]));
    assert!(
        s.world.random_forest.is_none(),
        "explicit trees, stable scenario"
    );
}

fn cylinders(s: &Scenario) -> Vec<([f64; 2], f64, f64)> {
    s.world
        .obstacles
        .iter()
        .map(|o| match *o {
            Obstacle::Cylinder {
                center,
                radius,
                height,
            } => (center, radius, height),
            ref other => panic!("forest has a non-cylinder {other:?}"),
        })
        .collect()
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

#[test]
fn forest_trunks_sizes_gaps_and_clear_start_goal() {
    let s = scenario("forest.toml");
    let t = cylinders(&s);
    assert!(t.len() >= 30);
    for (i, &(c, r, h)) in t.iter().enumerate() {
        // Every trunk is 0.15-0.4 m but the old split tree (r 1.3, see forest.toml).
        let split_tree = dist(c, [17.4, 14.5]) < 1e-9 && r == 1.3;
        assert!(
            (0.15..=0.4).contains(&r) || split_tree,
            "trunk {i} radius {r}"
        );
        assert_eq!(h, 8.0);
        for p in [[17.5, 5.0], [17.5, 40.0]] {
            assert!(dist(c, p) - r >= 2.5, "trunk {i} within 2.5 m of {p:?}");
        }
        for (j, &(cj, rj, _)) in t.iter().enumerate().skip(i + 1) {
            assert!(
                dist(c, cj) - r - rj >= 1.0,
                "trunks {i} and {j} closer than 1 m"
            );
        }
    }
}

#[test]
fn forest_split_trunk_has_passages_for_both_triangles() {
    let s = scenario("forest.toml");
    let t = cylinders(&s);
    let &(c, r, _) = t
        .iter()
        .find(|(c, _, _)| dist(*c, [17.4, 14.5]) < 1e-9)
        .expect("split tree at (17.4, 14.5)");
    assert_eq!(r, 1.3);
    // Lateral passage between the split trunk's surface and the nearest
    // trunk surface on each side, among trunks within ±2 m in y.
    let near: Vec<_> = t
        .iter()
        .filter(|(q, _, _)| (q[1] - c[1]).abs() <= 2.0 && q != &c)
        .collect();
    let left = near
        .iter()
        .filter(|(q, _, _)| q[0] < c[0])
        .map(|(q, rq, _)| (c[0] - r) - (q[0] + rq))
        .fold(f64::INFINITY, f64::min);
    let right = near
        .iter()
        .filter(|(q, _, _)| q[0] > c[0])
        .map(|(q, rq, _)| (q[0] - rq) - (c[0] + r))
        .fold(f64::INFINITY, f64::min);
    // A triangle of side 1.4 is 1.4 m wide, 1.8 m with its bodies (2.0 m
    // with the planner's margins); the hexagon at s_lower (2.6 m) is not
    // meant to squeeze through one side.
    assert!(left >= 2.2 && left.is_finite(), "left passage {left}");
    assert!(right >= 2.2 && right.is_finite(), "right passage {right}");
    assert!(
        (left - 2.55).abs() < 1e-9 && (right - 2.6).abs() < 1e-9,
        "{left} {right}"
    );
}

/// configs/forest-large.toml's claims: trunk sizes and spacing, 5.5 m clear
/// around start and goal, the split tree wider than the block of 24 with
/// 4.0 m passages, the lanes, the empty merge area, and entry and exit
/// pairs the block passes at s_pref (4.2 m + 0.4 m of bodies).
#[test]
fn forest_large_split_tree_lanes_and_pairs() {
    let s = scenario("forest-large.toml");
    assert_eq!(s.mission.uavs, 24);
    assert_eq!(s.formation.shape, config::Shape::Lattice);
    let t = cylinders(&s);
    assert!(t.len() >= 80);
    let split_tree = [25.0, 21.0];
    for (i, &(c, r, h)) in t.iter().enumerate() {
        assert!(
            (0.15..=0.4).contains(&r) || (dist(c, split_tree) < 1e-9 && r == 2.6),
            "trunk {i} radius {r}"
        );
        assert_eq!(h, 8.0);
        for p in [[25.0, 7.0], [25.0, 64.0]] {
            assert!(dist(c, p) - r >= 5.5, "trunk {i} within 5.5 m of {p:?}");
        }
        for (j, &(cj, rj, _)) in t.iter().enumerate().skip(i + 1) {
            assert!(dist(c, cj) - r - rj >= 1.0, "trunks {i} and {j}");
        }
    }
    // The block of 24 at s_pref: 3 × 1.4 m between its outer columns.
    let block = 3.0 * 1.4 + 2.0 * s.vehicle.radius;
    // Lateral passage between the split tree's surface and the nearest
    // trunk surface on each side, among trunks within ±2 m in y.
    let near: Vec<_> = t
        .iter()
        .filter(|(q, _, _)| (q[1] - split_tree[1]).abs() <= 2.0 && *q != split_tree)
        .collect();
    let side = |left: bool| {
        near.iter()
            .filter(|(q, _, _)| (q[0] < split_tree[0]) == left)
            .map(|(q, rq, _)| (q[0] - split_tree[0]).abs() - rq - 2.6)
            .fold(f64::INFINITY, f64::min)
    };
    assert!(2.6 * 2.0 > block, "the split tree is wider than the block");
    for (name, gap) in [("left", side(true)), ("right", side(false))] {
        assert!((gap - 4.0).abs() < 1e-9, "{name} passage {gap}");
    }
    // Entry and exit pairs: the two trunks within 0.5 m of y on either
    // side of the centre line, their surfaces ≥ 0.9 m wider apart than
    // the block.
    for (y, want) in [(12.0, 5.95), (56.0, 6.25)] {
        let pair: Vec<_> = t
            .iter()
            .filter(|(c, _, _)| (c[1] - y).abs() <= 0.5 && (c[0] - 25.0).abs() < 5.0)
            .collect();
        assert_eq!(pair.len(), 2, "pair at y {y}");
        let gap = (pair[1].0[0] - pair[0].0[0]).abs() - pair[0].1 - pair[1].1;
        assert!(
            (gap - want).abs() < 1e-9 && gap > block + 0.9,
            "pair at y {y}: {gap} m"
        );
    }
    // The lanes: centre-line trunks from y 27 to 33, nothing between the
    // lanes from y 35 to 54.
    let centre_line = t
        .iter()
        .filter(|(c, _, _)| (c[0] - 25.0).abs() < 0.5 && (27.0..=33.5).contains(&c[1]))
        .count();
    assert_eq!(centre_line, 2);
    for (i, &(c, r, _)) in t.iter().enumerate() {
        assert!(
            rect_gap(c, r, 19.0, 31.0, 35.0, 54.0) > 0.0,
            "trunk {i} in the merge area"
        );
    }
}

/// Distance from a disc surface to the rectangle [x0, x1] × [y0, y1].
fn rect_gap(c: [f64; 2], r: f64, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    let dx = (x0 - c[0]).max(c[0] - x1).max(0.0);
    let dy = (y0 - c[1]).max(c[1] - y1).max(0.0);
    (dx * dx + dy * dy).sqrt() - r
}

#[test]
fn forest_lanes_while_split_and_clear_merge_area() {
    let s = scenario("forest.toml");
    let t = cylinders(&s);
    // Centre-line trunks keep the groups apart up to Y ≈ 25.
    let centre_line = t
        .iter()
        .filter(|(c, _, _)| (c[0] - 17.5).abs() < 0.6 && (18.0..=25.0).contains(&c[1]))
        .count();
    assert!(centre_line >= 2);
    // Between the lanes, from Y 26.5 to 32, nothing (merge at Y ≈ 28).
    for (i, &(c, r, _)) in t.iter().enumerate() {
        assert!(
            rect_gap(c, r, 14.0, 21.0, 26.5, 32.0) > 0.0,
            "trunk {i} in the merge area"
        );
    }
    // The exit pair at Y 33.5 is narrower than the hexagon at s_pref with
    // bodies plus 0.1 m margins (3.4 m) but wider than at s_lower (2.4 m).
    let pair: Vec<_> = t
        .iter()
        .filter(|(c, _, _)| (c[1] - 33.5).abs() < 1e-9)
        .collect();
    assert_eq!(pair.len(), 2);
    let gap = (pair[1].0[0] - pair[0].0[0]).abs() - pair[0].1 - pair[1].1;
    assert!((gap - 3.4).abs() < 1e-9, "{gap}");
}

/// Free intervals in x along the line (y, z) through axis-aligned boxes.
fn free_x(s: &Scenario, y: f64, z: f64) -> Vec<(f64, f64)> {
    let mut blocked: Vec<(f64, f64)> = s
        .world
        .obstacles
        .iter()
        .filter_map(|o| match *o {
            Obstacle::Box {
                center,
                size,
                yaw_deg,
            } => {
                assert_eq!(yaw_deg, 0.0);
                let inside =
                    (y - center[1]).abs() < size[1] / 2.0 && (z - center[2]).abs() < size[2] / 2.0;
                inside.then(|| (center[0] - size[0] / 2.0, center[0] + size[0] / 2.0))
            }
            _ => None,
        })
        .collect();
    blocked.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut free = Vec::new();
    let mut x = s.world.min[0];
    for (a, b) in blocked {
        if a > x + 1e-9 {
            free.push((x, a));
        }
        x = x.max(b);
    }
    if s.world.max[0] > x + 1e-9 {
        free.push((x, s.world.max[0]));
    }
    free
}

fn close(a: &[(f64, f64)], b: &[(f64, f64)]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(p, q)| (p.0 - q.0).abs() < 1e-9 && (p.1 - q.1).abs() < 1e-9)
}

#[test]
fn urban_has_table_4_3_parameters_and_designed_streets() {
    let s = scenario("urban.toml");
    assert_eq!((s.formation.s_pref, s.formation.s_lower), (1.5, 1.2));
    assert_eq!(s.sensing.r_det, 7.0);
    assert_eq!(s.planner.step_length, 1.5);
    assert_eq!(s.vehicle.v_pref, 1.6);
    assert_eq!(s.mission.start, [17.5, 5.0, 1.57]);
    assert_eq!(s.mission.goal, [17.5, 90.0, 1.57]);
    assert_eq!(s.mission.goal[1] - s.mission.start[1], 85.0);
    let z = 1.57;
    assert!(close(&free_x(&s, 12.0, z), &[(14.5, 20.5)]), "entry street");
    // Two streets of 5 m around building A and B: a triangle of side 1.5
    // (1.9 m with bodies) fits each; the hexagon (3.4 m) could too, but
    // building A/B is on the centre line.
    for y in [29.0, 60.0] {
        assert!(
            close(&free_x(&s, y, z), &[(10.5, 15.5), (19.5, 24.5)]),
            "y = {y}"
        );
    }
    for y in [16.5, 45.0, 51.0, 74.0, 88.0] {
        assert!(close(&free_x(&s, y, z), &[(0.0, 35.0)]), "open at y = {y}");
    }
    let gap = free_x(&s, 81.0, z);
    assert!(close(&gap, &[(15.5, 19.5)]), "{gap:?}");
    let w = gap[0].1 - gap[0].0;
    let r = s.vehicle.radius;
    // The hexagon passes at s_pref with the planner's 0.1 m margin per side.
    assert!(
        w >= 2.0 * s.formation.s_pref + 2.0 * r + 2.0 * 0.1,
        "fits at s_pref with 0.1 margins"
    );
    assert!(
        w < 2.0 * s.formation.s_pref + 2.0 * r + 2.0 * 0.5,
        "a tight gap"
    );
}

#[test]
fn corridor_shrink_needs_shrinking() {
    let s = scenario("corridor-shrink.toml");
    let r = s.vehicle.radius;
    let f = &s.formation;
    assert_eq!((s.mission.uavs, f.shape), (6, Shape::Polygon));
    for z in [0.5, 1.57, 5.5] {
        let free = free_x(&s, 20.0, z);
        assert_eq!(free.len(), 1);
        let w = free[0].1 - free[0].0;
        assert!((w - 3.0).abs() < 1e-9);
        // Hexagon width 2 s (+ bodies): too wide at s_pref, fits at s_lower
        // even with 0.1 m margins.
        assert!(2.0 * f.s_pref + 2.0 * r > w);
        assert!(2.0 * f.s_lower + 2.0 * r + 0.2 <= w);
    }
    // The whole way from start to goal passes the corridor.
    assert!(s.mission.start[1] < 15.0 && s.mission.goal[1] > 25.0);
}

#[test]
fn corridor_rotate_needs_rotation() {
    let s = scenario("corridor-rotate.toml");
    let r = s.vehicle.radius;
    let f = &s.formation;
    let free = free_x(&s, 20.0, s.mission.start[2]);
    assert_eq!(free.len(), 1);
    let w = free[0].1 - free[0].0;
    assert!((w - 2.0).abs() < 1e-9);
    assert!(
        2.0 * f.s_lower + 2.0 * r > w,
        "flat does not fit even at s_lower"
    );
    // Rotated by theta_max it fits with 0.1 m margins, at s_lower and at s_pref,
    // and the rotated hexagon (vertical half extent s sin θ) clears ground and top.
    for s_ in [f.s_lower, f.s_pref] {
        assert!(
            2.0 * s_ * f.theta_max.cos() + 2.0 * r + 0.2 <= w,
            "s = {s_}"
        );
        let half = s_ * f.theta_max.sin() + r;
        assert!(s.mission.start[2] - half > s.world.min[2] + 0.5);
        assert!(s.mission.start[2] + half < s.world.max[2] - 0.5);
    }
    // Smallest rotation that fits at s_lower with 0.1 m margins: 0.795 rad.
    let theta_min = ((w - 2.0 * r - 0.2) / (2.0 * f.s_lower)).acos();
    assert!((theta_min - 0.7954).abs() < 1e-3 && theta_min < f.theta_max);
}

#[test]
fn lattice_switch_tunnel_admits_lattice_only() {
    let s = scenario("lattice-switch.toml");
    let (f, r) = (&s.formation, s.vehicle.radius);
    assert!(f.switching);
    assert_eq!(f.shape, Shape::Polygon);
    let zc = s.mission.start[2];
    // Free cross-section at y = 19: sample a 1 cm grid in (x, z) (boxes only).
    let inside = |x: f64, z: f64| {
        s.world.obstacles.iter().any(|o| match *o {
            Obstacle::Box { center, size, .. } => {
                (x - center[0]).abs() < size[0] / 2.0
                    && (19.0 - center[1]).abs() < size[1] / 2.0
                    && (z - center[2]).abs() < size[2] / 2.0
            }
            _ => false,
        })
    };
    let free_w = (0..2000)
        .filter(|i| !inside(*i as f64 * 0.01 + 0.005, zc))
        .count() as f64
        * 0.01;
    let free_h = (0..600)
        .filter(|i| !inside(10.0, *i as f64 * 0.01 + 0.005))
        .count() as f64
        * 0.01;
    assert!((free_w - 2.0).abs() < 0.011, "{free_w}");
    assert!((free_h - 1.2).abs() < 0.011, "{free_h}");
    // Lattice (width s, flat) at s_pref passes with 0.1 m margins.
    assert!(f.s_pref + 2.0 * r + 0.2 <= free_w);
    assert!(2.0 * r + 0.2 <= free_h);
    // Polygon at s_lower, any rotation in [0, theta_max], with the same
    // 0.1 m margins: too wide or too tall.
    for k in 0..=1000 {
        let th = f.theta_max * k as f64 / 1000.0;
        let width = 2.0 * f.s_lower * th.cos() + 2.0 * r + 0.2;
        let height = 2.0 * f.s_lower * th.sin() + 2.0 * r + 0.2;
        assert!(
            width > free_w || height > free_h,
            "polygon fits at θ = {th}"
        );
    }
    // Open after the tunnel (y 24 .. goal).
    assert!(s.mission.goal[1] - 24.0 >= 10.0);
}

#[test]
fn open_field_fits_3_to_32_uavs() {
    let s = scenario("open-field.toml");
    assert!(s.world.obstacles.is_empty() && s.world.random_forest.is_none());
    assert_eq!(s.mission.goal[1] - s.mission.start[1], 30.0);
    for n in [3, 6, 12, 24, 32] {
        let t = s
            .clone()
            .with_uavs(n)
            .unwrap_or_else(|e| panic!("{n}: {e}"));
        assert_eq!(t.start_positions().len(), n);
    }
    // n = 33: circumradius 1.4 / (2 sin(π/33)) = 7.364 m, + 0.2 > 7.5 m.
    let e = s.with_uavs(33).unwrap_err();
    assert_eq!(e.key(), Some("mission.start"));
    assert!(e.to_string().contains("(--uavs 33)"), "{e}");
    assert!(e.to_string().contains("outside the world bounds"), "{e}");
}
