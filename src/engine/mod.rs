//! The DEM engine: the simulation [`State`](state::State), the neighbour
//! search, force assembly and the integrators ([`stepper`]), the fluid
//! forcing built from the config and the bed-surface tracker.

pub mod fluid;
pub mod neighbor;
pub mod state;
pub mod stepper;
pub mod tracker;
