//! Time stepping: force evaluation (contacts, wall, fluid, body forces) and
//! the two integrators.
//!
//! Each step runs the same named stages, each timed ([`Stage`]):
//! neighbour list (check, wrap, rebuild), fluid (shielding factors and drag),
//! contacts (pair forces, then a per-particle gather with the wall and body
//! forces), integrate.
//!
//! **Determinism.** Pair forces are computed in parallel into a per-pair
//! buffer; each particle then sums its pairs in the canonical (i, j) order of
//! the list. No floating-point reduction depends on how rayon splits work,
//! so results are bit-identical for any thread count.
//!
//! **Tangential history.** Velocity Verlet: once per step the spring is
//! rotated into the current tangent plane, incremented by `v_t dt`, and reset
//! to the Coulomb cap if sliding. RK4: the spring is part of the ODE state,
//! `ds/dt = v_t`; stage 1 rotates the stored spring into the tangent plane and
//! applies the Coulomb reset; stages 2-4 use `s0 + c h v_t(previous stage)`
//! with the cap applied to the force only; the step ends with
//! `s = s0 + h/6 (v_t1 + 2 v_t2 + 2 v_t3 + v_t4)`.

use crate::config::{Config, IntegratorKind, WallKind};
use crate::engine::fluid::{FluidForcing, LogLawFlow};
use crate::engine::neighbor::{Geometry, NeighborList, NONE};
use crate::engine::state::State;
use crate::laws::contact::{rotate_into_plane, ContactModel, HertzMindlin, Material, PairCoeffs};
use crate::laws::fluid::shielding_factor;
use glam::DVec3;
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// The named stages of a step (plus outputs, timed by the driver).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Neighbor,
    Fluid,
    Contacts,
    Integrate,
    Output,
}

impl Stage {
    pub const ALL: [Stage; 5] = [
        Stage::Neighbor,
        Stage::Fluid,
        Stage::Contacts,
        Stage::Integrate,
        Stage::Output,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Stage::Neighbor => "neighbour list",
            Stage::Fluid => "fluid",
            Stage::Contacts => "contacts",
            Stage::Integrate => "integrate",
            Stage::Output => "outputs",
        }
    }
}

/// Wall-clock time spent per stage.
#[derive(Debug, Clone, Default)]
pub struct StageTimes {
    pub t: [Duration; 5],
}

impl StageTimes {
    pub fn add(&mut self, s: Stage, d: Duration) {
        self.t[s as usize] += d;
    }
    pub fn get(&self, s: Stage) -> Duration {
        self.t[s as usize]
    }
    pub fn total(&self) -> Duration {
        self.t.iter().sum()
    }
}

/// Per-step diagnostics.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepStats {
    /// Largest overlap, m.
    pub max_overlap: f64,
    /// Touching pairs (incl. wall).
    pub contacts: usize,
}

/// Constant per-particle properties derived from state + config.
#[derive(Debug, Clone, Default)]
struct Props {
    /// 1 / (m + c_m rho_f V), 1/kg (0 for fixed particles).
    inv_mt: Vec<f64>,
    /// 1 / I, 1/(kg m^2) (0 for fixed).
    inv_i: Vec<f64>,
    /// Body force (m - rho_f V) g, N.
    body: Vec<DVec3>,
    /// Mass, kg.
    mass: Vec<f64>,
    /// Wall contact coefficients.
    wall: Vec<PairCoeffs>,
}

#[derive(Clone, Copy)]
enum SpringMode {
    /// Verlet: s = rotate(s) + v_t dt, then Coulomb reset.
    Verlet(f64),
    /// RK4 stage 1: s = rotate(s), Coulomb reset; record v_t.
    Rk4First,
    /// RK4 later stage: s_stage = s0 + h v_t(prev); record v_t with weight w.
    Rk4Stage(f64, f64),
}

#[derive(Clone, Copy, Default)]
struct PairOut {
    f: DVec3,
    c: DVec3,
}

#[derive(Clone, Copy, Default)]
struct Rk4Hist {
    vt_prev: DVec3,
    vt_acc: DVec3,
}

