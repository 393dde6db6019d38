//! `Config::validate`: every value against its allowed range, one function
//! per table; the error names the key and the range.

use super::format::num;
use super::*;
use crate::error::InputError;

/// `key` must be a finite number > 0.
fn pos(key: &str, v: f64) -> Result<(), InputError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(InputError::key(
            key,
            format!("must be a finite number > 0, got {}", num(v)),
        ))
    }
}

/// `key` must be a finite number >= 0.
fn nonneg(key: &str, v: f64) -> Result<(), InputError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(InputError::key(
            key,
            format!("must be a finite number >= 0, got {}", num(v)),
        ))
    }
}

/// `key` must be a finite number in [lo, hi].
fn in_range(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), InputError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(InputError::key(
            key,
            format!("must be in [{}, {}], got {}", num(lo), num(hi), num(v)),
        ))
    }
}

/// Smallest truncation > 0 accepted: the rejection sampler keeps a draw
/// with probability erf(t / sqrt 2) ~ 0.8 t, so 0.01 still draws 3000
/// grains in well under a second; smaller values would run for hours.
pub const MIN_TRUNCATION: f64 = 0.01;

/// Most grain classes a bed may have (a class index is one byte).
pub const MAX_CLASSES: usize = 255;

/// How far the class fractions may sum from 1.
pub const FRACTION_TOLERANCE: f64 = 1e-6;

/// A `d50` above this (m) is almost surely given in millimetres.
const D50_UNIT_HINT: f64 = 0.1;

impl Config {
    /// Check every value; the error names the key and the allowed range.
    pub fn validate(&self) -> Result<(), InputError> {
        self.validate_top()?;
        self.validate_domain()?;
        self.validate_particles()?;
        self.validate_contact()?;
        self.validate_flow()?;
        self.validate_time()?;
        self.validate_settle()?;
        self.validate_rest()?;
        self.validate_box()
    }

    fn validate_top(&self) -> Result<(), InputError> {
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
        Ok(())
    }

    fn validate_domain(&self) -> Result<(), InputError> {
        let d = &self.domain;
        pos("domain.lx", d.lx)?;
        pos("domain.ly", d.ly)?;
        if d.gravity.iter().any(|g| !g.is_finite()) {
            return Err(InputError::key(
                "domain.gravity",
                "must be three finite numbers",
            ));
        }
        if d.body_acceleration.iter().any(|a| !a.is_finite()) {
            return Err(InputError::key(
                "domain.body_acceleration",
                "must be three finite numbers, m/s^2",
            ));
        }
        Ok(())
    }

