//! The probabilistic Exner tracer model at mobile-bed equilibrium (Parker,
//! Paola & Leclair 2000; Wong et al. 2007): pure numerics, no I/O.
//!
//! The bed is described in the depth coordinate z~ = eta - z (positive into
//! the bed, negative above the mean bed eta), the same as the paper's
//! eqs. 4 and 20. With
//!
//! - p_eta(z~): the density of the local bed-surface depth z~_s = eta - z_top,
//!   so that P_s(z~) = Prob(z~_s <= z~) is the probability that level z~ lies
//!   inside the deposit;
//! - p_e(z~): the density of the entrainment depths (eq. 20);
//! - E: the volumetric entrainment rate per unit bed area (m/s), balanced by
//!   an equal deposition rate D = E with p_d = p_e (mobile-bed equilibrium);
//! - c_b = 1 - lambda_p: the solid fraction of the deposit;
//! - V_b: the volume of grains in transport per unit bed area (m);
//!
//! the tracer fraction F(z~, t) of the deposit and f_b(t) of the grains in
//! transport obey (docs/exner.md has the derivation and every assumption)
//!
//! ```text
//! c_b P_s(z~) dF/dt = E p_e(z~) (f_b - F)
//! V_b df_b/dt       = E ( integral p_e F dz~ - f_b )
//! ```
//!
//! (with V_b = 0 the second line becomes f_b = integral p_e F dz~). The
//! total c_b integral P_s F dz~ + V_b f_b is conserved.
//!
//! Discretisation ([`Model`]): finite volumes in z~ (cell averages of
//! c_b P_s F; the cell integrals of P_s and p_e are exact for the analytic
//! densities and for piecewise-linear tables), and the theta scheme in time
//! (theta = 1: backward Euler, first order, L-stable and monotone: F stays
//! within the range of its initial values for any step; theta = 1/2:
//! Crank-Nicolson, second order, A-stable). Each step is solved exactly (a
//! scalar equation for f_b, then each cell), so the discrete total is
//! conserved to round-off for any time step.

// `!(x > 0.0)` is used on purpose throughout: unlike `x <= 0.0` it also
// rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors of the model (bad closures or grid).
#[derive(Debug, Error, PartialEq)]
pub enum ExnerError {
    #[error("exner: {0}")]
    Invalid(String),
}

type Result<T> = std::result::Result<T, ExnerError>;

fn bad<T>(msg: impl Into<String>) -> Result<T> {
    Err(ExnerError::Invalid(msg.into()))
}

/// A probability density in z~ (m, or any length unit used consistently).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Density {
    /// Gaussian of mean `mean` and standard deviation `std` (eqs. 4, 20b).
    Gaussian { mean: f64, std: f64 },
    /// Laplace exp(-|z~ - offset| / scale) / (2 scale) (eqs. 5, 20a).
    Laplace { offset: f64, scale: f64 },
    /// Piecewise linear between the nodes `z` (increasing) with values `p`
    /// (>= 0), zero outside, renormalised to unit mass.
    Tabulated { z: Vec<f64>, p: Vec<f64> },
}

fn std_normal_cdf(u: f64) -> f64 {
    0.5 * libm::erfc(-u / std::f64::consts::SQRT_2)
}

fn std_normal_pdf(u: f64) -> f64 {
    libm::exp(-0.5 * u * u) / (2.0 * std::f64::consts::PI).sqrt()
}