/// The stepper: holds the models, the neighbour list and scratch buffers.
pub struct Stepper<C: ContactModel = HertzMindlin, F: FluidForcing = LogLawFlow> {
    pub contact: C,
    pub fluid: F,
    pub integrator: IntegratorKind,
    /// Time step, s.
    pub dt: f64,
    lx: f64,
    ly: f64,
    skin: f64,
    r_max: f64,
    wall: bool,
    shield_range: f64,
    /// Drag on (flow phase).
    pub drag_on: bool,
    /// Zero-velocity plane, m.
    pub z_zero: f64,
    /// Shielding on.
    pub shielding: bool,
    props: Props,
    material: Material,
    alpha: f64,
    /// Neighbour list (holds the pair springs while stepping).
    pub nl: NeighborList,
    out: Vec<PairOut>,
    rk_pairs: Vec<Rk4Hist>,
    rk_wall: Vec<Rk4Hist>,
    fluid_f: Vec<DVec3>,
    shield: Vec<f64>,
    x0: Vec<DVec3>,
    v0: Vec<DVec3>,
    w0: Vec<DVec3>,
    ax: Vec<DVec3>,
    av: Vec<DVec3>,
    aw: Vec<DVec3>,
    sf: Vec<DVec3>,
    st: Vec<DVec3>,
    /// Stage timings.
    pub times: StageTimes,
    /// Whether the list must be rebuilt before the next step.
    pub force_rebuild: bool,
}

impl Stepper<HertzMindlin, LogLawFlow> {
    /// The paper's models from a config.
    pub fn from_config(cfg: &Config, state: &State) -> Self {
        let contact = HertzMindlin {
            mu: cfg.particles.friction,
            no_attraction: cfg.contact.no_attraction,
        };
        let fluid = LogLawFlow::from_config(cfg);
        Stepper::new(cfg, state, contact, fluid)
    }
}

impl<C: ContactModel, F: FluidForcing> Stepper<C, F> {
    /// A stepper for `state` with the given models.
    pub fn new(cfg: &Config, state: &State, contact: C, fluid: F) -> Self {
        let material = Material {
            e: cfg.particles.youngs_modulus,
            nu: cfg.particles.poisson_ratio,
            mu: cfg.particles.friction,
            alpha: cfg.contact.damping_alpha,
        };
        let n = state.len();
        let mut s = Stepper {
            contact,
            fluid,
            integrator: cfg.time.integrator,
            dt: cfg.time.dt,
            lx: cfg.domain.lx,
            ly: cfg.domain.ly,
            skin: cfg.neighbor.skin_d50 * cfg.particles.size.d50,
            r_max: state.radius.iter().cloned().fold(0.0, f64::max),
            wall: cfg.domain.wall,
            shield_range: if cfg.flow.shielding {
                cfg.flow.shielding_range_d50 * cfg.particles.size.d50
            } else {
                0.0
            },
            drag_on: false,
            z_zero: 0.0,
            shielding: cfg.flow.shielding,
            props: Props::default(),
            material,
            alpha: cfg.contact.damping_alpha,
            nl: NeighborList::default(),
            out: Vec::new(),
            rk_pairs: Vec::new(),
            rk_wall: vec![Rk4Hist::default(); n],
            fluid_f: vec![DVec3::ZERO; n],
            shield: vec![1.0; n],
            x0: vec![DVec3::ZERO; n],
            v0: vec![DVec3::ZERO; n],
            w0: vec![DVec3::ZERO; n],
            ax: vec![DVec3::ZERO; n],
            av: vec![DVec3::ZERO; n],
            aw: vec![DVec3::ZERO; n],
            sf: vec![DVec3::ZERO; n],
            st: vec![DVec3::ZERO; n],
            times: StageTimes::default(),
            force_rebuild: true,
        };
        s.set_properties(cfg, state);
        s
    }

