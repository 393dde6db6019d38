//! Pure statistics on plain slices: moments, probability-density histograms,
//! least-squares fits of the Gaussian (eqs. 4, 20b) and Laplace (eq. 20a)
//! densities, goodness of fit, straight-line and Levenberg-Marquardt
//! non-linear least squares, and the across-run fits of eq. 15 (transport)
//! and eq. 18 (bed roughness), plus Brownlie's reference Shields number.
//!
//! Units: every function is unit-agnostic unless stated; a density has the
//! inverse unit of its variable (a histogram of heights in m has densities in
//! 1/m). Non-finite inputs are skipped where stated.

use serde::{Deserialize, Serialize};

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
    (-0.5 * z * z).exp() / ((2.0 * std::f64::consts::PI).sqrt() * s)
}

/// Laplace (two-sided exponential) density of eqs. 5b and 20a:
/// p(x | x_e, s) = exp(-|x - x_e| / s) / (2 s).
/// Unit: inverse of the unit of `x`.
pub fn laplace_pdf(x: f64, x_e: f64, s: f64) -> f64 {
    (-(x - x_e).abs() / s).exp() / (2.0 * s)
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

// ---------------------------------------------------------------------------
// Small dense linear algebra (k <= a few)
// ---------------------------------------------------------------------------

/// Solve `a x = b` (a is k x k, row-major) by Gaussian elimination with
/// partial pivoting. Returns None when singular.
fn solve(a: &[f64], b: &[f64]) -> Option<Vec<f64>> {
    let k = b.len();
    let mut m = a.to_vec();
    let mut x = b.to_vec();
    let scale = a.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    if !(scale > 0.0) || !scale.is_finite() {
        return None;
    }
    for c in 0..k {
        let p = (c..k).max_by(|&i, &j| m[i * k + c].abs().total_cmp(&m[j * k + c].abs()))?;
        if m[p * k + c].abs() <= 1e-300_f64.max(scale * 1e-15) {
            return None;
        }
        if p != c {
            for j in 0..k {
                m.swap(c * k + j, p * k + j);
            }
            x.swap(c, p);
        }
        for r in (c + 1)..k {
            let f = m[r * k + c] / m[c * k + c];
            for j in c..k {
                m[r * k + j] -= f * m[c * k + j];
            }
            x[r] -= f * x[c];
        }
    }
    for c in (0..k).rev() {
        let mut s = x[c];
        for j in (c + 1)..k {
            s -= m[c * k + j] * x[j];
        }
        x[c] = s / m[c * k + c];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Inverse of a k x k matrix (row-major); None when singular.
fn invert(a: &[f64], k: usize) -> Option<Vec<f64>> {
    let mut inv = vec![0.0; k * k];
    for c in 0..k {
        let mut e = vec![0.0; k];
        e[c] = 1.0;
        let col = solve(a, &e)?;
        for r in 0..k {
            inv[r * k + c] = col[r];
        }
    }
    Some(inv)
}

// ---------------------------------------------------------------------------
// Straight-line least squares
// ---------------------------------------------------------------------------

/// Ordinary least-squares straight line y = slope x + intercept.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LinearFit {
    /// Slope (unit of y per unit of x).
    pub slope: f64,
    /// Intercept (unit of y).
    pub intercept: f64,
    /// Standard error of the slope, from the residual variance SSR/(n-2);
    /// None for n = 2.
    pub se_slope: Option<f64>,
    /// Standard error of the intercept; None for n = 2.
    pub se_intercept: Option<f64>,
    /// Covariance of slope and intercept; None for n = 2.
    pub cov_slope_intercept: Option<f64>,
    /// Coefficient of determination of the fit.
    pub r2: Option<f64>,
    /// Number of points.
    pub n: usize,
}

/// Fit y = slope x + intercept by ordinary least squares. Needs at least two
/// points with distinct x.
pub fn linear_fit(x: &[f64], y: &[f64]) -> Result<LinearFit, StatsError> {
    if x.len() != y.len() {
        return Err(StatsError::LengthMismatch {
            what: "linear fit",
            nx: x.len(),
            ny: y.len(),
        });
    }
    let n = x.len();
    if n < 2 {
        return Err(StatsError::TooFew {
            what: "linear fit",
            need: 2,
            got: n,
        });
    }
    let mx = mean(x);
    let my = mean(y);
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    if !(sxx > 0.0) {
        return Err(StatsError::Degenerate(
            "linear fit: all x values are equal".into(),
        ));
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let model: Vec<f64> = x.iter().map(|a| slope * a + intercept).collect();
    let g = goodness(y, &model)?;
    let (se_slope, se_intercept, cov) = if n > 2 {
        let s2 = g.ssr / (n - 2) as f64;
        let vs = s2 / sxx;
        let vi = s2 * (1.0 / n as f64 + mx * mx / sxx);
        (Some(vs.sqrt()), Some(vi.sqrt()), Some(-mx * vs))
    } else {
        (None, None, None)
    };
    Ok(LinearFit {
        slope,
        intercept,
        se_slope,
        se_intercept,
        cov_slope_intercept: cov,
        r2: g.r2,
        n,
    })
}

// ---------------------------------------------------------------------------
// Levenberg-Marquardt
// ---------------------------------------------------------------------------

/// Result of a non-linear least-squares fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NlsFit {
    /// Best-fit parameters.
    pub params: Vec<f64>,
    /// Asymptotic standard errors sqrt(diag((J^T J)^-1) SSR/(n-k)); None
    /// when n <= k or J^T J is singular.
    pub std_errors: Vec<Option<f64>>,
    /// Sum of squared residuals at the optimum.
    pub ssr: f64,
    /// Iterations used.
    pub iterations: usize,
    /// Whether the step or the SSR change fell below tolerance.
    pub converged: bool,
}

/// Minimise sum_i (y_i - model(x_i, p))^2 over p by Levenberg-Marquardt with
/// a central-difference Jacobian, starting from `p0`. Stops after 200
/// iterations or when the relative step is below 1e-12.
pub fn levenberg_marquardt<F>(
    model: F,
    x: &[f64],
    y: &[f64],
    p0: &[f64],
) -> Result<NlsFit, StatsError>
where
    F: Fn(f64, &[f64]) -> f64,
{
    if x.len() != y.len() {
        return Err(StatsError::LengthMismatch {
            what: "non-linear fit",
            nx: x.len(),
            ny: y.len(),
        });
    }
    let k = p0.len();
    let n = x.len();
    if n < k {
        return Err(StatsError::TooFew {
            what: "non-linear fit",
            need: k,
            got: n,
        });
    }
    let ssr_of = |p: &[f64]| -> f64 {
        x.iter()
            .zip(y)
            .map(|(&xi, &yi)| {
                let r = yi - model(xi, p);
                r * r
            })
            .sum()
    };
    let jacobian = |p: &[f64]| -> Vec<f64> {
        // n x k, row-major
        let mut j = vec![0.0; n * k];
        let mut pp = p.to_vec();
        for c in 0..k {
            let h = 1e-6 * p[c].abs().max(1e-6);
            pp[c] = p[c] + h;
            let fp: Vec<f64> = x.iter().map(|&xi| model(xi, &pp)).collect();
            pp[c] = p[c] - h;
            let fm: Vec<f64> = x.iter().map(|&xi| model(xi, &pp)).collect();
            pp[c] = p[c];
            for r in 0..n {
                j[r * k + c] = (fp[r] - fm[r]) / (2.0 * h);
            }
        }
        j
    };
    let normal = |p: &[f64]| -> (Vec<f64>, Vec<f64>) {
        let j = jacobian(p);
        let mut a = vec![0.0; k * k];
        let mut g = vec![0.0; k];
        for r in 0..n {
            let res = y[r] - model(x[r], p);
            for c1 in 0..k {
                g[c1] += j[r * k + c1] * res;
                for c2 in 0..k {
                    a[c1 * k + c2] += j[r * k + c1] * j[r * k + c2];
                }
            }
        }
        (a, g)
    };
    let mut p = p0.to_vec();
    let mut ssr = ssr_of(&p);
    if !ssr.is_finite() {
        return Err(StatsError::Degenerate(
            "non-linear fit: model is not finite at the starting point".into(),
        ));
    }
    let mut lambda = 1e-3;
    let mut converged = false;
    let mut it = 0;
    while it < 200 {
        it += 1;
        let (a, g) = normal(&p);
        let mut improved = false;
        while lambda < 1e16 {
            let mut damped = a.clone();
            for c in 0..k {
                let d = a[c * k + c];
                damped[c * k + c] = d + lambda * if d > 0.0 { d } else { 1.0 };
            }
            let Some(delta) = solve(&damped, &g) else {
                lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = p.iter().zip(&delta).map(|(a, b)| a + b).collect();
            let s = ssr_of(&trial);
            if s.is_finite() && s <= ssr {
                let small = delta
                    .iter()
                    .zip(&p)
                    .all(|(d, v)| d.abs() <= 1e-12 * (v.abs() + 1e-12));
                let rel = (ssr - s) / ssr.max(1e-300);
                p = trial;
                ssr = s;
                lambda = (lambda / 10.0).max(1e-12);
                improved = true;
                if small || rel < 1e-15 {
                    converged = true;
                }
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            // No downhill step even with heavy damping: at a minimum.
            converged = true;
        }
        if converged {
            break;
        }
    }
    let (a, _) = normal(&p);
    let std_errors = if n > k {
        match invert(&a, k) {
            Some(inv) => (0..k)
                .map(|c| {
                    let v = inv[c * k + c] * ssr / (n - k) as f64;
                    (v >= 0.0 && v.is_finite()).then(|| v.sqrt())
                })
                .collect(),
            None => vec![None; k],
        }
    } else {
        vec![None; k]
    };
    Ok(NlsFit {
        params: p,
        std_errors,
        ssr,
        iterations: it,
        converged,
    })
}

// ---------------------------------------------------------------------------
// Density fits
// ---------------------------------------------------------------------------

/// A Gaussian fitted to a density histogram (eq. 4 / 20b).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GaussianFit {
    /// Fitted mean (unit of the data).
    pub mean: f64,
    /// Fitted standard deviation, > 0 (unit of the data).
    pub std: f64,
    /// Standard error of the mean from the least-squares fit.
    pub se_mean: Option<f64>,
    /// Standard error of the standard deviation.
    pub se_std: Option<f64>,
    /// Goodness of the fitted density against the histogram densities.
    pub goodness: Goodness,
}

/// Least-squares fit of the normalised Gaussian density (two parameters:
/// mean and std; the amplitude is fixed by normalisation) to density values
/// `density` at points `x` (bin centres). `start` = (mean, std) initial
/// guess; by default the density-weighted moments of the points.
pub fn fit_gaussian_density(
    x: &[f64],
    density: &[f64],
    start: Option<(f64, f64)>,
) -> Result<GaussianFit, StatsError> {
    if x.len() != density.len() {
        return Err(StatsError::LengthMismatch {
            what: "Gaussian fit",
            nx: x.len(),
            ny: density.len(),
        });
    }
    if x.len() < 3 {
        return Err(StatsError::TooFew {
            what: "Gaussian fit",
            need: 3,
            got: x.len(),
        });
    }
    let (m0, s0) = match start {
        Some(s) => s,
        None => {
            let w: f64 = density.iter().sum();
            if !(w > 0.0) {
                return Err(StatsError::Degenerate(
                    "Gaussian fit: all densities are zero".into(),
                ));
            }
            let m = x.iter().zip(density).map(|(a, b)| a * b).sum::<f64>() / w;
            let v = x
                .iter()
                .zip(density)
                .map(|(a, b)| (a - m) * (a - m) * b)
                .sum::<f64>()
                / w;
            (m, v.sqrt())
        }
    };
    if !(s0 > 0.0) {
        return Err(StatsError::Degenerate(
            "Gaussian fit: zero spread in the starting guess".into(),
        ));
    }
    let f = |xi: f64, p: &[f64]| gaussian_pdf(xi, p[0], p[1].abs().max(1e-300));
    let fit = levenberg_marquardt(f, x, density, &[m0, s0])?;
    let mean = fit.params[0];
    let std = fit.params[1].abs();
    let model: Vec<f64> = x.iter().map(|&xi| gaussian_pdf(xi, mean, std)).collect();
    Ok(GaussianFit {
        mean,
        std,
        se_mean: fit.std_errors[0],
        se_std: fit.std_errors[1],
        goodness: goodness(density, &model)?,
    })
}

/// Gaussian fit of a [`Histogram`] (at its bin centres), started from the
/// moments of the raw data when given.
pub fn fit_gaussian_histogram(
    h: &Histogram,
    moments: Option<(f64, f64)>,
) -> Result<GaussianFit, StatsError> {
    fit_gaussian_density(&h.centres(), &h.density, moments)
}

/// The Laplace density of eq. 20a fitted with its scale fixed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LaplaceFit {
    /// Fitted offset (position of the peak; unit of the data).
    pub offset: f64,
    /// The fixed scale s (s_eta in eq. 20a; unit of the data).
    pub scale: f64,
    /// Goodness of the fitted density against the histogram densities.
    pub goodness: Goodness,
}

/// Least-squares fit of the offset x_e of the Laplace density
/// exp(-|x - x_e|/s)/(2 s) (eq. 20a) to density values at points `x`, with
/// the scale `s` fixed (the paper fixes s = s_eta). The objective is
/// continuous but not smooth in x_e, so it is minimised by a 4001-point grid
/// over [min x - 3 s, max x + 3 s] refined by golden-section search.
pub fn fit_laplace_offset(x: &[f64], density: &[f64], s: f64) -> Result<LaplaceFit, StatsError> {
    if x.len() != density.len() {
        return Err(StatsError::LengthMismatch {
            what: "Laplace fit",
            nx: x.len(),
            ny: density.len(),
        });
    }
    if x.is_empty() {
        return Err(StatsError::TooFew {
            what: "Laplace fit",
            need: 1,
            got: 0,
        });
    }
    if !(s > 0.0) || !s.is_finite() {
        return Err(StatsError::Degenerate(format!(
            "Laplace fit: scale must be positive, got {s}"
        )));
    }
    let obj = |xe: f64| -> f64 {
        x.iter()
            .zip(density)
            .map(|(&xi, &yi)| {
                let r = yi - laplace_pdf(xi, xe, s);
                r * r
            })
            .sum()
    };
    let lo = x.iter().copied().fold(f64::INFINITY, f64::min) - 3.0 * s;
    let hi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max) + 3.0 * s;
    let ngrid = 4000;
    let step = (hi - lo) / ngrid as f64;
    let mut best = (lo, obj(lo));
    for i in 1..=ngrid {
        let xe = lo + i as f64 * step;
        let v = obj(xe);
        if v < best.1 {
            best = (xe, v);
        }
    }
    // Golden-section refinement in [best - step, best + step].
    let (mut a, mut b) = (best.0 - step, best.0 + step);
    let gr = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - gr * (b - a);
    let mut d = a + gr * (b - a);
    let (mut fc, mut fd) = (obj(c), obj(d));
    for _ in 0..100 {
        if (b - a).abs() <= 1e-14 * (1.0 + best.0.abs()) {
            break;
        }
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - gr * (b - a);
            fc = obj(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + gr * (b - a);
            fd = obj(d);
        }
    }
    let mut offset = 0.5 * (a + b);
    if obj(offset) > best.1 {
        offset = best.0;
    }
    let model: Vec<f64> = x.iter().map(|&xi| laplace_pdf(xi, offset, s)).collect();
    Ok(LaplaceFit {
        offset,
        scale: s,
        goodness: goodness(density, &model)?,
    })
}

// ---------------------------------------------------------------------------
// Across-run fits: eq. 15 and eq. 18
// ---------------------------------------------------------------------------

/// A fit of the transport law eq. 15, q* = a_q (tau* - tau_c*)^1.5.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransportFit {
    /// `"linearised"` (straight line through q*^(2/3) vs tau*) or
    /// `"nonlinear"` (Levenberg-Marquardt on q* itself).
    pub method: String,
    /// Coefficient a_q (dimensionless).
    pub a_q: f64,
    /// Reference Shields number tau_c* (dimensionless).
    pub tau_c: f64,
    /// Standard error of a_q (delta method for the linearised fit).
    pub se_a_q: Option<f64>,
    /// Standard error of tau_c* (delta method for the linearised fit).
    pub se_tau_c: Option<f64>,
    /// R^2 in the space fitted: q*^(2/3) for the linearised fit, q* for the
    /// non-linear fit.
    pub r2: Option<f64>,
    /// Number of runs used.
    pub n: usize,
}

