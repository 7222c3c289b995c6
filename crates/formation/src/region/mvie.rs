//! Maximum-volume inscribed ellipsoid (MVIE) of an H-polytope, the
//! ellipsoid step of IRIS (Deits & Tedrake 2014; thesis §3.5, DESIGN §5).
//!
//! With `E = {L u + d : ‖u‖ ≤ 1}`, `L` lower-triangular with positive
//! diagonal, `E ⊆ {x : aᵢᵀ x ≤ bᵢ}` ⇔ `‖Lᵀ aᵢ‖ ≤ bᵢ − aᵢᵀ d` (a second-order
//! cone in `(L, d)`) and `log vol E = const + Σⱼ log Lⱼⱼ`. So
//!
//! ```text
//! max Σⱼ tⱼ   s.t.  (bᵢ − aᵢᵀ d, Lᵀ aᵢ) ∈ SOC_{D+1}   for every facet i,
//!                   (tⱼ, 1, Lⱼⱼ) ∈ K_exp  (⇔ tⱼ ≤ log Lⱼⱼ)  for j < D,
//! ```
//!
//! which clarabel solves with its default features (no PSD cone). The
//! default [`MvieObjective::Barrier`] solves the same problem by a dense
//! Newton barrier method in `(L, d)` (`mvie_dense.rs`), warm-started from a
//! given ellipsoid ([`mvie_warm`]), with the conic solve as the fallback.
// `!(x > 0.0)` is deliberate: NaN must fail these checks.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use clarabel::solver::SolverStatus;
use clarabel::solver::SupportedConeT;
use clarabel::solver::SupportedConeT::{ExponentialConeT, NonnegativeConeT, SecondOrderConeT};
use nalgebra::{SMatrix, SVector};

use super::conic::{self, Accuracy, Triplets};
use super::mvie_dense;
use super::{Ellipsoid, Polytope, RegionError};

/// Settings of the MVIE solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MvieSettings {
    /// Relative and absolute duality-gap and feasibility tolerance of the
    /// interior-point solver (dimensionless, problem scaled to O(1)); for
    /// [`MvieObjective::Barrier`], the gap `ν / t` at which it stops (the
    /// log-volume is optimal to `tol`).
    pub tol: f64,
    /// Iteration limit of the interior-point solver.
    pub max_iter: u32,
    /// Cone form of the volume objective (same optimum).
    pub objective: MvieObjective,
}

/// How `max det L` is posed and solved; all have the same optimum, the
/// ellipsoid of maximum volume.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MvieObjective {
    /// clarabel: `max Σ log Lⱼⱼ` with one exponential cone per diagonal
    /// entry.
    LogDet,
    /// clarabel: `max (Π Lⱼⱼ)^{1/D}` with a tree of rotated second-order
    /// cones: only symmetric cones, fewer and cheaper interior-point
    /// iterations. The reference the barrier method is tested against, and
    /// its fallback.
    GeoMean,
    /// A dense Newton barrier method on `(L, d)` from a strictly interior
    /// start (`mvie_dense.rs`, FIRI's approach); [`MvieObjective::GeoMean`]
    /// when there is none or the method fails. Same volume within 1e-6
    /// (tests), 2.5× faster IRIS (BENCHMARKS.md). The default since
    /// 2026-12-23: before, its last-digit differences sent the knife-edge
    /// corridor-rotate flight without the separation filter the other way
    /// round and two UAVs touched; the flights of `configs/` (that one as
    /// the thesis's planner, `corridor_forces_rotation`) now fly with
    /// either.
    #[default]
    Barrier,
}

impl Default for MvieSettings {
    fn default() -> Self {
        Self {
            tol: 1e-7,
            max_iter: 60,
            objective: MvieObjective::default(),
        }
    }
}

impl MvieSettings {
    /// Checks `0 < tol < 1` and `max_iter ≥ 1`.
    pub fn validate(&self) -> Result<(), RegionError> {
        if !(self.tol > 0.0 && self.tol < 1.0) {
            return Err(RegionError::InvalidSettings("mvie tol must be in (0, 1)"));
        }
        if self.max_iter == 0 {
            return Err(RegionError::InvalidSettings("mvie max_iter must be ≥ 1"));
        }
        Ok(())
    }
}

