//! Per-run analysis (paper section 4; SPEC section 6): the orchestration
//! of [`analyze_data_to`] over the computations in `transport`, `surface`
//! and `entrainment` and the output in `report`. The building blocks and
//! types are re-exported here under their historical paths.

use std::ops::Range;
use std::path::Path;

use anyhow::{bail, Context, Result};

use super::classes::{class_stats, write_class_outputs, ClassInput};
use super::entrainment::{entrainment_stats, ScanReading};
use super::report::{self, ReportInput};
use super::surface::bed_stats;
use super::transport::transport_stats;
use crate::io::rundir::{RunData, Status};

pub use super::entrainment::{entrainment_events, lag_frames, EntrainmentEvent, EntrainmentScan};
pub(crate) use super::report::write_csv;
pub use super::summary::{
    AnalysisParams, BedSummary, EntrainmentSummary, HeightRef, ResolvedParams, RunInfo, Summary,
    TransportSummary,
};
pub use super::surface::{bed_surface, column_grid, BedSurface};
pub use super::transport::{transport_series, window_frames};
pub use crate::laws::transport::threshold_velocity;

/// Times (s) and q* of `dir/series.csv`, if it is there and readable.
fn read_series_q_star(dir: &Path) -> Option<(Vec<f64>, Vec<f64>)> {
    let rows = crate::io::output::read_series(&dir.join("series.csv")).ok()?;
    Some(rows.iter().map(|r| (r.time, r.q_star)).unzip())
}

/// Analyse one run directory: read it, compute every statistic, and write
/// `dir/analysis/` (summary.json, CSVs, and unless `params.figures` is false
/// the figures in PNG and SVG). Returns the summary.
pub fn analyze_run(dir: &Path, params: &AnalysisParams) -> Result<Summary> {
    let run = RunData::load(dir)?;
    analyze_data(&run, params)
}

/// The summary an earlier [`analyze_run`] wrote into `dir/analysis/`, when
/// `dir` no longer holds its snapshots (a collected copy of a run keeps
/// only its analysis) and that summary was made with `params`: every
/// choice of the analysis the same, and t_s and T the same where `params`
/// gives them. `None` when `dir` has its snapshots (analyse it again), has
/// no summary, or its summary was made with other choices.
pub fn stored_summary(dir: &Path, params: &AnalysisParams) -> Option<Summary> {
    if dir.join("snapshots").exists() {
        return None;
    }
    let s = Summary::load_run(dir).ok()?;
    let r = &s.params;
    let same = params.t_start.is_none_or(|t| t == r.t_start)
        && params.window.is_none_or(|w| w == r.window)
        && (
            params.a_u,
            params.tau_c_star,
            params.column_size_d50,
            params.entrain_dt,
        ) == (r.a_u, r.tau_c_star, r.column_size_d50, r.entrain_dt)
        && (params.bins, params.frame_stride) == (r.bins, r.frame_stride)
        && (params.height_ref, params.event_frame) == (r.height_ref, r.event_frame)
        && (params.stationary, params.entrain_test) == (r.stationary, r.entrain_test);
    same.then_some(s)
}

/// [`analyze_run`] on data already in memory (writes to `run.dir/analysis`).
pub fn analyze_data(run: &RunData, params: &AnalysisParams) -> Result<Summary> {
    analyze_data_to(run, params, &run.dir.join("analysis"))
}

/// [`analyze_run`] on data in memory, writing the outputs into `out` (e.g.
/// when the run directory is read-only). `Summary::files` are relative to
/// the run directory when `out` lies inside it, else absolute.
/// The statistics window and threshold of one analysis.
pub(crate) struct Window {
    /// t_s (s since flow start).
    pub(crate) t_start: f64,
    /// T (s).
    pub(crate) window: f64,
    /// Frames in [t_s, t_s + T].
    pub(crate) frames: Range<usize>,
    /// u_tauc (m/s, eq. 17).
    pub(crate) u_tauc: f64,
    /// u_th (m/s, eq. 17).
    pub(crate) u_th: f64,
}

/// Check the parameters and the data, resolve the window and u_th.
pub(crate) fn resolve_window(
    run: &RunData,
    params: &AnalysisParams,
    warnings: &mut Vec<String>,
) -> Result<Window> {
    let m = &run.manifest;
    let d50 = m.d50_nominal;
    if params.bins == 0 {
        bail!("analysis: `bins` must be at least 1");
    }
    if params.frame_stride == 0 {
        bail!("analysis: `frame_stride` must be at least 1");
    }
    if !(params.column_size_d50 > 0.0) || !(params.entrain_dt > 0.0) {
        bail!("analysis: `column_size_d50` and `entrain_dt` must be positive");
    }
    if m.status != Status::Finished {
        warnings.push(format!(
            "run status is `{}`, not `finished`: statistics cover the frames written so far",
            m.status
        ));
    }
    if run.frames() == 0 {
        bail!("{}: the snapshots hold no frames", run.dir.display());
    }
    if params.stationary == super::summary::Stationary::Fluid && !run.has_fluid_profile() {
        bail!(
            "{}: the stationary test `fluid` (u_x < u_f) needs the flow's log law and zero plane: `kappa`, `ks_d50` and `z1_d50` in manifest.json (runs since 2026-12-15) and a series.csv row at every frame's time; use `ux` or `speed` for this run",
            run.dir.display()
        );
    }
    let t_start = params.t_start.unwrap_or(m.spinup);
    let window = params.window.unwrap_or(m.duration);
    let t_end = t_start + window;
    let frames = window_frames(&run.time, t_start, t_end, m.output_interval);
    if frames.is_empty() {
        bail!(
            "{}: no frames in the window [{t_start}, {t_end}] s (frames cover [{}, {}] s)",
            run.dir.display(),
            run.time[0],
            run.time[run.frames() - 1]
        );
    }
    let last_t = run.time[run.frames() - 1];
    if last_t < t_end - 0.5 * m.output_interval {
        warnings.push(format!(
            "the data end at t = {last_t} s, before the end of the window ({t_end} s)"
        ));
    }
    let (u_tauc, u_th) = threshold_velocity(
        m.u_tau,
        params.tau_c_star,
        m.rho_s,
        m.rho_f,
        m.g,
        d50,
        params.a_u,
    );
    if !(u_th > 0.0) {
        warnings.push(format!(
            "u_th = {u_th} m/s is not positive (u_tau = {} <= u_tauc = {u_tauc}): the stationary/moving split is meaningless",
            m.u_tau
        ));
    }
    Ok(Window {
        t_start,
        window,
        frames,
        u_tauc,
        u_th,
    })
}

