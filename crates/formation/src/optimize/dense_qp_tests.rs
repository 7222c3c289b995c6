//! The dense active-set QP (`dense_qp.rs`) against clarabel and against
//! optima known by construction.
//!
//! KKT is checked independently of the solver: with the returned row
//! multipliers, the residual `ρ = B d + g + J_Eᵀλ_E + J_Iᵀλ_I` must equal
//! `μ_lo − μ_hi` for some bound multipliers `μ ≥ 0` that vanish off their
//! bound, i.e. `ρᵢ ≈ 0` inside, `ρᵢ ≤ 0` at `hiᵢ`, `ρᵢ ≥ 0` at `loᵢ`.

use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::dense_qp::{DenseStatus, Pricing, solve_dense};
use super::qp::{QpStatus, solve_clarabel, solve_qp};
use super::qp_data::{QpData, QpSolution};

/// An owned QP.
struct Qp {
    hess: DMatrix<f64>,
    grad: Vec<f64>,
    jeq: DMatrix<f64>,
    ceq: Vec<f64>,
    jin: DMatrix<f64>,
    cin: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl Qp {
    fn data(&self) -> QpData<'_> {
        QpData {
            hess: &self.hess,
            grad: &self.grad,
            jeq: &self.jeq,
            ceq: &self.ceq,
            jin: &self.jin,
            cin: &self.cin,
            lo: &self.lo,
            hi: &self.hi,
        }
    }

    fn objective(&self, d: &[f64]) -> f64 {
        let n = d.len();
        let mut f = 0.0;
        for i in 0..n {
            f += self.grad[i] * d[i];
            for j in 0..n {
                f += 0.5 * d[i] * self.hess[(i, j)] * d[j];
            }
        }
        f
    }

    fn dense(&self) -> (DenseStatus, QpSolution) {
        let mut out = QpSolution {
            d: vec![0.0; self.grad.len()],
            lam_eq: vec![0.0; self.ceq.len()],
            lam_in: vec![0.0; self.cin.len()],
        };
        (
            solve_dense(&self.data(), None, Pricing::Reference, &mut out),
            out,
        )
    }

    fn clarabel(&self) -> (QpStatus, QpSolution) {
        let mut out = QpSolution::default();
        let mut working = vec![true; self.cin.len()];
        let st = solve_clarabel(&self.data(), &mut working, None, 200, &mut out);
        (st, out)
    }

    /// Largest KKT error of `(d, λ)`: stationarity (via the bound rule of
    /// the module docs), primal feasibility, dual feasibility and
    /// complementarity of the rows.
    fn kkt_error(&self, s: &QpSolution) -> f64 {
        let n = self.grad.len();
        let mut err = 0.0f64;
        for i in 0..n {
            let mut rho = self.grad[i];
            for j in 0..n {
                rho += self.hess[(i, j)] * s.d[j];
            }
            for (k, l) in s.lam_eq.iter().enumerate() {
                rho += self.jeq[(k, i)] * l;
            }
            for (k, l) in s.lam_in.iter().enumerate() {
                rho += self.jin[(k, i)] * l;
            }
            let at_hi = (s.d[i] - self.hi[i]).abs() <= 1e-9;
            let at_lo = (s.d[i] - self.lo[i]).abs() <= 1e-9;
            let e = match (at_lo, at_hi) {
                (true, true) => 0.0,
                (false, true) => rho.max(0.0),
                (true, false) => (-rho).max(0.0),
                (false, false) => rho.abs(),
            };
            err = err.max(e);
            err = err.max(self.lo[i] - s.d[i]).max(s.d[i] - self.hi[i]);
        }
        for k in 0..self.ceq.len() {
            let v: f64 = self.ceq[k] + (0..n).map(|c| self.jeq[(k, c)] * s.d[c]).sum::<f64>();
            err = err.max(v.abs());
        }
        for k in 0..self.cin.len() {
            let v: f64 = self.cin[k] + (0..n).map(|c| self.jin[(k, c)] * s.d[c]).sum::<f64>();
            err = err.max(v).max(-s.lam_in[k]).max((s.lam_in[k] * v).abs());
        }
        err
    }
}

