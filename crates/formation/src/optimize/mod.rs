//! Formation optimization (§3.6, eq. 3-13 … 3-18): a general SQP solver
//! over the [`NlpProblem`] trait, the formation problem in its reduced
//! five-variable and thesis `3n + 5` forms, and the entry points
//! [`optimize_formation`] and [`optimize_candidates`].

mod dense_qp;
#[cfg(test)]
mod dense_qp_tests;
#[cfg(test)]
mod fast_path_tests;
mod formation;
mod input;
mod problem;
mod qp;
mod qp_data;
mod sqp;

pub use formation::{
    FormationSolution, Formulation, WarmStart, optimize_candidates, optimize_candidates_warm,
    optimize_formation, optimize_formation_in,
};
pub use input::{FormationInput, OptimizeError, ROTATION_KEEP, Weights};
pub use problem::{ReducedProblem, VertexProblem};
pub use sqp::{NlpProblem, Sqp, SqpError, SqpResult, SqpSettings, SqpStatus};