/// Appends `(tⱼ, 1, Lⱼⱼ) ∈ K_exp` (`tⱼ ≤ log Lⱼⱼ`) with `t` after `d`, and
/// the epigraph variable `τ ≤ Σ tⱼ` placed at index `nl + D` so that the
/// objective is `max τ`. Returns the number of variables.
fn log_det_rows<const D: usize>(
    nl: usize,
    at: &mut Triplets,
    bv: &mut Vec<f64>,
    cones: &mut Vec<SupportedConeT<f64>>,
) -> usize {
    let tau = nl + D;
    let t0 = tau + 1;
    // τ − Σ tⱼ ≤ 0
    let r = bv.len();
    at.push(r, tau, 1.0);
    for j in 0..D {
        at.push(r, t0 + j, -1.0);
    }
    bv.push(0.0);
    cones.push(NonnegativeConeT(1));
    for j in 0..D {
        let e = bv.len();
        at.push(e, t0 + j, -1.0);
        at.push(e + 2, lidx(j, j), -1.0);
        bv.extend([0.0, 1.0, 0.0]);
        cones.push(ExponentialConeT());
    }
    t0 + D
}

/// Appends `τ ≤ (Πⱼ Lⱼⱼ)^{1/D}` as a binary tree of rotated cones
/// `y² ≤ u·v` ⇔ `‖(2y, u − v)‖ ≤ u + v` over `K = 2^⌈log₂ D⌉` leaves
/// (`L₁₁ … L_DD` padded with copies of `τ`: `τ^K ≤ Π Lⱼⱼ · τ^{K−D}`), with
/// `τ` at index `nl + D`. Maximizing the geometric mean maximizes `det L`.
/// Returns the number of variables.
fn geo_mean_rows<const D: usize>(
    nl: usize,
    at: &mut Triplets,
    bv: &mut Vec<f64>,
    cones: &mut Vec<SupportedConeT<f64>>,
) -> usize {
    let tau = nl + D;
    let mut next = tau + 1;
    let mut level: Vec<usize> = (0..D).map(|j| lidx(j, j)).collect();
    if D == 1 {
        // τ ≤ L₁₁
        let r = bv.len();
        at.push(r, tau, 1.0);
        at.push(r, lidx(0, 0), -1.0);
        bv.push(0.0);
        cones.push(NonnegativeConeT(1));
        return next;
    }
    let k = D.next_power_of_two();
    level.resize(k, tau);
    while level.len() > 1 {
        let root = level.len() == 2;
        let mut up = Vec::with_capacity(level.len() / 2);
        for pair in level.chunks(2) {
            let y = if root {
                tau
            } else {
                next += 1;
                next - 1
            };
            let (u, v) = (pair[0], pair[1]);
            let r = bv.len();
            // s = (u + v, 2y, u − v) ∈ SOC₃, A x + s = 0
            at.push(r, u, -1.0);
            at.push(r, v, -1.0);
            at.push(r + 1, y, -2.0);
            at.push(r + 2, u, -1.0);
            at.push(r + 2, v, 1.0);
            bv.extend([0.0, 0.0, 0.0]);
            cones.push(SecondOrderConeT(3));
            up.push(y);
        }
        level = up;
    }
    next
}

/// Index of `Lᵢⱼ` (`i ≥ j`) in the variable vector.
fn lidx(i: usize, j: usize) -> usize {
    i * (i + 1) / 2 + j
}

/// The MVIE of `p` (see the module docs). The returned ellipsoid is
/// shrunk, if needed, by the exact factor that makes `‖Lᵀ aᵢ‖ ≤ bᵢ − aᵢᵀ d`
/// hold for every row, so it lies inside `p` whatever the solver tolerance.
///
/// Errors: [`RegionError::Unbounded`] for no rows or an unbounded `p`,
/// [`RegionError::EmptyPolytope`] for an empty or flat `p`,
/// [`RegionError::NonFinite`] for NaN/∞ rows.
pub fn mvie<const D: usize>(
    p: &Polytope<D>,
    settings: &MvieSettings,
) -> Result<Ellipsoid<D>, RegionError> {
    mvie_from(p, &SVector::zeros(), settings)
}

