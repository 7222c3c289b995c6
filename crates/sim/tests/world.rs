//! Signed distances against hand geometry.

use sim::nalgebra::{Vector2, Vector3};
use sim::{Obstacle, SimError, World};

const EPS: f64 = 1e-12;

fn tree() -> Obstacle {
    Obstacle::Cylinder {
        center: Vector2::new(2.0, 3.0),
        radius: 0.5,
        height: 4.0,
    }
}

#[test]
fn cylinder_distances() {
    let c = tree();
    // Beside the trunk: 3 m from the axis → 2.5 m.
    assert!((c.signed_distance(&Vector3::new(5.0, 3.0, 1.0)) - 2.5).abs() < EPS);
    // Above the top, over the axis: 1 m.
    assert!((c.signed_distance(&Vector3::new(2.0, 3.0, 5.0)) - 1.0).abs() < EPS);
    // Diagonal from the rim: 3 m out radially (2.5 past the rim), 2 m above.
    let d = c.signed_distance(&Vector3::new(5.0, 3.0, 6.0));
    assert!((d - (2.5f64.powi(2) + 4.0).sqrt()).abs() < EPS);
    // Inside, 0.2 m from the side, 1 m from the top: −0.2.
    assert!((c.signed_distance(&Vector3::new(2.3, 3.0, 3.0)) + 0.2).abs() < EPS);
}

#[test]
fn yawed_box_distances() {
    // 2 × 1 × 2 box at (0, 0, 1) rotated 90°: its long side now lies along y.
    let b = Obstacle::Box {
        center: Vector3::new(0.0, 0.0, 1.0),
        size: Vector3::new(2.0, 1.0, 2.0),
        yaw: std::f64::consts::FRAC_PI_2,
    };
    // Along world x the half-width is 0.5: a point at x = 3 is 2.5 away.
    assert!((b.signed_distance(&Vector3::new(3.0, 0.0, 1.0)) - 2.5).abs() < 1e-9);
    // Along world y the half-length is 1: y = 3 is 2 away.
    assert!((b.signed_distance(&Vector3::new(0.0, 3.0, 1.0)) - 2.0).abs() < 1e-9);
    // 45° yaw, unit cube: corner at x = √2/2 on the x axis.
    let d = Obstacle::Box {
        center: Vector3::new(0.0, 0.0, 0.5),
        size: Vector3::new(1.0, 1.0, 1.0),
        yaw: std::f64::consts::FRAC_PI_4,
    };
    let dist = d.signed_distance(&Vector3::new(2.0, 0.0, 0.5));
    assert!((dist - (2.0 - 0.5f64.sqrt())).abs() < 1e-9);
    // Centre: −0.5 (half the edge).
    assert!((d.signed_distance(&Vector3::new(0.0, 0.0, 0.5)) + 0.5).abs() < 1e-12);
}

#[test]
fn world_distance_includes_ground_only_when_present() {
    let mut w = World {
        min: Vector3::zeros(),
        max: Vector3::repeat(10.0),
        ground: true,
        obstacles: vec![Obstacle::Sphere {
            center: Vector3::new(5.0, 5.0, 5.0),
            radius: 1.0,
        }],
    };
    let p = Vector3::new(5.0, 5.0, 1.5);
    assert!((w.distance_to_obstacles(&p) - 1.5).abs() < EPS); // ground below
    assert!((w.distance_to_obstacles_only(&p) - 2.5).abs() < EPS); // sphere
    w.ground = false;
    assert!((w.distance_to_obstacles(&p) - 2.5).abs() < EPS);
    w.obstacles.clear();
    assert_eq!(w.distance_to_obstacles(&p), f64::INFINITY);
}

#[test]
fn degenerate_worlds_are_rejected() {
    let mut w = World {
        min: Vector3::zeros(),
        max: Vector3::repeat(10.0),
        ground: true,
        obstacles: vec![tree()],
    };
    assert!(w.validate().is_ok());
    w.obstacles.push(Obstacle::Sphere {
        center: Vector3::zeros(),
        radius: 0.0,
    });
    assert!(matches!(
        w.validate(),
        Err(SimError::InvalidObstacle { index: 1, .. })
    ));
    w.obstacles.pop();
    w.max.x = f64::NAN;
    assert_eq!(w.validate(), Err(SimError::InvalidBounds));
}

/// `World::from_spec`: every obstacle kind of the config schema lands where
/// the file puts it, with the box yaw turned from degrees to radians (a
/// point just inside the yawed box's corner is inside only if the yaw is).
#[test]
fn world_from_a_scenario() {
    let text = r#"
[mission]
name = "w"
uavs = 3
start = [5.0, 2.0, 1.5]
goal = [5.0, 18.0, 1.5]

[world]
min = [0.0, 0.0, 0.0]
max = [10.0, 20.0, 5.0]

[[world.obstacles]]
type = "cylinder"
center = [2.0, 10.0]
radius = 0.5
height = 4.0

[[world.obstacles]]
type = "box"
center = [8.0, 10.0, 1.0]
size = [2.0, 0.2, 2.0]
yaw_deg = 90.0

[[world.obstacles]]
type = "sphere"
center = [5.0, 12.0, 3.0]
radius = 0.4
"#;
    let s = config::parse(text, "w.toml").expect("valid scenario");
    let w = World::from_spec(&s.world().unwrap());
    assert_eq!(w.obstacles.len(), 3);
    assert_eq!(
        (w.min, w.max),
        (Vector3::zeros(), Vector3::new(10.0, 20.0, 5.0))
    );
    // Cylinder: 1 m from its axis → 0.5 m from its surface.
    assert!((w.obstacles[0].signed_distance(&Vector3::new(3.0, 10.0, 1.0)) - 0.5).abs() < 1e-9);
    // Box yawed 90°: 0.2 wide in x, 2 m long in y.
    assert!(w.obstacles[1].signed_distance(&Vector3::new(8.0, 10.9, 1.0)) < 0.0);
    assert!(w.obstacles[1].signed_distance(&Vector3::new(8.9, 10.0, 1.0)) > 0.0);
    // Sphere: centre is 0.4 m inside.
    assert!((w.obstacles[2].signed_distance(&Vector3::new(5.0, 12.0, 3.0)) + 0.4).abs() < 1e-9);
}
