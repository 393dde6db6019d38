//! The per-run analysis's parameters and results ([`AnalysisParams`],
//! [`Summary`] and its parts), as written to `summary.json`, and the text
//! summary (docs/analysis.md).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use super::stats::{GaussianFit, Histogram, LaplaceFit, MeanStd};
use crate::io::rundir::RunData;

/// Which point of a particle gives its entrainment height.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum HeightRef {
    /// The particle top z + r: the same reference as the bed surface
    /// (default).
    #[default]
    Top,
    /// The particle centre z.
    Centre,
    /// The particle bottom z - r.
    Bottom,
}

impl HeightRef {
    /// The height (m) of a particle with centre height `z` and radius `r`.
    pub fn of(self, z: f64, r: f64) -> f64 {
        match self {
            HeightRef::Top => z + r,
            HeightRef::Centre => z,
            HeightRef::Bottom => z - r,
        }
    }
}

/// At which frame an entrained grain's height "prior to entrainment" is
/// read (docs/analysis.md, "Readings").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum EventFrame {
    /// The frame k where the displacement test first holds (default: the
    /// plainest reading of eq. 19).
    #[default]
    Trigger,
    /// The last stationary frame before the grain is first seen moving.
    LastStationary,
    /// The first frame at which it is seen moving.
    FirstMoving,
    /// The highest of the frames over `entrain_dt` before k, and k.
    MaxBefore,
    /// The mean over the frames over `entrain_dt` before k, and k.
    MeanBefore,
}

/// Which grains count as stationary, for the bed surface and the events.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Stationary {
    /// Streamwise velocity below the threshold, u_x < u_th (default, SPEC 6).
    #[default]
    Ux,
    /// Speed below the threshold, |u| < u_th.
    Speed,
    /// Streamwise velocity below the mean fluid velocity at the grain's
    /// centre, u_x < u_f(z) (the paper's words for the bed tracker,
    /// `flow.tracker = "fluid"`; the log law of the run with the zero plane
    /// of each frame).
    Fluid,
}

impl Stationary {
    /// Whether velocity `v` (m/s) is stationary below `u_th` (m/s), with
    /// `u_f` the fluid velocity at the grain (m/s, asked only by
    /// [`Stationary::Fluid`]).
    #[inline]
    pub fn holds(self, v: [f64; 3], u_th: f64, u_f: impl FnOnce() -> f64) -> bool {
        match self {
            Stationary::Ux => v[0] < u_th,
            Stationary::Speed => (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() < u_th,
            Stationary::Fluid => v[0] < u_f(),
        }
    }

    /// Whether particle `p` of `run` is stationary at frame `k`.
    #[inline]
    pub fn holds_at(self, run: &RunData, k: usize, p: usize, u_th: f64) -> bool {
        self.holds(run.vel_at(k, p), u_th, || {
            run.fluid_velocity_at(k, run.pos_at(k, p)[2])
        })
    }
}

/// The entrainment test of eq. 19 over the look-ahead.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum EntrainTest {
    /// Net streamwise displacement x(k + lag) - x(k) >= u_th dt (default).
    #[default]
    Net,
    /// Path length, the sum of |x(j+1) - x(j)| over the look-ahead's
    /// frames, >= u_th dt.
    Path,
}

/// Every choice the analysis makes, with the defaults of SPEC section 6.
/// Recorded (resolved) in `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AnalysisParams {
    /// Start of the statistics window t_s (s since the fluid was switched
    /// on). Default: the manifest's `spinup` (2.5 s in the paper).
    pub t_start: Option<f64>,
    /// Length of the window T (s). Default: the manifest's `duration` (20 s).
    pub window: Option<f64>,
    /// a_u of eq. 17 (default 5).
    pub a_u: f64,
    /// tau_c* used in u_tauc of eq. 17 (default 0.051).
    pub tau_c_star: f64,
    /// Nominal column size in d50 (default 2: columns of about 2 d50 x 2 d50;
    /// nx = round(Lx / (2 d50)), ny = round(Ly / (2 d50)), 25 x 6 for the
    /// standard box).
    pub column_size_d50: f64,
    /// Histogram bins, equal width from min to max (default 10).
    pub bins: usize,
    /// Look-ahead time delta t of eq. 19 for entrainment (s, default 0.5).
    pub entrain_dt: f64,
    /// Entrainment height reference (default: particle top).
    pub height_ref: HeightRef,
    /// Frame at which an event's height is read (default: the trigger frame).
    pub event_frame: EventFrame,
    /// Stationary test of the bed surface and the events (default u_x < u_th).
    pub stationary: Stationary,
    /// Entrainment test (default: net displacement).
    pub entrain_test: EntrainTest,
    /// Write the figures (PNG and SVG; default true). The CSVs and
    /// summary.json are always written.
    pub figures: bool,
    /// Time of the frame drawn in Fig. 5 (s); default the last frame of the
    /// window. The nearest frame is used.
    pub frame_time: Option<f64>,
    /// Read one frame in `frame_stride` (default 1: every frame): a run
    /// written every 10 ms read with a stride of 5 is the same run seen
    /// every 50 ms, the paper's frame interval (a reading of issue 17).
    /// The frames kept are those at multiples of `frame_stride` output
    /// intervals.
    #[serde(skip_serializing_if = "is_one")]
    pub frame_stride: usize,
}

