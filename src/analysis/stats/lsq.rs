//! Least squares: small dense linear algebra, straight lines and
//! Levenberg-Marquardt.

use serde::{Deserialize, Serialize};

use super::{goodness, mean, StatsError};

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
