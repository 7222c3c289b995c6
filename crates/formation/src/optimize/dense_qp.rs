//! A dense dual active-set QP solver (Goldfarb–Idnani) for the small QP
//! subproblems of the SQP (DESIGN §5: the reduced formation problem has five
//! variables and tens to a few thousand rows).
//!
//! ```text
//! min_d  ½ dᵀ B d + gᵀ d
//! s.t.   aₖᵀ d = bₖ  (k ∈ E),   aₖᵀ d ≤ bₖ  (k ∈ I),   lo ≤ d ≤ hi
//! ```
//!
//! with `B` symmetric positive definite, `E` the rows `c_E + J_E d = 0`
//! (`aₖ = J_E,k`, `bₖ = −c_E,k`), `I` the rows `c_I + J_I d ≤ 0` and the
//! finite bounds as rows `±eᵢᵀ d ≤ ±hiᵢ / ∓loᵢ`. Multipliers follow the sign
//! convention of the SQP: `B d + g + Σ λₖ aₖ = 0`, `λₖ ≥ 0` on `≤` rows,
//! `λₖ (aₖᵀd − bₖ) = 0`.
//!
//! **Method** (Goldfarb & Idnani 1983, dual active set). Start at the
//! unconstrained minimum `d = −B⁻¹g` with an empty active set `A`; this point
//! is dual feasible. Repeatedly pick the most violated row `p`
//! (largest `sₚ/‖aₚ‖`, `sₚ = aₚᵀd − bₚ > 0`) and move along
//!
//! ```text
//! d(t) = d + t z,  λ_A(t) = λ_A − t r,  λₚ(t) = t,
//! z = −H_A aₚ,  r = (N_AᵀHN_A)⁻¹ N_AᵀH aₚ,  H = B⁻¹,
//! H_A = H − H N_A (N_AᵀHN_A)⁻¹ N_AᵀH,
//! ```
//!
//! which keeps stationarity `B d + g + N_A λ_A + λₚ aₚ = 0` and the active
//! rows `N_Aᵀ d = b_A` exact while `sₚ(t) = sₚ − t aₚᵀH_A aₚ` falls. The full
//! step `t₂ = sₚ / aₚᵀH_A aₚ` makes row `p` active; the partial step
//! `t₁ = min_{j∈A∩I, rⱼ>0} λⱼ / rⱼ` is the longest that keeps `λ ≥ 0`. If
//! `t₁ < t₂` the blocking row leaves `A` and the step is recomputed; if
//! `aₚ` is linearly dependent on `N_A` (`H_A aₚ = 0`, `t₂ = ∞`) only the dual
//! part moves; if moreover no `rⱼ > 0` (`t₁ = ∞`) the QP is infeasible (row
//! `p` together with `A` has no feasible point, Farkas). Every step raises
//! the dual objective, so the method ends; the iteration cap guards against
//! cycling in floating point. Equality rows are added first (sign flipped so
//! that they are violated as `≤` rows), never dropped, and their multipliers
//! are free in sign.
//!
//! **Factorization.** With `B = L Lᵀ` and `wₖ = L⁻¹aₖ`, the active columns
//! `W = [wₖ]` are orthonormalised by Gram–Schmidt with reorthogonalization,
//! `W = Q R`. Then `aₚᵀH_A aₚ = ‖v‖²` with `v = wₚ − Q Qᵀwₚ`,
//! `z = −L⁻ᵀ v` and `r = R⁻¹ Qᵀ wₚ`. `Q, R` are extended by one column when a
//! row enters and rebuilt when one leaves (`|A| ≤ n ≤ 16`, so this is cheap).
//!
//! At the end the KKT conditions are checked (stationarity residual, primal
//! feasibility of every row, `λ ≥ 0`); if any fails, the caller falls back to
//! clarabel, so the dense path never returns a worse answer.

use super::qp::{QpData, QpSolution};

/// Largest number of variables the dense solver takes.
pub(crate) const MAX_DENSE_VARS: usize = 16;

