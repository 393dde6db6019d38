//! Versioned run configuration (TOML), presets, validation and `--set`.
//!
//! Every key has a default (see [`Config::default`]) and a one-line
//! description in [`KEY_DOCS`]; `bedload config PRESET` prints the whole
//! resolved file with those descriptions as comments. Unknown keys are
//! rejected. All quantities are SI.

use crate::error::InputError;
use crate::laws::sizes::{number_median, Lognormal};
use serde::{Deserialize, Serialize};

/// Current config format version.
pub const CONFIG_VERSION: u32 = 1;

/// A complete run configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Config format version (must be 1).
    pub version: u32,
    /// Run name (used for the default output directory `runs/<name>`).
    pub name: String,
    /// Seed of the random number generator (particle sizes, fill positions).
    pub seed: u64,
    pub domain: Domain,
    pub particles: Particles,
    pub contact: Contact,
    pub flow: Flow,
    pub time: Time,
    pub settle: Settle,
    pub neighbor: Neighbor,
    pub output: Output,
    pub guard: Guard,
}

/// The periodic box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Domain {
    /// Box length along x (streamwise, periodic), m.
    pub lx: f64,
    /// Box width along y (cross-stream, periodic), m.
    pub ly: f64,
    /// Flat frictional bottom wall at z = 0.
    pub wall: bool,
    /// Gravity vector, m/s^2.
    pub gravity: [f64; 3],
}

/// Particle material, sizes and initial configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Particles {
    /// Number of particles to fill (ignored when `bed` or `initial` is set).
    pub n: usize,
    /// Particle density rho_s, kg/m^3.
    pub density: f64,
    /// Young's modulus E, Pa.
    pub youngs_modulus: f64,
    /// Poisson ratio nu_p.
    pub poisson_ratio: f64,
    /// Coulomb friction coefficient mu (particle-particle and particle-wall).
    pub friction: f64,
    pub size: Size,
    /// Path to a settled bed (particle CSV, e.g. a previous run's `bed.csv`);
    /// fill/settle/roughen are skipped. Empty: none.
    pub bed: String,
    /// Path to a user scene (particle CSV); fill is skipped. Empty: none.
    pub initial: String,
}

/// How particle diameters are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SizeDistribution {
    Lognormal,
    List,
}

/// Whether `d50`/`sigma_g` describe the number or volume (mass) distribution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Weighting {
    Volume,
    Number,
}

/// Grain size distribution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Size {
    /// `lognormal` or `list`.
    pub distribution: SizeDistribution,
    /// Median diameter d50, m (nominal: used for q*, tau*, and lengths in d50).
    pub d50: f64,
    /// Geometric standard deviation sigma_g.
    pub sigma_g: f64,
    /// `volume` (sieve curve, default) or `number`.
    pub weighting: Weighting,
    /// Truncation of ln d about the median, in units of ln(sigma_g).
    pub truncation: f64,
    /// Diameters for `distribution = "list"` (cycled to fill N), m.
    pub diameters: Vec<f64>,
}

/// Contact law parameters (Hertz-Mindlin with Tsuji damping).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Contact {
    /// Tsuji damping coefficient alpha (0.07 gives e of about 0.9).
    pub damping_alpha: f64,
    /// Clamp the total normal force at zero (no attraction while separating).
    pub no_attraction: bool,
    /// `rigid` wall (E_eff = E/(1-nu^2)) or `elastic` (same material as grains).
    pub wall: WallKind,
}

/// Wall elasticity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WallKind {
    Rigid,
    Elastic,
}

/// Mean flow profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Profile {
    /// Log law of the wall above the tracked zero plane.
    LogLaw,
    /// Still water (u_f = 0): buoyancy, drag and added mass only.
    Still,
}

/// Which particles count as bed for the surface tracker during flow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrackerCriterion {
    /// The paper's: particles slower than the local fluid, u_x < u_f(z_c).
    Fluid,
    /// The stricter one: u_x < u_th (eq. 17).
    Threshold,
}