fn is_one(k: &usize) -> bool {
    *k == 1
}

fn one() -> usize {
    1
}

impl Default for AnalysisParams {
    fn default() -> Self {
        AnalysisParams {
            t_start: None,
            window: None,
            a_u: super::paper::A_U,
            tau_c_star: super::paper::TAU_C_STAR,
            column_size_d50: 2.0,
            bins: 10,
            entrain_dt: 0.5,
            height_ref: HeightRef::Top,
            event_frame: EventFrame::Trigger,
            stationary: Stationary::Ux,
            entrain_test: EntrainTest::Net,
            figures: true,
            frame_time: None,
            frame_stride: 1,
        }
    }
}

/// The parameters as applied to one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResolvedParams {
    /// t_s (s).
    pub t_start: f64,
    /// T (s).
    pub window: f64,
    /// a_u.
    pub a_u: f64,
    /// tau_c* for eq. 17.
    pub tau_c_star: f64,
    /// Column size (d50).
    pub column_size_d50: f64,
    /// Histogram bins.
    pub bins: usize,
    /// Entrainment look-ahead (s), as requested.
    pub entrain_dt: f64,
    /// Entrainment height reference.
    pub height_ref: HeightRef,
    /// Frame of an event's height.
    #[serde(default)]
    pub event_frame: EventFrame,
    /// Stationary test.
    #[serde(default)]
    pub stationary: Stationary,
    /// Entrainment test.
    #[serde(default)]
    pub entrain_test: EntrainTest,
    /// Time of the frame of Fig. 5 (s).
    pub frame_time: f64,
    /// One frame in `frame_stride` read (1: every frame; written only
    /// when it is not 1).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub frame_stride: usize,
}

/// Run constants used by the analysis (SI).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// Particles N.
    pub n_particles: usize,
    /// Fixed (roughness) particles.
    pub n_fixed: usize,
    /// Frames in the snapshots.
    pub frames: usize,
    /// Nominal d50 (m).
    pub d50: f64,
    /// Box length (m).
    pub lx: f64,
    /// Box width (m).
    pub ly: f64,
    /// rho_s (kg/m^3).
    pub rho_s: f64,
    /// rho_f (kg/m^3).
    pub rho_f: f64,
    /// g (m/s^2).
    pub g: f64,
    /// s = rho_s / rho_f.
    pub s: f64,
    /// Kinematic viscosity (m^2/s).
    pub nu: f64,
    /// Shields number tau*.
    pub tau_star: f64,
    /// tau0 (Pa).
    pub tau0: f64,
    /// u_tau (m/s).
    pub u_tau: f64,
    /// u_tauc = sqrt(tau_c* (rho_s - rho_f) g d50 / rho_f) (m/s).
    pub u_tauc: f64,
    /// u_th = a_u (u_tau - u_tauc) (m/s), eq. 17.
    pub u_th: f64,
    /// Manifest spin-up (s).
    pub spinup: f64,
    /// Manifest duration (s).
    pub duration: f64,
    /// Manifest output interval (s).
    pub output_interval: f64,
}

/// Transport statistics (eqs. 12-14).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransportSummary {
    /// q*_T: mean of q* over the frames in [t_s, t_s + T].
    pub q_star_mean: f64,
    /// Standard deviation of q* over those frames.
    pub q_star_std: Option<f64>,
    /// Frames averaged.
    pub n_frames: usize,
    /// Mean q over the window (m^2/s).
    pub q_mean: f64,
    /// Time of the first frame in the window (s).
    pub first_time: f64,
    /// Time of the last frame in the window (s).
    pub last_time: f64,
    /// Mean number of moving (u_x >= u_th, not fixed) particles per frame.
    pub moving_mean: f64,
    /// Largest |q*(snapshots) - q_star(series.csv)| when series.csv has the
    /// same frames (a consistency check of the engine's output).
    pub series_csv_max_abs_diff: Option<f64>,
}

