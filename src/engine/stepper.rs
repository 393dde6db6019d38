//! The stepper: the integrators over the force evaluation of
//! [`forces`](crate::engine::forces), and the neighbour-list upkeep.
//!
//! A step runs the named stages of [`Stage`], each timed: neighbour list
//! (check, wrap, rebuild, re-key the contact history), fluid (shielding
//! factors and drag), contacts (pair forces, then the per-particle gather
//! with the wall and body forces), integrate.
//!
//! The stepper holds no state of the simulation: the models, constants
//! derived from the state and the config, the neighbour list and scratch
//! buffers. Everything that evolves is in [`State`].
//!
//! **Tangential history.** Velocity Verlet: once per step the spring is
//! rotated into the current tangent plane, incremented by `v_t dt`, and reset
//! to the Coulomb cap if sliding. RK4: the spring is part of the ODE state,
//! `ds/dt = v_t`; stage 1 rotates the stored spring into the tangent plane and
//! applies the Coulomb reset; stages 2-4 use `s0 + c h v_t(previous stage)`
//! with the cap applied to the force only; the step ends with
//! `s = s0 + h/6 (v_t1 + 2 v_t2 + 2 v_t3 + v_t4)`.

use crate::config::{Config, IntegratorKind};
use crate::engine::fluid::{FluidForcing, LogLawFlow};
use crate::engine::forces::{half_kick, select, Motion, PairOut, Rk4Hist, SpringMode};
use crate::engine::forcing::{Forcing, ParticleConstants};
use crate::engine::kernel::{KernelPath, P4};
use crate::engine::neighbor::{self, Geometry, NeighborList};
pub use crate::engine::stage::{Stage, StageTimes, StepStats};
use crate::engine::state::State;
use crate::laws::contact::{ContactModel, Epsd, HertzMindlin, Material, PairCoeffs};
use crate::laws::fluid::{normal_pair, ou_step, turbulence_intensity};
use glam::DVec3;
use rayon::prelude::*;
use std::time::Instant;

/// The stepper: the models, constants derived from the state and config,
/// the neighbour list and scratch buffers. It can be dropped and rebuilt
/// from a [`State`] and a [`Config`] at any step.
pub struct Stepper<C: ContactModel = HertzMindlin, F: FluidForcing = LogLawFlow> {
    /// The contact law.
    pub contact: C,
    /// The forcing terms (gravity, buoyancy, added mass, drag).
    pub forcing: Forcing<F>,
    pub(crate) integrator: IntegratorKind,
    /// Time step, s (`time.dt`).
    dt: f64,
    lx: f64,
    ly: f64,
    skin: f64,
    r_max: f64,
    pub(crate) wall: bool,
    shield_range: f64,
    /// The drag term, with shielding (`Some(true)`) or without.
    pub(crate) drag: Option<bool>,
    pub(crate) props: ParticleConstants,
    material: Material,
    wall_kind: crate::config::WallKind,
    /// Neighbour list.
    pub nl: NeighborList,
    /// The pair kernel's outputs (force on i and lever of each touching
    /// pair), N; entry 0 stays zero, the output of every pair apart.
    pub(crate) out: Vec<PairOut>,
    /// Where pair k's output is in `out` (0 while it does not touch).
    pub(crate) slot: Vec<u32>,
    /// Set after a Verlet evaluation on the AVX2 or AVX-512 path: every
    /// pair whose `slot` is 0 has a zero spring. Holds the list's build
    /// count and the springs' address and length at that evaluation, so
    /// that a rebuild, another state's springs or an RK4 stage (which sets
    /// it to `None`) end it; the next Verlet evaluation's pass 1 then
    /// clears only the springs of the pairs that touched at the last one
    /// and no longer do (`kernel::Chunk::prev_slots`).
    pub(crate) zero_apart: Option<(u64, usize, usize)>,
    /// Set after an RK4 stage's evaluation (on any path): every pair whose
    /// `slot` is 0 has a zero previous tangential velocity in `rk_pairs`.
    /// Holds the list's build count and length then, so that a rebuild or
    /// a Verlet evaluation (which sets it to `None`) end it; a later
    /// stage's AVX2 pass 1 then clears only those of the pairs that
    /// touched at the last stage and no longer do (`kernel::Chunk::prev_slots`).
    pub(crate) rk_apart: Option<(u64, usize)>,
    /// The grains' state as 32-byte records, copied at each force
    /// evaluation for the AVX2 path (`kernel::Packed`).
    pub(crate) packed: crate::engine::kernel::Packed,
    pub(crate) rk_pairs: Vec<Rk4Hist>,
    pub(crate) rk_wall: Vec<Rk4Hist>,
    pub(crate) fluid_f: Vec<DVec3>,
    pub(crate) shield: Vec<f64>,
    x0: Vec<DVec3>,
    v0: Vec<DVec3>,
    w0: Vec<DVec3>,
    ax: Vec<DVec3>,
    av: Vec<DVec3>,
    aw: Vec<DVec3>,
    sf: Vec<DVec3>,
    st: Vec<DVec3>,
    /// Which pair kernel runs (the vectorised one for the paper's law,
    /// chosen from the CPU's features; every path gives the same bits).
    pub kernel: KernelPath,
    /// Stage timings.
    pub times: StageTimes,
    /// Whether the list must be rebuilt before the next step.
    pub force_rebuild: bool,
    /// Turbulent fluctuations (`flow.turbulence`), if on.
    pub(crate) turbulence: Option<Turbulence>,
    /// Rolling resistance (`contact.rolling_friction` > 0), if on.
    pub(crate) rolling: Option<Epsd>,
    /// Rolling torque on i of each pair, N m (empty without rolling).
    pub(crate) roll_out: Vec<DVec3>,
    /// Stand-in for the wall's rolling springs when rolling is off.
    pub(crate) no_rolling: Vec<DVec3>,
}

