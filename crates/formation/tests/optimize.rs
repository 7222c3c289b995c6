//! Formation optimization (§3.6, eq. 3-13 … 3-18) against brute force.
//!
//! Reference optima come from a dense, locally refined grid over `(s, θ)`
//! with the centre optimised in closed form: for a (possibly rotated) box
//! `lo_k ≤ q_kᵀ x ≤ hi_k` the vertex constraints separate along the box
//! axes, `lo_k + shrink − s minᵢ q_kᵀuᵢ ≤ q_kᵀc ≤ hi_k − shrink − s maxᵢ q_kᵀuᵢ`,
//! and the closest centre to `X_G` clamps each coordinate `q_kᵀX_G`.

use formation::optimize::{
    FormationInput, Formulation, NlpProblem, OptimizeError, Sqp, SqpError, SqpSettings, SqpStatus,
    Weights, optimize_candidates, optimize_formation, optimize_formation_in,
};
use formation::region::Polytope;
use formation::shape::{Frame, ShapeKind, offsets};
use nalgebra::{DMatrix, Matrix3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A box `lo ≤ Qx ≤ hi` (rows of `q` orthonormal).
#[derive(Clone, Debug)]
struct BoxRegion {
    q: Matrix3<f64>,
    lo: Vector3<f64>,
    hi: Vector3<f64>,
}

impl BoxRegion {
    fn axis(lo: [f64; 3], hi: [f64; 3]) -> Self {
        Self {
            q: Matrix3::identity(),
            lo: lo.into(),
            hi: hi.into(),
        }
    }

    fn polytope(&self) -> Polytope<3> {
        let mut p = Polytope::new();
        for k in 0..3 {
            let a: Vector3<f64> = self.q.row(k).transpose();
            p.push(a, self.hi[k]);
            p.push(-a, -self.lo[k]);
        }
        p
    }
}

/// Everything the reference needs about one instance.
#[derive(Clone, Debug)]
struct Case {
    kind: ShapeKind,
    n: usize,
    frame: Frame,
    waypoint: Vector3<f64>,
    region: BoxRegion,
    shrink: f64,
    weights: Weights,
    s_pref: f64,
    s_lower: f64,
    theta_pref: f64,
    theta_max: f64,
}

impl Case {
    fn input<'a>(&self, poly: &'a Polytope<3>) -> FormationInput<'a> {
        FormationInput {
            kind: self.kind,
            n: self.n,
            frame: self.frame,
            waypoint: self.waypoint,
            region: poly,
            shrink: self.shrink,
            weights: self.weights,
            s_pref: self.s_pref,
            s_lower: self.s_lower,
            theta_pref: self.theta_pref,
            theta_max: self.theta_max,
            switch_cost: 0.0,
            preferred: self.kind,
            prev_rotation: 0.0,
        }
    }

    /// `(q_kᵀ uᵢ(θ))` ranges per box axis: `(min, max)`.
    fn spans(&self, theta: f64) -> [(f64, f64); 3] {
        let lat = self.frame.right * theta.cos() - Vector3::z() * theta.sin();
        let mut out = [(f64::INFINITY, f64::NEG_INFINITY); 3];
        for v in offsets(self.kind, self.n) {
            let u = lat * v.x + self.frame.forward * v.y;
            for (k, o) in out.iter_mut().enumerate() {
                let p = self.region.q.row(k).transpose().dot(&u);
                o.0 = o.0.min(p);
                o.1 = o.1.max(p);
            }
        }
        out
    }

    /// Largest feasible size at `θ` (may be below `s_lower`).
    fn s_max(&self, theta: f64) -> f64 {
        let mut s = self.s_pref;
        for (k, (mn, mx)) in self.spans(theta).iter().enumerate() {
            let room = self.region.hi[k] - self.region.lo[k] - 2.0 * self.shrink;
            if mx - mn > 1e-15 {
                s = s.min(room / (mx - mn));
            } else if room < 0.0 {
                return f64::NEG_INFINITY;
            }
        }
        s
    }

    /// Closed-form best centre and cost at `(s, θ)` (`None` if infeasible).
    fn cost_at(&self, s: f64, theta: f64) -> Option<(f64, Vector3<f64>)> {
        let w = &self.weights;
        let g = self.region.q * self.waypoint;
        let mut y = Vector3::zeros();
        for (k, (mn, mx)) in self.spans(theta).iter().enumerate() {
            let lo = self.region.lo[k] + self.shrink - s * mn;
            let hi = self.region.hi[k] - self.shrink - s * mx;
            if lo > hi + 1e-12 {
                return None;
            }
            y[k] = g[k].clamp(lo, hi.max(lo));
        }
        let j = w.w_t * (y - g).norm_squared()
            + w.w_s * (s - self.s_pref).powi(2)
            + w.w_r * (theta - self.theta_pref).powi(2);
        Some((j, self.region.q.transpose() * y))
    }

    /// Best size at `θ` by a grid over `[s_lower, s_max(θ)]` refined four
    /// times around the best point.
    fn best_s(&self, theta: f64) -> Option<(f64, f64)> {
        let top = self.s_max(theta);
        if top < self.s_lower {
            return None;
        }
        let (mut a, mut b) = (self.s_lower, top);
        let mut best = (f64::INFINITY, self.s_lower);
        for _ in 0..4 {
            let steps = 100;
            let h = (b - a) / steps as f64;
            for i in 0..=steps {
                let s = (a + h * i as f64).min(top);
                if let Some((j, _)) = self.cost_at(s, theta)
                    && j < best.0
                {
                    best = (j, s);
                }
            }
            a = (best.1 - 2.0 * h).max(self.s_lower);
            b = (best.1 + 2.0 * h).min(top);
        }
        best.0.is_finite().then_some(best)
    }

    /// Reference optimum `(J, s, θ)` over a θ grid of 2001 points with every
    /// coarse local minimum within 0.02 of the best refined three times.
    fn grid_optimum(&self) -> Option<(f64, f64, f64)> {
        let tm = self.theta_max;
        let k = 2000;
        let h = 2.0 * tm / k as f64;
        let coarse: Vec<Option<(f64, f64)>> =
            (0..=k).map(|i| self.best_s(-tm + h * i as f64)).collect();
        let jv = |i: usize| coarse[i].map_or(f64::INFINITY, |c| c.0);
        let best_coarse = (0..=k).map(jv).fold(f64::INFINITY, f64::min);
        if !best_coarse.is_finite() {
            return None;
        }
        let mut best = (f64::INFINITY, 0.0, 0.0);
        for i in 0..=k {
            let local = (i == 0 || jv(i) <= jv(i - 1)) && (i == k || jv(i) <= jv(i + 1));
            if !(local && jv(i) <= best_coarse + 0.02) {
                continue;
            }
            let mut center = -tm + h * i as f64;
            let mut width = 2.0 * h;
            for _ in 0..3 {
                let steps = 100;
                let mut local_best = (f64::INFINITY, 0.0, center);
                for m in 0..=steps {
                    let t = (center - width + 2.0 * width * m as f64 / steps as f64).clamp(-tm, tm);
                    if let Some((j, s)) = self.best_s(t)
                        && j < local_best.0
                    {
                        local_best = (j, s, t);
                    }
                }
                if local_best.0 < best.0 {
                    best = local_best;
                }
                center = local_best.2;
                width *= 4.0 / steps as f64;
            }
        }
        Some(best)
    }
}

