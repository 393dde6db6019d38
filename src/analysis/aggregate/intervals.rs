//! Intervals of Table 4's fits propagated from the runs' Table 3 intervals
//! (docs/analysis.md, "Intervals"): a parametric bootstrap that draws every
//! run's q*, s_eta/d50, z~_e/d50 and s_e/d50 from a normal distribution
//! with the run's estimate and block-bootstrap standard error, refits, and
//! takes the 2.5 and 97.5 percentiles of the refitted constants.

use serde::{Deserialize, Serialize};

use super::AggregateRow;
use crate::analysis::stats::{self, Interval, PowerLawFit, TransportFit};
use crate::analysis::uncertainty::RunIntervals;

/// Resamples of the propagation.
pub const RESAMPLES: usize = 2000;
/// Seed of the propagation's random numbers (fixed: bit-reproducible).
pub const SEED: u64 = 0x0017_f175;

/// 95 % intervals of the fitted constants of Table 4 and of the trends with
/// tau* (dimensionless).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitIntervals {
    /// How they were made.
    pub method: String,
    /// Resamples drawn.
    pub resamples: usize,
    /// Seed.
    pub seed: u64,
    /// a_q, linearised eq. 15 fit.
    pub a_q: Option<Interval>,
    /// tau_c*, linearised eq. 15 fit.
    pub tau_c: Option<Interval>,
    /// a_q, non-linear eq. 15 fit.
    pub a_q_nonlinear: Option<Interval>,
    /// tau_c*, non-linear eq. 15 fit.
    pub tau_c_nonlinear: Option<Interval>,
    /// a_eta of eq. 18.
    pub a_eta: Option<Interval>,
    /// b_eta of eq. 18.
    pub b_eta: Option<Interval>,
    /// Least-squares slope d(z~_e/d50)/d tau* (negative: the peak rises
    /// with the stress).
    pub z_e_slope: Option<Interval>,
    /// Least-squares slope d(s_e/d50)/d tau*.
    pub s_e_slope: Option<Interval>,
}

/// A run's estimate of a quantity and the interval of it.
type PerRun = (
    fn(&AggregateRow) -> Option<f64>,
    fn(&RunIntervals) -> Option<Interval>,
);

/// One run's (estimate, standard error) of a quantity, if it has both.
fn est_se(
    r: &AggregateRow,
    v: Option<f64>,
    f: fn(&RunIntervals) -> Option<Interval>,
) -> Option<(f64, f64)> {
    let iv = r.intervals.as_ref().and_then(f)?;
    Some((v?, iv.se))
}

/// The propagated intervals over the fit runs `rows` given the fits made
/// on their estimates and the eq. 18 tau_c* (`tau_c_fixed`: Some when
/// fixed by the options, else each replicate uses its own linearised
/// tau_c*). None, with the reason, when a run lacks its intervals.
pub(super) fn fit_intervals(
    rows: &[&AggregateRow],
    fits: (
        Option<&TransportFit>,
        Option<&TransportFit>,
        Option<&PowerLawFit>,
    ),
    tau_c_fixed: Option<f64>,
    tau_c_r: f64,
) -> Result<FitIntervals, String> {
    use rand::SeedableRng;
    let (lin, nl, rough) = fits;
    let tau: Vec<f64> = rows.iter().map(|r| r.tau_star).collect();
    let missing: Vec<&str> = rows
        .iter()
        .filter(|r| est_se(r, Some(r.q_star), |i| i.q_star).is_none())
        .map(|r| r.label.as_str())
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "runs {} have no bootstrap intervals in their summary.json (analysed before they existed; `bedload analyze` them again)",
            missing.join(", ")
        ));
    }
    // values and errors: q* per run, then s_eta, z~_e, s_e (NaN when absent)
    let mut v = Vec::new();
    let mut se = Vec::new();
    let n = rows.len();
    let per: [PerRun; 4] = [
        (|r| Some(r.q_star), |i| i.q_star),
        (|r| r.s_eta_d50, |i| i.s_eta_d50),
        (|r| r.z_e_d50, |i| i.z_e_d50),
        (|r| r.s_e_d50, |i| i.s_e_d50),
    ];
    for (get, giv) in per {
        for r in rows {
            let (a, b) = est_se(r, get(r), giv).unwrap_or((f64::NAN, 0.0));
            v.push(a);
            se.push(b);
        }
    }
    let finite_pairs = |x: &[f64], y: &[f64]| -> (Vec<f64>, Vec<f64>) {
        x.iter()
            .zip(y)
            .filter(|(_, b)| b.is_finite())
            .map(|(a, b)| (*a, *b))
            .unzip()
    };
    let slope = |y: &[f64]| -> Option<f64> {
        let (x, y) = finite_pairs(&tau, y);
        stats::linear_fit(&x, &y).ok().map(|f| f.slope)
    };
    let fit_all = |y: &[f64]| -> Option<Vec<f64>> {
        let (q, s_eta, z_e, s_e) = (&y[..n], &y[n..2 * n], &y[2 * n..3 * n], &y[3 * n..]);
        let l = stats::fit_eq15_linearised(&tau, q).ok();
        let nlf = l
            .as_ref()
            .and_then(|l| stats::fit_eq15_nonlinear(&tau, q, Some((l.a_q, l.tau_c))).ok());
        let tc = tau_c_fixed
            .or(l.as_ref().map(|l| l.tau_c))
            .unwrap_or(tau_c_r);
        let (st, ss) = finite_pairs(&tau, s_eta);
        let r = stats::fit_eq18(&st, &ss, tc).ok();
        let nan = f64::NAN;
        Some(vec![
            l.as_ref().map_or(nan, |f| f.a_q),
            l.as_ref().map_or(nan, |f| f.tau_c),
            nlf.as_ref().map_or(nan, |f| f.a_q),
            nlf.as_ref().map_or(nan, |f| f.tau_c),
            r.as_ref().map_or(nan, |f| f.a),
            r.as_ref().map_or(nan, |f| f.b),
            slope(z_e).unwrap_or(nan),
            slope(s_e).unwrap_or(nan),
        ])
    };
    let mut rng = rand_pcg::Pcg64::seed_from_u64(SEED);
    let reps = stats::parametric_replicates(&v, &se, RESAMPLES, 8, &mut rng, fit_all);
    let ests = [
        lin.map(|f| f.a_q),
        lin.map(|f| f.tau_c),
        nl.map(|f| f.a_q),
        nl.map(|f| f.tau_c),
        rough.map(|f| f.a),
        rough.map(|f| f.b),
        slope(&v[2 * n..3 * n]),
        slope(&v[3 * n..]),
    ];
    let iv: Vec<Option<Interval>> = ests
        .iter()
        .zip(&reps)
        .map(|(e, r)| e.and_then(|e| stats::percentile_interval(e, r)))
        .collect();
    Ok(FitIntervals {
        method: "parametric bootstrap: each run's q*, s_eta/d50, z~_e/d50, s_e/d50 drawn from a normal distribution with its estimate and block-bootstrap standard error, independently, and refitted".into(),
        resamples: RESAMPLES,
        seed: SEED,
        a_q: iv[0],
        tau_c: iv[1],
        a_q_nonlinear: iv[2],
        tau_c_nonlinear: iv[3],
        a_eta: iv[4],
        b_eta: iv[5],
        z_e_slope: iv[6],
        s_e_slope: iv[7],
    })
}