/// A random strictly convex QP in `n` variables with `m` inequality rows,
/// `me` equality rows and bounds, all satisfied at a random point `x₀`;
/// a fraction of the rows pass through `x₀` (`slack = 0`).
fn random_qp(rng: &mut ChaCha8Rng, n: usize, m: usize, me: usize) -> Qp {
    let x0: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let f = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
    let hess = f.transpose() * &f + DMatrix::identity(n, n) * 0.1;
    let grad: Vec<f64> = (0..n).map(|_| rng.random_range(-10.0..10.0)).collect();
    let jin = DMatrix::from_fn(m, n, |_, _| rng.random_range(-1.0..1.0));
    let cin: Vec<f64> = (0..m)
        .map(|k| {
            let ax: f64 = (0..n).map(|c| jin[(k, c)] * x0[c]).sum();
            let slack = if rng.random_bool(0.1) {
                0.0
            } else {
                rng.random_range(0.0..2.0)
            };
            -(ax + slack)
        })
        .collect();
    let jeq = DMatrix::from_fn(me, n, |_, _| rng.random_range(-1.0..1.0));
    let ceq: Vec<f64> = (0..me)
        .map(|k| -(0..n).map(|c| jeq[(k, c)] * x0[c]).sum::<f64>())
        .collect();
    let mut lo = vec![f64::NEG_INFINITY; n];
    let mut hi = vec![f64::INFINITY; n];
    for i in 0..n {
        if rng.random_bool(0.6) {
            lo[i] = x0[i] - rng.random_range(0.0..1.5);
        }
        if rng.random_bool(0.6) {
            hi[i] = x0[i] + rng.random_range(0.0..1.5);
        }
    }
    Qp {
        hess,
        grad,
        jeq,
        ceq,
        jin,
        cin,
        lo,
        hi,
    }
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

/// Dense and clarabel agree to `tol` in `d` and `f`, and the dense KKT
/// error is ≤ 10⁻⁷.
fn assert_close_to_clarabel(qp: &Qp, tol: f64, what: &str) {
    let (st, dense) = qp.dense();
    assert_eq!(st, DenseStatus::Solved, "{what}");
    let (cst, cl) = qp.clarabel();
    assert_eq!(cst, QpStatus::Solved, "{what}");
    let dx = max_diff(&dense.d, &cl.d);
    assert!(dx <= tol, "{what}: |Δd| = {dx:e}");
    let (fd, fc) = (qp.objective(&dense.d), qp.objective(&cl.d));
    assert!(
        (fd - fc).abs() <= tol * (1.0 + fc.abs()),
        "{what}: f {fd} vs {fc}"
    );
    let e = qp.kkt_error(&dense);
    assert!(e <= 1e-7, "{what}: KKT error {e:e}");
}

fn assert_matches_clarabel(qp: &Qp, what: &str) {
    assert_close_to_clarabel(qp, 1e-6, what);
}

#[test]
fn random_qps_match_clarabel() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for case in 0..300 {
        let m = rng.random_range(10..=300);
        let me = if case % 3 == 0 {
            rng.random_range(1..=2)
        } else {
            0
        };
        let qp = random_qp(&mut rng, 5, m, me);
        assert_matches_clarabel(&qp, &format!("case {case} (m = {m}, me = {me})"));
    }
}

#[test]
fn other_sizes_match_clarabel() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for case in 0..60 {
        let n = rng.random_range(1..=16);
        let m = rng.random_range(0..=60);
        let me = rng.random_range(0..=n.min(3));
        let qp = random_qp(&mut rng, n, m, me);
        assert_matches_clarabel(&qp, &format!("case {case} (n = {n}, m = {m}, me = {me})"));
    }
}

#[test]
fn duplicate_rows_match_clarabel() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for case in 0..50 {
        let base = random_qp(&mut rng, 5, 30, 0);
        // Every row three times, with the copies scaled (same half-space).
        let m = base.cin.len();
        let jin = DMatrix::from_fn(3 * m, 5, |r, c| base.jin[(r % m, c)] * (1 + r / m) as f64);
        let cin: Vec<f64> = (0..3 * m)
            .map(|r| base.cin[r % m] * (1 + r / m) as f64)
            .collect();
        let qp = Qp { jin, cin, ..base };
        assert_matches_clarabel(&qp, &format!("case {case}"));
    }
}

