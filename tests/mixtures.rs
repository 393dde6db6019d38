//! Grain mixtures (`[[particles.classes]]`, beyond the paper) against hand
//! calculations: the class fractions a fill draws, each class's grain
//! density in gravity, buoyancy and added mass (a lone grain of each of two
//! densities settles at its own terminal velocity), and a small mixture run
//! end to end (class.npy, bed.csv round trip, VTK, per-class analysis whose
//! transports sum to the total). Without classes the bits are unchanged:
//! tests/golden.rs.

mod common;
use bedload::config::{Config, GrainClass, IntegratorKind};
use bedload::engine::stepper::Stepper;
use common::*;
use glam::DVec3;
use rand::SeedableRng;

fn class(name: &str, fraction: f64, d50: f64, sigma_g: f64, density: Option<f64>) -> GrainClass {
    GrainClass {
        name: name.into(),
        fraction,
        d50,
        sigma_g,
        density,
    }
}

/// A bimodal gravel-sand-like mix: 50/50 by volume of 7.1 mm and 3.55 mm.
fn bimodal(c: &mut Config) {
    c.particles.classes = vec![
        class("coarse", 0.5, 7.1e-3, 1.0, None),
        class("fine", 0.5, 3.55e-3, 1.0, None),
    ];
}

#[test]
fn drawn_class_fractions_match_the_config_within_binomial_error() {
    // Uniform classes: a grain is coarse with probability
    // p = (0.5 / 7.1^3) / (0.5 / 7.1^3 + 0.5 / 3.55^3) = 1 / (1 + 8) = 1/9.
    let mut c = Config::default();
    bimodal(&mut c);
    c.validate().unwrap();
    let p = c.particles.class_probabilities();
    assert!((p[0] - 1.0 / 9.0).abs() < 1e-15, "{p:?}");
    let n = 20_000;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
    let (d, cl) = c.particles.draw(n, &mut rng);
    let coarse = cl.iter().filter(|&&k| k == 0).count() as f64;
    // binomial: mean n p = 2222.2, sd sqrt(n p (1 - p)) = 44.4
    let sd = (n as f64 * p[0] * (1.0 - p[0])).sqrt();
    assert!((sd - 44.44).abs() < 0.01);
    assert!((coarse - n as f64 * p[0]).abs() < 4.0 * sd, "{coarse}");
    // each grain has its class's diameter
    for (dk, k) in d.iter().zip(&cl) {
        assert_eq!(*dk, if *k == 0 { 7.1e-3 } else { 3.55e-3 });
    }
    // Volume fraction of the coarse class, phi = 8 n_c / (8 n_c + n_f): its
    // sd follows from the binomial one by d phi / d n_c = 8 n / (8 n_c +
    // n_f)^2 (= 1/(2n) / (1/9) = 4.5 / n at the mean).
    let vol = |k: u8| {
        cl.iter()
            .zip(&d)
            .filter(|(c, _)| **c == k)
            .map(|(_, x)| x.powi(3))
            .sum::<f64>()
    };
    let phi = vol(0) / (vol(0) + vol(1));
    let sd_phi = 4.5 / n as f64 * sd;
    assert!((phi - 0.5).abs() < 4.0 * sd_phi, "{phi} +- {sd_phi}");

    // Lognormal classes (sigma_g = 1.3, 2.5-sigma truncation) of a 30/70
    // mix: the probabilities use the truncated-normal moment <d^3>, so the
    // realised volume fraction is 0.3 within its sampling error, from the
    // delta method: sd(phi) = sd(X_c - phi X) / (sqrt(n) mean(X)) with X the
    // grain volume and X_c the volume of the grains of the class.
    c.particles.classes = vec![
        class("coarse", 0.3, 4e-3, 1.3, None),
        class("fine", 0.7, 2e-3, 1.3, None),
    ];
    c.validate().unwrap();
    let n = 100_000;
    let (d, cl) = c.particles.draw(n, &mut rng);
    let x: Vec<f64> = d.iter().map(|v| v.powi(3)).collect();
    let xc: Vec<f64> = x
        .iter()
        .zip(&cl)
        .map(|(v, k)| if *k == 0 { *v } else { 0.0 })
        .collect();
    let phi = xc.iter().sum::<f64>() / x.iter().sum::<f64>();
    let r: Vec<f64> = xc.iter().zip(&x).map(|(a, b)| a - phi * b).collect();
    let mean_x = x.iter().sum::<f64>() / n as f64;
    let var_r = r.iter().map(|v| v * v).sum::<f64>() / (n as f64 - 1.0);
    let sd_phi = var_r.sqrt() / ((n as f64).sqrt() * mean_x);
    assert!(sd_phi < 0.01, "{sd_phi}");
    assert!((phi - 0.3).abs() < 4.0 * sd_phi, "{phi} +- {sd_phi}");
    // a class draws from its own law: every coarse grain inside its
    // truncation 4 mm * exp(+- 2.5 ln 1.3) (grain sizes by number, the
    // default weighting: 4 mm is the class's number median)
    let med = 4e-3;
    let (lo, hi) = (med / 1.3f64.powf(2.5), med * 1.3f64.powf(2.5));
    assert!(d
        .iter()
        .zip(&cl)
        .filter(|(_, k)| **k == 0)
        .all(|(v, _)| *v >= lo * (1.0 - 1e-12) && *v <= hi * (1.0 + 1e-12)));
}

