//! Fluid-force laws (paper eqs. 8-11; SPEC section 3), as pure functions:
//! the log law, the Drake-Calantoni drag and the Schmeeckle-Nelson
//! shielding factor. SI units throughout.

use glam::DVec3;

/// Log-law mean velocity, m/s, at height `h` (m) above the zero-velocity
/// plane: `(u_tau/kappa) ln(zeta/z0)` with `zeta = h + z0`, and 0 where
/// `zeta <= z0`. `u_tau` shear velocity (m/s), `kappa` von Karman constant,
/// `z0` roughness length (m).
#[inline(always)]
pub fn log_law_velocity(h: f64, u_tau: f64, kappa: f64, z0: f64) -> f64 {
    let zeta = h + z0;
    if zeta > z0 {
        u_tau / kappa * (zeta / z0).ln()
    } else {
        0.0
    }
}

/// Drag force, N, for relative velocity `u_rel` (fluid minus particle, m/s).
#[inline(always)]
pub fn drag_force(u_rel: DVec3, d: f64, rho_f: f64, nu: f64) -> DVec3 {
    let u = u_rel.length();
    let area = std::f64::consts::FRAC_PI_4 * d * d;
    0.5 * rho_f * area * (24.0 * nu / d + 4.0 * (nu * u / d).sqrt() + 0.4 * u) * u_rel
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
