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
//! **Elastic mode** (`ρ`). The L1 relaxation of qp.rs,
//! `min ½dᵀBd + gᵀd + ρ (Σ_E |aₖᵀd − bₖ| + Σ_I max(0, aₖᵀd − bₖ))`
//! s.t. the bounds, is solved without slack variables: each equality is
//! split into the rows `±(aₖᵀd − bₖ) ≤ 0`, and the KKT conditions of the
//! relaxation are those of the QP with every row multiplier capped,
//! `0 ≤ λₖ ≤ ρ`, where `λₖ = ρ` may go with a violated row. A row is
//! *elastic* when `λₖ = ρ`: it leaves the active set and adds the constant
//! `ρ aₖ` to the gradient. The dual method gains two step limits: the
//! entering multiplier `λₚ` reaching `ρ` (row `p` turns elastic, still
//! violated) and an active multiplier reaching `ρ` (that row turns elastic).
//! An elastic row that becomes strictly satisfied is "added reversed": the
//! row `−aₖᵀd ≤ −bₖ` enters with multiplier `ν` from 0, `λₖ = ρ − ν`,
//! until it is active (then an ordinary active row with `λₖ = ρ − ν`) or
//! `ν = ρ` (inactive). Each step still raises the dual of the relaxation,
//! whose feasible set is the box `0 ≤ λ ≤ ρ`; the relaxation is never
//! infeasible (the bounds contain 0). Output multipliers: `λₖ` per
//! inequality, `λ⁺ − λ⁻` per equality, as clarabel's elastic QP gives them.
//!
//! **Pricing.** The entering row is the most violated, by `sₚ/‖aₚ‖`, among
//! the next `WINDOW` rows from a cyclic cursor (any violated row is a valid
//! choice; a full cycle without one proves optimality). With at most
//! `WINDOW` rows this is the classic most-violated rule. Above `WINDOW`
//! rows the caller may hint rows ([`Pricing::Large`], the SQP passes the
//! rows active in its previous QP): each enters first if violated, which
//! is again a valid choice, so a hint changes the order of the additions,
//! not the solution. (Two further ideas were measured and dropped, see
//! BENCHMARKS.md 2026-12-17: screening the rows that cannot become active
//! within `‖d − d_u‖_B ≤ ‖d_u‖_B` removed only 10–50 % of the rows at
//! 96 UAVs and cost more than it saved, and pricing from the violated rows
//! of the last block scan made the elastic QPs of 6,048 rows 3–5× slower.)
//!
//! At the end the KKT conditions are checked (stationarity residual, primal
//! feasibility of every row, `λ ≥ 0`); if any fails, the caller falls back to
//! clarabel, so the dense path never returns a worse answer.

use super::qp_data::{QpData, QpSolution};

/// Largest number of variables the dense solver takes.
pub(crate) const MAX_DENSE_VARS: usize = 16;

/// Feasibility tolerance relative to the magnitude of the terms of
/// `aₖᵀd − bₖ` (a bound on their rounding error, ≈ 10⁵ ε).
const FEAS_TOL: f64 = 1e-11;
/// `aₚ` is dependent on the active rows when `‖v‖ ≤ DEP_TOL ‖wₚ‖`.
const DEP_TOL: f64 = 1e-10;
/// Rows priced per addition (partial pricing, see `run`).
const WINDOW: usize = 256;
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
    /// Elastic mode: `c_E,k + J_E,k d ≤ 0`, one half of equality `k`.
    EqHi(usize),
    /// Elastic mode: `−c_E,k − J_E,k d ≤ 0`, the other half.
    EqLo(usize),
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
    /// Elastic penalty `ρ` (elastic mode) or `None`.
    rho: Option<f64>,
    /// Per selectable row (see `index`): elastic, i.e. `λ = ρ`, violated.
    elastic: Vec<bool>,
}

/// How the dense solver picks the rows that enter (module docs,
/// *Pricing*).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Pricing<'h> {
    /// The partial most-violated rule only (the reference of the tests).
    Reference,
    /// Above `WINDOW` rows, these inequality rows (e.g. the previous QP's
    /// active ones) are tried first, in order, each entering if violated;
    /// then the partial rule. At most `WINDOW` rows this is
    /// [`Pricing::Reference`].
    Large(&'h [usize]),
}