/// Fluid forcing (one-way coupled log-law flow).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Flow {
    /// Fluid forces on during the flow phase.
    pub enabled: bool,
    /// `log-law` or `still`.
    pub profile: Profile,
    /// Shields number tau* = tau0 / ((rho_s - rho_f) g d50); give this or tau0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tau_star: Option<f64>,
    /// Bed shear stress tau0, Pa; give this or tau_star.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tau0: Option<f64>,
    /// Fluid density rho_f, kg/m^3.
    pub density: f64,
    /// Kinematic viscosity nu, m^2/s.
    pub viscosity: f64,
    /// von Karman constant kappa.
    pub kappa: f64,
    /// Roughness height ks / d50 (z0 = ks/30).
    pub ks_d50: f64,
    /// Depth of the zero-velocity plane below the bed surface, z1 / d50.
    pub z1_d50: f64,
    /// Drag force (Drake-Calantoni coefficient).
    pub drag: bool,
    /// Buoyancy -rho_f V g (applies in every phase when the grains are submerged).
    pub buoyancy: bool,
    /// Added mass (m + c_m rho_f V) du/dt.
    pub added_mass: bool,
    /// Added-mass coefficient c_m.
    pub added_mass_coefficient: f64,
    /// Schmeeckle-Nelson shielding factor (eq. 11).
    pub shielding: bool,
    /// Upstream search range for the shielding neighbour, in d50.
    pub shielding_range_d50: f64,
    /// Bed-tracker criterion during flow: `fluid` (paper) or `threshold`.
    pub tracker: TrackerCriterion,
    /// Interval between bed-tracker updates, s.
    pub tracker_interval: f64,
    /// Number of equal bins along x for the bed tracker.
    pub tracker_bins: usize,
    /// Coefficient a_u of the threshold velocity u_th = a_u (u_tau - u_tauc).
    pub a_u: f64,
    /// Critical Shields number tau_c* in u_th (eq. 17).
    pub tau_c_star: f64,
}

/// Integrator choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IntegratorKind {
    /// Classical 4th-order Runge-Kutta (the paper's).
    Rk4,
    /// Velocity Verlet (one force evaluation per step).
    Verlet,
}

/// Time stepping and the flow-phase schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Time {
    /// `rk4` (paper) or `verlet`.
    pub integrator: IntegratorKind,
    /// Time step, s.
    pub dt: f64,
    /// Spin-up time t_s before the statistics window, s.
    pub spinup: f64,
    /// Statistics window T after spin-up, s.
    pub duration: f64,
    /// Interval between output frames, s.
    pub output_interval: f64,
    /// Largest impact speed expected, for the dt stability check, m/s.
    pub max_impact_speed: f64,
    /// Minimum number of steps per contact duration (refuse below).
    pub min_steps_per_contact: f64,
}

/// Fill, settle and roughen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settle {
    /// Run the settle phase (always on for a filled bed).
    pub enabled: bool,
    /// Solid fraction of the random loose fill above the wall.
    pub fill_solid_fraction: f64,
    /// Settled when mean kinetic energy per particle is below this, J.
    pub ke_threshold: f64,
    /// Minimum settle time, s.
    pub min_time: f64,
    /// Give up settling after this time, s (the run fails).
    pub max_time: f64,
    /// Fix every particle touching the wall after settling.
    pub roughen: bool,
}

/// Neighbour list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Neighbor {
    /// Verlet skin, in d50; the list is rebuilt when a particle moved more than skin/2.
    pub skin_d50: f64,
}

/// Snapshot precision.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    F32,
    F64,
}

/// Outputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Output {
    /// Write per-particle snapshots (`snapshots/*.npy`).
    pub snapshots: bool,
    /// Snapshot float precision: `f32` or `f64`.
    pub precision: Precision,
    /// Interval between checkpoints, s of simulated time (0: none).
    pub checkpoint_interval: f64,
}

/// Blow-up guard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Guard {
    /// Stop when any overlap exceeds this fraction of d50.
    pub max_overlap_d50: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            version: CONFIG_VERSION,
            name: "run".into(),
            seed: 1,
            domain: Domain::default(),
            particles: Particles::default(),
            contact: Contact::default(),
            flow: Flow::default(),
            time: Time::default(),
            settle: Settle::default(),
            neighbor: Neighbor::default(),
            output: Output::default(),
            guard: Guard::default(),
        }
    }
}

