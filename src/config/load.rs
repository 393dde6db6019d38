//! Loading a config (preset or file, plus `--set` overrides) and the
//! quantities derived from it.

use super::overrides::{apply_overrides, check_known_keys, locate_key, span_hint};
use super::*;
use crate::error::InputError;

impl Config {
    /// Parse a TOML text (with `source_name` for messages), apply `--set`
    /// overrides, and validate.
    pub fn from_toml_str(
        text: &str,
        source_name: &str,
        overrides: &[String],
    ) -> Result<Config, InputError> {
        let mut value: toml::Value = toml::from_str(text).map_err(|e| InputError::Parse {
            source_name: source_name.into(),
            msg: e.message().to_string() + &span_hint(text, e.span()),
        })?;
        apply_overrides(&mut value, overrides)?;
        Self::from_value(value, source_name)
    }

    /// A preset or a TOML file path, plus overrides, validated.
    pub fn load(preset_or_path: &str, overrides: &[String]) -> Result<Config, InputError> {
        let path = std::path::Path::new(preset_or_path);
        if preset_or_path.ends_with(".toml") || path.is_file() {
            let text = std::fs::read_to_string(path).map_err(|e| InputError::Parse {
                source_name: preset_or_path.into(),
                msg: format!("cannot read: {e}"),
            })?;
            let mut c = Self::from_toml_str(&text, preset_or_path, overrides)?;
            c.resolve_paths(path.parent().unwrap_or(std::path::Path::new(".")));
            Ok(c)
        } else {
            let base = Self::preset(preset_or_path)?;
            let mut value =
                toml::Value::try_from(&base).map_err(|e| InputError::Other(e.to_string()))?;
            apply_overrides(&mut value, overrides)?;
            Self::from_value(value, preset_or_path)
        }
    }

    fn from_value(value: toml::Value, source_name: &str) -> Result<Config, InputError> {
        // A config that gives tau0 overrides the default tau_star.
        let gives_tau0 = value.get("flow").and_then(|f| f.get("tau0")).is_some();
        let gives_tau_star = value.get("flow").and_then(|f| f.get("tau_star")).is_some();
        check_known_keys(&value, source_name)?;
        // Deserialise from text so that errors carry a position, which names the key.
        let text = toml::to_string(&value).map_err(|e| InputError::Other(e.to_string()))?;
        let mut c: Config =
            toml::from_str(&text).map_err(|e: toml::de::Error| InputError::Parse {
                source_name: source_name.into(),
                msg: format!("{}{}", e.message().trim_end(), locate_key(&text, e.span())),
            })?;
        if gives_tau0 && !gives_tau_star {
            c.flow.tau_star = None;
        }
        c.validate()?;
        Ok(c)
    }

    /// Make relative `bed`/`initial` paths relative to the config file's folder.
    fn resolve_paths(&mut self, base: &std::path::Path) {
        for p in [&mut self.particles.bed, &mut self.particles.initial] {
            if !p.is_empty() && std::path::Path::new(p.as_str()).is_relative() {
                let cand = base.join(p.as_str());
                if cand.exists() && !std::path::Path::new(p.as_str()).exists() {
                    *p = cand.display().to_string();
                }
            }
        }
    }

    /// Shields number of the run (from tau_star or tau0).
    pub fn tau_star(&self) -> f64 {
        match (self.flow.tau_star, self.flow.tau0) {
            (Some(t), _) => t,
            (None, Some(t0)) => t0 / self.shields_scale(),
            _ => 0.0,
        }
    }

    /// Bed shear stress tau0, Pa: as given, or tau* (rho_s - rho_f) g d50.
    /// (Taken as given, not through tau*, so that it stays finite without
    /// gravity.)
    pub fn tau0(&self) -> f64 {
        match (self.flow.tau_star, self.flow.tau0) {
            (Some(t), _) => t * self.shields_scale(),
            (None, Some(t0)) => t0,
            _ => 0.0,
        }
    }

    /// (rho_s - rho_f) g d50, Pa.
    pub fn shields_scale(&self) -> f64 {
        (self.particles.density - self.flow.density) * self.g() * self.particles.size.d50
    }

    /// The log law's length unit L, m, for grains of radii `radius` (m):
    /// z1 = `flow.z1_d50` L and z0 = `flow.ks_d50` L / 30. The nominal d50
    /// for `flow.length_scale = "d50"`; for `"sieve"` the sieve
    /// (volume-weighted) median diameter of the grains
    /// ([`crate::laws::sizes::volume_d50`]), the nominal d50 if there are
    /// none.
    pub fn flow_length(&self, radius: &[f64]) -> f64 {
        match self.flow.length_scale {
            LengthScale::D50 => self.particles.size.d50,
            LengthScale::Sieve if radius.is_empty() => self.particles.size.d50,
            LengthScale::Sieve => {
                let d: Vec<f64> = radius.iter().map(|r| 2.0 * r).collect();
                crate::laws::sizes::volume_d50(&d)
            }
        }
    }

    /// Give the keys that `text`, the `config.toml` of a run directory,
    /// lacks the values that run had: a key added to bedload after the run
    /// was made whose default is not what the run did. `flow.length_scale`
    /// (added 2026-12-22 with default `"d50"`, default `"sieve"` since):
    /// every run before it took the log law's lengths in nominal d50. A
    /// config a user writes takes today's defaults; this is only for the
    /// stored config of a run being resumed or kept.
    pub fn as_run_made_it(&mut self, text: &str) {
        let stored = text.parse::<toml::Table>().ok();
        let flow = stored.as_ref().and_then(|t| t.get("flow"));
        if flow.and_then(|f| f.get("length_scale")).is_none() {
            self.flow.length_scale = LengthScale::D50;
        }
    }

    /// Magnitude of gravity, m/s^2.
    pub fn g(&self) -> f64 {
        let [a, b, c] = self.domain.gravity;
        (a * a + b * b + c * c).sqrt()
    }

    /// Shear velocity u_tau = sqrt(tau0 / rho_f), m/s.
    pub fn u_tau(&self) -> f64 {
        (self.tau0() / self.flow.density).sqrt()
    }

    /// Threshold velocity u_th = a_u (u_tau - u_tauc) (eq. 17), m/s.
    pub fn u_threshold(&self) -> f64 {
        crate::laws::transport::threshold_velocity(
            self.u_tau(),
            self.flow.tau_c_star,
            self.particles.density,
            self.flow.density,
            self.g(),
            self.particles.size.d50,
            self.flow.a_u,
        )
        .1
    }
}
