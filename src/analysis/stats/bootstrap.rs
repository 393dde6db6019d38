//! Correlation times and the circular block bootstrap (docs/analysis.md,
//! "Intervals").
//!
//! Conventions: the integrated autocorrelation time of a stationary series
//! is tau_int = 1/2 + sum_{k>=1} rho(k) in samples (Sokal's convention), so
//! that the variance of the mean of n samples is 2 tau_int sigma^2 / n; an
//! AR(1) series x_t = phi x_{t-1} + e_t has tau_int = (1 + phi) / (2 (1 - phi)).

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::{mean, std_dev};

/// The integrated autocorrelation time of a series, with Sokal's automatic
/// window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CorrelationTime {
    /// tau_int = 1/2 + sum_{k=1}^{M} rho(k) (samples), at least 1/2.
    pub tau_int: f64,
    /// The summation window M (samples).
    pub window: usize,
    /// Whether the window condition M >= c tau_int(M) was met before
    /// M reached n/2 (false: the series is too short to resolve its
    /// correlation; tau_int is then a lower estimate).
    pub converged: bool,
    /// Number of samples.
    pub n: usize,
}

/// Sokal's window constant c of [`integrated_time`] (M >= c tau_int).
pub const SOKAL_C: f64 = 5.0;

/// Integrated autocorrelation time of `x` (samples): the autocorrelation
/// rho(k) = gamma(k)/gamma(0) with gamma(k) = sum_t (x_t - m)(x_{t+k} - m)/n,
/// summed up to the smallest M with M >= 5 tau_int(M) (Sokal 1997), at most
/// n/2. A constant or too short series (n < 4) gives tau_int = 1/2 (no
/// measurable correlation), `converged` false for n < 4.
pub fn integrated_time(x: &[f64]) -> CorrelationTime {
    let n = x.len();
    let out = |tau_int: f64, window: usize, converged: bool| CorrelationTime {
        tau_int,
        window,
        converged,
        n,
    };
    if n < 4 {
        return out(0.5, 0, false);
    }
    let m = mean(x);
    let d: Vec<f64> = x.iter().map(|v| v - m).collect();
    let g0: f64 = d.iter().map(|v| v * v).sum::<f64>() / n as f64;
    if !(g0 > 0.0) {
        return out(0.5, 0, true);
    }
    let mut tau = 0.5;
    let max = n / 2;
    for k in 1..=max {
        let g: f64 = d[..n - k]
            .iter()
            .zip(&d[k..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / n as f64;
        tau += g / g0;
        if k as f64 >= SOKAL_C * tau {
            return out(tau.max(0.5), k, true);
        }
    }
    out(tau.max(0.5), max, false)
}

/// Indices of one circular block bootstrap resample of a series of `n`
/// samples: blocks of `block` consecutive indices (wrapping from n-1 to 0)
/// starting at uniform random points, concatenated and cut to n. Also
/// returns nothing for n = 0.
pub fn circular_block_resample<R: Rng>(n: usize, block: usize, rng: &mut R) -> Vec<usize> {
    let block = block.clamp(1, n.max(1));
    let mut idx = Vec::with_capacity(n + block);
    while idx.len() < n {
        let s = rng.gen_range(0..n);
        idx.extend((0..block).map(|j| (s + j) % n));
    }
    idx.truncate(n);
    idx
}

/// How often each of the `n` samples appears in a circular block resample
/// (the weights of [`circular_block_resample`]'s indices).
pub fn circular_block_weights<R: Rng>(n: usize, block: usize, rng: &mut R) -> Vec<u32> {
    let mut w = vec![0u32; n];
    for i in circular_block_resample(n, block, rng) {
        w[i] += 1;
    }
    w
}

/// A bootstrap percentile interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// The estimate from the data themselves (unit of the quantity).
    pub estimate: f64,
    /// Lower end: the 2.5th percentile of the replicates.
    pub lo: f64,
    /// Upper end: the 97.5th percentile of the replicates.
    pub hi: f64,
    /// Standard deviation of the replicates (the bootstrap standard error).
    pub se: f64,
    /// Replicates that gave a value (a fit may fail on a resample).
    pub replicates: usize,
}

impl Interval {
    /// Whether `v` lies in [lo, hi].
    pub fn contains(&self, v: f64) -> bool {
        self.lo <= v && v <= self.hi
    }
}

/// The `p`-quantile (0 <= p <= 1) of ascending `sorted` by linear
/// interpolation between order statistics (type 7 of Hyndman & Fan, R's
/// default); NaN for an empty slice.
pub fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let h = p.clamp(0.0, 1.0) * (n - 1) as f64;
            let i = (h.floor() as usize).min(n - 2);
            let f = h - i as f64;
            sorted[i] + f * (sorted[i + 1] - sorted[i])
        }
    }
}

/// The 95 % percentile interval of the finite `replicates` around
/// `estimate`; None when fewer than 20 replicates are finite or the
/// estimate is not finite.
pub fn percentile_interval(estimate: f64, replicates: &[f64]) -> Option<Interval> {
    let mut r: Vec<f64> = replicates
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    if r.len() < 20 || !estimate.is_finite() {
        return None;
    }
    r.sort_by(f64::total_cmp);
    Some(Interval {
        estimate,
        lo: quantile_sorted(&r, 0.025),
        hi: quantile_sorted(&r, 0.975),
        se: std_dev(&r),
        replicates: r.len(),
    })
}

/// A standard normal deviate (Box-Muller; one of the pair).
pub fn standard_normal<R: Rng>(rng: &mut R) -> f64 {
    let u1: f64 = 1.0 - rng.gen::<f64>();
    let u2: f64 = rng.gen::<f64>();
    (-2.0 * libm::log(u1)).sqrt() * libm::cos(2.0 * std::f64::consts::PI * u2)
}

/// Parametric bootstrap of a fit: `resamples` times, draw every data value
/// `values[i] + se[i] z` (z standard normal, independent), and call `fit`
/// on the draws. Returns, for each of the `n_params` fitted parameters, its
/// replicates (NaN where `fit` gave None or a non-finite value).
pub fn parametric_replicates<R: Rng>(
    values: &[f64],
    se: &[f64],
    resamples: usize,
    n_params: usize,
    rng: &mut R,
    mut fit: impl FnMut(&[f64]) -> Option<Vec<f64>>,
) -> Vec<Vec<f64>> {
    let mut out = vec![Vec::with_capacity(resamples); n_params];
    let mut y = vec![0.0; values.len()];
    for _ in 0..resamples {
        for ((yi, v), s) in y.iter_mut().zip(values).zip(se) {
            *yi = v + s * standard_normal(rng);
        }
        let p = fit(&y);
        for (j, o) in out.iter_mut().enumerate() {
            o.push(
                p.as_ref()
                    .and_then(|p| p.get(j).copied())
                    .filter(|v| v.is_finite())
                    .unwrap_or(f64::NAN),
            );
        }
    }
    out
}
