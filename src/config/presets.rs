//! The built-in presets: `demo` and the paper's Table 2.

use super::*;
use crate::error::InputError;

/// Names of the built-in presets, with a one-line description.
pub const PRESETS: &[(&str, &str)] = &[
    (
        "demo",
        "short run 3 (N = 3000, tau* = 0.1044, Verlet, t_s = 1 s, T = 2 s): ~10 min on 2 cores",
    ),
    (
        "paper-1",
        "paper run 1: N = 3000, tau* = 0.1193, RK4, t_s = 2.5 s, T = 20 s",
    ),
    ("paper-2", "paper run 2: N = 3000, tau* = 0.1052"),
    ("paper-3", "paper run 3: N = 3000, tau* = 0.1044"),
    (
        "paper-3a",
        "paper run 3a: N = 10000 (bed ~16 d50), tau* = 0.1044",
    ),
    (
        "paper-3b",
        "paper run 3b: N = 15000 (bed ~25 d50), tau* = 0.1044",
    ),
    ("paper-4", "paper run 4: N = 3000, tau* = 0.0915"),
    ("paper-5", "paper run 5: N = 3000, tau* = 0.0908"),
    ("paper-6", "paper run 6: N = 3000, tau* = 0.0844"),
    ("paper-7", "paper run 7: N = 3000, tau* = 0.0757"),
];

/// The paper's Table 2: (run label, N, tau*).
pub const PAPER_TABLE2: &[(&str, usize, f64)] = &[
    ("1", 3000, 0.1193),
    ("2", 3000, 0.1052),
    ("3", 3000, 0.1044),
    ("3a", 10000, 0.1044),
    ("3b", 15000, 0.1044),
    ("4", 3000, 0.0915),
    ("5", 3000, 0.0908),
    ("6", 3000, 0.0844),
    ("7", 3000, 0.0757),
];

impl Config {
    /// A built-in preset by name.
    pub fn preset(name: &str) -> Result<Config, InputError> {
        let mut c = Config::default();
        if name == "demo" {
            c.name = "demo".into();
            c.time.integrator = IntegratorKind::Verlet;
            c.time.spinup = 1.0;
            c.time.duration = 2.0;
            return Ok(c);
        }
        if let Some(label) = name.strip_prefix("paper-") {
            if let Some(&(_, n, ts)) = PAPER_TABLE2.iter().find(|(l, _, _)| *l == label) {
                c.name = name.into();
                c.particles.n = n;
                c.flow.tau_star = Some(ts);
                return Ok(c);
            }
        }
        let names: Vec<&str> = PRESETS.iter().map(|p| p.0).collect();
        Err(InputError::UnknownPreset {
            name: name.into(),
            hint: nearest_hint(name, &names),
        })
    }

    /// A note for a run whose statistics window differs from its base's
    /// (`preset_or_path` loaded without overrides), e.g. a paper preset run
    /// with a shorter t_s or T: recorded as the manifest's `scale_note`, so
    /// that every table and figure made from the run says so. `None` when the
    /// window is the base's, or when the base cannot be loaded.
    pub fn window_note(&self, preset_or_path: &str) -> Option<String> {
        let base = Config::load(preset_or_path, &[]).ok()?;
        let (ts, t) = (base.time.spinup, base.time.duration);
        if self.time.spinup == ts && self.time.duration == t {
            return None;
        }
        Some(format!(
            "changed window: t_s = {} s, T = {} s instead of {}'s {ts} s, {t} s",
            self.time.spinup, self.time.duration, base.name
        ))
    }
}
