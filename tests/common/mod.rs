#![allow(dead_code)]
//! Helpers shared by the integration tests.

use bedload::config::{Config, IntegratorKind, Profile};
use bedload::engine::state::State;
use glam::DVec3;
use rand::SeedableRng;

/// Standard grain diameter, m.
pub const D: f64 = 7.1e-3;

/// A dry config (no fluid, no gravity, no wall) for scenes.
pub fn dry(integrator: IntegratorKind) -> Config {
    let mut c = Config::default();
    c.flow.enabled = false;
    c.domain.gravity = [0.0; 3];
    c.domain.wall = false;
    c.domain.lx = 0.1;
    c.domain.ly = 0.1;
    c.time.integrator = integrator;
    c.time.dt = 1e-6;
    c.settle.enabled = false;
    c.particles.initial = "scene".into();
    c
}

/// Submerged in still water (buoyancy, added mass; drag as given).
pub fn still_water(mut c: Config, drag: bool) -> Config {
    c.flow.enabled = true;
    c.flow.profile = Profile::Still;
    c.flow.drag = drag;
    c.flow.shielding = false;
    c
}

/// A state of spheres.
pub fn state(pos: &[DVec3], vel: &[DVec3], d: &[f64]) -> State {
    let n = pos.len();
    State::new(
        pos.to_vec(),
        vel.to_vec(),
        vec![DVec3::ZERO; n],
        d.iter().map(|x| 0.5 * x).collect(),
        vec![false; n],
        rand_pcg::Pcg64::seed_from_u64(1),
    )
}

/// Terminal velocity w (m/s) of a sphere of diameter `d` (m) and density
/// `rho_s` (kg/m^3) in still water, solving (rho_s - rho_f) V g = 1/2 rho_f
/// c_d(Re) A w^2 with the Drake-Calantoni c_d (bisection).
pub fn terminal_velocity(d: f64, rho_s: f64) -> f64 {
    let (rho_f, nu, g) = (1000.0, 1e-6, 9.81);
    let v = std::f64::consts::PI / 6.0 * d.powi(3);
    let a = std::f64::consts::PI / 4.0 * d * d;
    let weight = (rho_s - rho_f) * v * g;
    let drag = |w: f64| {
        let re = w * d / nu;
        let cd = 24.0 / re + 4.0 / re.sqrt() + 0.4;
        0.5 * rho_f * cd * a * w * w
    };
    let (mut lo, mut hi) = (1e-6, 10.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if drag(mid) > weight {
            hi = mid
        } else {
            lo = mid
        }
    }
    0.5 * (lo + hi)
}

/// Sphere mass for the standard density, kg.
pub fn mass(d: f64) -> f64 {
    2650.0 * std::f64::consts::PI / 6.0 * d * d * d
}

/// Run the `bedload` binary in `cwd` (without `BEDLOAD_PROGRESS_EVERY`
/// from the environment): exit code, stdout, stderr.
pub fn bedload_in(bin: &str, args: &[&str], cwd: &std::path::Path) -> (i32, String, String) {
    let out = std::process::Command::new(bin)
        .args(args)
        .current_dir(cwd)
        .env_remove("BEDLOAD_PROGRESS_EVERY")
        .output()
        .expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}
