//! The phases of a run, in the order of SPEC section 5: settle (gravity,
//! buoyancy and contacts until the bed is at rest), roughen (fix the grains
//! touching the wall), save the bed, flow (spin-up and statistics window).
//! Checkpoints are taken only at the points these phases name, right after
//! a forced neighbour rebuild, so that a resumed run repeats an
//! uninterrupted one bit for bit.

use crate::config::{BedOrder, Config};
use crate::engine::neighbor::{morton_order, slab_order};
use crate::engine::stage::StageTimes;
use crate::engine::state::{Phase, State};
use crate::engine::stepper::Stepper;
use crate::error::RunError;
use crate::io::checkpoint;
use crate::io::output::{Manifest, OutputSink, SeriesCsv, Snapshots};
use crate::protocol::checks::guard;
use crate::protocol::flow;
use crate::protocol::observer::{Observer, Progress};
use crate::protocol::run::Session;
use crate::protocol::setup;
use std::time::Instant;

/// Rebuild the neighbour list now (wrapping positions into the box). Done at
/// every point where a checkpoint may be taken, in every run, so that a
/// resumed run rebuilds at exactly the same steps as an uninterrupted one.
pub(crate) fn forced_rebuild(stepper: &mut Stepper, st: &mut State) {
    stepper.force_rebuild = true;
    stepper.maybe_rebuild(st);
}