    fn validate_particles(&self) -> Result<(), InputError> {
        let p = &self.particles;
        pos("particles.density", p.density)?;
        pos("particles.youngs_modulus", p.youngs_modulus)?;
        if !(0.0..0.5).contains(&p.poisson_ratio) {
            return Err(InputError::key(
                "particles.poisson_ratio",
                format!("must be in [0, 0.5), got {}", num(p.poisson_ratio)),
            ));
        }
        nonneg("particles.friction", p.friction)?;
        self.validate_size()?;
        self.validate_classes()?;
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
            if !self.domain.wall {
                return Err(InputError::key(
                    "domain.wall",
                    "filling a bed needs the bottom wall (or give particles.initial)",
                ));
            }
        }
        Ok(())
    }

    fn validate_size(&self) -> Result<(), InputError> {
        let s = &self.particles.size;
        pos("particles.size.d50", s.d50)?;
        if s.d50 > D50_UNIT_HINT {
            return Err(InputError::key(
                "particles.size.d50",
                format!(
                    "{} m is a boulder: lengths are in metres (for 7.1 mm write 7.1e-3); allowed: 0 < d50 <= {D50_UNIT_HINT} m",
                    num(s.d50)
                ),
            ));
        }
        if !(s.sigma_g.is_finite() && s.sigma_g >= 1.0) {
            return Err(InputError::key(
                "particles.size.sigma_g",
                format!("must be >= 1 (1 = uniform), got {}", num(s.sigma_g)),
            ));
        }
        nonneg("particles.size.truncation", s.truncation)?;
        if s.truncation > 0.0 && s.truncation < MIN_TRUNCATION {
            return Err(InputError::key(
                "particles.size.truncation",
                format!(
                    "{} would make the size sampler reject almost every draw: use 0 (every grain the median) or >= {MIN_TRUNCATION}",
                    num(s.truncation)
                ),
            ));
        }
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
        Ok(())
    }

    /// `[[particles.classes]]`: names, fractions summing to 1, sizes and
    /// densities (keys named `particles.classes[k].key`, k from 0).
    fn validate_classes(&self) -> Result<(), InputError> {
        let cl = &self.particles.classes;
        if cl.len() > MAX_CLASSES {
            return Err(InputError::key(
                "particles.classes",
                format!("at most {MAX_CLASSES} classes, got {}", cl.len()),
            ));
        }
        for (k, c) in cl.iter().enumerate() {
            let key = |f: &str| format!("particles.classes[{k}].{f}");
            let ok_name = !c.name.is_empty()
                && c.name
                    .chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-');
            if !ok_name {
                return Err(InputError::key(
                    key("name"),
                    format!(
                        "`{}` must be a non-empty name of letters, digits, `_` and `-`",
                        c.name
                    ),
                ));
            }
            if cl[..k].iter().any(|o| o.name == c.name) {
                return Err(InputError::key(
                    key("name"),
                    format!("`{}` names two classes; names must differ", c.name),
                ));
            }
            if !(c.fraction.is_finite() && c.fraction > 0.0 && c.fraction <= 1.0) {
                return Err(InputError::key(
                    key("fraction"),
                    format!("volume fraction must be in (0, 1], got {}", num(c.fraction)),
                ));
            }
            pos(&key("d50"), c.d50)?;
            if c.d50 > D50_UNIT_HINT {
                return Err(InputError::key(
                    key("d50"),
                    format!(
                        "{} m is a boulder: lengths are in metres (for 3.5 mm write 3.5e-3); allowed: 0 < d50 <= {D50_UNIT_HINT} m",
                        num(c.d50)
                    ),
                ));
            }
            if !(c.sigma_g.is_finite() && c.sigma_g >= 1.0) {
                return Err(InputError::key(
                    key("sigma_g"),
                    format!("must be >= 1 (1 = uniform), got {}", num(c.sigma_g)),
                ));
            }
            if let Some(rho) = c.density {
                pos(&key("density"), rho)?;
                let f = &self.flow;
                if f.enabled && f.buoyancy && rho <= f.density {
                    return Err(InputError::key(
                        key("density"),
                        format!(
                            "grains lighter than the fluid would float: need density > flow.density = {}, got {}",
                            num(f.density),
                            num(rho)
                        ),
                    ));
                }
            }
        }
        let total: f64 = cl.iter().map(|c| c.fraction).sum();
        if !cl.is_empty() && (total - 1.0).abs() > FRACTION_TOLERANCE {
            return Err(InputError::key(
                "particles.classes",
                format!(
                    "the volume fractions must sum to 1 (within {FRACTION_TOLERANCE}), they sum to {}",
                    num(total)
                ),
            ));
        }
        Ok(())
    }

    fn validate_contact(&self) -> Result<(), InputError> {
        let c = &self.contact;
        nonneg("contact.damping_alpha", c.damping_alpha)?;
        if c.damping_alpha > 1.5 {
            return Err(InputError::key(
                "contact.damping_alpha",
                format!("must be in [0, 1.5], got {}", num(c.damping_alpha)),
            ));
        }
        in_range("contact.rolling_friction", c.rolling_friction, 0.0, 1.0)?;
        in_range("contact.rolling_damping", c.rolling_damping, 0.0, 1.0)?;
        Ok(())
    }

    fn validate_flow(&self) -> Result<(), InputError> {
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
        in_range("flow.lift.coefficient", f.lift.coefficient, 0.0, 2.0)?;
        pos("flow.turbulence.depth_d50", f.turbulence.depth_d50)?;
        pos("flow.turbulence.time_scale", f.turbulence.time_scale)?;
        if f.turbulence.enabled && f.turbulence.time_scale < self.time.dt {
            return Err(InputError::key(
                "flow.turbulence.time_scale",
                format!(
                    "must be >= time.dt ({} s) so that the fluctuations are resolved, got {}",
                    num(self.time.dt),
                    num(f.turbulence.time_scale)
                ),
            ));
        }
        if !(f.enabled && f.profile == Profile::LogLaw) {
            return Ok(());
        }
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
            (Some(t), None) => {
                pos("flow.tau_star", t)?;
                if self.g() == 0.0 {
                    return Err(InputError::key(
                        "flow.tau_star",
                        "a Shields number needs gravity (tau0 = tau* (rho_s - rho_f) g d50) and domain.gravity is zero: give flow.tau0 in Pa instead",
                    ));
                }
            }
            (None, Some(t)) => pos("flow.tau0", t)?,
        }
        if f.buoyancy && self.particles.density <= f.density {
            return Err(InputError::key(
                "particles.density",
                "grains lighter than the fluid would float: need density > flow.density",
            ));
        }
        Ok(())
    }

    fn validate_time(&self) -> Result<(), InputError> {
        let t = &self.time;
        pos("time.dt", t.dt)?;
        nonneg("time.spinup", t.spinup)?;
        nonneg("time.duration", t.duration)?;
        pos("time.output_interval", t.output_interval)?;
        if t.output_interval < t.dt {
            return Err(InputError::key(
                "time.output_interval",
                format!("must be >= time.dt = {}", num(t.dt)),
            ));
        }
        pos("time.max_impact_speed", t.max_impact_speed)?;
        nonneg("time.min_steps_per_contact", t.min_steps_per_contact)
    }

    fn validate_settle(&self) -> Result<(), InputError> {
        let st = &self.settle;
        if !(st.fill_solid_fraction > 0.0 && st.fill_solid_fraction <= 0.45) {
            return Err(InputError::key(
                "settle.fill_solid_fraction",
                format!(
                    "must be in (0, 0.45] (random sequential fill), got {}",
                    num(st.fill_solid_fraction)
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
        Ok(())
    }

    /// `[neighbor]`, `[output]`, `[guard]`.
    fn validate_rest(&self) -> Result<(), InputError> {
        if !(self.neighbor.skin_d50 > 0.0 && self.neighbor.skin_d50 <= 2.0) {
            return Err(InputError::key(
                "neighbor.skin_d50",
                format!("must be in (0, 2], got {}", num(self.neighbor.skin_d50)),
            ));
        }
        if self.neighbor.resort_every > 1_000_000 {
            return Err(InputError::key(
                "neighbor.resort_every",
                format!(
                    "must be a number of output frames in [0, 1000000] (0: never), got {}",
                    self.neighbor.resort_every
                ),
            ));
        }
        nonneg(
            "output.checkpoint_interval",
            self.output.checkpoint_interval,
        )?;
        pos("guard.max_overlap_d50", self.guard.max_overlap_d50)
    }

    /// The box must hold three neighbour cells per periodic direction, and
    /// a fill must fit in it.
    fn validate_box(&self) -> Result<(), InputError> {
        let (d, p, s) = (&self.domain, &self.particles, &self.particles.size);
        let dmax = self.max_diameter();
        let cut = dmax + self.neighbor.skin_d50 * s.d50;
        for (key, l) in [("domain.lx", d.lx), ("domain.ly", d.ly)] {
            if l < 3.0 * cut {
                return Err(InputError::key(
                    key,
                    format!(
                        "box too small for the periodic neighbour search: need >= 3 (d_max + skin) = {:.4} m (d_max = {:.4} m from particles.size or particles.classes), got {} m",
                        3.0 * cut,
                        dmax,
                        num(l)
                    ),
                ));
            }
        }
        if p.bed.is_empty() && p.initial.is_empty() {
            // Does N fit in a settled bed at all? Random close packing ~0.64.
            let vol = p.n as f64 * self.mean_particle_volume();
            let h_fill = vol / (self.settle.fill_solid_fraction * d.lx * d.ly);
            if h_fill > 200.0 * s.d50 {
                return Err(InputError::key(
                    "particles.n",
                    format!("{} particles do not fit: the loose fill would be {:.2} m tall (> 200 d50); enlarge the box or lower n", p.n, h_fill),
                ));
            }
        }
        Ok(())
    }

    /// Largest diameter the size distribution (or the classes) can
    /// produce, m.
    pub fn max_diameter(&self) -> f64 {
        let p = &self.particles;
        if !p.classes.is_empty() {
            return p
                .classes
                .iter()
                .map(|c| p.class_law(c).max_diameter())
                .fold(0.0, f64::max);
        }
        let s = &self.particles.size;
        match s.distribution {
            SizeDistribution::List => s.diameters.iter().cloned().fold(0.0, f64::max),
            SizeDistribution::Lognormal => s.lognormal().max_diameter(),
        }
    }

    /// Mean particle volume of the size distribution (approximate for
    /// truncated lognormals), m^3.
    pub fn mean_particle_volume(&self) -> f64 {
        let p = &self.particles;
        if !p.classes.is_empty() {
            return p
                .class_probabilities()
                .iter()
                .zip(&p.classes)
                .map(|(w, c)| w * std::f64::consts::PI / 6.0 * p.class_law(c).mean_cube())
                .sum();
        }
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
                let ls = libm::log(s.sigma_g);
                std::f64::consts::PI / 6.0 * dm.powi(3) * libm::exp(4.5 * ls * ls)
            }
        }
    }
}
