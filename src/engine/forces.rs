//! Force assembly: the fluid stage (shielding factors and drag), the pair
//! kernel, the wall contact and the deterministic per-particle gather.
//!
//! Pair and wall contacts take one code path: each computes its own
//! geometry (normal, overlap, relative velocity at the contact point) and
//! then calls [`touching`] or [`separated`], which advance the contact's
//! spring the way the integrator asks ([`SpringMode`]) and evaluate the
//! contact law.
//!
//! **Determinism.** Pair forces are computed in parallel into an output
//! buffer, each touching pair's in a slot of its own and every pair apart
//! pointing at one slot of zeros (`Stepper::slot`); each particle then
//! sums, in this order, its body force, its pairs as i, its pairs as j
//! (both in the canonical (i, j) order of the list, a pair apart adding
//! zeros), its wall contact and its drag. No floating-point reduction
//! depends on how rayon splits the work.

use crate::engine::fluid::FluidForcing;
use crate::engine::kernel::{self, HmParams, KernelPath};
use crate::engine::neighbor::{Pair, NONE};
use crate::engine::stage::{Stage, StepStats};
use crate::engine::state::{ContactHistory, FlowState};
use crate::engine::stepper::Stepper;
use crate::laws::contact::{
    rotate_into_plane, ContactForce, ContactModel, Epsd, PairCoeffs, Rolling, RollingContact,
};
use crate::laws::fluid::shielding_factor;
use glam::DVec3;
use rayon::prelude::*;
use std::time::Instant;

/// How a force evaluation advances the tangential springs.
#[derive(Clone, Copy, Debug)]
pub(crate) enum SpringMode {
    /// Verlet: s = rotate(s) + v_t dt, then Coulomb reset.
    Verlet(f64),
    /// RK4 stage 1: s = rotate(s), Coulomb reset; record v_t.
    Rk4First,
    /// RK4 later stage: s_stage = s0 + h v_t(prev); record v_t with weight w.
    Rk4Stage(f64, f64),
}

/// Force on i (N) and the tangential force's lever (`F_t x n`, N, to be
/// scaled by each radius, m) of one touching pair: one slot of the pair
/// kernel's output buffer.
#[derive(Clone, Copy, Default)]
#[repr(C)]
pub(crate) struct PairOut {
    pub f: DVec3,
    pub c: DVec3,
}

/// RK4 bookkeeping of one contact: the previous stage's tangential velocity
/// and the weighted sum of the stages' tangential velocities.
#[derive(Clone, Copy, Default)]
pub(crate) struct Rk4Hist {
    pub vt_prev: DVec3,
    pub vt_acc: DVec3,
}

impl Rk4Hist {
    /// Record this stage's tangential velocity `vt` (m/s): stage 1 starts
    /// the weighted sum, later stages add to it with their weight; Verlet
    /// keeps no history.
    #[inline(always)]
    pub(crate) fn record(&mut self, mode: SpringMode, vt: DVec3) {
        match mode {
            SpringMode::Rk4First => {
                self.vt_prev = vt;
                self.vt_acc = vt;
            }
            SpringMode::Rk4Stage(_, w) => {
                self.vt_prev = vt;
                self.vt_acc += w * vt;
            }
            SpringMode::Verlet(_) => {}
        }
    }
}

/// Positions, velocities and properties a force evaluation reads.
pub(crate) struct Kinematics<'a> {
    pub pos: &'a [DVec3],
    pub vel: &'a [DVec3],
    pub omega: &'a [DVec3],
    pub radius: &'a [f64],
    pub fixed: &'a [bool],
    /// Fluctuating fluid velocities, m/s (empty without turbulence).
    pub fluctuation: &'a [DVec3],
}

/// The state a force evaluation reads, with the velocities writable for
/// the velocity-Verlet half kick that the gather can end with.
pub(crate) struct Motion<'a> {
    pub pos: &'a [DVec3],
    pub vel: &'a mut [DVec3],
    pub omega: &'a mut [DVec3],
    pub radius: &'a [f64],
    pub fixed: &'a [bool],
    /// Fluctuating fluid velocities, m/s (empty without turbulence).
    pub fluctuation: &'a [DVec3],
}