/// The constants of the Ornstein-Uhlenbeck fluctuations.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Turbulence {
    /// Flow depth in the intensities, m.
    pub depth: f64,
    /// Shear velocity, m/s.
    pub u_tau: f64,
    /// Memory per step `exp(-dt / T_L)`.
    pub a: f64,
    /// Key of the counter-based normal deviates (from the run's seed).
    pub key: u64,
}

impl Turbulence {
    /// Advance every free grain's fluctuation `u` by one step at centre
    /// heights `z` (m) above ... the zero plane `z_zero` (m): for grain i the
    /// deviates are those of counter `(step n + i)`, so the numbers depend on
    /// the grain and the step only (any thread count, any resume point).
    pub(crate) fn advance(
        &self,
        u: &mut [DVec3],
        pos: &[DVec3],
        fixed: &[bool],
        id: &[u32],
        z_zero: f64,
        step: u64,
    ) {
        let n = u.len() as u64;
        u.par_iter_mut()
            .enumerate()
            .with_min_len(512)
            .for_each(|(i, ui)| {
                if fixed[i] {
                    *ui = DVec3::ZERO;
                    return;
                }
                let s = turbulence_intensity(pos[i].z - z_zero, self.depth);
                // the grain's id, not its slot: the same numbers after a re-sort
                let g = id.get(i).map_or(i as u64, |&p| p as u64);
                let c = 2 * (step.wrapping_mul(n).wrapping_add(g));
                let (x, y) = normal_pair(self.key, c);
                let (z, _) = normal_pair(self.key, c + 1);
                *ui = DVec3::new(
                    ou_step(ui.x, self.a, self.u_tau * s[0], x),
                    ou_step(ui.y, self.a, self.u_tau * s[1], y),
                    ou_step(ui.z, self.a, self.u_tau * s[2], z),
                );
            });
    }
}

/// The grains' material from a config.
pub fn material(cfg: &Config) -> Material {
    Material {
        e: cfg.particles.youngs_modulus,
        nu: cfg.particles.poisson_ratio,
        mu: cfg.particles.friction,
        alpha: cfg.contact.damping_alpha,
    }
}

impl Stepper<HertzMindlin, LogLawFlow> {
    /// The paper's models from a config.
    pub fn from_config(cfg: &Config, state: &State) -> Self {
        let contact = HertzMindlin::paper(cfg.particles.friction, cfg.contact.no_attraction);
        let forcing = Forcing::from_config(cfg, cfg.flow_length(&state.radius));
        Stepper::new(cfg, state, contact, forcing)
    }
}