/// Feasibility tolerance relative to the magnitude of the terms of
/// `aₖᵀd − bₖ` (a bound on their rounding error, ≈ 10⁵ ε).
const FEAS_TOL: f64 = 1e-11;
/// `aₚ` is dependent on the active rows when `‖v‖ ≤ DEP_TOL ‖wₚ‖`.
const DEP_TOL: f64 = 1e-10;
/// Relative tolerance of the stationarity check at the end.
const KKT_TOL: f64 = 1e-8;

/// Outcome of [`solve_dense`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum DenseStatus {
    /// `out` holds the solution and multipliers.
    Solved,
    /// The QP has no feasible point (proved by a dependent violated row).
    Infeasible,
    /// Not positive definite, iteration cap, or the final KKT check failed.
    Failed,
}

type Col = [f64; MAX_DENSE_VARS];

/// Where a row comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Row {
    /// Equality row `k`.
    Eq(usize),
    /// Inequality row `k`.
    In(usize),
    /// Bound row `k` of the bound list.
    Bound(usize),
}

/// One row of the active set.
#[derive(Clone, Copy)]
struct Active {
    row: Row,
    /// `±1`: the row is used as `σ aₖᵀd ≤ σ bₖ` (equalities only flip).
    sign: f64,
    /// Multiplier of the (signed) row.
    u: f64,
    /// `L⁻¹ σ aₖ`.
    w: Col,
}

struct Solver<'a, 'b> {
    qp: &'a QpData<'b>,
    n: usize,
    /// Row-major lower Cholesky factor of `B`.
    l: [Col; MAX_DENSE_VARS],
    /// Finite bounds as `(column, sign, rhs)`: `sign · d[col] ≤ rhs`.
    bounds: Vec<(usize, f64, f64)>,
    d: Col,
    active: Vec<Active>,
    /// Orthonormal columns `Q` of the active `W`.
    q: Vec<Col>,
    /// Upper-triangular `R`, row-major (`r[i][j]`, `j ≥ i`).
    r: [Col; MAX_DENSE_VARS],
}

/// Solves the QP of `qp` (all rows, no elastic mode) into `out` (whose
/// vectors must already have the QP's lengths). `qp.grad.len()` must be at
/// most [`MAX_DENSE_VARS`], otherwise [`DenseStatus::Failed`].
pub(crate) fn solve_dense(qp: &QpData, out: &mut QpSolution) -> DenseStatus {
    let n = qp.grad.len();
    if n == 0 || n > MAX_DENSE_VARS {
        return DenseStatus::Failed;
    }
    let Some(mut s) = Solver::new(qp) else {
        return DenseStatus::Failed;
    };
    let status = s.run();
    if status == DenseStatus::Solved {
        if !s.kkt_ok() {
            return DenseStatus::Failed;
        }
        s.write(out);
    }
    status
}

fn dot(a: &Col, b: &Col, n: usize) -> f64 {
    (0..n).map(|i| a[i] * b[i]).sum()
}

impl<'a, 'b> Solver<'a, 'b> {
    fn new(qp: &'a QpData<'b>) -> Option<Self> {
        let n = qp.grad.len();
        // Cholesky of the symmetric part of B.
        let mut l = [[0.0; MAX_DENSE_VARS]; MAX_DENSE_VARS];
        for i in 0..n {
            for j in 0..=i {
                let bij = 0.5 * (qp.hess[(i, j)] + qp.hess[(j, i)]);
                let v = bij - dot(&l[i], &l[j], j);
                if i == j {
                    if v.is_nan() || v <= 0.0 || v.is_infinite() {
                        return None;
                    }
                    l[i][i] = v.sqrt();
                } else {
                    l[i][j] = v / l[j][j];
                }
            }
        }
        let mut bounds = Vec::new();
        for i in 0..n {
            if qp.hi[i].is_finite() {
                bounds.push((i, 1.0, qp.hi[i]));
            }
            if qp.lo[i].is_finite() {
                bounds.push((i, -1.0, -qp.lo[i]));
            }
        }
        let mut s = Self {
            qp,
            n,
            l,
            bounds,
            d: [0.0; MAX_DENSE_VARS],
            active: Vec::with_capacity(n),
            q: Vec::with_capacity(n),
            r: [[0.0; MAX_DENSE_VARS]; MAX_DENSE_VARS],
        };
        // d = −B⁻¹ g = −L⁻ᵀ L⁻¹ g.
        let mut g = [0.0; MAX_DENSE_VARS];
        g[..n].copy_from_slice(qp.grad);
        if g.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let w = s.forward(&g);
        let z = s.backward(&w);
        for (di, zi) in s.d.iter_mut().zip(&z).take(n) {
            *di = -zi;
        }
        Some(s)
    }