/// Optimum `x*` by construction: `g = −B x* − Σ_{k∈S} λₖ aₖ` with `λₖ > 0`
/// on two rows through `x*`, plus many rows through `x*` with zero
/// multiplier (weakly active, degenerate) and rows slack at `x*`.
#[test]
fn rows_through_the_optimum() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for case in 0..100 {
        let n = 5;
        let xs: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let f = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
        let hess = f.transpose() * &f + DMatrix::identity(n, n) * 0.1;
        let m = 40;
        let jin = DMatrix::from_fn(m, n, |_, _| rng.random_range(-1.0..1.0));
        let through = 12;
        let cin: Vec<f64> = (0..m)
            .map(|k| {
                let ax: f64 = (0..n).map(|c| jin[(k, c)] * xs[c]).sum();
                if k < through {
                    -ax
                } else {
                    -ax - rng.random_range(0.1..2.0)
                }
            })
            .collect();
        let lam = [rng.random_range(0.5..3.0), rng.random_range(0.5..3.0)];
        let grad: Vec<f64> = (0..n)
            .map(|i| {
                let bx: f64 = (0..n).map(|j| hess[(i, j)] * xs[j]).sum();
                -bx - lam[0] * jin[(0, i)] - lam[1] * jin[(1, i)]
            })
            .collect();
        let qp = Qp {
            hess,
            grad,
            jeq: DMatrix::zeros(0, n),
            ceq: vec![],
            jin,
            cin,
            lo: vec![f64::NEG_INFINITY; n],
            hi: vec![f64::INFINITY; n],
        };
        let (st, s) = qp.dense();
        assert_eq!(st, DenseStatus::Solved, "case {case}");
        let dx = max_diff(&s.d, &xs);
        assert!(dx <= 1e-8, "case {case}: |d − x*| = {dx:e}");
        let e = qp.kkt_error(&s);
        assert!(e <= 1e-8, "case {case}: KKT error {e:e}");
        // Weakly active rows make the interior-point KKT system nearly
        // singular: clarabel is only accurate to ≈ 10⁻⁵ here, so the exact
        // optimum above is the reference, clarabel a loose cross-check.
        assert_close_to_clarabel(&qp, 1e-4, &format!("case {case}"));
    }
}

/// A nearly flat direction `e₀` (curvature 10⁻⁸) with the gradient pulling
/// along it: the unconstrained minimum is at `d₀ = −10⁸`, the bound `d₀ ≥ −2`
/// closes it, so `d₀ = −2` and the other coordinates solve `B d = −g`
/// (here `B` is diagonal and `g = 0` off `e₀`, so they are 0).
#[test]
fn flat_direction_closed_by_a_bound() {
    let n = 5;
    let mut hess = DMatrix::identity(n, n);
    hess[(0, 0)] = 1e-8;
    let mut grad = vec![0.0; n];
    grad[0] = 1.0;
    let mut lo = vec![f64::NEG_INFINITY; n];
    lo[0] = -2.0;
    // Rows far from the solution (slack), so only the bound acts.
    let jin = DMatrix::from_fn(20, n, |r, c| if c == (r % (n - 1)) + 1 { 1.0 } else { 0.0 });
    let qp = Qp {
        hess,
        grad,
        jeq: DMatrix::zeros(0, n),
        ceq: vec![],
        jin,
        cin: vec![-5.0; 20],
        lo,
        hi: vec![f64::INFINITY; n],
    };
    let (st, s) = qp.dense();
    assert_eq!(st, DenseStatus::Solved);
    assert!(
        max_diff(&s.d, &[-2.0, 0.0, 0.0, 0.0, 0.0]) <= 1e-9,
        "{:?}",
        s.d
    );
    assert!(s.lam_in.iter().all(|l| *l == 0.0));
    assert!(qp.kkt_error(&s) <= 1e-9);
}

fn box_qp(n: usize) -> Qp {
    Qp {
        hess: DMatrix::identity(n, n),
        grad: vec![1.0; n],
        jeq: DMatrix::zeros(0, n),
        ceq: vec![],
        jin: DMatrix::zeros(0, n),
        cin: vec![],
        lo: vec![-1.0; n],
        hi: vec![1.0; n],
    }
}