/// Eq. 15 model: a_q max(tau - tau_c, 0)^1.5.
pub fn eq15(tau: f64, a_q: f64, tau_c: f64) -> f64 {
    a_q * (tau - tau_c).max(0.0).powf(1.5)
}

/// Linearised least-squares fit of eq. 15, as in the paper: a straight line
/// q*^(2/3) = m tau* + b gives a_q = m^1.5 and tau_c* = -b/m. Standard
/// errors by the delta method including the slope-intercept covariance.
/// Negative q* are rejected (q*^(2/3) undefined).
pub fn fit_eq15_linearised(tau: &[f64], q_star: &[f64]) -> Result<TransportFit, StatsError> {
    if tau.len() != q_star.len() {
        return Err(StatsError::LengthMismatch {
            what: "eq. 15 fit",
            nx: tau.len(),
            ny: q_star.len(),
        });
    }
    if let Some(q) = q_star.iter().find(|q| !(**q >= 0.0)) {
        return Err(StatsError::Degenerate(format!(
            "eq. 15 linearised fit: q* = {q} is negative or not finite"
        )));
    }
    let y: Vec<f64> = q_star.iter().map(|q| q.powf(2.0 / 3.0)).collect();
    let lf = linear_fit(tau, &y)?;
    let m = lf.slope;
    let b = lf.intercept;
    if !(m > 0.0) {
        return Err(StatsError::Degenerate(format!(
            "eq. 15 linearised fit: slope {m} is not positive"
        )));
    }
    let a_q = m.powf(1.5);
    let tau_c = -b / m;
    let se_a_q = lf.se_slope.map(|s| 1.5 * m.sqrt() * s);
    let se_tau_c = match (lf.se_slope, lf.se_intercept, lf.cov_slope_intercept) {
        (Some(sm), Some(sb), Some(cov)) => {
            // tau_c = -b/m: d/db = -1/m, d/dm = b/m^2
            let db = -1.0 / m;
            let dm = b / (m * m);
            let v = db * db * sb * sb + dm * dm * sm * sm + 2.0 * db * dm * cov;
            (v >= 0.0).then(|| v.sqrt())
        }
        _ => None,
    };
    Ok(TransportFit {
        method: "linearised".into(),
        a_q,
        tau_c,
        se_a_q,
        se_tau_c,
        r2: lf.r2,
        n: tau.len(),
    })
}

