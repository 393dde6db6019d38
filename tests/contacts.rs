//! Contact mechanics against closed forms: restitution, Hertz contact
//! duration, Coulomb cap, momentum conservation, rolling on a slope.

mod common;
use bedload::config::IntegratorKind;
use bedload::engine::stepper::Stepper;
use bedload::laws::contact::{hertz_contact_time, restitution_from_alpha, Material};
use common::*;
use glam::DVec3;

/// Head-on collision of two equal spheres; returns (e, contact duration).
fn head_on(integ: IntegratorKind, v: f64, alpha: f64) -> (f64, f64) {
    let mut c = dry(integ);
    c.contact.damping_alpha = alpha;
    let gap = 1e-5;
    let mut st = state(
        &[
            DVec3::new(0.05 - 0.5 * D - gap, 0.05, 0.05),
            DVec3::new(0.05 + 0.5 * D + gap, 0.05, 0.05),
        ],
        &[DVec3::new(v, 0.0, 0.0), DVec3::new(-v, 0.0, 0.0)],
        &[D, D],
    );
    let mut s = Stepper::from_config(&c, &st);
    s.init_forces(&mut st);
    let (mut t_in, mut t_out) = (None, None);
    let mut t = 0.0;
    for _ in 0..200_000 {
        let stats = s.step(&mut st);
        t += c.time.dt;
        if stats.contacts > 0 && t_in.is_none() {
            t_in = Some(t);
        }
        if stats.contacts == 0 && t_in.is_some() {
            t_out = Some(t);
            break;
        }
    }
    let dur = t_out.unwrap() - t_in.unwrap();
    let e = (st.vel[1].x - st.vel[0].x) / (2.0 * v);
    (e, dur)
}

#[test]
fn restitution_matches_tsuji_damping_law_at_all_speeds() {
    // alpha = 0.07 -> e = exp(-alpha pi / sqrt(5 - alpha^2)) = 0.9064
    let e_closed = restitution_from_alpha(0.07);
    assert!((e_closed - 0.9064).abs() < 1e-3);
    for integ in [IntegratorKind::Verlet, IntegratorKind::Rk4] {
        let mut es = vec![];
        for v in [0.05, 0.2, 0.5, 1.0] {
            let (e, _) = head_on(integ, v, 0.07);
            es.push(e);
            // The closed form is the linearised (EDEM-type) relation; for the
            // nonlinear Hertz-Tsuji law it holds to about 2%.
            assert!(
                (e - e_closed).abs() < 0.02 * e_closed,
                "{integ:?} v={v}: e={e} closed={e_closed}"
            );
        }
        // The Tsuji law gives e independent of impact speed.
        let spread = es.iter().cloned().fold(f64::MIN, f64::max)
            - es.iter().cloned().fold(f64::MAX, f64::min);
        assert!(spread < 3e-3, "{integ:?}: e varies with speed: {es:?}");
    }
}

#[test]
fn undamped_contact_duration_matches_hertz() {
    let mat = Material {
        e: 29e9,
        nu: 0.2,
        mu: 0.5,
        alpha: 0.0,
    };
    for v in [0.1, 1.0] {
        // each sphere moves at v: the impact speed is 2 v
        let tc = hertz_contact_time(0.25 * D, 0.5 * mass(D), mat.e_eff_pair(), 2.0 * v);
        for integ in [IntegratorKind::Verlet, IntegratorKind::Rk4] {
            let (e, dur) = head_on(integ, v, 0.0);
            assert!((e - 1.0).abs() < 2e-3, "{integ:?}: elastic impact e = {e}");
            // duration measured to one step (1 us) on ~20-35 us contacts
            assert!(
                (dur - tc).abs() < 0.02 * tc + 1e-6,
                "{integ:?} v={v}: {dur} vs Hertz {tc}"
            );
        }
    }
}

#[test]
fn wall_impact_restitution_and_duration() {
    let mut c = dry(IntegratorKind::Verlet);
    c.domain.wall = true;
    for (alpha, v) in [(0.07, 0.3), (0.0, 0.3)] {
        c.contact.damping_alpha = alpha;
        let mut st = state(
            &[DVec3::new(0.05, 0.05, 0.5 * D + 1e-5)],
            &[DVec3::new(0.0, 0.0, -v)],
            &[D],
        );
        let mut s = Stepper::from_config(&c, &st);
        s.init_forces(&mut st);
        let (mut t_in, mut t_out, mut t) = (None, None, 0.0);
        for _ in 0..100_000 {
            let stats = s.step(&mut st);
            t += c.time.dt;
            if stats.contacts > 0 && t_in.is_none() {
                t_in = Some(t);
            }
            if stats.contacts == 0 && t_in.is_some() {
                t_out = Some(t);
                break;
            }
        }
        let e = st.vel[0].z / v;
        if alpha > 0.0 {
            let ec = restitution_from_alpha(alpha);
            assert!((e - ec).abs() < 0.02 * ec, "wall e = {e}, closed form {ec}");
        } else {
            // rigid wall: r_eff = r, m_eff = m, E_eff = E/(1-nu^2)
            let mat = Material {
                e: 29e9,
                nu: 0.2,
                mu: 0.5,
                alpha: 0.0,
            };
            let (ew, _) = mat.wall_moduli(true);
            let tc = hertz_contact_time(0.5 * D, mass(D), ew, v);
            let dur = t_out.unwrap() - t_in.unwrap();
            assert!((e - 1.0).abs() < 2e-3);
            assert!(
                (dur - tc).abs() < 0.02 * tc + 1e-6,
                "wall duration {dur} vs {tc}"
            );
        }
    }
}