#[test]
fn filled_bed_carries_the_drawn_classes_and_is_deterministic() {
    let mut c = Config::default();
    bimodal(&mut c);
    c.domain.lx = 0.06;
    c.domain.ly = 0.04;
    c.particles.n = 450;
    let a = bedload::protocol::setup::fill(&c).unwrap();
    let b = bedload::protocol::setup::fill(&c).unwrap();
    assert_eq!(a, b, "same seed, same bed");
    assert_eq!(a.class.len(), 450);
    for (r, k) in a.radius.iter().zip(&a.class) {
        assert_eq!(2.0 * r, if *k == 0 { 7.1e-3 } else { 3.55e-3 });
    }
    // 450 grains, p = 1/9: 50 coarse expected, sd 6.7
    let coarse = a.class.iter().filter(|&&k| k == 0).count() as f64;
    assert!((coarse - 50.0).abs() < 4.0 * 6.67, "{coarse}");
    // one material: no classes in the state
    let plain = bedload::protocol::setup::fill(&Config {
        particles: bedload::config::Particles {
            classes: Vec::new(),
            ..c.particles.clone()
        },
        ..c.clone()
    })
    .unwrap();
    assert!(plain.class.is_empty());
}

#[test]
fn each_class_settles_at_the_terminal_velocity_of_its_own_density() {
    let mut c = still_water(dry(IntegratorKind::Verlet), true);
    c.domain.gravity = [0.0, 0.0, -9.81];
    c.time.dt = 2e-5;
    c.particles.classes = vec![
        class("light", 0.5, D, 1.0, Some(1500.0)),
        class("heavy", 0.5, D, 1.0, None),
    ];
    c.validate().unwrap();
    let mut st = state(
        &[DVec3::new(0.025, 0.05, 10.0), DVec3::new(0.075, 0.05, 10.0)],
        &[DVec3::ZERO; 2],
        &[D, D],
    );
    st.class = vec![0, 1];
    let mut s = Stepper::from_config(&c, &st);
    st.flow.drag_on = true;
    s.init_forces(&mut st);
    // masses by class: rho_i pi d^3 / 6
    let v = std::f64::consts::PI / 6.0 * D.powi(3);
    assert!((s.mass(0) / (1500.0 * v) - 1.0).abs() < 1e-14);
    assert!((s.mass(1) / (2650.0 * v) - 1.0).abs() < 1e-14);
    // first step from rest: no drag yet, so a = (rho_s - rho_f) g / (rho_s
    // + c_m rho_f) (gravity, buoyancy and added mass of each grain's own
    // density): 2.803 m/s^2 and 5.178 m/s^2
    s.step(&mut st);
    for (i, rho) in [(0, 1500.0), (1, 2650.0)] {
        let a = (rho - 1000.0) * 9.81 / (rho + 0.5 * 1000.0);
        let got = -st.vel[i].z / c.time.dt;
        assert!(
            (got / a - 1.0).abs() < 1e-3,
            "class {i}: a = {got}, expected {a}"
        );
    }
    for _ in 0..100_000 {
        s.step(&mut st); // 2 s
    }
    let (w_light, w_heavy) = (terminal_velocity(D, 1500.0), terminal_velocity(D, 2650.0));
    // about 0.30 m/s and 0.57 m/s
    assert!(w_light > 0.28 && w_light < 0.33, "{w_light}");
    assert!(w_heavy > 0.55 && w_heavy < 0.59, "{w_heavy}");
    for (i, w) in [(0, w_light), (1, w_heavy)] {
        assert!(
            (-st.vel[i].z - w).abs() < 1e-6 * w,
            "class {i}: w = {} expected {w}",
            -st.vel[i].z
        );
    }
}

