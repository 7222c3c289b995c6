//! World geometry: axis-aligned bounds, an optional ground plane z = 0 and
//! convex obstacles (DESIGN §7, §8 `world.json`). World frame: x east,
//! y north, z up (m); the ground is the plane z = 0.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::SimError;

/// One obstacle, in the world frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Obstacle {
    /// Vertical cylinder (a tree trunk) standing on z = 0, occupying
    /// `{ |xy − center| ≤ radius, 0 ≤ z ≤ height }`.
    Cylinder {
        /// Axis position (m).
        center: Vector2<f64>,
        /// Radius (m), > 0.
        radius: f64,
        /// Height above z = 0 (m), > 0.
        height: f64,
    },
    /// Box (a building) rotated by `yaw` about the vertical axis through its
    /// centre: `{ center + Rz(yaw)·u : |u_i| ≤ size_i / 2 }`.
    Box {
        /// Centre (m).
        center: Vector3<f64>,
        /// Full edge lengths along the box's own axes (m), each > 0.
        size: Vector3<f64>,
        /// Rotation about +z (rad, counter-clockwise seen from above).
        yaw: f64,
    },
    /// Ball `{ |p − center| ≤ radius }`.
    Sphere {
        /// Centre (m).
        center: Vector3<f64>,
        /// Radius (m), > 0.
        radius: f64,
    },
}

/// The simulated world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct World {
    /// Lower corner of the mission volume (m). Not an obstacle: only used by
    /// whoever validates targets.
    pub min: Vector3<f64>,
    /// Upper corner of the mission volume (m).
    pub max: Vector3<f64>,
    /// Whether the plane z = 0 is solid (seen by the lidar, supports
    /// vehicles, counts for collisions).
    pub ground: bool,
    /// Obstacles.
    pub obstacles: Vec<Obstacle>,
}

impl World {
    /// The world a scenario describes (`config::Scenario::world()`): the
    /// one place where the config crate's obstacles become simulation
    /// obstacles (yaw in degrees there, radians here).
    pub fn from_spec(spec: &config::WorldSpec) -> Self {
        use config::Obstacle as C;
        let obstacles = spec
            .obstacles
            .iter()
            .map(|o| match o {
                C::Cylinder {
                    center,
                    radius,
                    height,
                } => Obstacle::Cylinder {
                    center: Vector2::new(center[0], center[1]),
                    radius: *radius,
                    height: *height,
                },
                C::Box {
                    center,
                    size,
                    yaw_deg,
                } => Obstacle::Box {
                    center: Vector3::from(*center),
                    size: Vector3::from(*size),
                    yaw: yaw_deg.to_radians(),
                },
                C::Sphere { center, radius } => Obstacle::Sphere {
                    center: Vector3::from(*center),
                    radius: *radius,
                },
            })
            .collect();
        World {
            min: Vector3::from(spec.min),
            max: Vector3::from(spec.max),
            ground: spec.ground,
            obstacles,
        }
    }
}

impl Obstacle {
    /// Signed distance from `p` to the obstacle's surface (m): negative
    /// inside, exact outside and inside for all three shapes.
    ///
    /// * sphere: `|p − c| − r`;
    /// * box: with `q = |R(−yaw)(p − c)| − size/2` (component-wise),
    ///   `|max(q, 0)| + min(max_i q_i, 0)`;
    /// * cylinder: the same with the 2-D `q = (|p_xy − c| − r, |z − h/2| − h/2)`.
    pub fn signed_distance(&self, p: &Vector3<f64>) -> f64 {
        match self {
            Obstacle::Sphere { center, radius } => (p - center).norm() - radius,
            Obstacle::Box { center, size, yaw } => {
                let local = to_box_frame(p - center, *yaw);
                let q = local.abs() - size * 0.5;
                let outside = q.sup(&Vector3::zeros()).norm();
                outside + q.max().min(0.0)
            }
            Obstacle::Cylinder {
                center,
                radius,
                height,
            } => {
                let qr = (p.xy() - center).norm() - radius;
                let qz = (p.z - height * 0.5).abs() - height * 0.5;
                let outside = Vector2::new(qr.max(0.0), qz.max(0.0)).norm();
                outside + qr.max(qz).min(0.0)
            }
        }
    }

