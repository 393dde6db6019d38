//! Neighbour list, periodic wrap, determinism across thread counts.

mod common;
use bedload::config::{Config, IntegratorKind};
use bedload::engine::kernel::KernelPath;
use bedload::engine::stepper::Stepper;
use bedload::protocol::run::initial_state;
use common::*;
use glam::DVec3;

/// A sphere resting on another that rests on the wall, both sliding along
/// x and y (the top one faster, so a tangential spring builds up), across
/// the periodic boundary or not.
fn sheared_pair(x0: f64, y0: f64) -> (Vec<usize>, DVec3, bedload::State) {
    let mut c = dry(IntegratorKind::Verlet);
    c.domain.wall = true;
    c.domain.gravity = [0.0, 0.0, -9.81];
    let m = mass(D);
    let r = 0.5 * D;
    let kn_wall = 4.0 / 3.0 * r.sqrt() * 29e9 / (1.0 - 0.04);
    let kn_pair = 4.0 / 3.0 * (0.5 * r).sqrt() * 29e9 / (2.0 * (1.0 - 0.04));
    let dw = (2.0 * m * 9.81 / kn_wall).powf(2.0 / 3.0);
    let dp = (m * 9.81 / kn_pair).powf(2.0 / 3.0);
    let zb = r - dw;
    let mut st = state(
        &[DVec3::new(x0, y0, zb), DVec3::new(x0, y0, zb + D - dp)],
        &[DVec3::new(2.0, 1.0, 0.0), DVec3::new(2.05, 1.0, 0.0)],
        &[D, D],
    );
    let mut s = Stepper::from_config(&c, &st);
    s.init_forces(&mut st);
    let mut contacts = vec![];
    for _ in 0..6000 {
        contacts.push(s.step(&mut st).contacts);
    }
    let spring = st
        .contacts
        .springs
        .iter()
        .find(|s| **s != DVec3::ZERO)
        .copied()
        .unwrap_or_default();
    (contacts, spring, st)
}

#[test]
fn periodic_wrap_keeps_contacts_and_springs() {
    // Crossing x = Lx and y = Ly (box 0.1 m) within 6 ms at (2, 1) m/s.
    let (c1, s1, st1) = sheared_pair(0.1 - 0.006, 0.1 - 0.003);
    // Same motion far from the boundary.
    let (c2, s2, st2) = sheared_pair(0.03, 0.03);
    assert!(
        c1.iter().all(|&c| c == 2),
        "contact lost while crossing the boundary"
    );
    assert!(c2.iter().all(|&c| c == 2));
    assert!(
        st1.image[0] == [1, 1] && st1.image[1] == [1, 1],
        "particles did not wrap: {:?}",
        st1.image
    );
    // the Coulomb cap allows |s| up to mu F_n / (k_t delta^1/2) ~ 1e-8 m here
    assert!(s1.length() > 1e-9, "no tangential spring built up: {s1:?}");
    // identical physics up to rounding of the shifted coordinates
    assert!((s1 - s2).length() < 1e-6 * s1.length(), "{s1:?} vs {s2:?}");
    let dv = (st1.vel[1] - st2.vel[1]).length();
    assert!(dv < 1e-9, "{dv}");
}

fn small_bed_config(integ: IntegratorKind) -> Config {
    let mut c = Config::preset("demo").unwrap();
    c.particles.n = 400;
    c.domain.lx = 0.06;
    c.domain.ly = 0.05;
    c.time.integrator = integ;
    c
}

fn run_in_pool(threads: usize, integ: IntegratorKind) -> bedload::State {
    run_on(threads, integ, KernelPath::detect(), 8000)
}

/// A bed of falling, colliding grains, then the fluid on, on `threads`
/// threads with the pair kernel `path`; `steps` steps of falling.
fn run_on(threads: usize, integ: IntegratorKind, path: KernelPath, steps: usize) -> bedload::State {
    run_cfg(&small_bed_config(integ), threads, path, steps)
}

/// [`run_on`] with the configuration `cfg`.
fn run_cfg(cfg: &Config, threads: usize, path: KernelPath, steps: usize) -> bedload::State {
    let cfg = cfg.clone();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let (mut st, _) = initial_state(&cfg).unwrap();
        // throw the grains at each other and at the wall
        for (i, v) in st.vel.iter_mut().enumerate() {
            *v = DVec3::new(
                0.2 * ((i % 5) as f64 - 2.0),
                0.1 * ((i % 3) as f64 - 1.0),
                -0.3 - 0.1 * (i % 7) as f64,
            );
        }
        let mut s = Stepper::from_config(&cfg, &st);
        s.kernel = path;
        s.init_forces(&mut st);
        // falling, colliding grains
        for _ in 0..steps {
            s.step(&mut st);
        }
        // then the fluid on
        st.tracker
            .update(5, cfg.domain.lx, &st.pos, &st.radius, |_| true);
        st.flow.z_zero = st.tracker.z_bed - 0.02;
        st.flow.drag_on = true;
        s.init_forces(&mut st);
        for _ in 0..1000 {
            s.step(&mut st);
        }
        st
    })
}

#[test]
fn bit_identical_for_1_2_4_threads() {
    for integ in [IntegratorKind::Verlet, IntegratorKind::Rk4] {
        let a = run_in_pool(1, integ);
        let b = run_in_pool(2, integ);
        let c = run_in_pool(4, integ);
        let bits = |s: &bedload::State| postcard::to_allocvec(s).unwrap();
        let wall = a
            .contacts
            .wall
            .iter()
            .filter(|s| **s != DVec3::ZERO)
            .count();
        let pairs = a.contacts.nonzero_pairs().len();
        assert!(
            pairs > 10 && wall < a.len(),
            "too few contacts formed: {pairs} pairs, {wall} wall"
        );
        assert!(bits(&a) == bits(&b), "{integ:?}: 1 vs 2 threads differ");
        assert!(bits(&a) == bits(&c), "{integ:?}: 1 vs 4 threads differ");
    }
}

