//! # bedload
//!
//! A Distinct Element Method simulator of gravel bedload transport, after
//! Ghasemi, Borhani, Viparelli & Hill, "Computational Simulations of Bed
//! Surface Variability and Particle Entrainment in a Gravel-bed River".
//!
//! Spheres interact through Hertz-Mindlin contacts with Tsuji damping and
//! Coulomb friction ([`contact`]), in a box periodic in x and y above a flat
//! wall ([`neighbor`]), driven by a one-way coupled log-law flow with drag,
//! shielding, buoyancy and added mass ([`fluid`]), integrated by RK4 or
//! velocity Verlet ([`stepper`]). [`run`] drives the paper's protocol and
//! writes a run directory ([`output`]). All quantities are SI.
//!
//! The library never prints; it logs through `tracing` and reports progress
//! through [`run::Observer`].

pub mod analysis;
pub mod checkpoint;
pub mod config;
pub mod contact;
pub mod error;
pub mod fluid;
pub mod neighbor;
pub mod npy;
pub mod output;
pub mod run;
pub mod setup;
pub mod sizes;
pub mod state;
pub mod stepper;

pub use config::Config;
pub use error::{InputError, RunError};
pub use state::State;
pub use stepper::Stepper;
