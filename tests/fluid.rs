//! Fluid forcing against hand calculations: terminal settling velocity,
//! drag in the log-law flow, shielding limits.

mod common;
use bedload::config::{Config, IntegratorKind};
use bedload::engine::fluid::{FluidForcing, LogLawFlow};
use bedload::engine::stepper::Stepper;
use bedload::laws::fluid::shielding_factor;
use common::*;
use glam::DVec3;

#[test]
fn sphere_settles_at_the_drag_law_terminal_velocity() {
    for (d, integ) in [(D, IntegratorKind::Rk4), (3e-3, IntegratorKind::Verlet)] {
        let mut c = still_water(dry(integ), true);
        c.domain.gravity = [0.0, 0.0, -9.81];
        c.time.dt = 2e-5;
        let mut st = state(&[DVec3::new(0.05, 0.05, 10.0)], &[DVec3::ZERO], &[d]);
        let mut s = Stepper::from_config(&c, &st);
        st.flow.drag_on = true;
        s.init_forces(&mut st);
        for _ in 0..100_000 {
            s.step(&mut st); // 2 s
        }
        let w = terminal_velocity(d, 2650.0);
        // about 0.57 m/s for 7.1 mm gravel, 0.34 m/s for 3 mm
        let (lo, hi) = if d > 5e-3 { (0.55, 0.59) } else { (0.33, 0.36) };
        assert!(w > lo && w < hi, "{w}");
        assert!(
            (-st.vel[0].z - w).abs() < 1e-6 * w,
            "d = {d}: w = {} expected {w}",
            -st.vel[0].z
        );
    }
}

#[test]
fn drag_on_a_resting_sphere_in_the_log_law() {
    let c = Config::preset("paper-3").unwrap();
    let d50: f64 = 7.1e-3;
    let f = LogLawFlow::from_config(&c, c.particles.size.d50);
    assert_eq!((f.z1, f.z0), (2.0 * d50, 3.5 * d50 / 30.0));
    // u_tau = sqrt(0.1044 * 1650 * 9.81 * 7.1e-3 / 1000) = 0.10951 m/s
    let u_tau = (0.1044f64 * 1650.0 * 9.81 * 7.1e-3 / 1000.0).sqrt();
    assert!((f.u_tau - u_tau).abs() < 1e-12 && (u_tau - 0.10951).abs() < 1e-4);
    let z_bed: f64 = 0.036;
    let z_zero = z_bed - 2.0 * d50;
    let z0 = 3.5 * d50 / 30.0;
    // sphere centre half a diameter above the bed surface
    let z = z_bed + 0.5 * d50;
    let uf = u_tau / 0.41 * ((z - z_zero + z0) / z0).ln();
    // ln((2.5 d50 + 0.11667 d50) / 0.11667 d50) = ln(22.43) = 3.110 -> u_f = 0.8308 m/s
    assert!((uf - 0.8308).abs() < 1e-3, "{uf}");
    assert!((f.velocity(z, z_zero) - uf).abs() < 1e-12);
    assert_eq!(f.velocity(z_zero - 1e-6, z_zero), 0.0);
    assert_eq!(f.velocity(z_zero, z_zero), 0.0);
    let re = uf * d50 / 1e-6;
    let cd = 24.0 / re + 4.0 / re.sqrt() + 0.4;
    let fd = 0.5 * 1000.0 * cd * std::f64::consts::PI / 4.0 * d50 * d50 * uf * uf;
    let got = f.force(
        DVec3::new(0.0, 0.0, z),
        DVec3::ZERO,
        d50,
        1.0,
        z_zero,
        DVec3::ZERO,
    );
    assert!((got.x - fd).abs() < 1e-12 * fd.max(1.0) && got.y == 0.0 && got.z == 0.0);
    // Re = 5899, c_d = 0.456: F = 6.235e-3 N, about twice the submerged weight
    assert!((fd - 6.235e-3).abs() < 2e-6, "{fd}");
    // a moving particle: relative velocity (S u_f - u_x, -u_y, -u_z)
    let v = DVec3::new(0.3, 0.1, -0.05);
    let s = 0.6;
    let ur = DVec3::new(s * uf - 0.3, -0.1, 0.05);
    let u = ur.length();
    let re = u * d50 / 1e-6;
    let cd = 24.0 / re + 4.0 / re.sqrt() + 0.4;
    let expect = 0.5 * 1000.0 * cd * std::f64::consts::PI / 4.0 * d50 * d50 * u * ur;
    let got = f.force(DVec3::new(0.0, 0.0, z), v, d50, s, z_zero, DVec3::ZERO);
    assert!((got - expect).length() < 1e-12 * expect.length());
}

