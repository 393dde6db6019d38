//! The named stages of a step, their wall-clock timing and per-step
//! diagnostics.

use std::time::Duration;

/// The named stages of a step (plus outputs, timed by the driver).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Neighbor,
    Fluid,
    Contacts,
    Integrate,
    Output,
}

impl Stage {
    pub const ALL: [Stage; 5] = [
        Stage::Neighbor,
        Stage::Fluid,
        Stage::Contacts,
        Stage::Integrate,
        Stage::Output,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Stage::Neighbor => "neighbour list",
            Stage::Fluid => "fluid",
            Stage::Contacts => "contacts",
            Stage::Integrate => "integrate",
            Stage::Output => "outputs",
        }
    }
}

/// Wall-clock time spent per stage.
#[derive(Debug, Clone, Default)]
pub struct StageTimes {
    pub t: [Duration; 5],
}

impl StageTimes {
    pub fn add(&mut self, s: Stage, d: Duration) {
        self.t[s as usize] += d;
    }
    pub fn get(&self, s: Stage) -> Duration {
        self.t[s as usize]
    }
    pub fn total(&self) -> Duration {
        self.t.iter().sum()
    }
}

/// Per-step diagnostics.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepStats {
    /// Largest overlap, m.
    pub max_overlap: f64,
    /// Touching pairs (incl. wall).
    pub contacts: usize,
}
