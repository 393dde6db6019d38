#![allow(clippy::neg_cmp_op_on_partial_ord)]
//! Sweep specifications: a list of runs to make from one base configuration
//! with per-run overrides (parsing and planning only; the engine runs them).
//!
//! ```toml
//! version = 1
//! name = "paper"
//! base = "paper-3"          # a preset name or a path to a config TOML
//! scale_run = 0.1           # optional: ask the engine to scale each run
//! [[run]]
//! label = "1"
//! set = { "flow.tau_star" = 0.1193 }   # overrides in --set dotted-key form
//! [[run]]
//! label = "3a"
//! base = "paper-3a"         # optional per-run base
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

pub use crate::io::rundir::{is_run_finished, run_status};

/// Supported `version` of the sweep file format.
pub const SWEEP_VERSION: u32 = 1;

/// One run of a sweep as written in the file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepRun {
    /// Label: also the run's directory name under the sweep directory and the
    /// key matched to the paper's tables (`1`..`7`, `3a`, `3b`). Letters,
    /// digits, `.`, `_` and `-` only.
    pub label: String,
    /// Base for this run (overrides the sweep's `base`).
    #[serde(default)]
    pub base: Option<String>,
    /// Overrides as dotted keys, as the CLI's `--set key=value`.
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
}

/// A sweep file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Format version (must be 1).
    pub version: u32,
    /// Name of the sweep.
    pub name: String,
    /// Default base: a preset name or a path to a config TOML.
    pub base: String,
    /// Optional factor by which the engine scales each run down (e.g. 0.1
    /// for a quick look); such runs must carry a `scale_note` in their
    /// manifest so the analysis marks its outputs.
    #[serde(default)]
    pub scale_run: Option<f64>,
    /// The runs (`[[run]]` tables).
    #[serde(rename = "run")]
    pub runs: Vec<SweepRun>,
    /// How to submit it to a SLURM cluster (`bedload sweep --slurm`;
    /// docs/cluster.md). Optional; changes no run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slurm: Option<crate::sweep::slurm::SlurmSpec>,
}

/// One run to make.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRequest {
    /// Run label.
    pub label: String,
    /// Preset name or path to a config TOML.
    pub base: String,
    /// `--set` overrides: (dotted key, value in TOML syntax, e.g. `0.1193`,
    /// `true`, `"text"` with quotes for strings), in key order.
    pub overrides: Vec<(String, String)>,
    /// Output directory of the run: `sweep_dir/<label>`.
    pub dir: PathBuf,
    /// The sweep's `scale_run` factor, if any.
    pub scale: Option<f64>,
}

fn valid_label(l: &str) -> bool {
    !l.is_empty()
        && l != "."
        && l != ".."
        && l.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))
}

impl SweepSpec {
    /// Parse and validate a sweep from TOML text (`origin` names it in
    /// errors): version 1, at least one run, unique valid labels, non-empty
    /// bases and keys, positive `scale_run`.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<SweepSpec> {
        let spec: SweepSpec =
            toml::from_str(text).with_context(|| format!("{origin}: not a valid sweep file"))?;
        spec.validate().with_context(|| origin.to_string())?;
        Ok(spec)
    }

    /// Read a sweep file.
    pub fn load(path: &Path) -> Result<SweepSpec> {
        let t = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        SweepSpec::from_toml_str(&t, &path.display().to_string())
    }

    /// A built-in sweep by name, or else a sweep file at that path.
    pub fn resolve(name_or_path: &str) -> Result<SweepSpec> {
        if let Some(s) = SweepSpec::builtin(name_or_path) {
            return Ok(s);
        }
        let p = Path::new(name_or_path);
        if p.exists() {
            return SweepSpec::load(p);
        }
        bail!(
            "`{name_or_path}` is neither a built-in sweep ({}) nor a sweep file",
            SweepSpec::builtin_names().join(", ")
        )
    }

    /// Names of the built-in sweeps.
    pub fn builtin_names() -> Vec<&'static str> {
        vec!["paper"]
    }

    /// Built-in sweeps: `paper` = the paper's Table 2 (runs 1-7, 3a, 3b with
    /// presets `paper-1`..`paper-7`, `paper-3a`, `paper-3b`).
    pub fn builtin(name: &str) -> Option<SweepSpec> {
        match name {
            "paper" => Some(SweepSpec {
                version: SWEEP_VERSION,
                name: "paper".into(),
                base: "paper-3".into(),
                scale_run: None,
                runs: crate::analysis::paper::table2()
                    .map(|r| SweepRun {
                        label: r.run.into(),
                        base: Some(format!("paper-{}", r.run)),
                        set: BTreeMap::new(),
                    })
                    .collect(),
                slurm: None,
            }),
            _ => None,
        }
    }

    /// Check the spec (see [`SweepSpec::from_toml_str`]).
    pub fn validate(&self) -> Result<()> {
        if self.version != SWEEP_VERSION {
            bail!(
                "sweep version {} is not supported (expected {SWEEP_VERSION})",
                self.version
            );
        }
        if self.base.trim().is_empty() {
            bail!("sweep `base` is empty");
        }
        if self.runs.is_empty() {
            bail!("the sweep has no [[run]] entries");
        }
        if let Some(f) = self.scale_run {
            if !(f > 0.0) || !f.is_finite() {
                bail!("`scale_run` = {f} must be positive");
            }
        }
        if let Some(s) = &self.slurm {
            s.validate()?;
        }
        let mut seen = std::collections::BTreeSet::new();
        for r in &self.runs {
            if !valid_label(&r.label) {
                bail!(
                    "run label `{}` must be letters, digits, `.`, `_` or `-`",
                    r.label
                );
            }
            if !seen.insert(r.label.as_str()) {
                bail!("run label `{}` appears twice", r.label);
            }
            if r.base.as_ref().is_some_and(|b| b.trim().is_empty()) {
                bail!("run `{}`: `base` is empty", r.label);
            }
            if let Some(k) = r.set.keys().find(|k| {
                k.is_empty()
                    || k.split('.').any(|p| p.is_empty())
                    || k.contains(char::is_whitespace)
            }) {
                bail!("run `{}`: override key `{k}` is not a dotted key", r.label);
            }
        }
        Ok(())
    }
}

