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

use crate::config::{Config, Profile};
use crate::laws::fluid::{drag_force, log_law_velocity};
use glam::DVec3;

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

impl FluidForcing for LogLawFlow {
    #[inline(always)]
    fn velocity(&self, z: f64, z_zero: f64) -> f64 {
        if self.still {
            return 0.0;
        }
        log_law_velocity(z - z_zero, self.u_tau, self.kappa, self.z0)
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