impl<C: ContactModel, F: FluidForcing> Stepper<C, F> {
    /// A stepper for `state` with the given models.
    pub fn new(cfg: &Config, state: &State, contact: C, forcing: Forcing<F>) -> Self {
        let n = state.len();
        let drag = forcing.drag();
        let turbulence = forcing.turbulence().map(|(depth, t_l)| Turbulence {
            depth,
            u_tau: forcing.flow.u_tau(),
            a: libm::exp(-cfg.time.dt / t_l),
            key: cfg.seed ^ 0x7475_7262_756c_656e, // "turbulen"
        });
        let rolling = (cfg.contact.rolling_friction > 0.0).then_some(Epsd {
            mu_r: cfg.contact.rolling_friction,
            eta_r: cfg.contact.rolling_damping,
        });
        let mut s = Stepper {
            contact,
            forcing,
            integrator: cfg.time.integrator,
            dt: cfg.time.dt,
            lx: cfg.domain.lx,
            ly: cfg.domain.ly,
            skin: cfg.neighbor.skin_d50 * cfg.particles.size.d50,
            r_max: 0.0,
            wall: cfg.domain.wall,
            shield_range: if cfg.flow.shielding {
                cfg.flow.shielding_range_d50 * cfg.particles.size.d50
            } else {
                0.0
            },
            drag,
            props: ParticleConstants::default(),
            material: material(cfg),
            wall_kind: cfg.contact.wall,
            nl: NeighborList::default(),
            out: vec![PairOut::default()],
            slot: Vec::new(),
            zero_apart: None,
            rk_apart: None,
            packed: Default::default(),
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
            kernel: KernelPath::detect(),
            times: StageTimes::default(),
            force_rebuild: true,
            turbulence,
            rolling,
            roll_out: Vec::new(),
            no_rolling: Vec::new(),
        };
        s.set_properties(state);
        s
    }

    /// Recompute the per-particle constants (call when `fixed` changes).
    pub fn set_properties(&mut self, state: &State) {
        self.props = self
            .forcing
            .constants(state, &self.material, self.wall_kind);
        self.r_max = state.radius.iter().cloned().fold(0.0, f64::max);
        self.force_rebuild = true;
    }

    /// Re-sort the grains in slabs one cell thick (the order of
    /// `settle.order = "slabs"`) in the periodic box `lx` x `ly` (m), keeping
    /// their ids and contact history ([`State::resort`]); the neighbour list
    /// is rebuilt at the next step. A bed already in that order is left as
    /// it is. Returns whether the order changed. Its time counts as the
    /// neighbour-list stage's.
    pub fn resort(&mut self, state: &mut State, lx: f64, ly: f64) -> bool {
        let t0 = Instant::now();
        let cell = 2.0 * state.radius.iter().cloned().fold(0.0, f64::max);
        let order = crate::engine::neighbor::slab_order(&state.pos, cell, lx, ly);
        let changed = order.iter().enumerate().any(|(k, &o)| k != o);
        if changed {
            state.resort(&order);
            // the new slots' constants; the list (its count of builds kept)
            // is rebuilt from scratch at the next step (`force_rebuild`)
            self.set_properties(state);
        }
        self.times.add(Stage::Neighbor, t0.elapsed());
        changed
    }

    /// Time step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Mass of particle i, kg.
    pub fn mass(&self, i: usize) -> f64 {
        self.props.mass[i]
    }

    /// Coefficients of a particle pair (eq. A1, A2).
    pub fn pair_coeffs(&self, state: &State, i: usize, j: usize) -> PairCoeffs {
        PairCoeffs::pair(
            state.radius[i],
            state.radius[j],
            self.props.mass[i],
            self.props.mass[j],
            self.material.mix(&self.material),
            self.material.alpha,
        )
    }

    /// Rebuild the neighbour list if needed (wrapping positions first).
    /// Returns true when it rebuilt.
    pub fn maybe_rebuild(&mut self, state: &mut State) -> bool {
        self.rebuild_if(state, None)
    }

