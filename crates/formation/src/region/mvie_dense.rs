//! The MVIE of [`super::mvie`] by a dense barrier method on the Cholesky
//! parameterisation, warm-started from a given ellipsoid (as FIRI does,
//! Wang et al. 2023), instead of a conic interior-point solve.
//!
//! Variables `x = (L, d)`: the `D(D+1)/2` entries of the lower-triangular
//! `L` and the centre `d`. With `sᵢ = bᵢ − aᵢᵀ d` and `uᵢ = Lᵀ aᵢ`, the row
//! `‖uᵢ‖ ≤ sᵢ` is a second-order cone with the self-concordant barrier
//! `−log(sᵢ² − ‖uᵢ‖²)` (parameter 2), and the objective `−Σⱼ log Lⱼⱼ` is
//! convex. The barrier method minimises
//!
//! ```text
//! φ_t(x) = −t Σⱼ log Lⱼⱼ − Σᵢ log(sᵢ² − ‖uᵢ‖²)
//! ```
//!
//! by damped Newton steps (backtracking into the domain, Armijo) for an
//! increasing `t`; after centring, `−Σ log Lⱼⱼ` is within `ν / t` of its
//! optimum (`ν = 2m`, Boyd & Vandenberghe §11.6), so the run stops at
//! `ν / t ≤ tol`: the log-volume is then optimal to `tol`. The first `t` is
//! the one for which the start is most nearly central (the least-squares
//! fit of `t ∇f₀ + ∇ψ = 0` in the barrier's Hessian norm), so a start near
//! the answer (the previous IRIS round's ellipsoid) needs few steps.
//!
//! With `gᵢ = sᵢ² − ‖uᵢ‖²`: `∂gᵢ/∂d = −2 sᵢ aᵢ`, `∂gᵢ/∂L_pk = −2 uᵢₖ aᵢₚ`,
//! `∂²gᵢ/∂d² = 2 aᵢaᵢᵀ`, `∂²gᵢ/∂L_pk ∂L_ql = −2 δ_kl aᵢₚ aᵢ_q`, and
//! `∇²(−log gᵢ) = ∇gᵢ∇gᵢᵀ / gᵢ² − ∇²gᵢ / gᵢ`.
//!
//! The caller works in shifted and scaled coordinates (`mvie.rs`) and falls
//! back to the conic solve when this returns `None` (no strictly feasible
//! start, a step or iteration budget exhausted, a non-finite value).
// `!(x > 0.0)` is deliberate: NaN must fail these checks; the dense linear
// algebra reads clearer with index loops.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use nalgebra::{SMatrix, SVector};

/// Largest number of variables (`D(D+1)/2 + D`, i.e. `D ≤ 4`).
const MAXV: usize = 14;
/// Newton decrement `λ²/2` at which a centring step ends.
const CENTRED: f64 = 1e-7;
/// Growth of `t` per outer iteration.
const MU: f64 = 40.0;
/// Newton steps in all (a well-posed MVIE needs 20–60).
const BUDGET: usize = 300;

type Vecv = [f64; MAXV];
type Matv = [[f64; MAXV]; MAXV];

/// Index of `L_ij` (`i ≥ j`) in `x`, as in `mvie.rs`.
fn lidx(i: usize, j: usize) -> usize {
    i * (i + 1) / 2 + j
}

/// The rows `aᵢᵀ x ≤ bᵢ` in the caller's (shifted, scaled) coordinates.
struct Problem<'a, const D: usize> {
    a: &'a [SVector<f64, D>],
    b: &'a [f64],
}

/// Barrier value, gradient and Hessian at one point (the objective part
/// separately, so that any `t` can be combined).
struct Eval {
    /// `−Σ log gᵢ`.
    psi: f64,
    /// `−Σ log Lⱼⱼ`.
    f0: f64,
    g_psi: Vecv,
    g_f0: Vecv,
    h_psi: Matv,
    /// Diagonal of `∇² f₀` (nonzero only at the `Lⱼⱼ`).
    h_f0: Vecv,
}

