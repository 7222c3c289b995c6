//! Ellipsoids `E = {L u + d : ‖u‖ ≤ 1}` (IRIS, Deits & Tedrake 2014).

use nalgebra::{SMatrix, SVector};

/// The ellipsoid `E = {L u + d : ‖u‖ ≤ 1}` with `L` lower-triangular and a
/// positive diagonal (the Cholesky factor of the shape matrix `L Lᵀ`), so
/// `vol E = V_D · det L = V_D · Πᵢ Lᵢᵢ` with `V_D` the volume of the unit ball.
#[derive(Clone, Debug, PartialEq)]
pub struct Ellipsoid<const D: usize> {
    /// Centre `d` (m).
    pub center: SVector<f64, D>,
    /// Lower-triangular factor `L` (m).
    pub l: SMatrix<f64, D, D>,
}

/// Volume of the unit ball in `D` dimensions: `V₀ = 1`, `V₁ = 2`,
/// `V_n = V_{n−2} · 2π / n`.
pub fn unit_ball_volume(dim: usize) -> f64 {
    match dim {
        0 => 1.0,
        1 => 2.0,
        n => unit_ball_volume(n - 2) * 2.0 * std::f64::consts::PI / n as f64,
    }
}

impl<const D: usize> Ellipsoid<D> {
    /// The ball of radius `r` (m) around `center`.
    pub fn ball(center: SVector<f64, D>, r: f64) -> Self {
        Self {
            center,
            l: SMatrix::<f64, D, D>::identity() * r,
        }
    }

    /// The needle of half-length `a` along the unit vector `axis` and radius
    /// `r ≤ a` around `center`: shape `L Lᵀ = r² I + (a² − r²) axis axisᵀ`
    /// (its Cholesky factor). `None` when that is not positive definite
    /// (`r ≤ 0`, `a < r`, or a non-finite input).
    pub fn needle(center: SVector<f64, D>, axis: &SVector<f64, D>, a: f64, r: f64) -> Option<Self> {
        if !(r > 0.0 && a >= r && a.is_finite()) {
            return None;
        }
        let shape =
            SMatrix::<f64, D, D>::identity() * (r * r) + axis * axis.transpose() * (a * a - r * r);
        let l = shape.cholesky()?.l();
        l.iter()
            .all(|v| v.is_finite())
            .then_some(Self { center, l })
    }

    /// Volume `V_D · Πᵢ Lᵢᵢ` (m^D).
    pub fn volume(&self) -> f64 {
        unit_ball_volume(D) * (0..D).map(|i| self.l[(i, i)]).product::<f64>()
    }

    /// Ellipsoid metric `‖L⁻¹ (x − d)‖`: ≤ 1 inside, the scale factor of
    /// the smallest scaled copy of `E` that reaches `x`. `+∞` when `L` is
    /// singular.
    pub fn metric(&self, x: &SVector<f64, D>) -> f64 {
        self.to_unit(x).map_or(f64::INFINITY, |u| u.norm())
    }

    /// `u = L⁻¹ (x − d)` by forward substitution (`None` if `L` is singular).
    pub fn to_unit(&self, x: &SVector<f64, D>) -> Option<SVector<f64, D>> {
        let mut u = x - self.center;
        for i in 0..D {
            let mut s = u[i];
            for j in 0..i {
                s -= self.l[(i, j)] * u[j];
            }
            let lii = self.l[(i, i)];
            if lii == 0.0 || !lii.is_finite() {
                return None;
            }
            u[i] = s / lii;
        }
        Some(u)
    }

    /// True when `‖L⁻¹ (x − d)‖ ≤ 1`.
    pub fn contains(&self, x: &SVector<f64, D>) -> bool {
        self.metric(x) <= 1.0
    }

    /// Support value `max_{x ∈ E} aᵀ x = aᵀ d + ‖Lᵀ a‖`.
    pub fn support(&self, a: &SVector<f64, D>) -> f64 {
        a.dot(&self.center) + (self.l.transpose() * a).norm()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2, Vector3};

    #[test]
    fn a_needle_reaches_its_half_length_along_its_axis_and_its_radius_across() {
        let axis = Vector3::new(0.6, 0.8, 0.0);
        let c = Vector3::new(1.0, 2.0, 3.0);
        let e = Ellipsoid::needle(c, &axis, 2.0, 0.1).unwrap();
        assert!((e.metric(&(c + axis * 2.0)) - 1.0).abs() < 1e-9);
        assert!((e.metric(&(c - axis * 1.0)) - 0.5).abs() < 1e-9);
        let across = Vector3::new(-0.8, 0.6, 0.0);
        assert!((e.metric(&(c + across * 0.1)) - 1.0).abs() < 1e-9);
        assert!((e.metric(&(c + Vector3::z() * 0.2)) - 2.0).abs() < 1e-9);
        assert!(Ellipsoid::needle(c, &axis, 0.05, 0.1).is_none());
        assert!(Ellipsoid::needle(c, &axis, 1.0, 0.0).is_none());
    }

    #[test]
    fn ball_volumes() {
        let pi = std::f64::consts::PI;
        assert!((Ellipsoid::ball(Vector2::zeros(), 2.0).volume() - 4.0 * pi).abs() < 1e-12);
        let e3 = Ellipsoid::ball(Vector3::zeros(), 1.0);
        assert!((e3.volume() - 4.0 / 3.0 * pi).abs() < 1e-12);
    }

    #[test]
    fn metric_of_axis_ellipse() {
        let e = Ellipsoid {
            center: Vector2::new(1.0, 0.0),
            l: Matrix2::new(2.0, 0.0, 0.0, 0.5),
        };
        assert!((e.metric(&Vector2::new(3.0, 0.0)) - 1.0).abs() < 1e-12);
        assert!((e.metric(&Vector2::new(1.0, 1.0)) - 2.0).abs() < 1e-12);
        assert!(e.contains(&Vector2::new(2.9, 0.0)));
        assert!(!e.contains(&Vector2::new(1.0, 0.6)));
        assert!((e.support(&Vector2::new(0.0, 1.0)) - 0.5).abs() < 1e-12);
    }
}
