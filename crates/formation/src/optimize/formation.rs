//! Entry points of §3.6: the formation of one shape (eq. 3-13 … 3-17) and
//! the choice among candidate shapes with the switching cost (eq. 3-18,
//! §3.6.4).
//!
//! A nominal formation `(X_G, s_pref, θ_pref)` that fits is returned as is
//! (`J = 0` is the global minimum of `J ≥ 0`). Otherwise one call runs
//! [`Sqp`] from the nominal start and, because the rotation problem has two
//! mirror local optima `±θ` (and `θ = θ_pref` is a stationary point of a
//! symmetric shape), from the seed `θ = ∓θ_max / 2` on the side the nominal
//! run did not reach, or from both seeds `±θ_max / 2` when it kept `θ_pref`. If no start reaches a feasible point, a phase 1 decides
//! feasibility: the shape fits at some size iff it fits at `s_lower`
//! (the offsets have zero mean, so `hⱼ(θ) = maxᵢ aⱼᵀuᵢ(θ) ≥ 0` and shrinking
//! never hurts), i.e. iff `maxθ t*(θ) ≥ 0` with the Chebyshev-type LP
//!
//! ```text
//! t*(θ) = max_{c,t} t   s.t.   aⱼᵀ c + t ≤ bⱼ − shrink − s_lower hⱼ(θ)  ∀j
//! ```
//!
//! `t*` is `L`-Lipschitz in `θ` with `L = s_lower maxᵢ |aᵢ|`, so a grid over
//! `[−θ_max, θ_max]` refined by branch and bound either finds a feasible
//! point or certifies infeasibility. Every returned solution is checked:
//! its vertices (as placed by [`Frame::place`](crate::shape::Frame::place))
//! violate no shrunk region row by more than `1e-8`.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::input::{FormationInput, OptimizeError, ROTATION_KEEP};
use super::problem::{Geometry, ReducedProblem, VertexProblem};
use super::sqp::{Sqp, SqpError, SqpSettings, SqpStatus};
use crate::shape::ShapeKind;

/// Largest row violation of an accepted solution, m (the guarantee to the
/// caller is `1e-7`; this leaves a margin).
const ACCEPT: f64 = 1e-8;

/// Inequality rows (`n · m`) from which [`too_long`] runs before the SQP
/// rather than only before phase 1: its two LPs cost about as much as one
/// QP subproblem of this size.
const CERTIFY_FIRST: usize = 1024;

/// Margin (m) of [`too_long`] over the interior-point accuracy of its LPs
/// and the `ACCEPT` violations a feasible point may have on either side.
const TOO_LONG_MARGIN: f64 = 1e-6;

/// Distance (m, rad, per coordinate) at which a multi-start run is taken to
/// have joined the basin of an optimum already found.
const JOIN: f64 = 1e-3;

/// Which [`NlpProblem`](super::NlpProblem) the solver works on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Formulation {
    /// Five variables `(c, s, θ)`, vertices eliminated (the fast path).
    Reduced,
    /// The thesis's `3n + 5` variables with `3n` shape equalities.
    Vertices,
}

/// Distance (m) within which a region row counts as active at a solution
/// ([`WarmStart`]).
const WARM_ACTIVE: f64 = 1e-6;

/// Smallest cosine between a remembered and a current region normal for the
/// current row to be hinted ([`WarmStart`]).
const WARM_MATCH: f64 = 0.999;

/// The active rows of a previous solution, to warm-start the next
/// optimization of the same shape ([`optimize_candidates_warm`]): each
/// `(vertex, normal)` is matched to the current region row whose normal is
/// closest (cosine ≥ 0.999), and that vertex's row is tried first by the
/// first QP subproblem of every SQP run. A warm start changes the order in
/// which the dense QP solver adds rows, not the solution of any QP; it is
/// derived from the solution alone (the same on every agent that agreed on
/// it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WarmStart {
    /// Shape the rows refer to.
    pub kind: ShapeKind,
    /// `(vertex index, outward unit normal)` of the active rows.
    pub rows: Vec<(usize, Vector3<f64>)>,
}