    /// Recompute per-particle properties (call when `fixed` changes).
    pub fn set_properties(&mut self, cfg: &Config, state: &State) {
        let g = DVec3::from_array(cfg.domain.gravity);
        let rho_s = cfg.particles.density;
        let rho_f = cfg.flow.density;
        let submerged = cfg.flow.enabled;
        let buoy = submerged && cfg.flow.buoyancy;
        let cm = if submerged && cfg.flow.added_mass {
            cfg.flow.added_mass_coefficient
        } else {
            0.0
        };
        let (ew, gw) = self
            .material
            .wall_moduli(cfg.contact.wall == WallKind::Rigid);
        let n = state.len();
        let p = &mut self.props;
        p.inv_mt.clear();
        p.inv_i.clear();
        p.body.clear();
        p.mass.clear();
        p.wall.clear();
        for i in 0..n {
            let r = state.radius[i];
            let v = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
            let m = rho_s * v;
            p.mass.push(m);
            let fixed = state.fixed[i];
            p.inv_mt.push(if fixed {
                0.0
            } else {
                1.0 / (m + cm * rho_f * v)
            });
            p.inv_i
                .push(if fixed { 0.0 } else { 1.0 / (0.4 * m * r * r) });
            p.body.push(if buoy { (m - rho_f * v) * g } else { m * g });
            p.wall.push(PairCoeffs::new(r, m, ew, gw, self.alpha));
        }
        self.r_max = state.radius.iter().cloned().fold(0.0, f64::max);
        self.force_rebuild = true;
    }

    /// Mass of particle i, kg.
    pub fn mass(&self, i: usize) -> f64 {
        self.props.mass[i]
    }

    /// Coefficients of a particle pair (eq. A1, A2).
    pub fn pair_coeffs(&self, state: &State, i: usize, j: usize) -> PairCoeffs {
        let (ri, rj) = (state.radius[i], state.radius[j]);
        let (mi, mj) = (self.props.mass[i], self.props.mass[j]);
        PairCoeffs::new(
            ri * rj / (ri + rj),
            mi * mj / (mi + mj),
            self.material.e_eff_pair(),
            self.material.g_eff_pair(),
            self.alpha,
        )
    }

    /// Rebuild the neighbour list if needed (wrapping positions first).
    /// Returns true when it rebuilt.
    pub fn maybe_rebuild(&mut self, state: &mut State) -> bool {
        let t0 = Instant::now();
        let need = self.force_rebuild || self.nl.needs_rebuild(&state.pos, self.skin);
        if need {
            let (lx, ly) = (self.lx, self.ly);
            for (p, im) in state.pos.iter_mut().zip(state.image.iter_mut()) {
                if p.x < 0.0 {
                    p.x += lx;
                    im[0] -= 1;
                } else if p.x >= lx {
                    p.x -= lx;
                    im[0] += 1;
                }
                if p.y < 0.0 {
                    p.y += ly;
                    im[1] -= 1;
                } else if p.y >= ly {
                    p.y -= ly;
                    im[1] += 1;
                }
                // guard against rounding putting x exactly at lx
                if p.x >= lx {
                    p.x = 0.0;
                    im[0] += 1;
                }
                if p.y >= ly {
                    p.y = 0.0;
                    im[1] += 1;
                }
            }
            let geo = Geometry {
                lx,
                ly,
                skin: self.skin,
                r_max: self.r_max,
                shield_range: self.shield_range,
            };
            let (e_eff, g_eff, alpha) = (
                self.material.e_eff_pair(),
                self.material.g_eff_pair(),
                self.alpha,
            );
            let radius = &state.radius;
            let mass = &self.props.mass;
            let coeffs = move |i: usize, j: usize| {
                let (ri, rj) = (radius[i], radius[j]);
                let (mi, mj) = (mass[i], mass[j]);
                PairCoeffs::new(
                    ri * rj / (ri + rj),
                    mi * mj / (mi + mj),
                    e_eff,
                    g_eff,
                    alpha,
                )
            };
            self.nl
                .rebuild(&state.pos, &state.radius, &state.fixed, &geo, &coeffs);
            self.out.resize(self.nl.pairs.len(), PairOut::default());
            self.rk_pairs
                .resize(self.nl.pairs.len(), Rk4Hist::default());
            self.force_rebuild = false;
        }
        self.times.add(Stage::Neighbor, t0.elapsed());
        need
    }

