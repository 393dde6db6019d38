//! The run directory: its paths ([`RunPaths`]), its `manifest.json`
//! ([`Manifest`], [`Status`]; one type, written by the run driver and read
//! by the driver on resume and by the analysis), its status
//! ([`run_status`], [`is_run_finished`]) and its snapshots loaded into
//! memory ([`RunData`]). Formats: docs/output.md.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use crate::io::npy;
use crate::io::output::atomic_write;

/// Status of a run, as recorded in the manifest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Running,
    Interrupted,
    Failed,
    Finished,
}

impl Status {
    /// The manifest spelling: `running`, `interrupted`, `failed`, `finished`.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Running => "running",
            Status::Interrupted => "interrupted",
            Status::Failed => "failed",
            Status::Finished => "finished",
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

fn default_nu() -> f64 {
    1e-6
}

/// `manifest.json` (SI units).
///
/// The keys the analysis needs are required (`n_particles`, `d50_nominal`,
/// `lx`, `ly`, `rho_s`, `rho_f`, `g`, `tau_star`, `tau0`, `u_tau`,
/// `spinup`, `duration`, `output_interval`, `status`). The run driver's
/// bookkeeping keys default when absent so that a manifest written by
/// another tool can be analysed; [`Manifest::read`], which the driver uses
/// on resume, requires them ([`ENGINE_KEYS`]). `nu` defaults to 1e-6 m^2/s
/// (manifests written before it was recorded); the other fluid constants
/// are `null` there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    #[serde(default)]
    pub program: String,
    #[serde(default)]
    pub version: String,
    #[serde(default)]
    pub git_revision: Option<String>,
    #[serde(default)]
    pub seed: u64,
    #[serde(default)]
    pub threads: usize,
    /// Start time, RFC 3339 (UTC).
    #[serde(default)]
    pub started: String,
    /// End time, RFC 3339 (UTC).
    #[serde(default)]
    pub ended: Option<String>,
    pub status: Status,
    #[serde(default)]
    pub reason: Option<String>,
    /// Number of particles N.
    pub n_particles: usize,
    /// Nominal d50 (used in q*, tau* and every /d50), m.
    pub d50_nominal: f64,
    /// Realised volume-weighted d50 of the particles, m.
    #[serde(default)]
    pub d50_realised_volume: f64,
    /// Box length (x, periodic), m.
    pub lx: f64,
    /// Box width (y, periodic), m.
    pub ly: f64,
    /// Particle density rho_s, kg/m^3.
    pub rho_s: f64,
    /// Fluid density rho_f, kg/m^3.
    pub rho_f: f64,
    /// |g|, m/s^2.
    pub g: f64,
    /// Shields number tau* (dimensionless).
    pub tau_star: f64,
    /// Bed shear stress tau0, Pa.
    pub tau0: f64,
    /// Shear velocity u_tau, m/s.
    pub u_tau: f64,
    /// Threshold velocity u_th (eq. 17) the engine used, m/s.
    #[serde(default)]
    pub u_th: f64,
    /// Kinematic viscosity nu of the fluid, m^2/s (default 1e-6 for
    /// manifests that predate it).
    #[serde(default = "default_nu")]
    pub nu: f64,
    /// von Karman constant kappa of the log law (dimensionless).
    #[serde(default)]
    pub kappa: Option<f64>,
    /// Roughness height ks in units of [`Manifest::flow_length`]
    /// (dimensionless; z0 = ks / 30).
    #[serde(default)]
    pub ks_d50: Option<f64>,
    /// Depth of the zero-velocity plane below the bed surface, z1, in units
    /// of [`Manifest::flow_length`] (dimensionless).
    #[serde(default)]
    pub z1_d50: Option<f64>,
    /// The log law's length unit L, m (`flow.length_scale`): the nominal d50
    /// or the sieve median of the grains; ks = `ks_d50` L, z1 = `z1_d50` L.
    /// Absent in runs before 2026-12-22, read as `d50_nominal`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flow_length: Option<f64>,
    /// Added-mass coefficient c_m (dimensionless).
    #[serde(default)]
    pub added_mass_coefficient: Option<f64>,
    /// a_u of the engine's u_th (eq. 17, dimensionless).
    #[serde(default)]
    pub a_u: Option<f64>,
    /// tau_c* of the engine's u_th (eq. 17, dimensionless).
    #[serde(default)]
    pub tau_c_star: Option<f64>,
    /// Spin-up time t_s, s.
    pub spinup: f64,
    /// Statistics window T, s.
    pub duration: f64,
    /// Output (snapshot) interval, s.
    pub output_interval: f64,
    #[serde(default)]
    pub integrator: String,
    /// Time step, s.
    #[serde(default)]
    pub dt: f64,
    /// Frames written.
    #[serde(default)]
    pub frames: u64,
    /// Steps done.
    #[serde(default)]
    pub steps: u64,
    /// Settle time used, s.
    #[serde(default)]
    pub settle_time: Option<f64>,
    /// Particles fixed by roughening.
    #[serde(default)]
    pub fixed_particles: usize,
    /// Wall time, s.
    #[serde(default)]
    pub wall_seconds: f64,
    /// Command line that made the run.
    #[serde(default)]
    pub command: String,
    /// Where this run's bed came from (`fill` or a file).
    #[serde(default)]
    pub bed_source: String,
    /// The grain classes of a mixture (`particles.classes`; absent for a
    /// one-material bed), in the order of the indices of `class.npy`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub classes: Vec<ClassInfo>,
    /// Set when the run was scaled down from its config (e.g. by
    /// `bedload sweep --scale-run`); the analysis marks every output with it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale_note: Option<String>,
    /// Every `bedload resume` of the run, in order: which program continued
    /// it, from which step (a run may be continued by a later version than
    /// `git_revision`, the one that started it). Empty for a run made in one go.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub resumed: Vec<Resumption>,
}

