//! The command-line front end's modules (the binary only): the analysis,
//! export and sweep commands, and the benchmark.

pub mod bench;
pub mod commands;
