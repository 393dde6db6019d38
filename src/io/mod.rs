//! Files: the run directory, its manifest and its data in memory
//! ([`rundir`]), the time series and the snapshots ([`output`]), NumPy
//! `.npy` files ([`npy`]), checkpoints ([`checkpoint`]), the ParaView
//! export ([`vtk`]), the LAMMPS / OVITO formats ([`lammps`]) and the run
//! lock ([`lock`]). `io` imports nothing from `analysis`.

pub mod checkpoint;
pub mod lammps;
pub mod lock;
pub mod npy;
pub mod output;
pub mod rundir;
pub mod vtk;
