//! Lidar: rings of rays cast against the world, first hit per ray
//! (DESIGN §7; thesis §4.1: full horizontal view, ±30° vertical, 10 Hz).
//!
//! The sensor sits at the vehicle's centre and is gimbal-stabilised: its
//! rings are horizontal whatever the vehicle's attitude, and azimuth 0 is
//! world +x (so scans do not depend on the vehicle's yaw either). Channel
//! `k` has elevation `lo + k (hi − lo) / (channels − 1)` (the FOV ends are
//! included; one channel looks at the FOV's middle), azimuth `j` is
//! `j · 360° / points_per_channel`. Returned points are in the world frame,
//! hits only, at most `range` from the sensor.
//!
//! One file per ray/shape pair; this module is the dispatcher with a
//! broad phase: obstacles whose bounding box is farther than `range` are
//! dropped once per scan, and each remaining obstacle (and each other UAV)
//! is tested only on the azimuths its bounding circle in the xy plane
//! subtends, which is exact for every elevation because a ray's xy
//! projection lies on its azimuth.

mod ray_box;
mod ray_cylinder;
mod ray_ground;
mod ray_sphere;
mod ray_uav;

pub use ray_box::ray_box;
pub use ray_cylinder::ray_cylinder;
pub use ray_ground::ray_ground;
pub use ray_sphere::ray_sphere;
pub use ray_uav::ray_uav;

use std::f64::consts::{PI, TAU};

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::world::{Obstacle, World};

/// Lidar configuration (config keys `lidar_channels`, `lidar_vfov_deg`,
/// `lidar_points_per_channel`, `r_det`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LidarParams {
    /// Number of rings, ≥ 1.
    pub channels: usize,
    /// Lowest and highest ring elevation (deg), −90 ≤ lo ≤ hi ≤ 90.
    pub vfov_deg: [f64; 2],
    /// Azimuths per ring, evenly over 360°, ≥ 1.
    pub points_per_channel: usize,
    /// Maximum range (m), > 0; nothing farther is returned.
    pub range: f64,
}

impl Default for LidarParams {
    fn default() -> Self {
        Self {
            channels: 16,
            vfov_deg: [-30.0, 30.0],
            points_per_channel: 360,
            range: 4.0,
        }
    }
}

impl LidarParams {
    /// Checks counts, FOV order and range.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |name, value: f64, reason| {
            Err(SimError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        if self.channels == 0 {
            return bad("channels", 0.0, "must be >= 1");
        }
        if self.points_per_channel == 0 {
            return bad("points_per_channel", 0.0, "must be >= 1");
        }
        if !(self.range.is_finite() && self.range > 0.0) {
            return bad("range", self.range, "must be finite and > 0");
        }
        let [lo, hi] = self.vfov_deg;
        if !(lo.is_finite() && hi.is_finite() && -90.0 <= lo && lo <= hi && hi <= 90.0) {
            return bad("vfov_deg", lo, "need -90 <= lo <= hi <= 90");
        }
        Ok(())
    }

    /// Ring elevations (rad), lowest first.
    pub fn elevations(&self) -> Vec<f64> {
        let [lo, hi] = self.vfov_deg;
        if self.channels == 1 {
            return vec![(0.5 * (lo + hi)).to_radians()];
        }
        let n = (self.channels - 1) as f64;
        (0..self.channels)
            .map(|k| (lo + (hi - lo) * k as f64 / n).to_radians())
            .collect()
    }

    /// Azimuths (rad) in `[0, 2π)`.
    pub fn azimuths(&self) -> Vec<f64> {
        let n = self.points_per_channel as f64;
        (0..self.points_per_channel)
            .map(|j| TAU * j as f64 / n)
            .collect()
    }
}

/// A lidar with its ray directions precomputed.
#[derive(Debug, Clone, PartialEq)]
pub struct Lidar {
    params: LidarParams,
    azimuths: Vec<f64>,
    /// Unit directions, azimuth-major: `dirs[j * channels + k]`.
    dirs: Vec<Vector3<f64>>,
}

/// Something a ray may hit, after the range cull.
enum Target<'a> {
    Obstacle(&'a Obstacle),
    Uav(Vector3<f64>),
}

/// A target with its azimuth window: all azimuths, or `|θ − mid| ≤ half`.
struct Candidate<'a> {
    target: Target<'a>,
    window: Option<(f64, f64)>,
}

impl Lidar {
    /// Validates `params` and precomputes the `channels × points` rays.
    pub fn new(params: LidarParams) -> Result<Self, SimError> {
        params.validate()?;
        let elevations = params.elevations();
        let azimuths = params.azimuths();
        let mut dirs = Vec::with_capacity(elevations.len() * azimuths.len());
        for az in &azimuths {
            let (sa, ca) = az.sin_cos();
            for el in &elevations {
                let (se, ce) = el.sin_cos();
                dirs.push(Vector3::new(ce * ca, ce * sa, se));
            }
        }
        Ok(Self {
            params,
            azimuths,
            dirs,
        })
    }

