//! Obstacle-free convex region generation (§3.5): IRIS and the hyperplane
//! union of Alg. 3.4.

mod polytope;

pub use polytope::Polytope;
mod union;

pub use union::{Row3, same_row, union_rows};