/// Largest violation of the shrunk rows by the returned vertices.
fn worst_violation(poly: &Polytope<3>, shrink: f64, vertices: &[Vector3<f64>]) -> f64 {
    vertices
        .iter()
        .map(|v| shrink - poly.slack(v))
        .fold(f64::NEG_INFINITY, f64::max)
}

fn fig_3_23_case(weights: Weights) -> Case {
    Case {
        kind: ShapeKind::Polygon,
        n: 4,
        frame: Frame::from_heading(std::f64::consts::FRAC_PI_2),
        waypoint: Vector3::new(2.0, 3.5, 2.0),
        region: BoxRegion::axis([1.0, 2.0, 0.0], [3.0, 6.0, 4.0]),
        shrink: 0.0,
        weights,
        s_pref: 2.5,
        s_lower: 1.5,
        theta_pref: 0.0,
        theta_max: 1.2,
    }
}

/// Fig. 3.23 / DESIGN §4: the true optimum of the stated problem.
#[test]
fn fig_3_23_optimization() {
    let settings = SqpSettings::default();
    // w = (1, 1, 0.2): rotate and shrink a little; two mirror optima ±θ.
    let case = fig_3_23_case(Weights {
        w_t: 1.0,
        w_s: 1.0,
        w_r: 0.2,
    });
    let (j, s, t) = case.grid_optimum().unwrap();
    assert!((t.abs() - 0.6028).abs() < 1e-3, "grid θ {t}");
    assert!((s - 2.4279).abs() < 1e-3, "grid s {s}");
    assert!((j - 0.07787).abs() < 1e-4, "grid J {j}");
    // The thesis's printed point (θ = 0.644, s = 2.5) is feasible but worse.
    let printed = case.cost_at(2.5, 0.644).unwrap().0;
    assert!(printed > j + 4e-3, "printed {printed} vs {j}");

    let poly = case.region.polytope();
    for form in [Formulation::Reduced, Formulation::Vertices] {
        let sol = optimize_formation_in(&case.input(&poly), &settings, form).unwrap();
        assert!(
            (sol.rotation.abs() - t.abs()).abs() < 1e-3,
            "{form:?} θ {}",
            sol.rotation
        );
        assert!((sol.size - s).abs() < 1e-3, "{form:?} s {}", sol.size);
        assert!((sol.cost - j).abs() < 1e-4, "{form:?} J {}", sol.cost);
        assert!(sol.converged);
        // Exact ties of the mirror optima go to positive θ.
        assert!(sol.rotation > 0.0);
        assert!(worst_violation(&poly, 0.0, &sol.vertices) <= 1e-7);
        assert!((sol.center - Vector3::new(2.0, 3.5, 2.0)).norm() < 1e-4);
    }

    // w = (1, 0.2, 1): shrink to the width of the region, no rotation.
    let case = fig_3_23_case(Weights {
        w_t: 1.0,
        w_s: 0.2,
        w_r: 1.0,
    });
    let (j, s, t) = case.grid_optimum().unwrap();
    assert!((s - 2.0).abs() < 1e-3 && t.abs() < 1e-3, "grid {s} {t}");
    let sol = optimize_formation(&case.input(&poly), &settings).unwrap();
    assert!((sol.size - 2.0).abs() < 1e-3, "s {}", sol.size);
    assert!(sol.rotation.abs() < 1e-3, "θ {}", sol.rotation);
    assert!((sol.cost - j).abs() < 1e-4);
    assert!((sol.cost - 0.2 * 0.25).abs() < 1e-4);
    assert!(worst_violation(&poly, 0.0, &sol.vertices) <= 1e-7);
}

