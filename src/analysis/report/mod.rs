//! Output of the per-run analysis: the CSV files ([`write_outputs`]) and
//! the figures ([`figures`]); computation lives in `transport`, `surface`
//! and `entrainment`. Formats: docs/analysis.md.

use std::ops::Range;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::entrainment::EntrainmentScan;
use super::stats::{self, Histogram};
use super::summary::{label_of, Summary};
use super::transport::TransportData;
use crate::io::rundir::RunData;

pub mod figures;

pub(crate) fn fmt_num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

pub(crate) fn write_csv(path: &Path, header: &[&str], rows: &[Vec<String>]) -> Result<()> {
    let mut s = header.join(",");
    s.push('\n');
    for r in rows {
        s.push_str(&r.join(","));
        s.push('\n');
    }
    std::fs::write(path, s).with_context(|| format!("cannot write {}", path.display()))
}

pub(crate) fn hist_rows(h: &Histogram, d50: f64, fits: &[&dyn Fn(f64) -> f64]) -> Vec<Vec<String>> {
    h.centres()
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            let mut r = vec![
                fmt_num(h.lo + i as f64 * h.width),
                fmt_num(h.lo + (i + 1) as f64 * h.width),
                fmt_num(c),
                h.counts[i].to_string(),
                fmt_num(h.density[i]),
                fmt_num(c / d50),
                fmt_num(h.density[i] * d50),
            ];
            for f in fits {
                r.push(fmt_num(f(c)));
                r.push(fmt_num(f(c) * d50));
            }
            r
        })
        .collect()
}

/// Everything a run's report needs besides the run and its summary.
pub struct ReportInput<'a> {
    /// Per-frame q, q*, running mean.
    pub transport: &'a TransportData,
    /// The entrainment events.
    pub scan: &'a EntrainmentScan,
    /// The statistics window's frames.
    pub frames: Range<usize>,
    /// The frame drawn in Fig. 5 and written to `bed_frame.csv`.
    pub fig_frame: usize,
    /// Whether to draw the figures.
    pub figures: bool,
}

/// Write the CSVs (and the figures) of one run's analysis into `out`;
/// returns the files written.
pub fn write_outputs(
    out: &Path,
    run: &RunData,
    summary: &Summary,
    r: &ReportInput,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut files = vec![write_q_star_series(out, run, r)?];
    if let Some(h) = &summary.bed.histogram {
        files.push(write_bed_hist(out, h, summary)?);
    }
    if let Some(h) = &summary.entrainment.histogram {
        files.push(write_entrainment_hist(out, h, summary)?);
    }
    files.push(write_events(out, run, r.scan)?);
    files.push(write_bed_frame(out, run, r.fig_frame, summary.run.u_th)?);
    if r.figures {
        let tag = summary
            .scale_note
            .as_ref()
            .map(|n| format!(" [SCALED: {n}]"))
            .unwrap_or_default();
        let name = label_of(&summary.run_dir).to_string();
        let (bed, ent) = (&summary.bed, &summary.entrainment);
        let tr = r.transport;
        files.extend(figures::fig3a(
            out,
            run,
            &tr.q_star,
            &tr.running_mean,
            summary.params.t_start,
            summary,
            &name,
            &tag,
        )?);
        if let Some(h) = &bed.histogram {
            files.extend(figures::fig6(out, h, bed.gaussian, summary, &name, &tag)?);
        }
        if let Some(h) = &ent.histogram {
            files.extend(figures::fig8(
                out,
                h,
                ent.gaussian,
                ent.laplace,
                summary,
                &name,
                &tag,
            )?);
        }
        files.extend(figures::fig5(
            out,
            run,
            r.fig_frame,
            summary.run.u_th,
            &name,
            &tag,
        )?);
    }
    Ok(files)
}

/// `q_star_series.csv`: time, q, q*, in-window flag, running mean.
fn write_q_star_series(out: &Path, run: &RunData, r: &ReportInput) -> Result<PathBuf> {
    let (q, q_star, rm) = (
        &r.transport.q,
        &r.transport.q_star,
        &r.transport.running_mean,
    );
    let rows: Vec<Vec<String>> = (0..run.frames())
        .map(|k| {
            vec![
                fmt_num(run.time[k]),
                fmt_num(q[k]),
                fmt_num(q_star[k]),
                u8::from(r.frames.contains(&k)).to_string(),
                fmt_num(rm[k]),
            ]
        })
        .collect();
    let p = out.join("q_star_series.csv");
    write_csv(
        &p,
        &[
            "time_s",
            "q_m2_s",
            "q_star",
            "in_window",
            "running_mean_q_star",
        ],
        &rows,
    )?;
    Ok(p)
}

