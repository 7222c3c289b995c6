//! The fast path of the formation optimization (infeasibility certificate,
//! large-QP pricing, warm start) against the reference path (as before
//! them) on the same inputs: the formation inputs recorded from
//! `agent bench plan` in the forest (`tests/data/forest-formation-inputs.txt`:
//! 30 steps at 6 and 24 UAVs, 6 at 96) and random open-field regions at
//! 96 UAVs. The decisions are the same: both infeasible, or the same
//! shape with centre, size and rotation within 1e-7 (the two paths add
//! QP rows in different orders, so the iterates differ by rounding; the
//! SQP stops at a step of 1e-9 relative).

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::formation::{Path, WarmStart, candidates};
use super::{FormationInput, FormationSolution, OptimizeError, SqpSettings, Weights};
use crate::region::Polytope;
use crate::shape::{Frame, ShapeKind};

/// One recorded input with its region (the text format of the recording:
/// kind, n, preferred, frame forward and right, waypoint, shrink, weights,
/// s_pref, s_lower, θ_pref, θ_max, c_sw, row count, then `a, b` per row).
struct Recorded {
    kind: ShapeKind,
    n: usize,
    preferred: ShapeKind,
    frame: Frame,
    waypoint: Vector3<f64>,
    region: Polytope<3>,
    scalars: [f64; 9],
}

impl Recorded {
    fn parse(line: &str) -> Self {
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|t| t.parse().expect("a number"))
            .collect();
        let kind = |x: f64| {
            if x == 0.0 {
                ShapeKind::Polygon
            } else {
                ShapeKind::Lattice
            }
        };
        let m = v[21] as usize;
        assert_eq!(v.len(), 22 + 4 * m, "row count");
        let mut region = Polytope::new();
        for r in 0..m {
            let o = 22 + 4 * r;
            region.a.push(Vector3::new(v[o], v[o + 1], v[o + 2]));
            region.b.push(v[o + 3]);
        }
        Self {
            kind: kind(v[0]),
            n: v[1] as usize,
            preferred: kind(v[2]),
            frame: Frame {
                forward: Vector3::new(v[3], v[4], v[5]),
                right: Vector3::new(v[6], v[7], v[8]),
            },
            waypoint: Vector3::new(v[9], v[10], v[11]),
            region,
            scalars: v[12..21].try_into().expect("nine scalars"),
        }
    }

    fn input(&self) -> FormationInput<'_> {
        let s = &self.scalars;
        FormationInput {
            kind: self.kind,
            n: self.n,
            frame: self.frame,
            waypoint: self.waypoint,
            region: &self.region,
            shrink: s[0],
            weights: Weights {
                w_t: s[1],
                w_s: s[2],
                w_r: s[3],
            },
            s_pref: s[4],
            s_lower: s[5],
            theta_pref: s[6],
            theta_max: s[7],
            switch_cost: s[8],
            preferred: self.preferred,
            prev_rotation: 0.0,
        }
    }
}

/// Asserts the same decision; returns whether it was a formation.
fn same(
    what: &str,
    fast: &Result<FormationSolution, OptimizeError>,
    reference: &Result<FormationSolution, OptimizeError>,
) -> bool {
    match (fast, reference) {
        (Ok(f), Ok(r)) => {
            assert_eq!(f.kind, r.kind, "{what}");
            let dc = (f.center - r.center).amax();
            let ds = (f.size - r.size).abs();
            let dt = (f.rotation - r.rotation).abs();
            assert!(
                dc <= 1e-7 && ds <= 1e-7 && dt <= 1e-7,
                "{what}: Δc {dc:e} Δs {ds:e} Δθ {dt:e}"
            );
            true
        }
        (Err(f), Err(r)) => {
            assert_eq!(f, r, "{what}");
            false
        }
        _ => panic!("{what}: fast {fast:?}, reference {reference:?}"),
    }
}

