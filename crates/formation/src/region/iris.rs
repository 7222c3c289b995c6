//! IRIS (Deits & Tedrake 2014), Alg. 3.4 step 2: a large obstacle-free
//! convex polytope around the seed (the intermediate waypoint), alternating
//! separating hyperplanes ([`super::separate`]) and the maximum-volume
//! inscribed ellipsoid ([`super::mvie`]).

use nalgebra::SVector;

use super::mvie::{fit_inside, mvie_warm};
use super::separate::separate;
use super::{Ellipsoid, MvieObjective, MvieSettings, Polytope, RegionError};

/// Obstacles seen by one agent.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Obstacles<const D: usize> {
    /// Point obstacles (lidar returns, world frame, m).
    pub points: Vec<SVector<f64, D>>,
    /// Convex polytope obstacles, each as its vertex list (m).
    pub polytopes: Vec<Vec<SVector<f64, D>>>,
}

/// Settings of [`iris`]; `Default` holds the values used by the planner.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IrisSettings {
    /// Maximum number of hyperplane + ellipsoid rounds (≥ 1).
    pub max_iterations: usize,
    /// Stop when the ellipsoid volume grows by less than this fraction in a
    /// round (dimensionless, ≥ 0).
    pub volume_tol: f64,
    /// Radius of the starting ball around the seed (m, > 0).
    pub initial_radius: f64,
    /// Tolerance of the MVIE solves (dimensionless, in (0, 1)).
    pub solver_tol: f64,
    /// Iteration limit of each conic solve (≥ 1).
    pub solver_max_iter: u32,
    /// Form and method of the MVIE solve (default: the dense barrier).
    pub mvie_objective: MvieObjective,
}

impl Default for IrisSettings {
    fn default() -> Self {
        Self {
            max_iterations: 4,
            volume_tol: 0.02,
            initial_radius: 0.01,
            solver_tol: 1e-7,
            solver_max_iter: 60,
            mvie_objective: MvieObjective::default(),
        }
    }
}

impl IrisSettings {
    /// Checks every field's range (see the field docs).
    pub fn validate(&self) -> Result<(), RegionError> {
        if self.max_iterations == 0 {
            return Err(RegionError::InvalidSettings("max_iterations must be ≥ 1"));
        }
        if !(self.volume_tol >= 0.0 && self.volume_tol.is_finite()) {
            return Err(RegionError::InvalidSettings(
                "volume_tol must be finite and ≥ 0",
            ));
        }
        if !(self.initial_radius > 0.0 && self.initial_radius.is_finite()) {
            return Err(RegionError::InvalidSettings(
                "initial_radius must be finite and > 0",
            ));
        }
        self.mvie_settings().validate()
    }

    /// The MVIE settings implied by `solver_tol` and `solver_max_iter`.
    pub fn mvie_settings(&self) -> MvieSettings {
        MvieSettings {
            tol: self.solver_tol,
            max_iter: self.solver_max_iter,
            objective: self.mvie_objective,
        }
    }
}

/// Result of [`iris`].
#[derive(Clone, Debug, PartialEq)]
pub struct IrisRegion<const D: usize> {
    /// The region `{x : A x ≤ b}` (eq. 3-11): the rows of `bounds` first,
    /// then the separating planes in the order they were made.
    pub polytope: Polytope<D>,
    /// The maximum-volume ellipsoid inscribed in `polytope`.
    pub ellipsoid: Ellipsoid<D>,
    /// Number of completed rounds (hyperplanes + ellipsoid), ≥ 1.
    pub iterations: usize,
    /// Ellipsoid volume after each completed round (m^D), non-decreasing.
    pub volumes: Vec<f64>,
}

/// IRIS around `seed` (Alg. 3.4 step 2).
///
/// Round k: planes separating every obstacle from the ellipsoid `E_{k−1}`
/// (`E₀` the ball of `initial_radius` at the seed) are added to `bounds`,
/// giving `P_k`; then `E_k = MVIE(P_k)`. Since `E_{k−1} ⊆ P_k`,
/// `vol E_k ≥ vol E_{k−1}` (when the solver returns less, `E_{k−1}` is kept).
/// Stops after `max_iterations` rounds or when the relative volume growth
/// is below `volume_tol`.
///
/// Guarantees: the seed satisfies every row of the result strictly (except
/// `bounds` rows, which it satisfies); every obstacle point and vertex
/// violates some row by ≥ 0 (planes pass exactly through the nearest
/// obstacle point), so none is strictly inside. If a round's planes would
/// cut off the seed (the ellipsoid drifted away from it), the previous
/// round's region is returned.
///
/// Errors: [`RegionError::SeedOutsideBounds`], [`RegionError::SeedInObstacle`]
/// (a point at the seed or a polytope containing it),
/// [`RegionError::NonFinite`], [`RegionError::InvalidSettings`], and the
/// MVIE errors (e.g. [`RegionError::Unbounded`] when `bounds` is open).
pub fn iris<const D: usize>(
    seed: &SVector<f64, D>,
    obstacles: &Obstacles<D>,
    bounds: &Polytope<D>,
    settings: &IrisSettings,
) -> Result<IrisRegion<D>, RegionError> {
    iris_from(
        Ellipsoid::ball(*seed, settings.initial_radius),
        seed,
        obstacles,
        bounds,
        settings,
    )
}