/// [`analyze_data`] writing into `out` instead of `run.dir/analysis`.
pub fn analyze_data_to(run: &RunData, params: &AnalysisParams, out: &Path) -> Result<Summary> {
    let strided = run.strided(params.frame_stride)?;
    let run: &RunData = &strided;
    let m = &run.manifest;
    let d50 = m.d50_nominal;
    let mut warnings = Vec::new();
    let w = resolve_window(run, params, &mut warnings)?;
    let Window {
        t_start,
        window,
        ref frames,
        u_tauc,
        u_th,
    } = w;
    let n_fixed = run.fixed.iter().filter(|f| **f).count();
    let tr = transport_stats(
        run,
        frames.clone(),
        u_th,
        t_start,
        read_series_q_star(&run.dir),
        &mut warnings,
    )?;
    let transport = tr.summary.clone();
    let bed_summary = bed_stats(
        run,
        frames.clone(),
        u_th,
        params.column_size_d50,
        params.bins,
        params.stationary,
        &mut warnings,
    )?;
    let (entr, scan) = entrainment_stats(
        run,
        frames.clone(),
        u_th,
        params.entrain_dt,
        (bed_summary.eta, bed_summary.s_eta),
        &ScanReading::of(params),
        params.bins,
        &mut warnings,
    );
    let classes = class_stats(
        run,
        &ClassInput {
            frames: frames.clone(),
            u_th,
            column_size_d50: params.column_size_d50,
            stationary: params.stationary,
            bins: params.bins,
            scan: &scan,
        },
        &mut warnings,
    );
    let fig_frame = match params.frame_time {
        Some(t) => (0..run.frames())
            .min_by(|&a, &b| (run.time[a] - t).abs().total_cmp(&(run.time[b] - t).abs()))
            .unwrap_or(frames.end - 1),
        None => frames.end - 1,
    };
    let mut summary = Summary {
        schema: 1,
        run_dir: run.dir.display().to_string(),
        status: m.status.as_str().to_string(),
        scale_note: m.scale_note.clone(),
        params: ResolvedParams {
            t_start,
            window,
            a_u: params.a_u,
            tau_c_star: params.tau_c_star,
            column_size_d50: params.column_size_d50,
            bins: params.bins,
            entrain_dt: params.entrain_dt,
            height_ref: params.height_ref,
            event_frame: params.event_frame,
            stationary: params.stationary,
            entrain_test: params.entrain_test,
            frame_time: run.time[fig_frame],
            frame_stride: params.frame_stride,
        },
        run: RunInfo {
            n_particles: run.n,
            n_fixed,
            frames: run.frames(),
            d50,
            lx: m.lx,
            ly: m.ly,
            rho_s: m.rho_s,
            rho_f: m.rho_f,
            g: m.g,
            s: m.s(),
            nu: m.nu,
            tau_star: m.tau_star,
            tau0: m.tau0,
            u_tau: m.u_tau,
            u_tauc,
            u_th,
            spinup: m.spinup,
            duration: m.duration,
            output_interval: m.output_interval,
        },
        transport,
        bed: bed_summary,
        entrainment: entr,
        classes: None,
        warnings,
        files: Vec::new(),
        intervals: None,
    };
    summary.intervals = Some(super::uncertainty::run_intervals(
        &super::uncertainty::RunSeries {
            run,
            frames: frames.clone(),
            u_th,
            column_size_d50: params.column_size_d50,
            stationary: params.stationary,
            bins: params.bins,
            q_star: &tr.q_star,
            bed: &summary.bed,
            entrainment: &summary.entrainment,
            scan: &scan,
        },
        super::uncertainty::RESAMPLES,
    ));

    let input = ReportInput {
        transport: &tr,
        scan: &scan,
        frames: frames.clone(),
        fig_frame,
        figures: params.figures,
    };
    let mut files = report::write_outputs(out, run, &summary, &input)?;
    if let Some(c) = &classes {
        files.extend(write_class_outputs(
            out,
            c,
            d50,
            summary.scale_note.as_deref(),
        )?);
    }
    summary.classes = classes;
    summary.files = files
        .iter()
        .map(|p| p.strip_prefix(&run.dir).unwrap_or(p).display().to_string())
        .collect();
    let p = out.join("summary.json");
    summary
        .files
        .push(p.strip_prefix(&run.dir).unwrap_or(&p).display().to_string());
    let json = serde_json::to_string_pretty(&summary)?;
    std::fs::write(&p, json).with_context(|| format!("cannot write {}", p.display()))?;
    Ok(summary)
}
