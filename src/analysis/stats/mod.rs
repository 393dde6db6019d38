//! Pure statistics on plain slices: moments, probability-density histograms,
//! least-squares fits of the Gaussian (eqs. 4, 20b) and Laplace (eq. 20a)
//! densities, goodness of fit, straight-line and Levenberg-Marquardt
//! non-linear least squares, and the across-run fits of eq. 15 (transport)
//! and eq. 18 (bed roughness), plus Brownlie's reference Shields number.
//!
//! Units: every function is unit-agnostic unless stated; a density has the
//! inverse unit of its variable (a histogram of heights in m has densities in
//! 1/m). Non-finite inputs are skipped where stated.
//!
//! Files: moments, histograms, densities and goodness of fit here; least
//! squares (linear, Levenberg-Marquardt) in `lsq.rs`; density fits and the
//! across-run fits (eqs. 15, 18, Brownlie) in `fits.rs`; correlation times
//! and the block bootstrap in `bootstrap.rs`.

use serde::{Deserialize, Serialize};

mod bootstrap;
mod fits;
mod lsq;
#[cfg(test)]
mod tests;

pub use bootstrap::*;
pub use fits::*;
pub use lsq::*;

/// Errors of the statistics routines.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum StatsError {
    /// Not enough (finite) data points for the requested estimate.
    #[error("{what}: need at least {need} data points, got {got}")]
    TooFew {
        what: &'static str,
        need: usize,
        got: usize,
    },
    /// The data do not determine the estimate (all equal, singular matrix...).
    #[error("{0}")]
    Degenerate(String),
    /// Input slices of different lengths.
    #[error("{what}: x has {nx} values but y has {ny}")]
    LengthMismatch {
        what: &'static str,
        nx: usize,
        ny: usize,
    },
}

// ---------------------------------------------------------------------------
// Moments
// ---------------------------------------------------------------------------

/// Arithmetic mean of `x` (same unit as `x`); NaN for an empty slice.
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    x.iter().sum::<f64>() / x.len() as f64
}

/// Sample standard deviation of `x` with the n-1 (Bessel) denominator (same
/// unit as `x`); NaN for fewer than two values. Two-pass, so it is accurate
/// for data with a large offset (bed heights of ~36 mm varying by ~2 mm).
pub fn std_dev(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return f64::NAN;
    }
    let m = mean(x);
    let ss: f64 = x.iter().map(|v| (v - m) * (v - m)).sum();
    (ss / (x.len() - 1) as f64).sqrt()
}

/// Mean, sample standard deviation (n-1) and count of a data set; the
/// moment estimates of a Gaussian's (mean, std).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeanStd {
    /// Arithmetic mean (unit of the data).
    pub mean: f64,
    /// Sample standard deviation, n-1 denominator (unit of the data); NaN
    /// (serialised as null) for fewer than two values.
    pub std: Option<f64>,
    /// Number of values.
    pub n: usize,
}

impl MeanStd {
    /// Moments of `x`. Errors on an empty slice.
    pub fn of(x: &[f64]) -> Result<MeanStd, StatsError> {
        if x.is_empty() {
            return Err(StatsError::TooFew {
                what: "mean",
                need: 1,
                got: 0,
            });
        }
        let s = std_dev(x);
        Ok(MeanStd {
            mean: mean(x),
            std: s.is_finite().then_some(s),
            n: x.len(),
        })
    }
}

/// Running (cumulative) mean: element k is the mean of `x[0..=k]`.
pub fn running_mean(x: &[f64]) -> Vec<f64> {
    let mut s = 0.0;
    x.iter()
        .enumerate()
        .map(|(k, v)| {
            s += v;
            s / (k + 1) as f64
        })
        .collect()
}

// ---------------------------------------------------------------------------
// Histograms
// ---------------------------------------------------------------------------

/// A histogram with equal bins normalised as a probability density:
/// `density[i] = counts[i] / (n * width)`, so that the densities integrate to
/// one over `[lo, hi]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Histogram {
    /// Lower edge of the first bin (unit of the data).
    pub lo: f64,
    /// Upper edge of the last bin (unit of the data).
    pub hi: f64,
    /// Bin width (unit of the data).
    pub width: f64,
    /// Number of values per bin.
    pub counts: Vec<usize>,
    /// Probability density per bin (inverse unit of the data).
    pub density: Vec<f64>,
    /// Number of values binned.
    pub n: usize,
}