fn random_case(rng: &mut ChaCha8Rng) -> Case {
    let kind = if rng.random_bool(0.5) {
        ShapeKind::Polygon
    } else {
        ShapeKind::Lattice
    };
    let n = rng.random_range(3..=6);
    let axis = Vector3::new(
        rng.random_range(-0.3..0.3),
        rng.random_range(-0.3..0.3),
        1.0,
    );
    let rot = Rotation3::from_axis_angle(
        &nalgebra::Unit::new_normalize(axis),
        rng.random_range(-3.0..3.0),
    );
    let q = *rot.matrix();
    let center = Vector3::new(
        rng.random_range(-5.0..5.0),
        rng.random_range(-5.0..5.0),
        rng.random_range(1.0..4.0),
    );
    let half = Vector3::new(
        rng.random_range(0.6..2.5),
        rng.random_range(0.6..2.5),
        rng.random_range(0.6..2.5),
    );
    let qc = q * center;
    let s_pref = rng.random_range(1.0..2.0);
    Case {
        kind,
        n,
        frame: Frame::from_heading(rng.random_range(-3.0..3.0)),
        waypoint: center
            + Vector3::new(
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
            ),
        region: BoxRegion {
            q,
            lo: qc - half,
            hi: qc + half,
        },
        shrink: rng.random_range(0.0..0.2),
        weights: Weights {
            w_t: rng.random_range(0.2..2.0),
            w_s: rng.random_range(0.2..2.0),
            w_r: rng.random_range(0.2..2.0),
        },
        s_pref,
        s_lower: 0.6 * s_pref,
        theta_pref: 0.0,
        theta_max: 1.2,
    }
}