impl Default for Domain {
    fn default() -> Self {
        Domain {
            lx: 0.350,
            ly: 0.085,
            wall: true,
            gravity: [0.0, 0.0, -9.81],
        }
    }
}

impl Default for Particles {
    fn default() -> Self {
        Particles {
            n: 3000,
            density: 2650.0,
            youngs_modulus: 29e9,
            poisson_ratio: 0.2,
            friction: 0.5,
            size: Size::default(),
            bed: String::new(),
            initial: String::new(),
        }
    }
}

impl Size {
    /// The lognormal law these keys describe (`median` by number).
    pub fn lognormal(&self) -> Lognormal {
        Lognormal {
            median: number_median(self.d50, self.sigma_g, self.weighting == Weighting::Volume),
            sigma_g: self.sigma_g,
            truncation: self.truncation,
        }
    }

    /// Draw `n` diameters, m (the list repeats cyclically).
    pub fn draw(&self, n: usize, rng: &mut rand_pcg::Pcg64) -> Vec<f64> {
        match self.distribution {
            SizeDistribution::List => (0..n)
                .map(|i| self.diameters[i % self.diameters.len()])
                .collect(),
            SizeDistribution::Lognormal => self.lognormal().draw(n, rng),
        }
    }
}

impl Default for Size {
    fn default() -> Self {
        Size {
            distribution: SizeDistribution::Lognormal,
            d50: 7.1e-3,
            sigma_g: 1.2,
            weighting: Weighting::Volume,
            truncation: 2.5,
            diameters: Vec::new(),
        }
    }
}

impl Default for Contact {
    fn default() -> Self {
        Contact {
            damping_alpha: 0.07,
            no_attraction: true,
            wall: WallKind::Rigid,
        }
    }
}

impl Default for Flow {
    fn default() -> Self {
        Flow {
            enabled: true,
            profile: Profile::LogLaw,
            tau_star: Some(0.1044),
            tau0: None,
            density: 1000.0,
            viscosity: 1e-6,
            kappa: 0.41,
            ks_d50: 3.5,
            z1_d50: 2.0,
            drag: true,
            buoyancy: true,
            added_mass: true,
            added_mass_coefficient: 0.5,
            shielding: true,
            shielding_range_d50: 3.0,
            tracker: TrackerCriterion::Fluid,
            tracker_interval: 1e-3,
            tracker_bins: 5,
            a_u: 5.0,
            tau_c_star: 0.051,
        }
    }
}

impl Default for Time {
    fn default() -> Self {
        Time {
            integrator: IntegratorKind::Rk4,
            dt: 5e-6,
            spinup: 2.5,
            duration: 20.0,
            output_interval: 0.05,
            max_impact_speed: 1.0,
            min_steps_per_contact: 3.0,
        }
    }
}

impl Default for Settle {
    fn default() -> Self {
        Settle {
            enabled: true,
            fill_solid_fraction: 0.3,
            ke_threshold: 1e-9,
            min_time: 0.2,
            max_time: 5.0,
            roughen: true,
        }
    }
}

impl Default for Neighbor {
    fn default() -> Self {
        Neighbor { skin_d50: 0.3 }
    }
}

impl Default for Output {
    fn default() -> Self {
        Output {
            snapshots: true,
            precision: Precision::F32,
            checkpoint_interval: 1.0,
        }
    }
}

impl Default for Guard {
    fn default() -> Self {
        Guard {
            max_overlap_d50: 0.05,
        }
    }
}

