//! Contact law: Hertz-Mindlin with Tsuji damping and Coulomb friction
//! (paper eqs. 7, A1, A2; SPEC section 2), composed from sub-models.
//!
//! For overlap `delta > 0` along the unit normal `n` (pointing from j to i):
//!
//! * normal ([`NormalForce`], default [`Hertz`]) minus damping ([`Damping`],
//!   default [`Tsuji`]): `F_n = k_n delta^(3/2) + eta_n delta^(1/4)
//!   d(delta)/dt`, clamped at zero (no attraction) by default, acting on i
//!   along `+n`;
//! * tangential ([`Tangential`], default [`MindlinCoulomb`]):
//!   `F_t = -k_t delta^(1/2) s - eta_t delta^(1/4) v_t` with the tangential
//!   spring `s` kept per contact, capped at `mu |F_n|`; when capped, `s` is
//!   reset so that the spring and damper reproduce the capped force exactly
//!   (`s = -(F_t + eta_t delta^(1/4) v_t)/(k_t delta^(1/2))`, as in LAMMPS);
//! * rolling resistance ([`Rolling`], default [`NoRolling`], the paper's;
//!   [`Epsd`] beyond the paper).
//!
//! with `k_n = 4/3 sqrt(r_eff) E_eff`, `k_t = 8 sqrt(r_eff) G_eff`,
//! `eta_n = alpha sqrt(m_eff k_n)`, `eta_t = alpha sqrt(m_eff k_t)`
//! ([`PairCoeffs`]), and the effective moduli from the mixing rules of
//! [`Material`] (eq. A2), the one place where two materials are combined.
//!
//! The sub-models are type parameters of [`ContactLaw`], so the contact loop
//! is monomorphised for the chosen combination: the composition costs
//! nothing at run time.

use glam::DVec3;

/// Material of a grain (or of the wall).
#[derive(Debug, Clone, Copy, PartialEq)]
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

    /// Effective moduli (E_eff, G_eff) of a contact between this material
    /// and `other` (eq. A2: `1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2`,
    /// `1/G* = (2-nu1)/G1 + (2-nu2)/G2`), Pa. Two grains of one material
    /// use the closed forms `E/(2(1-nu^2))` and `G/(2(2-nu))`.
    pub fn mix(&self, other: &Material) -> (f64, f64) {
        if self == other {
            (
                self.e / (2.0 * (1.0 - self.nu * self.nu)),
                self.g() / (2.0 * (2.0 - self.nu)),
            )
        } else {
            (
                1.0 / ((1.0 - self.nu * self.nu) / self.e + (1.0 - other.nu * other.nu) / other.e),
                1.0 / ((2.0 - self.nu) / self.g() + (2.0 - other.nu) / other.g()),
            )
        }
    }

    /// Effective moduli (E_eff, G_eff) against a rigid wall (the limit of
    /// [`Material::mix`] for an infinitely stiff partner: `E/(1-nu^2)`,
    /// `G/(2-nu)`), or against an elastic wall of this material, Pa.
    pub fn wall_moduli(&self, rigid: bool) -> (f64, f64) {
        if rigid {
            (
                self.e / (1.0 - self.nu * self.nu),
                self.g() / (2.0 - self.nu),
            )
        } else {
            self.mix(self)
        }
    }

    /// E_eff of two grains of this material (eq. A2b), Pa.
    pub fn e_eff_pair(&self) -> f64 {
        self.mix(self).0
    }
}

/// Precomputed stiffness and damping of one contact (per pair, computed at
/// neighbour-list rebuild because they depend only on radii and masses).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C)]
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

    /// Coefficients of two spheres of radii `ri`, `rj` (m) and masses `mi`,
    /// `mj` (kg) with effective moduli `(e_eff, g_eff)` (Pa, from
    /// [`Material::mix`]): `r_eff = ri rj/(ri + rj)`, `m_eff = mi mj/(mi + mj)`.
    #[inline]
    pub fn pair(ri: f64, rj: f64, mi: f64, mj: f64, moduli: (f64, f64), alpha: f64) -> Self {
        PairCoeffs::new(
            ri * rj / (ri + rj),
            mi * mj / (mi + mj),
            moduli.0,
            moduli.1,
            alpha,
        )
    }
}

