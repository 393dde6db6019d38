//! The simulation state: everything a checkpoint holds, in plain
//! serialisable structs. Steppers keep only scratch buffers.

use crate::engine::tracker::BedTracker;
use glam::DVec3;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// Phase of the run protocol (SPEC section 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// Gravity (and buoyancy) and contacts only, until at rest.
    Settle,
    /// Fluid on (or, for dry scenes, the main dynamics): spin-up + window.
    Flow,
    /// Done.
    Done,
}

impl Phase {
    pub fn name(self) -> &'static str {
        match self {
            Phase::Settle => "settle",
            Phase::Flow => "flow",
            Phase::Done => "done",
        }
    }
}

/// Particles (structure of arrays) and everything else that evolves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Centre positions, m (wrapped into the box at each neighbour rebuild).
    pub pos: Vec<DVec3>,
    /// Velocities, m/s.
    pub vel: Vec<DVec3>,
    /// Angular velocities, rad/s.
    pub omega: Vec<DVec3>,
    /// Radii, m.
    pub radius: Vec<f64>,
    /// Fixed (roughness) particles never move.
    pub fixed: Vec<bool>,
    /// Periodic image counters (x, y): unwrapped x = x + image.0 * Lx.
    pub image: Vec<[i32; 2]>,
    /// Force at the current state, N (needed by velocity Verlet's first kick).
    pub force: Vec<DVec3>,
    /// Torque at the current state, N m.
    pub torque: Vec<DVec3>,
    /// Tangential springs of particle pairs (i, j, spring in m), sorted.
    /// Synchronised from the stepper at checkpoints.
    pub springs: Vec<(u32, u32, DVec3)>,
    /// Tangential springs against the wall, per particle, m.
    pub wall_springs: Vec<DVec3>,
    /// Current phase.
    pub phase: Phase,
    /// Steps done since the start of the current phase.
    pub phase_step: u64,
    /// Steps done in total.
    pub step: u64,
    /// Bed-surface tracker.
    pub tracker: BedTracker,
    /// Random number generator (portable PCG64).
    pub rng: Pcg64,
    /// Output frames written in the flow phase.
    pub frames: u64,
}

impl State {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// A state from particle data.
    pub fn new(
        pos: Vec<DVec3>,
        vel: Vec<DVec3>,
        omega: Vec<DVec3>,
        radius: Vec<f64>,
        fixed: Vec<bool>,
        rng: Pcg64,
    ) -> Self {
        let n = pos.len();
        State {
            pos,
            vel,
            omega,
            radius,
            fixed,
            image: vec![[0, 0]; n],
            force: vec![DVec3::ZERO; n],
            torque: vec![DVec3::ZERO; n],
            springs: Vec::new(),
            wall_springs: vec![DVec3::ZERO; n],
            phase: Phase::Settle,
            phase_step: 0,
            step: 0,
            tracker: BedTracker::default(),
            rng,
            frames: 0,
        }
    }
}
