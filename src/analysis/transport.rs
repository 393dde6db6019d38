//! Transport rate (eqs. 12-14): q and q* per frame, the statistics window,
//! and the transport statistics of a run.

use std::ops::Range;

use anyhow::Result;

use super::stats::{self, MeanStd};
use super::summary::TransportSummary;
use crate::io::rundir::RunData;

/// Transport rate per frame: q = sum_p V_p u_x,p / (Lx Ly) (m^2/s, eq. 12)
/// over all particles (fixed ones included; their velocity is zero) and
/// q* = q / (sqrt((s-1) g d50) d50) (eq. 13). Returns (q, q*).
pub fn transport_series(run: &RunData) -> (Vec<f64>, Vec<f64>) {
    let m = &run.manifest;
    let vol: Vec<f64> = run
        .diameter
        .iter()
        .map(|d| std::f64::consts::PI * d * d * d / 6.0)
        .collect();
    let scale = ((m.s() - 1.0) * m.g * m.d50_nominal).sqrt() * m.d50_nominal;
    let mut q = Vec::with_capacity(run.frames());
    for k in 0..run.frames() {
        let mut sum = 0.0;
        for (p, v) in vol.iter().enumerate() {
            sum += v * run.vel[(k * run.n + p) * 3];
        }
        q.push(sum / (m.lx * m.ly));
    }
    let qs = q.iter().map(|v| v / scale).collect();
    (q, qs)
}

/// Frames whose time lies in [t0, t1] (with a tolerance of 1e-6 of the
/// output interval), assuming ascending times.
pub fn window_frames(time: &[f64], t0: f64, t1: f64, interval: f64) -> Range<usize> {
    let eps = 1e-6 * interval;
    let a = time
        .iter()
        .position(|&t| t >= t0 - eps)
        .unwrap_or(time.len());
    let b = time
        .iter()
        .rposition(|&t| t <= t1 + eps)
        .map_or(0, |i| i + 1);
    a..b.max(a)
}

/// The per-frame series behind the transport statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct TransportData {
    /// q per frame (m^2/s, eq. 12).
    pub q: Vec<f64>,
    /// q* per frame (dimensionless, eq. 13).
    pub q_star: Vec<f64>,
    /// Running mean of q* from t_s on (NaN before t_s), per frame.
    pub running_mean: Vec<f64>,
    /// The statistics.
    pub summary: TransportSummary,
}

/// Transport statistics over `frames` (eq. 14): mean and std of q*, mean
/// q, mean number of moving grains (u_x >= `u_th`, m/s, not fixed), and
/// the largest difference to `series_q_star` = (times s, q*) of
/// `series.csv` when it has the same frames. `t_start` (s) starts the
/// running mean. Warnings are appended to `warnings`.
pub fn transport_stats(
    run: &RunData,
    frames: Range<usize>,
    u_th: f64,
    t_start: f64,
    series_q_star: Option<(Vec<f64>, Vec<f64>)>,
    warnings: &mut Vec<String>,
) -> Result<TransportData> {
    let m = &run.manifest;
    let (q, q_star) = transport_series(run);
    let qw = &q_star[frames.clone()];
    let qms = MeanStd::of(qw)?;
    let moving: Vec<f64> = frames
        .clone()
        .map(|k| {
            (0..run.n)
                .filter(|&p| !run.fixed[p] && run.vel_at(k, p)[0] >= u_th)
                .count() as f64
        })
        .collect();
    let series_diff = series_q_star.and_then(|(t, qs)| {
        (t.len() == run.frames()
            && t.iter()
                .zip(&run.time)
                .all(|(a, b)| (a - b).abs() <= 1e-6 * m.output_interval.max(1e-12) + 1e-9))
        .then(|| {
            qs.iter()
                .zip(&q_star)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        })
    });
    if let Some(d) = series_diff {
        if d > 1e-3 * qms.mean.abs().max(1e-6) {
            warnings.push(format!(
                "series.csv q_star differs from the snapshots' q* by up to {d:.3e}"
            ));
        }
    }
    let summary = TransportSummary {
        q_star_mean: qms.mean,
        q_star_std: qms.std,
        n_frames: qms.n,
        q_mean: stats::mean(&q[frames.clone()]),
        first_time: run.time[frames.start],
        last_time: run.time[frames.end - 1],
        moving_mean: stats::mean(&moving),
        series_csv_max_abs_diff: series_diff,
    };
    let mut running_mean = Vec::with_capacity(run.frames());
    let (mut acc, mut cnt) = (0.0, 0usize);
    for (t, qk) in run.time.iter().zip(&q_star) {
        if *t >= t_start - 1e-6 * m.output_interval {
            acc += qk;
            cnt += 1;
            running_mean.push(acc / cnt as f64);
        } else {
            running_mean.push(f64::NAN);
        }
    }
    Ok(TransportData {
        q,
        q_star,
        running_mean,
        summary,
    })
}