impl WarmStart {
    /// The active rows of `(c, s, θ)` in `geo` (within [`WARM_ACTIVE`]).
    fn at(geo: &Geometry, kind: ShapeKind, c: &Vector3<f64>, s: f64, theta: f64) -> Self {
        let mut rows = Vec::new();
        for (i, v) in geo.offsets.iter().enumerate() {
            let x = geo.frame.place(c, s, theta, v);
            for r in &geo.rows {
                if r.a.dot(&x) - r.rhs >= -WARM_ACTIVE {
                    rows.push((i, r.a));
                }
            }
        }
        Self { kind, rows }
    }

    /// Reduced-problem row indices (`i · m + j`) of the remembered rows in
    /// `geo`, in the order remembered.
    fn hint(&self, geo: &Geometry) -> Vec<usize> {
        let m = geo.rows.len();
        let n = geo.offsets.len();
        self.rows
            .iter()
            .filter(|(i, _)| *i < n)
            .filter_map(|(i, a)| {
                let (j, cos) = geo
                    .rows
                    .iter()
                    .enumerate()
                    .map(|(j, r)| (j, r.a.dot(a)))
                    .max_by(|x, y| x.1.total_cmp(&y.1).then(y.0.cmp(&x.0)))?;
                (cos >= WARM_MATCH).then_some(i * m + j)
            })
            .collect()
    }
}

/// The optimized formation (§3.6).
#[derive(Clone, Debug, PartialEq)]
pub struct FormationSolution {
    /// Shape family.
    pub kind: ShapeKind,
    /// Formation centre `X_c`, m.
    pub center: Vector3<f64>,
    /// Size `s`, m.
    pub size: f64,
    /// Rotation `θ` about the forward axis, rad.
    pub rotation: f64,
    /// Total cost `J` of eq. (3-14), including `J_sw`.
    pub cost: f64,
    /// Target positions `xᵢ = c + s uᵢ(θ)`, one per robot.
    pub vertices: Vec<Vector3<f64>>,
    /// True when SQP converged to a KKT point; false when the returned
    /// (feasible) point is the best of non-converged runs or of phase 1.
    pub converged: bool,
    /// The active rows of this solution, for the next step.
    pub warm: WarmStart,
}

/// A feasible point `(c, s, θ)` with its cost `J` (without `J_sw`).
#[derive(Clone, Copy, Debug)]
struct Candidate {
    c: Vector3<f64>,
    s: f64,
    theta: f64,
    j: f64,
    converged: bool,
}

/// `a` strictly better than `b`: lower cost; on a tie (within `1e-9` relative)
/// smaller `|θ|`, then positive `θ`. When the two lie on either side of
/// `θ_pref` and `side` (the previous rotation minus `θ_pref`) is not 0, the
/// one on the previous side wins unless the other is cheaper by
/// [`ROTATION_KEEP`] of its cost.
fn better(a: &Candidate, b: &Candidate, theta_pref: f64, side: f64) -> bool {
    let (sa, sb) = (a.theta - theta_pref, b.theta - theta_pref);
    if side != 0.0 && sa.abs() > 1e-6 && sb.abs() > 1e-6 && (sa > 0.0) != (sb > 0.0) {
        let keep = ROTATION_KEEP * a.j.abs().max(b.j.abs()) + 1e-9;
        return if (sa > 0.0) == (side > 0.0) {
            a.j <= b.j + keep
        } else {
            a.j < b.j - keep
        };
    }
    let tol = 1e-10 + 1e-9 * b.j.abs();
    if a.j < b.j - tol {
        return true;
    }
    if a.j > b.j + tol {
        return false;
    }
    let (ta, tb) = (a.theta.abs(), b.theta.abs());
    if ta < tb - 1e-9 {
        return true;
    }
    if ta > tb + 1e-9 {
        return false;
    }
    a.theta > b.theta
}

/// The formation problem in the chosen formulation.
enum Problem {
    Reduced(ReducedProblem),
    Vertices(VertexProblem),
}

impl Problem {
    fn geo(&self) -> &Geometry {
        match self {
            Problem::Reduced(p) => &p.geo,
            Problem::Vertices(p) => &p.geo,
        }
    }

