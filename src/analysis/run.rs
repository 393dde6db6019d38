//! Reading a run directory (format: docs/output.md) into memory.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use crate::io::npy;

/// The manifest keys the analysis needs (SI units). Unknown keys are
/// ignored. Each key is looked up at the top level of `manifest.json` and,
/// failing that, one level down in any nested object (so a manifest that
/// groups them, e.g. under `"derived"`, also works).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Number of particles N.
    pub n_particles: usize,
    /// Nominal d50 (m); q*, tau* and every /d50 use it.
    pub d50_nominal: f64,
    /// Box length (m, x, periodic).
    pub lx: f64,
    /// Box width (m, y, periodic).
    pub ly: f64,
    /// Particle density (kg/m^3).
    pub rho_s: f64,
    /// Fluid density (kg/m^3).
    pub rho_f: f64,
    /// Gravity magnitude (m/s^2).
    pub g: f64,
    /// Shields number tau*.
    pub tau_star: f64,
    /// Bed shear stress tau0 (Pa).
    pub tau0: f64,
    /// Shear velocity u_tau (m/s).
    pub u_tau: f64,
    /// Spin-up time t_s (s).
    pub spinup: f64,
    /// Statistics window T (s).
    pub duration: f64,
    /// Snapshot interval (s).
    pub output_interval: f64,
    /// Run status (`running`, `interrupted`, `failed`, `finished`).
    pub status: String,
    /// Kinematic viscosity (m^2/s); optional key `nu`, default 1e-6.
    pub nu: f64,
    /// Optional key `scale_note`: set by the engine when the run was scaled
    /// down from the paper's (fewer particles, shorter time...).
    pub scale_note: Option<String>,
}

fn lookup<'a>(v: &'a serde_json::Value, key: &str) -> Option<&'a serde_json::Value> {
    if let Some(x) = v.get(key) {
        return Some(x);
    }
    v.as_object()?
        .values()
        .filter(|x| x.is_object())
        .find_map(|x| x.get(key))
}

impl Manifest {
    /// Parse a manifest from JSON text; `origin` names the file in errors.
    pub fn from_json(text: &str, origin: &str) -> Result<Manifest> {
        let v: serde_json::Value =
            serde_json::from_str(text).with_context(|| format!("{origin}: not valid JSON"))?;
        let num = |k: &str| -> Result<f64> {
            let x = lookup(&v, k).with_context(|| format!("{origin}: missing key `{k}`"))?;
            x.as_f64()
                .with_context(|| format!("{origin}: key `{k}` is not a number ({x})"))
        };
        let status = lookup(&v, "status")
            .with_context(|| format!("{origin}: missing key `status`"))?
            .as_str()
            .with_context(|| format!("{origin}: key `status` is not a string"))?
            .to_string();
        let n = num("n_particles")?;
        if !(n >= 0.0) || n.fract() != 0.0 {
            bail!("{origin}: `n_particles` = {n} is not a whole number");
        }
        let m = Manifest {
            n_particles: n as usize,
            d50_nominal: num("d50_nominal")?,
            lx: num("lx")?,
            ly: num("ly")?,
            rho_s: num("rho_s")?,
            rho_f: num("rho_f")?,
            g: num("g")?,
            tau_star: num("tau_star")?,
            tau0: num("tau0")?,
            u_tau: num("u_tau")?,
            spinup: num("spinup")?,
            duration: num("duration")?,
            output_interval: num("output_interval")?,
            status,
            nu: lookup(&v, "nu").and_then(|x| x.as_f64()).unwrap_or(1e-6),
            scale_note: lookup(&v, "scale_note")
                .and_then(|x| x.as_str())
                .map(str::to_string),
        };
        for (k, x) in [
            ("d50_nominal", m.d50_nominal),
            ("lx", m.lx),
            ("ly", m.ly),
            ("rho_s", m.rho_s),
            ("rho_f", m.rho_f),
            ("g", m.g),
            ("output_interval", m.output_interval),
        ] {
            if !(x > 0.0) || !x.is_finite() {
                bail!("{origin}: `{k}` = {x} must be positive");
            }
        }
        Ok(m)
    }

    /// Read `dir/manifest.json`.
    pub fn load(dir: &Path) -> Result<Manifest> {
        let p = dir.join("manifest.json");
        let text =
            std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
        Manifest::from_json(&text, &p.display().to_string())
    }

    /// Relative density s = rho_s / rho_f.
    pub fn s(&self) -> f64 {
        self.rho_s / self.rho_f
    }
}

