//! One line of documentation per key, used by `bedload config` and checked
//! by a test to cover every key.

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
    (
        "domain.body_acceleration",
        "extra constant acceleration a of every free grain (body force m a, e.g. a slope), m/s^2; [0, 0, 0]: none",
    ),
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
        "\"number\" (d50 the number median; default) or \"volume\" (sieve curve: d50 by mass)",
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
        "particles.classes",
        "grain classes of a mixture ([[particles.classes]]: name, fraction, d50, sigma_g, density); [] = one material (the paper's)",
    ),
    (
        "particles.classes.name",
        "class name: letters, digits, _ and -; unique",
    ),
    (
        "particles.classes.fraction",
        "fraction of the bed's solid volume in the class, in (0, 1]; the fractions sum to 1",
    ),
    (
        "particles.classes.d50",
        "median diameter of the class, m, in (0, 0.1] (weighting and truncation of particles.size)",
    ),
    (
        "particles.classes.sigma_g",
        "geometric standard deviation of the class, >= 1 (default 1: uniform)",
    ),
    (
        "particles.classes.density",
        "grain density of the class, kg/m^3, > 0 (> flow.density when submerged); absent: particles.density",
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
        "contact.rolling_friction",
        "rolling friction mu_r of the elastic-plastic spring-dashpot rolling resistance (Ai et al. 2011), cap M = mu_r R_r F_n, in [0, 1]; 0 = off (paper)",
    ),
    (
        "contact.rolling_damping",
        "rolling damping ratio eta_r of the rolling-resistance dashpot (used when rolling_friction > 0), in [0, 1]",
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
        "flow.length_scale",
        "unit of ks_d50 and z1_d50: \"sieve\" (the sieve median of the run's grains, default) or \"d50\" (the nominal d50)",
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
        "bed tracker during flow: \"threshold\" (u_x < u_th, default), \"fluid\" (u_x < u_f, the paper's tracker text) or \"speed\" (|u| < u_f)",
    ),
    (
        "flow.tracker_height",
        "height of a tracker bin's highest bed particle: \"top\" (z + r, default) or \"centre\" (z)",
    ),
    ("flow.tracker_interval", "bed-tracker update interval, s"),
    (
        "flow.tracker_bins",
        "number of equal bins along x of the bed tracker",
    ),
    ("flow.a_u", "a_u in u_th = a_u (u_tau - u_tauc) (eq. 17)"),
    ("flow.tau_c_star", "critical Shields number in u_th"),
    (
        "flow.lift",
        "Wiberg-Smith lift 1/2 rho_f C_L A (u_top^2 - u_bottom^2), shielded like the drag (beyond the paper)",
    ),
    ("flow.lift.enabled", "lift on in the flow phase (off: the paper)"),
    ("flow.lift.coefficient", "lift coefficient C_L, in [0, 2]"),
    (
        "flow.turbulence",
        "Ornstein-Uhlenbeck velocity fluctuations, Nezu-Nakagawa intensities (2.30, 1.63, 1.27) u_tau exp(-h/depth) (beyond the paper)",
    ),
    (
        "flow.turbulence.enabled",
        "fluctuations on in the flow phase (off: the paper)",
    ),
    (
        "flow.turbulence.depth_d50",
        "flow depth / d50 in exp(-h/depth), > 0",
    ),
    (
        "flow.turbulence.time_scale",
        "Lagrangian integral time scale of the fluctuations, s, > 0 (and >= the time step)",
    ),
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
    (
        "settle.order",
        "grain order of the settled bed: slabs (one cell thick across the longer side, each along a Morton curve; fastest), morton (one Morton curve) or fill",
    ),
    ("neighbor", "cell list + Verlet list"),
    (
        "neighbor.skin_d50",
        "Verlet skin / d50; rebuild when a particle moved > skin/2",
    ),
    (
        "neighbor.resort_every",
        "re-sort the grains in slabs every this many output frames of the flow (memory locality for large beds; outputs stay in id order); 0: never",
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

/// The doc line of a dotted key path ("" when the key has none).
pub fn doc_of(path: &str) -> &'static str {
    KEY_DOCS
        .iter()
        .find(|(k, _)| *k == path)
        .map(|(_, d)| *d)
        .unwrap_or("")
}
