//! The config schema: one struct per TOML table, with the defaults.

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
    /// Extra constant acceleration of every free grain, m/s^2 (a body force
    /// `m a`; zero: none, the paper's model).
    pub body_acceleration: [f64; 3],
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
    /// Grain classes of a mixture (beyond the paper; empty: one material,
    /// sizes from `size`, the paper's bed).
    pub classes: Vec<GrainClass>,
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

/// Whether `d50`/`sigma_g` describe the number or volume (mass) distribution
/// (default: number).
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
    /// `number` (d50 the number median, default: the reading the paper's
    /// bed heights support, docs/validation.md) or `volume` (d50 the sieve,
    /// by-mass median).
    pub weighting: Weighting,
    /// Truncation of ln d about the median, in units of ln(sigma_g).
    pub truncation: f64,
    /// Diameters for `distribution = "list"` (cycled to fill N), m.
    pub diameters: Vec<f64>,
}

/// One grain class of a mixture (`[[particles.classes]]`): a lognormal
/// size law with the `truncation` and `weighting` of `[particles.size]`,
/// and its own density.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GrainClass {
    /// Name (letters, digits, `_`, `-`), used in the analysis outputs.
    pub name: String,
    /// Fraction of the bed's solid volume in this class (the fractions sum to 1).
    pub fraction: f64,
    /// Median diameter of the class, m (by volume or number as
    /// `particles.size.weighting` says).
    pub d50: f64,
    /// Geometric standard deviation of the class (1 = uniform).
    pub sigma_g: f64,
    /// Grain density of the class, kg/m^3 (absent: `particles.density`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub density: Option<f64>,
}

impl Default for GrainClass {
    fn default() -> Self {
        GrainClass {
            name: String::new(),
            fraction: 0.0,
            d50: 0.0,
            sigma_g: 1.0,
            density: None,
        }
    }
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
    /// Rolling friction coefficient mu_r of the constant-torque rolling
    /// resistance (0 = off, the paper's model).
    pub rolling_friction: f64,
    /// Rolling damping ratio eta_r of the rolling dashpot (used when
    /// rolling_friction > 0).
    pub rolling_damping: f64,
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
    /// The paper's text for the tracker: particles slower than the local
    /// fluid, u_x < u_f(z_c).
    Fluid,
    /// The paper's stationary test of section 6, u_x < u_th (eq. 17): the
    /// default since 2026-12-22 (docs/validation.md, "The defaults").
    Threshold,
    /// Slower than the local fluid in speed: |u| < u_f(z_c) (a reading of
    /// the paper's "velocity less than the fluid velocity").
    Speed,
}

/// The length unit L of the log law's lengths: z1 = `z1_d50` L and
/// z0 = `ks_d50` L / 30 (SPEC section 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LengthScale {
    /// The nominal `particles.size.d50`.
    D50,
    /// The sieve (volume-weighted) median of the run's grains (the default
    /// since 2026-12-22, docs/validation.md "The defaults"), as a
    /// hydraulic engineer who sieved the bed would take it (the manifest's
    /// `d50_realised_volume`; 1.0945 nominal d50 for sizes drawn by number
    /// with sigma_g = 1.2).
    Sieve,
}

/// Which height of the highest bed particle of a tracker bin counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrackerHeight {
    /// Its top, z + r (the default: the bed surface).
    Top,
    /// Its centre, z.
    Centre,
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
    /// Unit of `ks_d50` and `z1_d50`: `sieve` (the sieve median of the
    /// run's grains, default) or `d50` (the nominal d50).
    pub length_scale: LengthScale,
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
    /// Bed-tracker criterion during flow: `threshold` (u_x < u_th, default),
    /// `fluid` (u_x < u_f, the paper's tracker text) or `speed`.
    pub tracker: TrackerCriterion,
    /// Height of a bin's highest bed particle that the tracker takes.
    pub tracker_height: TrackerHeight,
    /// Interval between bed-tracker updates, s.
    pub tracker_interval: f64,
    /// Number of equal bins along x for the bed tracker.
    pub tracker_bins: usize,
    /// Coefficient a_u of the threshold velocity u_th = a_u (u_tau - u_tauc).
    pub a_u: f64,
    /// Critical Shields number tau_c* in u_th (eq. 17).
    pub tau_c_star: f64,
    /// Wiberg-Smith lift (beyond the paper; off by default).
    pub lift: Lift,
    /// Turbulent velocity fluctuations (beyond the paper; off by default).
    pub turbulence: Turbulence,
}

/// Wiberg & Smith (1985) lift `1/2 rho_f C_L A (u_top^2 - u_bottom^2)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Lift {
    /// Lift on during the flow phase.
    pub enabled: bool,
    /// Lift coefficient C_L (-).
    pub coefficient: f64,
}

impl Default for Lift {
    fn default() -> Self {
        Lift {
            enabled: false,
            coefficient: 0.2,
        }
    }
}

/// Ornstein-Uhlenbeck velocity fluctuations seen by each grain, with the
/// Nezu & Nakagawa intensities `(2.30, 1.63, 1.27) u_tau exp(-h/depth)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Turbulence {
    /// Fluctuations on during the flow phase.
    pub enabled: bool,
    /// Flow depth / d50 in the intensities' exp(-h/depth).
    pub depth_d50: f64,
    /// Lagrangian integral time scale of the fluctuations, s.
    pub time_scale: f64,
}

