//! Obstacle-free convex region generation (§3.5): IRIS and the hyperplane
//! union of Alg. 3.4.

pub(crate) mod conic;
mod ellipsoid;
mod error;
mod faces;
mod iris;
mod mvie;
mod mvie_dense;
mod polytope;
mod rows;
mod seidel;
mod separate;
mod union;

pub use ellipsoid::{Ellipsoid, unit_ball_volume};
pub use error::RegionError;
pub use faces::{Facet, facets, section};
pub use iris::{IrisRegion, IrisSettings, Obstacles, iris, iris_from};
pub use mvie::{MvieObjective, MvieSettings, mvie, mvie_from, mvie_warm};
pub use polytope::Polytope;
pub use rows::{canonical, from_rows, remove_redundant, shrink, to_rows};
pub use union::{Row3, same_row, union_rows};