/// [`mvie`] with the problem expressed around `origin` (any point near the
/// region, e.g. the previous ellipsoid centre) and scaled by the mean facet
/// distance from it, which keeps the conic program well conditioned far
/// from the world origin.
pub fn mvie_from<const D: usize>(
    p: &Polytope<D>,
    origin: &SVector<f64, D>,
    settings: &MvieSettings,
) -> Result<Ellipsoid<D>, RegionError> {
    mvie_started(p, origin, None, settings)
}

/// [`mvie`] warm-started from `warm` (e.g. the previous IRIS round's
/// ellipsoid): the barrier method starts from `warm` shrunk about its
/// centre until it is strictly inside `p` (the problem is expressed around
/// that centre). The same ellipsoid as [`mvie`], to the solver tolerance.
pub fn mvie_warm<const D: usize>(
    p: &Polytope<D>,
    warm: &Ellipsoid<D>,
    settings: &MvieSettings,
) -> Result<Ellipsoid<D>, RegionError> {
    mvie_started(p, &warm.center, Some(&warm.l), settings)
}

/// The MVIE around `origin`; the barrier method starts from `(l, origin)`
/// shrunk into `p`, or (no `l`) from the largest ball around `origin`
/// shrunk by half.
fn mvie_started<const D: usize>(
    p: &Polytope<D>,
    origin: &SVector<f64, D>,
    warm_l: Option<&SMatrix<f64, D, D>>,
    settings: &MvieSettings,
) -> Result<Ellipsoid<D>, RegionError> {
    settings.validate()?;
    if p.a.len() != p.b.len() {
        return Err(RegionError::NonFinite("polytope a and b lengths differ"));
    }
    if p.is_empty() {
        return Err(RegionError::Unbounded);
    }
    if !origin.iter().all(|v| v.is_finite())
        || !p.b.iter().all(|v| v.is_finite())
        || !p.a.iter().all(|a| a.iter().all(|v| v.is_finite()))
    {
        return Err(RegionError::NonFinite("polytope row or origin"));
    }
    // Shifted offsets b'ᵢ = bᵢ − aᵢᵀ c, scale σ = mean |b'ᵢ|.
    let shifted: Vec<f64> =
        p.a.iter()
            .zip(&p.b)
            .map(|(a, b)| b - a.dot(origin))
            .collect();
    let mut scale = shifted.iter().map(|v| v.abs()).sum::<f64>() / shifted.len() as f64;
    if !(scale > 1e-12) {
        scale = 1.0;
    }
    if settings.objective == MvieObjective::Barrier
        && let Some(e) = barrier(p, origin, warm_l, settings)
    {
        return Ok(e);
    }

    let nl = D * (D + 1) / 2;
    let m = p.len();
    let mut at = Triplets::default();
    let mut bv = vec![0.0; m * (D + 1)];
    let mut cones = Vec::with_capacity(m + D);
    for (f, a) in p.a.iter().enumerate() {
        let r0 = f * (D + 1);
        // s₀ = b'ᵢ/σ − aᵢᵀ d
        for k in 0..D {
            at.push(r0, nl + k, a[k]);
        }
        bv[r0] = shifted[f] / scale;
        // s₁₊ₖ = (Lᵀ aᵢ)ₖ = Σ_{i ≥ k} L_{ik} a_i
        for k in 0..D {
            for i in k..D {
                at.push(r0 + 1 + k, lidx(i, k), -a[i]);
            }
        }
        cones.push(SecondOrderConeT(D + 1));
    }
    let n = match settings.objective {
        MvieObjective::LogDet => log_det_rows::<D>(nl, &mut at, &mut bv, &mut cones),
        MvieObjective::GeoMean | MvieObjective::Barrier => {
            geo_mean_rows::<D>(nl, &mut at, &mut bv, &mut cones)
        }
    };
    let mut q = vec![0.0; n];
    q[nl + D] = -1.0;
    let acc = Accuracy {
        tol: settings.tol,
        max_iter: settings.max_iter,
        equilibrate: false,
    };
    let sol = conic::solve(n, Triplets::default(), &q, at, &bv, &cones, acc)?;
    match sol.status {
        SolverStatus::Solved
        | SolverStatus::AlmostSolved
        | SolverStatus::MaxIterations
        | SolverStatus::InsufficientProgress => {}
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            return Err(RegionError::EmptyPolytope);
        }
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
            return Err(RegionError::Unbounded);
        }
        s => return Err(RegionError::Solver(format!("{s:?}"))),
    }
    let x = &sol.x;
    // The log objective grows slowly, so an open polytope may come back
    // "solved" with a diverging factor: in units of the mean facet distance
    // no bounded polytope has an axis beyond 1e6.
    if x[..nl + D].iter().any(|v| !(v.abs() < 1e6)) {
        return Err(RegionError::Unbounded);
    }
    let mut l = SMatrix::<f64, D, D>::zeros();
    for i in 0..D {
        for j in 0..=i {
            l[(i, j)] = x[lidx(i, j)] * scale;
        }
    }
    let center = origin + SVector::<f64, D>::from_fn(|k, _| x[nl + k] * scale);
    let mut e = Ellipsoid { center, l };
    fit_inside(&mut e, p)?;
    if matches!(
        sol.status,
        SolverStatus::MaxIterations | SolverStatus::InsufficientProgress
    ) && !(e.volume() > 0.0)
    {
        return Err(RegionError::Solver(format!("{:?}", sol.status)));
    }
    Ok(e)
}