impl Density {
    /// Check the parameters.
    pub fn validate(&self, what: &str) -> Result<()> {
        match self {
            Density::Gaussian { mean, std } => {
                if !(mean.is_finite() && std.is_finite() && *std > 0.0) {
                    return bad(format!(
                        "{what}: Gaussian needs a finite mean and std > 0 (got mean = {mean}, std = {std})"
                    ));
                }
            }
            Density::Laplace { offset, scale } => {
                if !(offset.is_finite() && scale.is_finite() && *scale > 0.0) {
                    return bad(format!(
                        "{what}: Laplace needs a finite offset and scale > 0 (got offset = {offset}, scale = {scale})"
                    ));
                }
            }
            Density::Tabulated { z, p } => {
                if z.len() < 2 || z.len() != p.len() {
                    return bad(format!(
                        "{what}: a table needs at least 2 nodes and as many values as nodes (got {} nodes, {} values)",
                        z.len(),
                        p.len()
                    ));
                }
                if z.iter().any(|v| !v.is_finite()) || z.windows(2).any(|w| !(w[1] > w[0])) {
                    return bad(format!("{what}: table nodes must be finite and increasing"));
                }
                if p.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
                    return bad(format!("{what}: table values must be finite and >= 0"));
                }
                if self.table_mass() <= 0.0 {
                    return bad(format!("{what}: table has zero mass"));
                }
            }
        }
        Ok(())
    }

    fn table_mass(&self) -> f64 {
        match self {
            Density::Tabulated { z, p } => z
                .windows(2)
                .zip(p.windows(2))
                .map(|(z, p)| 0.5 * (p[0] + p[1]) * (z[1] - z[0]))
                .sum(),
            _ => 1.0,
        }
    }

    /// The density at `x`.
    pub fn pdf(&self, x: f64) -> f64 {
        match self {
            Density::Gaussian { mean, std } => std_normal_pdf((x - mean) / std) / std,
            Density::Laplace { offset, scale } => {
                libm::exp(-(x - offset).abs() / scale) / (2.0 * scale)
            }
            Density::Tabulated { z, p } => {
                if x < z[0] || x > z[z.len() - 1] {
                    return 0.0;
                }
                let j = z.partition_point(|v| *v <= x).clamp(1, z.len() - 1) - 1;
                let t = (x - z[j]) / (z[j + 1] - z[j]);
                (p[j] + t * (p[j + 1] - p[j])) / self.table_mass()
            }
        }
    }

    /// The cumulative distribution at `x`.
    pub fn cdf(&self, x: f64) -> f64 {
        match self {
            Density::Gaussian { mean, std } => std_normal_cdf((x - mean) / std),
            Density::Laplace { offset, scale } => {
                let u = (x - offset) / scale;
                if u < 0.0 {
                    0.5 * libm::exp(u)
                } else {
                    1.0 - 0.5 * libm::exp(-u)
                }
            }
            Density::Tabulated { .. } => self.table_integrals(x).0,
        }
    }

    /// G(x) = integral of the cdf from -infinity to `x` (finite: the
    /// densities have light left tails), so that the mean of the cdf over
    /// [a, b] is (G(b) - G(a)) / (b - a).
    pub fn cdf_integral(&self, x: f64) -> f64 {
        match self {
            Density::Gaussian { mean, std } => {
                let u = (x - mean) / std;
                (x - mean) * std_normal_cdf(u) + std * std_normal_pdf(u)
            }
            Density::Laplace { offset, scale } => {
                let d = x - offset;
                if d < 0.0 {
                    0.5 * scale * libm::exp(d / scale)
                } else {
                    d + 0.5 * scale * libm::exp(-d / scale)
                }
            }
            Density::Tabulated { .. } => self.table_integrals(x).1,
        }
    }

    /// (cdf, cdf integral) of a table at `x`, exact for the piecewise-linear
    /// density.
    fn table_integrals(&self, x: f64) -> (f64, f64) {
        let Density::Tabulated { z, p } = self else {
            unreachable!("table_integrals on an analytic density")
        };
        let m = self.table_mass();
        let (mut c, mut g) = (0.0, 0.0);
        if x <= z[0] {
            return (0.0, 0.0);
        }
        for j in 0..z.len() - 1 {
            let h = z[j + 1] - z[j];
            let (p0, p1) = (p[j] / m, p[j + 1] / m);
            let slope = (p1 - p0) / h;
            let t = (x - z[j]).min(h);
            let c_t = c + p0 * t + 0.5 * slope * t * t;
            let g_t = g + c * t + 0.5 * p0 * t * t + slope * t * t * t / 6.0;
            if x <= z[j + 1] {
                return (c_t, g_t);
            }
            c = c_t;
            g = g_t;
        }
        // past the last node the cdf is 1
        (1.0, g + (x - z[z.len() - 1]))
    }

    /// This density with its location shifted by `dx` and its width scaled
    /// by `k` about the location (a table is scaled about its mean).
    pub fn perturbed(&self, dx: f64, k: f64) -> Density {
        match self {
            Density::Gaussian { mean, std } => Density::Gaussian {
                mean: mean + dx,
                std: std * k,
            },
            Density::Laplace { offset, scale } => Density::Laplace {
                offset: offset + dx,
                scale: scale * k,
            },
            Density::Tabulated { z, p } => {
                let m = self.table_mass();
                let mean: f64 = z
                    .windows(2)
                    .zip(p.windows(2))
                    .map(|(z, p)| 0.5 * (p[0] * z[0] + p[1] * z[1]) * (z[1] - z[0]))
                    .sum::<f64>()
                    / m;
                Density::Tabulated {
                    z: z.iter().map(|v| mean + dx + k * (v - mean)).collect(),
                    p: p.clone(),
                }
            }
        }
    }

    /// The location parameter (mean, offset, or the table's mean).
    pub fn location(&self) -> f64 {
        match self {
            Density::Gaussian { mean, .. } => *mean,
            Density::Laplace { offset, .. } => *offset,
            Density::Tabulated { z, p } => {
                z.windows(2)
                    .zip(p.windows(2))
                    .map(|(z, p)| 0.5 * (p[0] * z[0] + p[1] * z[1]) * (z[1] - z[0]))
                    .sum::<f64>()
                    / self.table_mass()
            }
        }
    }
}