    /// `maybe_rebuild`, with `moved`, when given, saying whether some
    /// particle moved more than half the skin since the last build (as the
    /// Verlet drift finds while it moves them).
    fn rebuild_if(&mut self, state: &mut State, moved: Option<bool>) -> bool {
        let t0 = Instant::now();
        let need = self.force_rebuild
            || moved.unwrap_or_else(|| self.nl.needs_rebuild(&state.pos, self.skin));
        if need {
            // positions are wrapped below: the packed copy is stale
            self.packed.fresh = false;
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
            let (moduli, alpha) = (self.material.mix(&self.material), self.material.alpha);
            let radius = &state.radius;
            let mass = &self.props.mass;
            let coeffs = move |i: usize, j: usize| {
                PairCoeffs::pair(radius[i], radius[j], mass[i], mass[j], moduli, alpha)
            };
            self.nl
                .rebuild(&state.pos, &state.radius, &state.fixed, &geo, &coeffs);
            state
                .contacts
                .rekey(self.nl.pairs().iter().map(|p| (p.i, p.j)));
            self.out
                .resize(self.nl.pairs().len() + 1, PairOut::default());
            self.slot.resize(self.nl.pairs().len(), 0);
            self.rk_pairs
                .resize(self.nl.pairs().len(), Rk4Hist::default());
            if self.rolling.is_some() {
                self.roll_out.resize(self.nl.pairs().len(), DVec3::ZERO);
                state
                    .rolling
                    .rekey(self.nl.pairs().iter().map(|p| (p.i, p.j)));
            }
            self.force_rebuild = false;
        }
        self.times.add(Stage::Neighbor, t0.elapsed());
        need
    }

    /// Evaluate forces at the current state without advancing the springs
    /// (fills `state.force`/`state.torque`; used at the start of a phase).
    pub fn init_forces(&mut self, state: &mut State) -> StepStats {
        self.maybe_rebuild(state);
        self.eval_state(state, SpringMode::Verlet(0.0), None)
    }

    /// Forces of `state` into `state.force` and `state.torque`, then the
    /// half kick `kick = Some(dt/2)` with them (see `eval`).
    fn eval_state(&mut self, state: &mut State, mode: SpringMode, kick: Option<f64>) -> StepStats {
        let State {
            pos,
            vel,
            omega,
            radius,
            fixed,
            force,
            torque,
            contacts,
            rolling,
            flow,
            fluctuation,
            ..
        } = state;
        let m = Motion {
            pos,
            vel,
            omega,
            radius,
            fixed,
            fluctuation,
        };
        self.eval(m, contacts, rolling, *flow, mode, kick, force, torque)
    }

    /// Advance one time step.
    pub fn step(&mut self, state: &mut State) -> StepStats {
        if let (Some(t), true) = (self.turbulence, state.flow.drag_on) {
            let t0 = Instant::now();
            state.fluctuation.resize(state.len(), DVec3::ZERO);
            t.advance(
                &mut state.fluctuation,
                &state.pos,
                &state.fixed,
                &state.id,
                state.flow.z_zero,
                state.step,
            );
            self.times.add(Stage::Fluid, t0.elapsed());
        }
        let stats = match self.integrator {
            IntegratorKind::Verlet => self.step_verlet(state),
            IntegratorKind::Rk4 => self.step_rk4(state),
        };
        state.step += 1;
        state.phase_step += 1;
        stats
    }

    /// Velocity Verlet half kick of every free particle, `v += dt/2 F/m'`,
    /// `omega += dt/2 T/I` with the state's force and torque, followed by
    /// the drift `x += dt v` (the second half kick is the gather's: `eval`).
    /// In the same pass each particle's new position is copied for the
    /// pair kernel ([`kernel::Packed`]) and tested against the neighbour
    /// list's reference ([`NeighborList::needs_rebuild`]'s test): returns
    /// whether some particle moved more than half the skin since the last
    /// build.
    fn kick_drift(&mut self, state: &mut State) -> bool {
        let t0 = Instant::now();
        let (inv_mt, inv_i) = (&self.props.inv_mt, &self.props.inv_i);
        let (dt, hdt) = (self.dt, 0.5 * self.dt);
        let n = state.len();
        let (radius, ref_pos) = (&state.radius, &self.nl.ref_pos);
        let listed = ref_pos.len() == n;
        let lim = neighbor::rebuild_limit2(self.skin);
        let packed = &mut self.packed.pos;
        packed.resize(n, P4::default());
        let moved = state
            .pos
            .par_iter_mut()
            .zip(state.vel.par_iter_mut())
            .zip(state.omega.par_iter_mut())
            .zip(state.force.par_iter())
            .zip(state.torque.par_iter())
            .zip(packed.par_iter_mut())
            .enumerate()
            .with_min_len(512)
            .map(|(k, (((((p, v), w), f), t), pk))| {
                if inv_mt[k] != 0.0 {
                    half_kick(v, w, hdt, inv_mt[k], inv_i[k], *f, *t);
                    *p += dt * *v;
                }
                *pk = P4([p.x, p.y, p.z, radius[k]]);
                listed && neighbor::moved_past(*p, ref_pos[k], lim)
            })
            .reduce(|| !listed, |a, b| a | b);
        self.packed.fresh = true;
        self.times.add(Stage::Integrate, t0.elapsed());
        moved
    }

