//! The QP subproblem of one SQP iteration, solved by the dense dual
//! active-set method of `dense_qp.rs` when it is small, else with clarabel.
//!
//! ```text
//! min_d  ½ dᵀ B d + gᵀ d
//! s.t.   c_E + J_E d = 0,   c_I + J_I d ≤ 0,   lo ≤ d ≤ hi
//! ```
//!
//! clarabel's standard form is `min ½ xᵀPx + qᵀx  s.t.  A x + s = b, s ∈ K`
//! with `K = {0}ᵐᴱ × ℝ₊ᵐ`, i.e. `A x ≤ b` on the non-negative rows, and its
//! dual `z` satisfies `P x + q + Aᵀ z = 0`, so `z` are the Lagrange
//! multipliers of the rows with the usual sign (`z ≥ 0` on `≤` rows).
//!
//! **Constraint screening.** Only a working set of inequality rows is handed
//! to clarabel; after each solve every dropped row is checked at the
//! solution and the violated ones are added before solving again. The QP is
//! convex, so a solution of the reduced QP that satisfies every dropped row
//! is a solution of the full QP: screening changes the speed, not the answer.
//!
//! **Dense path.** A QP with at most [`MAX_DENSE_VARS`] variables (the
//! reduced five-variable formation problem), elastic or not, goes to
//! [`solve_dense`] with all rows (no screening: checking a row costs as much
//! as screening it); the elastic relaxation is solved there without slack
//! variables, by capping the row multipliers at `ρ`. Its answer is the same
//! QP's solution; when it fails (not positive definite, iteration cap, KKT
//! check) the QP is solved by clarabel as below, so the result is never
//! worse.
//!
//! **Elastic mode.** When the linearization is inconsistent the rows are
//! relaxed with non-negative slacks penalised in L1 with weight `ρ`:
//! `c_E + J_E d = p − q`, `c_I + J_I d ≤ t`, `min … + ρ (Σp + Σq + Σt)`,
//! which is always feasible (the bounds on `d` contain 0).

use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use nalgebra::DMatrix;

use super::dense_qp::{DenseStatus, MAX_DENSE_VARS, Pricing, solve_dense};
use super::qp_data::{QpData, QpSolution};
use crate::region::conic::Triplets;

/// Outcome of a QP solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum QpStatus {
    /// `d` and the multipliers are valid.
    Solved,
    /// The (non-elastic) QP has no feasible point.
    Infeasible,
    /// clarabel failed (numerical trouble, iteration limit).
    Failed,
}

/// Value of row `k` of `c + J d`.
pub(crate) fn linearized(j: &DMatrix<f64>, c: &[f64], k: usize, d: &[f64]) -> f64 {
    let mut v = c[k];
    for (col, dj) in d.iter().enumerate() {
        v += j[(k, col)] * dj;
    }
    v
}

/// Solves the QP: densely when small (with `pricing`), else (or when that
/// fails) by clarabel with the inequality rows marked in `working` (grown as
/// needed, see the module docs). `elastic = Some(ρ)` solves the elastic
/// relaxation instead.
pub(crate) fn solve_qp(
    qp: &QpData,
    working: &mut [bool],
    elastic: Option<f64>,
    pricing: Pricing,
    max_iter: u32,
    out: &mut QpSolution,
) -> QpStatus {
    let n = qp.grad.len();
    out.d.resize(n, 0.0);
    out.lam_eq.resize(qp.ceq.len(), 0.0);
    out.lam_in.resize(qp.cin.len(), 0.0);
    if n <= MAX_DENSE_VARS {
        match solve_dense(qp, elastic, pricing, out) {
            DenseStatus::Solved => return QpStatus::Solved,
            DenseStatus::Infeasible => return QpStatus::Infeasible,
            DenseStatus::Failed => {}
        }
    }
    solve_clarabel(qp, working, elastic, max_iter, out)
}