/// `a` where `on`, else `b`, component by component, as a bit mask rather
/// than a branch (for outcomes close to a coin toss); the bits of the one
/// picked, signed zeros included.
#[inline(always)]
pub(crate) fn select(on: bool, a: DVec3, b: DVec3) -> DVec3 {
    let m = 0u64.wrapping_sub(on as u64);
    let pick = |a: f64, b: f64| f64::from_bits((a.to_bits() & m) | (b.to_bits() & !m));
    DVec3::new(pick(a.x, b.x), pick(a.y, b.y), pick(a.z, b.z))
}

/// Velocity Verlet's half kick of one free grain, `v += dt/2 F/m'`,
/// `omega += dt/2 T/I` (`hdt` = dt/2 in s, `inv_mt` = 1/m' in 1/kg, `inv_i`
/// = 1/I in 1/(kg m^2)): the one formula of both half kicks, so that the
/// kick in the gather and `Stepper::kick_drift` perform the same operations.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn half_kick(
    v: &mut DVec3,
    w: &mut DVec3,
    hdt: f64,
    inv_mt: f64,
    inv_i: f64,
    f: DVec3,
    t: DVec3,
) {
    *v += hdt * inv_mt * f;
    *w += hdt * inv_i * t;
}

/// A touching contact: advance its spring as `mode` says, evaluate the
/// law for overlap `delta` (m), normal `n`, normal and tangential relative
/// velocities `vn` (m/s) and `vt` (m/s), and record the RK4 history.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn touching<C: ContactModel>(
    law: &C,
    c: &PairCoeffs,
    delta: f64,
    n: DVec3,
    vn: f64,
    vt: DVec3,
    spring: &mut DVec3,
    hist: Option<&mut Rk4Hist>,
    mode: SpringMode,
) -> ContactForce {
    let s_in = match mode {
        SpringMode::Verlet(dt) => rotate_into_plane(*spring, n) + dt * vt,
        SpringMode::Rk4First => rotate_into_plane(*spring, n),
        SpringMode::Rk4Stage(hh, _) => {
            let prev = hist.as_ref().map(|r| r.vt_prev).unwrap_or_default();
            rotate_into_plane(*spring + hh * prev, n)
        }
    };
    let cf = law.force(c, delta, n, vn, vt, s_in);
    match mode {
        SpringMode::Verlet(_) | SpringMode::Rk4First => *spring = cf.spring,
        SpringMode::Rk4Stage(..) => {}
    }
    if let Some(r) = hist {
        r.record(mode, vt);
    }
    cf
}

/// A contact that does not touch: the spring (and its RK4 history) end.
#[inline(always)]
pub(crate) fn separated(spring: &mut DVec3, hist: Option<&mut Rk4Hist>, mode: SpringMode) {
    if let SpringMode::Verlet(_) | SpringMode::Rk4First = mode {
        *spring = DVec3::ZERO;
    }
    if let Some(r) = hist {
        r.vt_prev = DVec3::ZERO;
        if let SpringMode::Rk4First = mode {
            r.vt_acc = DVec3::ZERO;
        }
    }
}

/// How far a force evaluation advances the rolling springs (s) for a step
/// of `dt`, and whether it stores them. Verlet: once per step. RK4: every
/// stage evaluates the spring advanced over the whole step from its
/// step-start value with that stage's angular velocity (so a rolling grain
/// stays at the cap in every stage), and the last stage (weight 1) stores
/// it: first order in the rolling spring, which only matters while it is
/// below the cap.
#[inline(always)]
fn rolling_increment(mode: SpringMode, dt: f64) -> (f64, bool) {
    match mode {
        SpringMode::Verlet(h) => (h, true),
        SpringMode::Rk4First => (dt, false),
        SpringMode::Rk4Stage(_, w) => (dt, w == 1.0),
    }
}

/// Equivalent rolling inertia (kg m^2) of a contact between the bodies
/// `(fixed, mass kg, radius m)`: `[sum 1/(I + m r^2)]^-1` over the free ones,
/// with `I = 2/5 m r^2`.
#[inline(always)]
fn rolling_inertia(bodies: &[(bool, f64, f64)]) -> f64 {
    let s: f64 = bodies
        .iter()
        .filter(|b| !b.0)
        .map(|&(_, m, r)| 1.0 / (1.4 * m * r * r))
        .sum();
    if s > 0.0 {
        1.0 / s
    } else {
        0.0
    }
}