/// [`iris`] from the starting ellipsoid `start` (containing `seed`, no
/// obstacle inside) instead of the ball of `initial_radius` at the seed.
///
/// The first round's planes are tangent to `start`'s scaled copies, so
/// its shape decides which way they face: a needle along a passage gives
/// planes parallel to it (the passage's walls), where a ball at its mouth
/// gives planes through the mouth's edges that face back at the seed and
/// cut the passage off (Deits & Tedrake 2014 seed IRIS with any
/// ellipsoid; the ball is their default).
pub fn iris_from<const D: usize>(
    start: Ellipsoid<D>,
    seed: &SVector<f64, D>,
    obstacles: &Obstacles<D>,
    bounds: &Polytope<D>,
    settings: &IrisSettings,
) -> Result<IrisRegion<D>, RegionError> {
    settings.validate()?;
    let finite = |v: &SVector<f64, D>| v.iter().all(|x| x.is_finite());
    if !finite(seed) {
        return Err(RegionError::NonFinite("seed"));
    }
    if !obstacles.points.iter().all(finite)
        || !obstacles.polytopes.iter().all(|p| p.iter().all(finite))
    {
        return Err(RegionError::NonFinite("obstacle"));
    }
    if !bounds.b.iter().all(|b| b.is_finite()) || !bounds.a.iter().all(finite) {
        return Err(RegionError::NonFinite("bounds"));
    }
    if bounds.is_empty() {
        return Err(RegionError::Unbounded);
    }
    if bounds.slack(seed) < 0.0 {
        return Err(RegionError::SeedOutsideBounds);
    }
    // Points on or outside the bounds are never strictly inside the result.
    let points: Vec<SVector<f64, D>> = obstacles
        .points
        .iter()
        .filter(|p| bounds.slack(p) > 0.0)
        .copied()
        .collect();
    if points.iter().any(|p| p == seed) {
        return Err(RegionError::SeedInObstacle);
    }
    let polytopes: Vec<Vec<SVector<f64, D>>> = obstacles
        .polytopes
        .iter()
        .filter(|vs| !vs.is_empty())
        .cloned()
        .collect();
    let mvie_settings = settings.mvie_settings();

    if !start.contains(seed) {
        return Err(RegionError::InvalidSettings(
            "the start ellipsoid must contain the seed",
        ));
    }
    let mut ellipsoid = start;
    let mut best: Option<(Polytope<D>, Ellipsoid<D>)> = None;
    let mut volumes = Vec::new();
    for k in 0..settings.max_iterations {
        let planes = separate(&ellipsoid, &points, &polytopes)?;
        if planes.iter().any(|(a, b)| a.dot(seed) >= *b) {
            if k == 0 {
                return Err(RegionError::SeedInObstacle);
            }
            break;
        }
        let mut polytope = bounds.clone();
        for (a, b) in planes {
            polytope.a.push(a);
            polytope.b.push(b);
        }
        let next = mvie_warm(&polytope, &ellipsoid, &mvie_settings)?;
        let prev_volume = volumes.last().copied();
        let converged = match prev_volume {
            Some(v) if next.volume() < v => {
                // Solver noise at convergence: E_{k−1} ⊆ P_k up to rounding,
                // so keep it (fitted exactly into P_k) if it is larger.
                let mut kept = ellipsoid.clone();
                if fit_inside(&mut kept, &polytope).is_ok() && kept.volume() > next.volume() {
                    volumes.push(kept.volume());
                    best = Some((polytope, kept));
                    break;
                }
                true
            }
            Some(v) => (next.volume() - v) < settings.volume_tol * v,
            None => false,
        };
        volumes.push(next.volume());
        ellipsoid = next;
        best = Some((polytope, ellipsoid.clone()));
        if converged {
            break;
        }
    }
    let (polytope, ellipsoid) = best.ok_or(RegionError::SeedInObstacle)?;
    Ok(IrisRegion {
        polytope,
        ellipsoid,
        iterations: volumes.len(),
        volumes,
    })
}
