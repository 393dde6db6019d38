//! Progress reporting: the library never prints; a run reports to an
//! [`Observer`].

use crate::engine::state::Phase;

/// Progress information passed to an [`Observer`].
#[derive(Debug, Clone)]
pub struct Progress {
    pub phase: Phase,
    /// Simulated time in this phase, s.
    pub phase_time: f64,
    /// Expected end of this phase, s (settle: its maximum).
    pub phase_end: f64,
    pub step: u64,
    /// Mean kinetic energy per particle, J (settle only; else NaN).
    pub ke_per_particle: f64,
    /// Latest q* (flow only; else NaN).
    pub q_star: f64,
    /// Particles moving (u_x > u_th) at the latest output.
    pub moving: usize,
    /// Settle: `settle.ke_threshold`, J: the phase ends when
    /// `ke_per_particle` falls below it (else NaN).
    pub ke_threshold: f64,
    /// Earliest end of this phase, s (settle: `settle.min_time`; else 0).
    pub phase_min: f64,
    /// Simulated length of the flow phase (t_s + T), s, in every phase: what
    /// a whole-run estimate needs.
    pub flow_end: f64,
}

/// Receives progress; the library never prints. All methods have no-op defaults.
pub trait Observer {
    fn progress(&mut self, _p: &Progress) {}
    fn phase_started(&mut self, _phase: Phase, _expected_duration: f64) {}
    fn note(&mut self, _msg: &str) {}
}

/// An observer that ignores everything.
pub struct Silent;
impl Observer for Silent {}
