//! The Exner tracer check (docs/exner.md): the probabilistic Exner tracer
//! model ([`crate::exner`]) fed by a run's own closures (p_eta, p_e, the
//! entrainment rate, the solid fraction and the transport volume), started
//! from the run's tracer layer at the mark, beside the tracer profiles the
//! same run measures ([`super::tracers`]); error measures and the
//! sensitivity of the error to each closure.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use super::entrainment::{entrainment_events, lag_frames};
use super::plot::{colors, Figure, Kind, Legend, Panel, Series};
use super::report::write_csv;
use super::stats::Histogram;
use super::summary::{label_of, Summary};
use super::tracers::{self, TracerMeasurement, TracerParams};
use super::transport::window_frames;
use crate::exner::{Closures, Density, Model, TracerState};
use crate::io::rundir::RunData;

/// Which densities feed the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ClosureKind {
    /// Gaussian p_eta (eq. 4) and Gaussian p_e (eq. 20b) fits.
    #[default]
    Gaussian,
    /// Gaussian p_eta and the Laplace p_e of eq. 20a (scale s_eta).
    Laplace,
    /// The histograms themselves, as piecewise-linear tables.
    Histogram,
}

/// Which entrainment rate feeds the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum RateKind {
    /// The analysis's entrainment events (eq. 19, 0.5 s look-ahead) per
    /// area and time, times the mean volume of an entrained grain.
    #[default]
    Events,
    /// The volume of grains changing from stationary to moving (u_x
    /// crossing u_th) between consecutive frames, per area and time.
    Transitions,
}

/// Options of the check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckOptions {
    pub closure: ClosureKind,
    pub rate: RateKind,
    /// Depth-bin thickness (d50).
    pub bin_d50: f64,
    /// Time of the mark (s since the flow started); default the analysis
    /// window start t_s.
    pub mark_time: Option<f64>,
    /// a of the tracer layer: tops above eta - a d50.
    pub layer_top_d50: f64,
    /// Model cells per d50.
    pub cells_per_d50: usize,
    /// Largest model time step (s).
    pub dt_max: f64,
    /// theta of the time scheme (1: backward Euler, 0.5: Crank-Nicolson).
    pub theta: f64,
    /// Bins with fewer stationary grains are left out of the error.
    pub min_grains: usize,
    /// Relative perturbation of each closure in the sensitivity table.
    pub perturbation: f64,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            closure: ClosureKind::Gaussian,
            rate: RateKind::Events,
            bin_d50: 0.5,
            mark_time: None,
            layer_top_d50: 0.0,
            cells_per_d50: 20,
            dt_max: 0.01,
            theta: 1.0,
            min_grains: 20,
            perturbation: 0.1,
        }
    }
}

/// Error of a prediction against the DEM.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CheckError {
    /// RMS of f_model - f_DEM over the (frame after the mark, bin) pairs
    /// with at least `min_grains` stationary grains.
    pub rms_profile: f64,
    /// RMS of the transport fraction error over the frames after the mark.
    pub rms_transport: f64,
    /// Pairs in `rms_profile`.
    pub samples: usize,
    /// RMS over the bins at the mark itself (the model's initial layer,
    /// built from the marking rule on its fine grid, against the DEM's).
    pub rms_initial: f64,
}

/// One row of the sensitivity table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sensitivity {
    pub closure: String,
    /// Relative change applied (e.g. +0.1).
    pub change: f64,
    pub rms_profile: f64,
    /// rms_profile minus the unperturbed one.
    pub delta_rms_profile: f64,
    pub rms_transport: f64,
}

