//! Grain mixtures (beyond the paper): per-class statistics of a run whose
//! bed has grain classes (`particles.classes`, `snapshots/class.npy`).
//!
//! For each class i over the statistics window:
//! - q*_i: the class's share of eq. 12-13, `sum_{p in i} V_p u_x,p / (Lx Ly)`
//!   scaled like the total q* (nominal d50 and rho_s), so the q*_i sum to
//!   q* (to rounding);
//! - W*_i = (s_i - 1) g q_i / (F_i u_tau^3), the Wilcock-Crowe (2003)
//!   dimensionless transport of the class (s_i its own relative density,
//!   F_i its surface fraction);
//! - F_i: the fraction of the bed-surface samples (the column tops that
//!   the bed-surface statistics count, section 4.2) whose top grain is of
//!   class i;
//! - the entrainment events of its grains: their number, rate, the moments
//!   of z~ and the density histogram p_e,i(z~).
//!
//! Definitions and output files: docs/analysis.md, "Grain mixtures".

use std::ops::Range;
use std::path::{Path, PathBuf};

use anyhow::Result;
use serde::{Deserialize, Serialize};

use super::entrainment::EntrainmentScan;
use super::report::{fmt_num, hist_rows, write_csv};
use super::stats::{self, Histogram, MeanStd};
use super::summary::Stationary;
use super::surface::bed_surface_read;
use crate::io::rundir::RunData;

/// The statistics of one grain class.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassStats {
    /// Class name.
    pub name: String,
    /// Median diameter of the class (config), m.
    pub d50: f64,
    /// Grain density (config), kg/m^3.
    pub density: f64,
    /// Volume fraction asked for in the config.
    pub fraction: f64,
    /// Grains of the class (fixed ones included).
    pub particles: usize,
    /// Of which fixed (roughness) grains.
    pub fixed: usize,
    /// Realised fraction of the bed's solid volume in this class.
    pub volume_fraction: f64,
    /// Mean of q*_i over the window (dimensionless, the nominal scaling).
    pub q_star_mean: f64,
    /// Std of q*_i over the window frames.
    pub q_star_std: Option<f64>,
    /// q*_i / q* (its share of the transport; NaN as null when q* = 0).
    pub q_star_share: Option<f64>,
    /// Surface samples (column-frames) whose top grain is of this class.
    pub surface_samples: usize,
    /// F_i: fraction of the surface samples of this class.
    pub surface_fraction: f64,
    /// W*_i = (s_i - 1) g q_i / (F_i u_tau^3) (null when F_i = 0).
    pub w_star: Option<f64>,
    /// Entrainment events of grains of this class.
    pub events: usize,
    /// Events per unit bed area and time, 1/(m^2 s).
    pub rate_per_m2_s: Option<f64>,
    /// Mean and std of z~ of its events, m.
    pub moments: Option<MeanStd>,
    /// Mean z~ of its events / d50 (nominal).
    pub z_e_mean_d50: Option<f64>,
    /// Std of z~ of its events / d50 (nominal).
    pub s_e_d50: Option<f64>,
    /// p_e,i: density histogram of z~ (m) of its events.
    pub histogram: Option<Histogram>,
}

/// Per-class statistics of a mixture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassesSummary {
    /// One entry per class, in the order of `particles.classes`.
    pub classes: Vec<ClassStats>,
    /// Sum of the classes' mean q*_i (equals the total mean q* to rounding).
    pub q_star_sum: f64,
    /// D_sm = sum_i F_i d50_i, the arithmetic mean diameter of the surface
    /// (Wilcock-Crowe's), m.
    pub surface_mean_diameter: f64,
}

/// What the per-class statistics read from the rest of the analysis.
pub struct ClassInput<'a> {
    /// The statistics window's frames.
    pub frames: Range<usize>,
    /// Threshold velocity u_th, m/s.
    pub u_th: f64,
    /// Column size of the bed surface, in d50.
    pub column_size_d50: f64,
    /// Stationary test of the bed surface.
    pub stationary: Stationary,
    /// Histogram bins.
    pub bins: usize,
    /// The entrainment events.
    pub scan: &'a EntrainmentScan,
}