    /// SQP from `(c, s, θ)`; returns the last iterate and whether it
    /// converged. With `known`, the run stops (not converged) as soon as its
    /// `(c, s, θ)` comes within `JOIN` of that converged optimum in every
    /// coordinate: it has joined that optimum's basin.
    fn run(
        &self,
        sqp: &Sqp,
        start: (&Vector3<f64>, f64, f64),
        known: Option<&Candidate>,
        hint: &[usize],
    ) -> Result<(Vector3<f64>, f64, f64, bool), SqpError> {
        let joined = |(c, s, t): (Vector3<f64>, f64, f64)| {
            known.is_some_and(|k| {
                k.converged
                    && (c - k.c).amax() <= JOIN
                    && (s - k.s).abs() <= JOIN
                    && (t - k.theta).abs() <= JOIN
            })
        };
        let (c, s, theta) = start;
        let (x, r) = match self {
            Problem::Reduced(p) => {
                let x0 = [c.x, c.y, c.z, s, theta];
                let r = sqp.solve_hinted(p, &x0, hint, &mut |x| joined(p.unpack(x)))?;
                (p.unpack(&r.x), r)
            }
            Problem::Vertices(p) => {
                let x0 = p.pack(c, s, theta);
                let r = sqp.solve_hinted(p, &x0, hint, &mut |x| joined(p.unpack(x)))?;
                (p.unpack(&r.x), r)
            }
        };
        Ok((x.0, x.1, x.2, r.status == SqpStatus::Converged))
    }
}

/// Keeps `(c, s, θ)` if its placed vertices are feasible; otherwise tries
/// the fixed-`θ` polish, which is a convex QP in `(c, s)`.
fn accept(
    geo: &Geometry,
    c: Vector3<f64>,
    s: f64,
    theta: f64,
    converged: bool,
) -> Option<Candidate> {
    let finite = c.iter().all(|v| v.is_finite()) && s.is_finite() && theta.is_finite();
    if finite && geo.max_violation(&c, s, theta) <= ACCEPT {
        return Some(Candidate {
            c,
            s,
            theta,
            j: geo.cost(&c, s, theta),
            converged,
        });
    }
    let theta = if theta.is_finite() {
        theta.clamp(-geo.theta_max, geo.theta_max)
    } else {
        geo.theta_pref
    };
    let (c, s) = polish(geo, theta)?;
    (geo.max_violation(&c, s, theta) <= ACCEPT).then(|| Candidate {
        c,
        s,
        theta,
        j: geo.cost(&c, s, theta),
        converged: false,
    })
}

/// Interior-point QPs leave a variable whose bound is active with a zero
/// multiplier (e.g. `s = s_pref` when `∂J/∂s = 0`) a few `1e-6` inside the
/// bound. Moves `s` and `θ` onto a bound or preferred value within `1e-5`
/// when that stays feasible and does not raise `J`.
fn snap(geo: &Geometry, cand: Candidate) -> Candidate {
    let near = |v: f64, targets: &[f64]| {
        targets
            .iter()
            .copied()
            .find(|t| (v - t).abs() <= 1e-5)
            .unwrap_or(v)
    };
    let s = near(cand.s, &[geo.s_pref, geo.s_lower]);
    let theta = near(cand.theta, &[geo.theta_pref, geo.theta_max, -geo.theta_max]);
    if s == cand.s && theta == cand.theta {
        return cand;
    }
    let j = geo.cost(&cand.c, s, theta);
    if j <= cand.j && geo.max_violation(&cand.c, s, theta) <= ACCEPT {
        Candidate {
            s,
            theta,
            j,
            ..cand
        }
    } else {
        cand
    }
}

/// Optimal formation of one shape (eq. 3-13 … 3-18) with the reduced
/// five-variable problem. See [`optimize_formation_in`].
pub fn optimize_formation(
    input: &FormationInput,
    settings: &SqpSettings,
) -> Result<FormationSolution, OptimizeError> {
    optimize_formation_in(input, settings, Formulation::Reduced)
}