    /// Load springs from the state into the list (after a rebuild).
    pub fn import_springs(&mut self, state: &State) {
        self.nl.set_springs(&state.springs);
    }

    /// Copy springs from the list into the state (for a checkpoint).
    pub fn export_springs(&self, state: &mut State) {
        state.springs = self.nl.springs();
    }

    /// Evaluate forces at the current state without advancing the springs
    /// (fills `state.force`/`state.torque`; used at the start of a phase).
    pub fn init_forces(&mut self, state: &mut State) -> StepStats {
        self.maybe_rebuild(state);
        let mut f = std::mem::take(&mut state.force);
        let mut t = std::mem::take(&mut state.torque);
        let (pos, vel, om) = (
            std::mem::take(&mut state.pos),
            std::mem::take(&mut state.vel),
            std::mem::take(&mut state.omega),
        );
        let stats = self.eval(
            &pos,
            &vel,
            &om,
            &state.radius,
            &state.fixed,
            &mut state.wall_springs,
            SpringMode::Verlet(0.0),
            &mut f,
            &mut t,
        );
        state.pos = pos;
        state.vel = vel;
        state.omega = om;
        state.force = f;
        state.torque = t;
        stats
    }

    /// Advance one time step.
    pub fn step(&mut self, state: &mut State) -> StepStats {
        let stats = match self.integrator {
            IntegratorKind::Verlet => self.step_verlet(state),
            IntegratorKind::Rk4 => self.step_rk4(state),
        };
        state.step += 1;
        state.phase_step += 1;
        stats
    }

    /// Velocity Verlet half kick of every free particle, `v += dt/2 F/m'`,
    /// `omega += dt/2 T/I` with the state's force and torque, followed (if
    /// `drift`) by the drift `x += dt v`.
    fn half_kick(&mut self, state: &mut State, drift: bool) {
        let t0 = Instant::now();
        let (inv_mt, inv_i) = (&self.props.inv_mt, &self.props.inv_i);
        let (dt, hdt) = (self.dt, 0.5 * self.dt);
        state
            .pos
            .par_iter_mut()
            .zip(state.vel.par_iter_mut())
            .zip(state.omega.par_iter_mut())
            .zip(state.force.par_iter())
            .zip(state.torque.par_iter())
            .enumerate()
            .with_min_len(512)
            .for_each(|(k, ((((p, v), w), f), t))| {
                if inv_mt[k] == 0.0 {
                    return;
                }
                *v += hdt * inv_mt[k] * *f;
                *w += hdt * inv_i[k] * *t;
                if drift {
                    *p += dt * *v;
                }
            });
        self.times.add(Stage::Integrate, t0.elapsed());
    }

    fn step_verlet(&mut self, state: &mut State) -> StepStats {
        let dt = self.dt;
        self.half_kick(state, true);
        self.maybe_rebuild(state);
        let mut f = std::mem::take(&mut state.force);
        let mut t = std::mem::take(&mut state.torque);
        let stats = self.eval(
            &state.pos,
            &state.vel,
            &state.omega,
            &state.radius,
            &state.fixed,
            &mut state.wall_springs,
            SpringMode::Verlet(dt),
            &mut f,
            &mut t,
        );
        state.force = f;
        state.torque = t;
        self.half_kick(state, false);
        stats
    }

