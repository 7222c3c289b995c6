//! The flight log of a mission and what is computed from it: the JSON-line
//! events that `worldsim` and `agent` print for the launcher ([`events`]),
//! the output files of DESIGN §8 ([`files`]) and a finished run read back
//! from them ([`run`]), the metrics of chapters 4 and 5 ([`metrics`]), the
//! figures of chapter 4 as SVG ([`plots`], with the plane [`geometry`] of
//! the cuts, drawn with [`svg`]), the self-contained `report.html`
//! ([`html`]), the 3-D recording `flight.mcap` ([`recording`]), the
//! sensitivity analysis of chapter 5 ([`sweep`]), the Monte-Carlo campaign
//! over random worlds ([`campaign`]), and the processes' logs on stderr
//! ([`logs`]).
#![warn(missing_docs)]

pub mod campaign;
pub mod events;
pub mod files;
pub mod geometry;
pub mod html;
pub mod logs;
pub mod metrics;
pub mod plots;
pub mod recording;
pub mod run;
pub mod svg;
pub mod sweep;

use std::path::PathBuf;

/// Errors of reading a run directory and writing plots or reports.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A file's content is not what the run should have written.
    #[error("{}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}