/// `flow.length_scale = "sieve"`: the log law's lengths in units of the
/// grains' sieve (volume) median. Diameters 6, 6, 8 and 10 mm have volumes
/// 216, 216, 512 and 1000 mm^3 (1944 in all); half, 972, is reached 28/1000
/// of the way through the 10 mm grain, interpolated from 8 mm: L = 8.056 mm,
/// so z1 = 2 L = 16.112 mm and z0 = 3.5 L / 30 = 0.9399 mm (the default);
/// `"d50"` takes the nominal d50 = 7.1 mm whatever the grains.
#[test]
fn the_flow_lengths_follow_the_sieve_median_of_the_grains() {
    let d = [6e-3, 6e-3, 8e-3, 10e-3];
    let pos: Vec<DVec3> = (0..4)
        .map(|k| DVec3::new(0.02 * k as f64, 0.05, 0.01))
        .collect();
    let st = state(&pos, &[DVec3::ZERO; 4], &d);
    let c = Config::load("paper-3", &["flow.length_scale=\"d50\"".into()]).unwrap();
    let s = Stepper::from_config(&c, &st);
    assert_eq!(
        (s.forcing.flow.z1, s.forcing.flow.z0),
        (2.0 * 7.1e-3, 3.5 * 7.1e-3 / 30.0)
    );
    let c = Config::preset("paper-3").unwrap();
    let l = c.flow_length(&st.radius);
    assert!((l - 8.056e-3).abs() < 1e-15, "{l}");
    let s = Stepper::from_config(&c, &st);
    assert!((s.forcing.flow.z1 - 16.112e-3).abs() < 1e-15);
    assert!((s.forcing.flow.z0 - 0.93987e-3).abs() < 1e-8);
    // no grains: the nominal d50
    assert_eq!(c.flow_length(&[]), 7.1e-3);
}

#[test]
fn shielding_factor_limits() {
    // no protrusion: unshielded
    assert_eq!(shielding_factor(0.01, 0.0), 1.0);
    assert_eq!(shielding_factor(0.01, -0.002), 1.0);
    // gap equal to the protrusion: fully shielded, erf(0) = 0
    assert_eq!(shielding_factor(0.002, 0.002), 0.0);
    // closer than the protrusion: clamped at 0
    assert_eq!(shielding_factor(0.001, 0.002), 0.0);
    // l_d = 6 h_p: erf(1) = 0.842701
    assert!((shielding_factor(0.012, 0.002) - 0.842_700_79).abs() < 1e-8);
    // far away: recovers the open flow
    assert!((shielding_factor(1.0, 0.002) - 1.0).abs() < 1e-12);
}