/// The result of the check of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExnerCheck {
    pub run_dir: String,
    pub tau_star: f64,
    /// Nominal d50 (m).
    pub d50: f64,
    pub scale_note: Option<String>,
    pub options: CheckOptions,
    /// The closures in SI units (m, s).
    pub closures: Closures,
    /// Entrainment events per unit area and time (1/(m^2 s)) and the mean
    /// volume of an entrained grain (m^3): E = rate x volume with
    /// `rate = events`.
    pub event_rate: f64,
    pub event_volume: f64,
    /// The stationary-to-moving transition rate (m/s), E with
    /// `rate = transitions`.
    pub transition_rate: f64,
    pub mark_time: f64,
    pub tracers: usize,
    /// Fraction of p_e's mass inside the model domain.
    pub p_e_mass_inside: f64,
    /// The model against the DEM, and the frozen profile (no exchange)
    /// against the DEM for scale.
    pub error: CheckError,
    pub error_frozen: CheckError,
    /// 1 - rms_model / rms_frozen (profile).
    pub skill: f64,
    /// Factor on E that minimises the profile RMS (scan over 1/8 to 16).
    pub best_rate_factor: f64,
    pub rms_at_best_rate: f64,
    pub sensitivity: Vec<Sensitivity>,
    /// z~/d50 bin edges and per frame (after the mark) the times (s), the
    /// DEM and model bin fractions and the grain counts.
    pub bin_edges_d50: Vec<f64>,
    pub times: Vec<f64>,
    pub dem: Vec<Vec<Option<f64>>>,
    pub model: Vec<Vec<Option<f64>>>,
    pub grains: Vec<Vec<usize>>,
    pub dem_transport: Vec<Option<f64>>,
    pub model_transport: Vec<f64>,
}

/// A histogram as a piecewise-linear table through the bin centres, zero
/// at the outer edges (scaled by `scale`, e.g. to metres).
fn table(h: &Histogram) -> Density {
    let mut z = vec![h.lo];
    let mut p = vec![0.0];
    for (c, d) in h.centres().into_iter().zip(&h.density) {
        z.push(c);
        p.push(*d);
    }
    z.push(h.hi);
    p.push(0.0);
    Density::Tabulated { z, p }
}

/// The closures of a run from its analysis summary and tracer measurement.
pub fn closures_from(
    s: &Summary,
    meas: &TracerMeasurement,
    event_volume: f64,
    kind: ClosureKind,
    rate_kind: RateKind,
) -> Result<Closures> {
    let bed = &s.bed;
    let ent = &s.entrainment;
    let gauss_eta = match (bed.gaussian, bed.s_eta) {
        (Some(g), _) => Density::Gaussian {
            mean: g.mean,
            std: g.std,
        },
        (None, Some(sd)) => Density::Gaussian { mean: 0.0, std: sd },
        _ => bail!("{}: the analysis has no bed-height fit or s_eta", s.run_dir),
    };
    let (p_eta, p_e) = match kind {
        ClosureKind::Gaussian => {
            let Some(g) = ent.gaussian else {
                bail!(
                    "{}: the analysis has no Gaussian entrainment fit",
                    s.run_dir
                )
            };
            (
                gauss_eta,
                Density::Gaussian {
                    mean: g.mean,
                    std: g.std,
                },
            )
        }
        ClosureKind::Laplace => {
            let Some(l) = ent.laplace else {
                bail!("{}: the analysis has no Laplace entrainment fit", s.run_dir)
            };
            (
                gauss_eta,
                Density::Laplace {
                    offset: l.offset,
                    scale: l.scale,
                },
            )
        }
        ClosureKind::Histogram => {
            let (Some(hb), Some(he)) = (&bed.histogram, &ent.histogram) else {
                bail!(
                    "{}: the analysis has no bed or entrainment histogram",
                    s.run_dir
                )
            };
            (table(hb), table(he))
        }
    };
    let Some(rate) = ent.rate_per_m2_s else {
        bail!("{}: the analysis has no entrainment rate", s.run_dir)
    };
    let c = Closures {
        p_eta,
        p_e,
        entrainment_rate: match rate_kind {
            RateKind::Events => rate * event_volume,
            RateKind::Transitions => meas.transition_rate,
        },
        solid_fraction: meas.solid_fraction.min(1.0),
        transport_volume: meas.transport_volume,
    };
    c.validate()
        .map_err(|e| anyhow::anyhow!("{}: {e}", s.run_dir))?;
    Ok(c)
}

/// Mean volume of the grains entrained in the analysis window (m^3).
fn entrained_volume(run: &RunData, s: &Summary) -> Result<f64> {
    let m = &run.manifest;
    let p = &s.params;
    let frames = window_frames(
        &run.time,
        p.t_start,
        p.t_start + p.window,
        m.output_interval,
    );
    let lag = lag_frames(&run.time, p.entrain_dt, m.output_interval);
    let scan = entrainment_events(run, s.run.u_th, frames, lag, s.bed.eta, p.height_ref);
    if scan.events.is_empty() {
        bail!("{}: no entrainment events in the window", run.dir.display());
    }
    Ok(scan
        .events
        .iter()
        .map(|e| std::f64::consts::PI * run.diameter[e.particle].powi(3) / 6.0)
        .sum::<f64>()
        / scan.events.len() as f64)
}

