//! The paper's protocol (section 3.3): fill, settle, roughen, flow as named
//! phases ([`phases`], [`flow`]), with the time-step check and the blow-up
//! guard ([`checks`]) and every check that can be made before a run
//! ([`preflight`]); the driver that writes a run directory and resumes it
//! ([`run`]), reporting to an [`observer::Observer`].

pub mod checks;
pub mod flow;
pub mod observer;
pub mod phases;
pub mod preflight;
pub mod run;
pub mod setup;
pub mod summary;