/// Columns of a histogram CSV with its Gaussian fit (m and d50 units).
const HIST_COLUMNS: [&str; 9] = [
    "bin_lo_m",
    "bin_hi_m",
    "z_tilde_m",
    "count",
    "density_per_m",
    "z_tilde_d50",
    "density_per_d50",
    "gauss_fit_per_m",
    "gauss_fit_per_d50",
];

/// `bed_heights_hist.csv`: the bed-height histogram and its Gaussian fit.
fn write_bed_hist(out: &Path, h: &Histogram, s: &Summary) -> Result<PathBuf> {
    let d50 = s.run.d50;
    let f = s
        .bed
        .gaussian
        .map(|g| move |x: f64| stats::gaussian_pdf(x, g.mean, g.std));
    let nan = |_: f64| f64::NAN;
    let rows = match &f {
        Some(f) => hist_rows(h, d50, &[f]),
        None => hist_rows(h, d50, &[&nan]),
    };
    let p = out.join("bed_heights_hist.csv");
    write_csv(&p, &HIST_COLUMNS, &rows)?;
    Ok(p)
}

/// `entrainment_hist.csv`: the entrainment-height histogram and its fits.
fn write_entrainment_hist(out: &Path, h: &Histogram, s: &Summary) -> Result<PathBuf> {
    let d50 = s.run.d50;
    let nan = |_: f64| f64::NAN;
    let e = &s.entrainment;
    let g = e
        .gaussian
        .map(|g| move |x: f64| stats::gaussian_pdf(x, g.mean, g.std));
    let l = e
        .laplace
        .map(|l| move |x: f64| stats::laplace_pdf(x, l.offset, l.scale));
    let gf: &dyn Fn(f64) -> f64 = match &g {
        Some(f) => f,
        None => &nan,
    };
    let lf: &dyn Fn(f64) -> f64 = match &l {
        Some(f) => f,
        None => &nan,
    };
    let rows = hist_rows(h, d50, &[gf, lf]);
    let p = out.join("entrainment_hist.csv");
    let head = [
        &HIST_COLUMNS[..],
        &["laplace_fit_per_m", "laplace_fit_per_d50"],
    ]
    .concat();
    write_csv(&p, &head, &rows)?;
    Ok(p)
}

/// `entrainment_events.csv`: one row per event.
fn write_events(out: &Path, run: &RunData, scan: &EntrainmentScan) -> Result<PathBuf> {
    let d50 = run.manifest.d50_nominal;
    let rows: Vec<Vec<String>> = scan
        .events
        .iter()
        .map(|e| {
            vec![
                e.particle.to_string(),
                e.frame.to_string(),
                fmt_num(e.time),
                fmt_num(e.pos[0]),
                fmt_num(e.pos[1]),
                fmt_num(e.pos[2]),
                fmt_num(run.diameter[e.particle]),
                fmt_num(e.displacement),
                fmt_num(e.z_tilde),
                fmt_num(e.z_tilde / d50),
            ]
        })
        .collect();
    let p = out.join("entrainment_events.csv");
    write_csv(
        &p,
        &[
            "particle",
            "frame",
            "time_s",
            "x_m",
            "y_m",
            "z_m",
            "diameter_m",
            "displacement_m",
            "z_tilde_m",
            "z_tilde_d50",
        ],
        &rows,
    )?;
    Ok(p)
}

/// `bed_frame.csv`: every particle at frame `k` (moving: u_x >= `u_th`, m/s).
fn write_bed_frame(out: &Path, run: &RunData, k: usize, u_th: f64) -> Result<PathBuf> {
    let fig_frame = k;
    let rows: Vec<Vec<String>> = (0..run.n)
        .map(|p| {
            let x = run.pos_at(fig_frame, p);
            let v = run.vel_at(fig_frame, p);
            vec![
                p.to_string(),
                fmt_num(x[0]),
                fmt_num(x[1]),
                fmt_num(x[2]),
                fmt_num(run.diameter[p]),
                fmt_num(v[0]),
                u8::from(run.fixed[p]).to_string(),
                u8::from(!run.fixed[p] && v[0] >= u_th).to_string(),
            ]
        })
        .collect();
    let p = out.join("bed_frame.csv");
    write_csv(
        &p,
        &[
            "particle",
            "x_m",
            "y_m",
            "z_m",
            "diameter_m",
            "u_x_m_s",
            "fixed",
            "moving",
        ],
        &rows,
    )?;
    Ok(p)
}
