//! Beyond the paper (docs/physics.md, "Beyond the paper"): lift, turbulent
//! fluctuations and rolling resistance against their closed forms. Each is
//! off by default; the paper's bits are kept by tests/golden.rs.

mod common;
use bedload::config::{IntegratorKind, Profile};
use bedload::engine::fluid::{FluidForcing, LogLawFlow};
use bedload::engine::stepper::Stepper;
use common::{dry, mass, state, still_water, D};
use glam::DVec3;

const G: f64 = 9.81;

/// Log-law velocity by hand, m/s.
fn u_log(h: f64, u_tau: f64, z0: f64) -> f64 {
    if h > 0.0 {
        u_tau / 0.41 * ((h + z0) / z0).ln()
    } else {
        0.0
    }
}

#[test]
fn lift_on_a_fixed_sphere_equals_the_hand_calculation() {
    let mut c = dry(IntegratorKind::Verlet);
    c.flow.enabled = true;
    c.flow.lift.enabled = true;
    c.flow.lift.coefficient = 0.2;
    c.flow.tau_star = Some(0.1);
    c.domain.gravity = [0.0, 0.0, -G];
    let mut flow = LogLawFlow::from_config(&c, c.particles.size.d50);
    flow.drag = false;
    let (u_tau, z0) = (flow.u_tau, flow.z0);
    let (z, z_zero) = (0.012, 0.002);
    let r = 0.5 * D;
    let (ut, ub) = (
        u_log(z + r - z_zero, u_tau, z0),
        u_log(z - r - z_zero, u_tau, z0),
    );
    let area = std::f64::consts::PI / 4.0 * D * D;
    let want = 0.5 * 1000.0 * 0.2 * area * (ut * ut - ub * ub);
    let p = DVec3::new(0.01, 0.01, z);
    for s in [1.0, 0.5] {
        let f = flow.force(p, DVec3::ZERO, D, s, z_zero, DVec3::ZERO);
        // shielded like the drag: both velocities scaled by S, the lift by S^2
        assert!(
            (f.z / (s * s * want) - 1.0).abs() < 1e-12,
            "{} vs {}",
            f.z,
            want
        );
        assert_eq!((f.x, f.y), (0.0, 0.0));
    }
    // with drag on, the lift adds to the drag's vertical part (0 at rest)
    flow.drag = true;
    let f = flow.force(p, DVec3::ZERO, D, 1.0, z_zero, DVec3::ZERO);
    assert!((f.z / want - 1.0).abs() < 1e-12 && f.x > 0.0);
    // lift off: the paper's force, bit for bit
    let mut paper = flow;
    paper.lift = 0.0;
    let fp = paper.force(p, DVec3::ZERO, D, 1.0, z_zero, DVec3::ZERO);
    assert_eq!(fp.z, 0.0);
    assert_eq!(fp.x.to_bits(), f.x.to_bits());
}

/// Highest rise (m) of a lone grain resting on the wall under lift alone
/// (no drag) over 0.1 s, at `factor` times the Shields number at which the
/// Wiberg-Smith lift on the resting grain equals its submerged weight.
fn rise(factor: f64) -> f64 {
    let mut c = still_water(dry(IntegratorKind::Verlet), false);
    c.flow.profile = Profile::LogLaw;
    c.flow.lift.enabled = true;
    c.domain.wall = true;
    c.domain.gravity = [0.0, 0.0, -G];
    c.time.dt = 2e-6;
    c.flow.tau_star = Some(0.1);
    // resting on the wall, zero plane at the wall: u_bottom = 0 and
    // F_L = 1/2 rho_f C_L A (u_tau/kappa)^2 ln^2((d + z0)/z0), linear in tau*
    let f = LogLawFlow::from_config(&c, c.particles.size.d50);
    let area = std::f64::consts::PI / 4.0 * D * D;
    let lift_1 =
        0.5 * 1000.0 * 0.2 * area * (f.u_tau / 0.41).powi(2) * ((D + f.z0) / f.z0).ln().powi(2);
    let w = (mass(D) - 1000.0 * mass(D) / 2650.0) * G;
    let tau_c = 0.1 * w / lift_1;
    c.flow.tau_star = Some(factor * tau_c);
    let kn = 4.0 / 3.0 * (0.5 * D).sqrt() * 29e9 / (1.0 - 0.04);
    let delta = (w / kn).powf(2.0 / 3.0);
    let z_rest = 0.5 * D - delta;
    let mut st = state(&[DVec3::new(0.05, 0.05, z_rest)], &[DVec3::ZERO], &[D]);
    st.flow.drag_on = true;
    st.flow.z_zero = 0.0;
    let mut s = Stepper::from_config(&c, &st);
    s.init_forces(&mut st);
    let mut top: f64 = 0.0;
    for _ in 0..50_000 {
        s.step(&mut st);
        top = top.max(st.pos[0].z - z_rest);
    }
    top
}

