//! The command-line front end's modules (the binary only): the analysis
//! and sweep commands (and the sweep's SLURM submission and stages), the
//! exports (ParaView, LAMMPS / OVITO), the benchmark, the progress display,
//! the wall-time estimates, the validation report, the run summary's bed
//! level and the thread count.

pub mod bench;
pub mod commands;
pub mod estimate;
pub mod exner;
pub mod export;
pub mod progress;
pub mod report;
pub mod slurm;
pub mod summary;
pub mod threads;
