//! A general SQP solver (DESIGN §5) for the constrained nonlinear programs
//! of §3.6 (eq. 3-13):
//!
//! ```text
//! min f(x)   s.t.   c_E(x) = 0,   c_I(x) ≤ 0,   lo ≤ x ≤ hi
//! ```
//!
//! Iteration `k` solves the QP subproblem (see `qp.rs`)
//! `min ½ dᵀB d + ∇fᵀd  s.t.  c + J d (= / ≤) 0,  lo − x ≤ d ≤ hi − x`,
//! in elastic mode when it is inconsistent, then a backtracking line search
//! on the L1 exact-penalty merit
//!
//! ```text
//! φ_μ(x) = f(x) + μ (Σ |c_E(x)| + Σ max(0, c_I(x)))
//! ```
//!
//! with the Armijo test `φ(x + αd) ≤ φ(x) + η α D`, `D = ∇fᵀd + μ (h_lin(d) − h(x))`
//! (`h` the L1 violation, `h_lin` that of the linearization) and a second-order
//! correction when the full step is rejected (Maratos effect). `μ` is raised
//! to `2 ‖λ‖∞` whenever it falls below `1.1 ‖λ‖∞`. `B` is updated by damped
//! BFGS (Powell): with `s = x⁺ − x`, `y = ∇ₓL(x⁺, λ) − ∇ₓL(x, λ)`,
//! `r = θ y + (1 − θ) B s`, `θ = 1` if `sᵀy ≥ 0.2 sᵀBs` else
//! `0.8 sᵀBs / (sᵀBs − sᵀy)`, and `B ← B − B s sᵀ B / sᵀBs + r rᵀ / sᵀr`,
//! which keeps `B` positive definite.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::dense_qp::Pricing;
use super::qp::{QpStatus, linearized, solve_qp};
use super::qp_data::{QpData, QpSolution};

/// A smooth constrained problem for [`Sqp`]: the problem as data, the solver
/// behind this trait (STYLE.md). Constraints are `c_E(x) = 0` (`n_eq` rows)
/// and `c_I(x) ≤ 0` (`n_ineq` rows); Jacobians are row-per-constraint.
pub trait NlpProblem {
    /// Number of variables.
    fn dim(&self) -> usize;
    /// Lower and upper bounds on `x` (`±∞` for none), each of length `dim`.
    fn bounds(&self) -> (Vec<f64>, Vec<f64>);
    /// Number of equality constraints.
    fn n_eq(&self) -> usize;
    /// Number of inequality constraints.
    fn n_ineq(&self) -> usize;
    /// Objective `f(x)`.
    fn objective(&self, x: &[f64]) -> f64;
    /// Gradient `∇f(x)` into `g` (length `dim`).
    fn gradient(&self, x: &[f64], g: &mut [f64]);
    /// `c_E(x)` into `eq` and `c_I(x)` into `ineq`.
    fn constraints(&self, x: &[f64], eq: &mut [f64], ineq: &mut [f64]);
    /// Jacobians `∂c_E/∂x` (`n_eq × dim`) and `∂c_I/∂x` (`n_ineq × dim`).
    fn jacobian(&self, x: &[f64], jeq: &mut DMatrix<f64>, jineq: &mut DMatrix<f64>);
    /// Initial Hessian approximation `B₀` (symmetric positive definite),
    /// `dim × dim`. Default: the identity.
    fn initial_hessian(&self, _x: &[f64], b: &mut DMatrix<f64>) {
        b.fill_with_identity();
    }
}