/// The RK4 history of a contact, or none for Verlet.
#[inline(always)]
fn hist_for(mode: SpringMode, r: &mut Rk4Hist) -> Option<&mut Rk4Hist> {
    match mode {
        SpringMode::Verlet(_) => None,
        _ => Some(r),
    }
}

/// One candidate pair, whose j is shifted by `shift` (m) and whose law has
/// the coefficients `co`: its force into `o`; returns (touching, overlap).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn pair_kernel<C: ContactModel>(
    law: &C,
    k: &Kinematics,
    p: &Pair,
    shift: DVec3,
    co: &PairCoeffs,
    spring: &mut DVec3,
    o: &mut PairOut,
    r: Option<&mut Rk4Hist>,
    mode: SpringMode,
) -> (usize, f64) {
    let (i, j) = (p.i as usize, p.j as usize);
    let d = k.pos[i] - (k.pos[j] + shift);
    let (ri, rj) = (k.radius[i], k.radius[j]);
    let rs = ri + rj;
    let r2 = d.length_squared();
    // apart unless r2 < rs^2, so that a NaN distance counts as apart, as in
    // the vectorised kernel's test
    let touch = r2 < rs * rs;
    if !touch {
        separated(spring, r, mode);
        *o = PairOut::default();
        return (0, 0.0);
    }
    let dist = r2.sqrt();
    let n = d * (1.0 / dist);
    let delta = rs - dist;
    let v_rel = k.vel[i] - k.vel[j] - (ri * k.omega[i] + rj * k.omega[j]).cross(n);
    let vn = v_rel.dot(n);
    let vt = v_rel - vn * n;
    let cf = touching(law, co, delta, n, vn, vt, spring, r, mode);
    o.f = cf.force;
    o.c = cf.ft.cross(n);
    (1, delta)
}

impl<C: ContactModel, F: FluidForcing> Stepper<C, F> {
    /// Shielding factors and drag of every free particle (flow phase).
    fn fluid_stage(&mut self, k: &Kinematics, flow: FlowState) {
        let t0 = Instant::now();
        if flow.drag_on && self.drag.is_some() {
            let fluid = &self.forcing.flow;
            let ups = &self.nl.upstream;
            let z_zero = flow.z_zero;
            let shielding = self.drag == Some(true) && !ups.is_empty();
            self.fluid_f
                .par_iter_mut()
                .zip(self.shield.par_iter_mut())
                .enumerate()
                .with_min_len(256)
                .for_each(|(i, (ff, sh))| {
                    if k.fixed[i] {
                        *ff = DVec3::ZERO;
                        return;
                    }
                    let mut s = 1.0;
                    if shielding {
                        let (j, shift) = ups[i];
                        if j != NONE {
                            let j = j as usize;
                            let pj = k.pos[j] + shift;
                            let l_d = k.pos[i].x - pj.x;
                            let h_p = (pj.z + k.radius[j]) - (k.pos[i].z + k.radius[i]);
                            s = shielding_factor(l_d, h_p);
                        }
                    }
                    *sh = s;
                    let u_turb = k.fluctuation.get(i).copied().unwrap_or(DVec3::ZERO);
                    *ff = fluid.force(k.pos[i], k.vel[i], 2.0 * k.radius[i], s, z_zero, u_turb);
                });
        }
        self.times.add(Stage::Fluid, t0.elapsed());
    }

    /// Rolling-resistance torques of the touching pairs into `roll_out` (on
    /// i; j takes the opposite), from the normal force `F_n = f . n` of the
    /// pair buffer, advancing the rolling springs as [`rolling_increment`]
    /// says.
    fn rolling_stage(
        &mut self,
        k: &Kinematics,
        springs: &mut [DVec3],
        roll: Epsd,
        mode: SpringMode,
    ) {
        let (dt, store) = rolling_increment(mode, self.dt());
        let (out, mass, nl) = (&self.out, &self.props.mass, &self.nl);
        self.roll_out
            .par_iter_mut()
            .zip(springs.par_iter_mut())
            .zip(nl.pairs().par_iter().zip(nl.coeffs.par_iter()))
            .zip(self.slot.par_iter())
            .with_min_len(1024)
            .for_each(|(((m, sp), (p, co)), &slot)| {
                let (i, j) = (p.i as usize, p.j as usize);
                let d = k.pos[i] - (k.pos[j] + nl.shift(p));
                let (ri, rj) = (k.radius[i], k.radius[j]);
                let r2 = d.length_squared();
                if r2 >= (ri + rj) * (ri + rj) {
                    *m = DVec3::ZERO;
                    if store {
                        *sp = DVec3::ZERO;
                    }
                    return;
                }
                let dist = r2.sqrt();
                let n = d * (1.0 / dist);
                let w = k.omega[i] - k.omega[j];
                let c = RollingContact {
                    fn_mag: out[slot as usize].f.dot(n),
                    kn: 1.5 * co.kn * (ri + rj - dist).sqrt(),
                    r_r: ri * rj / (ri + rj),
                    i_r: rolling_inertia(&[(k.fixed[i], mass[i], ri), (k.fixed[j], mass[j], rj)]),
                    omega: w - w.dot(n) * n,
                    dt,
                };
                let (t, s_new) = roll.torque(*sp, n, &c);
                *m = t;
                if store {
                    *sp = s_new;
                }
            });
    }