/// Model predictions on the measurement's bins at its frame times.
struct Prediction {
    bins: Vec<Vec<Option<f64>>>,
    transport: Vec<f64>,
}

fn predict(c: &Closures, meas: &TracerMeasurement, o: &CheckOptions) -> Result<Prediction> {
    let d50 = meas.d50;
    let edges_m: Vec<f64> = meas.bin_edges_d50.iter().map(|e| e * d50).collect();
    let (lo, hi) = (edges_m[0] - d50, edges_m[edges_m.len() - 1]);
    let cells = (((hi - lo) / d50) * o.cells_per_d50 as f64).round() as usize;
    let model = Model::new(c, lo, hi, cells)?;
    let a = o.layer_top_d50 * d50;
    let f0 = meas.frames[0].moving.fraction().unwrap_or(1.0);
    let s0 = TracerState {
        f: model
            .centres()
            .iter()
            .map(|&z| if z < a { 1.0 } else { 0.0 })
            .collect(),
        f_b: f0,
    };
    let times: Vec<f64> = meas.frames.iter().map(|f| f.time).collect();
    let out = model.solve(&s0, meas.mark_time, &times, o.dt_max, o.theta)?;
    Ok(Prediction {
        bins: out
            .iter()
            .map(|s| model.bin_average(&s.f, &edges_m))
            .collect(),
        transport: out.iter().map(|s| s.f_b).collect(),
    })
}

fn errors(p: &Prediction, meas: &TracerMeasurement, min_grains: usize) -> CheckError {
    let (mut se, mut n) = (0.0, 0usize);
    let (mut st, mut nt) = (0.0, 0usize);
    let (mut s0, mut n0) = (0.0, 0usize);
    for (j, b) in meas.frames[0].bins.iter().enumerate() {
        if let (true, Some(d), Some(m)) = (b.grains >= min_grains, b.fraction(), p.bins[0][j]) {
            s0 += (m - d).powi(2);
            n0 += 1;
        }
    }
    for (k, f) in meas.frames.iter().enumerate().skip(1) {
        for (j, b) in f.bins.iter().enumerate() {
            if b.grains < min_grains {
                continue;
            }
            if let (Some(d), Some(m)) = (b.fraction(), p.bins[k][j]) {
                se += (m - d).powi(2);
                n += 1;
            }
        }
        if let Some(d) = f.moving.fraction() {
            st += (p.transport[k] - d).powi(2);
            nt += 1;
        }
    }
    CheckError {
        rms_profile: if n > 0 {
            (se / n as f64).sqrt()
        } else {
            f64::NAN
        },
        rms_transport: if nt > 0 {
            (st / nt as f64).sqrt()
        } else {
            f64::NAN
        },
        samples: n,
        rms_initial: if n0 > 0 {
            (s0 / n0 as f64).sqrt()
        } else {
            f64::NAN
        },
    }
}

