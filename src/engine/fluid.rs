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
//!
//! Beyond the paper (both off by default; with them off the force is the
//! paper's to the bit):
//! * lift `F_L = 1/2 rho_f C_L A (u_top^2 - u_bottom^2)` upward (Wiberg &
//!   Smith 1985), with the streamwise fluid velocities at the grain's top
//!   and bottom, each shielded like the drag's;
//! * a fluctuating fluid velocity `u'` per grain (from the state, advanced
//!   once per step by the stepper) added to the mean flow before the
//!   shielding factor: `u_fluid = S (u_f(z) + u'_x, u'_y, u'_z)`.

use crate::config::{Config, Profile};
use crate::laws::fluid::{drag_force, lift_force, log_law_velocity};
use glam::DVec3;

/// A fluid forcing model: the force on one free particle. The stepper is
/// generic over it. The default is [`LogLawFlow`].
pub trait FluidForcing: Sync + Send {
    /// Hydrodynamic force (drag and, if on, lift), N, on a particle of
    /// diameter `d` (m) at centre `p` (m) moving with `v` (m/s), with
    /// shielding factor `s` in [0, 1], zero plane `z_zero` (m) and
    /// fluctuating fluid velocity `u_turb` (m/s; zero without turbulence).
    fn force(&self, p: DVec3, v: DVec3, d: f64, s: f64, z_zero: f64, u_turb: DVec3) -> DVec3;
    /// Mean streamwise fluid velocity at height z, m/s.
    fn velocity(&self, z: f64, z_zero: f64) -> f64;
    /// Shear velocity u_tau, m/s (scales the turbulent fluctuations).
    fn u_tau(&self) -> f64;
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
    /// Depth z1 of the zero-velocity plane below the tracked bed surface, m.
    pub z1: f64,
    /// Fluid density, kg/m^3.
    pub rho_f: f64,
    /// Kinematic viscosity, m^2/s.
    pub nu: f64,
    /// Drag on.
    pub drag: bool,
    /// Still water (u_f = 0 everywhere).
    pub still: bool,
    /// Lift coefficient C_L (0: no lift, the paper's model).
    pub lift: f64,
}

impl LogLawFlow {
    /// From a config, with the log law's length unit `length` (m,
    /// [`Config::flow_length`]): z0 = `ks_d50` length / 30, z1 = `z1_d50`
    /// length.
    pub fn from_config(c: &Config, length: f64) -> Self {
        LogLawFlow {
            u_tau: if c.flow.profile == Profile::Still {
                0.0
            } else {
                c.u_tau()
            },
            kappa: c.flow.kappa,
            z0: c.flow.ks_d50 * length / 30.0,
            z1: c.flow.z1_d50 * length,
            rho_f: c.flow.density,
            nu: c.flow.viscosity,
            drag: c.flow.drag,
            still: c.flow.profile == Profile::Still,
            lift: if c.flow.lift.enabled {
                c.flow.lift.coefficient
            } else {
                0.0
            },
        }
    }
}

impl FluidForcing for LogLawFlow {
    fn u_tau(&self) -> f64 {
        self.u_tau
    }

    #[inline(always)]
    fn velocity(&self, z: f64, z_zero: f64) -> f64 {
        if self.still {
            return 0.0;
        }
        log_law_velocity(z - z_zero, self.u_tau, self.kappa, self.z0)
    }

    #[inline(always)]
    fn force(&self, p: DVec3, v: DVec3, d: f64, s: f64, z_zero: f64, u_turb: DVec3) -> DVec3 {
        let mut f = DVec3::ZERO;
        if self.drag {
            let uf = self.velocity(p.z, z_zero);
            let u_rel = if u_turb == DVec3::ZERO {
                // the paper's model, operation for operation
                DVec3::new(s * uf - v.x, -v.y, -v.z)
            } else {
                DVec3::new(
                    s * (uf + u_turb.x) - v.x,
                    s * u_turb.y - v.y,
                    s * u_turb.z - v.z,
                )
            };
            f = drag_force(u_rel, d, self.rho_f, self.nu);
        }
        if self.lift > 0.0 {
            let r = 0.5 * d;
            let top = s * (self.velocity(p.z + r, z_zero) + u_turb.x);
            let bottom = s * (self.velocity(p.z - r, z_zero) + u_turb.x);
            f.z += lift_force(top, bottom, d, self.rho_f, self.lift);
        }
        f
    }
}
