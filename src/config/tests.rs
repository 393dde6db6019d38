//! Config unit tests: every key documented, presets against Table 2.

use super::docs::doc_of;
use super::*;

fn collect_paths(prefix: &str, v: &toml::Value, out: &mut Vec<String>) {
    if let Some(t) = v.as_table() {
        for (k, v) in t {
            let p = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            out.push(p.clone());
            collect_paths(&p, v, out);
        }
    }
}

#[test]
fn every_key_is_documented_and_round_trips() {
    let c = Config::default();
    let v = toml::Value::try_from(&c).unwrap();
    let mut paths = vec![];
    collect_paths("", &v, &mut paths);
    for p in &paths {
        assert!(!doc_of(p).is_empty(), "key {p} has no doc line in KEY_DOCS");
    }
    let text = c.to_commented_toml();
    let back = Config::from_toml_str(&text, "generated", &[]).unwrap();
    assert_eq!(back, c);
}

#[test]
fn presets_are_valid_and_match_table2() {
    for (name, _) in PRESETS {
        let c = Config::preset(name).unwrap();
        c.validate().unwrap();
        let text = c.to_commented_toml();
        assert_eq!(Config::from_toml_str(&text, name, &[]).unwrap(), c);
    }
    let c = Config::preset("paper-3b").unwrap();
    assert_eq!(c.particles.n, 15000);
    assert_eq!(c.tau_star(), 0.1044);
    assert_eq!(c.time.integrator, IntegratorKind::Rk4);
    assert_eq!(
        (
            c.time.spinup,
            c.time.duration,
            c.time.output_interval,
            c.time.dt
        ),
        (2.5, 20.0, 0.05, 5e-6)
    );
}

#[test]
fn tau0_and_tau_star_agree() {
    let c = Config::load("paper-3", &["flow.tau_star=0.1".into()]).unwrap();
    // (2650-1000) * 9.81 * 7.1e-3 * 0.1 = 11.492 Pa
    assert!((c.tau0() - 11.492_415).abs() < 1e-4);
    let text = "[flow]\ntau0 = 11.492415\n";
    let c2 = Config::from_toml_str(text, "t", &[]).unwrap();
    assert!((c2.tau_star() - 0.1).abs() < 1e-8);
    // u_tau = sqrt(11.49/1000) = 0.1072 m/s
    assert!((c2.u_tau() - 0.107_203).abs() < 1e-5);
}

#[test]
fn tau0_without_gravity_stays_finite() {
    // tau0 = 1 Pa without gravity: u_tau = sqrt(1/1000) = 0.0316228 m/s
    // (before, tau0 went through tau* = tau0/0 and came back as NaN)
    let text = "[domain]\ngravity = [0.0, 0.0, 0.0]\n[flow]\ntau0 = 1.0\n";
    let c = Config::from_toml_str(text, "t", &[]).unwrap();
    c.validate().unwrap();
    assert_eq!(c.tau0(), 1.0);
    assert!((c.u_tau() - 0.031_622_776_6).abs() < 1e-10);
    // a Shields number without gravity is refused, naming the key
    let text = "[domain]\ngravity = [0.0, 0.0, 0.0]\n[flow]\ntau_star = 0.1\n";
    let e = Config::from_toml_str(text, "t", &[])
        .and_then(|c| c.validate())
        .unwrap_err()
        .to_string();
    assert!(e.contains("flow.tau_star") && e.contains("tau0"), "{e}");
}

#[test]
fn grain_classes_round_trip_and_bad_values_name_their_key() {
    let text = r#"
version = 1
[[particles.classes]]
name = "gravel"
fraction = 0.5
d50 = 7.1e-3
sigma_g = 1.2
[[particles.classes]]
name = "sand"
fraction = 0.5
d50 = 3.55e-3
density = 2000.0
"#;
    let c = Config::from_toml_str(text, "t", &[]).unwrap();
    assert_eq!(c.particles.classes.len(), 2);
    assert_eq!(c.particles.classes[1].density, Some(2000.0));
    assert_eq!(c.particles.class_densities(), vec![2650.0, 2000.0]);
    assert_eq!(c.particles.min_density(), 2000.0);
    // the written config reads back to the same value
    let back = Config::from_toml_str(&c.to_commented_toml(), "back", &[]).unwrap();
    assert_eq!(back, c);
    // the largest grain: 7.1 mm exp(2.5 ln 1.2) with the sizes drawn by
    // number (the default), and with d50 a volume median 7.1 mm
    // exp(-3 ln^2 1.2) exp(2.5 ln 1.2), the number median times the cut
    let dmax = 7.1e-3 * 1.2f64.powf(2.5);
    assert!((c.max_diameter() / dmax - 1.0).abs() < 1e-12);
    let mut by_volume = c.clone();
    by_volume.particles.size.weighting = Weighting::Volume;
    let dmax = 7.1e-3 * (-3.0 * 1.2f64.ln().powi(2)).exp() * 1.2f64.powf(2.5);
    assert!((by_volume.max_diameter() / dmax - 1.0).abs() < 1e-12);
    for (set, key) in [
        ("particles.classes[0].fraction", "fraction = 0.4"),
        ("particles.classes[1].d50", "d50 = -3.55e-3"),
        ("particles.classes[1].density", "density = 900.0"),
        ("particles.classes[0].sigma_g", "sigma_g = 0.5"),
        ("particles.classes[1].name", "name = \"gravel\""),
    ] {
        let bad = match key.split(' ').next().unwrap() {
            "fraction" => text.replacen("fraction = 0.5", key, 1),
            "d50" => text.replace("d50 = 3.55e-3", key),
            "density" => text.replace("density = 2000.0", key),
            "sigma_g" => text.replace("sigma_g = 1.2", key),
            _ => text.replace("name = \"sand\"", key),
        };
        let e = Config::from_toml_str(&bad, "t", &[])
            .unwrap_err()
            .to_string();
        // fractions that do not sum to 1 are the list's fault
        let want = if set.ends_with("fraction") {
            "particles.classes"
        } else {
            set
        };
        assert!(e.contains(want), "{set}: {e}");
    }
    let e = Config::from_toml_str(&text.replace("sigma_g = 1.2", "sigma = 1.2"), "t", &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("sigma"), "{e}");
}

/// A run directory's config.toml written before `flow.length_scale`
/// existed ran with the lengths in nominal d50: resumed or kept, it does so
/// still, while a config that names the key, or a new one, takes what it
/// says or today's default (the sieve median).
#[test]
fn a_stored_config_without_length_scale_keeps_the_nominal_d50() {
    let cfg = Config::preset("paper-3").unwrap();
    assert_eq!(cfg.flow.length_scale, LengthScale::Sieve);
    let text = cfg.to_commented_toml();
    assert!(text.contains("length_scale = \"sieve\""), "{text}");
    let old: String = text
        .lines()
        .filter(|l| !l.starts_with("length_scale"))
        .map(|l| format!("{l}\n"))
        .collect();
    let mut c = Config::from_toml_str(&old, "old config.toml", &[]).unwrap();
    assert_eq!(c.flow.length_scale, LengthScale::Sieve);
    c.as_run_made_it(&old);
    assert_eq!(c.flow.length_scale, LengthScale::D50);
    let mut c = Config::from_toml_str(&text, "config.toml", &[]).unwrap();
    c.as_run_made_it(&text);
    assert_eq!(c.flow.length_scale, LengthScale::Sieve);
}