/// One continuation of a run from its checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Resumption {
    /// When, RFC 3339 (UTC).
    pub at: String,
    /// The program's version and git revision.
    pub version: String,
    #[serde(default)]
    pub git_revision: Option<String>,
    /// The checkpoint's step, and the threads of the continuation.
    pub step: u64,
    pub threads: usize,
}

/// One grain class of a mixture as the manifest records it (SI units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassInfo {
    /// Class name.
    pub name: String,
    /// Volume fraction asked for in the config.
    pub fraction: f64,
    /// Median diameter of the class, m.
    pub d50: f64,
    /// Geometric standard deviation of the class.
    pub sigma_g: f64,
    /// Grain density, kg/m^3.
    pub density: f64,
}

/// The keys [`Manifest::read`] requires besides the analysis's: what the
/// run driver needs to resume a run.
pub const ENGINE_KEYS: &[&str] = &[
    "program",
    "seed",
    "started",
    "d50_realised_volume",
    "integrator",
    "dt",
    "frames",
    "steps",
    "fixed_particles",
    "bed_source",
];

/// Copy the keys of nested objects (one level down) to the top level where
/// the top level lacks them, so that a manifest grouping its keys (e.g.
/// under `"derived"`) reads the same.
fn hoist_nested(v: &mut serde_json::Value) {
    let Some(obj) = v.as_object_mut() else {
        return;
    };
    let mut extra = serde_json::Map::new();
    for x in obj.values().filter_map(|x| x.as_object()) {
        for (k, y) in x {
            if !obj.contains_key(k) && !extra.contains_key(k) {
                extra.insert(k.clone(), y.clone());
            }
        }
    }
    obj.extend(extra);
}

