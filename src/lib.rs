pub fn x() {}
pub mod analysis;
pub mod npy;