/// Runs a sequence of steps as the planner does: the fast path carries the
/// warm start of its previous solution; both paths see the same inputs.
/// Returns (formations, infeasible) counts.
fn replay(steps: &[Recorded]) -> (usize, usize) {
    let settings = SqpSettings::default();
    let mut warm: Option<WarmStart> = None;
    let (mut ok, mut infeasible) = (0, 0);
    for (k, r) in steps.iter().enumerate() {
        let inputs = [r.input()];
        let reference = candidates(&inputs, &settings, None, Path::Reference);
        let cold = candidates(&inputs, &settings, None, Path::Fast);
        let hot = candidates(&inputs, &settings, warm.as_ref(), Path::Fast);
        let what = format!("step {k} (n = {}, {} rows)", r.n, r.region.b.len());
        same(&format!("{what}, cold"), &cold, &reference);
        if same(&format!("{what}, warm"), &hot, &reference) {
            ok += 1;
        } else {
            infeasible += 1;
        }
        if let Ok(s) = hot {
            warm = Some(s.warm);
        }
    }
    (ok, infeasible)
}

#[test]
fn fast_path_makes_the_reference_decisions_on_recorded_forest_inputs() {
    let text = include_str!("../../tests/data/forest-formation-inputs.txt");
    let steps: Vec<Recorded> = text.lines().map(Recorded::parse).collect();
    for n in [6, 24, 96] {
        let run: Vec<Recorded> = text
            .lines()
            .map(Recorded::parse)
            .filter(|r| r.n == n)
            .collect();
        let (ok, infeasible) = replay(&run);
        // What the recording holds: the 96-gon never fits the forest's
        // regions (the certificate's case), 6 and 24 UAVs always do.
        match n {
            96 => assert_eq!((ok, infeasible), (0, run.len())),
            _ => assert_eq!((ok, infeasible), (run.len(), 0), "n = {n}"),
        }
    }
    assert_eq!(steps.len(), 66);
}

/// Open field at 96 UAVs: a box around the waypoint with random extra
/// planes, wide enough (or not) for the 96-gon of side ≥ 1 m (diameter
/// ≈ 30.6 m): thousands of rows per QP, feasible iterates (screening),
/// a warm start from the previous, slightly moved region.
#[test]
fn fast_path_makes_the_reference_decisions_at_96_uavs_in_open_field() {
    let mut rng = ChaCha8Rng::seed_from_u64(96);
    let mut steps = Vec::new();
    let mut centre = Vector3::new(0.0, 0.0, 10.0);
    for k in 0..12 {
        centre += Vector3::new(rng.random_range(0.0..1.0), rng.random_range(-0.5..0.5), 0.0);
        let half = if k % 4 == 3 {
            13.0 // too short along the heading: the certificate
        } else {
            rng.random_range(15.5..20.0)
        };
        let mut region = Polytope::from_box(
            &(centre - Vector3::new(half, half, 9.0)),
            &(centre + Vector3::new(half, half, 9.0)),
        );
        for _ in 0..rng.random_range(5..20) {
            let a = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-0.3..0.3),
            )
            .normalize();
            region.push(a, a.dot(&centre) + rng.random_range(14.0..25.0));
        }
        let frame = Frame::from_heading(rng.random_range(-0.3..0.3));
        steps.push(Recorded {
            kind: ShapeKind::Polygon,
            n: 96,
            preferred: ShapeKind::Polygon,
            frame,
            waypoint: centre + frame.forward * 2.0,
            region,
            // Table 4.1's weights and sizes, shrink 0.3, no switching.
            scalars: [0.3, 1.0, 0.5, 0.45, 1.4, 1.0, 0.0, 1.2, 0.0],
        });
    }
    let (ok, infeasible) = replay(&steps);
    assert!(
        ok >= 6 && infeasible >= 3,
        "{ok} formations, {infeasible} holds"
    );
}