/// The closures of the model (all lengths in one unit, e.g. m, times in s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Closures {
    /// Density of the bed-surface depth z~_s = eta - z_top.
    pub p_eta: Density,
    /// Density of the entrainment (= deposition) depths.
    pub p_e: Density,
    /// Volumetric entrainment rate per unit bed area (length / time).
    pub entrainment_rate: f64,
    /// Solid fraction of the deposit, 1 - lambda_p, in (0, 1].
    pub solid_fraction: f64,
    /// Volume of grains in transport per unit bed area (length; 0: the
    /// transported grains are a well-mixed sample of what was just
    /// entrained).
    pub transport_volume: f64,
}

impl Closures {
    pub fn validate(&self) -> Result<()> {
        self.p_eta.validate("p_eta")?;
        self.p_e.validate("p_e")?;
        if !(self.entrainment_rate.is_finite() && self.entrainment_rate >= 0.0) {
            return bad(format!(
                "entrainment rate must be finite and >= 0 (got {})",
                self.entrainment_rate
            ));
        }
        if !(self.solid_fraction > 0.0 && self.solid_fraction <= 1.0) {
            return bad(format!(
                "solid fraction must be in (0, 1] (got {})",
                self.solid_fraction
            ));
        }
        if !(self.transport_volume.is_finite() && self.transport_volume >= 0.0) {
            return bad(format!(
                "transport volume must be finite and >= 0 (got {})",
                self.transport_volume
            ));
        }
        Ok(())
    }
}

/// The discretised model on `cells` equal cells over [lo, hi] in z~.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// Cell edges, cells + 1 increasing values.
    pub edges: Vec<f64>,
    /// Sediment volume per unit area in each cell: c_b integral of P_s.
    pub sediment: Vec<f64>,
    /// p_e mass of each cell, renormalised to sum to 1 over the domain.
    pub weight: Vec<f64>,
    /// p_e mass of the domain before renormalisation (1 - what lies outside).
    pub p_e_mass_inside: f64,
    /// E (length / time).
    pub entrainment_rate: f64,
    /// V_b (length).
    pub transport_volume: f64,
}

