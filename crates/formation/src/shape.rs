//! Formation shape generation (§3.2, eq. 3-1 … 3-3).
//!
//! A shape is a list of unit-size offsets `vᵢ = (aᵢ, bᵢ)` in the formation
//! plane: `a` along the *right* axis, `b` along the *forward* axis (the
//! horizontal direction from the formation centre towards the goal). The
//! vertices of a formation of centre `c`, size `s` and rotation `θ` are
//!
//! ```text
//! xᵢ = c + s · (aᵢ · r(θ) + bᵢ · f),     r(θ) = cos θ · r − sin θ · ẑ
//! ```
//!
//! i.e. the shape is rotated by `θ` about the forward axis `f` (the only
//! rotation the thesis considers, §3.2; Fig. 3.13). With the goal along +y
//! this is exactly the thesis's equality constraints of §3.6:
//! `x₁ − x_c − s cos θ / 2 = 0`, `z₁ − z_c + s sin θ / 2 = 0`.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// The two shape families of §3.2 (Fig. 3.10).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum ShapeKind {
    /// Regular polygon on a circumscribed circle (eq. 3-1 … 3-3).
    Polygon,
    /// Ladder of squares: two columns along the heading, the last UAV of an
    /// odd team on the centre line ahead of the last rung; more columns for
    /// teams larger than [`LADDER_MAX`] ([`lattice_columns`]).
    Lattice,
}

impl ShapeKind {
    /// The other shape (the switching candidate of §3.6.4).
    pub fn other(self) -> Self {
        match self {
            ShapeKind::Polygon => ShapeKind::Lattice,
            ShapeKind::Lattice => ShapeKind::Polygon,
        }
    }
}

/// The horizontal frame of a formation: `forward` points from the centre
/// towards the goal (projected on XY), `right = forward × ẑ`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    /// Unit horizontal vector towards the goal.
    pub forward: Vector3<f64>,
    /// Unit horizontal vector to the right of `forward`.
    pub right: Vector3<f64>,
}

impl Frame {
    /// The frame whose forward axis has heading `psi` (rad, from +x towards +y).
    pub fn from_heading(psi: f64) -> Self {
        let forward = Vector3::new(psi.cos(), psi.sin(), 0.0);
        Self {
            forward,
            right: Vector3::new(forward.y, -forward.x, 0.0),
        }
    }

    /// The frame looking from `center` to `goal` in the XY plane, or `None`
    /// when the two coincide horizontally (within 1e-9 m).
    pub fn towards(center: &Vector3<f64>, goal: &Vector3<f64>) -> Option<Self> {
        let d = Vector2::new(goal.x - center.x, goal.y - center.y);
        (d.norm() > 1e-9).then(|| Self::from_heading(d.y.atan2(d.x)))
    }

    /// The rotated lateral axis `r(θ) = cos θ · right − sin θ · ẑ`.
    pub fn lateral(&self, theta: f64) -> Vector3<f64> {
        self.right * theta.cos() - Vector3::z() * theta.sin()
    }

    /// `d r(θ) / dθ = −sin θ · right − cos θ · ẑ`.
    pub fn lateral_dtheta(&self, theta: f64) -> Vector3<f64> {
        -self.right * theta.sin() - Vector3::z() * theta.cos()
    }

    /// World position of the unit offset `v` for centre `c`, size `s`,
    /// rotation `theta`: `c + s (a r(θ) + b f)`.
    pub fn place(&self, c: &Vector3<f64>, s: f64, theta: f64, v: &Vector2<f64>) -> Vector3<f64> {
        c + (self.lateral(theta) * v.x + self.forward * v.y) * s
    }
}

/// Unit-size offsets (size `s = 1`) of `kind` for `n` robots, centred so that
/// their mean is the origin. `n = 0` gives no offsets, `n = 1` the origin,
/// `n = 2` a lateral segment of length 1.
pub fn offsets(kind: ShapeKind, n: usize) -> Vec<Vector2<f64>> {
    match (kind, n) {
        (_, 0) => Vec::new(),
        (_, 1) => vec![Vector2::zeros()],
        (ShapeKind::Polygon, _) => polygon_offsets(n),
        (ShapeKind::Lattice, _) => lattice_offsets(n),
    }
}