impl Manifest {
    /// Parse a manifest from JSON text; `origin` names the file in errors.
    /// Each key is looked up at the top level and, failing that, one level
    /// down in a nested object; unknown keys are ignored. Lengths,
    /// densities, g and the output interval must be positive.
    pub fn from_json(text: &str, origin: &str) -> Result<Manifest> {
        let mut v: serde_json::Value =
            serde_json::from_str(text).with_context(|| format!("{origin}: not valid JSON"))?;
        hoist_nested(&mut v);
        let m: Manifest =
            serde_json::from_value(v).with_context(|| format!("{origin}: bad manifest"))?;
        for (k, x) in [
            ("d50_nominal", m.d50_nominal),
            ("lx", m.lx),
            ("ly", m.ly),
            ("rho_s", m.rho_s),
            ("rho_f", m.rho_f),
            ("g", m.g),
            ("output_interval", m.output_interval),
            ("nu", m.nu),
        ] {
            if !x.is_finite() || x <= 0.0 {
                bail!("{origin}: `{k}` = {x} must be positive");
            }
        }
        Ok(m)
    }

    /// Read `dir/manifest.json` for the analysis (see [`Manifest::from_json`]);
    /// errors name the file.
    pub fn load(dir: &Path) -> Result<Manifest> {
        let p = dir.join("manifest.json");
        let text =
            std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
        Manifest::from_json(&text, &p.display().to_string())
    }

    /// Write `dir/manifest.json` atomically (pretty JSON, keys in field order).
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        let s = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        atomic_write(&dir.join("manifest.json"), s.as_bytes())
    }

    /// Read `dir/manifest.json` as the run driver does on resume: as
    /// [`Manifest::from_json`], and every key of [`ENGINE_KEYS`] must be
    /// present (an `InvalidData` error names the first missing one).
    pub fn read(dir: &Path) -> std::io::Result<Manifest> {
        let bad = |msg: String| std::io::Error::new(std::io::ErrorKind::InvalidData, msg);
        let s = std::fs::read_to_string(dir.join("manifest.json"))?;
        let v: serde_json::Value = serde_json::from_str(&s).map_err(|e| bad(e.to_string()))?;
        if let Some(k) = ENGINE_KEYS.iter().find(|k| v.get(**k).is_none()) {
            return Err(bad(format!("missing key `{k}`")));
        }
        Manifest::from_json(&s, "manifest.json").map_err(|e| bad(format!("{e:#}")))
    }

    /// Relative density s = rho_s / rho_f (dimensionless).
    pub fn s(&self) -> f64 {
        self.rho_s / self.rho_f
    }
}

/// Paths inside a run directory.
pub struct RunPaths {
    pub dir: PathBuf,
}

impl RunPaths {
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        RunPaths { dir: dir.into() }
    }
    pub fn config(&self) -> PathBuf {
        self.dir.join("config.toml")
    }
    pub fn manifest(&self) -> PathBuf {
        self.dir.join("manifest.json")
    }
    pub fn series(&self) -> PathBuf {
        self.dir.join("series.csv")
    }
    pub fn bed(&self) -> PathBuf {
        self.dir.join("bed.csv")
    }
    pub fn snapshots(&self) -> PathBuf {
        self.dir.join("snapshots")
    }
    pub fn checkpoint(&self) -> PathBuf {
        self.dir.join("checkpoint.bin")
    }
}

/// Whether a run directory is finished: its manifest exists, parses as JSON
/// and has `status == "finished"`. Anything else (missing, unreadable,
/// running, interrupted, failed) is `false`.
pub fn is_run_finished(dir: &Path) -> bool {
    run_status(dir).ok().flatten() == Some(Status::Finished)
}

/// The `status` of `dir/manifest.json` (top level or one level down):
/// Ok(None) when there is no manifest or it has no status, an error when it
/// cannot be read or parsed or the status is not one of the four.
pub fn run_status(dir: &Path) -> Result<Option<Status>> {
    let p = dir.join("manifest.json");
    if !p.exists() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
    let mut v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not valid JSON", p.display()))?;
    hoist_nested(&mut v);
    match v.get("status") {
        None => Ok(None),
        Some(s) => serde_json::from_value(s.clone())
            .map(Some)
            .with_context(|| format!("{}: bad `status` {s}", p.display())),
    }
}

