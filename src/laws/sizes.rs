//! Grain size distributions.
//!
//! A sieve curve is by mass, so by default `d50` and `sigma_g` describe the
//! volume-weighted lognormal. For a lognormal, the volume-weighted
//! distribution of ln d has the same standard deviation and a median shifted
//! by `+3 ln^2 sigma_g`, so diameters are drawn from the number-weighted
//! lognormal with median `d50 exp(-3 ln^2 sigma_g)` (6.426 mm for 7.1 mm,
//! sigma_g = 1.2). Normal deviates come from a Box-Muller transform written
//! with `libm`, so the same seed gives the same sizes on every platform.

use rand::Rng;
use rand_pcg::Pcg64;

/// Number-weighted median of a lognormal whose median `d50` (m) is taken
/// by volume (`by_volume`, a sieve median) or by number: `d50 exp(-3 ln^2
/// sigma_g)` or `d50`, m.
pub fn number_median(d50: f64, sigma_g: f64, by_volume: bool) -> f64 {
    if by_volume {
        let l = libm::log(sigma_g);
        d50 * libm::exp(-3.0 * l * l)
    } else {
        d50
    }
}

/// A truncated lognormal distribution of diameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lognormal {
    /// Number-weighted median, m.
    pub median: f64,
    /// Geometric standard deviation (>= 1).
    pub sigma_g: f64,
    /// Truncation, in standard deviations of ln d about the median (0: all
    /// grains have the median diameter).
    pub truncation: f64,
}

impl Lognormal {
    /// Largest diameter the distribution can give, m.
    pub fn max_diameter(&self) -> f64 {
        self.median * libm::exp(self.truncation * libm::log(self.sigma_g))
    }

    /// Mean of d^3 by number, m^3: `median^3 exp(9 s^2 / 2) [Phi(a - 3s) -
    /// Phi(-a - 3s)] / [Phi(a) - Phi(-a)]` with `s = ln sigma_g` and `a` the
    /// truncation (the moment of a truncated normal ln d); `median^3` when
    /// the truncation or `s` is zero.
    pub fn mean_cube(&self) -> f64 {
        let (m3, s, a) = (self.median.powi(3), self.sigma_g.ln(), self.truncation);
        if a == 0.0 || s == 0.0 {
            return m3;
        }
        let phi = |x: f64| 0.5 * (1.0 + libm::erf(x / std::f64::consts::SQRT_2));
        m3 * (4.5 * s * s).exp() * (phi(a - 3.0 * s) - phi(-a - 3.0 * s)) / (phi(a) - phi(-a))
    }

    /// Draw `n` diameters, m.
    pub fn draw(&self, n: usize, rng: &mut Pcg64) -> Vec<f64> {
        let (dm, ls) = (self.median, libm::log(self.sigma_g));
        if self.truncation == 0.0 {
            return vec![dm; n];
        }
        (0..n)
            .map(|_| loop {
                let z = standard_normal(rng);
                if z.abs() <= self.truncation || ls == 0.0 {
                    break dm * libm::exp(ls * z);
                }
            })
            .collect()
    }
}

/// A standard normal deviate (Box-Muller, libm maths).
pub fn standard_normal(rng: &mut Pcg64) -> f64 {
    loop {
        let u1: f64 = rng.gen();
        let u2: f64 = rng.gen();
        if u1 > 1e-300 {
            return libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(2.0 * std::f64::consts::PI * u2);
        }
    }
}

/// Volume-weighted median diameter of a set of spheres, m (the diameter
/// below which half the solid volume lies, interpolated).
pub fn volume_d50(diameters: &[f64]) -> f64 {
    if diameters.is_empty() {
        return 0.0;
    }
    let mut d: Vec<f64> = diameters.to_vec();
    d.sort_by(|a, b| a.total_cmp(b));
    let total: f64 = d.iter().map(|x| x * x * x).sum();
    let mut acc = 0.0;
    for (k, x) in d.iter().enumerate() {
        let v = x * x * x;
        if acc + v >= 0.5 * total {
            // interpolate linearly between neighbours
            let f = (0.5 * total - acc) / v;
            let prev = if k > 0 { d[k - 1] } else { *x };
            return prev + f * (x - prev);
        }
        acc += v;
    }
    *d.last().unwrap()
}

/// Number-weighted median diameter, m.
pub fn number_d50(diameters: &[f64]) -> f64 {
    let mut d: Vec<f64> = diameters.to_vec();
    d.sort_by(|a, b| a.total_cmp(b));
    let n = d.len();
    if n == 0 {
        0.0
    } else if n % 2 == 1 {
        d[n / 2]
    } else {
        0.5 * (d[n / 2 - 1] + d[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn volume_weighted_lognormal_has_requested_d50() {
        // number median 7.1 mm * exp(-3 ln^2 1.2) = 6.426 mm
        let median = number_median(7.1e-3, 1.2, true);
        assert!((median - 6.426e-3).abs() < 1e-6);
        let law = Lognormal {
            median,
            sigma_g: 1.2,
            truncation: 2.5,
        };
        let mut rng = Pcg64::seed_from_u64(7);
        let d = law.draw(200_000, &mut rng);
        let ln_sd = {
            let m = d.iter().map(|x| x.ln()).sum::<f64>() / d.len() as f64;
            (d.iter().map(|x| (x.ln() - m).powi(2)).sum::<f64>() / d.len() as f64).sqrt()
        };
        // Truncation at 2.5 sigma reduces the std of ln d by a factor 0.9546
        // (truncated-normal variance 1 - 2 a phi(a)/(2 Phi(a) - 1), a = 2.5).
        assert!((ln_sd / 1.2f64.ln() - 0.9546).abs() < 0.005, "{ln_sd}");
        assert!((number_d50(&d) / 6.426e-3 - 1.0).abs() < 0.005);
        // Volume median is d50 within sampling error (and the truncation's
        // small shift of the volume-weighted distribution).
        assert!(
            (volume_d50(&d) / 7.1e-3 - 1.0).abs() < 0.01,
            "{}",
            volume_d50(&d)
        );
        let lim = 6.426e-3 * (2.5 * 1.2f64.ln()).exp();
        assert!(d.iter().all(|&x| x <= lim * (1.0 + 1e-12)));
        // the sample's mean d^3 against the truncated-normal moment: the
        // standard error of the mean of 200 000 draws is ~0.13 %
        let m3 = d.iter().map(|x| x.powi(3)).sum::<f64>() / d.len() as f64;
        assert!((m3 / law.mean_cube() - 1.0).abs() < 0.005, "{m3}");
        // untruncated: exp(9 s^2 / 2) m^3
        let wide = Lognormal {
            truncation: 40.0,
            ..law
        };
        let s = 1.2f64.ln();
        assert!((wide.mean_cube() / (median.powi(3) * (4.5 * s * s).exp()) - 1.0).abs() < 1e-12);
    }
}
