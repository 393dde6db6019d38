//! Per-particle forcing: the list of terms that act on every free grain
//! besides its contacts, built from the config in one place
//! ([`Forcing::from_config`]).
//!
//! | term | enters as | SPEC |
//! |---|---|---|
//! | gravity `m g` | the body force (`m = rho_s,i V`, with the grain's class density in a mixture) | 1 |
//! | buoyancy `-rho_f V g` | lowers the gravitating mass to `m - rho_f V` | 3 |
//! | added mass `c_m rho_f V` | raises the inertial mass to `m + c_m rho_f V` (translation only) | 3 |
//! | body acceleration `m a` | added to the body force (`domain.body_acceleration`, off by default) | - |
//! | drag with shielding | a force evaluated every step from the flow ([`FluidForcing`]) | 3 |
//! | lift (Wiberg-Smith) | evaluated with the drag (`flow.lift`, off by default) | - |
//! | turbulent fluctuations | a velocity per grain advanced once per step (`flow.turbulence`, off by default) | - |
//!
//! Constant terms are folded into per-particle constants
//! ([`ParticleConstants`]) when the fixed set changes, so the step pays
//! for none of them; drag is the only term evaluated per step.

use crate::config::{Config, WallKind};
use crate::engine::fluid::{FluidForcing, LogLawFlow};
use crate::engine::state::State;
use crate::laws::contact::{Material, PairCoeffs};
use glam::DVec3;

/// One forcing term.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Term {
    /// Gravity `m g` (always present).
    Gravity,
    /// Buoyancy `-rho_f V g`: the grains are submerged.
    Buoyancy,
    /// Added mass with coefficient `c_m`: inertial mass `m + c_m rho_f V`.
    AddedMass(f64),
    /// A constant extra acceleration `a` (m/s^2) of every grain: body force
    /// `m a`.
    BodyAcceleration(DVec3),
    /// Drag of the flow (in the flow phase), with the shielding factor when
    /// `shielding` is on.
    Drag { shielding: bool },
    /// Wiberg-Smith lift with coefficient `coefficient` (-), shielded like
    /// the drag when `shielding` is on.
    Lift { coefficient: f64, shielding: bool },
    /// Ornstein-Uhlenbeck fluctuations of the fluid velocity seen by each
    /// grain: flow depth `depth` (m) in the Nezu-Nakagawa intensities,
    /// integral time `time_scale` (s).
    Turbulence { depth: f64, time_scale: f64 },
}

/// The forcing of a run: its terms, the flow that drives the drag, and the
/// constants the terms need.
#[derive(Debug, Clone)]
pub struct Forcing<F: FluidForcing = LogLawFlow> {
    /// The terms, in the order they are listed in docs/physics.md.
    pub terms: Vec<Term>,
    /// Mean flow and drag law.
    pub flow: F,
    /// Gravity, m/s^2.
    pub g: DVec3,
    /// Grain density, kg/m^3.
    pub rho_s: f64,
    /// Grain density of each class of a mixture, kg/m^3, indexed by
    /// `State::class` (empty: every grain has `rho_s`).
    pub class_rho: Vec<f64>,
    /// Fluid density, kg/m^3.
    pub rho_f: f64,
}

/// Per-particle constants derived from the state and the forcing terms.
#[derive(Debug, Clone, Default)]
pub struct ParticleConstants {
    /// 1 / (inertial mass), 1/kg (0 for fixed particles).
    pub inv_mt: Vec<f64>,
    /// 1 / I, 1/(kg m^2) (0 for fixed).
    pub inv_i: Vec<f64>,
    /// Body force (gravitating mass times g), N.
    pub body: Vec<DVec3>,
    /// Mass, kg.
    pub mass: Vec<f64>,
    /// Wall contact coefficients.
    pub wall: Vec<PairCoeffs>,
}

