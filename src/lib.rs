//! # bedload
//!
//! A Distinct Element Method simulator of gravel bedload transport, after
//! Ghasemi, Borhani, Viparelli & Hill, "Computational Simulations of Bed
//! Surface Variability and Particle Entrainment in a Gravel-bed River".
//!
//! The layers, from the bottom up (each imports only the ones above it in
//! this list):
//!
//! - [`laws`]: the physics as pure functions (contacts, drag, log law,
//!   shielding, size distributions);
//! - [`config`]: the versioned TOML configuration, presets and checks;
//! - [`engine`]: the state, neighbour search, force assembly, integrators;
//! - [`io`]: run directories, manifest, series, snapshots, checkpoints, VTK;
//! - [`protocol`]: fill, settle, roughen, flow; the run driver;
//! - [`analysis`]: the paper's statistics, tables and figures;
//! - [`sweep`]: many runs on one bed.
//!
//! Beside them, [`exner`] is the probabilistic Exner tracer model: pure
//! numerics that import nothing of the crate (used by
//! [`analysis::exner_check`]).
//!
//! All quantities are SI. The library never prints; it logs through
//! `tracing` and reports progress through [`protocol::run::Observer`].

pub mod analysis;
pub mod config;
pub mod engine;
pub mod error;
pub mod exner;
pub mod io;
pub mod laws;
pub mod protocol;
pub mod sweep;

pub use config::Config;
pub use engine::state::State;
pub use engine::stepper::Stepper;
pub use error::{InputError, RunError};