/// Optimal formation of one shape in the chosen [`Formulation`]: multi-start
/// SQP (nominal, then mirror seeds `θ = ±θ_max/2`, see the module docs), phase 1 when no start is feasible,
/// best feasible point by [`better`]'s order. `cost` includes `J_sw`
/// (eq. 3-18). Deterministic: the same input gives bit-identical output.
///
/// Errors: [`OptimizeError::InvalidInput`], [`OptimizeError::Sqp`] for bad
/// settings, [`OptimizeError::Infeasible`] when the shape does not fit at
/// `s_lower` for any `|θ| ≤ θ_max`.
pub fn optimize_formation_in(
    input: &FormationInput,
    settings: &SqpSettings,
    formulation: Formulation,
) -> Result<FormationSolution, OptimizeError> {
    optimize(input, settings, formulation, None, Path::Fast)
}

/// Which code path [`optimize`] takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Path {
    /// The infeasibility certificate and the large-QP pricing.
    Fast,
    /// Without either, as before them: the reference of the tests.
    #[cfg_attr(not(test), allow(dead_code))]
    Reference,
}

/// [`optimize_formation_in`] with an optional warm start, on `path`.
fn optimize(
    input: &FormationInput,
    settings: &SqpSettings,
    formulation: Formulation,
    warm: Option<&WarmStart>,
    path: Path,
) -> Result<FormationSolution, OptimizeError> {
    let sqp = Sqp::new(settings.clone())?;
    #[cfg(test)]
    let sqp = if path == Path::Reference {
        sqp.reference()
    } else {
        sqp
    };
    let fast = path == Path::Fast;
    let problem = match formulation {
        Formulation::Reduced => Problem::Reduced(ReducedProblem::new(input)?),
        Formulation::Vertices => Problem::Vertices(VertexProblem::new(input)?),
    };
    let geo = problem.geo();
    let hint = match warm {
        Some(w) if fast && w.kind == input.kind => w.hint(geo),
        _ => Vec::new(),
    };
    let mut best: Option<Candidate> = None;
    let side =
        if input.prev_rotation.is_finite() && (input.prev_rotation - geo.theta_pref).abs() > 1e-6 {
            input.prev_rotation - geo.theta_pref
        } else {
            0.0
        };
    let consider = |best: &mut Option<Candidate>, cand: Option<Candidate>| {
        if let Some(c) = cand
            && best
                .as_ref()
                .is_none_or(|b| better(&c, b, geo.theta_pref, side))
        {
            *best = Some(c);
        }
    };
    let nominal = (&geo.waypoint, geo.s_pref, geo.theta_pref);
    let nominal_fits = geo.max_violation(nominal.0, nominal.1, nominal.2) <= 0.0;
    // A large problem that cannot hold the shape is certified before the
    // SQP (whose QPs are elastic there and cost the most): the same answer
    // as the SQP runs and phase 1 would give (see `too_long`).
    if fast && !nominal_fits && geo.offsets.len() * geo.rows.len() >= CERTIFY_FIRST && too_long(geo)
    {
        return Err(OptimizeError::Infeasible);
    }
    if nominal_fits {
        // J ≥ 0 and J(nominal) = 0: the nominal formation is the global optimum.
        consider(
            &mut best,
            accept(geo, *nominal.0, nominal.1, nominal.2, true),
        );
    } else {
        let (c, s, t, conv) = problem.run(&sqp, nominal, None, &hint)?;
        let first = accept(geo, c, s, t, conv);
        consider(&mut best, first);
        // Mirror seeds: the side the nominal run did not reach, or both when
        // θ stayed at θ_pref (the stationary point of a symmetric shape).
        let half = 0.5 * geo.theta_max;
        let seeds: &[f64] = match first {
            Some(b) if b.theta > geo.theta_pref + 1e-6 => &[-half],
            Some(b) if b.theta < geo.theta_pref - 1e-6 => &[half],
            _ => &[half, -half],
        };
        for &theta in seeds {
            if theta != geo.theta_pref {
                let start = (&geo.waypoint, geo.s_pref, theta);
                let (c, s, t, conv) = problem.run(&sqp, start, best.as_ref(), &hint)?;
                consider(&mut best, accept(geo, c, s, t, conv));
            }
        }
    }
    if best.is_none() {
        if fast && too_long(geo) {
            return Err(OptimizeError::Infeasible);
        }
        let Some((c0, theta0)) = phase1(geo) else {
            return Err(OptimizeError::Infeasible);
        };
        consider(&mut best, accept(geo, c0, geo.s_lower, theta0, false));
        let (c, s, t, conv) = problem.run(&sqp, (&c0, geo.s_lower, theta0), None, &hint)?;
        consider(&mut best, accept(geo, c, s, t, conv));
    }
    let b = snap(geo, best.ok_or(OptimizeError::SolverFailed)?);
    let vertices: Vec<Vector3<f64>> = geo
        .offsets
        .iter()
        .map(|v| geo.frame.place(&b.c, b.s, b.theta, v))
        .collect();
    let j_sw = if input.kind == input.preferred {
        0.0
    } else {
        input.switch_cost
    };
    Ok(FormationSolution {
        kind: input.kind,
        center: b.c,
        size: b.s,
        rotation: b.theta,
        cost: b.j + j_sw,
        vertices,
        converged: b.converged,
        warm: WarmStart::at(geo, input.kind, &b.c, b.s, b.theta),
    })
}