impl Default for Turbulence {
    fn default() -> Self {
        Turbulence {
            enabled: false,
            depth_d50: 20.0,
            time_scale: 0.01,
        }
    }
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
    /// The order of the grains in the settled bed (`bed.csv` and every
    /// output), so that neighbours in space are neighbours in memory
    /// (faster; docs/performance.md): `slabs` (the default) renumbers them
    /// after settling in slabs one cell thick across the bed's longer
    /// side, each along a Morton curve of the other two directions;
    /// `morton` along a Morton (Z-order) curve of the whole bed (the
    /// default from 2026-12-18 to 2026-12-19; as fast on a paper-size bed,
    /// 0.79x the slabs' speed on a bed of a million grains); `fill` keeps
    /// the fill's order (largest first), which is what bedload did until
    /// 2026-12-18. Each reproduces the runs made with it bit for bit. Only a
    /// random fill is renumbered: a given bed or scene keeps its order.
    pub order: BedOrder,
}

/// The order of the grains of a settled bed (`settle.order`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BedOrder {
    /// In slabs one cell (the largest diameter) thick across the longer
    /// horizontal side, in order along it; within a slab along the Morton
    /// curve of the other horizontal and the vertical cell index; ties by
    /// fill order.
    Slabs,
    /// Along a Morton curve of the settled positions (cells of the largest
    /// diameter), ties by fill order.
    Morton,
    /// The fill's order: by diameter, largest first.
    Fill,
}

/// Neighbour list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Neighbor {
    /// Verlet skin, in d50; the list is rebuilt when a particle moved more than skin/2.
    pub skin_d50: f64,
    /// Re-sort the grains in slabs (as `settle.order = "slabs"` numbers a
    /// settled bed) every this many output frames of the flow phase, so that
    /// grains close in space stay close in memory as the bed moves; outputs
    /// stay in particle-id order. 0 (the default): never, and the paper's
    /// bits. Any other value changes the order of the floating-point sums,
    /// not the physics.
    pub resort_every: u64,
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
            body_acceleration: [0.0; 3],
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
            classes: Vec::new(),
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

impl Particles {
    /// The lognormal law of class `c` (the truncation and weighting of
    /// `size`).
    pub fn class_law(&self, c: &GrainClass) -> Lognormal {
        let s = &self.size;
        Lognormal {
            median: number_median(c.d50, c.sigma_g, s.weighting == Weighting::Volume),
            sigma_g: c.sigma_g,
            truncation: s.truncation,
        }
    }

    /// Density of class `c`, kg/m^3.
    pub fn class_density(&self, c: &GrainClass) -> f64 {
        c.density.unwrap_or(self.density)
    }

    /// The grain density of each class, kg/m^3 (empty without classes).
    pub fn class_densities(&self) -> Vec<f64> {
        self.classes.iter().map(|c| self.class_density(c)).collect()
    }

    /// Lightest grain density of the bed, kg/m^3.
    pub fn min_density(&self) -> f64 {
        self.classes
            .iter()
            .map(|c| self.class_density(c))
            .fold(self.density, f64::min)
    }

    /// Probability that a drawn grain belongs to each class: the volume
    /// fractions divided by the mean grain volume of the class,
    /// `p_i = (f_i / <d_i^3>) / sum_j (f_j / <d_j^3>)` (empty without
    /// classes).
    pub fn class_probabilities(&self) -> Vec<f64> {
        let w: Vec<f64> = self
            .classes
            .iter()
            .map(|c| c.fraction / self.class_law(c).mean_cube())
            .collect();
        let total: f64 = w.iter().sum();
        w.iter().map(|x| x / total).collect()
    }

    /// Draw `n` grains: their diameters, m, and (with classes) their class
    /// indices. Without classes the diameters are `size.draw` and the
    /// classes empty; with classes each grain first draws its class (one
    /// uniform deviate against the cumulative [`Self::class_probabilities`])
    /// and then its diameter from that class's law.
    pub fn draw(&self, n: usize, rng: &mut rand_pcg::Pcg64) -> (Vec<f64>, Vec<u8>) {
        use rand::Rng;
        if self.classes.is_empty() {
            return (self.size.draw(n, rng), Vec::new());
        }
        let p = self.class_probabilities();
        let laws: Vec<Lognormal> = self.classes.iter().map(|c| self.class_law(c)).collect();
        let mut cum = Vec::with_capacity(p.len());
        let mut acc = 0.0;
        for x in &p {
            acc += x;
            cum.push(acc);
        }
        let (mut d, mut class) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for _ in 0..n {
            let u: f64 = rng.gen();
            let c = cum.iter().position(|&x| u < x).unwrap_or(p.len() - 1);
            class.push(c as u8);
            d.push(laws[c].draw(1, rng)[0]);
        }
        (d, class)
    }
}

impl Default for Size {
    fn default() -> Self {
        Size {
            distribution: SizeDistribution::Lognormal,
            d50: 7.1e-3,
            sigma_g: 1.2,
            weighting: Weighting::Number,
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
            rolling_friction: 0.0,
            rolling_damping: 0.3,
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
            length_scale: LengthScale::Sieve,
            drag: true,
            buoyancy: true,
            added_mass: true,
            added_mass_coefficient: 0.5,
            shielding: true,
            shielding_range_d50: 3.0,
            tracker: TrackerCriterion::Threshold,
            tracker_height: TrackerHeight::Top,
            tracker_interval: 1e-3,
            tracker_bins: 5,
            a_u: 5.0,
            tau_c_star: 0.051,
            lift: Lift::default(),
            turbulence: Turbulence::default(),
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
            order: BedOrder::Slabs,
        }
    }
}

impl Default for Neighbor {
    fn default() -> Self {
        Neighbor {
            skin_d50: 0.3,
            resort_every: 0,
        }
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
