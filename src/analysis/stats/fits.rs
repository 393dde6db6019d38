//! Fits of densities (Gaussian, Laplace) and across runs (eqs. 15, 18),
//! and Brownlie's reference Shields number.

use serde::{Deserialize, Serialize};

use super::*;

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
    a_q * libm::pow((tau - tau_c).max(0.0), 1.5)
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
    let y: Vec<f64> = q_star.iter().map(|q| libm::pow(*q, 2.0 / 3.0)).collect();
    let lf = linear_fit(tau, &y)?;
    let m = lf.slope;
    let b = lf.intercept;
    if !(m > 0.0) {
        return Err(StatsError::Degenerate(format!(
            "eq. 15 linearised fit: slope {m} is not positive"
        )));
    }
    let a_q = libm::pow(m, 1.5);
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
        a * libm::pow(tau - tau_c, b)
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
            lx.push(libm::log(t - tau_c));
            ly.push(libm::log(s));
        }
    }
    let lf = linear_fit(&lx, &ly)?;
    let a = libm::exp(lf.intercept);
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
    let r = libm::pow(re_p, -0.6);
    0.22 * r + 0.06 * libm::pow(10f64, -7.7 * r)
}
