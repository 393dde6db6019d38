//! The command-line front end's modules (the binary only): the analysis
//! and sweep commands, the exports (ParaView, LAMMPS / OVITO), the benchmark, the progress display, the
//! wall-time estimates and the run summary's bed level.

pub mod bench;
pub mod commands;
pub mod estimate;
pub mod export;
pub mod progress;
pub mod summary;
