//! Transport thresholds (paper eq. 17; SPEC section 6), as pure functions.
//! SI units throughout.

/// The paper's a_u of eq. 17 (dimensionless).
pub const A_U: f64 = 5.0;
/// The paper's tau_c* of eq. 17 and eq. 18 (dimensionless).
pub const TAU_C_STAR: f64 = 0.051;

/// Reference shear velocity u_tauc = sqrt(tau_c* (rho_s - rho_f) g d50 /
/// rho_f) (m/s) and threshold velocity u_th = a_u (u_tau - u_tauc) (m/s),
/// eq. 17. Returns `(u_tauc, u_th)`.
///
/// `u_tau` shear velocity (m/s), `tau_c_star` critical Shields number
/// (dimensionless), `rho_s` and `rho_f` grain and fluid densities (kg/m^3),
/// `g` gravity magnitude (m/s^2), `d50` median diameter (m), `a_u`
/// coefficient (dimensionless).
///
/// The operation order, tau_c* ((rho_s - rho_f) g d50) / rho_f, is the one
/// every output was produced with; do not reorder it.
#[inline]
pub fn threshold_velocity(
    u_tau: f64,
    tau_c_star: f64,
    rho_s: f64,
    rho_f: f64,
    g: f64,
    d50: f64,
    a_u: f64,
) -> (f64, f64) {
    let shields_scale = (rho_s - rho_f) * g * d50;
    let u_tauc = (tau_c_star * shields_scale / rho_f).sqrt();
    (u_tauc, a_u * (u_tau - u_tauc))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// tau* = 0.1044, d50 = 7.1 mm: tau0 = 0.1044 * 1650 * 9.81 * 0.0071
    /// = 11.998 Pa, u_tau = sqrt(tau0 / 1000) = 0.109536 m/s; u_tauc =
    /// sqrt(0.051 * 1650 * 9.81 * 0.0071 / 1000) = sqrt(0.00586113) =
    /// 0.076558 m/s; u_th = 5 (0.109536 - 0.076558) = 0.164889 m/s.
    #[test]
    fn eq17_by_hand() {
        let u_tau = (0.1044_f64 * 1650.0 * 9.81 * 0.0071 / 1000.0).sqrt();
        let (utc, uth) = threshold_velocity(u_tau, 0.051, 2650.0, 1000.0, 9.81, 0.0071, 5.0);
        assert!((utc - 0.076558).abs() < 1e-6, "{utc}");
        assert!((uth - 0.164889).abs() < 1e-5, "{uth}");
        // below the threshold u_th is negative
        let (_, low) = threshold_velocity(0.05, 0.051, 2650.0, 1000.0, 9.81, 0.0071, 5.0);
        assert!((low - 5.0 * (0.05 - 0.076558)).abs() < 1e-5, "{low}");
    }
}