/// Settings of [`Sqp`]; defaults defined once in [`Default`], checked by
/// [`SqpSettings::validate`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SqpSettings {
    /// Maximum number of SQP iterations (QP subproblems), count.
    pub max_iterations: usize,
    /// Converged when `‖d‖∞ ≤ step_tolerance · (1 + ‖x‖∞)` (units of `x`).
    pub step_tolerance: f64,
    /// Largest constraint violation accepted as feasible (units of `c`).
    pub feasibility_tolerance: f64,
    /// Initial L1 penalty `μ` of the merit function (units of `f` per unit of `c`).
    pub penalty: f64,
    /// Penalty `ρ` on the slacks of the elastic QP (units of `f` per unit of `c`).
    pub elastic_penalty: f64,
    /// Armijo sufficient-decrease constant `η`, in `(0, ½)`.
    pub armijo: f64,
    /// Backtracking factor on the step length, in `(0, 1)`.
    pub backtrack: f64,
    /// Smallest step length `α` tried before the line search fails, in `(0, 1)`.
    pub min_step: f64,
    /// Powell damping threshold (0.2 in Powell's rule), in `(0, 1)`.
    pub damping: f64,
    /// Try a second-order correction when the full step is rejected.
    pub second_order_correction: bool,
    /// Iteration limit of clarabel for one QP, count.
    pub qp_max_iterations: u32,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            step_tolerance: 1e-9,
            feasibility_tolerance: 1e-9,
            penalty: 1.0,
            elastic_penalty: 1e3,
            armijo: 1e-4,
            backtrack: 0.5,
            min_step: 1e-10,
            damping: 0.2,
            second_order_correction: true,
            qp_max_iterations: 100,
        }
    }
}

impl SqpSettings {
    /// Checks every field's range; the first bad field is named in the error.
    pub fn validate(&self) -> Result<(), SqpError> {
        let bad = |field: &'static str| Err(SqpError::InvalidSettings { field });
        let open01 = |v: f64| v > 0.0 && v < 1.0;
        if self.max_iterations == 0 {
            return bad("max_iterations");
        }
        if !(self.step_tolerance > 0.0 && self.step_tolerance.is_finite()) {
            return bad("step_tolerance");
        }
        if !(self.feasibility_tolerance > 0.0 && self.feasibility_tolerance.is_finite()) {
            return bad("feasibility_tolerance");
        }
        if !(self.penalty > 0.0 && self.penalty.is_finite()) {
            return bad("penalty");
        }
        if !(self.elastic_penalty > 0.0 && self.elastic_penalty.is_finite()) {
            return bad("elastic_penalty");
        }
        if !(self.armijo > 0.0 && self.armijo < 0.5) {
            return bad("armijo");
        }
        if !open01(self.backtrack) {
            return bad("backtrack");
        }
        if !open01(self.min_step) {
            return bad("min_step");
        }
        if !open01(self.damping) {
            return bad("damping");
        }
        if self.qp_max_iterations == 0 {
            return bad("qp_max_iterations");
        }
        Ok(())
    }
}

/// How an SQP run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SqpStatus {
    /// Feasible and the QP step vanished: a KKT point.
    Converged,
    /// `max_iterations` reached.
    MaxIterations,
    /// No step length down to `min_step` decreased the merit, even after a
    /// reset of the Hessian approximation.
    LineSearchFailed,
    /// clarabel could not solve a QP subproblem (also in elastic mode).
    QpFailed,
    /// A stationary point of the constraint violation that is not feasible.
    LocallyInfeasible,
    /// The observer of [`Sqp::solve_observed`] asked to stop.
    Stopped,
}

/// Result of [`Sqp::solve`]: the last iterate, always within the bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct SqpResult {
    /// Last iterate.
    pub x: Vec<f64>,
    /// `f(x)`.
    pub objective: f64,
    /// Number of QP subproblems solved (SQP iterations).
    pub iterations: usize,
    /// Why the run ended.
    pub status: SqpStatus,
    /// `max(maxᵢ |c_E,i(x)|, maxⱼ c_I,j(x), 0)`.
    pub max_violation: f64,
    /// Inequality rows with a positive multiplier in the last QP subproblem
    /// (increasing): the active set to hint to a later run
    /// ([`Sqp::solve_hinted`]).
    pub active: Vec<usize>,
}

