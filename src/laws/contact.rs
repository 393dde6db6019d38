//! Contact law: Hertz-Mindlin with Tsuji damping and Coulomb friction
//! (paper eqs. 7, A1, A2; SPEC section 2).
//!
//! For overlap `delta > 0` along the unit normal `n` (pointing from j to i):
//!
//! * `F_n = k_n delta^(3/2) + eta_n delta^(1/4) d(delta)/dt`, clamped at zero
//!   (no attraction) by default, acting on i along `+n`;
//! * `F_t = -k_t delta^(1/2) s - eta_t delta^(1/4) v_t` with the tangential
//!   spring `s` kept per contact, capped at `mu |F_n|`; when capped, `s` is
//!   reset so that the spring and damper reproduce the capped force exactly
//!   (`s = -(F_t + eta_t delta^(1/4) v_t)/(k_t delta^(1/2))`, as in LAMMPS).
//!
//! with `k_n = 4/3 sqrt(r_eff) E_eff`, `k_t = 8 sqrt(r_eff) G_eff`,
//! `eta_n = alpha sqrt(m_eff k_n)`, `eta_t = alpha sqrt(m_eff k_t)`.

use glam::DVec3;

/// Material of the grains.
#[derive(Debug, Clone, Copy)]
pub struct Material {
    /// Young's modulus, Pa.
    pub e: f64,
    /// Poisson ratio.
    pub nu: f64,
    /// Friction coefficient.
    pub mu: f64,
    /// Tsuji damping coefficient alpha.
    pub alpha: f64,
}

impl Material {
    /// Shear modulus G = E / (2 (1 + nu)), Pa.
    pub fn g(&self) -> f64 {
        self.e / (2.0 * (1.0 + self.nu))
    }
    /// E_eff of two grains of this material (eq. A2b), Pa.
    pub fn e_eff_pair(&self) -> f64 {
        self.e / (2.0 * (1.0 - self.nu * self.nu))
    }
    /// G_eff of two grains of this material (eq. A2c), Pa.
    pub fn g_eff_pair(&self) -> f64 {
        self.g() / (2.0 * (2.0 - self.nu))
    }
    /// E_eff and G_eff of a grain against the wall, Pa.
    pub fn wall_moduli(&self, rigid: bool) -> (f64, f64) {
        if rigid {
            (
                self.e / (1.0 - self.nu * self.nu),
                self.g() / (2.0 - self.nu),
            )
        } else {
            (self.e_eff_pair(), self.g_eff_pair())
        }
    }
}

/// Precomputed stiffness and damping of one contact (per pair, computed at
/// neighbour-list rebuild because they depend only on radii and masses).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PairCoeffs {
    /// k_n, N/m^1.5.
    pub kn: f64,
    /// k_t, N/m^1.5 (multiplies delta^1/2 * s).
    pub kt: f64,
    /// eta_n, kg/(s m^1/4).
    pub en: f64,
    /// eta_t, kg/(s m^1/4).
    pub et: f64,
}

impl PairCoeffs {
    /// From effective radius (m), mass (kg) and moduli (Pa).
    pub fn new(r_eff: f64, m_eff: f64, e_eff: f64, g_eff: f64, alpha: f64) -> Self {
        let sr = r_eff.sqrt();
        let kn = 4.0 / 3.0 * sr * e_eff;
        let kt = 8.0 * sr * g_eff;
        PairCoeffs {
            kn,
            kt,
            en: alpha * (m_eff * kn).sqrt(),
            et: alpha * (m_eff * kt).sqrt(),
        }
    }
}

/// Result of one contact evaluation.
#[derive(Debug, Clone, Copy)]
pub struct ContactForce {
    /// Total force on i (normal + tangential), N.
    pub force: DVec3,
    /// Tangential force on i, N.
    pub ft: DVec3,
    /// Tangential spring after the Coulomb cap, m.
    pub spring: DVec3,
}

/// A contact sub-model. The contact loop is generic over it (static
/// dispatch). The default is [`HertzMindlin`].
pub trait ContactModel: Sync + Send {
    /// Force for overlap `delta` (m) along unit normal `n`, normal relative
    /// velocity `vn = v_rel . n` (m/s, of i with respect to j at the contact
    /// point; negative when approaching), tangential relative velocity `vt`
    /// (m/s) and tangential spring `spring` (m, already in the tangent plane).
    fn force(
        &self,
        c: &PairCoeffs,
        delta: f64,
        n: DVec3,
        vn: f64,
        vt: DVec3,
        spring: DVec3,
    ) -> ContactForce;
}

/// Hertz-Mindlin with Tsuji damping and Coulomb friction (the paper's model).
#[derive(Debug, Clone, Copy)]
pub struct HertzMindlin {
    /// Friction coefficient mu.
    pub mu: f64,
    /// Clamp the normal force at zero.
    pub no_attraction: bool,
}

impl ContactModel for HertzMindlin {
    #[inline(always)]
    fn force(
        &self,
        c: &PairCoeffs,
        delta: f64,
        n: DVec3,
        vn: f64,
        vt: DVec3,
        spring: DVec3,
    ) -> ContactForce {
        let sd = delta.sqrt();
        let qd = sd.sqrt();
        // d(delta)/dt = -vn
        let mut fn_mag = c.kn * delta * sd - c.en * qd * vn;
        if self.no_attraction && fn_mag < 0.0 {
            fn_mag = 0.0;
        }
        let kt = c.kt * sd;
        let et = c.et * qd;
        let mut ft = -kt * spring - et * vt;
        let cap = self.mu * fn_mag.abs();
        let ft2 = ft.length_squared();
        let mut s = spring;
        if ft2 > cap * cap {
            let f_len = ft2.sqrt();
            ft *= cap / f_len;
            s = -(ft + et * vt) / kt;
        }
        ContactForce {
            force: fn_mag * n + ft,
            ft,
            spring: s,
        }
    }
}

/// Rotate a tangential spring into the plane normal to `n`, keeping its
/// length (the contact plane turns as the particles move).
#[inline(always)]
pub fn rotate_into_plane(s: DVec3, n: DVec3) -> DVec3 {
    let l2 = s.length_squared();
    if l2 == 0.0 {
        return s;
    }
    let p = s - s.dot(n) * n;
    let p2 = p.length_squared();
    if p2 == 0.0 {
        DVec3::ZERO
    } else {
        p * (l2 / p2).sqrt()
    }
}

/// Restitution coefficient predicted by the closed form
/// `alpha = sqrt(5) (-ln e) / sqrt(pi^2 + ln^2 e)` inverted for e.
pub fn restitution_from_alpha(alpha: f64) -> f64 {
    // -ln e = alpha pi / sqrt(5 - alpha^2)
    (-alpha * std::f64::consts::PI / (5.0 - alpha * alpha).sqrt()).exp()
}

/// Hertz contact duration of an undamped impact, s: `t_c = 2.868 (m_eff^2 /
/// (r_eff E_eff^2 v))^(1/5)` (= 2.9432 delta_max / v).
pub fn hertz_contact_time(r_eff: f64, m_eff: f64, e_eff: f64, v: f64) -> f64 {
    let dmax = (15.0 * m_eff * v * v / (16.0 * e_eff * r_eff.sqrt())).powf(0.4);
    2.943_21 * dmax / v
}