/// A ~250-grain bimodal bed with a light fine class; 10 ms frames, 20 ms
/// spin-up and 40 ms of statistics.
const MIX: &str = r#"
version = 1
name = "mix"
seed = 3
[domain]
lx = 0.06
ly = 0.04
[particles]
n = 250
[[particles.classes]]
name = "coarse"
fraction = 0.6
d50 = 7.1e-3
[[particles.classes]]
name = "fine"
fraction = 0.4
d50 = 4.5e-3
density = 2000.0
[flow]
tau_star = 0.25
[time]
integrator = "verlet"
spinup = 0.02
duration = 0.04
output_interval = 0.01
[settle]
min_time = 0.1
max_time = 2.0
ke_threshold = 1e-8
[output]
precision = "f64"
"#;

#[test]
fn mixture_run_writes_classes_and_its_per_class_transport_sums_to_the_total() {
    let bin = env!("CARGO_BIN_EXE_bedload");
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(dir.join("mix.toml"), MIX).unwrap();
    let (rc, _, err) = bedload_in(
        bin,
        &["run", "mix.toml", "--out", "a", "--threads", "1"],
        dir,
    );
    assert_eq!(rc, 0, "{err}");
    let run = dir.join("a");
    // class.npy and the manifest's classes
    let data = bedload::analysis::RunData::load(&run).unwrap();
    assert_eq!(data.n_classes(), 2);
    assert_eq!(data.manifest.classes[1].name, "fine");
    assert_eq!(data.manifest.classes[1].density, 2000.0);
    assert_eq!(data.manifest.classes[0].density, 2650.0);
    for (d, k) in data.diameter.iter().zip(&data.class) {
        assert_eq!(*d, [7.1e-3, 4.5e-3][*k as usize]);
    }
    // bed.csv has the class column and a run from it keeps the classes
    let bed = bedload::protocol::setup::read_particle_csv(&run.join("bed.csv")).unwrap();
    assert_eq!(bed.class, data.class);
    let (rc, _, err) = bedload_in(
        bin,
        &[
            "run",
            "mix.toml",
            "--out",
            "b",
            "--threads",
            "1",
            "--set",
            "particles.bed=a/bed.csv",
            "--set",
            "time.spinup=0.01",
            "--set",
            "time.duration=0.01",
        ],
        dir,
    );
    assert_eq!(rc, 0, "{err}");
    let again = bedload::analysis::RunData::load(&dir.join("b")).unwrap();
    assert_eq!(again.class, data.class);
    // a bed with classes needs the config's classes
    let (rc, _, err) = bedload_in(
        bin,
        &["config", "demo", "--set", "particles.bed=a/bed.csv"],
        dir,
    );
    assert_eq!(rc, 2, "{err}");
    assert!(err.contains("particles.classes"), "{err}");

    // per-class analysis
    let params = bedload::analysis::AnalysisParams {
        figures: false,
        ..Default::default()
    };
    let s = bedload::analysis::analyze_run(&run, &params).unwrap();
    let c = s.classes.as_ref().expect("per-class statistics");
    assert_eq!(c.classes.len(), 2);
    let total = s.transport.q_star_mean;
    assert!(total > 0.0, "{total}");
    let sum: f64 = c.classes.iter().map(|k| k.q_star_mean).sum();
    assert!(
        (sum - total).abs() <= 1e-12 * total.abs(),
        "{sum} vs {total}"
    );
    assert!((c.q_star_sum - total).abs() <= 1e-12 * total.abs());
    // surface fractions: shares of the bed-surface samples
    let f: f64 = c.classes.iter().map(|k| k.surface_fraction).sum();
    assert!((f - 1.0).abs() < 1e-12, "{f}");
    let samples: usize = c.classes.iter().map(|k| k.surface_samples).sum();
    assert_eq!(samples, s.bed.samples);
    let events: usize = c.classes.iter().map(|k| k.events).sum();
    assert_eq!(events, s.entrainment.events);
    // realised volume fractions of the whole bed: by hand from the grains
    let v = |k: u8| {
        data.class
            .iter()
            .zip(&data.diameter)
            .filter(|(c, _)| **c == k)
            .map(|(_, d)| d.powi(3))
            .sum::<f64>()
    };
    let phi0 = v(0) / (v(0) + v(1));
    assert!((c.classes[0].volume_fraction - phi0).abs() < 1e-12);
    for f in ["classes.csv", "classes.md", "entrainment_hist_by_class.csv"] {
        assert!(run.join("analysis").join(f).is_file(), "{f}");
    }
    let json = std::fs::read_to_string(run.join("analysis/summary.json")).unwrap();
    assert!(json.contains("\"surface_fraction\""));

    // VTK: a `class` point field
    let (rc, _, err) = bedload_in(
        bin,
        &["export", "vtk", "a", "--ascii", "--every", "100"],
        dir,
    );
    assert_eq!(rc, 0, "{err}");
    let vtp = std::fs::read_to_string(run.join("vtk/frame_00000.vtp")).unwrap();
    assert!(vtp.contains("Name=\"class\""), "no class field");
}
