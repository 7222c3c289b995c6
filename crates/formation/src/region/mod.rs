//! Obstacle-free convex region generation (§3.5): IRIS and the hyperplane
//! union of Alg. 3.4.

mod polytope;

pub use polytope::Polytope;