    /// Pair forces into the output slots; returns (touching, largest overlap,
    /// largest slot written: the gather's bound check, made here in the same
    /// parallel loop instead of one of its own).
    fn pair_stage(
        &mut self,
        k: &Kinematics,
        springs: &mut [DVec3],
        mode: SpringMode,
    ) -> (usize, f64, u32) {
        type Tally = (usize, f64, u32);
        let red = |a: Tally, b: Tally| (a.0 + b.0, a.1.max(b.1), a.2.max(b.2));
        // whatever the path, the drift's copy serves this evaluation only
        let fresh = std::mem::replace(&mut self.packed.fresh, false);
        // every pair has its coefficients, spring, slot and output (the
        // zips below would stop at the shortest)
        let np = self.nl.pairs().len();
        assert!(
            self.nl.coeffs.len() == np
                && springs.len() == np
                && self.slot.len() == np
                && self.out.len() == np + 1
                && (matches!(mode, SpringMode::Verlet(_)) || self.rk_pairs.len() == np),
            "pair buffers out of step with the neighbour list"
        );
        // the springs of the pairs apart at the last evaluation are zero
        // (`Stepper::zero_apart`): a Verlet evaluation after a Verlet one
        // on the same list and springs
        let print = (self.nl.builds, springs.as_ptr() as usize, np);
        let verlet = matches!(mode, SpringMode::Verlet(_));
        // and the previous tangential velocities of the pairs apart at the
        // last RK4 stage (`Stepper::rk_apart`): a later stage after it
        let rk_print = (self.nl.builds, np);
        let prev_slots = match mode {
            SpringMode::Verlet(_) => self.zero_apart == Some(print),
            SpringMode::Rk4First => false,
            SpringMode::Rk4Stage(..) => self.rk_apart == Some(rk_print),
        };
        self.zero_apart = None;
        // every path clears the previous tangential velocity of every pair
        // apart at an RK4 stage and writes every pair's slot
        self.rk_apart = (!verlet).then_some(rk_print);
        if let (Some((mu, no_attraction)), true) =
            (self.contact.paper_law(), self.kernel != KernelPath::Scalar)
        {
            const CHUNK: usize = kernel::MAX_CHUNK;
            let (path, law) = (self.kernel, HmParams { mu, no_attraction });
            let images = &self.nl.images;
            let images4 = kernel::P4::images(images);
            let packed_path = matches!(path, KernelPath::Avx2 | KernelPath::Avx512);
            if packed_path {
                self.packed.fill_unless(fresh, k);
            }
            let packed = &self.packed;
            // out[0] is the slot of zeros; chunk c's outputs start at 1 + c CHUNK
            let all = self.nl.checked_pairs(k.pos.len());
            let chunks = self
                .nl
                .coeffs
                .par_chunks(CHUNK)
                .zip(springs.par_chunks_mut(CHUNK))
                .zip(self.out[1..].par_chunks_mut(CHUNK))
                .zip(self.slot.par_chunks_mut(CHUNK))
                .enumerate();
            let run = |ci: usize, coeffs, springs, out, slot: &mut [u32], hist| {
                let c = kernel::Chunk {
                    pairs: all.chunk(ci, CHUNK),
                    coeffs,
                    images,
                    packed,
                    images4: &images4,
                    springs,
                    out,
                    slot: &mut *slot,
                    base: (1 + ci * CHUNK) as u32,
                    prev_slots,
                    hist,
                };
                let (touching, overlap) = kernel::pairs_hertz_mindlin(path, law, k, c, mode);
                (touching, overlap, slot.iter().copied().max().unwrap_or(0))
            };
            let tally = match mode {
                SpringMode::Verlet(_) => chunks
                    .map(|(ci, (((pc, s), o), sl))| run(ci, pc, s, o, sl, &mut []))
                    .reduce(|| (0, 0.0, 0), red),
                _ => chunks
                    .zip(self.rk_pairs.par_chunks_mut(CHUNK))
                    .map(|((ci, (((pc, s), o), sl)), h)| run(ci, pc, s, o, sl, h))
                    .reduce(|| (0, 0.0, 0), red),
            };
            // (the 2-lane path's pass 1 clears every pair apart's spring)
            if verlet && packed_path {
                self.zero_apart = Some(print);
            }
            return tally;
        }
        // the scalar kernel: pair k's output in slot k + 1
        let (law, nl, k_) = (&self.contact, &self.nl, k);
        let pairs = nl
            .pairs()
            .par_iter()
            .zip(nl.coeffs.par_iter())
            .zip(springs.par_iter_mut())
            .zip(self.out[1..].par_iter_mut())
            .zip(self.slot.par_iter_mut())
            .enumerate();
        let slot_of = |k: usize, sl: &mut u32, r: (usize, f64)| {
            *sl = if r.0 == 1 { k as u32 + 1 } else { 0 };
            (r.0, r.1, *sl)
        };
        match mode {
            SpringMode::Verlet(_) => pairs
                .with_min_len(1024)
                .map(|(k, ((((p, co), s), o), sl))| {
                    let r = pair_kernel(law, k_, p, nl.shift(p), co, s, o, None, mode);
                    slot_of(k, sl, r)
                })
                .reduce(|| (0, 0.0, 0), red),
            _ => pairs
                .zip(self.rk_pairs.par_iter_mut())
                .with_min_len(1024)
                .map(|((k, ((((p, co), s), o), sl)), r)| {
                    let r = pair_kernel(law, k_, p, nl.shift(p), co, s, o, Some(r), mode);
                    slot_of(k, sl, r)
                })
                .reduce(|| (0, 0.0, 0), red),
        }
    }

