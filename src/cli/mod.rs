//! The command-line front end's modules (the binary only): the analysis,
//! export and sweep commands, the benchmark, the progress display, the
//! wall-time estimates and the run summary's bed level.

pub mod bench;
pub mod commands;
pub mod estimate;
pub mod exner;
pub mod progress;
pub mod summary;