    fn step_rk4(&mut self, state: &mut State) -> StepStats {
        let h = self.dt;
        self.maybe_rebuild(state);
        let t0 = Instant::now();
        self.x0.copy_from_slice(&state.pos);
        self.v0.copy_from_slice(&state.vel);
        self.w0.copy_from_slice(&state.omega);
        self.times.add(Stage::Integrate, t0.elapsed());
        let mut stats = StepStats::default();
        // (spring mode, weight of this stage's derivative, offset of the next stage)
        let stages = [
            (SpringMode::Rk4First, 1.0, 0.5 * h),
            (SpringMode::Rk4Stage(0.5 * h, 2.0), 2.0, 0.5 * h),
            (SpringMode::Rk4Stage(0.5 * h, 2.0), 2.0, h),
            (SpringMode::Rk4Stage(h, 1.0), 1.0, 0.0),
        ];
        let mut sf = std::mem::take(&mut self.sf);
        let mut st = std::mem::take(&mut self.st);
        for (s, &(mode, w, next)) in stages.iter().enumerate() {
            let st_s = self.eval(
                &state.pos,
                &state.vel,
                &state.omega,
                &state.radius,
                &state.fixed,
                &mut state.wall_springs,
                mode,
                &mut sf,
                &mut st,
            );
            if s == 0 {
                stats = st_s;
                // the force at the start of the step is the state's force
                state.force.copy_from_slice(&sf);
                state.torque.copy_from_slice(&st);
            } else {
                stats.max_overlap = stats.max_overlap.max(st_s.max_overlap);
            }
            let t0 = Instant::now();
            let (inv_mt, inv_i) = (&self.props.inv_mt, &self.props.inv_i);
            let (x0, v0, w0) = (&self.x0, &self.v0, &self.w0);
            let first = s == 0;
            let last = s == 3;
            state
                .pos
                .par_iter_mut()
                .zip(state.vel.par_iter_mut())
                .zip(state.omega.par_iter_mut())
                .zip(self.ax.par_iter_mut())
                .zip(self.av.par_iter_mut())
                .zip(self.aw.par_iter_mut())
                .enumerate()
                .with_min_len(512)
                .for_each(|(k, (((((p, v), om), ax), av), aw))| {
                    if inv_mt[k] == 0.0 {
                        return;
                    }
                    let a = inv_mt[k] * sf[k];
                    let al = inv_i[k] * st[k];
                    if first {
                        *ax = w * *v;
                        *av = w * a;
                        *aw = w * al;
                    } else {
                        *ax += w * *v;
                        *av += w * a;
                        *aw += w * al;
                    }
                    if last {
                        *p = x0[k] + (h / 6.0) * *ax;
                        *v = v0[k] + (h / 6.0) * *av;
                        *om = w0[k] + (h / 6.0) * *aw;
                    } else {
                        *p = x0[k] + next * *v;
                        *v = v0[k] + next * a;
                        *om = w0[k] + next * al;
                    }
                });
            self.times.add(Stage::Integrate, t0.elapsed());
        }
        self.sf = sf;
        self.st = st;
        // springs: s = s0 + h/6 sum(w v_t)
        let t0 = Instant::now();
        self.nl
            .pairs
            .par_iter_mut()
            .zip(self.rk_pairs.par_iter())
            .with_min_len(2048)
            .for_each(|(p, r)| {
                if r.vt_acc != DVec3::ZERO || p.spring != DVec3::ZERO {
                    p.spring += (h / 6.0) * r.vt_acc;
                }
            });
        for (s, r) in state.wall_springs.iter_mut().zip(self.rk_wall.iter()) {
            if r.vt_acc != DVec3::ZERO || *s != DVec3::ZERO {
                *s += (h / 6.0) * r.vt_acc;
            }
        }
        self.times.add(Stage::Integrate, t0.elapsed());
        stats
    }