/// Bad input to the SQP solver (a run that starts always returns a result).
#[derive(Clone, Debug, Error, PartialEq)]
pub enum SqpError {
    /// A settings field is out of range.
    #[error("invalid SQP setting `{field}`")]
    InvalidSettings {
        /// The offending field.
        field: &'static str,
    },
    /// A vector or bound has the wrong length.
    #[error("dimension mismatch in {what}: expected {expected}, got {got}")]
    DimensionMismatch {
        /// Which input.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// `lo[i] > hi[i]` or a bound is NaN.
    #[error("inconsistent bounds on variable {index}")]
    InvalidBounds {
        /// Index of the variable.
        index: usize,
    },
    /// The start point or the problem's values there are not finite.
    #[error("non-finite {what} at the start point")]
    NonFinite {
        /// Which quantity.
        what: &'static str,
    },
}

/// Workspace of one problem size, reused across iterations.
struct Work {
    g: Vec<f64>,
    ceq: Vec<f64>,
    cin: Vec<f64>,
    jeq: DMatrix<f64>,
    jin: DMatrix<f64>,
}

impl Work {
    fn new(n: usize, meq: usize, min: usize) -> Self {
        Self {
            g: vec![0.0; n],
            ceq: vec![0.0; meq],
            cin: vec![0.0; min],
            jeq: DMatrix::zeros(meq, n),
            jin: DMatrix::zeros(min, n),
        }
    }

    fn eval(&mut self, p: &impl NlpProblem, x: &[f64]) -> f64 {
        p.gradient(x, &mut self.g);
        p.constraints(x, &mut self.ceq, &mut self.cin);
        p.jacobian(x, &mut self.jeq, &mut self.jin);
        p.objective(x)
    }

    fn finite(&self, f: f64) -> bool {
        f.is_finite()
            && self
                .g
                .iter()
                .chain(&self.ceq)
                .chain(&self.cin)
                .chain(self.jeq.iter())
                .chain(self.jin.iter())
                .all(|v| v.is_finite())
    }
}

/// L1 and max violation of `c_E = 0`, `c_I ≤ 0`.
fn violation(ceq: &[f64], cin: &[f64]) -> (f64, f64) {
    let mut l1 = 0.0;
    let mut max = 0.0f64;
    for v in ceq {
        l1 += v.abs();
        max = max.max(v.abs());
    }
    for v in cin {
        let p = v.max(0.0);
        l1 += p;
        max = max.max(p);
    }
    (l1, max)
}

/// `∇ₓL = ∇f + J_Eᵀ λ_E + J_Iᵀ λ_I` into `out`.
fn lagrangian_gradient(w: &Work, qs: &QpSolution, out: &mut [f64]) {
    out.copy_from_slice(&w.g);
    for (col, o) in out.iter_mut().enumerate() {
        for (r, l) in qs.lam_eq.iter().enumerate() {
            *o += w.jeq[(r, col)] * l;
        }
        for (r, l) in qs.lam_in.iter().enumerate() {
            if *l != 0.0 {
                *o += w.jin[(r, col)] * l;
            }
        }
    }
}

/// The SQP solver: validated settings (see the module docs for the method).
#[derive(Clone, Debug)]
pub struct Sqp {
    settings: SqpSettings,
    /// Dense QPs priced as before the large-QP options (`dense_qp.rs`):
    /// the reference path of the tests.
    reference: bool,
}

impl Sqp {
    /// Validates `settings`.
    pub fn new(settings: SqpSettings) -> Result<Self, SqpError> {
        settings.validate()?;
        Ok(Self {
            settings,
            reference: false,
        })
    }

    /// The same solver with the dense QPs priced by the reference rule
    /// (every row, no screening, no hints): the old path the tests compare
    /// the fast one with.
    #[cfg(test)]
    pub(crate) fn reference(mut self) -> Self {
        self.reference = true;
        self
    }

    /// The settings in use.
    pub fn settings(&self) -> &SqpSettings {
        &self.settings
    }

