//! Tests of the statistics routines.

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

/// AR(1) series x_t = phi x_{t-1} + e_t with unit innovations, started in
/// its stationary distribution (variance 1 / (1 - phi^2)).
fn ar1(rng: &mut rand_pcg::Pcg64, phi: f64, n: usize) -> Vec<f64> {
    let mut x = normal(rng, 0.0, (1.0 / (1.0 - phi * phi)).sqrt());
    (0..n)
        .map(|_| {
            let v = x;
            x = phi * x + normal(rng, 0.0, 1.0);
            v
        })
        .collect()
}

/// tau_int of AR(1) is (1 + phi) / (2 (1 - phi)): 1.5 for phi = 0.5, 4.5
/// for phi = 0.8; white noise gives 1/2. With n = 100 000 the estimator's
/// relative standard error is about sqrt(2 (2M + 1) / n) < 4 % (M ~ 5 tau);
/// we allow 10 %.
#[test]
fn integrated_time_of_ar1() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    for phi in [0.0, 0.5, 0.8] {
        let x = ar1(&mut rng, phi, 100_000);
        let t = integrated_time(&x);
        let want = (1.0 + phi) / (2.0 * (1.0 - phi));
        assert!(t.converged, "phi {phi}");
        assert!(
            (t.tau_int - want).abs() <= 0.1 * want,
            "phi {phi}: tau_int {} against {want}",
            t.tau_int
        );
    }
    assert_eq!(integrated_time(&[1.0; 10]).tau_int, 0.5);
}

#[test]
fn quantiles_and_resamples_by_hand() {
    let x = [1.0, 2.0, 3.0, 4.0, 5.0];
    assert_eq!(quantile_sorted(&x, 0.0), 1.0);
    assert_eq!(quantile_sorted(&x, 0.5), 3.0);
    assert_eq!(quantile_sorted(&x, 0.025), 1.1);
    assert_eq!(quantile_sorted(&x, 1.0), 5.0);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
    let idx = circular_block_resample(10, 4, &mut rng);
    assert_eq!(idx.len(), 10);
    // consecutive (mod 10) inside each block of 4
    for b in idx.chunks(4) {
        for w in b.windows(2) {
            assert_eq!(w[1], (w[0] + 1) % 10);
        }
    }
    let w = circular_block_weights(10, 4, &mut rng);
    assert_eq!(w.iter().sum::<u32>(), 10);
}

/// The circular block bootstrap of the mean of AR(1) data (phi = 0.5,
/// n = 4000, blocks of 10 tau_int = 15) against the analytic standard error
/// sqrt(sigma^2 / n (1 + phi) / (1 - phi)), sigma^2 = 1 / (1 - phi^2): the
/// bootstrap's standard error and the half-width of its 95 % interval / 1.96
/// agree within 15 % (sampling error of the bootstrap variance ~ sqrt(4/3
/// b/n) = 7 %, i.e. 3.5 % in the SE; block bias ~ 1/(0.75 b) = 9 % in the
/// variance, 4.5 % in the SE). Then coverage: of 100 series (n = 1000,
/// 500 resamples each) the 95 % interval holds the true mean 0 in at least
/// 85 (binomial: 95 +- 2.2, less the block bias).
#[test]
fn block_bootstrap_of_ar1_mean_matches_the_analytic_error() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
    let phi: f64 = 0.5;
    let var = 1.0 / (1.0 - phi * phi);
    let (n, block) = (4000, 15);
    let x = ar1(&mut rng, phi, n);
    let se_true = (var / n as f64 * (1.0 + phi) / (1.0 - phi)).sqrt();
    let reps: Vec<f64> = (0..2000)
        .map(|_| {
            let w = circular_block_weights(n, block, &mut rng);
            x.iter()
                .zip(&w)
                .map(|(v, &k)| v * f64::from(k))
                .sum::<f64>()
                / n as f64
        })
        .collect();
    let iv = percentile_interval(mean(&x), &reps).unwrap();
    assert_eq!(iv.replicates, 2000);
    assert!(
        (iv.se / se_true - 1.0).abs() < 0.15,
        "se {} against {se_true}",
        iv.se
    );
    let half = 0.5 * (iv.hi - iv.lo) / 1.96;
    assert!(
        (half / se_true - 1.0).abs() < 0.15,
        "half-width {half} against {se_true}"
    );

    let mut covered = 0;
    for _ in 0..100 {
        let x = ar1(&mut rng, phi, 1000);
        let reps: Vec<f64> = (0..500)
            .map(|_| {
                let w = circular_block_weights(1000, block, &mut rng);
                x.iter()
                    .zip(&w)
                    .map(|(v, &k)| v * f64::from(k))
                    .sum::<f64>()
                    / 1000.0
            })
            .collect();
        covered += usize::from(percentile_interval(mean(&x), &reps).unwrap().contains(0.0));
    }
    assert!((85..=100).contains(&covered), "covered {covered} of 100");
}

/// The parametric bootstrap of the eq. 15 fit (the propagation of Table
/// 3's intervals to Table 4): data from a_q = 2.59, tau_c* = 0.051 at the
/// paper's seven tau* with 5 % Gaussian noise; over 200 data sets the 95 %
/// intervals (400 resamples, the known noise as the per-run errors) hold
/// the true a_q and tau_c* in 85 % to 100 % of the cases (binomial 95 +- 1.5 %).
#[test]
fn parametric_fit_intervals_cover_the_truth() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
    let tau = [0.1193, 0.1052, 0.1044, 0.0915, 0.0908, 0.0844, 0.0757];
    let (a, tc) = (2.59, 0.051);
    let truth: Vec<f64> = tau.iter().map(|&t| eq15(t, a, tc)).collect();
    let se: Vec<f64> = truth.iter().map(|q| 0.05 * q).collect();
    let (mut ca, mut ct) = (0, 0);
    let trials = 200;
    for _ in 0..trials {
        let q: Vec<f64> = truth
            .iter()
            .zip(&se)
            .map(|(v, s)| v + s * standard_normal(&mut rng))
            .collect();
        let f = fit_eq15_linearised(&tau, &q).unwrap();
        let reps = parametric_replicates(&q, &se, 400, 2, &mut rng, |y| {
            fit_eq15_linearised(&tau, y)
                .ok()
                .map(|f| vec![f.a_q, f.tau_c])
        });
        ca += usize::from(percentile_interval(f.a_q, &reps[0]).unwrap().contains(a));
        ct += usize::from(percentile_interval(f.tau_c, &reps[1]).unwrap().contains(tc));
    }
    for (name, c) in [("a_q", ca), ("tau_c", ct)] {
        assert!(c >= trials * 85 / 100, "{name}: covered {c} of {trials}");
    }
}