    /// Evaluate all forces and torques at (pos, vel, omega).
    #[allow(clippy::too_many_arguments)]
    fn eval(
        &mut self,
        pos: &[DVec3],
        vel: &[DVec3],
        omega: &[DVec3],
        radius: &[f64],
        fixed: &[bool],
        wall_springs: &mut [DVec3],
        mode: SpringMode,
        force: &mut [DVec3],
        torque: &mut [DVec3],
    ) -> StepStats {
        // --- fluid: shielding factors and drag
        let t0 = Instant::now();
        if self.drag_on {
            let fluid = &self.fluid;
            let ups = &self.nl.upstream;
            let z_zero = self.z_zero;
            let shielding = self.shielding && !ups.is_empty();
            self.fluid_f
                .par_iter_mut()
                .zip(self.shield.par_iter_mut())
                .enumerate()
                .with_min_len(256)
                .for_each(|(k, (ff, sh))| {
                    if fixed[k] {
                        *ff = DVec3::ZERO;
                        return;
                    }
                    let mut s = 1.0;
                    if shielding {
                        let (j, shift) = ups[k];
                        if j != NONE {
                            let j = j as usize;
                            let pj = pos[j] + shift;
                            let l_d = pos[k].x - pj.x;
                            let h_p = (pj.z + radius[j]) - (pos[k].z + radius[k]);
                            s = shielding_factor(l_d, h_p);
                        }
                    }
                    *sh = s;
                    *ff = fluid.force(pos[k], vel[k], 2.0 * radius[k], s, z_zero);
                });
        }
        self.times.add(Stage::Fluid, t0.elapsed());

        // --- contacts: pair forces into the per-pair buffer
        let t0 = Instant::now();
        let contact = &self.contact;
        let (npairs_touch, max_pair) = {
            let kernel = |p: &mut crate::engine::neighbor::Pair,
                          o: &mut PairOut,
                          r: Option<&mut Rk4Hist>|
             -> (usize, f64) {
                let (i, j) = (p.i as usize, p.j as usize);
                let d = pos[i] - (pos[j] + p.shift);
                let (ri, rj) = (radius[i], radius[j]);
                let rs = ri + rj;
                let r2 = d.length_squared();
                if r2 >= rs * rs {
                    if let SpringMode::Verlet(_) | SpringMode::Rk4First = mode {
                        p.spring = DVec3::ZERO;
                    }
                    if let Some(r) = r {
                        r.vt_prev = DVec3::ZERO;
                        if let SpringMode::Rk4First = mode {
                            r.vt_acc = DVec3::ZERO;
                        }
                    }
                    *o = PairOut::default();
                    return (0, 0.0);
                }
                let dist = r2.sqrt();
                let n = d * (1.0 / dist);
                let delta = rs - dist;
                let v_rel = vel[i] - vel[j] - (ri * omega[i] + rj * omega[j]).cross(n);
                let vn = v_rel.dot(n);
                let vt = v_rel - vn * n;
                let s_in = match mode {
                    SpringMode::Verlet(dt) => rotate_into_plane(p.spring, n) + dt * vt,
                    SpringMode::Rk4First => rotate_into_plane(p.spring, n),
                    SpringMode::Rk4Stage(hh, _) => {
                        let prev = r.as_ref().map(|r| r.vt_prev).unwrap_or_default();
                        rotate_into_plane(p.spring + hh * prev, n)
                    }
                };
                let cf = contact.force(&p.coeffs, delta, n, vn, vt, s_in);
                match mode {
                    SpringMode::Verlet(_) | SpringMode::Rk4First => p.spring = cf.spring,
                    SpringMode::Rk4Stage(..) => {}
                }
                if let Some(r) = r {
                    match mode {
                        SpringMode::Rk4First => {
                            r.vt_prev = vt;
                            r.vt_acc = vt;
                        }
                        SpringMode::Rk4Stage(_, w) => {
                            r.vt_prev = vt;
                            r.vt_acc += w * vt;
                        }
                        SpringMode::Verlet(_) => {}
                    }
                }
                o.f = cf.force;
                o.c = cf.ft.cross(n);
                (1, delta)
            };
            let red = |a: (usize, f64), b: (usize, f64)| (a.0 + b.0, a.1.max(b.1));
            match mode {
                SpringMode::Verlet(_) => self
                    .nl
                    .pairs
                    .par_iter_mut()
                    .zip(self.out.par_iter_mut())
                    .with_min_len(1024)
                    .map(|(p, o)| kernel(p, o, None))
                    .reduce(|| (0, 0.0), red),
                _ => self
                    .nl
                    .pairs
                    .par_iter_mut()
                    .zip(self.out.par_iter_mut())
                    .zip(self.rk_pairs.par_iter_mut())
                    .with_min_len(1024)
                    .map(|((p, o), r)| kernel(p, o, Some(r)))
                    .reduce(|| (0, 0.0), red),
            }
        };

        // --- gather per particle: pairs (canonical order), wall, fluid, body
        let nl = &self.nl;
        let out = &self.out;
        let props = &self.props;
        let fluid_f = &self.fluid_f;
        let drag_on = self.drag_on;
        let wall = self.wall;
        let (wall_touch, max_wall) = force
            .par_iter_mut()
            .zip(torque.par_iter_mut())
            .zip(wall_springs.par_iter_mut())
            .zip(self.rk_wall.par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .map(|(k, (((f, t), ws), rw))| {
                if fixed[k] {
                    *f = DVec3::ZERO;
                    *t = DVec3::ZERO;
                    return (0usize, 0.0f64);
                }
                let mut fs = props.body[k];
                let mut cs = DVec3::ZERO;
                for o in &out[nl.own_start[k] as usize..nl.own_start[k + 1] as usize] {
                    fs += o.f;
                    cs += o.c;
                }
                for &pidx in &nl.rev[nl.rev_start[k] as usize..nl.rev_start[k + 1] as usize] {
                    let o = &out[pidx as usize];
                    fs -= o.f;
                    cs += o.c;
                }
                let r = radius[k];
                let mut tq = r * cs;
                let mut touch = (0usize, 0.0f64);
                if wall {
                    let delta = r - pos[k].z;
                    if delta > 0.0 {
                        let n = DVec3::Z;
                        let v_rel = vel[k] - (r * omega[k]).cross(n);
                        let vn = v_rel.z;
                        let vt = DVec3::new(v_rel.x, v_rel.y, 0.0);
                        let s_in = match mode {
                            SpringMode::Verlet(dt) => rotate_into_plane(*ws, n) + dt * vt,
                            SpringMode::Rk4First => rotate_into_plane(*ws, n),
                            SpringMode::Rk4Stage(hh, _) => {
                                rotate_into_plane(*ws + hh * rw.vt_prev, n)
                            }
                        };
                        let cf = contact.force(&props.wall[k], delta, n, vn, vt, s_in);
                        match mode {
                            SpringMode::Verlet(_) => *ws = cf.spring,
                            SpringMode::Rk4First => {
                                *ws = cf.spring;
                                rw.vt_prev = vt;
                                rw.vt_acc = vt;
                            }
                            SpringMode::Rk4Stage(_, w) => {
                                rw.vt_prev = vt;
                                rw.vt_acc += w * vt;
                            }
                        }
                        fs += cf.force;
                        tq += r * cf.ft.cross(n);
                        touch = (1, delta);
                    } else {
                        match mode {
                            SpringMode::Verlet(_) => *ws = DVec3::ZERO,
                            SpringMode::Rk4First => {
                                *ws = DVec3::ZERO;
                                rw.vt_prev = DVec3::ZERO;
                                rw.vt_acc = DVec3::ZERO;
                            }
                            SpringMode::Rk4Stage(..) => rw.vt_prev = DVec3::ZERO,
                        }
                    }
                }
                if drag_on {
                    fs += fluid_f[k];
                }
                *f = fs;
                *t = tq;
                touch
            })
            .reduce(|| (0, 0.0), |a, b| (a.0 + b.0, a.1.max(b.1)));
        self.times.add(Stage::Contacts, t0.elapsed());
        StepStats {
            max_overlap: max_pair.max(max_wall),
            contacts: npairs_touch + wall_touch,
        }
    }

    /// Shielding factor of each particle at the last force evaluation.
    pub fn shielding_factors(&self) -> &[f64] {
        &self.shield
    }

    /// Find the pair (or wall contact) with the largest overlap, for diagnostics.
    pub fn worst_overlap(&self, state: &State) -> (usize, Option<usize>, f64) {
        let mut best = (0, None, f64::NEG_INFINITY);
        for p in &self.nl.pairs {
            let (i, j) = (p.i as usize, p.j as usize);
            let d = (state.pos[i] - (state.pos[j] + p.shift)).length();
            let ov = state.radius[i] + state.radius[j] - d;
            if ov > best.2 {
                best = (i, Some(j), ov);
            }
        }
        if self.wall {
            for i in 0..state.len() {
                let ov = state.radius[i] - state.pos[i].z;
                if ov > best.2 {
                    best = (i, None, ov);
                }
            }
        }
        best
    }
}