/// Write a checkpoint of the current state (right after a forced rebuild):
/// flush the outputs first, so that the frames it counts are on disk; then
/// the checkpoint, atomically; then the manifest.
pub(crate) fn write_checkpoint(
    ses: &Session,
    st: &mut State,
    manifest: &mut Manifest,
    outputs: Option<(&mut SeriesCsv, Option<&mut Snapshots>)>,
) -> Result<(), RunError> {
    let t0 = Instant::now();
    if let Some((series, snaps)) = outputs {
        series
            .sync()
            .map_err(|e| RunError::io(ses.paths.series(), e))?;
        if let Some(s) = snaps {
            s.sync()
                .map_err(|e| RunError::io(ses.paths.snapshots(), e))?;
        }
    }
    st.wall_seconds = ses.wall_seconds();
    let bytes = checkpoint::encode(st, ses.config_hash);
    checkpoint::write_atomic(&ses.paths.dir, &bytes).map_err(|(p, e)| RunError::io(p, e))?;
    manifest.steps = st.step;
    manifest.frames = st.frames;
    manifest.wall_seconds = st.wall_seconds;
    manifest
        .write(&ses.paths.dir)
        .map_err(|e| RunError::io(ses.paths.dir.join("manifest.json"), e))?;
    tracing::debug!(
        "checkpoint at step {} ({} bytes, {:.3} s)",
        st.step,
        bytes.len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Steps between checkpoints: a multiple of `unit` steps (the output or
/// settle-check interval) close to `output.checkpoint_interval`; 0: none.
pub(crate) fn checkpoint_every(cfg: &Config, unit: u64) -> u64 {
    let iv = cfg.output.checkpoint_interval;
    if iv <= 0.0 {
        return 0;
    }
    let per = iv / (unit as f64 * cfg.time.dt);
    unit * (per.round() as u64).max(1)
}

/// Run the phases that remain for `st` (all of them for a new run; from the
/// checkpoint's phase for a resumed one). Returns the stage times and the
/// number of neighbour builds of this session.
pub(crate) fn run_phases(
    ses: &Session,
    st: &mut State,
    manifest: &mut Manifest,
    obs: &mut dyn Observer,
    resumed: bool,
) -> Result<(StageTimes, u64), RunError> {
    let cfg = ses.cfg;
    let mut stepper = Stepper::from_config(cfg, st);
    if resumed {
        // the checkpoint was taken right after a forced rebuild: redo it on
        // the same positions (which re-keys the contact history)
        forced_rebuild(&mut stepper, st);
    }
    // a checkpoint taken at the start of the flow, before its first frame
    let resumed_at_flow_start = resumed && st.phase == Phase::Flow && st.frames == 0;

    if st.phase == Phase::Settle {
        settle(ses, st, &mut stepper, manifest, obs, resumed)?;
        roughen(cfg, st, &mut stepper, manifest, obs);
        // a random fill only: the grains of a scene keep the ids it gave
        if cfg.settle.order != BedOrder::Fill && cfg.particles.initial.is_empty() {
            renumber(cfg, st, &mut stepper, obs);
        }
        save_bed(ses, st)?;
        // Start the flow from exactly what bed.csv holds (wrapped positions,
        // no contact history), so that this run and any run given
        // `particles.bed = "<this run>/bed.csv"` are the same computation.
        restart_from_saved_bed(cfg, st, &mut stepper);
        st.phase = Phase::Flow;
        st.phase_step = 0;
    } else if !resumed {
        // a given bed or scene is saved as is
        save_bed(ses, st)?;
    }
    if st.frames == 0 && !resumed_at_flow_start {
        // checkpoint at the start of the flow (end of settle)
        forced_rebuild(&mut stepper, st);
        write_checkpoint(ses, st, manifest, None)?;
        if ses.stop_requested() || ses.stop_after_bed() {
            return Err(RunError::Interrupted);
        }
    }
    flow::flow(ses, st, &mut stepper, manifest, obs, resumed)?;
    st.phase = Phase::Done;
    Ok((stepper.times.clone(), stepper.nl.builds))
}

/// Kinetic energy per particle (translation and rotation), J.
fn kinetic_energy_per_particle(st: &State, stepper: &Stepper) -> f64 {
    let ke: f64 = (0..st.len())
        .map(|i| {
            let m = stepper.mass(i);
            let r = st.radius[i];
            0.5 * m * st.vel[i].length_squared() + 0.2 * m * r * r * st.omega[i].length_squared()
        })
        .sum();
    ke / st.len() as f64
}

/// Settle: gravity (and buoyancy) and contacts only, no drag, until the
/// kinetic energy per particle falls below `settle.ke_threshold` (checked
/// every 10 ms of simulated time, after `settle.min_time`).
fn settle(
    ses: &Session,
    st: &mut State,
    stepper: &mut Stepper,
    manifest: &mut Manifest,
    obs: &mut dyn Observer,
    resumed: bool,
) -> Result<(), RunError> {
    let cfg = ses.cfg;
    let dt = cfg.time.dt;
    let max_steps = (cfg.settle.max_time / dt).ceil() as u64;
    let min_steps = (cfg.settle.min_time / dt).ceil() as u64;
    let check_every = ((0.01 / dt).round() as u64).max(1);
    let ckpt_every = checkpoint_every(cfg, check_every);
    obs.phase_started(Phase::Settle, cfg.settle.max_time);
    st.flow.drag_on = false;
    if !resumed {
        stepper.init_forces(st);
    }
    let mut ke_pp = f64::NAN;
    while st.phase_step < max_steps {
        let stats = stepper.step(st);
        let t = st.phase_step as f64 * dt;
        guard(cfg, st, stepper, &stats, Phase::Settle, t)?;
        if !st.phase_step.is_multiple_of(check_every) {
            continue;
        }
        ke_pp = kinetic_energy_per_particle(st, stepper);
        obs.progress(&Progress {
            phase: Phase::Settle,
            phase_time: t,
            phase_end: cfg.settle.max_time,
            step: st.step,
            ke_per_particle: ke_pp,
            q_star: f64::NAN,
            moving: 0,
            ke_threshold: cfg.settle.ke_threshold,
            phase_min: cfg.settle.min_time,
            flow_end: cfg.time.spinup + cfg.time.duration,
        });
        if st.phase_step >= min_steps && ke_pp < cfg.settle.ke_threshold {
            st.settle_time = Some(t);
            manifest.settle_time = st.settle_time;
            obs.note(&format!(
                "settled after {t:.3} s (kinetic energy per particle {ke_pp:.2e} J)"
            ));
            return Ok(());
        }
        // a possible checkpoint point: rebuild here in every run
        forced_rebuild(stepper, st);
        let stopping = ses.stop_requested();
        if stopping || (ckpt_every > 0 && st.phase_step.is_multiple_of(ckpt_every)) {
            write_checkpoint(ses, st, manifest, None)?;
        }
        if stopping {
            return Err(RunError::Interrupted);
        }
    }
    Err(RunError::BlowUp {
        step: st.step,
        time: st.phase_step as f64 * dt,
        phase: "settle".into(),
        what: format!(
            "bed not at rest after settle.max_time = {} s (kinetic energy per particle {:.3e} J > settle.ke_threshold = {:.3e} J); raise settle.max_time",
            cfg.settle.max_time, ke_pp, cfg.settle.ke_threshold
        ),
    })
}

/// Roughen: fix every particle touching the wall (SPEC section 5).
fn roughen(
    cfg: &Config,
    st: &mut State,
    stepper: &mut Stepper,
    manifest: &mut Manifest,
    obs: &mut dyn Observer,
) {
    if !(cfg.settle.roughen && cfg.domain.wall) {
        return;
    }
    for i in 0..st.len() {
        if st.pos[i].z - st.radius[i] <= 1e-3 * st.radius[i] {
            st.fixed[i] = true;
            st.vel[i] = glam::DVec3::ZERO;
            st.omega[i] = glam::DVec3::ZERO;
        }
    }
    stepper.set_properties(st);
    manifest.fixed_particles = st.fixed.iter().filter(|&&f| f).count();
    obs.note(&format!(
        "roughened: {} particles fixed to the wall",
        manifest.fixed_particles
    ));
}

/// Renumber the settled grains in the order `settle.order` names (slabs or
/// a Morton curve of their positions, in cells of the largest diameter), so
/// that grains close in space are close in memory. The history is dropped
/// first: the flow starts from what `bed.csv` holds, without it.
fn renumber(cfg: &Config, st: &mut State, stepper: &mut Stepper, obs: &mut dyn Observer) {
    st.contacts.clear();
    st.rolling.clear();
    let cell = 2.0 * st.radius.iter().cloned().fold(0.0, f64::max);
    let (lx, ly) = (cfg.domain.lx, cfg.domain.ly);
    let (order, what) = match cfg.settle.order {
        BedOrder::Slabs => (slab_order(&st.pos, cell, lx, ly), "in slabs"),
        _ => (morton_order(&st.pos, cell, lx, ly), "along a Morton curve"),
    };
    st.permute(&order);
    stepper.set_properties(st);
    stepper.nl = Default::default();
    stepper.force_rebuild = true;
    obs.note(&format!(
        "grains of the settled bed renumbered {what} (settle.order)"
    ));
}

/// Re-sort the grains of a flowing bed in slabs (`neighbor.resort_every`,
/// [`Stepper::resort`]). Done only at output frames, before the forced
/// rebuild that precedes any checkpoint, so a resumed run re-sorts at the
/// same steps as an uninterrupted one.
pub(crate) fn resort(cfg: &Config, st: &mut State, stepper: &mut Stepper) {
    stepper.resort(st, cfg.domain.lx, cfg.domain.ly);
}

/// Save the bed as `bed.csv` (reusable by other runs).
fn save_bed(ses: &Session, st: &State) -> Result<(), RunError> {
    let (cfg, p) = (ses.cfg, ses.paths.bed());
    setup::write_particle_csv(&p, st, cfg.domain.lx, cfg.domain.ly).map_err(|e| RunError::io(p, e))
}

/// Reset the state to what `bed.csv` stores: positions wrapped into the box
/// (as `write_particle_csv` writes them), image counters zero, no tangential
/// springs; the neighbour list is rebuilt at the next step.
fn restart_from_saved_bed(cfg: &Config, st: &mut State, stepper: &mut Stepper) {
    let (lx, ly) = (cfg.domain.lx, cfg.domain.ly);
    for p in st.pos.iter_mut() {
        p.x = p.x.rem_euclid(lx);
        p.y = p.y.rem_euclid(ly);
    }
    st.image.iter_mut().for_each(|im| *im = [0, 0]);
    st.contacts.clear();
    st.rolling.clear();
    stepper.nl = Default::default();
    stepper.force_rebuild = true;
}

/// Record one output frame: a `series.csv` row and a snapshot frame.
pub(crate) fn output_frame(
    ses: &Session,
    st: &mut State,
    series: &mut SeriesCsv,
    snaps: Option<&mut Snapshots>,
    row: &crate::io::output::SeriesRow,
) -> Result<(), RunError> {
    series
        .frame(st, row)
        .map_err(|e| RunError::io(ses.paths.series(), e))?;
    if let Some(s) = snaps {
        s.frame(st, row)
            .map_err(|e| RunError::io(ses.paths.snapshots(), e))?;
    }
    st.frames += 1;
    Ok(())
}