/// Powers of the overlap that every sub-model uses, computed once.
#[derive(Debug, Clone, Copy)]
pub struct Overlap {
    /// delta, m.
    pub delta: f64,
    /// delta^(1/2), m^(1/2).
    pub sqrt: f64,
    /// delta^(1/4), m^(1/4).
    pub qrt: f64,
}

impl Overlap {
    #[inline(always)]
    pub fn new(delta: f64) -> Self {
        let sqrt = delta.sqrt();
        Overlap {
            delta,
            sqrt,
            qrt: sqrt.sqrt(),
        }
    }
}

/// Elastic normal force, N (positive pushes the grains apart).
pub trait NormalForce: Copy + Send + Sync + 'static {
    fn elastic(&self, c: &PairCoeffs, d: &Overlap) -> f64;
}

/// Hertz: `k_n delta^(3/2)`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Hertz;

impl NormalForce for Hertz {
    #[inline(always)]
    fn elastic(&self, c: &PairCoeffs, d: &Overlap) -> f64 {
        c.kn * d.delta * d.sqrt
    }
}

/// Viscous damping of the normal and tangential motion.
pub trait Damping: Copy + Send + Sync + 'static {
    /// Normal damping force, N, for normal relative velocity `vn` (m/s,
    /// negative when approaching); it is subtracted from the elastic force.
    fn normal(&self, c: &PairCoeffs, d: &Overlap, vn: f64) -> f64;
    /// Tangential damping coefficient, kg/s (multiplies `v_t`).
    fn tangential(&self, c: &PairCoeffs, d: &Overlap) -> f64;
}

/// Tsuji et al. (1992): `eta_n delta^(1/4) vn`, `eta_t delta^(1/4)`; the
/// restitution coefficient is then independent of the impact speed
/// ([`restitution_from_alpha`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct Tsuji;

impl Damping for Tsuji {
    #[inline(always)]
    fn normal(&self, c: &PairCoeffs, d: &Overlap, vn: f64) -> f64 {
        c.en * d.qrt * vn
    }
    #[inline(always)]
    fn tangential(&self, c: &PairCoeffs, d: &Overlap) -> f64 {
        c.et * d.qrt
    }
}

/// Tangential force with its spring history.
pub trait Tangential: Copy + Send + Sync + 'static {
    /// Tangential force on i, N, and the spring after the friction law (m),
    /// for the spring `spring` (m, in the tangent plane), the tangential
    /// relative velocity `vt` (m/s), the damping coefficient `et` (kg/s) and
    /// the normal force magnitude `fn_mag` (N).
    fn force(
        &self,
        c: &PairCoeffs,
        d: &Overlap,
        spring: DVec3,
        vt: DVec3,
        et: f64,
        fn_mag: f64,
    ) -> (DVec3, DVec3);
}

/// Mindlin's no-slip spring `k_t delta^(1/2)` with the Coulomb cap
/// `|F_t| <= mu |F_n|`.
#[derive(Debug, Clone, Copy)]
pub struct MindlinCoulomb {
    /// Friction coefficient mu.
    pub mu: f64,
}

impl Tangential for MindlinCoulomb {
    #[inline(always)]
    fn force(
        &self,
        c: &PairCoeffs,
        d: &Overlap,
        spring: DVec3,
        vt: DVec3,
        et: f64,
        fn_mag: f64,
    ) -> (DVec3, DVec3) {
        let kt = c.kt * d.sqrt;
        let mut ft = -kt * spring - et * vt;
        let cap = self.mu * fn_mag.abs();
        let ft2 = ft.length_squared();
        let mut s = spring;
        if ft2 > cap * cap {
            let f_len = ft2.sqrt();
            ft *= cap / f_len;
            s = -(ft + et * vt) / kt;
        }
        (ft, s)
    }
}

/// Rolling resistance: a torque on i opposing the relative rolling.
pub trait Rolling: Copy + Send + Sync + 'static {
    /// Whether the model adds anything (lets the loop skip the call).
    const ACTIVE: bool;
    /// Rolling-resistance torque on i (N m; j takes the opposite) of a
    /// contact with normal `n` and rolling spring `spring` (N m), and the
    /// spring after this evaluation.
    fn torque(&self, spring: DVec3, n: DVec3, c: &RollingContact) -> (DVec3, DVec3);
}