/// SQP (both formulations) vs the dense grid on random rotated boxes.
#[test]
fn sqp_matches_grid_search_on_random_instances() {
    let settings = SqpSettings::default();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut checked = 0;
    let mut active = 0;
    for _ in 0..40 {
        let case = random_case(&mut rng);
        let poly = case.region.polytope();
        let input = case.input(&poly);
        let reference = case.grid_optimum();
        let got = optimize_formation(&input, &settings);
        match (reference, got) {
            (None, Err(OptimizeError::Infeasible)) => {}
            (Some((j, _, _)), Ok(sol)) => {
                assert!(
                    (sol.cost - j).abs() < 1e-4,
                    "J {} vs grid {j} in {case:?}",
                    sol.cost
                );
                let v = worst_violation(&poly, case.shrink, &sol.vertices);
                assert!(v <= 1e-7, "violation {v}");
                checked += 1;
                if j > 1e-3 {
                    active += 1;
                }
            }
            (r, g) => panic!("grid {r:?} vs solver {g:?} in {case:?}"),
        }
    }
    assert!(
        checked >= 10 && active >= 10,
        "{checked} checked, {active} active"
    );
}

/// The five-variable and the `3n + 5` forms reach the same optimum, and
/// fail together: a case one form solves and the other does not is a
/// failure (both `Infeasible` is agreement; the case is then not counted).
#[test]
fn reduced_and_vertex_forms_agree() {
    let settings = SqpSettings::default();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut compared, mut infeasible) = (0, 0);
    for _ in 0..40 {
        let case = random_case(&mut rng);
        let poly = case.region.polytope();
        let input = case.input(&poly);
        match (
            optimize_formation_in(&input, &settings, Formulation::Reduced),
            optimize_formation_in(&input, &settings, Formulation::Vertices),
        ) {
            (Ok(a), Ok(b)) => {
                assert!((a.cost - b.cost).abs() < 1e-5, "{} vs {}", a.cost, b.cost);
                assert!((a.center - b.center).norm() < 1e-5, "{a:?} vs {b:?}");
                assert!((a.size - b.size).abs() < 1e-5, "{a:?} vs {b:?}");
                assert!((a.rotation - b.rotation).abs() < 1e-5, "{a:?} vs {b:?}");
                compared += 1;
            }
            (Err(OptimizeError::Infeasible), Err(OptimizeError::Infeasible)) => {
                assert!(case.grid_optimum().is_none(), "{case:?}");
                infeasible += 1;
            }
            (a, b) => panic!("reduced {a:?} vs vertices {b:?} in {case:?}"),
        }
    }
    // 39 and 1 with this seed.
    assert!(
        compared >= 30 && infeasible >= 1,
        "{compared} compared, {infeasible} infeasible"
    );
}

