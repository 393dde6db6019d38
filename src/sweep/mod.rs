//! Sweeps: many runs on one shared bed (the paper's Table 2), their
//! specification and planning.

pub mod spec;

pub use spec::{plan, RunRequest, SweepSpec};
