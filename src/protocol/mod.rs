//! The paper's protocol (section 3.3): fill, settle, roughen, flow, with the
//! time-step check and the blow-up guard; the driver that writes a run
//! directory and resumes it; the checks made before a run.

pub mod preflight;
pub mod run;
pub mod setup;