/// q*_i per frame of `frames`, one row per class (the scaling of
/// [`super::transport::transport_series`]).
pub fn class_q_star(run: &RunData, frames: Range<usize>) -> Vec<Vec<f64>> {
    let m = &run.manifest;
    let nc = run.n_classes();
    let scale = ((m.s() - 1.0) * m.g * m.d50_nominal).sqrt() * m.d50_nominal * m.lx * m.ly;
    let mut out = vec![Vec::with_capacity(frames.len()); nc];
    let mut sum = vec![0.0; nc];
    for k in frames {
        sum.fill(0.0);
        for p in 0..run.n {
            let d = run.diameter[p];
            sum[run.class[p] as usize] +=
                std::f64::consts::PI * d * d * d / 6.0 * run.vel_at(k, p)[0];
        }
        for (o, s) in out.iter_mut().zip(&sum) {
            o.push(s / scale);
        }
    }
    out
}

/// The per-class statistics of a mixture run (None for a one-material
/// bed). Problems are appended to `warnings`.
pub fn class_stats(
    run: &RunData,
    input: &ClassInput,
    warnings: &mut Vec<String>,
) -> Option<ClassesSummary> {
    let nc = run.n_classes();
    if nc == 0 {
        return None;
    }
    let m = &run.manifest;
    let d50 = m.d50_nominal;
    let vol = |p: usize| std::f64::consts::PI * run.diameter[p].powi(3) / 6.0;
    let total_vol: f64 = (0..run.n).map(vol).sum();
    let q = class_q_star(run, input.frames.clone());
    let q_total: f64 = q.iter().map(|x| stats::mean(x)).sum();
    let surface = bed_surface_read(
        run,
        input.frames.clone(),
        input.u_th,
        input.column_size_d50,
        input.stationary,
    );
    let mut on_top = vec![0usize; nc];
    for &p in &surface.top {
        on_top[run.class[p] as usize] += 1;
    }
    let n_surf = surface.top.len().max(1) as f64;
    let area_time = m.lx * m.ly * input.scan.frames_examined as f64 * m.output_interval;
    let mut classes = Vec::with_capacity(nc);
    for (i, info) in m.classes.iter().enumerate() {
        let members: Vec<usize> = (0..run.n).filter(|&p| run.class[p] as usize == i).collect();
        let ez: Vec<f64> = input
            .scan
            .events
            .iter()
            .filter(|e| run.class[e.particle] as usize == i)
            .map(|e| e.z_tilde)
            .collect();
        let moments = MeanStd::of(&ez).ok();
        let histogram = if ez.len() < 2 {
            None
        } else {
            match Histogram::density(&ez, input.bins) {
                Ok(h) => Some(h),
                Err(e) => {
                    warnings.push(format!("class `{}`: entrainment histogram: {e}", info.name));
                    None
                }
            }
        };
        let qms = MeanStd::of(&q[i]).ok();
        let q_mean = qms.map_or(f64::NAN, |x| x.mean);
        let f_i = on_top[i] as f64 / n_surf;
        // q_i in m^2/s from q*_i
        let q_i = q_mean * (((m.s() - 1.0) * m.g * d50).sqrt() * d50);
        let w_star = (f_i > 0.0)
            .then(|| (info.density / m.rho_f - 1.0) * m.g * q_i / (f_i * m.u_tau.powi(3)));
        classes.push(ClassStats {
            name: info.name.clone(),
            d50: info.d50,
            density: info.density,
            fraction: info.fraction,
            particles: members.len(),
            fixed: members.iter().filter(|&&p| run.fixed[p]).count(),
            volume_fraction: members.iter().map(|&p| vol(p)).sum::<f64>() / total_vol,
            q_star_mean: q_mean,
            q_star_std: qms.and_then(|x| x.std),
            q_star_share: (q_total != 0.0).then(|| q_mean / q_total),
            surface_samples: on_top[i],
            surface_fraction: f_i,
            w_star,
            events: ez.len(),
            rate_per_m2_s: (area_time > 0.0).then(|| ez.len() as f64 / area_time),
            moments,
            z_e_mean_d50: moments.map(|x| x.mean / d50),
            s_e_d50: moments.and_then(|x| x.std).map(|s| s / d50),
            histogram,
        });
    }
    let surface_mean_diameter = classes.iter().map(|c| c.surface_fraction * c.d50).sum();
    Some(ClassesSummary {
        classes,
        q_star_sum: q_total,
        surface_mean_diameter,
    })
}