/// No rolling resistance (the paper's model).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoRolling;

impl Rolling for NoRolling {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn torque(&self, _: DVec3, _: DVec3, _: &RollingContact) -> (DVec3, DVec3) {
        (DVec3::ZERO, DVec3::ZERO)
    }
}

/// Result of one contact evaluation.
#[derive(Debug, Clone, Copy)]
pub struct ContactForce {
    /// Total force on i (normal + tangential), N.
    pub force: DVec3,
    /// Tangential force on i, N.
    pub ft: DVec3,
    /// Tangential spring after the friction law, m.
    pub spring: DVec3,
}

/// What the contact loop needs of a contact law. The loop is generic over
/// it (static dispatch); the default is [`HertzMindlin`].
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

    /// `(mu, no_attraction)` when this is exactly the paper's law
    /// ([`HertzMindlin`]), which has a vectorised kernel; `None` otherwise.
    fn paper_law(&self) -> Option<(f64, bool)> {
        None
    }
}

/// What the rolling resistance of one contact sees.
#[derive(Debug, Clone, Copy)]
pub struct RollingContact {
    /// Normal force F_n, N (clamped at 0).
    pub fn_mag: f64,
    /// Tangent normal stiffness dF_n/d(delta), N/m.
    pub kn: f64,
    /// Effective rolling radius R_r = r_i r_j / (r_i + r_j) (r_i at a wall), m.
    pub r_r: f64,
    /// Equivalent rolling inertia I_r = [1/(I_i + m_i r_i^2) + 1/(I_j + m_j r_j^2)]^-1, kg m^2.
    pub i_r: f64,
    /// Relative angular velocity of i with respect to j in the contact plane, rad/s.
    pub omega: DVec3,
    /// Time over which to advance the spring, s (0: evaluate only).
    pub dt: f64,
}

/// Elastic-plastic spring-dashpot rolling resistance (model C of Ai, Chen,
/// Rotter & Ooi 2011, Powder Technology 206): a rolling spring
/// `M_k <- M_k - k_r omega dt`, `k_r = 2.25 k_n mu_r^2 R_r^2`, capped at
/// `M_max = mu_r R_r F_n`, plus a dashpot `-eta_r 2 sqrt(I_r k_r) omega`
/// while the spring is below the cap. `mu_r` (-) is a shape proxy: the lever,
/// in rolling radii, at which the normal force resists rolling. A grain
/// rolling at full mobilisation feels the constant torque `M_max`; one on a
/// slope with `tan(theta) < mu_r R_r / r` stays at rest (the spring holds it,
/// unlike the constant-torque model, which creeps).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Epsd {
    /// Rolling friction coefficient mu_r (-).
    pub mu_r: f64,
    /// Rolling damping ratio eta_r (-).
    pub eta_r: f64,
}

impl Rolling for Epsd {
    const ACTIVE: bool = true;
    #[inline(always)]
    fn torque(&self, spring: DVec3, n: DVec3, c: &RollingContact) -> (DVec3, DVec3) {
        let m_max = self.mu_r * c.r_r * c.fn_mag.max(0.0);
        let k_r = 2.25 * c.kn * self.mu_r * self.mu_r * c.r_r * c.r_r;
        let mut mk = rotate_into_plane(spring, n) - (k_r * c.dt) * c.omega;
        let len = mk.length();
        if len >= m_max {
            mk = if len > 0.0 {
                mk * (m_max / len)
            } else {
                DVec3::ZERO
            };
            (mk, mk)
        } else {
            let cr = self.eta_r * 2.0 * (c.i_r * k_r).sqrt();
            (mk - cr * c.omega, mk)
        }
    }
}

/// A contact law composed of a normal force, a damping, a tangential and a
/// rolling sub-model.
#[derive(Debug, Clone, Copy)]
pub struct ContactLaw<N: NormalForce, D: Damping, T: Tangential, R: Rolling> {
    pub normal: N,
    pub damping: D,
    pub tangential: T,
    pub rolling: R,
    /// Clamp the total normal force at zero (no attraction at separation).
    pub no_attraction: bool,
}