    /// Runs SQP on `problem` from `x0` (clamped into the bounds).
    /// Deterministic: the same problem and start give bit-identical results.
    pub fn solve(&self, problem: &impl NlpProblem, x0: &[f64]) -> Result<SqpResult, SqpError> {
        self.solve_observed(problem, x0, &mut |_| false)
    }

    /// [`Sqp::solve`] calling `observer(x)` after every accepted step; the
    /// run ends with [`SqpStatus::Stopped`] when it returns true (used by
    /// multi-start to abandon a start that joins a known optimum's basin).
    pub fn solve_observed(
        &self,
        problem: &impl NlpProblem,
        x0: &[f64],
        observer: &mut dyn FnMut(&[f64]) -> bool,
    ) -> Result<SqpResult, SqpError> {
        self.solve_hinted(problem, x0, &[], observer)
    }

    /// [`Sqp::solve_observed`] with `hint`: inequality rows that the first
    /// QP subproblem tries first (e.g. the `active` rows of a run on a
    /// similar problem); each later subproblem tries the rows active in
    /// the one before. A hint changes the order in which the dense QP
    /// solver adds rows, not the QP's solution (any violated row is a
    /// valid choice of the dual method); rows out of range are ignored.
    pub fn solve_hinted(
        &self,
        problem: &impl NlpProblem,
        x0: &[f64],
        hint: &[usize],
        observer: &mut dyn FnMut(&[f64]) -> bool,
    ) -> Result<SqpResult, SqpError> {
        let st = &self.settings;
        let n = problem.dim();
        let (meq, min) = (problem.n_eq(), problem.n_ineq());
        if x0.len() != n {
            return Err(SqpError::DimensionMismatch {
                what: "x0",
                expected: n,
                got: x0.len(),
            });
        }
        let (lo, hi) = problem.bounds();
        for (what, v) in [("lower bounds", &lo), ("upper bounds", &hi)] {
            if v.len() != n {
                return Err(SqpError::DimensionMismatch {
                    what,
                    expected: n,
                    got: v.len(),
                });
            }
        }
        for i in 0..n {
            if lo[i].is_nan() || hi[i].is_nan() || lo[i] > hi[i] {
                return Err(SqpError::InvalidBounds { index: i });
            }
        }
        if x0.iter().any(|v| !v.is_finite()) {
            return Err(SqpError::NonFinite { what: "x0" });
        }
        let mut x: Vec<f64> = (0..n).map(|i| x0[i].clamp(lo[i], hi[i])).collect();
        let mut cur = Work::new(n, meq, min);
        let mut trial = Work::new(n, meq, min);
        let mut f = cur.eval(problem, &x);
        if !cur.finite(f) {
            return Err(SqpError::NonFinite {
                what: "problem values",
            });
        }
        let mut b0 = DMatrix::zeros(n, n);
        problem.initial_hessian(&x, &mut b0);
        let mut bmat = b0.clone();
        let mut mu = st.penalty;
        let mut qs = QpSolution::default();
        let mut soc = QpSolution::default();
        let mut working = vec![false; min];
        let mut dlo = vec![0.0; n];
        let mut dhi = vec![0.0; n];
        let mut xt = vec![0.0; n];
        let mut gl_old = vec![0.0; n];
        let mut gl_new = vec![0.0; n];
        let mut ceq_soc = vec![0.0; meq];
        let mut cin_soc = vec![0.0; min];
        let mut last_step = f64::INFINITY;
        let mut just_reset = false;
        let mut iterations = 0;
        let mut status = SqpStatus::MaxIterations;
        let mut hint: Vec<usize> = hint.iter().copied().filter(|&k| k < min).collect();

        while iterations < st.max_iterations {
            iterations += 1;
            let (h1, hmax) = violation(&cur.ceq, &cur.cin);
            for i in 0..n {
                dlo[i] = lo[i] - x[i];
                dhi[i] = hi[i] - x[i];
            }
            // Working set: rows that a step as long as the last one could make
            // active, and rows with a non-negligible multiplier (interior-point
            // duals of inactive rows are tiny but never zero).
            let lam_floor = 1e-9 * (1.0 + qs.lam_in.iter().fold(0.0f64, |m, v| m.max(*v)));
            for (k, w) in working.iter_mut().enumerate() {
                let reach = if last_step.is_finite() {
                    let norm = (0..n).map(|c| cur.jin[(k, c)].powi(2)).sum::<f64>().sqrt();
                    last_step * norm
                } else {
                    0.0
                };
                *w = cur.cin[k] + reach >= 0.0 || qs.lam_in.get(k).is_some_and(|l| *l > lam_floor);
            }
            let data = QpData {
                hess: &bmat,
                grad: &cur.g,
                jeq: &cur.jeq,
                ceq: &cur.ceq,
                jin: &cur.jin,
                cin: &cur.cin,
                lo: &dlo,
                hi: &dhi,
            };
            let reference = self.reference;
            let mut qst = solve_qp(
                &data,
                &mut working,
                None,
                pricing(reference, &hint),
                st.qp_max_iterations,
                &mut qs,
            );
            let mut elastic = false;
            if qst != QpStatus::Solved {
                let rho = st.elastic_penalty.max(10.0 * mu);
                qst = solve_qp(
                    &data,
                    &mut working,
                    Some(rho),
                    pricing(reference, &hint),
                    st.qp_max_iterations,
                    &mut qs,
                );
                elastic = true;
            }
            if qst != QpStatus::Solved {
                status = SqpStatus::QpFailed;
                break;
            }
            hint.clear();
            hint.extend((0..min).filter(|&k| qs.lam_in[k] > 0.0));
            let dnorm = qs.d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let xnorm = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let small = dnorm <= st.step_tolerance * (1.0 + xnorm);
            if small && hmax <= st.feasibility_tolerance {
                status = SqpStatus::Converged;
                break;
            }
            if small && elastic {
                status = SqpStatus::LocallyInfeasible;
                break;
            }

            // Penalty update from the QP multipliers.
            let lam_max = qs
                .lam_eq
                .iter()
                .chain(&qs.lam_in)
                .fold(0.0f64, |m, v| m.max(v.abs()));
            if mu < 1.1 * lam_max {
                mu = 2.0 * lam_max;
            }
            let phi = f + mu * h1;
            let gd: f64 = cur.g.iter().zip(&qs.d).map(|(a, b)| a * b).sum();
            let mut h_lin = 0.0;
            for r in 0..meq {
                h_lin += linearized(&cur.jeq, &cur.ceq, r, &qs.d).abs();
            }
            for k in 0..min {
                h_lin += linearized(&cur.jin, &cur.cin, k, &qs.d).max(0.0);
            }
            let dd = (gd + mu * (h_lin - h1)).min(0.0);
            let noise = 8.0 * f64::EPSILON * (1.0 + phi.abs());

            // Backtracking line search on φ_μ, with one second-order correction.
            let mut alpha = 1.0;
            let mut accepted = false;
            let mut tried_soc = !st.second_order_correction;
            while alpha >= st.min_step {
                for i in 0..n {
                    xt[i] = (x[i] + alpha * qs.d[i]).clamp(lo[i], hi[i]);
                }
                let ft = trial.eval(problem, &xt);
                let phit = ft + mu * violation(&trial.ceq, &trial.cin).0;
                if phit.is_finite() && phit <= phi + st.armijo * alpha * dd + noise {
                    accepted = true;
                    f = ft;
                    break;
                }
                if !tried_soc && alpha == 1.0 && phit.is_finite() {
                    tried_soc = true;
                    // Linearization at x with constants c(x + d) − J d.
                    for (r, v) in ceq_soc.iter_mut().enumerate() {
                        *v = trial.ceq[r] - (linearized(&cur.jeq, &cur.ceq, r, &qs.d) - cur.ceq[r]);
                    }
                    for (k, v) in cin_soc.iter_mut().enumerate() {
                        *v = trial.cin[k] - (linearized(&cur.jin, &cur.cin, k, &qs.d) - cur.cin[k]);
                    }
                    let sd = QpData {
                        ceq: &ceq_soc,
                        cin: &cin_soc,
                        ..data
                    };
                    let mut wsoc = working.clone();
                    if solve_qp(
                        &sd,
                        &mut wsoc,
                        None,
                        pricing(reference, &hint),
                        st.qp_max_iterations,
                        &mut soc,
                    ) == QpStatus::Solved
                    {
                        for i in 0..n {
                            xt[i] = (x[i] + soc.d[i]).clamp(lo[i], hi[i]);
                        }
                        let ft = trial.eval(problem, &xt);
                        let phit = ft + mu * violation(&trial.ceq, &trial.cin).0;
                        if phit.is_finite() && phit <= phi + st.armijo * dd + noise {
                            accepted = true;
                            f = ft;
                            break;
                        }
                    }
                }
                alpha *= st.backtrack;
            }
            if !accepted {
                if just_reset {
                    status = SqpStatus::LineSearchFailed;
                    break;
                }
                bmat.copy_from(&b0);
                just_reset = true;
                last_step = f64::INFINITY;
                continue;
            }
            just_reset = false;

            // Damped BFGS on the Lagrangian with the new multipliers.
            lagrangian_gradient(&cur, &qs, &mut gl_old);
            lagrangian_gradient(&trial, &qs, &mut gl_new);
            let s: Vec<f64> = xt.iter().zip(&x).map(|(a, b)| a - b).collect();
            let y: Vec<f64> = gl_new.iter().zip(&gl_old).map(|(a, b)| a - b).collect();
            bfgs_update(&mut bmat, &s, &y, st.damping);

            let step = s.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            last_step = s.iter().map(|v| v * v).sum::<f64>().sqrt();
            x.copy_from_slice(&xt);
            std::mem::swap(&mut cur, &mut trial);
            let xnorm = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let (_, hmax) = violation(&cur.ceq, &cur.cin);
            if step <= st.step_tolerance * (1.0 + xnorm) && hmax <= st.feasibility_tolerance {
                status = SqpStatus::Converged;
                break;
            }
            if observer(&x) {
                status = SqpStatus::Stopped;
                break;
            }
        }
        let (_, max_violation) = violation(&cur.ceq, &cur.cin);
        Ok(SqpResult {
            x,
            objective: f,
            iterations,
            status,
            max_violation,
            active: hint,
        })
    }
}

/// The dense QPs' pricing: the reference rule, or the rows of `hint` first.
fn pricing(reference: bool, hint: &[usize]) -> Pricing<'_> {
    if reference {
        Pricing::Reference
    } else {
        Pricing::Large(hint)
    }
}