#[test]
fn infeasible_rows_are_reported() {
    // x₀ + x₁ ≤ −1 and x₀ + x₁ ≥ 1.
    let mut qp = box_qp(5);
    qp.lo = vec![f64::NEG_INFINITY; 5];
    qp.hi = vec![f64::INFINITY; 5];
    qp.jin = DMatrix::from_row_slice(2, 5, &[1.0, 1.0, 0.0, 0.0, 0.0, -1.0, -1.0, 0.0, 0.0, 0.0]);
    qp.cin = vec![1.0, 1.0];
    assert_eq!(qp.dense().0, DenseStatus::Infeasible);
    assert_eq!(qp.clarabel().0, QpStatus::Infeasible);
    let mut out = QpSolution::default();
    let mut working = vec![false; 2];
    assert_eq!(
        solve_qp(
            &qp.data(),
            &mut working,
            None,
            Pricing::Reference,
            100,
            &mut out
        ),
        QpStatus::Infeasible
    );
}

#[test]
fn infeasible_against_bounds_is_reported() {
    // x₂ ≥ 1.5 with |x| ≤ 1; and a random feasible part around it.
    let mut qp = box_qp(5);
    qp.jin = DMatrix::from_row_slice(1, 5, &[0.0, 0.0, -1.0, 0.0, 0.0]);
    qp.cin = vec![1.5];
    assert_eq!(qp.dense().0, DenseStatus::Infeasible);
    assert_eq!(qp.clarabel().0, QpStatus::Infeasible);
    // Three rows, pairwise feasible, jointly infeasible:
    // x₀ ≥ 0.5, x₁ ≥ 0.5, x₀ + x₁ ≤ 0.5.
    let mut qp = box_qp(5);
    qp.jin = DMatrix::from_row_slice(
        3,
        5,
        &[
            -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0,
        ],
    );
    qp.cin = vec![0.5, 0.5, -0.5];
    assert_eq!(qp.dense().0, DenseStatus::Infeasible);
    assert_eq!(qp.clarabel().0, QpStatus::Infeasible);
}

#[test]
fn inconsistent_equalities_are_infeasible() {
    let mut qp = box_qp(5);
    qp.jeq = DMatrix::from_row_slice(2, 5, &[1.0, 2.0, 0.0, 0.0, 0.0, 2.0, 4.0, 0.0, 0.0, 0.0]);
    qp.ceq = vec![-0.5, 0.0];
    assert_eq!(qp.dense().0, DenseStatus::Infeasible);
    // Consistent duplicates are fine: x₀ + 2x₁ = 0.5 twice. Lagrange:
    // d₀ + 1 + ν = 0, d₁ + 1 + 2ν = 0, d₀ + 2d₁ = 0.5 ⇒ ν = −0.7,
    // d = (−0.3, 0.4); the free coordinates sit at −1 (d + 1 = 0).
    qp.ceq = vec![-0.5, -1.0];
    let (st, s) = qp.dense();
    assert_eq!(st, DenseStatus::Solved);
    assert!(
        max_diff(&s.d, &[-0.3, 0.4, -1.0, -1.0, -1.0]) <= 1e-12,
        "{:?}",
        s.d
    );
    assert!(qp.kkt_error(&s) <= 1e-12);
    // (clarabel's KKT system is singular here: agreement to 10⁻⁵ only.)
    assert_close_to_clarabel(&qp, 1e-5, "duplicate equalities");
}

#[test]
fn box_only_and_fixed_variables() {
    // min ½‖d‖² + Σ dᵢ on [−1, 1]ⁿ: d = −1 (the unconstrained minimum is at
    // the corner exactly); then with d₀ fixed at 0.3 by lo = hi.
    let mut qp = box_qp(5);
    let (st, s) = qp.dense();
    assert_eq!(st, DenseStatus::Solved);
    assert!(max_diff(&s.d, &[-1.0; 5]) <= 1e-12);
    qp.grad = vec![3.0; 5];
    qp.lo[0] = 0.3;
    qp.hi[0] = 0.3;
    let (st, s) = qp.dense();
    assert_eq!(st, DenseStatus::Solved);
    assert!(
        max_diff(&s.d, &[0.3, -1.0, -1.0, -1.0, -1.0]) <= 1e-12,
        "{:?}",
        s.d
    );
    assert!(qp.kkt_error(&s) <= 1e-12);
}