/// Non-linear least-squares fit of eq. 15 on q* itself
/// (Levenberg-Marquardt), started from `start` = (a_q, tau_c*) or, by
/// default, from the linearised fit.
pub fn fit_eq15_nonlinear(
    tau: &[f64],
    q_star: &[f64],
    start: Option<(f64, f64)>,
) -> Result<TransportFit, StatsError> {
    let (a0, t0) = match start {
        Some(s) => s,
        None => {
            let l = fit_eq15_linearised(tau, q_star)?;
            (l.a_q, l.tau_c)
        }
    };
    let fit = levenberg_marquardt(|x, p| eq15(x, p[0], p[1]), tau, q_star, &[a0, t0])?;
    let model: Vec<f64> = tau
        .iter()
        .map(|&t| eq15(t, fit.params[0], fit.params[1]))
        .collect();
    let g = goodness(q_star, &model)?;
    Ok(TransportFit {
        method: "nonlinear".into(),
        a_q: fit.params[0],
        tau_c: fit.params[1],
        se_a_q: fit.std_errors[0],
        se_tau_c: fit.std_errors[1],
        r2: g.r2,
        n: tau.len(),
    })
}

/// A power-law fit of eq. 18, s_eta/d50 = a_eta (tau* - tau_c*)^b_eta.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PowerLawFit {
    /// Coefficient a_eta (dimensionless).
    pub a: f64,
    /// Exponent b_eta (dimensionless).
    pub b: f64,
    /// Standard error of a (a times the s.e. of ln a).
    pub se_a: Option<f64>,
    /// Standard error of b.
    pub se_b: Option<f64>,
    /// The tau_c* used (fixed, not fitted).
    pub tau_c: f64,
    /// R^2 of the straight line in log-log space.
    pub r2: Option<f64>,
    /// Number of runs used.
    pub n: usize,
    /// Runs left out because tau* <= tau_c* or s <= 0.
    pub excluded: usize,
}