/// A slot narrower than the square even at s_lower rotated by θ_max.
#[test]
fn too_narrow_region_is_infeasible() {
    let mut case = fig_3_23_case(Weights {
        w_t: 1.0,
        w_s: 1.0,
        w_r: 0.2,
    });
    // Width 0.3 in x, height 0.5 in z: at s = 1.5 the square needs
    // 1.5 cos θ ≤ 0.3 (θ ≥ 1.37) and 1.5 sin θ ≤ 0.5 (θ ≤ 0.34).
    case.region = BoxRegion::axis([1.85, 2.0, 1.75], [2.15, 6.0, 2.25]);
    assert!(case.grid_optimum().is_none());
    let poly = case.region.polytope();
    for form in [Formulation::Reduced, Formulation::Vertices] {
        let r = optimize_formation_in(&case.input(&poly), &SqpSettings::default(), form);
        assert_eq!(r, Err(OptimizeError::Infeasible), "{form:?}");
    }
    // Just wide enough at θ_max (needs 1.5 cos 1.2 = 0.5435 m, tall enough).
    case.region = BoxRegion::axis([1.72, 2.0, 0.0], [2.28, 6.0, 4.0]);
    let (j, _, t) = case.grid_optimum().unwrap();
    assert!(t.abs() > 1.1);
    let poly = case.region.polytope();
    let sol = optimize_formation(&case.input(&poly), &SqpSettings::default()).unwrap();
    assert!((sol.cost - j).abs() < 1e-4, "{} vs {j}", sol.cost);
    assert!(worst_violation(&poly, 0.0, &sol.vertices) <= 1e-7);
}

/// Never a point outside: random boxes, many of them too small.
#[test]
fn never_returns_a_point_outside() {
    let settings = SqpSettings::default();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut infeasible = 0;
    for _ in 0..30 {
        let mut case = random_case(&mut rng);
        case.region.hi = case.region.lo + (case.region.hi - case.region.lo) * 0.5;
        let poly = case.region.polytope();
        match optimize_formation(&case.input(&poly), &settings) {
            Ok(sol) => {
                assert!(worst_violation(&poly, case.shrink, &sol.vertices) <= 1e-7);
                assert!(case.grid_optimum().is_some());
            }
            Err(OptimizeError::Infeasible) => {
                infeasible += 1;
                assert!(case.grid_optimum().is_none(), "{case:?}");
            }
            Err(e) => panic!("{e}"),
        }
    }
    assert!(infeasible > 0);
}

/// n = 1 (a point: size and rotation stay preferred) and n = 2 (a segment).
#[test]
fn point_and_segment() {
    let settings = SqpSettings::default();
    let mut case = fig_3_23_case(Weights {
        w_t: 1.0,
        w_s: 1.0,
        w_r: 1.0,
    });
    case.n = 1;
    case.waypoint = Vector3::new(4.0, 3.5, 2.0); // outside: x ≤ 3
    let poly = case.region.polytope();
    let sol = optimize_formation(&case.input(&poly), &settings).unwrap();
    assert_eq!(sol.vertices.len(), 1);
    assert!((sol.vertices[0] - Vector3::new(3.0, 3.5, 2.0)).norm() < 1e-6);
    assert!(
        (sol.size - 2.5).abs() < 1e-6 && sol.rotation.abs() < 1e-6,
        "{sol:?}"
    );
    assert!((sol.cost - 1.0).abs() < 1e-6);

    case.n = 2;
    case.waypoint = Vector3::new(2.0, 3.5, 2.0);
    let (j, s, t) = case.grid_optimum().unwrap();
    let sol = optimize_formation(&case.input(&poly), &settings).unwrap();
    assert_eq!(sol.vertices.len(), 2);
    assert!((sol.cost - j).abs() < 1e-4);
    assert!((sol.size - s).abs() < 1e-3 && (sol.rotation.abs() - t.abs()).abs() < 1e-3);
    assert!(worst_violation(&poly, 0.0, &sol.vertices) <= 1e-7);
}

