//! The world actually flown (`world.json` of DESIGN §8): explicit obstacles
//! plus the procedural forest, and the little geometry validation needs.

use std::collections::HashMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::schema::{Obstacle, RandomForest, World};

/// The world after procedural generation, serialised exactly as DESIGN §8's
/// `world.json`: `{"min", "max", "ground", "obstacles", "vehicle_radius"}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldSpec {
    /// Lower corner `[x, y, z]`, m.
    pub min: [f64; 3],
    /// Upper corner `[x, y, z]`, m.
    pub max: [f64; 3],
    /// Whether the ground plane `z = min[2]` is solid.
    pub ground: bool,
    /// Explicit obstacles first (in file order), then the forest's trunks.
    pub obstacles: Vec<Obstacle>,
    /// UAV body sphere radius, m.
    pub vehicle_radius: f64,
}

impl WorldSpec {
    /// `world.json` text (pretty-printed).
    pub fn to_json(&self) -> String {
        // Serialising plain structs of f64/bool/Vec cannot fail; NaN (rejected
        // by validation) would become `null`.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Reads `world.json` text back.
    pub fn from_json(text: &str) -> Result<Self, serde_json::Error> {
        serde_json::from_str(text)
    }
}

impl Obstacle {
    /// Euclidean distance from `p` to the solid (0 inside); cylinders stand
    /// on `ground_z`.
    pub fn distance(&self, ground_z: f64, p: [f64; 3]) -> f64 {
        match *self {
            Obstacle::Cylinder {
                center,
                radius,
                height,
            } => {
                let dxy = (hypot(p[0] - center[0], p[1] - center[1]) - radius).max(0.0);
                let dz = (ground_z - p[2]).max(p[2] - (ground_z + height)).max(0.0);
                hypot(dxy, dz)
            }
            Obstacle::Box {
                center,
                size,
                yaw_deg,
            } => {
                let (lx, ly) = to_box_frame(center, yaw_deg, p[0], p[1]);
                let q = [
                    (lx.abs() - size[0] / 2.0).max(0.0),
                    (ly.abs() - size[1] / 2.0).max(0.0),
                    ((p[2] - center[2]).abs() - size[2] / 2.0).max(0.0),
                ];
                (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt()
            }
            Obstacle::Sphere { center, radius } => {
                let d = [p[0] - center[0], p[1] - center[1], p[2] - center[2]];
                ((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() - radius).max(0.0)
            }
        }
    }

    /// Horizontal distance from `(x, y)` to the obstacle's footprint (its
    /// projection on the ground plane), 0 inside.
    pub fn footprint_distance(&self, x: f64, y: f64) -> f64 {
        match *self {
            Obstacle::Cylinder { center, radius, .. } => {
                (hypot(x - center[0], y - center[1]) - radius).max(0.0)
            }
            Obstacle::Box {
                center,
                size,
                yaw_deg,
            } => {
                let (lx, ly) = to_box_frame(center, yaw_deg, x, y);
                hypot(
                    (lx.abs() - size[0] / 2.0).max(0.0),
                    (ly.abs() - size[1] / 2.0).max(0.0),
                )
            }
            Obstacle::Sphere { center, radius } => {
                (hypot(x - center[0], y - center[1]) - radius).max(0.0)
            }
        }
    }
}

fn hypot(a: f64, b: f64) -> f64 {
    (a * a + b * b).sqrt()
}

/// `(x, y)` in the frame of a box of centre `c` yawed by `yaw_deg`.
fn to_box_frame(c: [f64; 3], yaw_deg: f64, x: f64, y: f64) -> (f64, f64) {
    let (s, co) = yaw_deg.to_radians().sin_cos();
    let (dx, dy) = (x - c[0], y - c[1]);
    (co * dx + s * dy, -s * dx + co * dy)
}

/// Procedural forest of `[world.random_forest]`.
///
/// Rejection sampling with ChaCha8 seeded by `seed` (`mission.seed`): a
/// candidate is a centre uniform in `[area_min, area_max]` and a radius
/// uniform in `radius` (all rounded to the millimetre, then clamped to their
/// ranges); it is kept when
/// * `‖c − k‖ ≥ r + r_k` for every keep-clear disc `(k, r_k)` (no trunk
///   surface inside the disc),
/// * `‖c − cⱼ‖ ≥ r + rⱼ + min_gap` for every trunk already placed,
/// * its footprint is at least `min_gap` from every explicit obstacle's.
///
/// Trunks are cylinders of the full world height `max[2] − min[2]`. At most
/// `100 · count + 10 000` candidates are drawn; `Err` holds how many trunks
/// were placed when the budget ran out.
pub(crate) fn generate_forest(
    forest: &RandomForest,
    world: &World,
    seed: u64,
) -> Result<Vec<Obstacle>, usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let height = world.max[2] - world.min[2];
    let [lo, hi] = forest.radius;
    let gap = forest.min_gap;
    // Two trunks interact only when their centres are closer than
    // 2·hi + gap: a grid of that cell size needs only the 3 × 3 neighbours.
    let cell = (2.0 * hi + gap).max(1e-6);
    let key = |x: f64, y: f64| ((x / cell).floor() as i64, (y / cell).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    let mut trunks: Vec<([f64; 2], f64)> = Vec::with_capacity(forest.count);
    let budget = 100 * forest.count + 10_000;
    let mut attempts = 0;
    while trunks.len() < forest.count {
        if attempts == budget {
            return Err(trunks.len());
        }
        attempts += 1;
        let x = mm(lerp(
            forest.area_min[0],
            forest.area_max[0],
            rng.random::<f64>(),
        ))
        .clamp(forest.area_min[0], forest.area_max[0]);
        let y = mm(lerp(
            forest.area_min[1],
            forest.area_max[1],
            rng.random::<f64>(),
        ))
        .clamp(forest.area_min[1], forest.area_max[1]);
        let r = mm(lerp(lo, hi, rng.random::<f64>())).clamp(lo, hi);
        let clear_of_discs = forest
            .keep_clear
            .iter()
            .all(|k| hypot(x - k[0], y - k[1]) >= r + k[2]);
        let clear_of_obstacles = world
            .obstacles
            .iter()
            .all(|o| o.footprint_distance(x, y) >= r + gap);
        if !(clear_of_discs && clear_of_obstacles) {
            continue;
        }
        let (gx, gy) = key(x, y);
        let clear_of_trunks = (gx - 1..=gx + 1)
            .flat_map(|i| (gy - 1..=gy + 1).map(move |j| (i, j)))
            .filter_map(|c| grid.get(&c))
            .flatten()
            .all(|&j| {
                let (cj, rj) = trunks[j];
                hypot(x - cj[0], y - cj[1]) >= r + rj + gap
            });
        if clear_of_trunks {
            grid.entry((gx, gy)).or_default().push(trunks.len());
            trunks.push(([x, y], r));
        }
    }
    Ok(trunks
        .into_iter()
        .map(|(center, radius)| Obstacle::Cylinder {
            center,
            radius,
            height,
        })
        .collect())
}

/// Rounds to the millimetre, so that `world.json` is short and reads back
/// to the same `f64` (a decimal of ≤ 15 digits parses exactly).
fn mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

fn lerp(a: f64, b: f64, u: f64) -> f64 {
    a + (b - a) * u
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_to_each_solid() {
        let cyl = Obstacle::Cylinder {
            center: [1.0, 1.0],
            radius: 0.5,
            height: 2.0,
        };
        assert!((cyl.distance(0.0, [2.0, 1.0, 1.0]) - 0.5).abs() < 1e-12);
        assert!((cyl.distance(0.0, [1.0, 1.0, 5.0]) - 3.0).abs() < 1e-12);
        assert_eq!(cyl.distance(0.0, [1.2, 1.0, 1.0]), 0.0);
        // Box 2 × 1 yawed by 90°: its long side now runs along y.
        let b = Obstacle::Box {
            center: [0.0, 0.0, 1.0],
            size: [2.0, 1.0, 2.0],
            yaw_deg: 90.0,
        };
        assert!((b.distance(0.0, [0.0, 1.5, 1.0]) - 0.5).abs() < 1e-12);
        assert!((b.distance(0.0, [1.5, 0.0, 1.0]) - 1.0).abs() < 1e-12);
        // Footprint x ∈ [−0.5, 0.5], y ∈ [−1, 1]: (3.5, 4) is (3, 3) off a corner.
        assert!((b.footprint_distance(3.5, 4.0) - 18f64.sqrt()).abs() < 1e-12);
        let s = Obstacle::Sphere {
            center: [0.0, 0.0, 0.0],
            radius: 1.0,
        };
        assert!((s.distance(0.0, [0.0, 3.0, 4.0]) - 4.0).abs() < 1e-12);
    }
}