/// The check of one run: closures from `summary` (its analysis), tracers
/// measured in `run`.
pub fn exner_check(run: &RunData, summary: &Summary, o: &CheckOptions) -> Result<ExnerCheck> {
    if !(o.perturbation > 0.0 && o.perturbation < 1.0) {
        bail!("exner check: perturbation must be in (0, 1)");
    }
    if o.cells_per_d50 == 0 {
        bail!("exner check: cells per d50 must be at least 1");
    }
    let tp = TracerParams {
        mark_time: o.mark_time.unwrap_or(summary.params.t_start),
        layer_top_d50: o.layer_top_d50,
        u_th: summary.run.u_th,
        column_size_d50: summary.params.column_size_d50,
        solid_band_d50: (1.0, 3.0),
        bin_d50: o.bin_d50,
    };
    let meas = tracers::measure_tracers(run, &tp)?;
    if meas.frames.len() < 2 {
        bail!(
            "{}: the mark at t = {} s leaves no frame after it",
            run.dir.display(),
            meas.mark_time
        );
    }
    let event_volume = entrained_volume(run, summary)?;
    let c = closures_from(summary, &meas, event_volume, o.closure, o.rate)?;
    let base = predict(&c, &meas, o)?;
    let error = errors(&base, &meas, o.min_grains);
    // the frozen profile: the initial bins at every frame
    let frozen = Prediction {
        bins: vec![meas.frames[0].bins.iter().map(|b| b.fraction()).collect(); meas.frames.len()],
        transport: vec![meas.frames[0].moving.fraction().unwrap_or(1.0); meas.frames.len()],
    };
    let error_frozen = errors(&frozen, &meas, o.min_grains);
    // sensitivity: each closure by -/+ perturbation
    let d = o.perturbation;
    let mut sensitivity = Vec::new();
    for sign in [-1.0, 1.0] {
        let k = 1.0 + sign * d;
        let variants: Vec<(&str, Closures)> = vec![
            (
                "p_eta width (s_eta)",
                Closures {
                    p_eta: c.p_eta.perturbed(0.0, k),
                    ..c.clone()
                },
            ),
            (
                "p_e location (z~_e)",
                Closures {
                    p_e: c.p_e.perturbed((k - 1.0) * c.p_e.location(), 1.0),
                    ..c.clone()
                },
            ),
            (
                "p_e width (s_e)",
                Closures {
                    p_e: c.p_e.perturbed(0.0, k),
                    ..c.clone()
                },
            ),
            (
                "entrainment rate E",
                Closures {
                    entrainment_rate: c.entrainment_rate * k,
                    ..c.clone()
                },
            ),
            (
                "transport volume V_b",
                Closures {
                    transport_volume: c.transport_volume * k,
                    ..c.clone()
                },
            ),
            (
                "solid fraction 1 - lambda_p",
                Closures {
                    solid_fraction: (c.solid_fraction * k).min(1.0),
                    ..c.clone()
                },
            ),
        ];
        for (name, cv) in variants {
            let e = errors(&predict(&cv, &meas, o)?, &meas, o.min_grains);
            sensitivity.push(Sensitivity {
                closure: name.to_string(),
                change: sign * d,
                rms_profile: e.rms_profile,
                delta_rms_profile: e.rms_profile - error.rms_profile,
                rms_transport: e.rms_transport,
            });
        }
    }
    // the rate that fits best
    let (mut best, mut best_rms) = (1.0, error.rms_profile);
    for i in -12..=16 {
        let f = libm::pow(2f64, i as f64 / 4.0);
        let cv = Closures {
            entrainment_rate: c.entrainment_rate * f,
            ..c.clone()
        };
        let e = errors(&predict(&cv, &meas, o)?, &meas, o.min_grains);
        if e.rms_profile < best_rms {
            best = f;
            best_rms = e.rms_profile;
        }
    }
    let model_in = Model::new(
        &c,
        (meas.bin_edges_d50[0] - 1.0) * meas.d50,
        meas.bin_edges_d50[meas.bin_edges_d50.len() - 1] * meas.d50,
        8,
    )?;
    Ok(ExnerCheck {
        run_dir: run.dir.display().to_string(),
        tau_star: summary.run.tau_star,
        d50: meas.d50,
        scale_note: summary.scale_note.clone(),
        options: o.clone(),
        closures: c,
        event_rate: summary.entrainment.rate_per_m2_s.unwrap_or(f64::NAN),
        event_volume,
        transition_rate: meas.transition_rate,
        mark_time: meas.mark_time,
        tracers: meas.tracers,
        p_e_mass_inside: model_in.p_e_mass_inside,
        skill: 1.0 - error.rms_profile / error_frozen.rms_profile,
        error,
        error_frozen,
        best_rate_factor: best,
        rms_at_best_rate: best_rms,
        sensitivity,
        bin_edges_d50: meas.bin_edges_d50.clone(),
        times: meas.frames.iter().map(|f| f.time).collect(),
        dem: meas
            .frames
            .iter()
            .map(|f| f.bins.iter().map(|b| b.fraction()).collect())
            .collect(),
        model: base.bins,
        grains: meas
            .frames
            .iter()
            .map(|f| f.bins.iter().map(|b| b.grains).collect())
            .collect(),
        dem_transport: meas.frames.iter().map(|f| f.moving.fraction()).collect(),
        model_transport: base.transport,
    })
}

fn opt(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.6}")).unwrap_or_default()
}

/// Write the tracer measurement alone (`tracers.csv`,
/// `tracers_transport.csv`, `tracers.json`) into `out`.
pub fn write_tracers(out: &Path, meas: &TracerMeasurement) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let a = out.join("tracers.csv");
    write_csv(&a, tracers::TRACERS_HEADER, &meas.profile_rows())?;
    let b = out.join("tracers_transport.csv");
    write_csv(&b, tracers::TRANSPORT_HEADER, &meas.transport_rows())?;
    let c = out.join("tracers.json");
    let mut brief = meas.clone();
    brief.frames.clear();
    std::fs::write(&c, serde_json::to_string_pretty(&brief)?)
        .with_context(|| format!("cannot write {}", c.display()))?;
    Ok(vec![a, b, c])
}