/// The shielding factor skips the erf where it is negative (the clamp's
/// +0): the bits of `erf(x).clamp(0, 1)` for every argument, at the
/// threshold -2^-28 and around it, over the ranges of musl's erf (0.84375,
/// 1.25, 6), with signed zeros, and for gaps and protrusions at random.
#[test]
fn shielding_factor_has_the_bits_of_the_clamped_erf() {
    let reference = |l_d: f64, h_p: f64| {
        if h_p <= 0.0 {
            1.0
        } else {
            libm::erf((l_d - h_p) / (5.0 * h_p)).clamp(0.0, 1.0)
        }
    };
    let same = |l_d: f64, h_p: f64| {
        let (a, b) = (shielding_factor(l_d, h_p), reference(l_d, h_p));
        assert!(
            a.to_bits() == b.to_bits(),
            "l_d {l_d:e}, h_p {h_p:e}: {a:e} against {b:e}"
        );
    };
    // x = (l_d - h_p) / (5 h_p) close to t (to the rounding of l_d, whose
    // ulp makes x a multiple of about 4e-17), for protrusions of any scale
    let t28 = 2f64.powi(-28);
    for h in [0.2, 2f64.powi(-70), 2f64.powi(-1000)] {
        for t in [
            0.0,
            t28,
            -t28,
            2.0 * t28,
            -2.0 * t28,
            0.5 * t28,
            -0.5 * t28,
            1e-12,
            -1e-12,
            1e-20,
            -1e-20,
            0.84375,
            -0.84375,
            1.25,
            -1.25,
            6.0,
            -6.0,
            30.0,
            -30.0,
            -1e9,
        ] {
            for u in [t, t * (1.0 + f64::EPSILON), t * (1.0 - f64::EPSILON)] {
                same(h + 5.0 * h * u, h);
                same(u, 0.0);
            }
        }
    }
    let mut z = 12345u64;
    let mut next = || {
        z = z
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (z >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..200_000 {
        let h_p = 0.01 * (next() - 0.2);
        let l_d = 0.02 * (next() - 0.1);
        same(l_d, h_p);
        same(h_p * (1.0 + 5.0 * 8.0 * (next() - 0.5)), h_p);
    }
}

#[test]
fn shielded_sphere_feels_less_drag_in_a_run() {
    // Two spheres on a fixed line; the upstream one protrudes: the downstream
    // one's factor is erf((l_d - h_p)/(5 h_p)).
    let mut c = Config::preset("paper-3").unwrap();
    // the paper-3 stress in Pa, so that it survives switching gravity off
    c.flow.tau0 = Some(c.tau0());
    c.flow.tau_star = None;
    c.domain.gravity = [0.0; 3];
    c.domain.wall = false;
    c.flow.buoyancy = false;
    c.domain.lx = 0.1;
    c.domain.ly = 0.1;
    let z = 0.05;
    let hp = 2e-3;
    let mut st = state(
        &[
            DVec3::new(0.03, 0.05, z + hp),
            DVec3::new(0.03 + 1.5 * D, 0.05, z),
        ],
        &[DVec3::ZERO, DVec3::ZERO],
        &[D, D],
    );
    let mut s = Stepper::from_config(&c, &st);
    st.flow.drag_on = true;
    st.flow.z_zero = 0.0;
    s.init_forces(&mut st);
    let expect = libm::erf((1.5 * D - hp) / (5.0 * hp));
    assert!(
        (s.shielding_factors()[1] - expect).abs() < 1e-12,
        "{} vs {expect}",
        s.shielding_factors()[1]
    );
    assert_eq!(s.shielding_factors()[0], 1.0);
    // and the drag each feels (no gravity, no wall, no contact: the force
    // is the drag alone): 1/2 rho_f A (24 nu/d + 4 sqrt(nu |u|/d) + 0.4 |u|) u
    // with u = S u_f(z_c), u_f from the log law above z_zero = 0
    let f = LogLawFlow::from_config(&c, c.particles.size.d50);
    let z0 = 3.5 * D / 30.0;
    for (k, zc, sk) in [(0, z + hp, 1.0), (1, z, expect)] {
        let uf = f.u_tau / 0.41 * ((zc + z0) / z0).ln();
        let u = sk * uf;
        let area = std::f64::consts::PI / 4.0 * D * D;
        let fd = 0.5 * 1000.0 * area * (24.0e-6 / D + 4.0 * (1e-6 * u / D).sqrt() + 0.4 * u) * u;
        let got = st.force[k];
        assert!(
            (got.x - fd).abs() < 1e-12 * fd && got.y == 0.0 && got.z == 0.0,
            "sphere {k}: drag {got:?}, expected ({fd}, 0, 0)"
        );
    }
    // paper-3's stress gives a real drag (u_tau = 0.107 m/s), which the
    // shielded sphere feels less of, by more than its factor S
    assert!(f.u_tau > 0.1 && st.force[0].x > 1e-4);
    assert!(st.force[1].x < expect * st.force[0].x);
}

#[test]
fn body_acceleration_accelerates_a_free_grain_through_its_added_mass() {
    // domain.body_acceleration = (1, 0, 0) m/s^2 on a submerged sphere in
    // still water, no gravity, no drag: m du/dt = m a with the inertial mass
    // m + c_m rho_f V, so du/dt = a m / (m + 0.5 rho_f V) = a 2650/3150.
    for integ in [IntegratorKind::Verlet, IntegratorKind::Rk4] {
        let mut c = still_water(dry(integ), false);
        c.domain.body_acceleration = [1.0, 0.0, 0.0];
        c.time.dt = 1e-5;
        c.validate().unwrap();
        let mut st = state(&[DVec3::new(0.05, 0.05, 0.05)], &[DVec3::ZERO], &[D]);
        let mut s = Stepper::from_config(&c, &st);
        s.init_forces(&mut st);
        for _ in 0..1000 {
            s.step(&mut st);
        }
        // constant force: both integrators are exact for the velocity
        let want = 0.01 * 2650.0 / 3150.0;
        assert!(
            (st.vel[0].x - want).abs() < 1e-12,
            "{integ:?}: u = {} after 10 ms, expected {want}",
            st.vel[0].x
        );
        assert_eq!((st.vel[0].y, st.vel[0].z), (0.0, 0.0));
        // and x = a' t^2 / 2
        let dx = st.pos[0].x - 0.05;
        assert!((dx - 0.5 * want * 0.01).abs() < 1e-12, "{integ:?}: dx {dx}");
    }
}
