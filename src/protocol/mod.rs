//! The paper's protocol (section 3.3): fill, settle, roughen, flow, with the
//! time-step check and the blow-up guard; the driver that writes a run
//! directory and resumes it.

pub mod run;
pub mod setup;
