//! Block-bootstrap intervals of a run's Table 3 numbers (issue 17;
//! docs/analysis.md, "Intervals").
//!
//! The frames of the statistics window are resampled in circular blocks of
//! `block` frames; one resample carries everything measured at those frames
//! together: q* of the frame, its bed-surface samples (the column tops) and
//! the entrainment events triggered at it. Each replicate recomputes eta,
//! s_eta, the events' heights relative to the replicate's eta, their
//! histogram and Gaussian and Laplace fits, exactly as the analysis does, so
//! the intervals include the coupling of z~_e to eta and s_eta. The block is
//! [`BLOCK_TAU_FACTOR`] times the longest integrated correlation time of
//! the per-frame series (q*, the frame's mean bed height, its mean squared
//! deviation, its event count), at most a fifth of the window.

use serde::{Deserialize, Serialize};

use super::entrainment::EntrainmentScan;
use super::stats::{self, CorrelationTime, Histogram, Interval};
use super::summary::{BedSummary, Stationary};
use super::surface::bed_surface_read;
use crate::io::rundir::RunData;

/// Bootstrap resamples per interval.
pub const RESAMPLES: usize = 2000;
/// Seed of the bootstrap's random numbers (fixed: the intervals are
/// bit-reproducible).
pub const SEED: u64 = 0x0017_b007;
/// Block length in units of the longest integrated correlation time.
pub const BLOCK_TAU_FACTOR: f64 = 10.0;
/// At least this many blocks fit in the window (caps the block length).
pub const MIN_BLOCKS: usize = 5;

/// The measured correlation time of one per-frame series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SeriesTime {
    /// Integrated autocorrelation time (frames; Sokal's convention,
    /// 1/2 + sum rho(k)).
    pub tau_int_frames: f64,
    /// The same in seconds (times the output interval).
    pub tau_int_s: f64,
    /// Sokal's summation window (frames).
    pub window: usize,
    /// Whether the window condition was met (false: the series is too
    /// short to resolve its correlation).
    pub converged: bool,
}

impl SeriesTime {
    fn of(c: CorrelationTime, dt: f64) -> SeriesTime {
        SeriesTime {
            tau_int_frames: c.tau_int,
            tau_int_s: c.tau_int * dt,
            window: c.window,
            converged: c.converged,
        }
    }
}

/// Correlation times of the per-frame series behind Table 3.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CorrelationTimes {
    /// q* of the frame.
    pub q_star: SeriesTime,
    /// Mean of the frame's column tops (behind eta).
    pub eta: SeriesTime,
    /// Mean squared deviation of the frame's column tops from eta (behind
    /// s_eta).
    pub s_eta: SeriesTime,
    /// Entrainment events triggered at the frame (behind z~_e, s_e).
    pub events: SeriesTime,
}

/// 95 % block-bootstrap percentile intervals of the Table 3 numbers, in the
/// units of Table 3.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunIntervals {
    /// `"circular-block"`.
    pub method: String,
    /// Resamples drawn.
    pub resamples: usize,
    /// Seed of the resampling.
    pub seed: u64,
    /// Frames in the window (the series length).
    pub frames: usize,
    /// Block length (frames).
    pub block_frames: usize,
    /// Block length (s).
    pub block_s: f64,
    /// Whether the block was capped at frames / 5 below
    /// `BLOCK_TAU_FACTOR` x the longest correlation time (the intervals may
    /// then be too narrow).
    pub block_capped: bool,
    /// The correlation times measured.
    pub correlation: CorrelationTimes,
    /// q*_T.
    pub q_star: Option<Interval>,
    /// eta (mm).
    pub eta_mm: Option<Interval>,
    /// s_eta / d50.
    pub s_eta_d50: Option<Interval>,
    /// z~_e / d50 (Gaussian).
    pub z_e_d50: Option<Interval>,
    /// s_e / d50 (Gaussian).
    pub s_e_d50: Option<Interval>,
    /// z~_e / d50 (Laplace).
    pub z_e_laplace_d50: Option<Interval>,
    /// z~_e / s_eta.
    pub z_e_over_s_eta: Option<Interval>,
    /// Anything doubtful.
    pub warnings: Vec<String>,
}