/// §3.6.4: a corridor too narrow for the hexagon at s_lower (unrotated) but
/// wide enough for the lattice at s_pref.
#[test]
fn switching_picks_lattice_only_when_cheap() {
    let settings = SqpSettings::default();
    // Hexagon width 2 s, lattice width s; corridor 1.6 m wide in x.
    let poly = BoxRegion::axis([-0.8, -10.0, 0.0], [0.8, 10.0, 5.0]).polytope();
    let base = |kind, switch_cost| FormationInput {
        kind,
        n: 6,
        frame: Frame::from_heading(std::f64::consts::FRAC_PI_2),
        waypoint: Vector3::new(0.0, 0.0, 2.5),
        region: &poly,
        shrink: 0.0,
        weights: Weights {
            w_t: 1.0,
            w_s: 0.5,
            w_r: 0.45,
        },
        s_pref: 1.4,
        s_lower: 1.0,
        theta_pref: 0.0,
        theta_max: 1.2,
        switch_cost,
        preferred: ShapeKind::Polygon,
        prev_rotation: 0.0,
    };
    // Polygon: min 0.5 (s − 1.4)² + 0.45 θ² s.t. s cos θ ≤ 0.8, s ≥ 1, which
    // is ≥ 0.45 · acos(0.8)² ≈ 0.186 since θ ≥ acos(0.8 / s) ≥ acos(0.8).
    let bound = 0.45 * 0.8f64.acos().powi(2);
    for (c_sw, expect) in [(0.05, ShapeKind::Lattice), (5.0, ShapeKind::Polygon)] {
        let inputs = [
            base(ShapeKind::Polygon, c_sw),
            base(ShapeKind::Lattice, c_sw),
        ];
        let sol = optimize_candidates(&inputs, &settings).unwrap();
        assert_eq!(sol.kind, expect, "c_sw = {c_sw}");
        assert!(worst_violation(&poly, 0.0, &sol.vertices) <= 1e-7);
        match expect {
            ShapeKind::Lattice => {
                assert!((sol.size - 1.4).abs() < 1e-6 && sol.rotation.abs() < 1e-6);
                assert!((sol.cost - c_sw).abs() < 1e-9);
            }
            ShapeKind::Polygon => {
                assert!(sol.cost >= bound - 1e-6 && sol.cost < c_sw);
                assert!(2.0 * sol.size * sol.rotation.cos() <= 1.6 + 1e-7);
            }
        }
    }
    // Equal totals: the preferred shape wins the tie.
    let poly_wide = BoxRegion::axis([-5.0, -10.0, 0.0], [5.0, 10.0, 5.0]).polytope();
    let mut a = base(ShapeKind::Lattice, 0.0);
    a.region = &poly_wide;
    let mut b = base(ShapeKind::Polygon, 0.0);
    b.region = &poly_wide;
    let sol = optimize_candidates(&[a, b], &settings).unwrap();
    assert_eq!(sol.kind, ShapeKind::Polygon);
    assert_eq!(
        optimize_candidates(&[], &settings),
        Err(OptimizeError::NoCandidates)
    );
}

#[test]
fn same_input_gives_bit_identical_output() {
    let settings = SqpSettings::default();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..5 {
        let case = random_case(&mut rng);
        let poly = case.region.polytope();
        let a = optimize_formation(&case.input(&poly), &settings);
        let b = optimize_formation(&case.input(&poly), &settings);
        match (a, b) {
            (Ok(a), Ok(b)) => {
                let bits = |s: &formation::optimize::FormationSolution| {
                    let mut v = vec![s.size.to_bits(), s.rotation.to_bits(), s.cost.to_bits()];
                    v.extend(s.center.iter().map(|x| x.to_bits()));
                    v.extend(
                        s.vertices
                            .iter()
                            .flat_map(|p| p.iter().map(|x| x.to_bits())),
                    );
                    v
                };
                assert_eq!(bits(&a), bits(&b));
                assert_eq!(a.kind, b.kind);
            }
            (a, b) => assert_eq!(a, b),
        }
    }
}

