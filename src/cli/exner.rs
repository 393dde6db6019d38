//! `bedload tracers` and `bedload exner` (docs/exner.md): a thin layer over
//! `bedload::analysis::{tracers, exner_check}`; bad input is an
//! [`InputError`] (exit code 2).

use anyhow::{Context, Result};
use bedload::analysis::exner_check::{self, CheckOptions, ClosureKind, ExnerCheck, RateKind};
use bedload::analysis::tracers::{measure_tracers, TracerParams};
use bedload::analysis::{self, RunData, Summary};
use bedload::error::InputError;
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};

fn input(msg: impl Into<String>) -> anyhow::Error {
    InputError::Other(msg.into()).into()
}

/// The densities fed to the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Closure {
    /// Gaussian fits of p_eta (eq. 4) and p_e (eq. 20b)
    Gaussian,
    /// Gaussian p_eta and the Laplace p_e of eq. 20a (scale s_eta)
    Laplace,
    /// The run's histograms of bed and entrainment heights, as tables
    Histogram,
}

/// The entrainment rate fed to the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Rate {
    /// Entrainment events of the analysis (eq. 19) x the mean entrained-grain volume
    Events,
    /// Grain volume changing from stationary to moving between frames
    Transitions,
}

/// The tracer layer.
#[derive(Args, Debug, Clone)]
pub struct LayerArgs {
    /// Time of the marking, s since the flow started [default: the analysis
    /// window start t_s]
    #[arg(long = "at", value_name = "S")]
    at: Option<f64>,
    /// The grains whose tops lie above eta - A d50 at the mark are tracers
    #[arg(
        long,
        value_name = "A",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    layer_top_d50: f64,
    /// Depth-bin thickness, d50 (bin edges at its multiples about the mean bed)
    #[arg(long, value_name = "B", default_value_t = 0.5)]
    bin_d50: f64,
}

impl LayerArgs {
    fn check(&self) -> Result<()> {
        if let Some(t) = self.at {
            if !(t.is_finite() && t >= 0.0) {
                return Err(input(format!("--at = {t} must be >= 0")));
            }
        }
        if !(self.layer_top_d50.is_finite()
            && self.layer_top_d50 > -5.0
            && self.layer_top_d50 < 20.0)
        {
            return Err(input(format!(
                "--layer-top-d50 = {} must be in (-5, 20)",
                self.layer_top_d50
            )));
        }
        if !(self.bin_d50.is_finite() && self.bin_d50 >= 0.05 && self.bin_d50 <= 10.0) {
            return Err(input(format!(
                "--bin-d50 = {} must be in [0.05, 10]",
                self.bin_d50
            )));
        }
        Ok(())
    }
}