/// One line of documentation per key (dotted path), used for the commented
/// TOML written by `bedload config` and checked by a test to cover every key.
pub const KEY_DOCS: &[(&str, &str)] = &[
    ("version", "config format version (must be 1)"),
    ("name", "run name; default output directory is runs/<name>"),
    (
        "seed",
        "random seed (sizes, fill positions); same seed + config = same bits",
    ),
    ("domain", "periodic box: x streamwise, y cross-stream, z up"),
    ("domain.lx", "box length along x (periodic), m"),
    ("domain.ly", "box width along y (periodic), m"),
    ("domain.wall", "flat frictional bottom wall at z = 0"),
    ("domain.gravity", "gravity vector, m/s^2"),
    ("particles", "grain material, sizes and initial state"),
    (
        "particles.n",
        "number of particles to fill (ignored with bed or initial)",
    ),
    ("particles.density", "grain density rho_s, kg/m^3"),
    ("particles.youngs_modulus", "Young's modulus E, Pa"),
    ("particles.poisson_ratio", "Poisson ratio nu_p, in [0, 0.5)"),
    (
        "particles.friction",
        "Coulomb friction mu (grain-grain and grain-wall); the paper gives none",
    ),
    (
        "particles.bed",
        "settled bed to start from (particle CSV, e.g. runs/x/bed.csv); \"\" = fill and settle",
    ),
    (
        "particles.initial",
        "user scene (particle CSV: x,y,z,d,vx,vy,vz,wx,wy,wz,fixed); \"\" = none",
    ),
    ("particles.size", "grain size distribution"),
    ("particles.size.distribution", "\"lognormal\" or \"list\""),
    (
        "particles.size.d50",
        "median diameter d50, m (nominal; used in q*, tau*)",
    ),
    (
        "particles.size.sigma_g",
        "geometric standard deviation sigma_g, >= 1",
    ),
    (
        "particles.size.weighting",
        "\"volume\" (sieve curve: d50 by mass) or \"number\"",
    ),
    (
        "particles.size.truncation",
        "truncate ln d at +- truncation * ln(sigma_g) about the median",
    ),
    (
        "particles.size.diameters",
        "diameters for distribution = \"list\" (cycled), m",
    ),
    (
        "contact",
        "Hertz-Mindlin contact with Tsuji damping and Coulomb friction",
    ),
    (
        "contact.damping_alpha",
        "Tsuji damping alpha; 0.07 gives restitution e ~ 0.9",
    ),
    (
        "contact.no_attraction",
        "clamp the normal force at zero (no attraction)",
    ),
    (
        "contact.wall",
        "\"rigid\" wall (E_eff = E/(1-nu^2)) or \"elastic\" (grain material)",
    ),
    (
        "flow",
        "one-way coupled log-law flow: drag, shielding, buoyancy, added mass",
    ),
    ("flow.enabled", "fluid forces on in the flow phase"),
    ("flow.profile", "\"log-law\" or \"still\" (still water)"),
    (
        "flow.tau_star",
        "Shields number tau* (give tau_star or tau0)",
    ),
    (
        "flow.tau0",
        "bed shear stress tau0, Pa (give tau_star or tau0)",
    ),
    ("flow.density", "fluid density rho_f, kg/m^3"),
    ("flow.viscosity", "kinematic viscosity nu, m^2/s"),
    ("flow.kappa", "von Karman constant"),
    ("flow.ks_d50", "roughness ks / d50; z0 = ks / 30"),
    (
        "flow.z1_d50",
        "zero-velocity plane depth below the bed surface, z1 / d50",
    ),
    (
        "flow.drag",
        "drag force with c_d = 24/Re + 4/sqrt(Re) + 0.4",
    ),
    (
        "flow.buoyancy",
        "buoyancy -rho_f V g (all phases: the bed is submerged)",
    ),
    (
        "flow.added_mass",
        "added mass: (m + c_m rho_f V) du/dt = F (all phases)",
    ),
    ("flow.added_mass_coefficient", "added-mass coefficient c_m"),
    (
        "flow.shielding",
        "Schmeeckle-Nelson shielding erf((l_d - h_p)/(5 h_p))",
    ),
    (
        "flow.shielding_range_d50",
        "upstream search range for the shielding neighbour, d50",
    ),
    (
        "flow.tracker",
        "bed tracker during flow: \"fluid\" (u_x < u_f, paper) or \"threshold\" (u_x < u_th)",
    ),
    ("flow.tracker_interval", "bed-tracker update interval, s"),
    (
        "flow.tracker_bins",
        "number of equal bins along x of the bed tracker",
    ),
    ("flow.a_u", "a_u in u_th = a_u (u_tau - u_tauc) (eq. 17)"),
    ("flow.tau_c_star", "critical Shields number in u_th"),
    (
        "time",
        "time stepping; the flow phase lasts spinup + duration",
    ),
    (
        "time.integrator",
        "\"rk4\" (paper) or \"verlet\" (velocity Verlet)",
    ),
    ("time.dt", "time step, s"),
    ("time.spinup", "spin-up t_s before the statistics window, s"),
    ("time.duration", "statistics window T, s"),
    ("time.output_interval", "interval between output frames, s"),
    (
        "time.max_impact_speed",
        "largest expected impact speed for the dt check, m/s",
    ),
    (
        "time.min_steps_per_contact",
        "refuse dt if the stiffest contact lasts fewer steps than this (warning below 5)",
    ),
    (
        "settle",
        "fill (random, non-overlapping), settle under gravity, roughen",
    ),
    ("settle.enabled", "run the settle phase"),
    (
        "settle.fill_solid_fraction",
        "solid fraction of the random loose fill",
    ),
    (
        "settle.ke_threshold",
        "settled when mean kinetic energy per particle < this, J",
    ),
    ("settle.min_time", "minimum settle time, s"),
    (
        "settle.max_time",
        "give up (fail) if not settled after this, s",
    ),
    (
        "settle.roughen",
        "fix the particles touching the wall after settling",
    ),
    ("neighbor", "cell list + Verlet list"),
    (
        "neighbor.skin_d50",
        "Verlet skin / d50; rebuild when a particle moved > skin/2",
    ),
    ("output", "outputs"),
    (
        "output.snapshots",
        "write snapshots/*.npy every output interval",
    ),
    (
        "output.precision",
        "snapshot float type: \"f32\" or \"f64\"",
    ),
    (
        "output.checkpoint_interval",
        "checkpoint every this much simulated time, s (0 = never)",
    ),
    ("guard", "blow-up guard"),
    (
        "guard.max_overlap_d50",
        "stop the run if an overlap exceeds this fraction of d50",
    ),
];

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

    fn from_value(value: toml::Value, source_name: &str) -> Result<Config, InputError> {
        // A config that gives tau0 overrides the default tau_star.
        let gives_tau0 = value.get("flow").and_then(|f| f.get("tau0")).is_some();
        let gives_tau_star = value.get("flow").and_then(|f| f.get("tau_star")).is_some();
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

    /// Bed shear stress tau0, Pa.
    pub fn tau0(&self) -> f64 {
        self.tau_star() * self.shields_scale()
    }

    /// (rho_s - rho_f) g d50, Pa.
    pub fn shields_scale(&self) -> f64 {
        (self.particles.density - self.flow.density) * self.g() * self.particles.size.d50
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

    /// Check every value; the error names the key and the allowed range.
    pub fn validate(&self) -> Result<(), InputError> {
        fn pos(key: &str, v: f64) -> Result<(), InputError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(InputError::key(
                    key,
                    format!("must be a finite number > 0, got {v}"),
                ))
            }
        }
        fn nonneg(key: &str, v: f64) -> Result<(), InputError> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(InputError::key(
                    key,
                    format!("must be a finite number >= 0, got {v}"),
                ))
            }
        }
        if self.version != CONFIG_VERSION {
            return Err(InputError::key(
                "version",
                format!(
                    "unsupported config version {}, this program reads version {CONFIG_VERSION}",
                    self.version
                ),
            ));
        }
        if self.name.is_empty() || self.name.contains(['/', '\\']) {
            return Err(InputError::key(
                "name",
                "must be a non-empty name without slashes",
            ));
        }
        let d = &self.domain;
        pos("domain.lx", d.lx)?;
        pos("domain.ly", d.ly)?;
        if d.gravity.iter().any(|g| !g.is_finite()) {
            return Err(InputError::key(
                "domain.gravity",
                "must be three finite numbers",
            ));
        }
        let p = &self.particles;
        pos("particles.density", p.density)?;
        pos("particles.youngs_modulus", p.youngs_modulus)?;
        if !(0.0..0.5).contains(&p.poisson_ratio) {
            return Err(InputError::key(
                "particles.poisson_ratio",
                format!("must be in [0, 0.5), got {}", p.poisson_ratio),
            ));
        }
        nonneg("particles.friction", p.friction)?;
        let s = &p.size;
        pos("particles.size.d50", s.d50)?;
        if !(s.sigma_g.is_finite() && s.sigma_g >= 1.0) {
            return Err(InputError::key(
                "particles.size.sigma_g",
                format!("must be >= 1 (1 = uniform), got {}", s.sigma_g),
            ));
        }
        nonneg("particles.size.truncation", s.truncation)?;
        if s.distribution == SizeDistribution::List {
            if s.diameters.is_empty() {
                return Err(InputError::key(
                    "particles.size.diameters",
                    "distribution = \"list\" needs at least one diameter",
                ));
            }
            for &x in &s.diameters {
                pos("particles.size.diameters", x)?;
            }
        }
        if !p.bed.is_empty() && !p.initial.is_empty() {
            return Err(InputError::key(
                "particles.bed",
                "give either `bed` or `initial`, not both",
            ));
        }
        if p.bed.is_empty() && p.initial.is_empty() {
            if p.n == 0 {
                return Err(InputError::key("particles.n", "must be >= 1"));
            }
            if !d.wall {
                return Err(InputError::key(
                    "domain.wall",
                    "filling a bed needs the bottom wall (or give particles.initial)",
                ));
            }
        }
        let c = &self.contact;
        nonneg("contact.damping_alpha", c.damping_alpha)?;
        if c.damping_alpha > 1.5 {
            return Err(InputError::key(
                "contact.damping_alpha",
                format!("must be in [0, 1.5], got {}", c.damping_alpha),
            ));
        }
        let f = &self.flow;
        pos("flow.density", f.density)?;
        pos("flow.viscosity", f.viscosity)?;
        pos("flow.kappa", f.kappa)?;
        pos("flow.ks_d50", f.ks_d50)?;
        nonneg("flow.z1_d50", f.z1_d50)?;
        nonneg("flow.added_mass_coefficient", f.added_mass_coefficient)?;
        pos("flow.shielding_range_d50", f.shielding_range_d50)?;
        pos("flow.tracker_interval", f.tracker_interval)?;
        if f.tracker_bins == 0 {
            return Err(InputError::key("flow.tracker_bins", "must be >= 1"));
        }
        pos("flow.a_u", f.a_u)?;
        nonneg("flow.tau_c_star", f.tau_c_star)?;
        if f.enabled && f.profile == Profile::LogLaw {
            match (f.tau_star, f.tau0) {
                (Some(_), Some(_)) => {
                    return Err(InputError::key(
                        "flow.tau_star",
                        "give either tau_star or tau0, not both",
                    ))
                }
                (None, None) => {
                    return Err(InputError::key(
                        "flow.tau_star",
                        "the log-law flow needs tau_star or tau0",
                    ))
                }
                (Some(t), None) => pos("flow.tau_star", t)?,
                (None, Some(t)) => pos("flow.tau0", t)?,
            }
            if f.buoyancy && self.particles.density <= f.density {
                return Err(InputError::key(
                    "particles.density",
                    "grains lighter than the fluid would float: need density > flow.density",
                ));
            }
        }
        let t = &self.time;
        pos("time.dt", t.dt)?;
        nonneg("time.spinup", t.spinup)?;
        nonneg("time.duration", t.duration)?;
        pos("time.output_interval", t.output_interval)?;
        if t.output_interval < t.dt {
            return Err(InputError::key(
                "time.output_interval",
                format!("must be >= time.dt = {}", t.dt),
            ));
        }
        pos("time.max_impact_speed", t.max_impact_speed)?;
        nonneg("time.min_steps_per_contact", t.min_steps_per_contact)?;
        let st = &self.settle;
        if !(st.fill_solid_fraction > 0.0 && st.fill_solid_fraction <= 0.45) {
            return Err(InputError::key(
                "settle.fill_solid_fraction",
                format!(
                    "must be in (0, 0.45] (random sequential fill), got {}",
                    st.fill_solid_fraction
                ),
            ));
        }
        pos("settle.ke_threshold", st.ke_threshold)?;
        nonneg("settle.min_time", st.min_time)?;
        pos("settle.max_time", st.max_time)?;
        if st.max_time < st.min_time {
            return Err(InputError::key(
                "settle.max_time",
                "must be >= settle.min_time",
            ));
        }
        if !(self.neighbor.skin_d50 > 0.0 && self.neighbor.skin_d50 <= 2.0) {
            return Err(InputError::key(
                "neighbor.skin_d50",
                format!("must be in (0, 2], got {}", self.neighbor.skin_d50),
            ));
        }
        nonneg(
            "output.checkpoint_interval",
            self.output.checkpoint_interval,
        )?;
        pos("guard.max_overlap_d50", self.guard.max_overlap_d50)?;
        // The box must hold three neighbour cells per periodic direction.
        let dmax = self.max_diameter();
        let cut = dmax + self.neighbor.skin_d50 * s.d50;
        for (key, l) in [("domain.lx", d.lx), ("domain.ly", d.ly)] {
            if l < 3.0 * cut {
                return Err(InputError::key(
                    key,
                    format!("box too small for the periodic neighbour search: need >= 3 (d_max + skin) = {:.4} m, got {l}", 3.0 * cut),
                ));
            }
        }
        if p.bed.is_empty() && p.initial.is_empty() {
            // Does N fit in a settled bed at all? Random close packing ~0.64.
            let vol = p.n as f64 * self.mean_particle_volume();
            let h_fill = vol / (st.fill_solid_fraction * d.lx * d.ly);
            if h_fill > 200.0 * s.d50 {
                return Err(InputError::key(
                    "particles.n",
                    format!("{} particles do not fit: the loose fill would be {:.2} m tall (> 200 d50); enlarge the box or lower n", p.n, h_fill),
                ));
            }
        }
        Ok(())
    }

    /// Largest diameter the size distribution can produce, m.
    pub fn max_diameter(&self) -> f64 {
        let s = &self.particles.size;
        match s.distribution {
            SizeDistribution::List => s.diameters.iter().cloned().fold(0.0, f64::max),
            SizeDistribution::Lognormal => s.lognormal().max_diameter(),
        }
    }

    /// Mean particle volume of the size distribution (approximate for
    /// truncated lognormals), m^3.
    pub fn mean_particle_volume(&self) -> f64 {
        let s = &self.particles.size;
        match s.distribution {
            SizeDistribution::List => {
                s.diameters
                    .iter()
                    .map(|d| std::f64::consts::PI / 6.0 * d * d * d)
                    .sum::<f64>()
                    / s.diameters.len() as f64
            }
            SizeDistribution::Lognormal => {
                let dm = s.lognormal().median;
                let ls = s.sigma_g.ln();
                std::f64::consts::PI / 6.0 * dm.powi(3) * (4.5 * ls * ls).exp()
            }
        }
    }

    /// The config as a complete TOML document with a comment above every key.
    pub fn to_commented_toml(&self) -> String {
        let value = toml::Value::try_from(self).expect("config serialises");
        let mut out = String::new();
        out.push_str(
            "# bedload run configuration (all SI units). Generated by `bedload config`.\n",
        );
        out.push_str(
            "# Every key is shown with its value; edit and run with `bedload run FILE.toml`.\n",
        );
        let table = value.as_table().expect("table");
        // scalars first, then tables (TOML requires it)
        for (k, v) in table.iter().filter(|(_, v)| !v.is_table()) {
            write_key(&mut out, k, k, v);
        }
        for (k, v) in table.iter().filter(|(_, v)| v.is_table()) {
            write_table(&mut out, k, v, self);
        }
        out
    }
}