/// Bed-surface statistics (section 4.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BedSummary {
    /// Columns along x.
    pub nx: usize,
    /// Columns along y.
    pub ny: usize,
    /// Column length (m).
    pub column_dx: f64,
    /// Column width (m).
    pub column_dy: f64,
    /// z_top samples (columns x frames with a stationary particle).
    pub samples: usize,
    /// Column-frames with no stationary particle (left out).
    pub empty_column_frames: usize,
    /// eta: mean of z_top (m).
    pub eta: f64,
    /// eta in mm.
    pub eta_mm: f64,
    /// s_eta: standard deviation of z_top (m).
    pub s_eta: Option<f64>,
    /// s_eta / d50 (moments; used for eqs. 18 and 20a).
    pub s_eta_d50: Option<f64>,
    /// Density histogram of z~ = eta - z_top (m, 1/m).
    pub histogram: Option<Histogram>,
    /// Gaussian fitted to the histogram (m).
    pub gaussian: Option<GaussianFit>,
    /// Fitted Gaussian std / d50.
    pub s_eta_fit_d50: Option<f64>,
}

/// Entrainment statistics (section 4.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EntrainmentSummary {
    /// Look-ahead in frames.
    pub lag_frames: usize,
    /// Look-ahead as applied (s).
    pub lag_time: f64,
    /// Minimum displacement u_th * lag_time (m), eq. 19.
    pub min_displacement: f64,
    /// Window frames that had a look-ahead frame.
    pub frames_examined: usize,
    /// Entrainment events.
    pub events: usize,
    /// Events per unit bed area and time (1/(m^2 s)).
    pub rate_per_m2_s: Option<f64>,
    /// Moments of z~ of the events (m).
    pub moments: Option<MeanStd>,
    /// Density histogram of z~ of the events (m, 1/m).
    pub histogram: Option<Histogram>,
    /// Gaussian fit, eq. 20b: mean = z~_e, std = s_e (m).
    pub gaussian: Option<GaussianFit>,
    /// Laplace fit, eq. 20a, scale fixed at s_eta (m).
    pub laplace: Option<LaplaceFit>,
    /// z~_e / d50 (Gaussian).
    pub z_e_d50: Option<f64>,
    /// s_e / d50 (Gaussian).
    pub s_e_d50: Option<f64>,
    /// z~_e / d50 (Laplace).
    pub z_e_laplace_d50: Option<f64>,
    /// z~_e / s_eta (Gaussian z~_e; the paper finds about -2).
    pub z_e_over_s_eta: Option<f64>,
    /// `"gaussian"` or `"laplace"`: the smaller RMS density residual.
    pub better_fit: Option<String>,
}

/// Everything `analyze_run` finds; written to `analysis/summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Schema version of this file.
    pub schema: u32,
    /// The run directory analysed.
    pub run_dir: String,
    /// Manifest status.
    pub status: String,
    /// Set when the run was scaled down from the paper's (from the
    /// manifest's `scale_note`); marks every table and figure.
    pub scale_note: Option<String>,
    /// Parameters as applied.
    pub params: ResolvedParams,
    /// Run constants.
    pub run: RunInfo,
    /// Transport.
    pub transport: TransportSummary,
    /// Bed surface.
    pub bed: BedSummary,
    /// Entrainment.
    pub entrainment: EntrainmentSummary,
    /// Per-class statistics of a grain mixture (absent for a one-material
    /// bed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub classes: Option<super::classes::ClassesSummary>,
    /// Anything doubtful met on the way.
    pub warnings: Vec<String>,
    /// Files written (relative to the run directory).
    pub files: Vec<String>,
    /// Block-bootstrap intervals of the Table 3 numbers and the measured
    /// correlation times (docs/analysis.md, "Intervals"); absent in
    /// summaries written before they existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intervals: Option<super::uncertainty::RunIntervals>,
}

impl Summary {
    /// Read a `summary.json`.
    pub fn load(path: &Path) -> Result<Summary> {
        let t = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        serde_json::from_str(&t).with_context(|| format!("{}: not a summary", path.display()))
    }

    /// Read `run_dir/analysis/summary.json` (written by [`analyze_run`]).
    pub fn load_run(run_dir: &Path) -> Result<Summary> {
        Summary::load(&run_dir.join("analysis").join("summary.json"))
    }