#[test]
fn a_lone_grain_lifts_off_above_the_stress_the_lift_formula_predicts() {
    let below = rise(0.9);
    let above = rise(1.1);
    assert!(below < 1e-4 * D, "at 0.9 tau_c* it rose {below} m");
    assert!(above > 0.1 * D, "at 1.1 tau_c* it rose only {above} m");
}

/// A sphere on the wall in gravity tilted by `theta` (rad), rolling friction
/// `mu_r`, starting at velocity `v0` (m/s) rolling without slip: its
/// acceleration (m/s^2) between 0.02 s and 0.06 s, its displacement (m) and
/// its final speed (m/s).
fn roll_on_wall(theta: f64, mu_r: f64, v0: f64) -> (f64, f64, f64) {
    roll_on_wall_with(IntegratorKind::Verlet, theta, mu_r, v0)
}

fn roll_on_wall_with(integ: IntegratorKind, theta: f64, mu_r: f64, v0: f64) -> (f64, f64, f64) {
    let mut c = dry(integ);
    c.domain.wall = true;
    c.domain.gravity = [G * theta.sin(), 0.0, -G * theta.cos()];
    c.time.dt = 2e-6;
    c.contact.rolling_friction = mu_r;
    let m = mass(D);
    let kn = 4.0 / 3.0 * (0.5 * D).sqrt() * 29e9 / (1.0 - 0.04);
    let delta = (m * G * theta.cos() / kn).powf(2.0 / 3.0);
    let x0 = DVec3::new(0.05, 0.05, 0.5 * D - delta);
    let mut st = state(&[x0], &[DVec3::new(v0, 0.0, 0.0)], &[D]);
    st.omega[0] = DVec3::new(0.0, v0 / (0.5 * D), 0.0);
    let mut s = Stepper::from_config(&c, &st);
    s.init_forces(&mut st);
    let n1 = 10_000; // 0.02 s
    for _ in 0..n1 {
        s.step(&mut st);
    }
    let v1 = st.vel[0].x;
    for _ in 0..2 * n1 {
        s.step(&mut st);
    }
    let v2 = st.vel[0].x;
    let x = st.pos[0].x + st.image[0][0] as f64 * c.domain.lx - x0.x;
    ((v2 - v1) / (2.0 * n1 as f64 * c.time.dt), x, v2.abs())
}

#[test]
fn rolling_friction_decelerates_a_rolling_sphere_at_five_sevenths_mu_r_g() {
    let mu_r = 0.05;
    let want = -5.0 / 7.0 * mu_r * G;
    for integ in [IntegratorKind::Verlet, IntegratorKind::Rk4] {
        let (a, _, _) = roll_on_wall_with(integ, 0.0, mu_r, 0.1);
        assert!(
            (a / want - 1.0).abs() < 5e-3,
            "{integ:?}: a = {a}, -5/7 mu_r g = {want}"
        );
    }
    // without rolling friction it keeps rolling
    let (a0, _, _) = roll_on_wall(0.0, 0.0, 0.1);
    assert!(a0.abs() < 1e-3 * want.abs(), "{a0}");
}