fn doc_of(path: &str) -> &'static str {
    KEY_DOCS
        .iter()
        .find(|(k, _)| *k == path)
        .map(|(_, d)| *d)
        .unwrap_or("")
}

fn write_key(out: &mut String, path: &str, key: &str, v: &toml::Value) {
    let doc = doc_of(path);
    if !doc.is_empty() {
        out.push_str(&format!("# {doc}\n"));
    }
    out.push_str(&format!("{key} = {v}\n"));
}

fn write_table(out: &mut String, path: &str, v: &toml::Value, cfg: &Config) {
    out.push('\n');
    let doc = doc_of(path);
    if !doc.is_empty() {
        out.push_str(&format!("# {doc}\n"));
    }
    out.push_str(&format!("[{path}]\n"));
    let t = v.as_table().expect("table");
    for (k, v) in t.iter().filter(|(_, v)| !v.is_table()) {
        write_key(out, &format!("{path}.{k}"), k, v);
    }
    if path == "flow" {
        // Show the alternative way of giving the shear stress.
        if cfg.flow.tau0.is_none() {
            out.push_str(&format!(
                "# {}\n# tau0 = {:.4}   (equivalent to tau_star above; give only one)\n",
                doc_of("flow.tau0"),
                cfg.tau0()
            ));
        } else {
            out.push_str(&format!(
                "# {}\n# tau_star = {:.5}   (equivalent to tau0 above; give only one)\n",
                doc_of("flow.tau_star"),
                cfg.tau_star()
            ));
        }
    }
    for (k, v) in t.iter().filter(|(_, v)| v.is_table()) {
        write_table(out, &format!("{path}.{k}"), v, cfg);
    }
}