/// Frame indices to draw: the mark and about 1/8, 1/3, 2/3 and all of the
/// span after it.
fn drawn_frames(n: usize) -> Vec<usize> {
    let mut v: Vec<usize> = [0.0, 0.125, 1.0 / 3.0, 2.0 / 3.0, 1.0]
        .iter()
        .map(|f| ((n - 1) as f64 * f).round() as usize)
        .collect();
    v.dedup();
    v
}

/// Write the check into `out`: `exner_profiles.csv`, `exner_transport.csv`,
/// `exner_sensitivity.csv`, `exner.json` and (with `figures`) the figure
/// `exner_tracers.{png,svg}`.
pub fn write_check(out: &Path, c: &ExnerCheck, figures: bool) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut files = Vec::new();
    let mut rows = Vec::new();
    for (k, t) in c.times.iter().enumerate() {
        for j in 0..c.bin_edges_d50.len() - 1 {
            rows.push(vec![
                format!("{t:.6}"),
                format!("{}", c.bin_edges_d50[j]),
                format!("{}", c.bin_edges_d50[j + 1]),
                c.grains[k][j].to_string(),
                opt(c.dem[k][j]),
                opt(c.model[k][j]),
            ]);
        }
    }
    let p = out.join("exner_profiles.csv");
    write_csv(
        &p,
        &[
            "time_s",
            "z_tilde_lo_d50",
            "z_tilde_hi_d50",
            "stationary_grains",
            "f_tracer_dem",
            "f_tracer_model",
        ],
        &rows,
    )?;
    files.push(p);
    let rows: Vec<Vec<String>> = c
        .times
        .iter()
        .enumerate()
        .map(|(k, t)| {
            vec![
                format!("{t:.6}"),
                opt(c.dem_transport[k]),
                format!("{:.6}", c.model_transport[k]),
            ]
        })
        .collect();
    let p = out.join("exner_transport.csv");
    write_csv(
        &p,
        &[
            "time_s",
            "f_tracer_transport_dem",
            "f_tracer_transport_model",
        ],
        &rows,
    )?;
    files.push(p);
    let rows: Vec<Vec<String>> = c
        .sensitivity
        .iter()
        .map(|s| {
            vec![
                s.closure.clone(),
                format!("{}", s.change),
                format!("{:.6}", s.rms_profile),
                format!("{:.6}", s.delta_rms_profile),
                format!("{:.6}", s.rms_transport),
            ]
        })
        .collect();
    let p = out.join("exner_sensitivity.csv");
    write_csv(
        &p,
        &[
            "closure",
            "relative_change",
            "rms_profile",
            "delta_rms_profile",
            "rms_transport",
        ],
        &rows,
    )?;
    files.push(p);
    let p = out.join("exner.json");
    std::fs::write(&p, serde_json::to_string_pretty(c)?)
        .with_context(|| format!("cannot write {}", p.display()))?;
    files.push(p);
    if figures {
        files.extend(figure(out, c)?);
    }
    Ok(files)
}

