//! The analysis readings (issue 17; docs/analysis.md, "Readings"): the
//! paper's text leaves open how several things are measured; each reading
//! is an analysis option, and [`readings`] compares them on one run, each
//! changing one option from the given parameters.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::entrainment::{entrainment_stats, ScanReading};
use super::single::resolve_window;
use super::summary::{AnalysisParams, EntrainTest, EventFrame, HeightRef, Stationary};
use super::surface::bed_stats;
use crate::io::rundir::RunData;

/// One reading's bed and entrainment statistics (d50 units unless named).
#[derive(Debug, Clone, PartialEq)]
pub struct ReadingRow {
    /// What this reading changes (`default` for none).
    pub reading: String,
    /// Mean bed height eta, m.
    pub eta: f64,
    /// s_eta / d50.
    pub s_eta_d50: Option<f64>,
    /// Gaussian peak z~_e / d50 of the entrainment heights.
    pub z_e_d50: Option<f64>,
    /// Gaussian width s_e / d50.
    pub s_e_d50: Option<f64>,
    /// z~_e / s_eta.
    pub z_e_over_s_eta: Option<f64>,
    /// Entrainment events.
    pub events: usize,
}

/// Brownlie's (1981) critical Shields number, the alternative reading of
/// the u_tauc of eq. 17.
pub const TAU_C_STAR_BROWNLIE: f64 = 0.0529;

/// The readings compared, each `(name, params)` changing one option of
/// `base`.
pub fn variants(base: &AnalysisParams) -> Vec<(String, AnalysisParams)> {
    let mut v = vec![("default".to_string(), base.clone())];
    let mut with = |name: &str, f: &dyn Fn(&mut AnalysisParams)| {
        let mut p = base.clone();
        f(&mut p);
        v.push((name.to_string(), p));
    };
    with("height = centre", &|p| p.height_ref = HeightRef::Centre);
    with("height = bottom", &|p| p.height_ref = HeightRef::Bottom);
    with("event frame = last-stationary", &|p| {
        p.event_frame = EventFrame::LastStationary
    });
    with("event frame = first-moving", &|p| {
        p.event_frame = EventFrame::FirstMoving
    });
    with("event frame = max-before", &|p| {
        p.event_frame = EventFrame::MaxBefore
    });
    with("event frame = mean-before", &|p| {
        p.event_frame = EventFrame::MeanBefore
    });
    with("stationary = speed < u_th", &|p| {
        p.stationary = Stationary::Speed
    });
    with("stationary = u_x < u_f (fluid)", &|p| {
        p.stationary = Stationary::Fluid
    });
    with("entrainment test = path length", &|p| {
        p.entrain_test = EntrainTest::Path
    });
    with("tau_c* = 0.0529 (Brownlie)", &|p| {
        p.tau_c_star = TAU_C_STAR_BROWNLIE
    });
    v
}

/// The paper's frame interval, s ("every 0.05 s").
pub const PAPER_FRAME_INTERVAL: f64 = 0.05;

/// The stride that reads a run written every `output_interval` (s) at the
/// paper's 50-ms frames, when that is a whole number of frames above 1
/// (a run written every 10 ms: 5), else `None`.
pub fn paper_frame_stride(output_interval: f64) -> Option<usize> {
    let k = PAPER_FRAME_INTERVAL / output_interval;
    let r = k.round();
    (output_interval > 0.0 && r >= 2.0 && (k - r).abs() <= 1e-6 * r).then_some(r as usize)
}

/// One reading on `run`.
pub fn reading_row(run: &RunData, name: &str, params: &AnalysisParams) -> Result<ReadingRow> {
    let strided = run.strided(params.frame_stride)?;
    let run: &RunData = &strided;
    let mut warnings = Vec::new();
    let w = resolve_window(run, params, &mut warnings)?;
    let bed = bed_stats(
        run,
        w.frames.clone(),
        w.u_th,
        params.column_size_d50,
        params.bins,
        params.stationary,
        &mut warnings,
    )?;
    let (e, _) = entrainment_stats(
        run,
        w.frames.clone(),
        w.u_th,
        params.entrain_dt,
        (bed.eta, bed.s_eta),
        &ScanReading::of(params),
        params.bins,
        &mut warnings,
    );
    Ok(ReadingRow {
        reading: name.to_string(),
        eta: bed.eta,
        s_eta_d50: bed.s_eta_d50,
        z_e_d50: e.z_e_d50,
        s_e_d50: e.s_e_d50,
        z_e_over_s_eta: e.z_e_over_s_eta,
        events: e.events,
    })
}

/// Every reading of [`variants`] on `run` (the fluid stationary test only
/// where the run has its flow profile, [`RunData::has_fluid_profile`]),
/// and for a run written more often than the paper's 50 ms (e.g. every
/// 10 ms), the same run read at 50-ms frames ([`paper_frame_stride`]).
pub fn readings(run: &RunData, base: &AnalysisParams) -> Result<Vec<ReadingRow>> {
    let mut v = variants(base);
    // the fluid stationary test needs the flow's profile (series.csv)
    if !run.has_fluid_profile() {
        v.retain(|(_, p)| p.stationary != Stationary::Fluid);
    }
    let oi = run.manifest.output_interval * base.frame_stride.max(1) as f64;
    if let Some(k) = paper_frame_stride(oi) {
        let mut p = base.clone();
        p.frame_stride = base.frame_stride.max(1) * k;
        v.push((
            format!(
                "frames every 50 ms (1 in {k} of the {:.0}-ms frames)",
                oi * 1e3
            ),
            p,
        ));
    }
    v.iter()
        .map(|(name, p)| reading_row(run, name, p).with_context(|| format!("reading `{name}`")))
        .collect()
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.prec$}"))
}

/// Write `readings.csv` and `readings.md` into `out`; returns their paths.
pub fn write_readings(rows: &[ReadingRow], out: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut csv = String::from("reading,eta_m,s_eta_d50,z_e_d50,s_e_d50,z_e_over_s_eta,events\n");
    let mut md = String::from(
        "| reading | eta (mm) | s_eta/d50 | z~_e/d50 | s_e/d50 | z~_e/s_eta | events |\n|---|---|---|---|---|---|---|\n",
    );
    let num = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x}"));
    for r in rows {
        let _ = writeln!(
            csv,
            "\"{}\",{},{},{},{},{},{}",
            r.reading,
            r.eta,
            num(r.s_eta_d50),
            num(r.z_e_d50),
            num(r.s_e_d50),
            num(r.z_e_over_s_eta),
            r.events
        );
        let _ = writeln!(
            md,
            "| {} | {:.2} | {} | {} | {} | {} | {} |",
            r.reading,
            r.eta * 1e3,
            opt(r.s_eta_d50, 3),
            opt(r.z_e_d50, 3),
            opt(r.s_e_d50, 3),
            opt(r.z_e_over_s_eta, 2),
            r.events
        );
    }
    let (a, b) = (out.join("readings.csv"), out.join("readings.md"));
    for (path, text) in [(&a, &csv), (&b, &md)] {
        crate::io::output::atomic_write(path, text.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(vec![a, b])
}