/// Eq. (3-1) … (3-3) with `s = 1`: `r_c = 1 / (2 sin(π/n))`,
/// `aᵢ = r_c sin(π/n (1 + 2i))`, `bᵢ = r_c cos(π/n (1 + 2i))`.
fn polygon_offsets(n: usize) -> Vec<Vector2<f64>> {
    let step = std::f64::consts::PI / n as f64;
    let rc = 1.0 / (2.0 * step.sin());
    (0..n)
        .map(|i| {
            let phi = step * (1 + 2 * i) as f64;
            Vector2::new(rc * phi.sin(), rc * phi.cos())
        })
        .collect()
}

/// Columns of the lattice of `n` robots: the thesis's two-column ladder
/// (§3.2, Fig. 3.10) up to [`LADDER_MAX`] robots; beyond, the fewest
/// columns `c ≥ 3` whose rungs `⌈n / c⌉` number at most `2c`, so that a big
/// team is a block rather than a column trailing far behind its centre
/// (24 robots: 4 columns × 6 rungs instead of 2 × 12; 48: 5 × 10; 96:
/// 7 × 14).
pub fn lattice_columns(n: usize) -> usize {
    if n <= LADDER_MAX {
        return 2;
    }
    (3..).find(|&c| n.div_ceil(c) <= 2 * c).unwrap_or(2)
}

/// The largest team flown in the thesis's two-column ladder (six rungs).
pub const LADDER_MAX: usize = 12;

/// The lattice of `n` robots, shifted so that the mean is the origin.
///
/// Two columns ([`lattice_columns`]): a ladder of unit squares, rung `k`
/// holding `(−½, k)` and `(½, k)`; an odd last robot sits on the centre
/// line at `k_last + √3/2` (unit distance to both ends of the last rung).
///
/// `c > 2` columns: rung `k` holds up to `c` robots at `a = j − (m − 1)/2`,
/// `b = k` (`m` the rung's count, so a short last rung is centred); every
/// neighbour along a rung or between rungs is at unit distance.
fn lattice_offsets(n: usize) -> Vec<Vector2<f64>> {
    let c = lattice_columns(n);
    let mut v = Vec::with_capacity(n);
    if c == 2 {
        for k in 0..n / 2 {
            v.push(Vector2::new(0.5, k as f64));
            v.push(Vector2::new(-0.5, k as f64));
        }
        if n % 2 == 1 {
            let last = (n / 2) as f64 - 1.0;
            v.push(Vector2::new(0.0, last + 3f64.sqrt() / 2.0));
        }
    } else {
        for k in 0..n.div_ceil(c) {
            let m = c.min(n - k * c);
            for j in 0..m {
                v.push(Vector2::new(j as f64 - (m - 1) as f64 / 2.0, k as f64));
            }
        }
    }
    let mean = v.iter().sum::<Vector2<f64>>() / n as f64;
    v.iter().map(|p| p - mean).collect()
}

/// World vertices of the formation `kind` of `n` robots with centre `c`,
/// size `s` and rotation `theta` in `frame` (the vertex set of §3.2).
pub fn vertices(
    kind: ShapeKind,
    n: usize,
    c: &Vector3<f64>,
    s: f64,
    theta: f64,
    frame: &Frame,
) -> Vec<Vector3<f64>> {
    offsets(kind, n)
        .iter()
        .map(|v| frame.place(c, s, theta, v))
        .collect()
}