impl Forcing<LogLawFlow> {
    /// The terms a config asks for (SPEC section 3): gravity always;
    /// buoyancy and added mass when the grains are submerged
    /// (`flow.enabled`) and the keys are on; drag when `flow.drag`. The log
    /// law's lengths are in units of `flow_length` (m,
    /// [`Config::flow_length`]).
    pub fn from_config(cfg: &Config, flow_length: f64) -> Self {
        let f = &cfg.flow;
        let mut terms = vec![Term::Gravity];
        if f.enabled && f.buoyancy {
            terms.push(Term::Buoyancy);
        }
        if f.enabled && f.added_mass {
            terms.push(Term::AddedMass(f.added_mass_coefficient));
        }
        let a = DVec3::from_array(cfg.domain.body_acceleration);
        if a != DVec3::ZERO {
            terms.push(Term::BodyAcceleration(a));
        }
        if f.enabled && f.drag {
            terms.push(Term::Drag {
                shielding: f.shielding,
            });
        }
        if f.enabled && f.lift.enabled {
            terms.push(Term::Lift {
                coefficient: f.lift.coefficient,
                shielding: f.shielding,
            });
        }
        if f.enabled && f.turbulence.enabled && f.profile == crate::config::Profile::LogLaw {
            terms.push(Term::Turbulence {
                depth: f.turbulence.depth_d50 * cfg.particles.size.d50,
                time_scale: f.turbulence.time_scale,
            });
        }
        Forcing {
            terms,
            flow: LogLawFlow::from_config(cfg, flow_length),
            g: DVec3::from_array(cfg.domain.gravity),
            rho_s: cfg.particles.density,
            class_rho: cfg.particles.class_densities(),
            rho_f: f.density,
        }
    }
}

impl<F: FluidForcing> Forcing<F> {
    /// Whether a hydrodynamic force (drag or lift) is evaluated per step,
    /// and with shielding.
    pub fn drag(&self) -> Option<bool> {
        self.terms.iter().find_map(|t| match t {
            Term::Drag { shielding } | Term::Lift { shielding, .. } => Some(*shielding),
            _ => None,
        })
    }

    /// The turbulence term's `(depth, time_scale)`, if present.
    pub fn turbulence(&self) -> Option<(f64, f64)> {
        self.terms.iter().find_map(|t| match t {
            Term::Turbulence { depth, time_scale } => Some((*depth, *time_scale)),
            _ => None,
        })
    }

    /// Grain density of particle `i` of `state`, kg/m^3: its class's
    /// density in a mixture, else `rho_s`.
    pub fn density_of(&self, state: &State, i: usize) -> f64 {
        match state.class.get(i) {
            Some(&c) if !self.class_rho.is_empty() => self.class_rho[c as usize],
            _ => self.rho_s,
        }
    }

    /// The constant per-particle terms of `state` (call again when the
    /// fixed set changes). Wall coefficients use `material` against a rigid
    /// or elastic wall.
    pub fn constants(
        &self,
        state: &State,
        material: &Material,
        wall: WallKind,
    ) -> ParticleConstants {
        let buoyant = self.terms.contains(&Term::Buoyancy);
        let cm = self
            .terms
            .iter()
            .find_map(|t| match t {
                Term::AddedMass(c) => Some(*c),
                _ => None,
            })
            .unwrap_or(0.0);
        let accel: DVec3 = self
            .terms
            .iter()
            .filter_map(|t| match t {
                Term::BodyAcceleration(a) => Some(*a),
                _ => None,
            })
            .sum();
        let moduli = material.wall_moduli(wall == WallKind::Rigid);
        let n = state.len();
        let mut p = ParticleConstants {
            inv_mt: Vec::with_capacity(n),
            inv_i: Vec::with_capacity(n),
            body: Vec::with_capacity(n),
            mass: Vec::with_capacity(n),
            wall: Vec::with_capacity(n),
        };
        for i in 0..n {
            let r = state.radius[i];
            let v = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
            let m = self.density_of(state, i) * v;
            p.mass.push(m);
            let fixed = state.fixed[i];
            p.inv_mt.push(if fixed {
                0.0
            } else {
                1.0 / (m + cm * self.rho_f * v)
            });
            p.inv_i
                .push(if fixed { 0.0 } else { 1.0 / (0.4 * m * r * r) });
            let mut body = if buoyant {
                (m - self.rho_f * v) * self.g
            } else {
                m * self.g
            };
            if accel != DVec3::ZERO {
                body += m * accel;
            }
            p.body.push(body);
            p.wall
                .push(PairCoeffs::new(r, m, moduli.0, moduli.1, material.alpha));
        }
        p
    }
}