/// The barrier method (`mvie_dense.rs`) in the coordinates of the conic
/// solve (`x' = (x − origin) / σ`, `σ` the mean facet distance from
/// `origin`), from `warm_l` or a ball around `origin`, shrunk to 0.9 of the
/// largest factor that keeps it inside `p` (0.5 for the ball). `None` when
/// `origin` is not strictly inside, the method fails, or its answer does
/// not fit.
fn barrier<const D: usize>(
    p: &Polytope<D>,
    origin: &SVector<f64, D>,
    warm_l: Option<&SMatrix<f64, D, D>>,
    settings: &MvieSettings,
) -> Option<Ellipsoid<D>> {
    let shifted: Vec<f64> =
        p.a.iter()
            .zip(&p.b)
            .map(|(a, b)| b - a.dot(origin))
            .collect();
    let scale = shifted.iter().map(|v| v.abs()).sum::<f64>() / shifted.len() as f64;
    if !(scale > 1e-12) {
        return None;
    }
    let b: Vec<f64> = shifted.iter().map(|v| v / scale).collect();
    if b.iter().any(|v| !(*v > 0.0)) {
        return None;
    }
    let l0 = match warm_l {
        Some(l) if (0..D).all(|j| l[(j, j)] > 0.0) => l / scale,
        _ => {
            let r =
                p.a.iter()
                    .zip(&b)
                    .map(|(a, b)| b / a.norm())
                    .fold(f64::INFINITY, f64::min);
            SMatrix::<f64, D, D>::identity() * r
        }
    };
    // Largest factor κ with κ ‖l0ᵀ aᵢ‖ ≤ b'ᵢ.
    let kappa =
        p.a.iter()
            .zip(&b)
            .map(|(a, b)| b / (l0.transpose() * a).norm())
            .fold(f64::INFINITY, f64::min);
    if !(kappa > 0.0) {
        return None;
    }
    let l0 = l0 * (0.9 * kappa).min(if warm_l.is_some() { 0.9 } else { 0.5 });
    let (l, d) = mvie_dense::solve(&p.a, &b, &l0, &SVector::zeros(), settings.tol)?;
    // An open polytope lets the factor diverge (as in the conic path).
    if l.iter().chain(d.iter()).any(|v| !(v.abs() < 1e6)) {
        return None;
    }
    let mut e = Ellipsoid {
        center: origin + d * scale,
        l: l * scale,
    };
    fit_inside(&mut e, p).ok()?;
    (e.volume() > 0.0).then_some(e)
}

