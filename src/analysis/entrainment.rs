//! Entrainment (section 4.3, eq. 19): the events, their heights relative
//! to the mean bed, the histogram and its Gaussian and Laplace fits.

use std::ops::Range;

use super::stats::{self, GaussianFit, Histogram, LaplaceFit, MeanStd};
use super::summary::{EntrainmentSummary, HeightRef};
use crate::io::rundir::RunData;

/// One entrainment event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EntrainmentEvent {
    /// Particle index.
    pub particle: usize,
    /// Frame k at which it was stationary and about to move.
    pub frame: usize,
    /// Time of frame k (s).
    pub time: f64,
    /// Centre at frame k (m).
    pub pos: [f64; 3],
    /// Unwrapped streamwise displacement over the look-ahead (m).
    pub displacement: f64,
    /// z~ = eta - (z + r) (top) or eta - z (centre) at frame k (m).
    pub z_tilde: f64,
}

/// The result of the entrainment scan.
#[derive(Debug, Clone, PartialEq)]
pub struct EntrainmentScan {
    /// Events in the window, ordered by particle then frame.
    pub events: Vec<EntrainmentEvent>,
    /// Window frames k that had a frame k + lag to look ahead to.
    pub frames_examined: usize,
}

/// Look-ahead in frames for `dt` seconds: round(dt / interval), at least 1,
/// where the interval is the median spacing of `time` (or `fallback`).
pub fn lag_frames(time: &[f64], dt: f64, fallback: f64) -> usize {
    let mut d: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
    let interval = if d.is_empty() {
        fallback
    } else {
        d.sort_by(f64::total_cmp);
        d[d.len() / 2]
    };
    ((dt / interval).round() as usize).max(1)
}

/// Entrainment events (section 4.3, eq. 19). A non-fixed particle is
/// entrained at frame k when it is stationary there (u_x < u_th) and its
/// unwrapped streamwise displacement (x + image_x Lx) from frame k to frame
/// k + lag is at least u_th * (t_{k+lag} - t_k). It is counted once per
/// excursion: after an event it is re-armed only at a frame where it is
/// stationary and does *not* meet the displacement criterion (it has come to
/// rest). The state machine runs from the first frame so that history
/// before the window is respected; events are reported for k in `window`
/// with k + lag inside the data.
pub fn entrainment_events(
    run: &RunData,
    u_th: f64,
    window: Range<usize>,
    lag: usize,
    eta: f64,
    height_ref: HeightRef,
) -> EntrainmentScan {
    let f = run.frames();
    let last = f.saturating_sub(lag); // frames k < last have k + lag < f
    let mut events = Vec::new();
    for p in 0..run.n {
        if run.fixed[p] {
            continue;
        }
        let mut armed = true;
        for k in 0..last.min(window.end) {
            let stationary = run.vel_at(k, p)[0] < u_th;
            if !stationary {
                continue;
            }
            let dxp = run.x_unwrapped(k + lag, p) - run.x_unwrapped(k, p);
            let need = u_th * (run.time[k + lag] - run.time[k]);
            let go = dxp >= need;
            if !go {
                armed = true;
                continue;
            }
            if armed {
                armed = false;
                if window.contains(&k) {
                    let x = run.pos_at(k, p);
                    let h = match height_ref {
                        HeightRef::Top => x[2] + 0.5 * run.diameter[p],
                        HeightRef::Centre => x[2],
                    };
                    events.push(EntrainmentEvent {
                        particle: p,
                        frame: k,
                        time: run.time[k],
                        pos: x,
                        displacement: dxp,
                        z_tilde: eta - h,
                    });
                }
            }
        }
    }
    let frames_examined = window.start.min(last)..window.end.min(last);
    EntrainmentScan {
        events,
        frames_examined: frames_examined.len(),
    }
}