impl Histogram {
    /// Build a density histogram of the finite values of `x` with `bins`
    /// equal bins from min(x) to max(x) (the paper's convention: "10 bins of
    /// equal width ranging from the lowest to highest values"). The maximum
    /// falls in the last bin. Errors for no finite data, zero bins, or all
    /// values equal.
    pub fn density(x: &[f64], bins: usize) -> Result<Histogram, StatsError> {
        let finite: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
        if finite.is_empty() {
            return Err(StatsError::TooFew {
                what: "histogram",
                need: 1,
                got: 0,
            });
        }
        let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Histogram::density_in(&finite, bins, lo, hi)
    }

    /// Density histogram of the finite values of `x` in `[lo, hi]` (values
    /// outside are ignored and not counted in `n`).
    pub fn density_in(x: &[f64], bins: usize, lo: f64, hi: f64) -> Result<Histogram, StatsError> {
        if bins == 0 {
            return Err(StatsError::Degenerate("histogram with zero bins".into()));
        }
        if !(hi > lo) || !lo.is_finite() || !hi.is_finite() {
            return Err(StatsError::Degenerate(format!(
                "histogram range [{lo}, {hi}] is empty (all values equal?)"
            )));
        }
        let width = (hi - lo) / bins as f64;
        let mut counts = vec![0usize; bins];
        let mut n = 0;
        for &v in x {
            if !v.is_finite() || v < lo || v > hi {
                continue;
            }
            let i = (((v - lo) / width).floor() as usize).min(bins - 1);
            counts[i] += 1;
            n += 1;
        }
        if n == 0 {
            return Err(StatsError::TooFew {
                what: "histogram",
                need: 1,
                got: 0,
            });
        }
        let density = counts
            .iter()
            .map(|&c| c as f64 / (n as f64 * width))
            .collect();
        Ok(Histogram {
            lo,
            hi,
            width,
            counts,
            density,
            n,
        })
    }

    /// Bin centres (unit of the data).
    pub fn centres(&self) -> Vec<f64> {
        (0..self.counts.len())
            .map(|i| self.lo + (i as f64 + 0.5) * self.width)
            .collect()
    }

    /// Lower bin edges (unit of the data).
    pub fn lower_edges(&self) -> Vec<f64> {
        (0..self.counts.len())
            .map(|i| self.lo + i as f64 * self.width)
            .collect()
    }
}

// ---------------------------------------------------------------------------
// Densities
// ---------------------------------------------------------------------------

/// Gaussian probability density (eqs. 4 and 20b):
/// p(x | mu, s^2) = exp(-(x-mu)^2 / (2 s^2)) / (sqrt(2 pi) s).
/// Unit: inverse of the unit of `x`.
pub fn gaussian_pdf(x: f64, mu: f64, s: f64) -> f64 {
    let z = (x - mu) / s;
    libm::exp(-0.5 * z * z) / ((2.0 * std::f64::consts::PI).sqrt() * s)
}

/// Laplace (two-sided exponential) density of eqs. 5b and 20a:
/// p(x | x_e, s) = exp(-|x - x_e| / s) / (2 s).
/// Unit: inverse of the unit of `x`.
pub fn laplace_pdf(x: f64, x_e: f64, s: f64) -> f64 {
    libm::exp(-(x - x_e).abs() / s) / (2.0 * s)
}

// ---------------------------------------------------------------------------
// Goodness of fit
// ---------------------------------------------------------------------------

/// Goodness of a fitted curve `model` against data `y`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Goodness {
    /// Coefficient of determination 1 - SSR/SST (dimensionless; None when
    /// the data are constant).
    pub r2: Option<f64>,
    /// Root-mean-square residual sqrt(SSR/n) (unit of `y`).
    pub rms: f64,
    /// Sum of squared residuals (unit of `y` squared).
    pub ssr: f64,
    /// Number of points.
    pub n: usize,
}

/// R^2, RMS residual and SSR of `model` against `y` (equal lengths).
pub fn goodness(y: &[f64], model: &[f64]) -> Result<Goodness, StatsError> {
    if y.len() != model.len() {
        return Err(StatsError::LengthMismatch {
            what: "goodness of fit",
            nx: model.len(),
            ny: y.len(),
        });
    }
    if y.is_empty() {
        return Err(StatsError::TooFew {
            what: "goodness of fit",
            need: 1,
            got: 0,
        });
    }
    let m = mean(y);
    let ssr: f64 = y.iter().zip(model).map(|(a, b)| (a - b) * (a - b)).sum();
    let sst: f64 = y.iter().map(|a| (a - m) * (a - m)).sum();
    Ok(Goodness {
        r2: (sst > 0.0).then(|| 1.0 - ssr / sst),
        rms: (ssr / y.len() as f64).sqrt(),
        ssr,
        n: y.len(),
    })
}
