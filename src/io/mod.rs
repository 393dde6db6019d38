//! Files: the run directory and its manifest, the time series and the
//! snapshots ([`output`]), NumPy `.npy` files ([`npy`]), checkpoints
//! ([`checkpoint`]) and the ParaView export ([`vtk`]).

pub mod checkpoint;
pub mod npy;
pub mod output;
pub mod vtk;