/// Entrainment statistics over `frames` with a look-ahead of `entrain_dt`
/// (s), threshold `u_th` (m/s), heights relative to the mean bed `eta` (m,
/// with s_eta in m for the Laplace fit) from `height_ref`, and `bins`
/// histogram bins. Returns the statistics and the events; problems are
/// appended to `warnings`.
#[allow(clippy::too_many_arguments)]
pub fn entrainment_stats(
    run: &RunData,
    frames: Range<usize>,
    u_th: f64,
    entrain_dt: f64,
    (eta, s_eta): (f64, Option<f64>),
    height_ref: HeightRef,
    bins: usize,
    warnings: &mut Vec<String>,
) -> (EntrainmentSummary, EntrainmentScan) {
    let m = &run.manifest;
    let d50 = m.d50_nominal;
    let lag = lag_frames(&run.time, entrain_dt, m.output_interval);
    let lag_time = if run.frames() > lag {
        run.time[lag] - run.time[0]
    } else {
        lag as f64 * m.output_interval
    };
    if (lag_time - entrain_dt).abs() > 0.25 * entrain_dt {
        warnings.push(format!(
            "entrainment look-ahead is {lag} frames = {lag_time} s, not the requested {entrain_dt} s"
        ));
    }
    let scan = entrainment_events(run, u_th, frames, lag, eta, height_ref);
    let ez: Vec<f64> = scan.events.iter().map(|e| e.z_tilde).collect();
    if ez.len() < 30 {
        warnings.push(format!(
            "only {} entrainment events: the entrainment fits are unreliable",
            ez.len()
        ));
    }
    let e_mom = MeanStd::of(&ez).ok();
    let (e_hist, e_gauss, e_lap) = fit_heights(&ez, e_mom, s_eta, bins, warnings);
    let better = match (e_gauss, e_lap) {
        (Some(g), Some(l)) => Some(
            if g.goodness.rms <= l.goodness.rms {
                "gaussian"
            } else {
                "laplace"
            }
            .to_string(),
        ),
        _ => None,
    };
    let area_time = m.lx * m.ly * scan.frames_examined as f64 * m.output_interval;
    let summary = EntrainmentSummary {
        lag_frames: lag,
        lag_time,
        min_displacement: u_th * lag_time,
        frames_examined: scan.frames_examined,
        events: scan.events.len(),
        rate_per_m2_s: (area_time > 0.0).then(|| scan.events.len() as f64 / area_time),
        moments: e_mom,
        histogram: e_hist,
        gaussian: e_gauss,
        laplace: e_lap,
        z_e_d50: e_gauss.map(|g| g.mean / d50),
        s_e_d50: e_gauss.map(|g| g.std / d50),
        z_e_laplace_d50: e_lap.map(|l| l.offset / d50),
        z_e_over_s_eta: match (e_gauss, s_eta) {
            (Some(g), Some(s)) if s > 0.0 => Some(g.mean / s),
            _ => None,
        },
        better_fit: better,
    };
    (summary, scan)
}

/// Histogram of the entrainment heights `ez` (m) and its Gaussian (started
/// from the moments) and Laplace (offset, with the bed's s_eta) fits.
fn fit_heights(
    ez: &[f64],
    e_mom: Option<MeanStd>,
    s_eta: Option<f64>,
    bins: usize,
    warnings: &mut Vec<String>,
) -> (Option<Histogram>, Option<GaussianFit>, Option<LaplaceFit>) {
    let e_hist = if ez.is_empty() {
        None
    } else {
        match Histogram::density(ez, bins) {
            Ok(h) => Some(h),
            Err(e) => {
                warnings.push(format!("entrainment histogram: {e}"));
                None
            }
        }
    };
    let e_gauss = e_hist.as_ref().and_then(|h| {
        let start = e_mom.and_then(|m| m.std.map(|s| (m.mean, s)));
        match stats::fit_gaussian_histogram(h, start) {
            Ok(f) => Some(f),
            Err(e) => {
                warnings.push(format!("entrainment Gaussian fit: {e}"));
                None
            }
        }
    });
    let e_lap = match (e_hist.as_ref(), s_eta) {
        (Some(h), Some(s)) => match stats::fit_laplace_offset(&h.centres(), &h.density, s) {
            Ok(f) => Some(f),
            Err(e) => {
                warnings.push(format!("entrainment Laplace fit: {e}"));
                None
            }
        },
        _ => None,
    };
    (e_hist, e_gauss, e_lap)
}