/// Scales `L` by `s = min(1, minᵢ (bᵢ − aᵢᵀ d) / ‖Lᵀ aᵢ‖)` so that the
/// ellipsoid satisfies every row exactly; fails if the centre is outside or
/// the factor is degenerate.
pub(crate) fn fit_inside<const D: usize>(
    e: &mut Ellipsoid<D>,
    p: &Polytope<D>,
) -> Result<(), RegionError> {
    if !e.center.iter().all(|v| v.is_finite()) || !e.l.iter().all(|v| v.is_finite()) {
        return Err(RegionError::Solver("non-finite solution".into()));
    }
    // Enforce the representation: positive diagonal.
    for j in 0..D {
        if !(e.l[(j, j)] > 0.0) {
            return Err(RegionError::EmptyPolytope);
        }
    }
    let mut s: f64 = 1.0;
    for (a, b) in p.a.iter().zip(&p.b) {
        let room = b - a.dot(&e.center);
        if !(room > 0.0) {
            return Err(RegionError::EmptyPolytope);
        }
        let reach = (e.l.transpose() * a).norm();
        if reach > room {
            s = s.min(room / reach);
        }
    }
    if s < 1.0 {
        // a hair more than needed, against rounding in the check above
        e.l *= s * (1.0 - 1e-12);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector3};
    use std::f64::consts::PI;

    fn both() -> [MvieSettings; 3] {
        [
            MvieObjective::LogDet,
            MvieObjective::GeoMean,
            MvieObjective::Barrier,
        ]
        .map(|objective| MvieSettings {
            objective,
            ..MvieSettings::default()
        })
    }

    /// A random bounded 3-D polytope: `m` tangent planes of random
    /// ellipsoid-ish shape around a random centre far from the origin, and
    /// a box that keeps it bounded.
    fn random_polytope(rng: &mut rand_chacha::ChaCha8Rng, m: usize) -> Polytope<3> {
        use rand::Rng;
        let c = Vector3::new(
            rng.random_range(-50.0..50.0),
            rng.random_range(-50.0..50.0),
            rng.random_range(0.0..10.0),
        );
        let size = Vector3::new(
            rng.random_range(0.5..4.0),
            rng.random_range(0.5..4.0),
            rng.random_range(0.3..2.0),
        );
        let mut p = Polytope::from_box(&(c - size * 1.5), &(c + size * 1.5));
        while p.len() < m {
            let a = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if a.norm() > 0.1 {
                let a = a.normalize();
                let reach = a.component_mul(&size).norm();
                p.push(a, a.dot(&c) + reach * rng.random_range(0.6..1.2));
            }
        }
        p
    }

    /// The barrier method (default tolerance) answers, with no fallback,
    /// with clarabel's volume (both cone forms, solved to 1e-10) within
    /// 1e-6 relative, cold from the MVIE's centre and warm from a shrunk,
    /// shifted guess.
    #[test]
    fn barrier_matches_clarabel_on_random_polytopes() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let settings = MvieSettings::default();
        for case in 0..60 {
            let m = [8, 16, 30, 60][case % 4];
            let p = random_polytope(&mut rng, m);
            // clarabel at its default 1e-7 leaves the volume 1e-6 apart
            // between the cone forms: the reference is solved tighter.
            let tight = |objective| MvieSettings {
                objective,
                tol: 1e-10,
                max_iter: 200,
            };
            let conic: Vec<f64> = [MvieObjective::GeoMean, MvieObjective::LogDet]
                .map(|objective| mvie(&p, &tight(objective)).unwrap().volume())
                .to_vec();
            let reference = conic[0];
            assert!(
                ((conic[1] - reference) / reference).abs() <= 1e-6,
                "case {case}: the cone forms differ: {conic:?}"
            );
            let r = mvie(&p, &tight(MvieObjective::GeoMean)).unwrap();
            let cold = barrier(&p, &r.center, None, &settings).expect("barrier, cold");
            let guess = Ellipsoid {
                center: r.center + r.l * Vector3::new(0.3, -0.2, 0.1),
                l: r.l * rng.random_range(0.2..0.6),
            };
            let warm = barrier(&p, &guess.center, Some(&guess.l), &settings).expect("warm");
            for (what, e) in [("cold", &cold), ("warm", &warm)] {
                let rel = (e.volume() - reference) / reference;
                assert!(rel.abs() <= 1e-6, "case {case} ({m} rows) {what}: {rel:e}");
                assert!((e.center - r.center).norm() <= 1e-3 * r.l.norm());
                assert!(
                    p.a.iter()
                        .zip(&p.b)
                        .all(|(a, b)| { (e.l.transpose() * a).norm() <= b - a.dot(&e.center) })
                );
            }
        }
    }

    #[test]
    fn unit_square_is_unit_disc() {
        let p = Polytope::from_box(&Vector2::new(-1.0, -1.0), &Vector2::new(1.0, 1.0));
        for s in both() {
            let e = mvie(&p, &s).unwrap();
            assert!((e.volume() - PI).abs() / PI < 1e-4, "{}", e.volume());
            assert!(e.center.norm() < 1e-4);
        }
    }

    #[test]
    fn one_dimensional_interval() {
        let p = Polytope::from_box(&SVector::<f64, 1>::new(2.0), &SVector::<f64, 1>::new(5.0));
        for s in both() {
            let e = mvie(&p, &s).unwrap();
            assert!((e.volume() - 3.0).abs() < 1e-5 && (e.center[0] - 3.5).abs() < 1e-5);
        }
    }

    #[test]
    fn four_dimensional_box() {
        let hi = SVector::<f64, 4>::new(1.0, 2.0, 0.5, 3.0);
        let p = Polytope::from_box(&(-hi), &hi);
        for s in both() {
            let e = mvie(&p, &s).unwrap();
            let want = PI * PI / 2.0 * hi.product();
            assert!(
                (e.volume() - want).abs() / want < 1e-4,
                "{} vs {want}",
                e.volume()
            );
        }
    }

    #[test]
    fn box_3d_gives_half_sides() {
        let lo = Vector3::new(1.0, -2.0, 10.0);
        let hi = Vector3::new(3.0, 4.0, 11.0);
        let p = Polytope::from_box(&lo, &hi);
        for s in both() {
            let e = mvie(&p, &s).unwrap();
            let half = (hi - lo) / 2.0;
            // shape matrix L Lᵀ = diag(half²)
            let m = e.l * e.l.transpose();
            for i in 0..3 {
                for j in 0..3 {
                    let want = if i == j { half[i] * half[i] } else { 0.0 };
                    assert!(
                        (m[(i, j)] - want).abs() < 1e-4 * half.max() * half.max(),
                        "{m}"
                    );
                }
            }
            assert!((e.center - (hi + lo) / 2.0).norm() < 1e-4);
            let want = 4.0 / 3.0 * PI * half.product();
            assert!((e.volume() - want).abs() / want < 1e-4);
        }
    }

    #[test]
    fn triangle_steiner_inellipse() {
        // Max inscribed ellipse of a triangle (Steiner inellipse): area π/(3√3)·area,
        // centred at the centroid.
        let v = [
            Vector2::new(0.0, 0.0),
            Vector2::new(4.0, 0.0),
            Vector2::new(1.0, 3.0),
        ];
        let mut p = Polytope::new();
        for k in 0..3 {
            let (u, w) = (v[k], v[(k + 1) % 3]);
            let edge = w - u;
            let mut n = Vector2::new(edge.y, -edge.x);
            let third = v[(k + 2) % 3];
            if n.dot(&(third - u)) > 0.0 {
                n = -n;
            }
            p.push(n, n.dot(&u));
        }
        for s in both() {
            let e = mvie(&p, &s).unwrap();
            let area = 0.5 * 4.0 * 3.0;
            let want = PI / (3.0 * 3f64.sqrt()) * area;
            assert!(
                (e.volume() - want).abs() / want < 1e-4,
                "{} vs {want}",
                e.volume()
            );
            let centroid = (v[0] + v[1] + v[2]) / 3.0;
            assert!((e.center - centroid).norm() < 1e-3);
        }
    }

    #[test]
    fn rejects_bad_input() {
        for s in both() {
            assert_eq!(mvie(&Polytope::<2>::new(), &s), Err(RegionError::Unbounded));
            let mut half = Polytope::<2>::new();
            half.push(Vector2::new(1.0, 0.0), 1.0);
            half.push(Vector2::new(-1.0, 0.0), 1.0);
            assert_eq!(mvie(&half, &s), Err(RegionError::Unbounded));
            let mut empty = Polytope::from_box(&Vector2::new(0.0, 0.0), &Vector2::new(1.0, 1.0));
            empty.push(Vector2::new(1.0, 0.0), -1.0);
            assert_eq!(mvie(&empty, &s), Err(RegionError::EmptyPolytope));
            let mut nan = Polytope::from_box(&Vector2::new(0.0, 0.0), &Vector2::new(1.0, 1.0));
            nan.b[0] = f64::NAN;
            assert!(matches!(mvie(&nan, &s), Err(RegionError::NonFinite(_))));
            let bad = MvieSettings { tol: 0.0, ..s };
            assert!(matches!(
                mvie(&Polytope::<2>::new(), &bad),
                Err(RegionError::InvalidSettings(_))
            ));
        }
    }
}
