//! Thin wrapper over clarabel's `DefaultSolver` for the small conic
//! programs of this module (MVIE, closest point, redundancy LP):
//! `min ½ xᵀ P x + qᵀ x  s.t.  A x + s = b, s ∈ K`.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use super::RegionError;

/// Sparse matrix in triplet form (row, column, value); repeated entries add.
#[derive(Default)]
pub(crate) struct Triplets {
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
}

impl Triplets {
    pub(crate) fn push(&mut self, r: usize, c: usize, v: f64) {
        if v != 0.0 {
            self.rows.push(r);
            self.cols.push(c);
            self.vals.push(v);
        }
    }

    pub(crate) fn into_csc(self, m: usize, n: usize) -> CscMatrix<f64> {
        CscMatrix::new_from_triplets(m, n, self.rows, self.cols, self.vals)
    }
}

/// Outcome of a solve: the primal point and the solver status.
pub(crate) struct ConicSolution {
    pub(crate) x: Vec<f64>,
    pub(crate) status: SolverStatus,
}

/// Solver accuracy shared by the programs of this module.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Accuracy {
    pub(crate) tol: f64,
    pub(crate) max_iter: u32,
    /// Ruiz equilibration; off for problems already scaled to O(1).
    pub(crate) equilibrate: bool,
}

/// Solves the conic program; `p` holds the upper triangle of `P` (n × n),
/// `a` is m × n with `m = b.len()`. Output of clarabel is silenced.
pub(crate) fn solve(
    n: usize,
    p: Triplets,
    q: &[f64],
    a: Triplets,
    b: &[f64],
    cones: &[SupportedConeT<f64>],
    acc: Accuracy,
) -> Result<ConicSolution, RegionError> {
    let pm = p.into_csc(n, n);
    let am = a.into_csc(b.len(), n);
    let settings = DefaultSettings {
        verbose: false,
        max_iter: acc.max_iter,
        tol_gap_abs: acc.tol,
        tol_gap_rel: acc.tol,
        tol_feas: acc.tol,
        presolve_enable: false,
        equilibrate_enable: acc.equilibrate,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&pm, q, &am, b, cones, settings)
        .map_err(|e| RegionError::Solver(e.to_string()))?;
    solver.solve();
    Ok(ConicSolution {
        x: solver.solution.x.clone(),
        status: solver.solution.status,
    })
}