/// Write `classes.csv`, `classes.md` and `entrainment_hist_by_class.csv`
/// into `out`; returns the files written.
pub fn write_class_outputs(
    out: &Path,
    c: &ClassesSummary,
    d50: f64,
    note: Option<&str>,
) -> Result<Vec<PathBuf>> {
    let header = [
        "class",
        "d50_m",
        "density_kg_m3",
        "fraction",
        "particles",
        "fixed",
        "volume_fraction",
        "q_star_mean",
        "q_star_std",
        "q_star_share",
        "surface_fraction",
        "w_star",
        "events",
        "rate_per_m2_s",
        "z_e_mean_d50",
        "s_e_d50",
    ];
    let o = |v: Option<f64>| v.map_or(String::new(), fmt_num);
    let rows: Vec<Vec<String>> = c
        .classes
        .iter()
        .map(|s| {
            vec![
                s.name.clone(),
                fmt_num(s.d50),
                fmt_num(s.density),
                fmt_num(s.fraction),
                s.particles.to_string(),
                s.fixed.to_string(),
                fmt_num(s.volume_fraction),
                fmt_num(s.q_star_mean),
                o(s.q_star_std),
                o(s.q_star_share),
                fmt_num(s.surface_fraction),
                o(s.w_star),
                s.events.to_string(),
                o(s.rate_per_m2_s),
                o(s.z_e_mean_d50),
                o(s.s_e_d50),
            ]
        })
        .collect();
    let csv = out.join("classes.csv");
    write_csv(&csv, &header, &rows)?;
    let mut md = String::new();
    if let Some(n) = note {
        md.push_str(&format!("*Scaled run: {n}*\n\n"));
    }
    md.push_str(
        "| class | d50 (mm) | rho_s (kg/m^3) | fraction | volume fraction | F_i (surface) | q*_i | q*_i / q* | W*_i | events | z~_e,i / d50 | s_e,i / d50 |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let f = |v: Option<f64>, p: usize| v.map_or("n/a".to_string(), |x| format!("{x:.p$}"));
    for s in &c.classes {
        md.push_str(&format!(
            "| {} | {:.3} | {:.0} | {:.3} | {:.3} | {:.3} | {:.4} | {} | {} | {} | {} | {} |\n",
            s.name,
            s.d50 * 1e3,
            s.density,
            s.fraction,
            s.volume_fraction,
            s.surface_fraction,
            s.q_star_mean,
            f(s.q_star_share, 3),
            f(s.w_star, 4),
            s.events,
            f(s.z_e_mean_d50, 3),
            f(s.s_e_d50, 3),
        ));
    }
    md.push_str(&format!(
        "\nsum of q*_i = {:.6}; D_sm = sum F_i d50_i = {:.3} mm\n",
        c.q_star_sum,
        c.surface_mean_diameter * 1e3
    ));
    let mdp = out.join("classes.md");
    std::fs::write(&mdp, md).map_err(|e| anyhow::anyhow!("cannot write {}: {e}", mdp.display()))?;
    let hist_header = [
        "class",
        "lo_m",
        "hi_m",
        "centre_m",
        "count",
        "density_per_m",
        "centre_d50",
        "density_d50",
    ];
    let mut hist = Vec::new();
    for s in &c.classes {
        if let Some(h) = &s.histogram {
            for r in hist_rows(h, d50, &[]) {
                hist.push(std::iter::once(s.name.clone()).chain(r).collect());
            }
        }
    }
    let hp = out.join("entrainment_hist_by_class.csv");
    write_csv(&hp, &hist_header, &hist)?;
    Ok(vec![csv, mdp, hp])
}