/// Apply `key=value` overrides (dotted keys) to a TOML value tree. The value
/// is parsed as TOML (so `0.1`, `true`, `"rk4"`, `[0,0,-9.81]` work); bare
/// words are taken as strings.
pub fn apply_overrides(value: &mut toml::Value, overrides: &[String]) -> Result<(), InputError> {
    for o in overrides {
        let (key, raw) = o.split_once('=').ok_or_else(|| {
            InputError::Other(format!(
                "--set `{o}`: expected key=value, e.g. flow.tau_star=0.09"
            ))
        })?;
        let key = key.trim();
        let raw = raw.trim();
        let parsed: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
            Ok(t) => t
                .get("v")
                .cloned()
                .unwrap_or(toml::Value::String(raw.into())),
            Err(_) => toml::Value::String(raw.into()),
        };
        // Giving one form of the shear stress replaces the other.
        let other = match key {
            "flow.tau0" => Some("tau_star"),
            "flow.tau_star" => Some("tau0"),
            _ => None,
        };
        if let Some(other) = other {
            if let Some(f) = value.get_mut("flow").and_then(|f| f.as_table_mut()) {
                f.remove(other);
            }
        }
        let parts: Vec<&str> = key.split('.').collect();
        let mut cur = &mut *value;
        for (i, part) in parts.iter().enumerate() {
            let tbl = cur.as_table_mut().ok_or_else(|| {
                InputError::key(key, format!("`{}` is not a table", parts[..i].join(".")))
            })?;
            if i + 1 == parts.len() {
                tbl.insert(part.to_string(), parsed.clone());
                break;
            }
            cur = tbl
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(Default::default()));
        }
    }
    Ok(())
}