#[test]
fn not_positive_definite_fails_and_falls_back() {
    // B = 0 (an LP): the dense solver declines, clarabel solves it.
    let mut qp = box_qp(3);
    qp.hess = DMatrix::zeros(3, 3);
    assert_eq!(qp.dense().0, DenseStatus::Failed);
    let mut out = QpSolution::default();
    let mut working = vec![];
    assert_eq!(
        solve_qp(
            &qp.data(),
            &mut working,
            None,
            Pricing::Reference,
            100,
            &mut out
        ),
        QpStatus::Solved
    );
    assert!(max_diff(&out.d, &[-1.0; 3]) <= 1e-7, "{:?}", out.d);
}

impl Qp {
    fn dense_elastic(&self, rho: f64) -> (DenseStatus, QpSolution) {
        let mut out = QpSolution {
            d: vec![0.0; self.grad.len()],
            lam_eq: vec![0.0; self.ceq.len()],
            lam_in: vec![0.0; self.cin.len()],
        };
        (
            solve_dense(&self.data(), Some(rho), Pricing::Reference, &mut out),
            out,
        )
    }

    fn clarabel_elastic(&self, rho: f64) -> (QpStatus, QpSolution) {
        let mut out = QpSolution::default();
        let mut working = vec![true; self.cin.len()];
        let st = solve_clarabel(&self.data(), &mut working, Some(rho), 200, &mut out);
        (st, out)
    }

    /// `½dᵀBd + gᵀd + ρ (Σ|c_E + J_E d| + Σ max(0, c_I + J_I d))`.
    fn elastic_objective(&self, d: &[f64], rho: f64) -> f64 {
        let n = d.len();
        let mut f = self.objective(d);
        for k in 0..self.ceq.len() {
            let v: f64 = self.ceq[k] + (0..n).map(|c| self.jeq[(k, c)] * d[c]).sum::<f64>();
            f += rho * v.abs();
        }
        for k in 0..self.cin.len() {
            let v: f64 = self.cin[k] + (0..n).map(|c| self.jin[(k, c)] * d[c]).sum::<f64>();
            f += rho * v.max(0.0);
        }
        f
    }

    /// KKT error of the elastic problem: stationarity with the bound rule,
    /// bounds, and per row `λ ∈ [0, ρ]` (`[−ρ, ρ]` on equalities) equal to
    /// the subgradient of the penalty: `0` if satisfied strictly, `ρ` if
    /// violated (`±ρ` by the sign of an equality's residual).
    fn elastic_kkt_error(&self, s: &QpSolution, rho: f64) -> f64 {
        let n = self.grad.len();
        let mut err = 0.0f64;
        let mut stat = Vec::with_capacity(n);
        for i in 0..n {
            let mut r = self.grad[i];
            for j in 0..n {
                r += self.hess[(i, j)] * s.d[j];
            }
            for (k, l) in s.lam_eq.iter().enumerate() {
                r += self.jeq[(k, i)] * l;
            }
            for (k, l) in s.lam_in.iter().enumerate() {
                r += self.jin[(k, i)] * l;
            }
            stat.push(r);
        }
        for (i, rho_i) in stat.iter().enumerate() {
            let at_hi = (s.d[i] - self.hi[i]).abs() <= 1e-9;
            let at_lo = (s.d[i] - self.lo[i]).abs() <= 1e-9;
            let e = match (at_lo, at_hi) {
                (true, true) => 0.0,
                (false, true) => rho_i.max(0.0),
                (true, false) => (-rho_i).max(0.0),
                (false, false) => rho_i.abs(),
            };
            err = err.max(e / (1.0 + rho));
            err = err.max(self.lo[i] - s.d[i]).max(s.d[i] - self.hi[i]);
        }
        let rel = |l: f64| l / rho;
        for k in 0..self.ceq.len() {
            let v: f64 = self.ceq[k] + (0..n).map(|c| self.jeq[(k, c)] * s.d[c]).sum::<f64>();
            let l = rel(s.lam_eq[k]);
            err = err.max(l.abs() - 1.0);
            if v > 1e-9 {
                err = err.max((l - 1.0).abs());
            } else if v < -1e-9 {
                err = err.max((l + 1.0).abs());
            }
        }
        for k in 0..self.cin.len() {
            let v: f64 = self.cin[k] + (0..n).map(|c| self.jin[(k, c)] * s.d[c]).sum::<f64>();
            let l = rel(s.lam_in[k]);
            err = err.max(-l).max(l - 1.0);
            if v > 1e-9 {
                err = err.max((l - 1.0).abs());
            } else if v < -1e-9 {
                err = err.max(l.abs());
            }
        }
        err
    }
}