#[test]
fn bad_input_is_an_error() {
    let settings = SqpSettings::default();
    let case = fig_3_23_case(Weights {
        w_t: 1.0,
        w_s: 1.0,
        w_r: 0.2,
    });
    let poly = case.region.polytope();
    let bad = |f: &dyn Fn(&mut FormationInput)| {
        let mut input = case.input(&poly);
        f(&mut input);
        optimize_formation(&input, &settings)
    };
    let invalid = |field| Err(OptimizeError::InvalidInput { field });
    assert_eq!(bad(&|i| i.n = 0), invalid("n"));
    assert_eq!(bad(&|i| i.waypoint.x = f64::NAN), invalid("waypoint"));
    assert_eq!(bad(&|i| i.s_lower = 3.0), invalid("s_pref"));
    assert_eq!(bad(&|i| i.s_lower = 0.0), invalid("s_lower"));
    assert_eq!(bad(&|i| i.theta_pref = 2.0), invalid("theta_pref"));
    assert_eq!(bad(&|i| i.weights.w_r = -1.0), invalid("weights"));
    assert_eq!(bad(&|i| i.shrink = f64::INFINITY), invalid("shrink"));
    let mut nan_region = poly.clone();
    nan_region.b[0] = f64::NAN;
    let mut input = case.input(&nan_region);
    input.region = &nan_region;
    assert_eq!(optimize_formation(&input, &settings), invalid("region"));
    let s = SqpSettings {
        armijo: 0.7,
        ..SqpSettings::default()
    };
    assert_eq!(
        optimize_formation(&case.input(&poly), &s),
        Err(OptimizeError::Sqp(SqpError::InvalidSettings {
            field: "armijo"
        }))
    );
}

/// Hock–Schittkowski problem 71: `min x₁x₄(x₁+x₂+x₃) + x₃` s.t.
/// `x₁x₂x₃x₄ ≥ 25`, `Σxᵢ² = 40`, `1 ≤ x ≤ 5`; optimum `f* = 17.0140173`
/// at `x* ≈ (1, 4.7430, 3.8211, 1.3794)` (published solution).
struct Hs071;

impl NlpProblem for Hs071 {
    fn dim(&self) -> usize {
        4
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![1.0; 4], vec![5.0; 4])
    }
    fn n_eq(&self) -> usize {
        1
    }
    fn n_ineq(&self) -> usize {
        1
    }
    fn objective(&self, x: &[f64]) -> f64 {
        x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        g[0] = x[3] * (2.0 * x[0] + x[1] + x[2]);
        g[1] = x[0] * x[3];
        g[2] = x[0] * x[3] + 1.0;
        g[3] = x[0] * (x[0] + x[1] + x[2]);
    }
    fn constraints(&self, x: &[f64], eq: &mut [f64], ineq: &mut [f64]) {
        eq[0] = x.iter().map(|v| v * v).sum::<f64>() - 40.0;
        ineq[0] = 25.0 - x[0] * x[1] * x[2] * x[3];
    }
    fn jacobian(&self, x: &[f64], jeq: &mut DMatrix<f64>, jineq: &mut DMatrix<f64>) {
        for i in 0..4 {
            jeq[(0, i)] = 2.0 * x[i];
            let others: f64 = (0..4).filter(|&k| k != i).map(|k| x[k]).product();
            jineq[(0, i)] = -others;
        }
    }
}

#[test]
fn sqp_solves_hs071() {
    let sqp = Sqp::new(SqpSettings::default()).unwrap();
    let r = sqp.solve(&Hs071, &[1.0, 5.0, 5.0, 1.0]).unwrap();
    assert_eq!(r.status, SqpStatus::Converged, "{r:?}");
    assert!((r.objective - 17.014_017_3).abs() < 1e-6, "{r:?}");
    let expect = [1.0, 4.742_999_6, 3.821_150_0, 1.379_408_3];
    for (a, b) in r.x.iter().zip(expect) {
        assert!((a - b).abs() < 1e-5, "{r:?}");
    }
    assert!(r.max_violation < 1e-8);
    assert_eq!(
        sqp.solve(&Hs071, &[1.0]),
        Err(SqpError::DimensionMismatch {
            what: "x0",
            expected: 4,
            got: 1
        })
    );
    assert_eq!(
        sqp.solve(&Hs071, &[1.0, f64::NAN, 1.0, 1.0]),
        Err(SqpError::NonFinite { what: "x0" })
    );
}

