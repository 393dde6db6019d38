//! The DEM engine: the simulation [`State`](state::State), the neighbour
//! search, the forcing terms, force assembly and the integrators
//! ([`stepper`]), and the bed-surface tracker.

pub mod fluid;
pub mod forces;
pub mod forcing;
pub mod kernel;
pub mod neighbor;
pub mod stage;
pub mod state;
pub mod stepper;
pub mod tracker;