/// Eq. 18 model: a (tau - tau_c)^b (NaN for tau <= tau_c).
pub fn eq18(tau: f64, a: f64, b: f64, tau_c: f64) -> f64 {
    if tau > tau_c {
        a * (tau - tau_c).powf(b)
    } else {
        f64::NAN
    }
}

/// Fit eq. 18 by a straight line ln s = ln a + b ln(tau* - tau_c*) with
/// tau_c* fixed. Points with tau* <= tau_c* or s <= 0 are left out (and
/// counted in `excluded`).
pub fn fit_eq18(tau: &[f64], s_hat: &[f64], tau_c: f64) -> Result<PowerLawFit, StatsError> {
    if tau.len() != s_hat.len() {
        return Err(StatsError::LengthMismatch {
            what: "eq. 18 fit",
            nx: tau.len(),
            ny: s_hat.len(),
        });
    }
    let mut lx = Vec::new();
    let mut ly = Vec::new();
    for (&t, &s) in tau.iter().zip(s_hat) {
        if t > tau_c && s > 0.0 && s.is_finite() {
            lx.push((t - tau_c).ln());
            ly.push(s.ln());
        }
    }
    let lf = linear_fit(&lx, &ly)?;
    let a = lf.intercept.exp();
    Ok(PowerLawFit {
        a,
        b: lf.slope,
        se_a: lf.se_intercept.map(|s| a * s),
        se_b: lf.se_slope,
        tau_c,
        r2: lf.r2,
        n: lx.len(),
        excluded: tau.len() - lx.len(),
    })
}