#[test]
fn a_run_on_a_saved_bed_repeats_the_settling_run_exactly() {
    use bedload::protocol::run::{run, RunOptions, Silent};
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = small_bed_config(IntegratorKind::Verlet);
    cfg.particles.n = 300;
    cfg.time.spinup = 0.0;
    cfg.time.duration = 0.05;
    cfg.time.output_interval = 0.01;
    cfg.flow.tau_star = Some(0.3);
    cfg.output.precision = bedload::config::Precision::F64;
    let a = dir.path().join("a");
    run(&cfg, &a, &RunOptions::default(), &mut Silent).unwrap();
    let mut cfg_b = cfg.clone();
    cfg_b.particles.bed = a.join("bed.csv").display().to_string();
    let b = dir.path().join("b");
    run(&cfg_b, &b, &RunOptions::default(), &mut Silent).unwrap();
    for f in [
        "series.csv",
        "snapshots/pos.npy",
        "snapshots/vel.npy",
        "snapshots/omega.npy",
        "bed.csv",
    ] {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(
            x == y,
            "{f} differs between the settling run and the run on its saved bed"
        );
    }
    // and the flow did something
    let series = std::fs::read_to_string(a.join("series.csv")).unwrap();
    let last: f64 = series
        .lines()
        .last()
        .unwrap()
        .split(',')
        .nth(2)
        .unwrap()
        .parse()
        .unwrap();
    assert!(last > 0.0, "no transport at tau* = 0.3");
}

#[test]
fn every_kernel_path_gives_the_same_bits() {
    // the scalar kernel, and the vectorised one compiled for 2, 4 (AVX2)
    // and 8 (AVX-512) lanes where the CPU has them: the same IEEE
    // operations in the same order, so the same state to the last bit
    let bits = |s: &bedload::State| postcard::to_allocvec(s).unwrap();
    for integ in [IntegratorKind::Verlet, IntegratorKind::Rk4] {
        let reference = run_on(1, integ, KernelPath::Scalar, 8000);
        let touching = reference.contacts.nonzero_pairs().len();
        assert!(touching > 10, "{integ:?}: only {touching} contacts");
        for path in KernelPath::ALL {
            if path == KernelPath::Scalar || !path.available() {
                continue;
            }
            let s = run_on(2, integ, path, 8000);
            assert!(
                bits(&s) == bits(&reference),
                "{integ:?}: the {} kernel differs from the scalar one",
                path.name()
            );
        }
    }
}

#[test]
fn every_kernel_path_gives_the_same_bits_with_rolling_resistance() {
    // the rolling stage reads each touching pair's normal force from the
    // kernel's output slots: the same state on every path, both integrators
    let bits = |s: &bedload::State| postcard::to_allocvec(s).unwrap();
    for integ in [IntegratorKind::Verlet, IntegratorKind::Rk4] {
        let mut cfg = small_bed_config(integ);
        cfg.contact.rolling_friction = 0.1;
        let reference = run_cfg(&cfg, 1, KernelPath::Scalar, 8000);
        // the rolling resistance acts (the run differs from one without)
        let without = run_cfg(&small_bed_config(integ), 1, KernelPath::Scalar, 8000);
        assert!(reference.contacts.nonzero_pairs().len() > 10);
        assert!(
            bits(&reference) != bits(&without),
            "{integ:?}: rolling changed nothing"
        );
        for path in KernelPath::ALL {
            if path == KernelPath::Scalar || !path.available() {
                continue;
            }
            let s = run_cfg(&cfg, 2, path, 8000);
            assert!(
                bits(&s) == bits(&reference),
                "{integ:?}, rolling: the {} kernel differs from the scalar one",
                path.name()
            );
        }
    }
}

/// A signed zero in the body force (gravity `[-0, 0, -g]` gives each grain
/// -0 in x): the gather adds a pair apart's zeros (+0) to the grain that
/// owns the pair, turning its -0 into +0; the other grain subtracts the
/// zeros, which keeps its -0. Every path gives these signs (a gather that
/// skipped the pairs apart would keep both -0 unless it added +0 in their
/// place).
#[test]
fn every_kernel_path_keeps_the_signs_of_zero_forces() {
    let mut c = dry(IntegratorKind::Verlet);
    c.domain.gravity = [-0.0, 0.0, -9.81];
    // two grains 0.05 D apart along y: a candidate pair, not touching
    let p = DVec3::new(0.05, 0.05, 0.05);
    let pos = [p, p + DVec3::new(0.0, 1.05 * D, 0.0)];
    let force_on = |path: KernelPath| {
        let mut st = state(&pos, &[DVec3::ZERO; 2], &[D, D]);
        let mut s = Stepper::from_config(&c, &st);
        s.kernel = path;
        s.init_forces(&mut st);
        assert_eq!(s.nl.pairs().len(), 1, "one candidate pair");
        st.force
    };
    let reference = force_on(KernelPath::Scalar);
    let signs: Vec<bool> = reference.iter().map(|f| f.x.is_sign_negative()).collect();
    assert!(
        reference.iter().all(|f| f.x == 0.0) && signs.contains(&true) && signs.contains(&false),
        "{reference:?}"
    );
    for path in KernelPath::ALL {
        if path == KernelPath::Scalar || !path.available() {
            continue;
        }
        let f = force_on(path);
        let bits = |f: &[DVec3]| {
            f.iter()
                .map(|v| v.to_array().map(f64::to_bits))
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&f), bits(&reference), "{}", path.name());
    }
}