/// `bedload tracers`.
#[derive(Args, Debug)]
pub struct TracersArgs {
    /// Run directory (with manifest.json and snapshots/)
    run_dir: PathBuf,
    #[command(flatten)]
    layer: LayerArgs,
    /// Output directory [default: RUN_DIR/analysis/tracers]
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

/// `bedload exner`.
#[derive(Args, Debug)]
pub struct ExnerArgs {
    /// A run directory analysed by `bedload analyze` (closures from its
    /// analysis/summary.json), or a sweep directory (every analysed run in it)
    path: PathBuf,
    /// The densities p_eta and p_e
    #[arg(long, value_enum, default_value_t = Closure::Gaussian)]
    closure: Closure,
    /// The entrainment rate E
    #[arg(long, value_enum, default_value_t = Rate::Events)]
    rate: Rate,
    #[command(flatten)]
    layer: LayerArgs,
    /// Model cells per d50
    #[arg(long, value_name = "N", default_value_t = 20)]
    cells_per_d50: usize,
    /// Largest model time step, s
    #[arg(long, value_name = "S", default_value_t = 0.01)]
    dt: f64,
    /// Time scheme: 1 backward Euler (monotone), 0.5 Crank-Nicolson
    #[arg(long, value_name = "X", default_value_t = 1.0)]
    theta: f64,
    /// Depth bins with fewer stationary grains are left out of the error
    #[arg(long, value_name = "N", default_value_t = 20)]
    min_grains: usize,
    /// Relative perturbation of each closure in the sensitivity table
    #[arg(long, value_name = "X", default_value_t = 0.1)]
    perturbation: f64,
    /// Output directory [default: RUN_DIR/analysis/exner; for a sweep
    /// SWEEP_DIR/exner, with each run's in SWEEP_DIR/exner/LABEL]
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Write no figures
    #[arg(long)]
    no_figures: bool,
}

impl ExnerArgs {
    fn options(&self) -> Result<CheckOptions> {
        self.layer.check()?;
        if self.cells_per_d50 == 0 || self.cells_per_d50 > 10_000 {
            return Err(input(format!(
                "--cells-per-d50 = {} must be between 1 and 10000",
                self.cells_per_d50
            )));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(input(format!("--dt = {} must be positive", self.dt)));
        }
        if !(0.5..=1.0).contains(&self.theta) {
            return Err(input(format!(
                "--theta = {} must be in [0.5, 1]",
                self.theta
            )));
        }
        if !(self.perturbation > 0.0 && self.perturbation < 1.0) {
            return Err(input(format!(
                "--perturbation = {} must be in (0, 1)",
                self.perturbation
            )));
        }
        Ok(CheckOptions {
            closure: match self.closure {
                Closure::Gaussian => ClosureKind::Gaussian,
                Closure::Laplace => ClosureKind::Laplace,
                Closure::Histogram => ClosureKind::Histogram,
            },
            rate: match self.rate {
                Rate::Events => RateKind::Events,
                Rate::Transitions => RateKind::Transitions,
            },
            bin_d50: self.layer.bin_d50,
            mark_time: self.layer.at,
            layer_top_d50: self.layer.layer_top_d50,
            cells_per_d50: self.cells_per_d50,
            dt_max: self.dt,
            theta: self.theta,
            min_grains: self.min_grains,
            perturbation: self.perturbation,
        })
    }
}

fn is_run_dir(dir: &Path) -> bool {
    dir.join("manifest.json").is_file() && dir.join("snapshots").join("time.npy").is_file()
}

fn load_summary(dir: &Path) -> Result<Summary> {
    let p = dir.join("analysis").join("summary.json");
    if !p.is_file() {
        return Err(input(format!(
            "{} has no analysis/summary.json: run `bedload analyze {}` first",
            dir.display(),
            dir.display()
        )));
    }
    let text =
        std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
    serde_json::from_str(&text).with_context(|| format!("cannot parse {}", p.display()))
}

/// `bedload tracers RUN_DIR`.
pub fn tracers(a: TracersArgs) -> Result<()> {
    a.layer.check()?;
    if !is_run_dir(&a.run_dir) {
        return Err(input(format!(
            "{} is not a run directory with snapshots (manifest.json, snapshots/time.npy)",
            a.run_dir.display()
        )));
    }
    let run = RunData::load(&a.run_dir)?;
    let m = &run.manifest;
    // the analysis's threshold and window start when there is one
    let (u_th, t_s, col) = match load_summary(&a.run_dir) {
        Ok(s) => (s.run.u_th, s.params.t_start, s.params.column_size_d50),
        Err(_) => {
            let p = analysis::AnalysisParams::default();
            let (_, u_th) = analysis::single::threshold_velocity(
                m.u_tau,
                p.tau_c_star,
                m.rho_s,
                m.rho_f,
                m.g,
                m.d50_nominal,
                p.a_u,
            );
            (u_th, m.spinup, p.column_size_d50)
        }
    };
    let tp = TracerParams {
        mark_time: a.layer.at.unwrap_or(t_s),
        layer_top_d50: a.layer.layer_top_d50,
        u_th,
        column_size_d50: col,
        solid_band_d50: (1.0, 3.0),
        bin_d50: a.layer.bin_d50,
    };
    let meas = measure_tracers(&run, &tp)?;
    let out = a
        .out
        .unwrap_or_else(|| a.run_dir.join("analysis").join("tracers"));
    let files = exner_check::write_tracers(&out, &meas)?;
    let last = meas.frames.last().expect("at least the mark frame");
    println!(
        "{} tracers marked at t = {:.3} s (tops above eta - {} d50); at t = {:.3} s: {:.3} of the tracer volume in the bed, tracer fraction in transport {}",
        meas.tracers,
        meas.mark_time,
        tp.layer_top_d50,
        last.time,
        last.bins.iter().map(|b| b.tracer_volume).sum::<f64>() / meas.tracer_volume,
        last.moving
            .fraction()
            .map(|f| format!("{f:.3}"))
            .unwrap_or_else(|| "- (nothing in transport)".into())
    );
    println!(
        "solid fraction {:.3}, transport volume {:.4} d50; files: {}",
        meas.solid_fraction,
        meas.transport_volume / meas.d50,
        files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

fn print_check(label: &str, c: &ExnerCheck) {
    let d50 = c.d50;
    println!(
        "run {label} (tau* = {:.4}): {} tracers; E = {:.3e} m/s (events: {:.3e} /m^2/s x {:.3e} m^3; transitions: {:.3e} m/s), 1 - lambda_p = {:.3}, V_b = {:.4} d50",
        c.tau_star,
        c.tracers,
        c.closures.entrainment_rate,
        c.event_rate,
        c.event_volume,
        c.transition_rate,
        c.closures.solid_fraction,
        c.closures.transport_volume / d50
    );
    println!(
        "  profile RMS {:.4} (frozen profile {:.4}, skill {:.2}; at the mark {:.4}); transport RMS {:.4}; best E factor {:.2} (RMS {:.4})",
        c.error.rms_profile,
        c.error_frozen.rms_profile,
        c.skill,
        c.error.rms_initial,
        c.error.rms_transport,
        c.best_rate_factor,
        c.rms_at_best_rate
    );
    for s in &c.sensitivity {
        println!(
            "  {:>+4.0}% {:<28} profile RMS {:.4} ({:+.4})",
            100.0 * s.change,
            s.closure,
            s.rms_profile,
            s.delta_rms_profile
        );
    }
}

fn check_one(dir: &Path, o: &CheckOptions, out: &Path, figures: bool) -> Result<ExnerCheck> {
    let summary = load_summary(dir)?;
    let run = RunData::load(dir)?;
    let c = exner_check::exner_check(&run, &summary, o)
        .with_context(|| format!("Exner check of {}", dir.display()))?;
    exner_check::write_check(out, &c, figures)?;
    Ok(c)
}

/// The Exner check of every analysed run in `sweep_dir` (subdirectories
/// that are run directories with an analysis), each into `out/LABEL`, and
/// the table `out/exner_check.csv`.
pub fn check_sweep(sweep_dir: &Path, o: &CheckOptions, out: &Path, figures: bool) -> Result<()> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(sweep_dir)
        .with_context(|| format!("cannot read {}", sweep_dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| is_run_dir(p) && p.join("analysis").join("summary.json").is_file())
        .collect();
    dirs.sort();
    if dirs.is_empty() {
        return Err(input(format!(
            "{} holds no analysed run directory (RUN/manifest.json and RUN/analysis/summary.json)",
            sweep_dir.display()
        )));
    }
    let mut checks = Vec::new();
    for d in &dirs {
        let label = d
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let c = check_one(d, o, &out.join(&label), figures)?;
        print_check(&label, &c);
        checks.push((label, c));
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let p = out.join("exner_check.csv");
    exner_check::write_check_table(&p, &checks)?;
    println!("table of {} runs: {}", checks.len(), p.display());
    Ok(())
}

/// `bedload exner PATH`.
pub fn exner(a: ExnerArgs) -> Result<()> {
    let o = a.options()?;
    if !a.path.is_dir() {
        return Err(input(format!("{} is not a directory", a.path.display())));
    }
    if is_run_dir(&a.path) {
        let out = a
            .out
            .clone()
            .unwrap_or_else(|| a.path.join("analysis").join("exner"));
        let label = a
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let c = check_one(&a.path, &o, &out, !a.no_figures)?;
        print_check(&label, &c);
        println!("files in {}", out.display());
        Ok(())
    } else {
        let out = a.out.clone().unwrap_or_else(|| a.path.join("exner"));
        check_sweep(&a.path, &o, &out, !a.no_figures)
    }
}

/// The check a sweep runs with `--exner`: default options.
pub fn sweep_hook(sweep_dir: &Path) -> Result<()> {
    check_sweep(
        sweep_dir,
        &CheckOptions::default(),
        &sweep_dir.join("exner"),
        true,
    )
}
