//! The flow phase: fluid on, the bed tracker moving the zero plane, output
//! frames every `time.output_interval`, checkpoints at frames.

use crate::config::Config;
use crate::engine::stage::{Stage, StepStats};
use crate::engine::state::{Phase, State};
use crate::engine::stepper::Stepper;
use crate::engine::tracker::tracker_counts;
use crate::error::RunError;
use crate::io::output::{Manifest, OutputSink, SeriesCsv, SeriesRow, Snapshots};
use crate::protocol::checks::{check_finite, guard};
use crate::protocol::observer::{Observer, Progress};
use crate::protocol::phases::{
    checkpoint_every, forced_rebuild, output_frame, resort, write_checkpoint,
};
use crate::protocol::run::Session;
use std::time::Instant;

/// One `series.csv` row: transport rate (eq. 12, 13), tracker bed level,
/// moving grains, kinetic energy and contact diagnostics.
pub(crate) fn series_row(
    cfg: &Config,
    st: &State,
    stepper: &Stepper,
    time: f64,
    stats: &StepStats,
    u_th: f64,
) -> SeriesRow {
    let d50 = cfg.particles.size.d50;
    let mut vsum = 0.0;
    let mut ke = 0.0;
    let mut moving = 0;
    for i in 0..st.len() {
        let r = st.radius[i];
        let vol = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        vsum += vol * st.vel[i].x;
        let m = stepper.mass(i);
        ke += 0.5 * m * st.vel[i].length_squared()
            + 0.5 * 0.4 * m * r * r * st.omega[i].length_squared();
        if st.vel[i].x > u_th {
            moving += 1;
        }
    }
    let q = vsum / (cfg.domain.lx * cfg.domain.ly);
    let s = cfg.particles.density / cfg.flow.density;
    let q_star = q / (((s - 1.0) * cfg.g() * d50).sqrt() * d50);
    SeriesRow {
        time,
        q,
        q_star,
        z_bed: st.tracker.z_bed,
        moving,
        kinetic_energy: ke,
        max_overlap_d50: stats.max_overlap / d50,
        contacts: stats.contacts,
    }
}

/// Move the zero plane to `z_bed - z1` of the tracker (SPEC section 3),
/// with `z1` (m) the flow's ([`crate::engine::LogLawFlow::z1`]).
fn set_zero_plane(st: &mut State, z1: f64) {
    st.flow.z_zero = st.tracker.z_bed - z1;
}

/// Update the bed tracker from the grains that count as bed.
fn track_bed(cfg: &Config, st: &mut State, stepper: &mut Stepper, u_th: f64) {
    let t0 = Instant::now();
    let z_zero = st.flow.z_zero;
    let fl = &stepper.forcing.flow;
    let (pos, vel, fixed) = (&st.pos, &st.vel, &st.fixed);
    let crit = cfg.flow.tracker;
    let (bins, lx, height) = (
        cfg.flow.tracker_bins,
        cfg.domain.lx,
        cfg.flow.tracker_height,
    );
    st.tracker
        .update_at(bins, lx, pos, &st.radius, height, |i| {
            tracker_counts(crit, fl, u_th, z_zero, pos[i], vel[i], fixed[i])
        });
    set_zero_plane(st, stepper.forcing.flow.z1);
    stepper.times.add(Stage::Fluid, t0.elapsed());
}

/// The output files of the flow, opened (resumed ones cut to the
/// checkpoint's frame count).
fn open_outputs(
    ses: &Session,
    st: &State,
    resumed: bool,
) -> Result<(SeriesCsv, Option<Snapshots>), RunError> {
    let (cfg, paths) = (ses.cfg, &ses.paths);
    let keep = resumed.then_some(st.frames as usize);
    let series =
        SeriesCsv::open(&paths.series(), keep).map_err(|e| RunError::io(paths.series(), e))?;
    let snaps = if cfg.output.snapshots {
        Some(
            Snapshots::open(
                &paths.snapshots(),
                st,
                (cfg.domain.lx, cfg.domain.ly),
                cfg.output.precision,
                keep,
            )
            .map_err(|e| RunError::io(paths.snapshots(), e))?,
        )
    } else {
        None
    };
    Ok((series, snaps))
}