    /// Axis-aligned bounding box `(min, max)` in the world frame (m).
    pub fn aabb(&self) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            Obstacle::Sphere { center, radius } => {
                let r = Vector3::repeat(*radius);
                (center - r, center + r)
            }
            Obstacle::Cylinder {
                center,
                radius,
                height,
            } => (
                Vector3::new(center.x - radius, center.y - radius, 0.0),
                Vector3::new(center.x + radius, center.y + radius, *height),
            ),
            Obstacle::Box { center, size, yaw } => {
                let (s, c) = yaw.sin_cos();
                let h = size * 0.5;
                let ex = (c * h.x).abs() + (s * h.y).abs();
                let ey = (s * h.x).abs() + (c * h.y).abs();
                let e = Vector3::new(ex, ey, h.z);
                (center - e, center + e)
            }
        }
    }

    /// Bounding circle of the obstacle's footprint in the xy plane:
    /// `(centre, radius)` (m). Used by the lidar's azimuth cull.
    pub fn footprint_circle(&self) -> (Vector2<f64>, f64) {
        match self {
            Obstacle::Sphere { center, radius } => (center.xy(), *radius),
            Obstacle::Cylinder { center, radius, .. } => (*center, *radius),
            Obstacle::Box { center, size, .. } => (center.xy(), 0.5 * size.xy().norm()),
        }
    }

    fn validate(&self, index: usize) -> Result<(), SimError> {
        let bad = |reason| Err(SimError::InvalidObstacle { index, reason });
        let finite3 = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        match self {
            Obstacle::Sphere { center, radius } => {
                if !finite3(center) {
                    return bad("sphere centre is not finite");
                }
                if !(radius.is_finite() && *radius > 0.0) {
                    return bad("sphere radius must be finite and > 0");
                }
            }
            Obstacle::Cylinder {
                center,
                radius,
                height,
            } => {
                if !(center.x.is_finite() && center.y.is_finite()) {
                    return bad("cylinder centre is not finite");
                }
                if !(radius.is_finite() && *radius > 0.0) {
                    return bad("cylinder radius must be finite and > 0");
                }
                if !(height.is_finite() && *height > 0.0) {
                    return bad("cylinder height must be finite and > 0");
                }
            }
            Obstacle::Box { center, size, yaw } => {
                if !finite3(center) || !yaw.is_finite() {
                    return bad("box centre or yaw is not finite");
                }
                if !size.iter().all(|s| s.is_finite() && *s > 0.0) {
                    return bad("box size must be finite and > 0 on every axis");
                }
            }
        }
        Ok(())
    }
}

/// Rotates a world-frame offset into the frame of a box of the given yaw:
/// `R(−yaw)·v`.
pub(crate) fn to_box_frame(v: Vector3<f64>, yaw: f64) -> Vector3<f64> {
    let (s, c) = yaw.sin_cos();
    Vector3::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z)
}

impl World {
    /// Checks bounds and every obstacle (finite, positive sizes).
    pub fn validate(&self) -> Result<(), SimError> {
        let ok = self
            .min
            .iter()
            .zip(self.max.iter())
            .all(|(a, b)| a.is_finite() && b.is_finite() && a <= b);
        if !ok {
            return Err(SimError::InvalidBounds);
        }
        self.obstacles
            .iter()
            .enumerate()
            .try_for_each(|(i, o)| o.validate(i))
    }

    /// Signed distance from `p` to the nearest obstacle surface (m),
    /// negative inside an obstacle; the ground counts when `ground` (its
    /// distance is `p.z`). `f64::INFINITY` if there is nothing at all.
    /// Clearance of a body of radius r is this minus r.
    pub fn distance_to_obstacles(&self, p: &Vector3<f64>) -> f64 {
        let ground = if self.ground { p.z } else { f64::INFINITY };
        ground.min(self.distance_to_obstacles_only(p))
    }

    /// As [`World::distance_to_obstacles`] but without the ground: nearest
    /// obstacle surface only (m), `f64::INFINITY` with no obstacles.
    pub fn distance_to_obstacles_only(&self, p: &Vector3<f64>) -> f64 {
        self.obstacles
            .iter()
            .map(|o| o.signed_distance(p))
            .fold(f64::INFINITY, f64::min)
    }
}