    /// `L⁻¹ a`.
    fn forward(&self, a: &Col) -> Col {
        let mut w = [0.0; MAX_DENSE_VARS];
        for i in 0..self.n {
            let mut v = a[i];
            for (k, wk) in w.iter().enumerate().take(i) {
                v -= self.l[i][k] * wk;
            }
            w[i] = v / self.l[i][i];
        }
        w
    }

    /// `L⁻ᵀ v`.
    fn backward(&self, v: &Col) -> Col {
        let n = self.n;
        let mut z = [0.0; MAX_DENSE_VARS];
        for i in (0..n).rev() {
            let mut s = v[i];
            for (k, zk) in z.iter().enumerate().take(n).skip(i + 1) {
                s -= self.l[k][i] * zk;
            }
            z[i] = s / self.l[i][i];
        }
        z
    }

    /// Normal `aₖ` (unsigned) and right-hand side `bₖ` of a row.
    fn normal(&self, row: Row) -> (Col, f64) {
        let mut a = [0.0; MAX_DENSE_VARS];
        let b = match row {
            Row::Eq(k) => {
                for (c, v) in a.iter_mut().enumerate().take(self.n) {
                    *v = self.qp.jeq[(k, c)];
                }
                -self.qp.ceq[k]
            }
            Row::In(k) => {
                for (c, v) in a.iter_mut().enumerate().take(self.n) {
                    *v = self.qp.jin[(k, c)];
                }
                -self.qp.cin[k]
            }
            Row::Bound(k) => {
                let (c, sg, rhs) = self.bounds[k];
                a[c] = sg;
                rhs
            }
        };
        (a, b)
    }

    /// `aᵀd − b` and its tolerance `FEAS_TOL (1 + |b| + Σ|aᵢdᵢ|)`.
    fn slack(&self, a: &Col, b: f64) -> (f64, f64) {
        let mut s = -b;
        let mut mag = 1.0 + b.abs();
        for (ai, di) in a.iter().zip(&self.d).take(self.n) {
            s += ai * di;
            mag += (ai * di).abs();
        }
        (s, FEAS_TOL * mag)
    }

    /// Projection of `w` on the active columns: `(c = Qᵀw, v = w − Q c)`
    /// with one reorthogonalization pass.
    fn project(&self, w: &Col) -> (Col, Col) {
        let n = self.n;
        let mut c = [0.0; MAX_DENSE_VARS];
        let mut v = *w;
        for _ in 0..2 {
            for (i, qi) in self.q.iter().enumerate() {
                let ci = dot(qi, &v, n);
                c[i] += ci;
                for k in 0..n {
                    v[k] -= ci * qi[k];
                }
            }
        }
        (c, v)
    }

    /// Appends an active row whose projection `(c, v)` is known.
    fn push(&mut self, act: Active, c: &Col, v: &Col, vnorm: f64) {
        let j = self.q.len();
        for (ri, ci) in self.r.iter_mut().zip(c).take(j) {
            ri[j] = *ci;
        }
        self.r[j][j] = vnorm;
        let mut qj = [0.0; MAX_DENSE_VARS];
        for (qk, vk) in qj.iter_mut().zip(v).take(self.n) {
            *qk = vk / vnorm;
        }
        self.q.push(qj);
        self.active.push(act);
    }