/// The paper's contact law: Hertz, Tsuji damping, Mindlin with the Coulomb
/// cap, no rolling resistance.
pub type HertzMindlin = ContactLaw<Hertz, Tsuji, MindlinCoulomb, NoRolling>;

impl HertzMindlin {
    /// The paper's law with friction coefficient `mu`.
    pub fn paper(mu: f64, no_attraction: bool) -> Self {
        ContactLaw {
            normal: Hertz,
            damping: Tsuji,
            tangential: MindlinCoulomb { mu },
            rolling: NoRolling,
            no_attraction,
        }
    }
}

impl<N: NormalForce, D: Damping, T: Tangential, R: Rolling> ContactModel
    for ContactLaw<N, D, T, R>
{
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
        let d = Overlap::new(delta);
        // d(delta)/dt = -vn
        let mut fn_mag = self.normal.elastic(c, &d) - self.damping.normal(c, &d, vn);
        if self.no_attraction && fn_mag < 0.0 {
            fn_mag = 0.0;
        }
        let et = self.damping.tangential(c, &d);
        let (ft, s) = self.tangential.force(c, &d, spring, vt, et, fn_mag);
        ContactForce {
            force: fn_mag * n + ft,
            ft,
            spring: s,
        }
    }

    fn paper_law(&self) -> Option<(f64, bool)> {
        (self as &dyn std::any::Any)
            .downcast_ref::<HertzMindlin>()
            .map(|h| (h.tangential.mu, h.no_attraction))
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

/// Restitution coefficient of the Tsuji-damped Hertz contact without the
/// no-attraction clamp, `alpha = sqrt(5) (-ln e) / sqrt(pi^2 + ln^2 e)`
/// inverted for e. This relation is exact for the unclamped law (the
/// equation of motion `m x'' + eta_n x^(1/4) x' + k_n x^(3/2) = 0` scales to
/// one dimensionless form whatever the impact speed); with the clamp the
/// grains separate slightly earlier and e is slightly larger.
pub fn restitution_from_alpha(alpha: f64) -> f64 {
    // -ln e = alpha pi / sqrt(5 - alpha^2)
    libm::exp(-alpha * std::f64::consts::PI / (5.0 - alpha * alpha).sqrt())
}

/// Hertz contact duration of an undamped impact, s: `t_c = 2.868 (m_eff^2 /
/// (r_eff E_eff^2 v))^(1/5)` (= 2.9432 delta_max / v).
pub fn hertz_contact_time(r_eff: f64, m_eff: f64, e_eff: f64, v: f64) -> f64 {
    let dmax = libm::pow(15.0 * m_eff * v * v / (16.0 * e_eff * r_eff.sqrt()), 0.4);
    2.943_21 * dmax / v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mixing_two_materials_reduces_to_the_one_material_closed_forms() {
        let a = Material {
            e: 29e9,
            nu: 0.2,
            mu: 0.5,
            alpha: 0.07,
        };
        // a slightly different material: the general rule, continuous at a
        let b = Material {
            e: 29e9 * (1.0 + 1e-12),
            ..a
        };
        let (e1, g1) = a.mix(&a);
        let (e2, g2) = a.mix(&b);
        assert!((e1 - 29e9 / (2.0 * 0.96)).abs() < 1e-3);
        assert!((g1 - 29e9 / 2.4 / 3.6).abs() < 1e-3);
        assert!((e2 / e1 - 1.0).abs() < 1e-11 && (g2 / g1 - 1.0).abs() < 1e-11);
        // steel (210 GPa, 0.3) on glass-like grains: the general rule by hand
        let s = Material {
            e: 210e9,
            nu: 0.3,
            ..a
        };
        let (e, g) = a.mix(&s);
        let want_e = 1.0 / (0.96 / 29e9 + 0.91 / 210e9);
        let want_g = 1.0 / (1.8 / (29e9 / 2.4) + 1.7 / (210e9 / 2.6));
        assert!((e / want_e - 1.0).abs() < 1e-14 && (g / want_g - 1.0).abs() < 1e-14);
    }
}