/// §3.6.4: the best formation over candidate shapes by total cost `J + J_sw`.
/// Infeasible candidates are skipped; ties (within `1e-9` relative) go to
/// the preferred shape, then to the earlier input. Errors: `NoCandidates`
/// for an empty slice, `Infeasible` when every candidate is, and any other
/// error of a candidate at once.
pub fn optimize_candidates(
    inputs: &[FormationInput],
    settings: &SqpSettings,
) -> Result<FormationSolution, OptimizeError> {
    optimize_candidates_warm(inputs, settings, None)
}

/// [`optimize_candidates`] warm-started from the previous solution's
/// active rows (`warm`, used for the candidate of its shape). The same
/// answer as without (see [`WarmStart`]), sooner.
pub fn optimize_candidates_warm(
    inputs: &[FormationInput],
    settings: &SqpSettings,
    warm: Option<&WarmStart>,
) -> Result<FormationSolution, OptimizeError> {
    candidates(inputs, settings, warm, Path::Fast)
}

pub(crate) fn candidates(
    inputs: &[FormationInput],
    settings: &SqpSettings,
    warm: Option<&WarmStart>,
    path: Path,
) -> Result<FormationSolution, OptimizeError> {
    if inputs.is_empty() {
        return Err(OptimizeError::NoCandidates);
    }
    let mut best: Option<(FormationSolution, bool)> = None;
    for input in inputs {
        let sol = match optimize(input, settings, Formulation::Reduced, warm, path) {
            Ok(s) => s,
            Err(OptimizeError::Infeasible) => continue,
            Err(e) => return Err(e),
        };
        let preferred = input.kind == input.preferred;
        let replace = match &best {
            None => true,
            Some((b, b_pref)) => {
                let tol = 1e-10 + 1e-9 * b.cost.abs();
                sol.cost < b.cost - tol || (sol.cost <= b.cost + tol && preferred && !b_pref)
            }
        };
        if replace {
            best = Some((sol, preferred));
        }
    }
    best.map(|b| b.0).ok_or(OptimizeError::Infeasible)
}

/// Solves the small convex QP `min ½ zᵀ diag(p) z + qᵀz  s.t.  A z ≤ b` in
/// four variables with clarabel; `None` unless solved.
fn small_qp(p: &[f64; 4], q: &[f64; 4], a: &[[f64; 4]], b: &[f64]) -> Option<[f64; 4]> {
    let pm = CscMatrix::new(4, 4, vec![0, 1, 2, 3, 4], vec![0, 1, 2, 3], p.to_vec());
    let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
    for (r, row) in a.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            if *v != 0.0 {
                ai.push(r);
                aj.push(c);
                av.push(*v);
            }
        }
    }
    let am = CscMatrix::new_from_triplets(a.len(), 4, ai, aj, av);
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        ..DefaultSettings::default()
    };
    let cones = [NonnegativeConeT(a.len())];
    let mut solver = DefaultSolver::new(&pm, q, &am, b, &cones, settings).ok()?;
    solver.solve();
    let x = &solver.solution.x;
    let ok = matches!(
        solver.solution.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    );
    (ok && x.iter().all(|v| v.is_finite())).then(|| [x[0], x[1], x[2], x[3]])
}