impl<const D: usize> Problem<'_, D> {
    const NL: usize = D * (D + 1) / 2;
    const NV: usize = D * (D + 1) / 2 + D;

    /// `(sᵢ, uᵢ)` of row `i` at `x`.
    fn row(&self, x: &Vecv, i: usize) -> (f64, SVector<f64, D>) {
        let a = &self.a[i];
        let mut s = self.b[i];
        for k in 0..D {
            s -= a[k] * x[Self::NL + k];
        }
        let mut u = SVector::<f64, D>::zeros();
        for k in 0..D {
            let mut v = 0.0;
            for p in k..D {
                v += x[lidx(p, k)] * a[p];
            }
            u[k] = v;
        }
        (s, u)
    }

    /// `φ_t(x)`, or `None` outside the domain (`Lⱼⱼ > 0`, `sᵢ > ‖uᵢ‖`).
    fn value(&self, x: &Vecv, t: f64) -> Option<f64> {
        let mut f = 0.0;
        for j in 0..D {
            let l = x[lidx(j, j)];
            if !(l > 0.0) {
                return None;
            }
            f -= t * l.ln();
        }
        for i in 0..self.a.len() {
            let (s, u) = self.row(x, i);
            let g = s * s - u.norm_squared();
            if !(s > 0.0 && g > 0.0) {
                return None;
            }
            f -= g.ln();
        }
        f.is_finite().then_some(f)
    }

    /// Derivatives at an interior `x` (`None` if it is not interior).
    fn eval(&self, x: &Vecv) -> Option<Eval> {
        let nv = Self::NV;
        let mut e = Eval {
            psi: 0.0,
            f0: 0.0,
            g_psi: [0.0; MAXV],
            g_f0: [0.0; MAXV],
            h_psi: [[0.0; MAXV]; MAXV],
            h_f0: [0.0; MAXV],
        };
        for j in 0..D {
            let k = lidx(j, j);
            let l = x[k];
            if !(l > 0.0) {
                return None;
            }
            e.f0 -= l.ln();
            e.g_f0[k] = -1.0 / l;
            e.h_f0[k] = 1.0 / (l * l);
        }
        let mut grad = [0.0; MAXV];
        for i in 0..self.a.len() {
            let a = &self.a[i];
            let (s, u) = self.row(x, i);
            let g = s * s - u.norm_squared();
            if !(s > 0.0 && g > 0.0) {
                return None;
            }
            e.psi -= g.ln();
            // ∇gᵢ
            for k in 0..D {
                for p in k..D {
                    grad[lidx(p, k)] = -2.0 * u[k] * a[p];
                }
                grad[Self::NL + k] = -2.0 * s * a[k];
            }
            let inv = 1.0 / g;
            let inv2 = inv * inv;
            for r in 0..nv {
                e.g_psi[r] -= grad[r] * inv;
                let gr = grad[r] * inv2;
                for c in 0..=r {
                    e.h_psi[r][c] += gr * grad[c];
                }
            }
            // − ∇²gᵢ / gᵢ
            for k in 0..D {
                for p in k..D {
                    for q in k..=p {
                        e.h_psi[lidx(p, k)][lidx(q, k)] += 2.0 * inv * a[p] * a[q];
                    }
                }
            }
            for p in 0..D {
                for q in 0..=p {
                    e.h_psi[Self::NL + p][Self::NL + q] -= 2.0 * inv * a[p] * a[q];
                }
            }
        }
        for r in 0..nv {
            for c in 0..r {
                e.h_psi[c][r] = e.h_psi[r][c];
            }
        }
        let finite = e.psi.is_finite()
            && e.g_psi[..nv].iter().all(|v| v.is_finite())
            && e.h_psi[..nv]
                .iter()
                .all(|r| r[..nv].iter().all(|v| v.is_finite()));
        finite.then_some(e)
    }
}

