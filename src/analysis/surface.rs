//! Bed surface (section 4.2): column tops of the stationary grains, the
//! mean bed height eta, its standard deviation s_eta, the histogram of the
//! bed heights and its Gaussian fit.

use std::ops::Range;

use anyhow::{bail, Result};

use super::stats::{self, Histogram, MeanStd};
use super::summary::{BedSummary, Stationary};
use crate::io::rundir::RunData;

/// The bed surface of section 4.2 over a range of frames.
#[derive(Debug, Clone, PartialEq)]
pub struct BedSurface {
    /// Columns along x and y.
    pub nx: usize,
    /// Columns along y.
    pub ny: usize,
    /// Column length and width (m).
    pub dx: f64,
    /// Column width (m).
    pub dy: f64,
    /// z_top samples (m): for each frame and column with at least one
    /// stationary particle, the top z + r of the highest one.
    pub z_top: Vec<f64>,
    /// The particle whose top each `z_top` sample is (the surface grain of
    /// that column and frame), aligned with `z_top`.
    pub top: Vec<usize>,
    /// Column-frames with no stationary particle.
    pub empty: usize,
}

/// Column grid of about `column_size_d50` d50: nx = round(Lx / (c d50)),
/// ny = round(Ly / (c d50)), at least 1 each.
pub fn column_grid(lx: f64, ly: f64, d50: f64, column_size_d50: f64) -> (usize, usize) {
    let c = column_size_d50 * d50;
    (
        ((lx / c).round() as usize).max(1),
        ((ly / c).round() as usize).max(1),
    )
}

/// Bed surface: for each frame in `frames` and each column, z_top = top
/// (z + r) of the highest stationary (u_x < u_th), non-fixed particle whose
/// centre lies in the column.
pub fn bed_surface(
    run: &RunData,
    frames: Range<usize>,
    u_th: f64,
    column_size_d50: f64,
) -> BedSurface {
    bed_surface_read(run, frames, u_th, column_size_d50, Stationary::Ux)
}

/// [`bed_surface`] with the stationary test `still`.
pub fn bed_surface_read(
    run: &RunData,
    frames: Range<usize>,
    u_th: f64,
    column_size_d50: f64,
    still: Stationary,
) -> BedSurface {
    let m = &run.manifest;
    let (nx, ny) = column_grid(m.lx, m.ly, m.d50_nominal, column_size_d50);
    let (dx, dy) = (m.lx / nx as f64, m.ly / ny as f64);
    let mut z_top = Vec::with_capacity(frames.len() * nx * ny);
    let mut top_p = Vec::with_capacity(frames.len() * nx * ny);
    let mut empty = 0;
    let mut top = vec![f64::NEG_INFINITY; nx * ny];
    let mut who = vec![0usize; nx * ny];
    for k in frames {
        top.fill(f64::NEG_INFINITY);
        for p in 0..run.n {
            if run.fixed[p] {
                continue;
            }
            if !still.holds_at(run, k, p, u_th) {
                continue;
            }
            let x = run.pos_at(k, p);
            let ix = ((x[0].rem_euclid(m.lx) / dx) as usize).min(nx - 1);
            let iy = ((x[1].rem_euclid(m.ly) / dy) as usize).min(ny - 1);
            let zt = x[2] + 0.5 * run.diameter[p];
            let c = &mut top[iy * nx + ix];
            if zt > *c {
                *c = zt;
                who[iy * nx + ix] = p;
            }
        }
        for (&t, &p) in top.iter().zip(&who) {
            if t.is_finite() {
                z_top.push(t);
                top_p.push(p);
            } else {
                empty += 1;
            }
        }
    }
    BedSurface {
        nx,
        ny,
        dx,
        dy,
        z_top,
        top: top_p,
        empty,
    }
}

/// Bed-surface statistics over `frames` with columns of `column_size_d50`
/// d50 and `bins` histogram bins; grains are stationary below `u_th` (m/s).
/// Errors when no column has a stationary grain; other problems are
/// appended to `warnings`.
pub fn bed_stats(
    run: &RunData,
    frames: Range<usize>,
    u_th: f64,
    column_size_d50: f64,
    bins: usize,
    still: Stationary,
    warnings: &mut Vec<String>,
) -> Result<BedSummary> {
    let d50 = run.manifest.d50_nominal;
    let bed = bed_surface_read(run, frames, u_th, column_size_d50, still);
    if bed.z_top.is_empty() {
        bail!(
            "{}: no stationary particle in any column in the window (u_th = {u_th} m/s)",
            run.dir.display()
        );
    }
    if bed.empty > 0 {
        warnings.push(format!(
            "{} of {} column-frames had no stationary particle and were left out",
            bed.empty,
            bed.empty + bed.z_top.len()
        ));
    }
    let eta = stats::mean(&bed.z_top);
    let s_eta = MeanStd::of(&bed.z_top)?.std;
    let z_tilde: Vec<f64> = bed.z_top.iter().map(|z| eta - z).collect();
    let bed_hist = match Histogram::density(&z_tilde, bins) {
        Ok(h) => Some(h),
        Err(e) => {
            warnings.push(format!("bed-height histogram: {e}"));
            None
        }
    };
    let bed_fit = bed_hist.as_ref().and_then(|h| {
        match stats::fit_gaussian_histogram(h, s_eta.map(|s| (0.0, s))) {
            Ok(f) => Some(f),
            Err(e) => {
                warnings.push(format!("bed-height Gaussian fit: {e}"));
                None
            }
        }
    });
    Ok(BedSummary {
        nx: bed.nx,
        ny: bed.ny,
        column_dx: bed.dx,
        column_dy: bed.dy,
        samples: bed.z_top.len(),
        empty_column_frames: bed.empty,
        eta,
        eta_mm: eta * 1e3,
        s_eta,
        s_eta_d50: s_eta.map(|s| s / d50),
        histogram: bed_hist,
        gaussian: bed_fit,
        s_eta_fit_d50: bed_fit.map(|f| f.std / d50),
    })
}
