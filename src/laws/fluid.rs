//! Fluid-force laws (paper eqs. 8-11; SPEC section 3), as pure functions:
//! the log law, the Drake-Calantoni drag and the Schmeeckle-Nelson
//! shielding factor; beyond the paper, the Wiberg-Smith lift, the
//! Nezu-Nakagawa turbulence intensities and an Ornstein-Uhlenbeck step with
//! counter-based normal deviates. SI units throughout.

use glam::DVec3;

/// Log-law mean velocity, m/s, at height `h` (m) above the zero-velocity
/// plane: `(u_tau/kappa) ln(zeta/z0)` with `zeta = h + z0`, and 0 where
/// `zeta <= z0`. `u_tau` shear velocity (m/s), `kappa` von Karman constant,
/// `z0` roughness length (m).
#[inline(always)]
pub fn log_law_velocity(h: f64, u_tau: f64, kappa: f64, z0: f64) -> f64 {
    let zeta = h + z0;
    if zeta > z0 {
        u_tau / kappa * libm::log(zeta / z0)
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

/// The arguments at or below which musl's `erf` (libm's) is negative, not
/// -0: `x (1 + r/s)` with `|r/s| < 0.13` for `-0.84375 < x <= -2^-28`,
/// `-(1 - erfc(|x|))` below.
const ERF_NEGATIVE: f64 = -3.725290298461914e-9; // -2^-28

/// Schmeeckle-Nelson shielding factor for streamwise gap `l_d` (m) and
/// protrusion of the upstream particle's top above this one's `h_p` (m):
/// 1 when `h_p <= 0`, else `erf((l_d - h_p)/(5 h_p))` clamped to [0, 1].
#[inline(always)]
pub fn shielding_factor(l_d: f64, h_p: f64) -> f64 {
    if h_p <= 0.0 {
        return 1.0;
    }
    let x = (l_d - h_p) / (5.0 * h_p);
    if x <= ERF_NEGATIVE {
        // erf(x) < 0 here, which the clamp makes +0: the same bits
        // without the call (a third of the calls in a settled bed)
        0.0
    } else {
        libm::erf(x).clamp(0.0, 1.0)
    }
}

/// Wiberg & Smith (1985) lift force, N (upward): `1/2 rho_f C_L A (u_top^2 -
/// u_bottom^2)` with `A = pi d^2 / 4`, `u_top` and `u_bottom` the
/// streamwise fluid velocities (m/s) at the grain's top and bottom, `d` its
/// diameter (m), `rho_f` the fluid density (kg/m^3) and `c_l` the lift
/// coefficient (-).
#[inline(always)]
pub fn lift_force(u_top: f64, u_bottom: f64, d: f64, rho_f: f64, c_l: f64) -> f64 {
    let area = std::f64::consts::FRAC_PI_4 * d * d;
    0.5 * rho_f * c_l * area * (u_top * u_top - u_bottom * u_bottom)
}

/// Nezu & Nakagawa (1993) turbulence intensities over a rough bed, relative
/// to u_tau: `(u', v', w') / u_tau = (2.30, 1.63, 1.27) exp(-h / depth)` at
/// height `h` (m) above the zero plane in a flow of depth `depth` (m); zero
/// below the zero plane, where the mean flow is zero too.
#[inline(always)]
pub fn turbulence_intensity(h: f64, depth: f64) -> [f64; 3] {
    if h <= 0.0 {
        return [0.0; 3];
    }
    let e = libm::exp(-h / depth);
    [2.30 * e, 1.63 * e, 1.27 * e]
}

/// A 64-bit mix of `x` (SplitMix64's finaliser).
#[inline(always)]
fn mix64(mut x: u64) -> u64 {
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// Two independent standard normal deviates that depend only on `key` and
/// `counter` (counter-based, so any thread may draw any grain's numbers in
/// any order and a resumed run draws the same ones): Box-Muller on two
/// 53-bit uniforms from SplitMix64, with libm's `log`, `sin` and `cos` so
/// that every CPU gives the same bits.
#[inline(always)]
pub fn normal_pair(key: u64, counter: u64) -> (f64, f64) {
    let a = mix64(key ^ mix64(counter.wrapping_mul(2).wrapping_add(1)));
    let b = mix64(a ^ 0x9e37_79b9_7f4a_7c15);
    let u1 = ((a >> 11) as f64 + 1.0) * (1.0 / 9_007_199_254_740_992.0); // (0, 1]
    let u2 = (b >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0); // [0, 1)
    let r = (-2.0 * libm::log(u1)).sqrt();
    let t = std::f64::consts::TAU * u2;
    (r * libm::cos(t), r * libm::sin(t))
}

/// One step of an Ornstein-Uhlenbeck process of rms `sigma` and integral
/// time `t_l` (s) over `dt` (s), exact for constant sigma: `u a + sigma
/// sqrt(1 - a^2) xi` with `a = exp(-dt/t_l)` given as `a` and the standard
/// normal deviate `xi`.
#[inline(always)]
pub fn ou_step(u: f64, a: f64, sigma: f64, xi: f64) -> f64 {
    a * u + sigma * (1.0 - a * a).sqrt() * xi
}
