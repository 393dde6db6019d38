//! Entrainment (section 4.3, eq. 19): the events, their heights relative
//! to the mean bed, the histogram and its Gaussian and Laplace fits.

use std::ops::Range;

use super::stats::{self, GaussianFit, Histogram, LaplaceFit, MeanStd};
use super::summary::{EntrainTest, EntrainmentSummary, EventFrame, HeightRef, Stationary};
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

/// How the entrainment scan reads the data (docs/analysis.md, "Readings").
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ScanReading {
    /// Height reference point.
    pub height_ref: HeightRef,
    /// Frame of the height.
    pub event_frame: EventFrame,
    /// Stationary test.
    pub stationary: Stationary,
    /// Entrainment test.
    pub test: EntrainTest,
}

impl ScanReading {
    /// The reading that `params` ask for.
    pub fn of(params: &super::summary::AnalysisParams) -> Self {
        ScanReading {
            height_ref: params.height_ref,
            event_frame: params.event_frame,
            stationary: params.stationary,
            test: params.entrain_test,
        }
    }
}

/// Entrainment events (section 4.3, eq. 19) with the default reading but
/// for the height reference; see [`entrainment_events_read`].
pub fn entrainment_events(
    run: &RunData,
    u_th: f64,
    window: Range<usize>,
    lag: usize,
    eta: f64,
    height_ref: HeightRef,
) -> EntrainmentScan {
    let r = ScanReading {
        height_ref,
        ..Default::default()
    };
    entrainment_events_read(run, u_th, window, lag, eta, &r)
}

/// Entrainment events (section 4.3, eq. 19). A non-fixed particle is
/// entrained at frame k when it is stationary there (u_x < u_th, or the
/// reading's test) and its unwrapped streamwise displacement (x + image_x
/// Lx) from frame k to frame k + lag (or its path length over those frames)
/// is at least u_th * (t_{k+lag} - t_k). It is counted once per excursion:
/// after an event it is re-armed only at a frame where it is stationary and
/// does *not* meet the displacement criterion (it has come to rest). The
/// state machine runs from the first frame so that history before the
/// window is respected; events are reported for k in `window` with k + lag
/// inside the data. Its height is read at the reading's frame.
pub fn entrainment_events_read(
    run: &RunData,
    u_th: f64,
    window: Range<usize>,
    lag: usize,
    eta: f64,
    reading: &ScanReading,
) -> EntrainmentScan {
    let f = run.frames();
    let last = f.saturating_sub(lag); // frames k < last have k + lag < f
    let mut events = Vec::new();
    let still = |k: usize, p: usize| reading.stationary.holds_at(run, k, p, u_th);
    for p in 0..run.n {
        if run.fixed[p] {
            continue;
        }
        let r = 0.5 * run.diameter[p];
        let height = |k: usize| reading.height_ref.of(run.pos_at(k, p)[2], r);
        let mut armed = true;
        for k in 0..last.min(window.end) {
            if !still(k, p) {
                continue;
            }
            let dxp = match reading.test {
                EntrainTest::Net => run.x_unwrapped(k + lag, p) - run.x_unwrapped(k, p),
                EntrainTest::Path => (k..k + lag)
                    .map(|j| (run.x_unwrapped(j + 1, p) - run.x_unwrapped(j, p)).abs())
                    .sum(),
            };
            let need = u_th * (run.time[k + lag] - run.time[k]);
            let go = dxp >= need;
            if !go {
                armed = true;
                continue;
            }
            if armed {
                armed = false;
                if window.contains(&k) {
                    // the first frame seen moving after k, within the look-ahead
                    let moving = (k + 1..=k + lag).find(|&j| !still(j, p));
                    let h = match reading.event_frame {
                        EventFrame::Trigger => height(k),
                        EventFrame::LastStationary => height(moving.map_or(k + lag, |j| j - 1)),
                        EventFrame::FirstMoving => height(moving.unwrap_or(k + lag)),
                        EventFrame::MaxBefore => (k.saturating_sub(lag)..=k)
                            .map(height)
                            .fold(f64::NEG_INFINITY, f64::max),
                        EventFrame::MeanBefore => {
                            let js = k.saturating_sub(lag)..=k;
                            let n = js.clone().count() as f64;
                            js.map(height).sum::<f64>() / n
                        }
                    };
                    events.push(EntrainmentEvent {
                        particle: p,
                        frame: k,
                        time: run.time[k],
                        pos: run.pos_at(k, p),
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
/// with s_eta in m for the Laplace fit) read as `reading` says, and `bins`
/// histogram bins. Returns the statistics and the events; problems are
/// appended to `warnings`.
#[allow(clippy::too_many_arguments)]
pub fn entrainment_stats(
    run: &RunData,
    frames: Range<usize>,
    u_th: f64,
    entrain_dt: f64,
    (eta, s_eta): (f64, Option<f64>),
    reading: &ScanReading,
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
    let scan = entrainment_events_read(run, u_th, frames, lag, eta, reading);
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
