//! The physics laws: pure functions and small types (SI units) that import
//! nothing else of the crate and never see the configuration schema.
//!
//! - [`contact`]: Hertz-Mindlin contacts with Tsuji damping and Coulomb
//!   friction (paper eqs. 7, A1, A2), material mixing rules.
//! - [`fluid`]: the log law, Drake-Calantoni drag, Schmeeckle-Nelson
//!   shielding (eqs. 8-11).
//! - [`sizes`]: grain-size distributions and their medians.
//! - [`transport`]: the threshold velocity of eq. 17.

pub mod contact;
pub mod fluid;
pub mod sizes;
pub mod transport;