/// What the analysis measured of one run, as the bootstrap needs it.
pub(crate) struct RunSeries<'a> {
    /// The run.
    pub run: &'a RunData,
    /// Window frames.
    pub frames: std::ops::Range<usize>,
    /// u_th (m/s).
    pub u_th: f64,
    /// Column size (d50).
    pub column_size_d50: f64,
    /// Stationary test of the bed surface.
    pub stationary: Stationary,
    /// Histogram bins.
    pub bins: usize,
    /// q* of every frame of the run.
    pub q_star: &'a [f64],
    /// The bed statistics (the estimates).
    pub bed: &'a BedSummary,
    /// The entrainment estimates (z~_e, s_e...).
    pub entrainment: &'a super::summary::EntrainmentSummary,
    /// The events.
    pub scan: &'a EntrainmentScan,
}

/// One frame's contribution.
struct Frame {
    q: f64,
    count: f64,
    /// Sum of (z_top - eta0).
    s1: f64,
    /// Sum of (z_top - eta0)^2.
    s2: f64,
    /// Event heights eta0 - z~ (m) of the events triggered here.
    events: Vec<f64>,
}

/// Block-bootstrap intervals of the run's Table 3 numbers (see the module
/// text); `resamples` replicates.
pub(crate) fn run_intervals(s: &RunSeries<'_>, resamples: usize) -> RunIntervals {
    use rand::SeedableRng;
    let m = &s.run.manifest;
    let d50 = m.d50_nominal;
    let dt = m.output_interval;
    let eta0 = s.bed.eta;
    let mut frames: Vec<Frame> = s
        .frames
        .clone()
        .map(|k| {
            let b = bed_surface_read(s.run, k..k + 1, s.u_th, s.column_size_d50, s.stationary);
            Frame {
                q: s.q_star[k],
                count: b.z_top.len() as f64,
                s1: b.z_top.iter().map(|z| z - eta0).sum(),
                s2: b.z_top.iter().map(|z| (z - eta0) * (z - eta0)).sum(),
                events: Vec::new(),
            }
        })
        .collect();
    for e in &s.scan.events {
        if let Some(f) = e.frame.checked_sub(s.frames.start) {
            if let Some(fr) = frames.get_mut(f) {
                fr.events.push(eta0 - e.z_tilde);
            }
        }
    }
    let n = frames.len();
    let series = |f: &dyn Fn(&Frame) -> f64| -> Vec<f64> { frames.iter().map(f).collect() };
    let mean_sq = |f: &Frame| if f.count > 0.0 { f.s2 / f.count } else { 0.0 };
    let correlation = CorrelationTimes {
        q_star: SeriesTime::of(stats::integrated_time(&series(&|f| f.q)), dt),
        eta: SeriesTime::of(
            stats::integrated_time(&series(&|f| {
                if f.count > 0.0 {
                    f.s1 / f.count
                } else {
                    0.0
                }
            })),
            dt,
        ),
        s_eta: SeriesTime::of(stats::integrated_time(&series(&mean_sq)), dt),
        events: SeriesTime::of(
            stats::integrated_time(&series(&|f| f.events.len() as f64)),
            dt,
        ),
    };
    let c = &correlation;
    let longest = [c.q_star, c.eta, c.s_eta, c.events]
        .iter()
        .map(|t| t.tau_int_frames)
        .fold(0.5, f64::max);
    let want = (BLOCK_TAU_FACTOR * longest).ceil() as usize;
    let cap = (n / MIN_BLOCKS).max(1);
    let block = want.clamp(1, cap);
    let mut warnings = Vec::new();
    if want > cap {
        warnings.push(format!(
            "block of {want} frames ({BLOCK_TAU_FACTOR} x the longest correlation time, {longest:.1} frames) capped at {cap} frames (a fifth of the window): the intervals may be too narrow"
        ));
    }
    for (name, t) in [
        ("q*", c.q_star),
        ("eta", c.eta),
        ("s_eta", c.s_eta),
        ("events", c.events),
    ] {
        if !t.converged {
            warnings.push(format!(
                "the correlation time of the {name} series is not resolved in {n} frames (Sokal's window did not close): it is a lower estimate"
            ));
        }
    }

    let mut rng = rand_pcg::Pcg64::seed_from_u64(SEED);
    let mut reps: [Vec<f64>; 7] = Default::default();
    let mut z = Vec::new();
    for _ in 0..resamples {
        let w = stats::circular_block_weights(n, block, &mut rng);
        let (mut q, mut cnt, mut s1, mut s2) = (0.0, 0.0, 0.0, 0.0);
        for (f, &wi) in frames.iter().zip(&w) {
            let wf = f64::from(wi);
            q += wf * f.q;
            cnt += wf * f.count;
            s1 += wf * f.s1;
            s2 += wf * f.s2;
        }
        reps[0].push(q / n as f64);
        let m1 = s1 / cnt;
        let eta = eta0 + m1;
        let s_eta = ((s2 - cnt * m1 * m1) / (cnt - 1.0)).sqrt();
        reps[1].push(eta * 1e3);
        reps[2].push(s_eta / d50);
        z.clear();
        for (f, &wi) in frames.iter().zip(&w) {
            for &h in &f.events {
                z.extend(std::iter::repeat_n(eta - h, wi as usize));
            }
        }
        let (g, l) = fit_events(&z, s_eta, s.bins);
        reps[3].push(g.map_or(f64::NAN, |g| g.0 / d50));
        reps[4].push(g.map_or(f64::NAN, |g| g.1 / d50));
        reps[5].push(l.map_or(f64::NAN, |l| l / d50));
        reps[6].push(g.map_or(f64::NAN, |g| g.0 / s_eta));
    }
    let e = s.entrainment;
    let est = [
        Some(s.q_star[s.frames.clone()].iter().sum::<f64>() / n as f64),
        Some(s.bed.eta_mm),
        s.bed.s_eta_d50,
        e.z_e_d50,
        e.s_e_d50,
        e.z_e_laplace_d50,
        e.z_e_over_s_eta,
    ];
    let iv: Vec<Option<Interval>> = est
        .iter()
        .zip(&reps)
        .map(|(v, r)| v.and_then(|v| stats::percentile_interval(v, r)))
        .collect();
    let failed = reps[3].iter().filter(|v| !v.is_finite()).count();
    if failed > 0 && e.z_e_d50.is_some() {
        warnings.push(format!(
            "the entrainment fit failed on {failed} of {resamples} resamples (left out of the intervals)"
        ));
    }
    RunIntervals {
        method: "circular-block".into(),
        resamples,
        seed: SEED,
        frames: n,
        block_frames: block,
        block_s: block as f64 * dt,
        block_capped: want > cap,
        correlation,
        q_star: iv[0],
        eta_mm: iv[1],
        s_eta_d50: iv[2],
        z_e_d50: iv[3],
        s_e_d50: iv[4],
        z_e_laplace_d50: iv[5],
        z_e_over_s_eta: iv[6],
        warnings,
    }
}

/// The analysis's entrainment fits of heights `z` (m): the Gaussian's
/// (mean, std) started from the moments, and the Laplace offset with scale
/// `s_eta` (m).
fn fit_events(z: &[f64], s_eta: f64, bins: usize) -> (Option<(f64, f64)>, Option<f64>) {
    let Ok(h) = Histogram::density(z, bins) else {
        return (None, None);
    };
    let start = stats::MeanStd::of(z)
        .ok()
        .and_then(|m| m.std.map(|s| (m.mean, s)));
    let g = stats::fit_gaussian_histogram(&h, start)
        .ok()
        .map(|g| (g.mean, g.std));
    let l = stats::fit_laplace_offset(&h.centres(), &h.density, s_eta)
        .ok()
        .map(|l| l.offset);
    (g, l)
}