/// The frames `keep` of a frame-major array of `per_frame` values a frame.
fn frames_of<T: Copy>(v: &[T], keep: &[usize], per_frame: usize) -> Vec<T> {
    keep.iter()
        .flat_map(|&k| v[k * per_frame..(k + 1) * per_frame].iter().copied())
        .collect()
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
    /// Grain class of each particle (`snapshots/class.npy`), N; empty for a
    /// one-material bed.
    pub class: Vec<u8>,
    /// The bed tracker's z_bed (m) at each frame, from the `series.csv` row
    /// at the frame's time, length F; empty when `series.csv` is missing or
    /// has no row at some frame's time. With the manifest's `z1_d50` it
    /// gives the flow's zero plane, for [`RunData::fluid_velocity_at`].
    pub z_bed: Vec<f64>,
}

/// The `z_bed` of `dir/series.csv` at each of the frame times `time` (s):
/// the row within 1e-6 s of each (the CSV holds times to 1e-6 s); empty if
/// the file cannot be read or a frame has no row.
fn series_z_bed(dir: &Path, time: &[f64]) -> Vec<f64> {
    let Ok(rows) = crate::io::output::read_series(&dir.join("series.csv")) else {
        return Vec::new();
    };
    let mut out = Vec::with_capacity(time.len());
    let mut j = 0;
    for &t in time {
        while j < rows.len() && rows[j].time < t - 1e-6 {
            j += 1;
        }
        match rows.get(j) {
            Some(r) if (r.time - t).abs() <= 1e-6 => out.push(r.z_bed),
            _ => return Vec::new(),
        }
    }
    out
}

