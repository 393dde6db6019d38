//! Analysis of run directories (paper section 4; SPEC section 6).
//!
//! - [`stats`]: pure statistics on slices (moments, density histograms,
//!   Gaussian and Laplace fits, goodness of fit, eq. 15 and eq. 18 fits,
//!   Brownlie).
//! - reading a run directory: [`RunData`], [`Manifest`] (in
//!   [`crate::io::rundir`], re-exported here).
//! - [`single`]: per-run analysis ([`analyze_run`]): orchestration only;
//!   computation in [`transport`] (eqs. 12-14), [`surface`] (section 4.2)
//!   and [`entrainment`] (section 4.3, eq. 19); parameters and results in
//!   [`summary`] ([`AnalysisParams`], [`Summary`]); output (CSVs and Figs.
//!   3a, 5, 6, 8) in the private `report`.
//! - [`uncertainty`]: block-bootstrap intervals of a run's Table 3 numbers.
//! - [`aggregate`](mod@aggregate): across runs (Tables 3, 4; Figs. 4a, 4b, 7, 9).
//! - [`classes`]: per-class statistics of a grain mixture (q*_i, surface
//!   fractions, p_e,i; beyond the paper).
//! - [`paper`]: the paper's runs, results and the published relations.
//! - [`tracers`]: tracers marked and followed in a run; [`exner_check`]:
//!   the probabilistic Exner tracer model ([`crate::exner`]) fed by a run's
//!   closures against those tracers (docs/exner.md).
//!
//! See docs/analysis.md for every definition, default and output file.

// `!(x > 0.0)` is used on purpose throughout: unlike `x <= 0.0` it also
// rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod aggregate;
pub mod classes;
pub mod entrainment;
pub mod exner_check;
pub mod paper;
mod plot;
pub mod readings;
mod report;
pub mod single;
pub mod stats;
pub mod summary;
pub mod surface;
pub mod tracers;
pub mod transport;
pub mod uncertainty;

pub use crate::io::rundir::{is_run_finished, run_status, Manifest, RunData};
pub use aggregate::{aggregate, aggregate_with, Aggregate, AggregateOptions, AggregateRow};
pub use single::{
    analyze_data, analyze_data_to, analyze_run, stored_summary, AnalysisParams, HeightRef, Summary,
};

#[cfg(test)]
mod tests;