/// " (at key `table.key`)" for an error position in a TOML text.
fn locate_key(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    let Some(r) = span else { return String::new() };
    let start = r.start.min(text.len());
    let line_start = text[..start].rfind('\n').map(|i| i + 1).unwrap_or(0);
    let line = text[line_start..].lines().next().unwrap_or("");
    let table = text[..line_start]
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('['))
        .map(|l| l.trim().trim_matches(|c| c == '[' || c == ']').to_string());
    match line.split_once('=') {
        Some((k, _)) => {
            let k = k.trim();
            match table {
                Some(t) => format!(" (at key `{t}.{k}`)"),
                None => format!(" (at key `{k}`)"),
            }
        }
        None => match table {
            Some(t) => format!(" (in table `{t}`)"),
            None => String::new(),
        },
    }
}

fn span_hint(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    match span {
        Some(r) => {
            let line = text[..r.start.min(text.len())].matches('\n').count() + 1;
            format!(" (line {line})")
        }
        None => String::new(),
    }
}

/// ", did you mean `x`?" when a close name exists.
pub fn nearest_hint(name: &str, candidates: &[&str]) -> String {
    candidates
        .iter()
        .map(|c| (strsim::levenshtein(name, c), *c))
        .min()
        .filter(|(d, _)| *d <= 3)
        .map(|(_, c)| format!(", did you mean `{c}`?"))
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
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
}