    /// Half kick and drift, forces, and the second half kick, done by the
    /// gather of the force evaluation as it finishes each grain (the
    /// Contacts stage's time includes it).
    fn step_verlet(&mut self, state: &mut State) -> StepStats {
        let moved = self.kick_drift(state);
        self.rebuild_if(state, Some(moved));
        self.eval_state(state, SpringMode::Verlet(self.dt), Some(0.5 * self.dt))
    }

    /// One RK4 stage's update: accumulate the stage derivative with weight
    /// `w` and move to the next stage's point (offset `next`), or, at the
    /// last stage, to the end of the step. The first stage also keeps the
    /// step-start state (`x0`, `v0`, `w0`; the force evaluation before it
    /// does not move the grains), in the same pass.
    fn rk4_update(&mut self, state: &mut State, s: usize, w: f64, next: f64) {
        let t0 = Instant::now();
        let h = self.dt;
        let (inv_mt, inv_i) = (&self.props.inv_mt, &self.props.inv_i);
        let (sf, st) = (&self.sf, &self.st);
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
            .zip(self.x0.par_iter_mut())
            .zip(self.v0.par_iter_mut())
            .zip(self.w0.par_iter_mut())
            .enumerate()
            .with_min_len(512)
            .for_each(|(k, ((((((((p, v), om), ax), av), aw), x0), v0), w0))| {
                if inv_mt[k] == 0.0 {
                    return;
                }
                if first {
                    (*x0, *v0, *w0) = (*p, *v, *om);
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
                    *p = *x0 + (h / 6.0) * *ax;
                    *v = *v0 + (h / 6.0) * *av;
                    *om = *w0 + (h / 6.0) * *aw;
                } else {
                    *p = *x0 + next * *v;
                    *v = *v0 + next * a;
                    *om = *w0 + next * al;
                }
            });
        self.times.add(Stage::Integrate, t0.elapsed());
    }