/// `min (x − 2)²` s.t. `x² + 1 ≤ 0` has no feasible point: every QP is
/// inconsistent (elastic mode) and the run stops at a stationary point of
/// the violation, `x = 0`.
struct Impossible;

impl NlpProblem for Impossible {
    fn dim(&self) -> usize {
        1
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-10.0], vec![10.0])
    }
    fn n_eq(&self) -> usize {
        0
    }
    fn n_ineq(&self) -> usize {
        1
    }
    fn objective(&self, x: &[f64]) -> f64 {
        (x[0] - 2.0).powi(2)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * (x[0] - 2.0);
    }
    fn constraints(&self, x: &[f64], _eq: &mut [f64], ineq: &mut [f64]) {
        ineq[0] = x[0] * x[0] + 1.0;
    }
    fn jacobian(&self, x: &[f64], _jeq: &mut DMatrix<f64>, jineq: &mut DMatrix<f64>) {
        jineq[(0, 0)] = 2.0 * x[0];
    }
}

#[test]
fn sqp_reports_an_infeasible_problem() {
    let sqp = Sqp::new(SqpSettings::default()).unwrap();
    let r = sqp.solve(&Impossible, &[3.0]).unwrap();
    assert_ne!(r.status, SqpStatus::Converged, "{r:?}");
    assert!(r.max_violation >= 1.0);
}

/// Why the θ seeds exist: from the nominal start of Fig. 3.23 alone, SQP
/// stops at the symmetric stationary point θ = 0, s = 2 (the region's
/// width), J = w_s (2 − 2.5)² = 0.25, far above the optimum 0.0779.
#[test]
fn nominal_start_alone_stops_at_the_symmetric_point() {
    let case = fig_3_23_case(Weights {
        w_t: 1.0,
        w_s: 1.0,
        w_r: 0.2,
    });
    let poly = case.region.polytope();
    let p = formation::optimize::ReducedProblem::new(&case.input(&poly)).unwrap();
    let r = Sqp::new(SqpSettings::default())
        .unwrap()
        .solve(&p, &p.start(0.0))
        .unwrap();
    assert_eq!(r.status, SqpStatus::Converged);
    assert!(r.x[4].abs() < 1e-9 && (r.x[3] - 2.0).abs() < 1e-6, "{r:?}");
    assert!((r.objective - 0.25).abs() < 1e-6);
}

/// In the slot that holds the square only near θ_max (see
/// `too_narrow_region_is_infeasible`) a single SQP iteration per start
/// converges nowhere; the fallbacks (fixed-θ polish, phase 1) still return
/// a point inside and not below the optimum.
#[test]
fn phase_one_fallback_returns_a_feasible_point() {
    let settings = SqpSettings {
        max_iterations: 1,
        ..SqpSettings::default()
    };
    let mut case = fig_3_23_case(Weights {
        w_t: 1.0,
        w_s: 1.0,
        w_r: 0.2,
    });
    case.region = BoxRegion::axis([1.72, 2.0, 0.0], [2.28, 6.0, 4.0]);
    let (j, _, _) = case.grid_optimum().unwrap();
    let poly = case.region.polytope();
    let sol = optimize_formation(&case.input(&poly), &settings).unwrap();
    assert!(worst_violation(&poly, 0.0, &sol.vertices) <= 1e-7);
    assert!(sol.cost >= j - 1e-6, "{sol:?} vs {j}");
    assert!(sol.size >= 1.5 - 1e-12 && sol.rotation.abs() <= 1.2 + 1e-12);
}
