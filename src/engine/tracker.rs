//! The bed-surface tracker (paper section 3.3; SPEC section 3): the
//! highest bed-particle top in each of a few bins along x; the zero plane
//! of the flow follows their mean.

use crate::config::TrackerCriterion;
use crate::engine::fluid::{FluidForcing, LogLawFlow};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// State of the bed-surface tracker (part of the simulation state).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BedTracker {
    /// Highest bed-particle top per x bin, m.
    pub bins: Vec<f64>,
    /// Bed surface z_bed = mean of the bins, m.
    pub z_bed: f64,
}

impl BedTracker {
    /// Update from particle tops. `counts(i)` says whether particle i is bed.
    /// Bins with no bed particle keep their previous value.
    pub fn update(
        &mut self,
        nbins: usize,
        lx: f64,
        pos: &[DVec3],
        radius: &[f64],
        counts: impl Fn(usize) -> bool,
    ) {
        let mut best = vec![f64::NEG_INFINITY; nbins];
        for (i, p) in pos.iter().enumerate() {
            if !counts(i) {
                continue;
            }
            let x = p.x.rem_euclid(lx);
            let b = ((x / lx * nbins as f64) as usize).min(nbins - 1);
            best[b] = best[b].max(p.z + radius[i]);
        }
        if self.bins.len() != nbins {
            self.bins = vec![0.0; nbins];
            // first call: bins with nothing get the overall max
            let m = best.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            for b in best.iter_mut() {
                if !b.is_finite() {
                    *b = if m.is_finite() { m } else { 0.0 };
                }
            }
        }
        for (b, v) in self.bins.iter_mut().zip(best) {
            if v.is_finite() {
                *b = v;
            }
        }
        self.z_bed = self.bins.iter().sum::<f64>() / nbins as f64;
    }
}

/// Which particles count as bed during flow.
pub fn tracker_counts(
    crit: TrackerCriterion,
    flow: &LogLawFlow,
    u_th: f64,
    z_zero: f64,
    p: DVec3,
    v: DVec3,
    fixed: bool,
) -> bool {
    if fixed {
        return true;
    }
    match crit {
        TrackerCriterion::Fluid => v.x < flow.velocity(p.z, z_zero),
        TrackerCriterion::Threshold => v.x < u_th,
    }
}