    /// Removes active row `j` and rebuilds `Q, R`.
    fn drop_row(&mut self, j: usize) {
        self.active.remove(j);
        let acts = std::mem::take(&mut self.active);
        self.q.clear();
        for act in acts {
            let (c, v) = self.project(&act.w);
            let vn = dot(&v, &v, self.n).sqrt();
            // Rows stay independent after a removal; guard anyway.
            let vn = vn.max(f64::MIN_POSITIVE);
            self.push(act, &c, &v, vn);
        }
    }

    /// `r = R⁻¹ c` over the active rows.
    fn solve_r(&self, c: &Col) -> Col {
        let q = self.q.len();
        let mut r = [0.0; MAX_DENSE_VARS];
        for i in (0..q).rev() {
            let mut s = c[i];
            for (k, rk) in r.iter().enumerate().take(q).skip(i + 1) {
                s -= self.r[i][k] * rk;
            }
            r[i] = s / self.r[i][i];
        }
        r
    }

    /// Adds row `row` (used as `σ aᵀd ≤ σ b`) to the active set, dropping
    /// blocking rows on the way (step 2 of Goldfarb–Idnani).
    fn add(&mut self, row: Row, budget: &mut usize) -> DenseStatus {
        let n = self.n;
        let (mut a, mut b) = self.normal(row);
        let sign = if let Row::Eq(_) = row {
            let (s, _) = self.slack(&a, b);
            if s < 0.0 { -1.0 } else { 1.0 }
        } else {
            1.0
        };
        for v in a.iter_mut().take(n) {
            *v *= sign;
        }
        b *= sign;
        let w = self.forward(&a);
        let wnorm = dot(&w, &w, n).sqrt();
        let mut up = 0.0;
        loop {
            if *budget == 0 {
                return DenseStatus::Failed;
            }
            *budget -= 1;
            let (c, v) = self.project(&w);
            let r = self.solve_r(&c);
            let vnorm = dot(&v, &v, n).sqrt();
            let dependent = vnorm <= DEP_TOL * wnorm || wnorm == 0.0;
            let (sp, tol) = self.slack(&a, b);
            if dependent && sp <= tol {
                // Satisfied and implied by the active rows: nothing to add
                // (only reachable before any step, as a drop keeps `aₚ`
                // independent of the smaller active set).
                return if up == 0.0 {
                    DenseStatus::Solved
                } else {
                    DenseStatus::Failed
                };
            }
            let rmax = r
                .iter()
                .take(self.q.len())
                .fold(0.0f64, |m, x| m.max(x.abs()));
            let mut t1 = f64::INFINITY;
            let mut kdrop = usize::MAX;
            for (j, act) in self.active.iter().enumerate() {
                if matches!(act.row, Row::Eq(_)) {
                    continue;
                }
                if r[j] > 1e-12 * rmax {
                    let t = act.u.max(0.0) / r[j];
                    if t < t1 {
                        t1 = t;
                        kdrop = j;
                    }
                }
            }
            let t2 = if dependent {
                f64::INFINITY
            } else {
                sp.max(0.0) / (vnorm * vnorm)
            };
            if t1.is_infinite() && t2.is_infinite() {
                return DenseStatus::Infeasible;
            }
            let t = t1.min(t2);
            if !t.is_finite() {
                return DenseStatus::Failed;
            }
            if !dependent {
                let z = self.backward(&v);
                for (dk, zk) in self.d.iter_mut().zip(&z).take(n) {
                    *dk -= t * zk;
                }
            }
            for (j, act) in self.active.iter_mut().enumerate() {
                act.u -= t * r[j];
            }
            up += t;
            if t2 <= t1 {
                let act = Active {
                    row,
                    sign,
                    u: up,
                    w,
                };
                self.push(act, &c, &v, vnorm);
                return DenseStatus::Solved;
            }
            self.drop_row(kdrop);
        }
    }

