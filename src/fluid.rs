//! Fluid forcing (paper eqs. 8-11; SPEC section 3): a prescribed log-law mean
//! flow above a dynamically tracked zero-velocity plane, Drake-Calantoni drag
//! with Schmeeckle-Nelson shielding, buoyancy and added mass.
//!
//! * `u_f(z) = (u_tau/kappa) ln(zeta/z0)` for `zeta = z - z_zero + z0 > z0`,
//!   else 0, with `z0 = ks/30` and `z_zero = z_bed - z1`.
//! * `u_rel = (S u_f(z_c) - u_x, -u_y, -u_z)`: the shielding factor S
//!   multiplies the fluid part of the streamwise component only (eq. 11 read
//!   with the particle velocity outside the factor).
//! * `F_d = 1/2 rho_f A (24 nu/d + 4 sqrt(nu |u_rel|/d) + 0.4 |u_rel|) u_rel`,
//!   which is `1/2 rho_f c_d A |u_rel| u_rel` with
//!   `c_d = 24/Re + 4/sqrt(Re) + 0.4`, finite as `u_rel -> 0`.
//! * Buoyancy `-rho_f V g` and added mass `(m + c_m rho_f V) du/dt` are
//!   applied by the integrator (they do not depend on the flow).

use crate::config::{Config, Profile, TrackerCriterion};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// A fluid forcing model: the force on one free particle. The stepper is
/// generic over it. The default is [`LogLawFlow`].
pub trait FluidForcing: Sync + Send {
    /// Hydrodynamic force (drag), N, on a particle of diameter `d` (m) at
    /// centre `p` (m) moving with `v` (m/s), with shielding factor `s` in
    /// [0, 1] and zero plane `z_zero` (m).
    fn force(&self, p: DVec3, v: DVec3, d: f64, s: f64, z_zero: f64) -> DVec3;
    /// Mean streamwise fluid velocity at height z, m/s.
    fn velocity(&self, z: f64, z_zero: f64) -> f64;
}

/// Log-law mean flow with Drake-Calantoni drag.
#[derive(Debug, Clone, Copy)]
pub struct LogLawFlow {
    /// Shear velocity u_tau, m/s.
    pub u_tau: f64,
    /// von Karman constant.
    pub kappa: f64,
    /// Roughness length z0 = ks/30, m.
    pub z0: f64,
    /// Fluid density, kg/m^3.
    pub rho_f: f64,
    /// Kinematic viscosity, m^2/s.
    pub nu: f64,
    /// Drag on.
    pub drag: bool,
    /// Still water (u_f = 0 everywhere).
    pub still: bool,
}

impl LogLawFlow {
    /// From a config.
    pub fn from_config(c: &Config) -> Self {
        LogLawFlow {
            u_tau: if c.flow.profile == Profile::Still {
                0.0
            } else {
                c.u_tau()
            },
            kappa: c.flow.kappa,
            z0: c.flow.ks_d50 * c.particles.size.d50 / 30.0,
            rho_f: c.flow.density,
            nu: c.flow.viscosity,
            drag: c.flow.drag,
            still: c.flow.profile == Profile::Still,
        }
    }
}

/// Drag force, N, for relative velocity `u_rel` (fluid minus particle, m/s).
#[inline(always)]
pub fn drag_force(u_rel: DVec3, d: f64, rho_f: f64, nu: f64) -> DVec3 {
    let u = u_rel.length();
    let area = std::f64::consts::FRAC_PI_4 * d * d;
    0.5 * rho_f * area * (24.0 * nu / d + 4.0 * (nu * u / d).sqrt() + 0.4 * u) * u_rel
}

impl FluidForcing for LogLawFlow {
    #[inline(always)]
    fn velocity(&self, z: f64, z_zero: f64) -> f64 {
        if self.still {
            return 0.0;
        }
        let zeta = z - z_zero + self.z0;
        if zeta > self.z0 {
            self.u_tau / self.kappa * (zeta / self.z0).ln()
        } else {
            0.0
        }
    }

    #[inline(always)]
    fn force(&self, p: DVec3, v: DVec3, d: f64, s: f64, z_zero: f64) -> DVec3 {
        if !self.drag {
            return DVec3::ZERO;
        }
        let uf = self.velocity(p.z, z_zero);
        let u_rel = DVec3::new(s * uf - v.x, -v.y, -v.z);
        drag_force(u_rel, d, self.rho_f, self.nu)
    }
}

/// Schmeeckle-Nelson shielding factor for streamwise gap `l_d` (m) and
/// protrusion of the upstream particle's top above this one's `h_p` (m):
/// 1 when `h_p <= 0`, else `erf((l_d - h_p)/(5 h_p))` clamped to [0, 1].
#[inline(always)]
pub fn shielding_factor(l_d: f64, h_p: f64) -> f64 {
    if h_p <= 0.0 {
        1.0
    } else {
        libm::erf((l_d - h_p) / (5.0 * h_p)).clamp(0.0, 1.0)
    }
}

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
