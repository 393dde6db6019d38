//! Files: the run directory, its manifest and its data in memory
//! ([`rundir`]), the time series and the snapshots ([`output`]), NumPy
//! `.npy` files ([`npy`]), checkpoints ([`checkpoint`]), the ParaView
//! export ([`vtk`]) and the LAMMPS / OVITO formats ([`lammps`]). `io` imports nothing from `analysis`.

pub mod checkpoint;
pub mod lammps;
pub mod npy;
pub mod output;
pub mod rundir;
pub mod vtk;