    /// The configuration.
    pub fn params(&self) -> &LidarParams {
        &self.params
    }

    /// Number of rays per scan, `channels × points_per_channel`.
    pub fn ray_count(&self) -> usize {
        self.dirs.len()
    }

    /// Scan from `origin` (world frame): every first hit within range on the
    /// world's obstacles, the ground (if any) and the body spheres
    /// (`uav_radius`) of the UAVs at `others` (the scanning UAV must not be
    /// among them). Points in the world frame.
    pub fn scan_world(
        &self,
        world: &World,
        origin: &Vector3<f64>,
        others: &[Vector3<f64>],
        uav_radius: f64,
    ) -> Vec<Vector3<f64>> {
        let mut out = Vec::new();
        self.scan_world_into(world, origin, others, uav_radius, &mut out);
        out
    }

    /// As [`Lidar::scan_world`], appending into `out` (cleared first).
    pub fn scan_world_into(
        &self,
        world: &World,
        origin: &Vector3<f64>,
        others: &[Vector3<f64>],
        uav_radius: f64,
        out: &mut Vec<Vector3<f64>>,
    ) {
        out.clear();
        let range = self.params.range;
        let o2 = origin.xy();
        let mut cands: Vec<Candidate> = Vec::new();
        for obs in &world.obstacles {
            let (lo, hi) = obs.aabb();
            let nearest = origin.sup(&lo).inf(&hi);
            if (nearest - origin).norm() <= range {
                let (c, r) = obs.footprint_circle();
                cands.push(Candidate {
                    target: Target::Obstacle(obs),
                    window: azimuth_window(&o2, &c, r),
                });
            }
        }
        if uav_radius.is_finite() && uav_radius > 0.0 {
            for p in others {
                if (p - origin).norm() - uav_radius <= range {
                    cands.push(Candidate {
                        target: Target::Uav(*p),
                        window: azimuth_window(&o2, &p.xy(), uav_radius),
                    });
                }
            }
        }
        let channels = self.params.channels;
        let mut active: Vec<&Target> = Vec::with_capacity(cands.len());
        for (j, az) in self.azimuths.iter().enumerate() {
            active.clear();
            active.extend(
                cands
                    .iter()
                    .filter(|c| match c.window {
                        None => true,
                        Some((mid, half)) => wrap_angle(az - mid).abs() <= half,
                    })
                    .map(|c| &c.target),
            );
            for dir in &self.dirs[j * channels..(j + 1) * channels] {
                let mut best = f64::INFINITY;
                if let Some(t) = world
                    .ground
                    .then(|| ray_ground(origin, dir, range))
                    .flatten()
                {
                    best = t;
                }
                for target in &active {
                    let t_max = best.min(range);
                    let hit = match target {
                        Target::Uav(p) => ray_uav(origin, dir, p, uav_radius, t_max),
                        Target::Obstacle(obs) => cast(obs, origin, dir, t_max),
                    };
                    if let Some(t) = hit {
                        best = best.min(t);
                    }
                }
                if best <= range {
                    out.push(origin + dir * best);
                }
            }
        }
    }
}

/// Dispatches one ray to the file of its obstacle shape.
pub fn cast(obs: &Obstacle, origin: &Vector3<f64>, dir: &Vector3<f64>, t_max: f64) -> Option<f64> {
    match obs {
        Obstacle::Cylinder {
            center,
            radius,
            height,
        } => ray_cylinder(origin, dir, center, *radius, *height, t_max),
        Obstacle::Box { center, size, yaw } => ray_box(origin, dir, center, size, *yaw, t_max),
        Obstacle::Sphere { center, radius } => ray_sphere(origin, dir, center, *radius, t_max),
    }
}

/// Azimuths under which the disc `(c, r)` is seen from `o` (xy plane):
/// `None` (all) when `o` is inside the disc, else `(atan2(c − o),
/// asin(r / |c − o|))` with a small margin.
fn azimuth_window(o: &Vector2<f64>, c: &Vector2<f64>, r: f64) -> Option<(f64, f64)> {
    let d = c - o;
    let dist = d.norm();
    if dist <= r * (1.0 + 1e-9) + 1e-9 {
        return None;
    }
    Some((d.y.atan2(d.x), (r / dist).asin() + 1e-9))
}

/// Wraps an angle to `(−π, π]`.
fn wrap_angle(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI { w + TAU } else { w }
}