/// Powell-damped BFGS update of `b` with step `s` and gradient change `y`.
fn bfgs_update(b: &mut DMatrix<f64>, s: &[f64], y: &[f64], damping: f64) {
    let n = s.len();
    let mut bs = vec![0.0; n];
    for (i, v) in bs.iter_mut().enumerate() {
        *v = (0..n).map(|j| b[(i, j)] * s[j]).sum();
    }
    let sbs: f64 = s.iter().zip(&bs).map(|(a, c)| a * c).sum();
    let sy: f64 = s.iter().zip(y).map(|(a, c)| a * c).sum();
    if sbs.is_nan() || sbs <= 1e-300 || !sbs.is_finite() || !sy.is_finite() {
        return;
    }
    let theta = if sy >= damping * sbs {
        1.0
    } else {
        (1.0 - damping) * sbs / (sbs - sy)
    };
    let r: Vec<f64> = (0..n)
        .map(|i| theta * y[i] + (1.0 - theta) * bs[i])
        .collect();
    let sr: f64 = s.iter().zip(&r).map(|(a, c)| a * c).sum();
    if sr.is_nan() || sr <= 1e-300 {
        return;
    }
    for i in 0..n {
        for j in 0..n {
            b[(i, j)] += r[i] * r[j] / sr - bs[i] * bs[j] / sbs;
        }
    }
}