/// A QP whose rows are mostly inconsistent (random offsets), with bounds
/// around 0 as in the SQP (`lo ≤ 0 ≤ hi`).
fn inconsistent_qp(rng: &mut ChaCha8Rng, n: usize, m: usize, me: usize) -> Qp {
    let mut qp = random_qp(rng, n, m, me);
    for c in &mut qp.cin {
        *c = rng.random_range(-1.0..3.0);
    }
    for c in &mut qp.ceq {
        *c = rng.random_range(-2.0..2.0);
    }
    for i in 0..n {
        if qp.lo[i].is_finite() {
            qp.lo[i] = -rng.random_range(0.0..2.0);
        }
        if qp.hi[i].is_finite() {
            qp.hi[i] = rng.random_range(0.0..2.0);
        }
    }
    qp
}

#[test]
fn elastic_qps_match_clarabel() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let mut relaxed = 0;
    for case in 0..200 {
        let m = rng.random_range(10..=300);
        let me = if case % 3 == 0 {
            rng.random_range(1..=2)
        } else {
            0
        };
        let rho = [1.0, 10.0, 1e3][case % 3];
        let qp = if case % 4 == 0 {
            random_qp(&mut rng, 5, m, me)
        } else {
            inconsistent_qp(&mut rng, 5, m, me)
        };
        let what = format!("case {case} (m = {m}, me = {me}, ρ = {rho})");
        let (st, dense) = qp.dense_elastic(rho);
        assert_eq!(st, DenseStatus::Solved, "{what}");
        let (cst, cl) = qp.clarabel_elastic(rho);
        assert_eq!(cst, QpStatus::Solved, "{what}");
        let dx = max_diff(&dense.d, &cl.d);
        assert!(dx <= 1e-6, "{what}: |Δd| = {dx:e}");
        let (fd, fc) = (
            qp.elastic_objective(&dense.d, rho),
            qp.elastic_objective(&cl.d, rho),
        );
        assert!(
            (fd - fc).abs() <= 1e-6 * (1.0 + fc.abs()),
            "{what}: f {fd} vs {fc}"
        );
        let e = qp.elastic_kkt_error(&dense, rho);
        assert!(e <= 1e-7, "{what}: KKT error {e:e}");
        if dense.lam_in.contains(&rho) {
            relaxed += 1;
        }
    }
    // The set really exercises the relaxation (rows at the cap ρ).
    assert!(relaxed >= 100, "only {relaxed} cases with elastic rows");
}

#[test]
fn elastic_of_a_feasible_qp_with_large_rho_is_the_qp() {
    // Exact penalty: with ρ above the multipliers the relaxation has the
    // QP's solution.
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    for case in 0..50 {
        let qp = random_qp(&mut rng, 5, 40, case % 2);
        let (st, s) = qp.dense();
        assert_eq!(st, DenseStatus::Solved);
        let lmax = s
            .lam_in
            .iter()
            .chain(&s.lam_eq)
            .fold(0.0f64, |m, l| m.max(l.abs()));
        let (st, e) = qp.dense_elastic(10.0 * lmax + 1.0);
        assert_eq!(st, DenseStatus::Solved);
        assert!(max_diff(&s.d, &e.d) <= 1e-9, "case {case}");
        assert!(max_diff(&s.lam_in, &e.lam_in) <= 1e-7, "case {case}");
    }
}

