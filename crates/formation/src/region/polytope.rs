//! H-polytopes `{x : A x ≤ b}` (eq. 3-11).

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// A convex polytope in `D` dimensions as the intersection of half-spaces
/// `aᵢᵀ x ≤ bᵢ` (eq. 3-11). Rows are kept with unit-norm `aᵢ` by the
/// constructors of this crate, so `bᵢ − aᵢᵀ x` is a Euclidean distance.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Polytope<const D: usize> {
    /// Outward normals, one per row.
    pub a: Vec<SVector<f64, D>>,
    /// Offsets, one per row.
    pub b: Vec<f64>,
}

impl<const D: usize> Polytope<D> {
    /// An empty row set (the whole space).
    pub fn new() -> Self {
        Self {
            a: Vec::new(),
            b: Vec::new(),
        }
    }

    /// The axis-aligned box `lo ≤ x ≤ hi` as `2D` rows.
    pub fn from_box(lo: &SVector<f64, D>, hi: &SVector<f64, D>) -> Self {
        let mut p = Self::new();
        for k in 0..D {
            let mut e = SVector::<f64, D>::zeros();
            e[k] = 1.0;
            p.push(e, hi[k]);
            p.push(-e, -lo[k]);
        }
        p
    }

    /// Appends the row `aᵀ x ≤ b`, normalized so that `‖a‖ = 1`.
    /// A zero normal is ignored (it constrains nothing or everything).
    pub fn push(&mut self, a: SVector<f64, D>, b: f64) {
        let n = a.norm();
        if n > 0.0 && n.is_finite() && b.is_finite() {
            self.a.push(a / n);
            self.b.push(b / n);
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.a.len()
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }

    /// Signed slack of the most violated row: `minᵢ (bᵢ − aᵢᵀ x)`.
    /// Non-negative iff `x` is inside (+∞ for no rows).
    pub fn slack(&self, x: &SVector<f64, D>) -> f64 {
        self.a
            .iter()
            .zip(&self.b)
            .map(|(a, b)| b - a.dot(x))
            .fold(f64::INFINITY, f64::min)
    }

    /// True when `x` satisfies every row within `tol`.
    pub fn contains(&self, x: &SVector<f64, D>, tol: f64) -> bool {
        self.slack(x) >= -tol
    }
}