    fn step_rk4(&mut self, state: &mut State) -> StepStats {
        let h = self.dt;
        self.maybe_rebuild(state);
        let mut stats = StepStats::default();
        // (spring mode, weight of this stage's derivative, offset of the next stage)
        let stages = [
            (SpringMode::Rk4First, 1.0, 0.5 * h),
            (SpringMode::Rk4Stage(0.5 * h, 2.0), 2.0, 0.5 * h),
            (SpringMode::Rk4Stage(0.5 * h, 2.0), 2.0, h),
            (SpringMode::Rk4Stage(h, 1.0), 1.0, 0.0),
        ];
        for (s, &(mode, w, next)) in stages.iter().enumerate() {
            let mut sf = std::mem::take(&mut self.sf);
            let mut st = std::mem::take(&mut self.st);
            let m = Motion {
                pos: &state.pos,
                vel: &mut state.vel,
                omega: &mut state.omega,
                radius: &state.radius,
                fixed: &state.fixed,
                fluctuation: &state.fluctuation,
            };
            let st_s = self.eval(
                m,
                &mut state.contacts,
                &mut state.rolling,
                state.flow,
                mode,
                None,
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
            self.sf = sf;
            self.st = st;
            self.rk4_update(state, s, w, next);
        }
        // springs: s = s0 + h/6 sum(w v_t), where a spring or its sum is
        // nonzero (a zero spring keeps its bits), as a select: whether a
        // candidate pair touches is close to a coin toss
        let t0 = Instant::now();
        let advance = |p: &mut DVec3, r: &Rk4Hist| {
            let on = (r.vt_acc != DVec3::ZERO) | (*p != DVec3::ZERO);
            *p = select(on, *p + (h / 6.0) * r.vt_acc, *p);
        };
        state
            .contacts
            .springs
            .par_iter_mut()
            .zip(self.rk_pairs.par_iter())
            .with_min_len(2048)
            .for_each(|(p, r)| advance(p, r));
        for (s, r) in state.contacts.wall.iter_mut().zip(self.rk_wall.iter()) {
            advance(s, r);
        }
        self.times.add(Stage::Integrate, t0.elapsed());
        stats
    }

    /// Shielding factor of each particle at the last force evaluation.
    pub fn shielding_factors(&self) -> &[f64] {
        &self.shield
    }

    /// Find the pair (or wall contact) with the largest overlap, for diagnostics.
    pub fn worst_overlap(&self, state: &State) -> (usize, Option<usize>, f64) {
        let mut best = (0, None, f64::NEG_INFINITY);
        for p in self.nl.pairs() {
            let (i, j) = (p.i as usize, p.j as usize);
            let d = (state.pos[i] - (state.pos[j] + self.nl.shift(p))).length();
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

#[cfg(test)]
mod turbulence_tests {
    use super::Turbulence;
    use glam::DVec3;

    /// rms and lag-T_L autocorrelation of the sampled fluctuations of many
    /// grains at one height against the inputs: intensity (2.30, 1.63, 1.27)
    /// u_tau exp(-h/depth) and correlation exp(-1) at one integral time.
    #[test]
    fn sampled_fluctuations_have_the_nezu_nakagawa_rms_and_the_integral_time() {
        let (n, dt, t_l, u_tau, depth, h): (usize, f64, f64, f64, f64, f64) =
            (2000, 1e-4, 1e-2, 0.1, 0.14, 0.02);
        let lag = (t_l / dt) as usize; // 100 steps
        let t = Turbulence {
            depth,
            u_tau,
            a: (-dt / t_l).exp(),
            key: 42,
        };
        let pos = vec![DVec3::new(0.0, 0.0, h); n];
        let fixed = vec![false; n];
        let mut u = vec![DVec3::ZERO; n];
        let (spin, steps) = (5 * lag, 3000);
        let mut hist: Vec<Vec<DVec3>> = Vec::new();
        for s in 0..(spin + steps) as u64 {
            t.advance(&mut u, &pos, &fixed, &[], 0.0, s);
            if s as usize >= spin {
                hist.push(u.clone());
            }
        }
        let e = (-h / depth).exp();
        let want = [2.30 * e * u_tau, 1.63 * e * u_tau, 1.27 * e * u_tau];
        for (c, want) in want.into_iter().enumerate() {
            let comp = |v: &DVec3| v.to_array()[c];
            let m: f64 = hist.iter().flatten().map(comp).sum::<f64>() / (n * steps) as f64;
            let var: f64 =
                hist.iter().flatten().map(|v| comp(v).powi(2)).sum::<f64>() / (n * steps) as f64;
            let rms = var.sqrt();
            assert!(m.abs() < 0.02 * want, "component {c}: mean {m}");
            assert!(
                (rms / want - 1.0).abs() < 0.02,
                "component {c}: rms {rms}, want {want}"
            );
            let mut cov = 0.0;
            for k in 0..steps - lag {
                for (a, b) in hist[k].iter().zip(&hist[k + lag]) {
                    cov += comp(a) * comp(b);
                }
            }
            let rho = cov / ((steps - lag) * n) as f64 / var;
            assert!(
                (rho - (-1f64).exp()).abs() < 0.02,
                "component {c}: rho(T_L) = {rho}"
            );
        }
        // below the zero plane and for fixed grains: none
        let mut u = vec![DVec3::ONE; 2];
        t.advance(
            &mut u,
            &[DVec3::new(0.0, 0.0, -0.01), DVec3::ZERO],
            &[false, true],
            &[],
            0.0,
            0,
        );
        assert_eq!(u[1], DVec3::ZERO);
        assert!((u[0] - t.a * DVec3::ONE).length() < 1e-15);
    }
}