/// Solves the QP of `qp` (all rows) into `out` (whose vectors must already
/// have the QP's lengths); `elastic = Some(ρ)` solves the L1 elastic
/// relaxation (module docs). `qp.grad.len()` must be at most
/// [`MAX_DENSE_VARS`], otherwise [`DenseStatus::Failed`].
pub(crate) fn solve_dense(
    qp: &QpData,
    elastic: Option<f64>,
    pricing: Pricing,
    out: &mut QpSolution,
) -> DenseStatus {
    let n = qp.grad.len();
    if n == 0 || n > MAX_DENSE_VARS || elastic.is_some_and(|r| !(r > 0.0 && r.is_finite())) {
        return DenseStatus::Failed;
    }
    let Some(mut s) = Solver::new(qp, elastic) else {
        return DenseStatus::Failed;
    };
    let status = s.run(pricing);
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
    fn new(qp: &'a QpData<'b>, rho: Option<f64>) -> Option<Self> {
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
            rho,
            elastic: Vec::new(),
        };
        s.elastic = vec![false; qp.cin.len() + 2 * qp.ceq.len() + s.bounds.len()];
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
            Row::EqHi(k) | Row::EqLo(k) => {
                let sg = if matches!(row, Row::EqHi(_)) {
                    1.0
                } else {
                    -1.0
                };
                for (c, v) in a.iter_mut().enumerate().take(self.n) {
                    *v = sg * self.qp.jeq[(k, c)];
                }
                -sg * self.qp.ceq[k]
            }
            Row::Bound(k) => {
                let (c, sg, rhs) = self.bounds[k];
                a[c] = sg;
                rhs
            }
        };
        (a, b)
    }

    /// `aᵀd − b` and its tolerance `FEAS_TOL (1 + |b| + ‖a‖₁ ‖d‖∞)`.
    fn slack(&self, a: &Col, b: f64) -> (f64, f64) {
        let mut s = -b;
        let mut a1 = 0.0;
        let mut dmax = 0.0f64;
        for (ai, di) in a.iter().zip(&self.d).take(self.n) {
            s += ai * di;
            a1 += ai.abs();
            dmax = dmax.max(di.abs());
        }
        (s, FEAS_TOL * (1.0 + b.abs() + a1 * dmax))
    }

    /// `(aₖᵀd − bₖ, tolerance)` of every inequality row, as [`Self::slack`]
    /// computes them (the same operations in the same order), by columns of
    /// `J_I` (contiguous).
    fn slacks_in(&self) -> (Vec<f64>, Vec<f64>) {
        let qp = self.qp;
        let min = qp.cin.len();
        let jin = qp.jin.as_slice();
        let mut s: Vec<f64> = qp.cin.to_vec();
        let mut a1 = vec![0.0; min];
        let mut dmax = 0.0f64;
        for c in 0..self.n {
            let dc = self.d[c];
            let col = &jin[c * min..(c + 1) * min];
            for ((sk, ak), a) in s.iter_mut().zip(a1.iter_mut()).zip(col) {
                *sk += a * dc;
                *ak += a.abs();
            }
            dmax = dmax.max(dc.abs());
        }
        let tol = qp
            .cin
            .iter()
            .zip(&a1)
            .map(|(c, a)| FEAS_TOL * (1.0 + c.abs() + a * dmax))
            .collect();
        (s, tol)
    }

    /// Multipliers by [`Self::index`] (inequality rows, equality halves,
    /// bounds) and of the equality rows: `σ u` if active, `ρ` if elastic.
    fn lambdas(&self) -> (Vec<f64>, Vec<f64>) {
        let mut by_index = vec![0.0; self.elastic.len()];
        if let Some(rho) = self.rho {
            let nb = self.bounds.len();
            let capped = by_index.len() - nb;
            for (l, e) in by_index.iter_mut().zip(&self.elastic).take(capped) {
                if *e {
                    *l = rho;
                }
            }
        }
        let mut eq = vec![0.0; self.qp.ceq.len()];
        for act in &self.active {
            match act.row {
                Row::Eq(k) => eq[k] = act.sign * act.u,
                row => by_index[self.index(row)] = act.sign * act.u,
            }
        }
        (by_index, eq)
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

    /// Index of a selectable row in `elastic` / the scan: inequality rows,
    /// then (elastic mode) the two halves of each equality, then bounds.
    fn index(&self, row: Row) -> usize {
        let (min, meq) = (self.qp.cin.len(), self.qp.ceq.len());
        match row {
            Row::In(k) => k,
            Row::EqHi(k) => min + k,
            Row::EqLo(k) => min + meq + k,
            Row::Bound(k) => min + 2 * meq + k,
            // Never elastic: outside `elastic`.
            Row::Eq(_) => usize::MAX,
        }
    }

    /// Whether a row's multiplier is capped at `ρ` (elastic mode, not a bound).
    fn capped(&self, row: Row) -> bool {
        self.rho.is_some() && !matches!(row, Row::Bound(_) | Row::Eq(_))
    }

    /// Adds row `row` (used as `σ aᵀd ≤ σ b`) to the active set, dropping
    /// blocking rows on the way (step 2 of Goldfarb–Idnani). `reversed`:
    /// the row is elastic (`λ = ρ`) but strictly satisfied, and its
    /// multiplier is lowered instead (`λ = ρ − ν`, `ν` the multiplier of
    /// `−aᵀd ≤ −b`, which is violated).
    fn add(&mut self, row: Row, reversed: bool, budget: &mut usize) -> DenseStatus {
        let n = self.n;
        let rho = self.rho.unwrap_or(f64::INFINITY);
        let (mut a, mut b) = self.normal(row);
        let sign = if let Row::Eq(_) = row {
            let (s, _) = self.slack(&a, b);
            if s < 0.0 { -1.0 } else { 1.0 }
        } else if reversed {
            -1.0
        } else {
            1.0
        };
        for v in a.iter_mut().take(n) {
            *v *= sign;
        }
        b *= sign;
        let cap = if self.capped(row) { rho } else { f64::INFINITY };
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
            // t₁: an active multiplier reaches 0; t₃: a capped one reaches ρ.
            let (mut t1, mut k1) = (f64::INFINITY, usize::MAX);
            let (mut t3, mut k3) = (f64::INFINITY, usize::MAX);
            for (j, act) in self.active.iter().enumerate() {
                if matches!(act.row, Row::Eq(_)) {
                    continue;
                }
                if r[j] > 1e-12 * rmax {
                    let t = act.u.max(0.0) / r[j];
                    if t < t1 {
                        (t1, k1) = (t, j);
                    }
                } else if r[j] < -1e-12 * rmax && self.capped(act.row) {
                    let t = (rho - act.u).max(0.0) / -r[j];
                    if t < t3 {
                        (t3, k3) = (t, j);
                    }
                }
            }
            let t2 = if dependent {
                f64::INFINITY
            } else {
                sp.max(0.0) / (vnorm * vnorm)
            };
            let t4 = (cap - up).max(0.0);
            let t = t1.min(t2).min(t3).min(t4);
            if t.is_infinite() {
                return DenseStatus::Infeasible;
            }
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
            let idx = self.index(row);
            if t2 <= t {
                if let Some(e) = self.elastic.get_mut(idx) {
                    *e = false;
                }
                if reversed {
                    // Active with λ = ρ − ν, as an ordinary row.
                    let neg = |x: &Col| {
                        let mut y = *x;
                        y.iter_mut().for_each(|e| *e = -*e);
                        y
                    };
                    let act = Active {
                        row,
                        sign: 1.0,
                        u: rho - up,
                        w: neg(&w),
                    };
                    self.push(act, &neg(&c), &neg(&v), vnorm);
                } else {
                    let act = Active {
                        row,
                        sign,
                        u: up,
                        w,
                    };
                    self.push(act, &c, &v, vnorm);
                }
                return DenseStatus::Solved;
            }
            if t4 <= t {
                // λ reached ρ (violated row turns elastic) or 0 (the elastic
                // row turns inactive).
                self.elastic[idx] = !reversed;
                return DenseStatus::Solved;
            }
            if t1 <= t {
                self.drop_row(k1);
            } else {
                let moved = self.active[k3].row;
                let i = self.index(moved);
                self.elastic[i] = true;
                self.drop_row(k3);
            }
        }
    }

    fn run(&mut self, pricing: Pricing) -> DenseStatus {
        let meq = self.qp.ceq.len();
        let min = self.qp.cin.len();
        let nb = self.bounds.len();
        let elastic = self.rho.is_some();
        let mut budget = 4 * (2 * meq + min + nb) + 10 * self.n + 50;
        if !elastic {
            for k in 0..meq {
                match self.add(Row::Eq(k), false, &mut budget) {
                    DenseStatus::Solved => {}
                    other => return other,
                }
            }
        }
        // Scan positions follow `index`; the normals are stored by column
        // (`cols[c · total + k]`, copied from `J_I`'s columns) so that
        // pricing a block is a few contiguous multiply-adds.
        let total = min + 2 * meq + nb;
        let hint = match pricing {
            Pricing::Large(h) if total > WINDOW => h,
            _ => &[],
        };
        let row_at = |k: usize| {
            if k < min {
                Row::In(k)
            } else if k < min + meq {
                Row::EqHi(k - min)
            } else if k < min + 2 * meq {
                Row::EqLo(k - min - meq)
            } else {
                Row::Bound(k - min - 2 * meq)
            }
        };
        let n = self.n;
        let mut cols = vec![0.0; n * total];
        let mut rhs = vec![0.0; total];
        let mut norm2 = vec![0.0; total];
        let mut norm1 = vec![0.0; total];
        let jin = self.qp.jin.as_slice();
        for c in 0..n {
            let col = &jin[c * min..(c + 1) * min];
            for k in 0..total {
                let v = if k < min {
                    col[k]
                } else {
                    self.normal(row_at(k)).0[c]
                };
                cols[c * total + k] = v;
                norm2[k] += v * v;
                norm1[k] += v.abs();
            }
        }
        for k in 0..total {
            rhs[k] = if k < min {
                -self.qp.cin[k]
            } else {
                self.normal(row_at(k)).1
            };
            norm2[k] = norm2[k].sqrt();
        }
        let mut is_active = vec![false; total];
        let mut sbuf = vec![0.0; WINDOW.min(total)];
        // Hinted rows (large QPs) enter first, in order, each if violated
        // at the current point: any violated row is a valid choice.
        let mut hinted = hint.iter().filter(|&&k| k < min);
        // Partial pricing: the most violated row (or, elastic mode, the most
        // strictly satisfied elastic row, by distance `|s| / ‖a‖`) in the
        // next block of `WINDOW` rows from a cyclic cursor that holds one;
        // any violated row is a valid choice for the dual method, and a full
        // cycle without one proves optimality. With at most `WINDOW` rows
        // this is the classic most-violated rule; with thousands of rows
        // (elastic mode at large n) it keeps each addition from costing a
        // full scan.
        let mut cursor = 0;
        loop {
            let mut best = None;
            let dmax = self.d[..n].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for &k in hinted.by_ref() {
                if is_active[k] {
                    continue;
                }
                let (a, b) = self.normal(Row::In(k));
                let (sk, tol) = self.slack(&a, b);
                let excess = if self.elastic[k] { -sk } else { sk };
                if excess > tol {
                    best = Some((Row::In(k), self.elastic[k]));
                    break;
                }
            }
            let mut best_v = 0.0;
            let mut seen = 0;
            while seen < total && best.is_none() {
                let start = cursor;
                let end = (start + WINDOW).min(total);
                let sb = &mut sbuf[..end - start];
                for (sv, b) in sb.iter_mut().zip(&rhs[start..end]) {
                    *sv = -b;
                }
                for c in 0..n {
                    let dc = self.d[c];
                    let col = &cols[c * total + start..c * total + end];
                    for (sv, a) in sb.iter_mut().zip(col) {
                        *sv += a * dc;
                    }
                }
                for (j, &sk) in sb.iter().enumerate() {
                    let k = start + j;
                    if is_active[k] || (!elastic && k >= min && k < min + 2 * meq) {
                        continue;
                    }
                    let tol = FEAS_TOL * (1.0 + rhs[k].abs() + norm1[k] * dmax);
                    let excess = if self.elastic[k] { -sk } else { sk };
                    if excess > tol {
                        let v = if norm2[k] > 0.0 {
                            excess / norm2[k]
                        } else {
                            f64::INFINITY
                        };
                        if best.is_none() || v > best_v {
                            best = Some((row_at(k), self.elastic[k]));
                            best_v = v;
                        }
                    }
                }
                seen += end - start;
                cursor = if end == total { 0 } else { end };
            }
            let Some((row, reversed)) = best else {
                return DenseStatus::Solved;
            };
            for act in &self.active {
                if !matches!(act.row, Row::Eq(_)) {
                    is_active[self.index(act.row)] = false;
                }
            }
            match self.add(row, reversed, &mut budget) {
                DenseStatus::Solved => {}
                other => return other,
            }
            for act in &self.active {
                if !matches!(act.row, Row::Eq(_)) {
                    is_active[self.index(act.row)] = true;
                }
            }
        }
    }

    /// Every row of the solve (equalities whole or in halves).
    fn rows(&self) -> Vec<Row> {
        let (min, meq) = (self.qp.cin.len(), self.qp.ceq.len());
        let mut rows: Vec<Row> = (0..min).map(Row::In).collect();
        if self.rho.is_some() {
            rows.extend((0..meq).map(Row::EqHi));
            rows.extend((0..meq).map(Row::EqLo));
        } else {
            rows.extend((0..meq).map(Row::Eq));
        }
        rows.extend((0..self.bounds.len()).map(Row::Bound));
        rows
    }

    /// The KKT conditions at the end: stationarity `‖B d + g + Σ λ a‖∞`
    /// small; equality rows (non-elastic) hold; an inequality row with
    /// `λ = 0` holds, one with `0 < λ < ρ` is active, one with `λ = ρ`
    /// (elastic) is violated or active; `0 ≤ λ ≤ ρ` (`ρ = ∞` outside
    /// elastic mode and on bounds).
    fn kkt_ok(&self) -> bool {
        let n = self.n;
        let rho = self.rho.unwrap_or(f64::INFINITY);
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
        let lam_scale = self
            .active
            .iter()
            .fold(self.rho.unwrap_or(0.0), |m, a| m.max(a.u.abs()));
        let lam_tol = KKT_TOL * (1.0 + lam_scale);
        let (lam_at, lam_eq) = self.lambdas();
        let mut active_at = vec![false; self.elastic.len()];
        for act in &self.active {
            if !matches!(act.row, Row::Eq(_)) {
                active_at[self.index(act.row)] = true;
            }
        }
        let (s_in, tol_in) = self.slacks_in();
        let min = self.qp.cin.len();
        for row in self.rows() {
            let (lam, is_active) = match row {
                Row::Eq(k) => (lam_eq[k], true),
                _ => {
                    let i = self.index(row);
                    (lam_at[i], active_at[i])
                }
            };
            let (s, tol) = match row {
                Row::In(k) => (s_in[k], tol_in[k]),
                _ => {
                    let (a, b) = self.normal(row);
                    self.slack(&a, b)
                }
            };
            let tol = 10.0 * tol;
            let ok = match row {
                Row::Eq(_) => s.abs() <= tol,
                _ => {
                    let cap = if self.capped(row) { rho } else { f64::INFINITY };
                    lam >= -lam_tol
                        && lam <= cap + lam_tol
                        && if is_active {
                            s.abs() <= tol
                        } else if lam > 0.0 {
                            s >= -tol
                        } else {
                            s <= tol
                        }
                }
            };
            if !ok || !lam.is_finite() {
                return false;
            }
            if lam != 0.0 {
                let (a, _) = self.normal(row);
                for i in 0..n {
                    let t = lam * a[i];
                    res[i] += t;
                    mag = mag.max(t.abs());
                }
            }
        }
        debug_assert!(s_in.len() == min);
        if res
            .iter()
            .take(n)
            .any(|r| r.is_nan() || r.abs() > KKT_TOL * (1.0 + mag))
        {
            return false;
        }
        self.d.iter().all(|v| v.is_finite())
    }

    fn write(&self, out: &mut QpSolution) {
        out.d.copy_from_slice(&self.d[..self.n]);
        out.lam_eq.iter_mut().for_each(|l| *l = 0.0);
        out.lam_in.iter_mut().for_each(|l| *l = 0.0);
        let (lam_at, lam_eq) = self.lambdas();
        for row in self.rows() {
            let lam = match row {
                Row::Eq(k) => lam_eq[k],
                _ => lam_at[self.index(row)],
            };
            match row {
                Row::Eq(k) | Row::EqHi(k) => out.lam_eq[k] += lam,
                Row::EqLo(k) => out.lam_eq[k] -= lam,
                Row::In(k) => out.lam_in[k] = lam.max(0.0),
                Row::Bound(_) => {}
            }
        }
    }
}