#[test]
fn on_a_slope_a_sphere_stays_below_tan_theta_equal_mu_r_and_rolls_above() {
    let mu_r: f64 = 0.1;
    // below the critical angle: it comes to rest after the elastic rolling
    // deflection x = r M / k_r, with M = m g r sin(theta) the torque the
    // rolling spring must hold and k_r = 2.25 (3/2 k_n delta^1/2) mu_r^2 r^2
    let th = (0.5 * mu_r).atan();
    let (m, r) = (mass(D), 0.5 * D);
    let kn = 4.0 / 3.0 * r.sqrt() * 29e9 / (1.0 - 0.04);
    let delta = (m * G * th.cos() / kn).powf(2.0 / 3.0);
    let k_r = 2.25 * 1.5 * kn * delta.sqrt() * mu_r * mu_r * r * r;
    let want = r * m * G * r * th.sin() / k_r;
    for integ in [IntegratorKind::Verlet, IntegratorKind::Rk4] {
        let (_, x, v) = roll_on_wall_with(integ, th, mu_r, 0.0);
        assert!(
            v < 1e-9,
            "{integ:?}: still moving at {v} m/s below the critical angle"
        );
        // (the tangential spring's compliance adds a few per cent)
        assert!(
            x > want && x < 1.1 * want,
            "{integ:?}: moved {x} m, rolling deflection {want} m"
        );
    }
    // above it: rolls with a = 5/7 g (sin - mu_r cos)
    let th = (2.0 * mu_r).atan();
    let (a, x, _) = roll_on_wall(th, mu_r, 0.0);
    let want = 5.0 / 7.0 * G * (th.sin() - mu_r * th.cos());
    assert!((a / want - 1.0).abs() < 5e-3, "a = {a}, expected {want}");
    assert!(x > 1e-4);
}

/// A sphere resting on a fixed sphere of the same size directly below it,
/// gravity tilted by `theta`: how far (m) it moves in 0.05 s, and its final
/// speed (m/s).
fn sphere_on_sphere(theta: f64, mu_r: f64) -> (f64, f64) {
    let mut c = dry(IntegratorKind::Verlet);
    c.domain.gravity = [G * theta.sin(), 0.0, -G * theta.cos()];
    c.time.dt = 2e-6;
    c.particles.friction = 0.9;
    c.contact.rolling_friction = mu_r;
    let m = mass(D);
    // Hertz between equal spheres: k = 4/3 sqrt(R/2) E/(2(1 - nu^2))
    let kn = 4.0 / 3.0 * (0.25 * D).sqrt() * 29e9 / (2.0 * (1.0 - 0.04));
    let delta = (m * G * theta.cos() / kn).powf(2.0 / 3.0);
    let below = DVec3::new(0.05, 0.05, 0.02);
    let above = below + DVec3::new(0.0, 0.0, D - delta);
    let mut st = state(&[below, above], &[DVec3::ZERO; 2], &[D, D]);
    st.fixed[0] = true;
    let mut s = Stepper::from_config(&c, &st);
    s.init_forces(&mut st);
    for _ in 0..25_000 {
        s.step(&mut st);
    }
    ((st.pos[1] - above).length(), st.vel[1].length())
}

#[test]
fn a_sphere_on_a_sphere_is_held_by_rolling_friction_at_the_effective_radius() {
    // held when tan(theta) <= mu_r R*/R = mu_r / 2 (R* = R/2 for equal spheres)
    let mu_r: f64 = 0.2;
    let (x, v) = sphere_on_sphere((0.25 * mu_r).atan(), mu_r);
    assert!(
        x < 2e-5 * D && v < 1e-9,
        "moved {x} m, at {v} m/s, at tan = mu_r/4"
    );
    // between mu_r/2 and mu_r it rolls off (it would hold if R were used)
    let (x, v) = sphere_on_sphere((0.75 * mu_r).atan(), mu_r);
    assert!(
        x > 1e-3 * D && v > 1e-3,
        "moved only {x} m at tan = 3/4 mu_r"
    );
    // without rolling friction even a small tilt rolls it off
    let (x, _) = sphere_on_sphere((0.25 * mu_r).atan(), 0.0);
    assert!(x > 1e-3 * D, "{x}");
}