    /// Evaluate all forces and torques at the state `m`, advancing the
    /// contact history as `mode` says. With `kick = Some(dt/2)` each free
    /// particle's gather ends with the velocity-Verlet half kick
    /// `v += dt/2 F/m'`, `omega += dt/2 T/I` (the operations of
    /// `Stepper::kick_drift`, so the same bits, in one pass over the grains
    /// fewer).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn eval(
        &mut self,
        m: Motion,
        contacts: &mut ContactHistory,
        rolling_history: &mut ContactHistory,
        flow: FlowState,
        mode: SpringMode,
        kick: Option<f64>,
        force: &mut [DVec3],
        torque: &mut [DVec3],
    ) -> StepStats {
        let Motion {
            pos,
            vel,
            omega,
            radius,
            fixed,
            fluctuation,
        } = m;
        let k = &Kinematics {
            pos,
            vel: &*vel,
            omega: &*omega,
            radius,
            fixed,
            fluctuation,
        };
        self.fluid_stage(k, flow);
        let t0 = Instant::now();
        let (npairs_touch, max_pair, max_slot) = self.pair_stage(k, &mut contacts.springs, mode);
        if let Some(roll) = self.rolling {
            self.rolling_stage(k, &mut rolling_history.springs, roll, mode);
        }
        let (roll_dt, roll_store) = rolling_increment(mode, self.dt());

        // gather per particle: body, pairs (canonical order), wall, drag
        let nl = &self.nl;
        let (out, slot): (&[PairOut], &[u32]) = (&self.out, &self.slot);
        // every slot inside the output buffer (the largest, found by the
        // pair stage over every slot), checked once so that the gather
        // reads the outputs without a check each
        assert!(max_slot < out.len() as u32);
        // SAFETY: every slot is < out.len() (the assertion above)
        let at = move |s: u32| unsafe { out.get_unchecked(s as usize) };
        // the pairs by their second grain: a permutation of the pair
        // indices (`NeighborList::rev`), as many as the slots
        let rev = nl.rev();
        assert!(rev.len() == slot.len());
        // SAFETY: every entry of `rev` is < rev.len() = slot.len()
        let slot_of = move |p: u32| unsafe { *slot.get_unchecked(p as usize) };
        let props = &self.props;
        let fluid_f = &self.fluid_f;
        let drag_on = flow.drag_on && self.drag.is_some();
        let wall = self.wall;
        let law = &self.contact;
        let rolling = self.rolling;
        let roll_out = &self.roll_out;
        // the wall's rolling springs: the state's when on, else a scratch
        // (so that one iterator serves both)
        let wall_rolling: &mut [DVec3] = if rolling.is_some() {
            rolling_history.wall.resize(force.len(), DVec3::ZERO);
            &mut rolling_history.wall
        } else {
            self.no_rolling.resize(force.len(), DVec3::ZERO);
            &mut self.no_rolling
        };
        let (inv_mt, inv_i) = (&props.inv_mt, &props.inv_i);
        let (wall_touch, max_wall) = force
            .par_iter_mut()
            .zip(torque.par_iter_mut())
            .zip(contacts.wall.par_iter_mut())
            .zip(self.rk_wall.par_iter_mut())
            .zip(wall_rolling.par_iter_mut())
            .zip(vel.par_iter_mut())
            .zip(omega.par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .map(|(i, ((((((f, t), ws), rw), sp), v), om))| {
                if fixed[i] {
                    *f = DVec3::ZERO;
                    *t = DVec3::ZERO;
                    return (0usize, 0.0f64);
                }
                let mut fs = props.body[i];
                let mut cs = DVec3::ZERO;
                for &s in &slot[nl.own_start[i] as usize..nl.own_start[i + 1] as usize] {
                    let o = at(s);
                    fs += o.f;
                    cs += o.c;
                }
                for &pidx in &rev[nl.rev_start[i] as usize..nl.rev_start[i + 1] as usize] {
                    let o = at(slot_of(pidx));
                    fs -= o.f;
                    cs += o.c;
                }
                let r = radius[i];
                let mut tq = r * cs;
                if rolling.is_some() {
                    for m in &roll_out[nl.own_start[i] as usize..nl.own_start[i + 1] as usize] {
                        tq += *m;
                    }
                    for &pidx in &rev[nl.rev_start[i] as usize..nl.rev_start[i + 1] as usize] {
                        tq -= roll_out[pidx as usize];
                    }
                }
                let mut touch = (0usize, 0.0f64);
                if wall {
                    let delta = r - pos[i].z;
                    if delta > 0.0 {
                        let n = DVec3::Z;
                        let v_rel = *v - (r * *om).cross(n);
                        let vn = v_rel.z;
                        let vt = DVec3::new(v_rel.x, v_rel.y, 0.0);
                        let h = hist_for(mode, rw);
                        let cf = touching(law, &props.wall[i], delta, n, vn, vt, ws, h, mode);
                        fs += cf.force;
                        tq += r * cf.ft.cross(n);
                        if let Some(roll) = rolling {
                            let w = *om;
                            let c = RollingContact {
                                fn_mag: cf.force.z,
                                kn: 1.5 * props.wall[i].kn * delta.sqrt(),
                                r_r: r,
                                i_r: rolling_inertia(&[(false, props.mass[i], r)]),
                                omega: DVec3::new(w.x, w.y, 0.0),
                                dt: roll_dt,
                            };
                            let (m, s_new) = roll.torque(*sp, n, &c);
                            tq += m;
                            if roll_store {
                                *sp = s_new;
                            }
                        }
                        touch = (1, delta);
                    } else {
                        separated(ws, hist_for(mode, rw), mode);
                        if rolling.is_some() && roll_store {
                            *sp = DVec3::ZERO;
                        }
                    }
                }
                if drag_on {
                    fs += fluid_f[i];
                }
                *f = fs;
                *t = tq;
                if let Some(hdt) = kick {
                    half_kick(v, om, hdt, inv_mt[i], inv_i[i], fs, tq);
                }
                touch
            })
            .reduce(|| (0, 0.0), |a, b| (a.0 + b.0, a.1.max(b.1)));
        self.times.add(Stage::Contacts, t0.elapsed());
        StepStats {
            max_overlap: max_pair.max(max_wall),
            contacts: npairs_touch + wall_touch,
        }
    }
}