/// The runs of a sweep, each with its directory `sweep_dir/<label>`.
pub fn plan(spec: &SweepSpec, sweep_dir: &Path) -> Vec<RunRequest> {
    spec.runs
        .iter()
        .map(|r| RunRequest {
            label: r.label.clone(),
            base: r.base.clone().unwrap_or_else(|| spec.base.clone()),
            overrides: r
                .set
                .iter()
                .map(|(k, v)| (k.clone(), v.to_string()))
                .collect(),
            dir: sweep_dir.join(&r.label),
            scale: spec.scale_run,
        })
        .collect()
}

/// The runs of `plan` whose directory is not yet finished.
pub fn pending(spec: &SweepSpec, sweep_dir: &Path) -> Vec<RunRequest> {
    plan(spec, sweep_dir)
        .into_iter()
        .filter(|r| !is_run_finished(&r.dir))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_plan() {
        let t = r#"
version = 1
name = "mini"
base = "paper-3"
scale_run = 0.25
[[run]]
label = "1"
set = { "flow.tau_star" = 0.1193, "output.precision" = "f4" }
[[run]]
label = "3a"
base = "paper-3a"
"#;
        let s = SweepSpec::from_toml_str(t, "test").unwrap();
        let p = plan(&s, Path::new("/tmp/sw"));
        assert_eq!(p.len(), 2);
        assert_eq!(p[0].base, "paper-3");
        assert_eq!(
            p[0].overrides,
            vec![
                ("flow.tau_star".to_string(), "0.1193".to_string()),
                ("output.precision".to_string(), "\"f4\"".to_string())
            ]
        );
        assert_eq!(p[0].dir, Path::new("/tmp/sw/1"));
        assert_eq!(p[1].base, "paper-3a");
        assert_eq!(p[1].scale, Some(0.25));
    }

    #[test]
    fn rejects_bad_specs() {
        let unknown = "version = 1\nname='a'\nbase='b'\nbogus=1\n[[run]]\nlabel='1'\n";
        let e = SweepSpec::from_toml_str(unknown, "t").unwrap_err();
        assert!(format!("{e:#}").contains("bogus"), "{e:#}");
        let dup = "version = 1\nname='a'\nbase='b'\n[[run]]\nlabel='1'\n[[run]]\nlabel='1'\n";
        assert!(SweepSpec::from_toml_str(dup, "t").is_err());
        let v2 = "version = 2\nname='a'\nbase='b'\n[[run]]\nlabel='1'\n";
        assert!(SweepSpec::from_toml_str(v2, "t").is_err());
        let bad = "version = 1\nname='a'\nbase='b'\n[[run]]\nlabel='../x'\n";
        assert!(SweepSpec::from_toml_str(bad, "t").is_err());
        let none = "version = 1\nname='a'\nbase='b'\nrun = []\n";
        assert!(SweepSpec::from_toml_str(none, "t").is_err());
    }

    #[test]
    fn builtin_paper_is_table2() {
        let s = SweepSpec::resolve("paper").unwrap();
        s.validate().unwrap();
        let labels: Vec<&str> = s.runs.iter().map(|r| r.label.as_str()).collect();
        assert_eq!(labels, ["1", "2", "3", "3a", "3b", "4", "5", "6", "7"]);
        let p = plan(&s, Path::new("runs/paper"));
        assert_eq!(p[3].base, "paper-3a");
        assert!(p.iter().all(|r| r.overrides.is_empty()));
    }

    #[test]
    fn finished_detection() {
        let d = tempfile::tempdir().unwrap();
        assert!(!is_run_finished(d.path()));
        std::fs::write(d.path().join("manifest.json"), r#"{"status":"running"}"#).unwrap();
        assert!(!is_run_finished(d.path()));
        std::fs::write(d.path().join("manifest.json"), r#"{"status":"finished"}"#).unwrap();
        assert!(is_run_finished(d.path()));
        std::fs::write(d.path().join("manifest.json"), "{not json").unwrap();
        assert!(!is_run_finished(d.path()));
        assert!(run_status(d.path()).is_err());
    }
}