/// The flow phase: t_s + T of simulated time.
pub(crate) fn flow(
    ses: &Session,
    st: &mut State,
    stepper: &mut Stepper,
    manifest: &mut Manifest,
    obs: &mut dyn Observer,
    resumed: bool,
) -> Result<(), RunError> {
    let cfg = ses.cfg;
    let dt = cfg.time.dt;
    let t_end = cfg.time.spinup + cfg.time.duration;
    let total_steps = (t_end / dt).round() as u64;
    let out_every = ((cfg.time.output_interval / dt).round() as u64).max(1);
    let ckpt_every = checkpoint_every(cfg, out_every);
    let track_every = ((cfg.flow.tracker_interval / dt).round() as u64).max(1);
    let u_th = cfg.u_threshold();
    let fluid_on = cfg.flow.enabled;
    st.flow.drag_on = fluid_on;
    // resumed from a checkpoint taken right after a frame: continue after it
    let mut at_resume_point = resumed && st.frames > 0;
    let mut stats = if at_resume_point {
        // not used: the next frame comes after at least one step
        StepStats::default()
    } else {
        // tracker initialised from all particles
        st.tracker.update_at(
            cfg.flow.tracker_bins,
            cfg.domain.lx,
            &st.pos,
            &st.radius,
            cfg.flow.tracker_height,
            |_| true,
        );
        set_zero_plane(st, stepper.forcing.flow.z1);
        stepper.init_forces(st)
    };
    let (mut series, mut snaps) = open_outputs(ses, st, resumed)?;
    obs.phase_started(Phase::Flow, t_end);
    let (mut last_q, mut last_moving) = (f64::NAN, 0);
    let mut stop_noted = false;
    loop {
        let t = st.phase_step as f64 * dt;
        if !at_resume_point && st.phase_step.is_multiple_of(out_every) {
            let t0 = Instant::now();
            let row = series_row(cfg, st, stepper, t, &stats, u_th);
            (last_q, last_moving) = (row.q_star, row.moving);
            if let Some(w) = check_finite(st) {
                return Err(RunError::BlowUp {
                    step: st.step,
                    time: t,
                    phase: "flow".into(),
                    what: w,
                });
            }
            output_frame(ses, st, &mut series, snaps.as_mut(), &row)?;
            stepper.times.add(Stage::Output, t0.elapsed());
            if st.phase_step < total_steps {
                if cfg.neighbor.resort_every > 0
                    && st.frames.is_multiple_of(cfg.neighbor.resort_every)
                {
                    resort(cfg, st, stepper);
                }
                // a possible checkpoint point: rebuild here in every run
                forced_rebuild(stepper, st);
                let stopping = ses.stop_requested();
                let due =
                    ckpt_every > 0 && st.phase_step > 0 && st.phase_step.is_multiple_of(ckpt_every);
                if stopping || due {
                    let t0 = Instant::now();
                    write_checkpoint(ses, st, manifest, Some((&mut series, snaps.as_mut())))?;
                    stepper.times.add(Stage::Output, t0.elapsed());
                }
                if stopping {
                    return Err(RunError::Interrupted);
                }
            }
        }
        if !at_resume_point && st.phase_step.is_multiple_of(200) {
            obs.progress(&Progress {
                phase: Phase::Flow,
                phase_time: t,
                phase_end: t_end,
                step: st.step,
                ke_per_particle: f64::NAN,
                q_star: last_q,
                moving: last_moving,
                ke_threshold: f64::NAN,
                phase_min: 0.0,
                flow_end: t_end,
            });
            if ses.stop_requested() && !stop_noted {
                stop_noted = true;
                let next = (st.phase_step / out_every + 1) * out_every;
                obs.note(&format!(
                    "stop requested: continuing to the next output frame (t = {:.4} s) to write a checkpoint there",
                    next as f64 * dt
                ));
            }
        }
        at_resume_point = false;
        if st.phase_step >= total_steps {
            break;
        }
        if fluid_on && st.phase_step.is_multiple_of(track_every) && st.phase_step > 0 {
            track_bed(cfg, st, stepper, u_th);
        }
        stats = stepper.step(st);
        let t = st.phase_step as f64 * dt;
        guard(cfg, st, stepper, &stats, Phase::Flow, t)?;
    }
    series
        .sync()
        .map_err(|e| RunError::io(ses.paths.series(), e))?;
    if let Some(s) = snaps.as_mut() {
        s.sync()
            .map_err(|e| RunError::io(ses.paths.snapshots(), e))?;
    }
    Ok(())
}