/// Optimal `(c, s)` for a fixed `θ`: the convex QP
/// `min w_t ‖c − X_G‖² + w_s (s − s_pref)²  s.t.  aⱼᵀc + s hⱼ(θ) ≤ rhsⱼ − 1e-9`,
/// `s_lower ≤ s ≤ s_pref` (valid because `s > 0`).
fn polish(geo: &Geometry, theta: f64) -> Option<(Vector3<f64>, f64)> {
    let d = geo.cost_hessian_diag();
    let p = [d[0], d[1], d[2], d[3]];
    let w = &geo.weights;
    let g = geo.waypoint * (-2.0 * w.w_t);
    let q = [g.x, g.y, g.z, -2.0 * w.w_s * geo.s_pref];
    let mut a: Vec<[f64; 4]> = Vec::with_capacity(geo.rows.len() + 2);
    let mut b = Vec::with_capacity(geo.rows.len() + 2);
    for r in &geo.rows {
        a.push([r.a.x, r.a.y, r.a.z, geo.support(r, theta)]);
        b.push(r.rhs - 1e-9);
    }
    a.push([0.0, 0.0, 0.0, 1.0]);
    b.push(geo.s_pref);
    a.push([0.0, 0.0, 0.0, -1.0]);
    b.push(-geo.s_lower);
    let z = small_qp(&p, &q, &a, &b)?;
    Some((
        Vector3::new(z[0], z[1], z[2]),
        z[3].clamp(geo.s_lower, geo.s_pref),
    ))
}

/// Certificate of infeasibility: the shape at `s_lower` is longer along
/// the forward axis `f` than the shrunk region is wide along `f`. The
/// forward extent of the vertices, `s (maxᵢ bᵢ − minᵢ bᵢ)`, does not depend
/// on `θ` (`r(θ) ⊥ f`) and grows with `s`, so no `(c, s ≥ s_lower, θ)`
/// places every vertex within `ACCEPT` of the region: every SQP run, the
/// polish and phase 1 would find no acceptable point, and the answer is
/// [`OptimizeError::Infeasible`] either way. The region's width is
/// `max fᵀx − min fᵀx` over its rows (two LPs); an unbounded region or a
/// failed LP certifies nothing.
fn too_long(geo: &Geometry) -> bool {
    let (lo, hi) = geo
        .offsets
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v.y), h.max(v.y))
        });
    let extent = geo.s_lower * (hi - lo);
    if extent.is_nan() || extent <= TOO_LONG_MARGIN || geo.rows.is_empty() {
        return false;
    }
    let f = geo.frame.forward;
    let mut a: Vec<[f64; 4]> = geo
        .rows
        .iter()
        .map(|r| [r.a.x, r.a.y, r.a.z, 0.0])
        .collect();
    let mut b: Vec<f64> = geo.rows.iter().map(|r| r.rhs).collect();
    // The unused fourth variable pinned to 0.
    a.extend([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, -1.0]]);
    b.extend([0.0, 0.0]);
    let mut width = 0.0;
    for sign in [1.0, -1.0] {
        let q = [-sign * f.x, -sign * f.y, -sign * f.z, 0.0];
        let Some(z) = small_qp(&[0.0; 4], &q, &a, &b) else {
            return false;
        };
        width += sign * (f.x * z[0] + f.y * z[1] + f.z * z[2]);
    }
    width.is_finite() && width < extent - TOO_LONG_MARGIN
}

/// `t*(θ)` of the phase-1 LP (module docs): returns an upper estimate of
/// `t*`, the exact depth of the returned centre, and the centre.
fn depth(geo: &Geometry, theta: f64) -> (f64, f64, Vector3<f64>) {
    const EPS: f64 = 1e-9; // regularization that makes the centre unique
    let p = [2.0 * EPS, 2.0 * EPS, 2.0 * EPS, 0.0];
    let g = geo.waypoint * (-2.0 * EPS);
    let q = [g.x, g.y, g.z, -1.0];
    let mut a: Vec<[f64; 4]> = Vec::with_capacity(geo.rows.len() + 1);
    let mut b = Vec::with_capacity(geo.rows.len() + 1);
    let mut rhs = Vec::with_capacity(geo.rows.len());
    for r in &geo.rows {
        let h = r.rhs - geo.s_lower * geo.support(r, theta);
        a.push([r.a.x, r.a.y, r.a.z, 1.0]);
        b.push(h);
        rhs.push(h);
    }
    a.push([0.0, 0.0, 0.0, 1.0]);
    b.push(1.0);
    let exact = |c: &Vector3<f64>| {
        geo.rows
            .iter()
            .zip(&rhs)
            .map(|(r, h)| h - r.a.dot(c))
            .fold(1.0, f64::min)
    };
    match small_qp(&p, &q, &a, &b) {
        Some(z) => {
            let c = Vector3::new(z[0], z[1], z[2]);
            let t = exact(&c);
            (z[3].max(t) + 1e-8, t, c)
        }
        None => (f64::INFINITY, exact(&geo.waypoint), geo.waypoint),
    }
}

