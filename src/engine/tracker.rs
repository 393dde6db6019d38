//! The bed-surface tracker (paper section 3.3; SPEC section 3): the
//! highest bed-particle top in each of a few bins along x; the zero plane
//! of the flow follows their mean.

use crate::config::{TrackerCriterion, TrackerHeight};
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
        self.update_at(nbins, lx, pos, radius, TrackerHeight::Top, counts)
    }

    /// [`BedTracker::update`] with the particle height `height` (top or
    /// centre).
    pub fn update_at(
        &mut self,
        nbins: usize,
        lx: f64,
        pos: &[DVec3],
        radius: &[f64],
        height: TrackerHeight,
        counts: impl Fn(usize) -> bool,
    ) {
        let top = height == TrackerHeight::Top;
        let mut best = vec![f64::NEG_INFINITY; nbins];
        for (i, p) in pos.iter().enumerate() {
            if !counts(i) {
                continue;
            }
            let x = p.x.rem_euclid(lx);
            let b = ((x / lx * nbins as f64) as usize).min(nbins - 1);
            let h = if top { p.z + radius[i] } else { p.z };
            best[b] = best[b].max(h);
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
        TrackerCriterion::Speed => v.length() < flow.velocity(p.z, z_zero),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_take_the_highest_bed_top_or_centre() {
        // two bins of 0.1 m; grains of radius 1 cm at heights 0.05 and 0.08
        // in bin 0, 0.06 in bin 1; the 0.08 one is not bed
        let pos = [
            DVec3::new(0.02, 0.0, 0.05),
            DVec3::new(0.07, 0.0, 0.08),
            DVec3::new(0.15, 0.0, 0.06),
        ];
        let r = [0.01; 3];
        let mut t = BedTracker::default();
        t.update(2, 0.2, &pos, &r, |i| i != 1);
        assert_eq!(t.bins, vec![0.05 + 0.01, 0.06 + 0.01]);
        assert!((t.z_bed - 0.065).abs() < 1e-15);
        let mut c = BedTracker::default();
        c.update_at(2, 0.2, &pos, &r, TrackerHeight::Centre, |i| i != 1);
        assert_eq!(c.bins, vec![0.05, 0.06]);
        // a bin with no bed grain keeps its value
        t.update(2, 0.2, &pos, &r, |i| i == 0);
        assert_eq!(t.bins, vec![0.05 + 0.01, 0.06 + 0.01]);
    }

    #[test]
    fn the_speed_criterion_counts_a_grain_moving_sideways() {
        let flow = LogLawFlow {
            u_tau: 0.1,
            kappa: 0.41,
            z0: 1e-3,
            z1: 2e-3,
            rho_f: 1000.0,
            nu: 1e-6,
            drag: true,
            still: false,
            lift: 0.0,
        };
        let p = DVec3::new(0.0, 0.0, 0.02);
        let uf = flow.velocity(p.z, 0.0); // 0.1/0.41 ln(21) = 0.7426 m/s
        assert!((uf - 0.1 / 0.41 * 21f64.ln()).abs() < 1e-12);
        // slower than the fluid downstream, fast across: bed by u_x, not by |u|
        let v = DVec3::new(0.5 * uf, uf, 0.0);
        let counts = |c| tracker_counts(c, &flow, 0.2, 0.0, p, v, false);
        assert!(counts(TrackerCriterion::Fluid));
        assert!(!counts(TrackerCriterion::Speed));
        assert!(!counts(TrackerCriterion::Threshold));
        assert!(tracker_counts(
            TrackerCriterion::Speed,
            &flow,
            0.2,
            0.0,
            p,
            v,
            true
        ));
    }
}