    /// A one-screen human summary.
    pub fn to_text(&self) -> String {
        let o = |v: Option<f64>, p: usize| v.map_or("n/a".to_string(), |x| format!("{x:.p$}"));
        let mut s = String::new();
        let _ = writeln!(s, "run {}  (status {})", self.run_dir, self.status);
        if let Some(n) = &self.scale_note {
            let _ = writeln!(s, "SCALED RUN: {n}");
        }
        let _ = writeln!(
            s,
            "  N = {} ({} fixed), tau* = {:.4}, u_tau = {:.4} m/s, u_th = {:.4} m/s (a_u = {}, tau_c* = {})",
            self.run.n_particles,
            self.run.n_fixed,
            self.run.tau_star,
            self.run.u_tau,
            self.run.u_th,
            self.params.a_u,
            self.params.tau_c_star
        );
        let _ = writeln!(
            s,
            "  window [{:.3}, {:.3}] s: {} frames",
            self.transport.first_time, self.transport.last_time, self.transport.n_frames
        );
        let _ = writeln!(
            s,
            "  transport   q*_T = {:.4} +- {} (std over frames); moving particles/frame {:.1}",
            self.transport.q_star_mean,
            o(self.transport.q_star_std, 4),
            self.transport.moving_mean
        );
        let _ = writeln!(
            s,
            "  bed         {}x{} columns, {} samples: eta = {:.2} mm, s_eta/d50 = {} (moments), {} (Gaussian fit)",
            self.bed.nx,
            self.bed.ny,
            self.bed.samples,
            self.bed.eta_mm,
            o(self.bed.s_eta_d50, 3),
            o(self.bed.s_eta_fit_d50, 3)
        );
        let e = &self.entrainment;
        let _ = writeln!(
            s,
            "  entrainment {} events over {} frames (look-ahead {:.3} s, min displacement {:.2} mm)",
            e.events,
            e.frames_examined,
            e.lag_time,
            e.min_displacement * 1e3
        );
        let _ = writeln!(
            s,
            "              Gaussian z~_e/d50 = {}, s_e/d50 = {}; Laplace z~_e/d50 = {}; z~_e/s_eta = {}; better: {}",
            o(e.z_e_d50, 3),
            o(e.s_e_d50, 3),
            o(e.z_e_laplace_d50, 3),
            o(e.z_e_over_s_eta, 2),
            e.better_fit.as_deref().unwrap_or("n/a")
        );
        if let Some(c) = &self.classes {
            for k in &c.classes {
                let _ = writeln!(
                    s,
                    "  class {:<10} d50 = {:.2} mm: q*_i = {:.4}, surface fraction F_i = {:.3}, {} events, z~_e,i/d50 = {}",
                    k.name,
                    k.d50 * 1e3,
                    k.q_star_mean,
                    k.surface_fraction,
                    k.events,
                    o(k.z_e_mean_d50, 3)
                );
            }
        }
        if let Some(row) = super::paper::table3_row(label_of(&self.run_dir)) {
            let _ = writeln!(
                s,
                "  paper (run {}): q* = {}, eta = {} mm, s_eta/d50 = {}, z~_e/d50 = {}, s_e/d50 = {}",
                row.run, row.q_star, row.eta_mm, row.s_eta_hat, row.z_e_hat, row.s_e_hat
            );
        }
        if let Some(iv) = &self.intervals {
            let r = |i: Option<super::stats::Interval>, p: usize| {
                i.map_or("n/a".to_string(), |i| {
                    format!("[{:.p$}, {:.p$}]", i.lo, i.hi)
                })
            };
            let _ = writeln!(
                s,
                "  95 % intervals ({} block-bootstrap resamples, blocks of {:.2} s{}): q* {}, eta {} mm, s_eta/d50 {}, z~_e/d50 {}, s_e/d50 {}, z~_e/s_eta {}",
                iv.resamples,
                iv.block_s,
                if iv.block_capped { ", capped" } else { "" },
                r(iv.q_star, 4),
                r(iv.eta_mm, 2),
                r(iv.s_eta_d50, 3),
                r(iv.z_e_d50, 3),
                r(iv.s_e_d50, 3),
                r(iv.z_e_over_s_eta, 2)
            );
            for w in &iv.warnings {
                let _ = writeln!(s, "  warning (intervals): {w}");
            }
        }
        for w in &self.warnings {
            let _ = writeln!(s, "  warning: {w}");
        }
        s
    }
}

/// The label a run directory suggests for matching the paper's runs:
/// `.../run-3` or `.../3` gives `3`.
pub(crate) fn label_of(dir: &str) -> &str {
    let name = Path::new(dir)
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("");
    name.strip_prefix("run-").unwrap_or(name)
}