#[test]
fn elastic_of_contradicting_rows_splits_the_violation() {
    // min ½x² s.t. x ≤ −1, −x ≤ −1 (x ≥ 1) with penalty ρ: the elastic
    // objective ½x² + ρ(max(0, x + 1) + max(0, 1 − x)) is ½x² + 2ρ on
    // [−1, 1], so x = 0 with both rows violated (λ = ρ each).
    let qp = Qp {
        hess: DMatrix::identity(1, 1),
        grad: vec![0.0],
        jeq: DMatrix::zeros(0, 1),
        ceq: vec![],
        jin: DMatrix::from_row_slice(2, 1, &[1.0, -1.0]),
        cin: vec![1.0, 1.0],
        lo: vec![f64::NEG_INFINITY],
        hi: vec![f64::INFINITY],
    };
    assert_eq!(qp.dense().0, DenseStatus::Infeasible);
    let (st, s) = qp.dense_elastic(5.0);
    assert_eq!(st, DenseStatus::Solved);
    assert!(s.d[0].abs() <= 1e-12, "{:?}", s.d);
    assert_eq!(s.lam_in, vec![5.0, 5.0]);
    // x ≤ 2 and x ≥ 3 with g = −10, ρ = 1: for x > 3 only x ≤ 2 is
    // violated and the derivative x − 10 + ρ vanishes at x = 9.
    let qp = Qp {
        grad: vec![-10.0],
        cin: vec![-2.0, 3.0],
        ..qp
    };
    let (st, s) = qp.dense_elastic(1.0);
    assert_eq!(st, DenseStatus::Solved);
    assert!((s.d[0] - 9.0).abs() <= 1e-12, "{:?}", s.d);
    assert_eq!(s.lam_in, vec![1.0, 0.0]);
}

/// A random QP of `m` rows in five variables whose rows all hold at `d = 0`
/// (the SQP's iterate is feasible), with `0` inside the bounds.
fn random_feasible_at_zero(rng: &mut ChaCha8Rng, m: usize) -> Qp {
    let mut qp = random_qp(rng, 5, m, 0);
    for c in qp.cin.iter_mut() {
        *c = -rng.random_range(0.0..3.0);
    }
    for i in 0..5 {
        qp.lo[i] = qp.lo[i].min(-0.5);
        qp.hi[i] = qp.hi[i].max(0.5);
    }
    qp
}

/// Large QPs (above `WINDOW` rows): the hinted pricing returns the
/// reference rule's solution, with no hint, the reference's active rows or
/// rows far from them, feasible at `d = 0` or not, elastic or not.
#[test]
fn large_pricing_returns_the_reference_solution() {
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let mut feasible_cases = 0;
    for case in 0..40 {
        let m = [300, 1000, 3000][case % 3];
        let qp = if case % 2 == 0 {
            random_feasible_at_zero(&mut rng, m)
        } else {
            random_qp(&mut rng, 5, m, 0)
        };
        feasible_cases += usize::from(case % 2 == 0);
        for rho in [None, Some(50.0)] {
            let solve = |pricing: Pricing| {
                let mut out = QpSolution {
                    d: vec![0.0; 5],
                    lam_eq: Vec::new(),
                    lam_in: vec![0.0; m],
                };
                (solve_dense(&qp.data(), rho, pricing, &mut out), out)
            };
            let (st_ref, reference) = solve(Pricing::Reference);
            assert_eq!(st_ref, DenseStatus::Solved, "case {case} ρ {rho:?}");
            let active: Vec<usize> = (0..m).filter(|&k| reference.lam_in[k] > 0.0).collect();
            // A wrong hint (rows far from active) must not change the answer either.
            let wrong: Vec<usize> = (0..m).step_by(97).collect();
            for hint in [&[][..], &active, &wrong] {
                let (st, fast) = solve(Pricing::Large(hint));
                assert_eq!(st, DenseStatus::Solved, "case {case} ρ {rho:?}");
                let diff = max_diff(&fast.d, &reference.d);
                assert!(diff <= 1e-9, "case {case} ρ {rho:?}: |Δd| = {diff:e}");
                if rho.is_none() {
                    assert!(qp.kkt_error(&fast) <= 1e-7, "case {case}");
                }
            }
        }
    }
    assert!(feasible_cases >= 10);
}