/// Read an `.npy` as f64 and check its shape (`None` = any length).
pub fn read_npy_f64(path: &Path, shape_want: &[Option<usize>]) -> Result<(Vec<usize>, Vec<f64>)> {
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

/// `class.npy` of a mixture (N class indices, each below `n_classes`, the
/// number of classes the manifest lists); empty when the file is absent and
/// the manifest lists no classes.
fn read_classes(path: &Path, n: usize, n_classes: usize) -> Result<Vec<u8>> {
    if !path.exists() {
        if n_classes > 0 {
            bail!(
                "missing file {}: the manifest lists {n_classes} grain classes",
                path.display()
            );
        }
        return Ok(Vec::new());
    }
    let (_, c) = read_npy_f64(path, &[Some(n)])?;
    if let Some(bad) = c.iter().find(|&&v| !(v >= 0.0 && v < n_classes as f64)) {
        bail!(
            "{}: class {bad} is not one of the manifest's {n_classes} classes",
            path.display()
        );
    }
    Ok(c.into_iter().map(|v| v as u8).collect())
}

impl RunData {
    /// Load a run directory: `manifest.json` and `snapshots/{time, pos,
    /// image, vel, diameter, fixed}.npy` (and `class.npy` of a mixture). Fails naming the missing file or
    /// manifest key, or the array whose shape does not match.
    pub fn load(dir: &Path) -> Result<RunData> {
        let manifest = Manifest::load(dir)?;
        let s = dir.join("snapshots");
        let (_, diameter) = read_npy_f64(&s.join("diameter.npy"), &[None])?;
        let n = diameter.len();
        if n != manifest.n_particles {
            bail!(
                "{}: {} diameters but the manifest says n_particles = {}",
                s.join("diameter.npy").display(),
                n,
                manifest.n_particles
            );
        }
        let (_, fixed) = read_npy_f64(&s.join("fixed.npy"), &[Some(n)])?;
        let (tshape, time) = read_npy_f64(&s.join("time.npy"), &[None])?;
        let f = tshape[0];
        let (_, pos) = read_npy_f64(&s.join("pos.npy"), &[Some(f), Some(n), Some(3)])?;
        let (_, vel) = read_npy_f64(&s.join("vel.npy"), &[Some(f), Some(n), Some(3)])?;
        let (_, image) = read_npy_f64(&s.join("image.npy"), &[Some(f), Some(n), Some(2)])?;
        let class = read_classes(&s.join("class.npy"), n, manifest.classes.len())?;
        let z_bed = series_z_bed(dir, &time);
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
            class,
            z_bed,
        })
    }

    /// [`RunData::every`], without a copy for a stride of 0 or 1.
    pub fn strided(&self, stride: usize) -> Result<std::borrow::Cow<'_, RunData>> {
        Ok(if stride > 1 {
            std::borrow::Cow::Owned(self.every(stride)?)
        } else {
            std::borrow::Cow::Borrowed(self)
        })
    }

    /// The same run read one frame in `stride`: the frames whose time is a
    /// multiple of `stride` output intervals (to within 1e-6 of one), with
    /// the manifest's `output_interval` multiplied by `stride`. A run
    /// written every 10 ms read with a stride of 5 is the run as frames
    /// every 50 ms would have shown it. Fails when no frame is left.
    pub fn every(&self, stride: usize) -> Result<RunData> {
        if stride == 0 {
            bail!("frame stride must be at least 1");
        }
        if stride == 1 {
            return Ok(self.clone());
        }
        let dt = self.manifest.output_interval * stride as f64;
        if dt.is_nan() || dt <= 0.0 {
            bail!(
                "{}: output_interval = {} s: cannot read one frame in {stride}",
                self.dir.display(),
                self.manifest.output_interval
            );
        }
        let tol = 1e-6 * self.manifest.output_interval;
        let keep: Vec<usize> = (0..self.frames())
            .filter(|&k| {
                let t = self.time[k];
                (t - (t / dt).round() * dt).abs() <= tol
            })
            .collect();
        if keep.is_empty() {
            bail!(
                "{}: no frame at a multiple of {dt} s (one frame in {stride})",
                self.dir.display()
            );
        }
        let n = self.n;
        let mut manifest = self.manifest.clone();
        manifest.output_interval = dt;
        Ok(RunData {
            dir: self.dir.clone(),
            manifest,
            time: keep.iter().map(|&k| self.time[k]).collect(),
            n,
            pos: frames_of(&self.pos, &keep, n * 3),
            image: frames_of(&self.image, &keep, n * 2),
            vel: frames_of(&self.vel, &keep, n * 3),
            diameter: self.diameter.clone(),
            fixed: self.fixed.clone(),
            class: self.class.clone(),
            z_bed: if self.z_bed.is_empty() {
                Vec::new()
            } else {
                frames_of(&self.z_bed, &keep, 1)
            },
        })
    }

    /// Number of grain classes (0 for a one-material bed).
    pub fn n_classes(&self) -> usize {
        if self.class.is_empty() {
            0
        } else {
            self.manifest.classes.len()
        }
    }

    /// The mean fluid velocity u_f (m/s) of the run's log law at height `z`
    /// (m) at frame `k`: `u_tau/kappa ln((z - z_zero + z0)/z0)` with
    /// `z0 = ks/30` and the zero plane `z_zero = z_bed(k) - z1` (the flow's,
    /// both in units of the manifest's `flow_length`,
    /// SPEC section 3; `laws::fluid::log_law_velocity`), 0 at or below the
    /// zero plane. NaN when the run lacks what it needs
    /// ([`RunData::has_fluid_profile`]).
    pub fn fluid_velocity_at(&self, k: usize, z: f64) -> f64 {
        let m = &self.manifest;
        match (m.kappa, m.ks_d50, m.z1_d50, self.z_bed.get(k)) {
            (Some(kappa), Some(ks), Some(z1), Some(&zb)) => {
                let d = m.flow_length.unwrap_or(m.d50_nominal);
                crate::laws::fluid::log_law_velocity(
                    z - (zb - z1 * d),
                    m.u_tau,
                    kappa,
                    ks * d / 30.0,
                )
            }
            _ => f64::NAN,
        }
    }

    /// Whether [`RunData::fluid_velocity_at`] is known: the manifest has the
    /// log law's `kappa`, `ks_d50` and `z1_d50` (runs since 2026-12-15) and
    /// `series.csv` a row at every frame.
    pub fn has_fluid_profile(&self) -> bool {
        let m = &self.manifest;
        m.kappa.is_some()
            && m.ks_d50.is_some()
            && m.z1_d50.is_some()
            && self.z_bed.len() == self.frames()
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

#[cfg(test)]
mod tests {
    use super::*;

    const MIN: &str = r#"{"status": "finished", "n_particles": 3, "d50_nominal": 0.0071,
        "lx": 0.35, "ly": 0.085, "rho_s": 2650.0, "rho_f": 1000.0, "g": 9.81,
        "tau_star": 0.1044, "tau0": 12.0, "u_tau": 0.1095, "spinup": 2.5,
        "duration": 20.0, "output_interval": 0.05}"#;

    #[test]
    fn analysis_keys_suffice_and_nu_defaults() {
        let m = Manifest::from_json(MIN, "m").unwrap();
        assert_eq!(m.status, Status::Finished);
        assert_eq!(m.n_particles, 3);
        assert_eq!(m.nu, 1e-6);
        assert_eq!(m.kappa, None);
        assert!((m.s() - 2.65).abs() < 1e-12);
        // nu given: read, not assumed
        let with_nu = MIN.replacen('{', r#"{"nu": 1.3e-6, "#, 1);
        assert_eq!(Manifest::from_json(&with_nu, "m").unwrap().nu, 1.3e-6);
    }

    #[test]
    fn nested_keys_missing_keys_and_bad_values() {
        let nested = r#"{"status": "running", "n_particles": 3, "d50_nominal": 0.0071,
            "lx": 0.35, "ly": 0.085, "rho_s": 2650.0, "rho_f": 1000.0, "g": 9.81,
            "derived": {"tau_star": 0.1044, "tau0": 12.0, "u_tau": 0.1095},
            "spinup": 2.5, "duration": 20.0, "output_interval": 0.05}"#;
        let m = Manifest::from_json(nested, "m").unwrap();
        assert_eq!(
            (m.tau_star, m.tau0, m.status),
            (0.1044, 12.0, Status::Running)
        );
        let e = Manifest::from_json(r#"{"status":"finished","n_particles":3}"#, "x.json");
        let e = format!("{:#}", e.unwrap_err());
        assert!(e.contains("x.json") && e.contains("d50_nominal"), "{e}");
        let e = Manifest::from_json(&MIN.replace("0.35", "-0.35"), "m").unwrap_err();
        assert!(format!("{e:#}").contains("`lx`"), "{e:#}");
    }

    #[test]
    fn engine_read_requires_its_keys_and_roundtrips() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("manifest.json"), MIN).unwrap();
        let e = Manifest::read(d.path()).unwrap_err();
        assert!(e.to_string().contains("missing key `program`"), "{e}");
        let mut m = Manifest::from_json(MIN, "m").unwrap();
        m.program = "bedload".into();
        m.nu = 1.1e-6;
        m.kappa = Some(0.4);
        m.write(d.path()).unwrap();
        assert_eq!(Manifest::read(d.path()).unwrap(), m);
        assert_eq!(run_status(d.path()).unwrap(), Some(Status::Finished));
        std::fs::write(d.path().join("manifest.json"), r#"{"status":"done"}"#).unwrap();
        assert!(run_status(d.path()).is_err());
        assert!(!is_run_finished(d.path()));
    }
}