/// A run's snapshots in memory, as f64 (F frames, N particles).
#[derive(Debug, Clone)]
pub struct RunData {
    /// The run directory.
    pub dir: PathBuf,
    /// Its manifest.
    pub manifest: Manifest,
    /// Frame times (s since the fluid was switched on), length F.
    pub time: Vec<f64>,
    /// Number of particles N.
    pub n: usize,
    /// Centre positions (m), F*N*3, wrapped into the box.
    pub pos: Vec<f64>,
    /// Periodic image counters (x, y), F*N*2.
    pub image: Vec<i32>,
    /// Velocities (m/s), F*N*3.
    pub vel: Vec<f64>,
    /// Diameters (m), N.
    pub diameter: Vec<f64>,
    /// Fixed (roughness) particles, N.
    pub fixed: Vec<bool>,
}

fn read(path: &Path, shape_want: &[Option<usize>]) -> Result<(Vec<usize>, Vec<f64>)> {
    if !path.exists() {
        bail!("missing file {}", path.display());
    }
    let (shape, data) =
        npy::read_f64(path).with_context(|| format!("cannot read {}", path.display()))?;
    let ok = shape.len() == shape_want.len()
        && shape
            .iter()
            .zip(shape_want)
            .all(|(s, w)| w.is_none_or(|w| w == *s));
    if !ok {
        bail!(
            "{}: shape {:?} does not match the expected {:?} (None = any)",
            path.display(),
            shape,
            shape_want
        );
    }
    Ok((shape, data))
}

impl RunData {
    /// Load a run directory: `manifest.json` and `snapshots/{time, pos,
    /// image, vel, diameter, fixed}.npy`. Fails naming the missing file or
    /// manifest key, or the array whose shape does not match.
    pub fn load(dir: &Path) -> Result<RunData> {
        let manifest = Manifest::load(dir)?;
        let s = dir.join("snapshots");
        let (_, diameter) = read(&s.join("diameter.npy"), &[None])?;
        let n = diameter.len();
        if n != manifest.n_particles {
            bail!(
                "{}: {} diameters but the manifest says n_particles = {}",
                s.join("diameter.npy").display(),
                n,
                manifest.n_particles
            );
        }
        let (_, fixed) = read(&s.join("fixed.npy"), &[Some(n)])?;
        let (tshape, time) = read(&s.join("time.npy"), &[None])?;
        let f = tshape[0];
        let (_, pos) = read(&s.join("pos.npy"), &[Some(f), Some(n), Some(3)])?;
        let (_, vel) = read(&s.join("vel.npy"), &[Some(f), Some(n), Some(3)])?;
        let (_, image) = read(&s.join("image.npy"), &[Some(f), Some(n), Some(2)])?;
        Ok(RunData {
            dir: dir.to_path_buf(),
            manifest,
            time,
            n,
            pos,
            image: image.into_iter().map(|v| v as i32).collect(),
            vel,
            diameter,
            fixed: fixed.into_iter().map(|v| v != 0.0).collect(),
        })
    }

    /// Number of frames F.
    pub fn frames(&self) -> usize {
        self.time.len()
    }

    /// Centre of particle `p` at frame `k` (m).
    #[inline]
    pub fn pos_at(&self, k: usize, p: usize) -> [f64; 3] {
        let i = (k * self.n + p) * 3;
        [self.pos[i], self.pos[i + 1], self.pos[i + 2]]
    }

    /// Velocity of particle `p` at frame `k` (m/s).
    #[inline]
    pub fn vel_at(&self, k: usize, p: usize) -> [f64; 3] {
        let i = (k * self.n + p) * 3;
        [self.vel[i], self.vel[i + 1], self.vel[i + 2]]
    }

    /// Unwrapped streamwise position x + image_x Lx of particle `p` at
    /// frame `k` (m).
    #[inline]
    pub fn x_unwrapped(&self, k: usize, p: usize) -> f64 {
        let i = k * self.n + p;
        self.pos[i * 3] + self.image[i * 2] as f64 * self.manifest.lx
    }
}

/// Whether a run directory is finished: its manifest exists, parses as JSON
/// and has `status == "finished"`. Anything else (missing, unreadable,
/// running, interrupted, failed) is `false`.
pub fn is_run_finished(dir: &Path) -> bool {
    run_status(dir).ok().flatten().as_deref() == Some("finished")
}

/// The `status` of `dir/manifest.json`: Ok(None) when there is no manifest,
/// an error when it cannot be read or parsed.
pub fn run_status(dir: &Path) -> Result<Option<String>> {
    let p = dir.join("manifest.json");
    if !p.exists() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not valid JSON", p.display()))?;
    Ok(lookup(&v, "status")
        .and_then(|s| s.as_str())
        .map(str::to_string))
}