/// Phase 1 (module docs): a centre and rotation at which the shape fits at
/// `s_lower` (slack ≥ −1e-9), or `None` when `max_θ t*(θ) < 0` is certified
/// (or not decided within the budget of LPs).
fn phase1(geo: &Geometry) -> Option<(Vector3<f64>, f64)> {
    const FEAS: f64 = -1e-9;
    const BUDGET: usize = 400;
    let lip = geo.s_lower * geo.offsets.iter().fold(0.0f64, |m, v| m.max(v.x.abs()));
    let tm = geo.theta_max;
    let k = if tm > 0.0 {
        ((2.0 * tm / 0.05).ceil() as usize).max(2) + 1
    } else {
        1
    };
    let thetas: Vec<f64> = (0..k)
        .map(|i| {
            if k == 1 {
                0.0
            } else {
                -tm + 2.0 * tm * i as f64 / (k - 1) as f64
            }
        })
        .collect();
    let mut upper = Vec::with_capacity(k);
    let mut found: Option<(f64, Vector3<f64>, f64)> = None;
    for &t in &thetas {
        let (up, exact, c) = depth(geo, t);
        upper.push(up);
        if exact >= FEAS && found.is_none_or(|f| exact > f.0) {
            found = Some((exact, c, t));
        }
    }
    if let Some((_, c, t)) = found {
        return Some((c, t));
    }
    // Branch and bound over the intervals between grid points.
    let bound = |ua: f64, ub: f64, w: f64| 0.5 * (ua + ub) + 0.5 * lip * w;
    let mut open: Vec<(f64, f64, f64, f64)> = (1..k)
        .map(|i| (thetas[i - 1], thetas[i], upper[i - 1], upper[i]))
        .filter(|&(a, b, ua, ub)| bound(ua, ub, b - a) >= FEAS)
        .collect();
    let mut evals = k;
    while evals < BUDGET {
        let pick = (0..open.len()).max_by(|&i, &j| {
            let (a, b, ua, ub) = open[i];
            let (c, d, uc, ud) = open[j];
            bound(ua, ub, b - a)
                .total_cmp(&bound(uc, ud, d - c))
                .then(j.cmp(&i))
        })?;
        let (a, b, ua, ub) = open.swap_remove(pick);
        let m = 0.5 * (a + b);
        let (um, exact, c) = depth(geo, m);
        evals += 1;
        if exact >= FEAS {
            return Some((c, m));
        }
        for (l, r, ul, ur) in [(a, m, ua, um), (m, b, um, ub)] {
            if r - l > 1e-12 && bound(ul, ur, r - l) >= FEAS {
                open.push((l, r, ul, ur));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimize::Weights;
    use crate::region::Polytope;
    use crate::shape::Frame;

    /// The test geometry: n = 4 of `kind` heading +y, Table-4.1-like weights,
    /// s in [1.5, 2.5], |θ| ≤ 1.2, no shrink.
    fn geometry(kind: ShapeKind, region: &Polytope<3>, waypoint: Vector3<f64>) -> Geometry {
        let input = FormationInput {
            kind,
            n: 4,
            frame: Frame::from_heading(std::f64::consts::FRAC_PI_2),
            waypoint,
            region,
            shrink: 0.0,
            weights: Weights {
                w_t: 1.0,
                w_s: 1.0,
                w_r: 0.2,
            },
            s_pref: 2.5,
            s_lower: 1.5,
            theta_pref: 0.0,
            theta_max: 1.2,
            switch_cost: 0.0,
            preferred: kind,
            prev_rotation: 0.0,
        };
        Geometry::new(&input).unwrap()
    }

    fn square_in_slot(width: f64) -> Geometry {
        let region = Polytope::from_box(
            &Vector3::new(2.0 - width / 2.0, 2.0, 0.0),
            &Vector3::new(2.0 + width / 2.0, 6.0, 4.0),
        );
        geometry(ShapeKind::Polygon, &region, Vector3::new(2.0, 3.5, 2.0))
    }

    /// A hexagon in a symmetric slot it passes only rotated: `+θ` and `−θ`
    /// cost the same. Without a previous rotation the thesis's tie-break
    /// (positive θ) holds; with one, its side is kept (no vertical swap).
    #[test]
    fn the_previous_rotation_keeps_its_side_of_a_mirror_tie() {
        let region =
            Polytope::from_box(&Vector3::new(9.3, 0.0, 0.0), &Vector3::new(10.7, 20.0, 6.0));
        let solve = |prev_rotation: f64| {
            let input = FormationInput {
                kind: ShapeKind::Polygon,
                n: 6,
                frame: Frame::from_heading(std::f64::consts::FRAC_PI_2),
                waypoint: Vector3::new(10.0, 10.0, 2.5),
                region: &region,
                shrink: 0.0,
                weights: Weights {
                    w_t: 1.0,
                    w_s: 1.0,
                    w_r: 0.45,
                },
                s_pref: 1.4,
                s_lower: 1.0,
                theta_pref: 0.0,
                theta_max: 1.2,
                switch_cost: 0.0,
                preferred: ShapeKind::Polygon,
                prev_rotation,
            };
            optimize_formation_in(&input, &SqpSettings::default(), Formulation::Reduced)
                .unwrap()
                .rotation
        };
        let free = solve(0.0);
        assert!(free > 0.5, "needs a rotation, thesis's tie-break: {free}");
        let kept = solve(-0.9);
        assert!(kept < -0.5, "kept the negative side: {kept}");
        assert!((kept + free).abs() < 1e-6, "the mirror: {kept} vs {free}");
        assert!(solve(0.9) > 0.5);
    }

    /// A 4-UAV lattice (two rungs, forward extent s) in a box 1.2 m long
    /// along the heading: too long at s_lower 1.5, and the certificate
    /// agrees with phase 1; at 1.6 m it fits and certifies nothing.
    #[test]
    fn too_long_certifies_only_what_phase1_rejects() {
        let mk = |length: f64| {
            let region = Polytope::from_box(
                &Vector3::new(0.0, 0.0, 0.0),
                &Vector3::new(8.0, length, 4.0),
            );
            geometry(ShapeKind::Lattice, &region, Vector3::new(4.0, 3.0, 2.0))
        };
        let short = mk(1.2);
        assert!(too_long(&short));
        assert_eq!(phase1(&short), None);
        let long = mk(1.6);
        assert!(!too_long(&long));
        assert!(phase1(&long).is_some());
        // The margin: a region exactly as long as the shape is not certified.
        assert!(!too_long(&mk(1.5)));
    }

    /// The square of side 1.5 spans 1.5 cos θ in x: a slot of 0.56 m holds
    /// it only for |θ| ≥ acos(0.56 / 1.5) ≈ 1.188 rad, one of 0.5 m never.
    #[test]
    fn phase1_finds_the_narrow_feasible_band_or_certifies_none() {
        let geo = square_in_slot(0.56);
        let (c, theta) = phase1(&geo).unwrap();
        assert!(theta.abs() >= (0.56f64 / 1.5).acos() - 1e-9, "θ = {theta}");
        assert!(geo.max_violation(&c, 1.5, theta) <= 1e-9);
        assert_eq!(phase1(&square_in_slot(0.5)), None);
        // Polish at that θ: the largest size that fits, s = 0.56 / cos θ
        // (≤ s_pref), centred on the waypoint, still inside.
        let (c, s) = polish(&geo, theta).unwrap();
        assert!(geo.max_violation(&c, s, theta) <= ACCEPT);
        assert!((s - (0.56 / theta.cos()).min(2.5)).abs() < 1e-6, "s = {s}");
        assert!((c - geo.waypoint).norm() < 1e-6);
    }
}