    fn run(&mut self) -> DenseStatus {
        let meq = self.qp.ceq.len();
        let min = self.qp.cin.len();
        let nb = self.bounds.len();
        let mut budget = 3 * (meq + min + nb) + 10 * self.n + 50;
        for k in 0..meq {
            match self.add(Row::Eq(k), &mut budget) {
                DenseStatus::Solved => {}
                other => return other,
            }
        }
        // Row norms for the choice of the most violated row.
        let norms: Vec<f64> = (0..min)
            .map(|k| {
                (0..self.n)
                    .map(|c| self.qp.jin[(k, c)].powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .collect();
        let mut is_active = vec![false; min + nb];
        loop {
            let mut best = None;
            let mut best_v = 0.0;
            for k in 0..min + nb {
                if is_active[k] {
                    continue;
                }
                let (row, norm) = if k < min {
                    (Row::In(k), norms[k])
                } else {
                    (Row::Bound(k - min), 1.0)
                };
                let (a, b) = self.normal(row);
                let (s, tol) = self.slack(&a, b);
                if s > tol {
                    let v = if norm > 0.0 { s / norm } else { f64::INFINITY };
                    if best.is_none() || v > best_v {
                        best = Some(row);
                        best_v = v;
                    }
                }
            }
            let Some(row) = best else {
                return DenseStatus::Solved;
            };
            match self.add(row, &mut budget) {
                DenseStatus::Solved => {}
                other => return other,
            }
            is_active.iter_mut().for_each(|a| *a = false);
            for act in &self.active {
                match act.row {
                    Row::In(k) => is_active[k] = true,
                    Row::Bound(k) => is_active[min + k] = true,
                    Row::Eq(_) => {}
                }
            }
        }
    }

    /// Stationarity `‖B d + g + Σ λ a‖∞` small, every row feasible, `λ ≥ 0`.
    fn kkt_ok(&self) -> bool {
        let n = self.n;
        let mut res = [0.0; MAX_DENSE_VARS];
        let mut mag = 0.0f64;
        for (i, ri) in res.iter_mut().enumerate().take(n) {
            *ri = self.qp.grad[i];
            mag = mag.max(ri.abs());
            for j in 0..n {
                let t = 0.5 * (self.qp.hess[(i, j)] + self.qp.hess[(j, i)]) * self.d[j];
                *ri += t;
                mag = mag.max(t.abs());
            }
        }
        for act in &self.active {
            if !act.u.is_finite() || (!matches!(act.row, Row::Eq(_)) && act.u < -KKT_TOL) {
                return false;
            }
            let (a, _) = self.normal(act.row);
            for i in 0..n {
                let t = act.sign * act.u * a[i];
                res[i] += t;
                mag = mag.max(t.abs());
            }
        }
        if res
            .iter()
            .take(n)
            .any(|r| r.is_nan() || r.abs() > KKT_TOL * (1.0 + mag))
        {
            return false;
        }
        let meq = self.qp.ceq.len();
        let min = self.qp.cin.len();
        let eq_ok = (0..meq).all(|k| {
            let (a, b) = self.normal(Row::Eq(k));
            let (s, tol) = self.slack(&a, b);
            s.abs() <= 10.0 * tol
        });
        let in_ok = (0..min)
            .map(Row::In)
            .chain((0..self.bounds.len()).map(Row::Bound))
            .all(|row| {
                let (a, b) = self.normal(row);
                let (s, tol) = self.slack(&a, b);
                s <= 10.0 * tol
            });
        eq_ok && in_ok && self.d.iter().all(|v| v.is_finite())
    }

    fn write(&self, out: &mut QpSolution) {
        out.d.copy_from_slice(&self.d[..self.n]);
        out.lam_eq.iter_mut().for_each(|l| *l = 0.0);
        out.lam_in.iter_mut().for_each(|l| *l = 0.0);
        for act in &self.active {
            match act.row {
                Row::Eq(k) => out.lam_eq[k] = act.sign * act.u,
                Row::In(k) => out.lam_in[k] = act.u.max(0.0),
                Row::Bound(_) => {}
            }
        }
    }
}