/// The tracer state: cell averages F_i and the transport fraction f_b.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TracerState {
    pub f: Vec<f64>,
    pub f_b: f64,
}

impl Model {
    /// Discretise `c` on `cells` equal cells over [lo, hi].
    pub fn new(c: &Closures, lo: f64, hi: f64, cells: usize) -> Result<Model> {
        c.validate()?;
        if cells == 0 || !(lo.is_finite() && hi.is_finite() && hi > lo) {
            return bad(format!(
                "grid: need cells >= 1 and lo < hi (got {cells} cells over [{lo}, {hi}])"
            ));
        }
        let h = (hi - lo) / cells as f64;
        let edges: Vec<f64> = (0..=cells).map(|i| lo + i as f64 * h).collect();
        let g: Vec<f64> = edges.iter().map(|&x| c.p_eta.cdf_integral(x)).collect();
        let sediment: Vec<f64> = g
            .windows(2)
            .map(|w| c.solid_fraction * (w[1] - w[0]).max(0.0))
            .collect();
        let cdf: Vec<f64> = edges.iter().map(|&x| c.p_e.cdf(x)).collect();
        let raw: Vec<f64> = cdf.windows(2).map(|w| (w[1] - w[0]).max(0.0)).collect();
        let mass: f64 = raw.iter().sum();
        if !(mass > 0.0) {
            return bad(format!(
                "p_e has no mass in the domain [{lo}, {hi}]: widen the domain"
            ));
        }
        if !sediment.iter().zip(&raw).any(|(s, w)| *s > 0.0 && *w > 0.0) {
            return bad("p_e has no mass where the deposit is (P_s = 0 wherever p_e > 0)");
        }
        Ok(Model {
            edges,
            sediment,
            weight: raw.iter().map(|w| w / mass).collect(),
            p_e_mass_inside: mass,
            entrainment_rate: c.entrainment_rate,
            transport_volume: c.transport_volume,
        })
    }

    pub fn cells(&self) -> usize {
        self.sediment.len()
    }

    /// Cell centres.
    pub fn centres(&self) -> Vec<f64> {
        self.edges.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect()
    }

    /// Total tracer volume per unit area: sum S_i F_i + V_b f_b.
    pub fn total(&self, s: &TracerState) -> f64 {
        self.sediment
            .iter()
            .zip(&s.f)
            .map(|(a, b)| a * b)
            .sum::<f64>()
            + self.transport_volume * s.f_b
    }

    /// p_e-weighted mean of F: the tracer fraction of what is entrained.
    pub fn entrained_fraction(&self, f: &[f64]) -> f64 {
        self.weight.iter().zip(f).map(|(w, f)| w * f).sum()
    }

    /// One theta-scheme step of length `dt` (theta in [1/2, 1]).
    pub fn step(&self, s: &mut TracerState, dt: f64, theta: f64) {
        let c = dt * self.entrainment_rate;
        if !(c > 0.0) {
            return;
        }
        let vb = self.transport_volume;
        let fbar = self.entrained_fraction(&s.f);
        let fb = s.f_b;
        // F_i' = alpha_i + beta_i f_b'
        let mut sum_wa = 0.0;
        let mut sum_wb = 0.0;
        let mut ab = Vec::with_capacity(self.cells());
        for ((&si, &wi), &fi) in self.sediment.iter().zip(&self.weight).zip(&s.f) {
            let a = c * wi;
            let den = si + theta * a;
            let (alpha, beta) = if den > 0.0 {
                (
                    (si * fi + (1.0 - theta) * a * (fb - fi)) / den,
                    theta * a / den,
                )
            } else {
                (fi, 0.0)
            };
            sum_wa += wi * alpha;
            sum_wb += wi * beta;
            ab.push((alpha, beta));
        }
        let den = vb + c * theta * (1.0 - sum_wb);
        let fb_new = if den > 0.0 {
            (vb * fb + c * theta * sum_wa + c * (1.0 - theta) * (fbar - fb)) / den
        } else {
            fb
        };
        for (fi, (alpha, beta)) in s.f.iter_mut().zip(ab) {
            *fi = alpha + beta * fb_new;
        }
        s.f_b = fb_new;
    }