// ---------------------------------------------------------------------------
// Brownlie
// ---------------------------------------------------------------------------

/// Particle Reynolds number Re_p = sqrt((s-1) g d50) d50 / nu
/// (dimensionless; d50 in m, g in m/s^2, nu in m^2/s, s = rho_s/rho_f).
pub fn particle_reynolds(d50: f64, s: f64, g: f64, nu: f64) -> f64 {
    ((s - 1.0) * g * d50).sqrt() * d50 / nu
}

/// Brownlie's (1983) reference Shields number
/// tau_c* = 0.22 Re_p^-0.6 + 0.06 10^(-7.7 Re_p^-0.6) (dimensionless).
pub fn brownlie_tau_c(re_p: f64) -> f64 {
    let r = re_p.powf(-0.6);
    0.22 * r + 0.06 * 10f64.powf(-7.7 * r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;
    use rand::{Rng, SeedableRng};

    fn normal(rng: &mut rand_pcg::Pcg64, mu: f64, s: f64) -> f64 {
        // Box-Muller
        let u1: f64 = 1.0 - rng.gen::<f64>();
        let u2: f64 = rng.gen::<f64>();
        mu + s * (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    #[test]
    fn moments_by_hand() {
        let x = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(mean(&x), 2.5);
        // sum of squares about 2.5 = 5, / 3
        assert_abs_diff_eq!(std_dev(&x), (5.0f64 / 3.0).sqrt(), epsilon = 1e-15);
        assert!(std_dev(&[1.0]).is_nan());
        assert_eq!(running_mean(&x), vec![1.0, 1.5, 2.0, 2.5]);
    }

    #[test]
    fn histogram_by_hand() {
        // 0..=9 in 10 bins of width 0.9: values 0..8 in bins 0..8, 9 in bin 9.
        let x: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let h = Histogram::density(&x, 10).unwrap();
        assert_eq!(h.counts, vec![1; 10]);
        assert_abs_diff_eq!(h.width, 0.9, epsilon = 1e-15);
        let integral: f64 = h.density.iter().map(|d| d * h.width).sum();
        assert_abs_diff_eq!(integral, 1.0, epsilon = 1e-12);
        assert_abs_diff_eq!(h.density[0], 1.0 / 9.0, epsilon = 1e-12);
        assert!(Histogram::density(&[2.0, 2.0], 10).is_err());
    }

    #[test]
    fn gaussian_fit_of_exact_density() {
        let x: Vec<f64> = (0..15).map(|i| -3.0 + 0.4 * i as f64).collect();
        let y: Vec<f64> = x.iter().map(|&v| gaussian_pdf(v, 0.3, 0.8)).collect();
        let f = fit_gaussian_density(&x, &y, Some((0.0, 1.5))).unwrap();
        assert_abs_diff_eq!(f.mean, 0.3, epsilon = 1e-8);
        assert_abs_diff_eq!(f.std, 0.8, epsilon = 1e-8);
        assert!(f.goodness.r2.unwrap() > 1.0 - 1e-12);
    }

    /// Synthetic bed: 150 columns x 400 frames of Gaussian heights with mean
    /// 36 mm and std 2.5 mm. With n = 60000 independent samples the standard
    /// error of the mean is s/sqrt(n) = 0.010 mm and of the std about
    /// s/sqrt(2n) = 0.0072 mm; we allow 5 standard errors for the moments.
    /// The 10-bin histogram fit has an extra bias from the bin width (binning
    /// a Gaussian into bins of width ~0.9 s inflates the apparent variance
    /// by about w^2/12, i.e. ~3 % in s, and the bin centres are not the
    /// bin-averaged densities), so it is held to 5 % of s.
    #[test]
    fn synthetic_bed_moments_and_histogram_fit() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(42);
        let (mu, s) = (0.036, 0.0025);
        let z: Vec<f64> = (0..150 * 400).map(|_| normal(&mut rng, mu, s)).collect();
        let m = MeanStd::of(&z).unwrap();
        let n = z.len() as f64;
        assert!((m.mean - mu).abs() < 5.0 * s / n.sqrt(), "mean {}", m.mean);
        let sd = m.std.unwrap();
        assert!((sd - s).abs() < 5.0 * s / (2.0 * n).sqrt(), "std {sd}");
        // z~ = eta - z_top as in the analysis
        let zt: Vec<f64> = z.iter().map(|v| m.mean - v).collect();
        let h = Histogram::density(&zt, 10).unwrap();
        let g = fit_gaussian_histogram(&h, Some((0.0, sd))).unwrap();
        assert!(g.mean.abs() < 0.05 * s, "fit mean {}", g.mean);
        assert!((g.std - s).abs() < 0.05 * s, "fit std {}", g.std);
        assert!(g.goodness.r2.unwrap() > 0.98);
    }

    #[test]
    fn laplace_offset_from_exact_density() {
        let s = 0.35;
        let x: Vec<f64> = (0..10).map(|i| -2.0 + 0.37 * i as f64).collect();
        let y: Vec<f64> = x.iter().map(|&v| laplace_pdf(v, -0.71, s)).collect();
        let f = fit_laplace_offset(&x, &y, s).unwrap();
        assert_abs_diff_eq!(f.offset, -0.71, epsilon = 1e-9);
        assert!(f.goodness.rms < 1e-12);
    }

    /// Laplace samples by inverse CDF: 20000 samples, offset -0.7, scale 0.3.
    /// The sample median has standard error s/sqrt(n) = 0.0021 for a Laplace
    /// law. The histogram fit also has a discretisation bias of up to a
    /// fraction of a bin (the bin-centre densities are bin averages of a
    /// cusp): with 40 bins (width 0.15) it is held to 0.02. (With the
    /// paper's 10 bins, width ~0.6 = 2 s, this seed gives -0.80: a bias of a
    /// sixth of a bin, documented in docs/analysis.md.)
    #[test]
    fn laplace_offset_from_samples() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let (xe, s) = (-0.7, 0.3);
        let z: Vec<f64> = (0..20000)
            .map(|_| {
                let u: f64 = rng.gen::<f64>() - 0.5;
                xe - s * u.signum() * (1.0 - 2.0 * u.abs()).max(1e-300).ln()
            })
            .collect();
        let h = Histogram::density(&z, 40).unwrap();
        let f = fit_laplace_offset(&h.centres(), &h.density, s).unwrap();
        assert!((f.offset - xe).abs() < 0.02, "offset {}", f.offset);
        // The Gaussian fits this worse than the Laplace form.
        let g = fit_gaussian_histogram(&h, None).unwrap();
        assert!(f.goodness.rms < g.goodness.rms);
    }

    #[test]
    fn linear_fit_by_hand() {
        // y = 2x + 1 exactly
        let x = [0.0, 1.0, 2.0, 3.0];
        let y = [1.0, 3.0, 5.0, 7.0];
        let f = linear_fit(&x, &y).unwrap();
        assert_abs_diff_eq!(f.slope, 2.0, epsilon = 1e-14);
        assert_abs_diff_eq!(f.intercept, 1.0, epsilon = 1e-14);
        assert_abs_diff_eq!(f.se_slope.unwrap(), 0.0, epsilon = 1e-12);
        // y = x + (+-1 alternating): by hand sxy = 3, sxx = 5, slope 0.6,
        // intercept 1.5 - 0.6 * 1.5 = 0.6; residuals (0.4, -1.2, 1.2, -0.4),
        // SSR = 3.2, s^2 = 1.6, se(slope) = sqrt(1.6 / 5).
        let y2 = [1.0, 0.0, 3.0, 2.0];
        let f2 = linear_fit(&x, &y2).unwrap();
        assert_abs_diff_eq!(f2.slope, 0.6, epsilon = 1e-14);
        assert_abs_diff_eq!(f2.intercept, 0.6, epsilon = 1e-14);
        assert_abs_diff_eq!(f2.se_slope.unwrap(), (1.6f64 / 5.0).sqrt(), epsilon = 1e-14);
    }

    #[test]
    fn eq15_exact_data() {
        let tau = [0.07, 0.08, 0.09, 0.10, 0.11, 0.12];
        let q: Vec<f64> = tau.iter().map(|&t| eq15(t, 2.66, 0.0549)).collect();
        let l = fit_eq15_linearised(&tau, &q).unwrap();
        assert_abs_diff_eq!(l.a_q, 2.66, epsilon = 1e-9);
        assert_abs_diff_eq!(l.tau_c, 0.0549, epsilon = 1e-11);
        let nl = fit_eq15_nonlinear(&tau, &q, Some((2.0, 0.04))).unwrap();
        assert_abs_diff_eq!(nl.a_q, 2.66, epsilon = 1e-6);
        assert_abs_diff_eq!(nl.tau_c, 0.0549, epsilon = 1e-7);
    }

    /// Noisy data: 30 runs in tau* 0.07..0.13, multiplicative noise 5 %
    /// (seeded). The standard errors of the fit are about 0.1 in a_q and
    /// 0.001 in tau_c*; we require the truth within 4 of the reported
    /// standard errors and the reported s.e. themselves below 0.2 / 0.002.
    #[test]
    fn eq15_noisy_data() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let tau: Vec<f64> = (0..30).map(|i| 0.07 + 0.002 * i as f64).collect();
        let q: Vec<f64> = tau
            .iter()
            .map(|&t| eq15(t, 2.59, 0.051) * (1.0 + 0.05 * normal(&mut rng, 0.0, 1.0)))
            .collect();
        for f in [
            fit_eq15_linearised(&tau, &q).unwrap(),
            fit_eq15_nonlinear(&tau, &q, None).unwrap(),
        ] {
            let (sa, st) = (f.se_a_q.unwrap(), f.se_tau_c.unwrap());
            assert!(sa < 0.2 && st < 0.002, "{f:?}");
            assert!((f.a_q - 2.59).abs() < 4.0 * sa, "{f:?}");
            assert!((f.tau_c - 0.051).abs() < 4.0 * st, "{f:?}");
        }
    }

    /// The paper's own Table 3 (tau*, q*). The paper reports
    /// [a_q, tau_c*] = [2.59, 0.051]; refitting the table's rounded q*
    /// (2 significant figures) gives a_q = 2.560 and tau_c* = 0.0500 (hand
    /// calculation in Python with the same formulas). The difference from
    /// the published numbers is the rounding of q* in the table, so we
    /// assert what the table actually gives, to 0.005 and 0.0005.
    #[test]
    fn eq15_paper_table3() {
        let t: Vec<f64> = crate::analysis::paper::TABLE3
            .iter()
            .map(|r| r.tau_star)
            .collect();
        let q: Vec<f64> = crate::analysis::paper::TABLE3
            .iter()
            .map(|r| r.q_star)
            .collect();
        let l = fit_eq15_linearised(&t, &q).unwrap();
        assert!((l.a_q - 2.560).abs() < 0.005, "a_q {}", l.a_q);
        assert!((l.tau_c - 0.0500).abs() < 0.0005, "tau_c {}", l.tau_c);
        // and the paper's 2.59 / 0.051 lie within 2 standard errors
        assert!((l.a_q - 2.59).abs() < 2.0 * l.se_a_q.unwrap());
        assert!((l.tau_c - 0.051).abs() < 2.0 * l.se_tau_c.unwrap());
    }

    #[test]
    fn eq18_paper_table3() {
        let t: Vec<f64> = crate::analysis::paper::TABLE3
            .iter()
            .map(|r| r.tau_star)
            .collect();
        let s: Vec<f64> = crate::analysis::paper::TABLE3
            .iter()
            .map(|r| r.s_eta_hat)
            .collect();
        let f = fit_eq18(&t, &s, 0.051).unwrap();
        assert!((f.a - 0.84).abs() < 0.01, "a {}", f.a);
        assert!((f.b - 0.29).abs() < 0.01, "b {}", f.b);
        assert_eq!(f.n, 7);
        // exact power law is recovered exactly
        let s2: Vec<f64> = t.iter().map(|&x| eq18(x, 3.09, 0.56, 0.0549)).collect();
        let f2 = fit_eq18(&t, &s2, 0.0549).unwrap();
        assert_abs_diff_eq!(f2.a, 3.09, epsilon = 1e-10);
        assert_abs_diff_eq!(f2.b, 0.56, epsilon = 1e-12);
    }

    #[test]
    fn brownlie_standard_grains() {
        let re = particle_reynolds(0.0071, 2.65, 9.81, 1e-6);
        // sqrt(1.65*9.81*0.0071) * 0.0071 / 1e-6 = 2407.0
        assert_abs_diff_eq!(re, 2407.0, epsilon = 0.5);
        let t = brownlie_tau_c(re);
        assert!((t - 0.0529).abs() < 0.00005, "Brownlie {t}");
    }
}