/// Solves `H z = r` for the symmetric positive definite `H` (`n × n`) by
/// Cholesky; `None` if `H` is not positive definite.
fn spd_solve(h: &Matv, r: &Vecv, n: usize) -> Option<Vecv> {
    let mut l = [[0.0; MAXV]; MAXV];
    for i in 0..n {
        for j in 0..=i {
            let mut v = h[i][j];
            for k in 0..j {
                v -= l[i][k] * l[j][k];
            }
            if i == j {
                if !(v > 0.0) || !v.is_finite() {
                    return None;
                }
                l[i][i] = v.sqrt();
            } else {
                l[i][j] = v / l[j][j];
            }
        }
    }
    let mut y = [0.0; MAXV];
    for i in 0..n {
        let mut v = r[i];
        for k in 0..i {
            v -= l[i][k] * y[k];
        }
        y[i] = v / l[i][i];
    }
    let mut z = [0.0; MAXV];
    for i in (0..n).rev() {
        let mut v = y[i];
        for k in i + 1..n {
            v -= l[k][i] * z[k];
        }
        z[i] = v / l[i][i];
    }
    Some(z)
}

/// The MVIE `(L, d)` of `{x : aᵢᵀ x ≤ bᵢ}` from the strictly interior start
/// `(l0, d0)` (see the module docs), with `−Σ log Lⱼⱼ` optimal to `tol`.
/// `None` when the start is not strictly inside or the method fails.
pub(crate) fn solve<const D: usize>(
    a: &[SVector<f64, D>],
    b: &[f64],
    l0: &SMatrix<f64, D, D>,
    d0: &SVector<f64, D>,
    tol: f64,
) -> Option<(SMatrix<f64, D, D>, SVector<f64, D>)> {
    let nv = Problem::<D>::NV;
    if nv > MAXV || a.is_empty() || a.len() != b.len() || !(tol > 0.0) {
        return None;
    }
    let p = Problem { a, b };
    let mut x = [0.0; MAXV];
    for i in 0..D {
        for j in 0..=i {
            x[lidx(i, j)] = l0[(i, j)];
        }
        x[Problem::<D>::NL + i] = d0[i];
    }
    let nu = 2.0 * a.len() as f64;
    let t_final = nu / tol;
    // The most nearly central t at the start.
    let e = p.eval(&x)?;
    let hinv_g0 = spd_solve(&e.h_psi, &e.g_f0, nv)?;
    let num: f64 = (0..nv).map(|k| hinv_g0[k] * e.g_psi[k]).sum();
    let den: f64 = (0..nv).map(|k| hinv_g0[k] * e.g_f0[k]).sum();
    let mut t = if den > 0.0 { -num / den } else { 1.0 };
    if !(t.is_finite() && t > 1.0) {
        t = 1.0;
    }
    t = t.min(t_final);
    let mut steps = 0;
    loop {
        // Centring at t.
        loop {
            if steps == BUDGET {
                return None;
            }
            steps += 1;
            let e = p.eval(&x)?;
            let mut h = e.h_psi;
            let mut g = [0.0; MAXV];
            for k in 0..nv {
                h[k][k] += t * e.h_f0[k];
                g[k] = -(e.g_psi[k] + t * e.g_f0[k]);
            }
            let dx = spd_solve(&h, &g, nv)?;
            // λ² = −∇φᵀ Δx = gᵀ dx (g = −∇φ).
            let lambda2: f64 = (0..nv).map(|k| g[k] * dx[k]).sum();
            if !lambda2.is_finite() {
                return None;
            }
            if lambda2 / 2.0 <= CENTRED {
                break;
            }
            let f = t * e.f0 + e.psi;
            let mut alpha = 1.0;
            loop {
                let mut xt = x;
                for k in 0..nv {
                    xt[k] += alpha * dx[k];
                }
                if let Some(ft) = p.value(&xt, t)
                    && ft <= f - 0.25 * alpha * lambda2
                {
                    x = xt;
                    break;
                }
                alpha *= 0.5;
                if alpha < 1e-12 {
                    // No decrease left at this t: centred to rounding.
                    break;
                }
            }
            if alpha < 1e-12 {
                break;
            }
        }
        if t >= t_final {
            break;
        }
        t = (t * MU).min(t_final);
    }
    let mut l = SMatrix::<f64, D, D>::zeros();
    let mut d = SVector::<f64, D>::zeros();
    for i in 0..D {
        for j in 0..=i {
            l[(i, j)] = x[lidx(i, j)];
        }
        d[i] = x[Problem::<D>::NL + i];
    }
    (l.iter().all(|v| v.is_finite()) && d.iter().all(|v| v.is_finite())).then_some((l, d))
}