    /// Integrate from `s0` at time `t0` and return the states at `times`
    /// (increasing, >= t0), with steps of at most `dt_max`; each output
    /// interval is split into equal steps.
    pub fn solve(
        &self,
        s0: &TracerState,
        t0: f64,
        times: &[f64],
        dt_max: f64,
        theta: f64,
    ) -> Result<Vec<TracerState>> {
        if s0.f.len() != self.cells() {
            return bad(format!(
                "initial state has {} cells, the grid {}",
                s0.f.len(),
                self.cells()
            ));
        }
        if !(dt_max > 0.0 && dt_max.is_finite()) {
            return bad(format!("time step must be positive (got {dt_max})"));
        }
        if !(0.5..=1.0).contains(&theta) {
            return bad(format!("theta must be in [0.5, 1] (got {theta})"));
        }
        let mut s = s0.clone();
        let mut t = t0;
        let mut out = Vec::with_capacity(times.len());
        for &tk in times {
            if !(tk >= t) {
                return bad(format!(
                    "output times must be increasing and >= t0 (got {tk} after {t})"
                ));
            }
            let span = tk - t;
            let n = (span / dt_max)
                .ceil()
                .max(if span > 0.0 { 1.0 } else { 0.0 }) as usize;
            for _ in 0..n {
                self.step(&mut s, span / n as f64, theta);
            }
            t = tk;
            out.push(s.clone());
        }
        Ok(out)
    }

    /// Sediment-weighted averages of F over the bins `bin_edges`
    /// (sum S_i F_i / sum S_i over the cells whose centre lies in the bin;
    /// None for a bin with no sediment). This is the quantity the DEM
    /// measures: tracer volume over grain volume in the bin.
    pub fn bin_average(&self, f: &[f64], bin_edges: &[f64]) -> Vec<Option<f64>> {
        let nb = bin_edges.len().saturating_sub(1);
        let mut num = vec![0.0; nb];
        let mut den = vec![0.0; nb];
        for (i, x) in self.centres().into_iter().enumerate() {
            let b = bin_edges.partition_point(|e| *e <= x);
            if b == 0 || b > nb {
                continue;
            }
            num[b - 1] += self.sediment[i] * f[i];
            den[b - 1] += self.sediment[i];
        }
        num.iter()
            .zip(&den)
            .map(|(n, d)| (*d > 0.0).then(|| n / d))
            .collect()
    }

    /// Cell values from bin values: each cell takes the value of the bin
    /// its centre lies in (`outside` outside the bins).
    pub fn from_bins(&self, bin_edges: &[f64], values: &[f64], outside: (f64, f64)) -> Vec<f64> {
        let nb = values.len().min(bin_edges.len().saturating_sub(1));
        self.centres()
            .into_iter()
            .map(|x| {
                let b = bin_edges.partition_point(|e| *e <= x);
                if b == 0 {
                    outside.0
                } else if b > nb {
                    outside.1
                } else {
                    values[b - 1]
                }
            })
            .collect()
    }

    /// Exchange rate coefficient k_i = E w_i / S_i (1/time): the inverse
    /// residence time of the deposit in cell i.
    pub fn rate(&self) -> Vec<f64> {
        self.sediment
            .iter()
            .zip(&self.weight)
            .map(|(s, w)| {
                if *s > 0.0 {
                    self.entrainment_rate * w / s
                } else {
                    f64::INFINITY
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests;