/// [`solve_qp`] by clarabel only (the module docs' screening loop).
pub(crate) fn solve_clarabel(
    qp: &QpData,
    working: &mut [bool],
    elastic: Option<f64>,
    max_iter: u32,
    out: &mut QpSolution,
) -> QpStatus {
    out.d.resize(qp.grad.len(), 0.0);
    out.lam_eq.resize(qp.ceq.len(), 0.0);
    out.lam_in.resize(qp.cin.len(), 0.0);
    loop {
        let status = solve_once(qp, working, elastic, max_iter, out);
        if status != QpStatus::Solved {
            return status;
        }
        let mut grown = false;
        for (k, w) in working.iter_mut().enumerate() {
            if !*w && linearized(qp.jin, qp.cin, k, &out.d) > 0.0 {
                *w = true;
                grown = true;
            }
        }
        if !grown {
            return QpStatus::Solved;
        }
    }
}

fn solve_once(
    qp: &QpData,
    working: &[bool],
    elastic: Option<f64>,
    max_iter: u32,
    out: &mut QpSolution,
) -> QpStatus {
    let n = qp.grad.len();
    let meq = qp.ceq.len();
    let rows_in: Vec<usize> = (0..qp.cin.len()).filter(|&k| working[k]).collect();
    let mw = rows_in.len();
    // Variables: d (n), then in elastic mode p (meq), q (meq), t (mw).
    let extra = if elastic.is_some() { 2 * meq + mw } else { 0 };
    let nv = n + extra;

    // P: upper triangle of B (slack columns are empty).
    let mut pt = Triplets::default();
    for col in 0..n {
        for row in 0..=col {
            pt.push(row, col, 0.5 * (qp.hess[(row, col)] + qp.hess[(col, row)]));
        }
    }
    let p = pt.into_csc(nv, nv);
    let mut q = Vec::with_capacity(nv);
    q.extend_from_slice(qp.grad);
    if let Some(rho) = elastic {
        q.resize(nv, rho);
    }

    // A rows: equalities, working inequalities, slack signs, bounds.
    let mut at = Triplets::default();
    let mut b = Vec::new();
    let mut row = 0;
    for r in 0..meq {
        for col in 0..n {
            at.push(row, col, qp.jeq[(r, col)]);
        }
        if elastic.is_some() {
            // J d − p + q = −c
            at.push(row, n + r, -1.0);
            at.push(row, n + meq + r, 1.0);
        }
        b.push(-qp.ceq[r]);
        row += 1;
    }
    for (w, &k) in rows_in.iter().enumerate() {
        for col in 0..n {
            at.push(row, col, qp.jin[(k, col)]);
        }
        if elastic.is_some() {
            at.push(row, n + 2 * meq + w, -1.0);
        }
        b.push(-qp.cin[k]);
        row += 1;
    }
    for col in n..nv {
        at.push(row, col, -1.0);
        b.push(0.0);
        row += 1;
    }
    for col in 0..n {
        if qp.hi[col].is_finite() {
            at.push(row, col, 1.0);
            b.push(qp.hi[col]);
            row += 1;
        }
        if qp.lo[col].is_finite() {
            at.push(row, col, -1.0);
            b.push(-qp.lo[col]);
            row += 1;
        }
    }
    let a = at.into_csc(row, nv);
    let mut cones: Vec<SupportedConeT<f64>> = Vec::with_capacity(2);
    if meq > 0 {
        cones.push(ZeroConeT(meq));
    }
    if row > meq {
        cones.push(NonnegativeConeT(row - meq));
    }

    let settings = DefaultSettings {
        verbose: false,
        max_iter,
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        // The KKT systems here are tiny and well conditioned; refinement
        // costs a fifth of the solve time and changes no digit that matters.
        iterative_refinement_enable: false,
        ..DefaultSettings::default()
    };
    let Ok(mut solver) = DefaultSolver::new(&p, &q, &a, &b, &cones, settings) else {
        return QpStatus::Failed;
    };
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            return QpStatus::Infeasible;
        }
        _ => return QpStatus::Failed,
    }
    if sol.x.iter().chain(&sol.z).any(|v| !v.is_finite()) {
        return QpStatus::Failed;
    }
    out.d.copy_from_slice(&sol.x[..n]);
    out.lam_eq.copy_from_slice(&sol.z[..meq]);
    out.lam_in.iter_mut().for_each(|l| *l = 0.0);
    for (w, &k) in rows_in.iter().enumerate() {
        out.lam_in[k] = sol.z[meq + w].max(0.0);
    }
    QpStatus::Solved
}