fn figure(out: &Path, c: &ExnerCheck) -> Result<Vec<PathBuf>> {
    let name = label_of(&c.run_dir).to_string();
    let tag = c
        .scale_note
        .as_ref()
        .map(|n| format!(" [SCALED: {n}]"))
        .unwrap_or_default();
    let palette = [
        colors::GREY,
        colors::BLUE,
        colors::GREEN,
        colors::ORANGE,
        colors::VERMILLION,
    ];
    let mut p = Panel::new(
        format!(
            "Tracers, run {name}, tau* = {:.4}: DEM (points) and Exner model (lines); RMS {:.3}, frozen {:.3}",
            c.tau_star, c.error.rms_profile, c.error_frozen.rms_profile
        ),
        "tracer fraction of the stationary grains f_T (-)",
        "(z_top - eta) / d50 = -z~ / d50 (-)",
    );
    p.set_note(&tag);
    p.height = 700;
    p.x_range = Some((-0.05, 1.2));
    let centres: Vec<f64> = c
        .bin_edges_d50
        .windows(2)
        .map(|w| -0.5 * (w[0] + w[1]))
        .collect();
    for (n, k) in drawn_frames(c.times.len()).into_iter().enumerate() {
        let col = palette[n % palette.len()];
        let dt = c.times[k] - c.mark_time;
        let keep = |j: usize| c.grains[k][j] >= c.options.min_grains;
        let dem: Vec<(f64, f64)> = (0..centres.len())
            .filter(|&j| keep(j))
            .filter_map(|j| c.dem[k][j].map(|f| (f, centres[j])))
            .collect();
        let model: Vec<(f64, f64)> = (0..centres.len())
            .filter(|&j| keep(j))
            .filter_map(|j| c.model[k][j].map(|f| (f, centres[j])))
            .collect();
        p.series.push(Series::new(
            format!("t - t_mark = {dt:.2} s"),
            col,
            Kind::Points(dem),
        ));
        p.series.push(Series::unlabelled(col, Kind::Line(model)));
    }
    p.legend = Legend::UpperRight;
    let mut q = Panel::new(
        format!(
            "Tracer fraction of the grains in transport, run {name}: DEM (points), model (line); RMS {:.3}",
            c.error.rms_transport
        ),
        "t - t_mark (s)",
        "f_T in transport (-)",
    );
    q.height = 400;
    q.y_range = Some((0.0, 1.05));
    let dem: Vec<(f64, f64)> = c
        .times
        .iter()
        .zip(&c.dem_transport)
        .filter_map(|(t, f)| f.map(|f| (t - c.mark_time, f)))
        .collect();
    let model: Vec<(f64, f64)> = c
        .times
        .iter()
        .zip(&c.model_transport)
        .map(|(t, f)| (t - c.mark_time, *f))
        .collect();
    q.series
        .push(Series::unlabelled(colors::BLUE, Kind::Points(dem)));
    q.series
        .push(Series::unlabelled(colors::BLACK, Kind::Line(model)));
    q.legend = Legend::None;
    Figure {
        width: 1000,
        panels: vec![p, q],
    }
    .render(&out.join("exner_tracers"))
}

/// Write `exner_check.csv`: one row per run ([`CHECK_HEADER`]).
pub fn write_check_table(path: &Path, checks: &[(String, ExnerCheck)]) -> Result<()> {
    write_csv(path, CHECK_HEADER, &check_table_rows(checks))
}

/// Check table of several runs (one row per run) for `exner_check.csv`.
pub fn check_table_rows(checks: &[(String, ExnerCheck)]) -> Vec<Vec<String>> {
    checks
        .iter()
        .map(|(label, c)| {
            let worst = c
                .sensitivity
                .iter()
                .max_by(|a, b| {
                    a.delta_rms_profile
                        .abs()
                        .total_cmp(&b.delta_rms_profile.abs())
                })
                .map(|s| s.closure.clone())
                .unwrap_or_default();
            let d50 = c.d50;
            let width = |d: &Density| match d {
                Density::Gaussian { std, .. } => format!("{:.4}", std / d50),
                Density::Laplace { scale, .. } => format!("{:.4}", scale / d50),
                Density::Tabulated { .. } => String::new(),
            };
            vec![
                label.clone(),
                format!("{:.4}", c.tau_star),
                width(&c.closures.p_eta),
                format!("{:.4}", c.closures.p_e.location() / d50),
                width(&c.closures.p_e),
                c.tracers.to_string(),
                format!("{:.4e}", c.closures.entrainment_rate),
                format!("{:.4e}", c.event_rate),
                format!("{:.4e}", c.transition_rate),
                format!("{:.4}", c.closures.solid_fraction),
                format!("{:.4}", c.closures.transport_volume / d50),
                format!("{:.4}", c.error.rms_profile),
                format!("{:.4}", c.error_frozen.rms_profile),
                format!("{:.3}", c.skill),
                format!("{:.4}", c.error.rms_transport),
                format!("{:.3}", c.best_rate_factor),
                format!("{:.4}", c.rms_at_best_rate),
                worst,
            ]
        })
        .collect()
}

/// Header of `exner_check.csv`.
pub const CHECK_HEADER: &[&str] = &[
    "run",
    "tau_star",
    "s_eta_d50",
    "z_e_d50",
    "s_e_d50",
    "tracers",
    "entrainment_rate_m_s",
    "event_rate_per_m2_s",
    "transition_rate_m_s",
    "solid_fraction",
    "transport_volume_d50",
    "rms_profile",
    "rms_profile_frozen",
    "skill",
    "rms_transport",
    "best_rate_factor",
    "rms_at_best_rate",
    "most_sensitive_closure",
];