/// Smallest distance between two distinct unit offsets of the shape (1 for
/// every shape here with `n ≥ 2`, so that `s` is the inter-robot distance).
pub fn min_spacing(kind: ShapeKind, n: usize) -> f64 {
    let v = offsets(kind, n);
    let mut best = f64::INFINITY;
    for i in 0..v.len() {
        for j in i + 1..v.len() {
            best = best.min((v[i] - v[j]).norm());
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contains(set: &[Vector3<f64>], p: [f64; 2], tol: f64) -> bool {
        set.iter()
            .any(|v| (v.x - p[0]).abs() < tol && (v.y - p[1]).abs() < tol)
    }

    /// Table 3.2: the hexagon of s = 1.5 around the origin, goal on +y.
    #[test]
    fn table_3_2_hexagon() {
        let f = Frame::towards(&Vector3::zeros(), &Vector3::new(0.0, 7.0, 0.0)).unwrap();
        let v = vertices(ShapeKind::Polygon, 6, &Vector3::zeros(), 1.5, 0.0, &f);
        let table = [
            [1.5, 0.0],
            [0.75, -1.3],
            [0.75, 1.3],
            [-0.75, -1.3],
            [-1.5, 0.0],
            [-0.75, 1.3],
        ];
        assert_eq!(v.len(), 6);
        for p in table {
            assert!(contains(&v, p, 0.005), "{p:?} missing from {v:?}");
        }
    }

    /// §3.6 example: the square of 4 at s = 2.5 around (2, 3.5, 2) is X₀.
    #[test]
    fn fig_3_23_initial_square() {
        let c = Vector3::new(2.0, 3.5, 2.0);
        let f = Frame::from_heading(std::f64::consts::FRAC_PI_2);
        let v = vertices(ShapeKind::Polygon, 4, &c, 2.5, 0.0, &f);
        for p in [[3.25, 2.25], [3.25, 4.75], [0.75, 2.25], [0.75, 4.75]] {
            assert!(contains(&v, p, 1e-9), "{p:?} missing from {v:?}");
        }
        // Rotation lowers the right-hand side: z₁ = z_c − s sin θ / 2.
        let r = vertices(ShapeKind::Polygon, 4, &c, 2.5, 0.5, &f);
        let right = r.iter().find(|p| p.x > c.x).unwrap();
        assert!((right.z - (2.0 - 1.25 * 0.5f64.sin())).abs() < 1e-12);
        assert!((right.x - (2.0 + 1.25 * 0.5f64.cos())).abs() < 1e-12);
    }

    #[test]
    fn every_shape_has_unit_spacing_and_zero_mean() {
        for kind in [ShapeKind::Polygon, ShapeKind::Lattice] {
            for n in (2..=30).chain([48, 96]) {
                let v = offsets(kind, n);
                assert_eq!(v.len(), n);
                let mean: Vector2<f64> = v.iter().sum::<Vector2<f64>>() / n as f64;
                assert!(mean.norm() < 1e-12, "{kind:?} {n}");
                assert!((min_spacing(kind, n) - 1.0).abs() < 1e-9, "{kind:?} {n}");
            }
        }
        assert_eq!(offsets(ShapeKind::Polygon, 1), vec![Vector2::zeros()]);
        assert!(offsets(ShapeKind::Lattice, 0).is_empty());
    }

    #[test]
    fn lattice_is_narrower_than_polygon() {
        for n in 4..=12 {
            let width = |k| {
                let v = offsets(k, n);
                let (lo, hi) = v
                    .iter()
                    .fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p.x), h.max(p.x)));
                hi - lo
            };
            assert!(
                width(ShapeKind::Lattice) < width(ShapeKind::Polygon),
                "n = {n}"
            );
            assert!((width(ShapeKind::Lattice) - 1.0).abs() < 1e-12);
        }
    }

    /// The ladder stays the thesis's up to 12; beyond, the block's rungs
    /// are at most twice its columns and its columns at most its rungs, and
    /// no rung but the last is short.
    #[test]
    fn big_lattices_are_blocks() {
        for n in 2..=LADDER_MAX {
            assert_eq!(lattice_columns(n), 2, "n = {n}");
        }
        assert_eq!(lattice_columns(24), 4);
        assert_eq!(lattice_columns(48), 5);
        assert_eq!(lattice_columns(96), 7);
        for n in LADDER_MAX + 1..=200 {
            let c = lattice_columns(n);
            let rungs = n.div_ceil(c);
            assert!(rungs <= 2 * c && c <= rungs, "n = {n}: {c} × {rungs}");
            let v = offsets(ShapeKind::Lattice, n);
            let width = |p: &[Vector2<f64>]| {
                p.iter().map(|p| p.x).fold(f64::MIN, f64::max)
                    - p.iter().map(|p| p.x).fold(f64::MAX, f64::min)
            };
            let length = v.iter().map(|p| p.y).fold(f64::MIN, f64::max)
                - v.iter().map(|p| p.y).fold(f64::MAX, f64::min);
            assert!((width(&v) - (c - 1) as f64).abs() < 1e-9, "n = {n}");
            assert!((length - (rungs - 1) as f64).abs() < 1e-9, "n = {n}");
            // Every robot but those of the last rung has c − 1 rung mates.
            let full = v
                .iter()
                .filter(|p| v.iter().filter(|q| (q.y - p.y).abs() < 1e-9).count() == c);
            assert!(full.count() >= n - c, "n = {n}");
        }
    }
}