#[test]
fn oblique_impact_caps_friction_and_conserves_momentum() {
    for integ in [IntegratorKind::Verlet, IntegratorKind::Rk4] {
        let c = dry(integ);
        let d2 = 0.8 * D;
        let mut st = state(
            &[
                DVec3::new(0.05, 0.05, 0.05),
                DVec3::new(0.05 + 0.9 * D + 2e-5, 0.05 + 0.3 * D, 0.05),
            ],
            &[DVec3::new(0.4, 0.3, 0.1), DVec3::new(-0.4, -0.2, 0.0)],
            &[D, d2],
        );
        st.omega[0] = DVec3::new(10.0, -30.0, 50.0);
        let m = [mass(D), mass(d2)];
        let mom = |st: &bedload::State| m[0] * st.vel[0] + m[1] * st.vel[1];
        let angmom = |st: &bedload::State| {
            (0..2)
                .map(|k| {
                    let r = st.radius[k];
                    m[k] * st.pos[k].cross(st.vel[k]) + 0.4 * m[k] * r * r * st.omega[k]
                })
                .sum::<DVec3>()
        };
        let (p0, l0) = (mom(&st), angmom(&st));
        let mut s = Stepper::from_config(&c, &st);
        s.init_forces(&mut st);
        let mut slid = 0;
        let mut touched = 0;
        for _ in 0..3000 {
            let before = st.pos.clone();
            let stats = s.step(&mut st);
            if stats.contacts > 0 {
                touched += 1;
                // normal and tangential parts of the force on 0; the state's
                // force is evaluated at the end of a Verlet step and at the
                // start of an RK4 step
                let p = if integ == IntegratorKind::Rk4 {
                    &before
                } else {
                    &st.pos
                };
                let n = (p[0] - p[1]).normalize();
                let f = st.force[0];
                let fnn = f.dot(n);
                let ft = (f - fnn * n).length();
                assert!(
                    ft <= 0.5 * fnn.abs() * (1.0 + 1e-9) + 1e-12,
                    "{integ:?}: |F_t| {ft} > mu F_n {}",
                    0.5 * fnn
                );
                if ft > 0.499 * fnn.abs() && fnn > 0.0 {
                    slid += 1;
                }
            }
        }
        assert!(touched > 5, "no contact happened");
        assert!(
            slid > 0,
            "{integ:?}: the impact never slid at the Coulomb cap"
        );
        let (p1, l1) = (mom(&st), angmom(&st));
        assert!(
            (p1 - p0).length() < 1e-14 * p0.length().max(1e-3),
            "{integ:?}: momentum {p0:?} -> {p1:?}"
        );
        // angular momentum about the origin (torques r_i c and r_j c balance the
        // couple of the pair force only to the contact-point approximation;
        // with full radii used as lever arms the error is O(overlap/r))
        assert!(
            (l1 - l0).length() < 2e-3 * l0.length(),
            "{integ:?}: angular momentum {l0:?} -> {l1:?}"
        );
    }
}

/// A sphere rolling down a plane tilted by theta (gravity tilted).
fn roll_accel(submerged: bool, integ: IntegratorKind) -> f64 {
    let th = 10f64.to_radians();
    let g = 9.81;
    let mut c = dry(integ);
    c.domain.wall = true;
    c.domain.gravity = [g * th.sin(), 0.0, -g * th.cos()];
    c.time.dt = 2e-6;
    if submerged {
        c = still_water(c, false);
    }
    let m = mass(D);
    let w = if submerged {
        m - 1000.0 * m / 2650.0
    } else {
        m
    };
    let kn = 4.0 / 3.0 * (0.5 * D).sqrt() * 29e9 / (1.0 - 0.04);
    let delta = (w * g * th.cos() / kn).powf(2.0 / 3.0);
    let mut st = state(
        &[DVec3::new(0.05, 0.05, 0.5 * D - delta)],
        &[DVec3::ZERO],
        &[D],
    );
    let mut s = Stepper::from_config(&c, &st);
    s.init_forces(&mut st);
    let n1 = 20_000; // 0.04 s
    for _ in 0..n1 {
        s.step(&mut st);
    }
    let v1 = st.vel[0].x;
    for _ in 0..n1 {
        s.step(&mut st);
    }
    let v2 = st.vel[0].x;
    // no slip: v = omega r
    assert!((st.vel[0].x - st.omega[0].y * 0.5 * D).abs() < 1e-3 * st.vel[0].x);
    (v2 - v1) / (n1 as f64 * c.time.dt)
}

#[test]
fn rolling_without_slip_on_a_slope() {
    let th = 10f64.to_radians();
    for integ in [IntegratorKind::Verlet, IntegratorKind::Rk4] {
        let a = roll_accel(false, integ);
        let expect = 5.0 / 7.0 * 9.81 * th.sin();
        assert!(
            (a - expect).abs() < 5e-3 * expect,
            "{integ:?} dry: a = {a}, 5/7 g sin = {expect}"
        );
        // submerged: (rho_s - rho_f) g sin / (rho_s + c_m rho_f + 2/5 rho_s)
        let a = roll_accel(true, integ);
        let expect = (2650.0 - 1000.0) * 9.81 * th.sin() / (2650.0 + 0.5 * 1000.0 + 0.4 * 2650.0);
        assert!(
            (a - expect).abs() < 5e-3 * expect,
            "{integ:?} submerged: a = {a}, expected {expect}"
        );
    }
}
