//! Per-run analysis (paper section 4; SPEC section 6): transport rate,
//! threshold velocity, bed surface statistics and entrainment statistics,
//! with the CSVs and figures behind Figs. 3a, 5, 6 and 8.

use std::fmt::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use super::plot::{colors, curve, Figure, Kind, Legend, Panel, Series};
use super::stats::{self, GaussianFit, Histogram, LaplaceFit, MeanStd};
use crate::io::rundir::{RunData, Status};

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
    /// Write the figures (PNG and SVG; default true). The CSVs and
    /// summary.json are always written.
    pub figures: bool,
    /// Time of the frame drawn in Fig. 5 (s); default the last frame of the
    /// window. The nearest frame is used.
    pub frame_time: Option<f64>,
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
            figures: true,
            frame_time: None,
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
    /// Time of the frame of Fig. 5 (s).
    pub frame_time: f64,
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
    /// Anything doubtful met on the way.
    pub warnings: Vec<String>,
    /// Files written (relative to the run directory).
    pub files: Vec<String>,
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
        if let Some(row) = super::paper::table3_row(label_of(&self.run_dir)) {
            let _ = writeln!(
                s,
                "  paper (run {}): q* = {}, eta = {} mm, s_eta/d50 = {}, z~_e/d50 = {}, s_e/d50 = {}",
                row.run, row.q_star, row.eta_mm, row.s_eta_hat, row.z_e_hat, row.s_e_hat
            );
        }
        for w in &self.warnings {
            let _ = writeln!(s, "  warning: {w}");
        }
        s
    }
}

/// The label a run directory suggests for matching the paper's runs:
/// `.../run-3` or `.../3` gives `3`.
fn label_of(dir: &str) -> &str {
    let name = Path::new(dir)
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("");
    name.strip_prefix("run-").unwrap_or(name)
}

// ---------------------------------------------------------------------------
// Building blocks (public for tests and other tools)
// ---------------------------------------------------------------------------

pub use crate::laws::transport::threshold_velocity;

/// Transport rate per frame: q = sum_p V_p u_x,p / (Lx Ly) (m^2/s, eq. 12)
/// over all particles (fixed ones included; their velocity is zero) and
/// q* = q / (sqrt((s-1) g d50) d50) (eq. 13). Returns (q, q*).
pub fn transport_series(run: &RunData) -> (Vec<f64>, Vec<f64>) {
    let m = &run.manifest;
    let vol: Vec<f64> = run
        .diameter
        .iter()
        .map(|d| std::f64::consts::PI * d * d * d / 6.0)
        .collect();
    let scale = ((m.s() - 1.0) * m.g * m.d50_nominal).sqrt() * m.d50_nominal;
    let mut q = Vec::with_capacity(run.frames());
    for k in 0..run.frames() {
        let mut sum = 0.0;
        for (p, v) in vol.iter().enumerate() {
            sum += v * run.vel[(k * run.n + p) * 3];
        }
        q.push(sum / (m.lx * m.ly));
    }
    let qs = q.iter().map(|v| v / scale).collect();
    (q, qs)
}

/// Frames whose time lies in [t0, t1] (with a tolerance of 1e-6 of the
/// output interval), assuming ascending times.
pub fn window_frames(time: &[f64], t0: f64, t1: f64, interval: f64) -> Range<usize> {
    let eps = 1e-6 * interval;
    let a = time
        .iter()
        .position(|&t| t >= t0 - eps)
        .unwrap_or(time.len());
    let b = time
        .iter()
        .rposition(|&t| t <= t1 + eps)
        .map_or(0, |i| i + 1);
    a..b.max(a)
}

/// The bed surface of section 4.2 over a range of frames.
#[derive(Debug, Clone, PartialEq)]
pub struct BedSurface {
    /// Columns along x and y.
    pub nx: usize,
    /// Columns along y.
    pub ny: usize,
    /// Column length and width (m).
    pub dx: f64,
    /// Column width (m).
    pub dy: f64,
    /// z_top samples (m): for each frame and column with at least one
    /// stationary particle, the top z + r of the highest one.
    pub z_top: Vec<f64>,
    /// Column-frames with no stationary particle.
    pub empty: usize,
}

/// Column grid of about `column_size_d50` d50: nx = round(Lx / (c d50)),
/// ny = round(Ly / (c d50)), at least 1 each.
pub fn column_grid(lx: f64, ly: f64, d50: f64, column_size_d50: f64) -> (usize, usize) {
    let c = column_size_d50 * d50;
    (
        ((lx / c).round() as usize).max(1),
        ((ly / c).round() as usize).max(1),
    )
}

/// Bed surface: for each frame in `frames` and each column, z_top = top
/// (z + r) of the highest stationary (u_x < u_th), non-fixed particle whose
/// centre lies in the column.
pub fn bed_surface(
    run: &RunData,
    frames: Range<usize>,
    u_th: f64,
    column_size_d50: f64,
) -> BedSurface {
    let m = &run.manifest;
    let (nx, ny) = column_grid(m.lx, m.ly, m.d50_nominal, column_size_d50);
    let (dx, dy) = (m.lx / nx as f64, m.ly / ny as f64);
    let mut z_top = Vec::with_capacity(frames.len() * nx * ny);
    let mut empty = 0;
    let mut top = vec![f64::NEG_INFINITY; nx * ny];
    for k in frames {
        top.fill(f64::NEG_INFINITY);
        for p in 0..run.n {
            if run.fixed[p] {
                continue;
            }
            let v = run.vel_at(k, p);
            if !(v[0] < u_th) {
                continue;
            }
            let x = run.pos_at(k, p);
            let ix = ((x[0].rem_euclid(m.lx) / dx) as usize).min(nx - 1);
            let iy = ((x[1].rem_euclid(m.ly) / dy) as usize).min(ny - 1);
            let zt = x[2] + 0.5 * run.diameter[p];
            let c = &mut top[iy * nx + ix];
            if zt > *c {
                *c = zt;
            }
        }
        for &t in &top {
            if t.is_finite() {
                z_top.push(t);
            } else {
                empty += 1;
            }
        }
    }
    BedSurface {
        nx,
        ny,
        dx,
        dy,
        z_top,
        empty,
    }
}

/// One entrainment event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EntrainmentEvent {
    /// Particle index.
    pub particle: usize,
    /// Frame k at which it was stationary and about to move.
    pub frame: usize,
    /// Time of frame k (s).
    pub time: f64,
    /// Centre at frame k (m).
    pub pos: [f64; 3],
    /// Unwrapped streamwise displacement over the look-ahead (m).
    pub displacement: f64,
    /// z~ = eta - (z + r) (top) or eta - z (centre) at frame k (m).
    pub z_tilde: f64,
}

/// The result of the entrainment scan.
#[derive(Debug, Clone, PartialEq)]
pub struct EntrainmentScan {
    /// Events in the window, ordered by particle then frame.
    pub events: Vec<EntrainmentEvent>,
    /// Window frames k that had a frame k + lag to look ahead to.
    pub frames_examined: usize,
}

/// Look-ahead in frames for `dt` seconds: round(dt / interval), at least 1,
/// where the interval is the median spacing of `time` (or `fallback`).
pub fn lag_frames(time: &[f64], dt: f64, fallback: f64) -> usize {
    let mut d: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
    let interval = if d.is_empty() {
        fallback
    } else {
        d.sort_by(f64::total_cmp);
        d[d.len() / 2]
    };
    ((dt / interval).round() as usize).max(1)
}

/// Entrainment events (section 4.3, eq. 19). A non-fixed particle is
/// entrained at frame k when it is stationary there (u_x < u_th) and its
/// unwrapped streamwise displacement (x + image_x Lx) from frame k to frame
/// k + lag is at least u_th * (t_{k+lag} - t_k). It is counted once per
/// excursion: after an event it is re-armed only at a frame where it is
/// stationary and does *not* meet the displacement criterion (it has come to
/// rest). The state machine runs from the first frame so that history
/// before the window is respected; events are reported for k in `window`
/// with k + lag inside the data.
pub fn entrainment_events(
    run: &RunData,
    u_th: f64,
    window: Range<usize>,
    lag: usize,
    eta: f64,
    height_ref: HeightRef,
) -> EntrainmentScan {
    let f = run.frames();
    let last = f.saturating_sub(lag); // frames k < last have k + lag < f
    let mut events = Vec::new();
    for p in 0..run.n {
        if run.fixed[p] {
            continue;
        }
        let mut armed = true;
        for k in 0..last.min(window.end) {
            let stationary = run.vel_at(k, p)[0] < u_th;
            if !stationary {
                continue;
            }
            let dxp = run.x_unwrapped(k + lag, p) - run.x_unwrapped(k, p);
            let need = u_th * (run.time[k + lag] - run.time[k]);
            let go = dxp >= need;
            if !go {
                armed = true;
                continue;
            }
            if armed {
                armed = false;
                if window.contains(&k) {
                    let x = run.pos_at(k, p);
                    let h = match height_ref {
                        HeightRef::Top => x[2] + 0.5 * run.diameter[p],
                        HeightRef::Centre => x[2],
                    };
                    events.push(EntrainmentEvent {
                        particle: p,
                        frame: k,
                        time: run.time[k],
                        pos: x,
                        displacement: dxp,
                        z_tilde: eta - h,
                    });
                }
            }
        }
    }
    let frames_examined = window.start.min(last)..window.end.min(last);
    EntrainmentScan {
        events,
        frames_examined: frames_examined.len(),
    }
}

// ---------------------------------------------------------------------------
// CSV output
// ---------------------------------------------------------------------------

fn fmt_num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

pub(crate) fn write_csv(path: &Path, header: &[&str], rows: &[Vec<String>]) -> Result<()> {
    let mut s = header.join(",");
    s.push('\n');
    for r in rows {
        s.push_str(&r.join(","));
        s.push('\n');
    }
    std::fs::write(path, s).with_context(|| format!("cannot write {}", path.display()))
}

fn hist_rows(h: &Histogram, d50: f64, fits: &[&dyn Fn(f64) -> f64]) -> Vec<Vec<String>> {
    h.centres()
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            let mut r = vec![
                fmt_num(h.lo + i as f64 * h.width),
                fmt_num(h.lo + (i + 1) as f64 * h.width),
                fmt_num(c),
                h.counts[i].to_string(),
                fmt_num(h.density[i]),
                fmt_num(c / d50),
                fmt_num(h.density[i] * d50),
            ];
            for f in fits {
                r.push(fmt_num(f(c)));
                r.push(fmt_num(f(c) * d50));
            }
            r
        })
        .collect()
}

// ---------------------------------------------------------------------------
// analyze_run
// ---------------------------------------------------------------------------

/// Times (s) and q* of `dir/series.csv`, if it is there and readable.
fn read_series_q_star(dir: &Path) -> Option<(Vec<f64>, Vec<f64>)> {
    let rows = crate::io::output::read_series(&dir.join("series.csv")).ok()?;
    Some(rows.iter().map(|r| (r.time, r.q_star)).unzip())
}

/// Analyse one run directory: read it, compute every statistic, and write
/// `dir/analysis/` (summary.json, CSVs, and unless `params.figures` is false
/// the figures in PNG and SVG). Returns the summary.
pub fn analyze_run(dir: &Path, params: &AnalysisParams) -> Result<Summary> {
    let run = RunData::load(dir)?;
    analyze_data(&run, params)
}

/// [`analyze_run`] on data already in memory (writes to `run.dir/analysis`).
pub fn analyze_data(run: &RunData, params: &AnalysisParams) -> Result<Summary> {
    analyze_data_to(run, params, &run.dir.join("analysis"))
}

/// [`analyze_run`] on data in memory, writing the outputs into `out` (e.g.
/// when the run directory is read-only). `Summary::files` are relative to
/// the run directory when `out` lies inside it, else absolute.
pub fn analyze_data_to(run: &RunData, params: &AnalysisParams, out: &Path) -> Result<Summary> {
    let m = &run.manifest;
    let d50 = m.d50_nominal;
    let mut warnings = Vec::new();
    if params.bins == 0 {
        bail!("analysis: `bins` must be at least 1");
    }
    if !(params.column_size_d50 > 0.0) || !(params.entrain_dt > 0.0) {
        bail!("analysis: `column_size_d50` and `entrain_dt` must be positive");
    }
    if m.status != Status::Finished {
        warnings.push(format!(
            "run status is `{}`, not `finished`: statistics cover the frames written so far",
            m.status
        ));
    }
    if run.frames() == 0 {
        bail!("{}: the snapshots hold no frames", run.dir.display());
    }
    let t_start = params.t_start.unwrap_or(m.spinup);
    let window = params.window.unwrap_or(m.duration);
    let t_end = t_start + window;
    let frames = window_frames(&run.time, t_start, t_end, m.output_interval);
    if frames.is_empty() {
        bail!(
            "{}: no frames in the window [{t_start}, {t_end}] s (frames cover [{}, {}] s)",
            run.dir.display(),
            run.time[0],
            run.time[run.frames() - 1]
        );
    }
    let last_t = run.time[run.frames() - 1];
    if last_t < t_end - 0.5 * m.output_interval {
        warnings.push(format!(
            "the data end at t = {last_t} s, before the end of the window ({t_end} s)"
        ));
    }
    let (u_tauc, u_th) = threshold_velocity(
        m.u_tau,
        params.tau_c_star,
        m.rho_s,
        m.rho_f,
        m.g,
        d50,
        params.a_u,
    );
    if !(u_th > 0.0) {
        warnings.push(format!(
            "u_th = {u_th} m/s is not positive (u_tau = {} <= u_tauc = {u_tauc}): the stationary/moving split is meaningless",
            m.u_tau
        ));
    }
    let n_fixed = run.fixed.iter().filter(|f| **f).count();

    // --- transport
    let (q, q_star) = transport_series(run);
    let qw = &q_star[frames.clone()];
    let qms = MeanStd::of(qw)?;
    let moving: Vec<f64> = frames
        .clone()
        .map(|k| {
            (0..run.n)
                .filter(|&p| !run.fixed[p] && run.vel_at(k, p)[0] >= u_th)
                .count() as f64
        })
        .collect();
    let series_diff = read_series_q_star(&run.dir).and_then(|(t, qs)| {
        (t.len() == run.frames()
            && t.iter()
                .zip(&run.time)
                .all(|(a, b)| (a - b).abs() <= 1e-6 * m.output_interval.max(1e-12) + 1e-9))
        .then(|| {
            qs.iter()
                .zip(&q_star)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        })
    });
    if let Some(d) = series_diff {
        if d > 1e-3 * qms.mean.abs().max(1e-6) {
            warnings.push(format!(
                "series.csv q_star differs from the snapshots' q* by up to {d:.3e}"
            ));
        }
    }
    let transport = TransportSummary {
        q_star_mean: qms.mean,
        q_star_std: qms.std,
        n_frames: qms.n,
        q_mean: stats::mean(&q[frames.clone()]),
        first_time: run.time[frames.start],
        last_time: run.time[frames.end - 1],
        moving_mean: stats::mean(&moving),
        series_csv_max_abs_diff: series_diff,
    };

    // --- bed surface
    let bed = bed_surface(run, frames.clone(), u_th, params.column_size_d50);
    if bed.z_top.is_empty() {
        bail!(
            "{}: no stationary particle in any column in the window (u_th = {u_th} m/s)",
            run.dir.display()
        );
    }
    if bed.empty > 0 {
        warnings.push(format!(
            "{} of {} column-frames had no stationary particle and were left out",
            bed.empty,
            bed.empty + bed.z_top.len()
        ));
    }
    let eta = stats::mean(&bed.z_top);
    let s_eta = MeanStd::of(&bed.z_top)?.std;
    let z_tilde: Vec<f64> = bed.z_top.iter().map(|z| eta - z).collect();
    let bed_hist = match Histogram::density(&z_tilde, params.bins) {
        Ok(h) => Some(h),
        Err(e) => {
            warnings.push(format!("bed-height histogram: {e}"));
            None
        }
    };
    let bed_fit = bed_hist.as_ref().and_then(|h| {
        match stats::fit_gaussian_histogram(h, s_eta.map(|s| (0.0, s))) {
            Ok(f) => Some(f),
            Err(e) => {
                warnings.push(format!("bed-height Gaussian fit: {e}"));
                None
            }
        }
    });
    let bed_summary = BedSummary {
        nx: bed.nx,
        ny: bed.ny,
        column_dx: bed.dx,
        column_dy: bed.dy,
        samples: bed.z_top.len(),
        empty_column_frames: bed.empty,
        eta,
        eta_mm: eta * 1e3,
        s_eta,
        s_eta_d50: s_eta.map(|s| s / d50),
        histogram: bed_hist.clone(),
        gaussian: bed_fit,
        s_eta_fit_d50: bed_fit.map(|f| f.std / d50),
    };

    // --- entrainment
    let lag = lag_frames(&run.time, params.entrain_dt, m.output_interval);
    let lag_time = if run.frames() > lag {
        run.time[lag] - run.time[0]
    } else {
        lag as f64 * m.output_interval
    };
    if (lag_time - params.entrain_dt).abs() > 0.25 * params.entrain_dt {
        warnings.push(format!(
            "entrainment look-ahead is {lag} frames = {lag_time} s, not the requested {} s",
            params.entrain_dt
        ));
    }
    let scan = entrainment_events(run, u_th, frames.clone(), lag, eta, params.height_ref);
    let ez: Vec<f64> = scan.events.iter().map(|e| e.z_tilde).collect();
    if ez.len() < 30 {
        warnings.push(format!(
            "only {} entrainment events: the entrainment fits are unreliable",
            ez.len()
        ));
    }
    let e_mom = MeanStd::of(&ez).ok();
    let e_hist = if ez.is_empty() {
        None
    } else {
        match Histogram::density(&ez, params.bins) {
            Ok(h) => Some(h),
            Err(e) => {
                warnings.push(format!("entrainment histogram: {e}"));
                None
            }
        }
    };
    let e_gauss = e_hist.as_ref().and_then(|h| {
        let start = e_mom.and_then(|m| m.std.map(|s| (m.mean, s)));
        match stats::fit_gaussian_histogram(h, start) {
            Ok(f) => Some(f),
            Err(e) => {
                warnings.push(format!("entrainment Gaussian fit: {e}"));
                None
            }
        }
    });
    let e_lap = match (e_hist.as_ref(), s_eta) {
        (Some(h), Some(s)) => match stats::fit_laplace_offset(&h.centres(), &h.density, s) {
            Ok(f) => Some(f),
            Err(e) => {
                warnings.push(format!("entrainment Laplace fit: {e}"));
                None
            }
        },
        _ => None,
    };
    let better = match (e_gauss, e_lap) {
        (Some(g), Some(l)) => Some(
            if g.goodness.rms <= l.goodness.rms {
                "gaussian"
            } else {
                "laplace"
            }
            .to_string(),
        ),
        _ => None,
    };
    let area_time = m.lx * m.ly * scan.frames_examined as f64 * m.output_interval;
    let entr = EntrainmentSummary {
        lag_frames: lag,
        lag_time,
        min_displacement: u_th * lag_time,
        frames_examined: scan.frames_examined,
        events: scan.events.len(),
        rate_per_m2_s: (area_time > 0.0).then(|| scan.events.len() as f64 / area_time),
        moments: e_mom,
        histogram: e_hist.clone(),
        gaussian: e_gauss,
        laplace: e_lap,
        z_e_d50: e_gauss.map(|g| g.mean / d50),
        s_e_d50: e_gauss.map(|g| g.std / d50),
        z_e_laplace_d50: e_lap.map(|l| l.offset / d50),
        z_e_over_s_eta: match (e_gauss, s_eta) {
            (Some(g), Some(s)) if s > 0.0 => Some(g.mean / s),
            _ => None,
        },
        better_fit: better,
    };

    // --- frame for Fig. 5
    let fig_frame = match params.frame_time {
        Some(t) => (0..run.frames())
            .min_by(|&a, &b| (run.time[a] - t).abs().total_cmp(&(run.time[b] - t).abs()))
            .unwrap_or(frames.end - 1),
        None => frames.end - 1,
    };

    let mut summary = Summary {
        schema: 1,
        run_dir: run.dir.display().to_string(),
        status: m.status.as_str().to_string(),
        scale_note: m.scale_note.clone(),
        params: ResolvedParams {
            t_start,
            window,
            a_u: params.a_u,
            tau_c_star: params.tau_c_star,
            column_size_d50: params.column_size_d50,
            bins: params.bins,
            entrain_dt: params.entrain_dt,
            height_ref: params.height_ref,
            frame_time: run.time[fig_frame],
        },
        run: RunInfo {
            n_particles: run.n,
            n_fixed,
            frames: run.frames(),
            d50,
            lx: m.lx,
            ly: m.ly,
            rho_s: m.rho_s,
            rho_f: m.rho_f,
            g: m.g,
            s: m.s(),
            nu: m.nu,
            tau_star: m.tau_star,
            tau0: m.tau0,
            u_tau: m.u_tau,
            u_tauc,
            u_th,
            spinup: m.spinup,
            duration: m.duration,
            output_interval: m.output_interval,
        },
        transport,
        bed: bed_summary,
        entrainment: entr,
        warnings,
        files: Vec::new(),
    };

    // --- files
    let out = out.to_path_buf();
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut files: Vec<PathBuf> = Vec::new();

    // q_star_series.csv
    let mut rm = Vec::with_capacity(run.frames());
    let (mut acc, mut cnt) = (0.0, 0usize);
    for (t, qk) in run.time.iter().zip(&q_star) {
        if *t >= t_start - 1e-6 * m.output_interval {
            acc += qk;
            cnt += 1;
            rm.push(acc / cnt as f64);
        } else {
            rm.push(f64::NAN);
        }
    }
    let rows: Vec<Vec<String>> = (0..run.frames())
        .map(|k| {
            vec![
                fmt_num(run.time[k]),
                fmt_num(q[k]),
                fmt_num(q_star[k]),
                u8::from(frames.contains(&k)).to_string(),
                fmt_num(rm[k]),
            ]
        })
        .collect();
    let p = out.join("q_star_series.csv");
    write_csv(
        &p,
        &["time", "q", "q_star", "in_window", "running_mean_q_star"],
        &rows,
    )?;
    files.push(p);

    // bed_heights_hist.csv
    if let Some(h) = &bed_hist {
        let f = bed_fit.map(|g| move |x: f64| stats::gaussian_pdf(x, g.mean, g.std));
        let nan = |_: f64| f64::NAN;
        let rows = match &f {
            Some(f) => hist_rows(h, d50, &[f]),
            None => hist_rows(h, d50, &[&nan]),
        };
        let p = out.join("bed_heights_hist.csv");
        write_csv(
            &p,
            &[
                "bin_lo_m",
                "bin_hi_m",
                "z_tilde_m",
                "count",
                "density_per_m",
                "z_tilde_d50",
                "density_per_d50",
                "gauss_fit_per_m",
                "gauss_fit_per_d50",
            ],
            &rows,
        )?;
        files.push(p);
    }

    // entrainment_hist.csv and entrainment_events.csv
    if let Some(h) = &e_hist {
        let nan = |_: f64| f64::NAN;
        let g = e_gauss.map(|g| move |x: f64| stats::gaussian_pdf(x, g.mean, g.std));
        let l = e_lap.map(|l| move |x: f64| stats::laplace_pdf(x, l.offset, l.scale));
        let gf: &dyn Fn(f64) -> f64 = match &g {
            Some(f) => f,
            None => &nan,
        };
        let lf: &dyn Fn(f64) -> f64 = match &l {
            Some(f) => f,
            None => &nan,
        };
        let rows = hist_rows(h, d50, &[gf, lf]);
        let p = out.join("entrainment_hist.csv");
        write_csv(
            &p,
            &[
                "bin_lo_m",
                "bin_hi_m",
                "z_tilde_m",
                "count",
                "density_per_m",
                "z_tilde_d50",
                "density_per_d50",
                "gauss_fit_per_m",
                "gauss_fit_per_d50",
                "laplace_fit_per_m",
                "laplace_fit_per_d50",
            ],
            &rows,
        )?;
        files.push(p);
    }
    let rows: Vec<Vec<String>> = scan
        .events
        .iter()
        .map(|e| {
            vec![
                e.particle.to_string(),
                e.frame.to_string(),
                fmt_num(e.time),
                fmt_num(e.pos[0]),
                fmt_num(e.pos[1]),
                fmt_num(e.pos[2]),
                fmt_num(run.diameter[e.particle]),
                fmt_num(e.displacement),
                fmt_num(e.z_tilde),
                fmt_num(e.z_tilde / d50),
            ]
        })
        .collect();
    let p = out.join("entrainment_events.csv");
    write_csv(
        &p,
        &[
            "particle",
            "frame",
            "time",
            "x",
            "y",
            "z",
            "diameter",
            "displacement",
            "z_tilde_m",
            "z_tilde_d50",
        ],
        &rows,
    )?;
    files.push(p);

    // bed_frame.csv
    let rows: Vec<Vec<String>> = (0..run.n)
        .map(|p| {
            let x = run.pos_at(fig_frame, p);
            let v = run.vel_at(fig_frame, p);
            vec![
                p.to_string(),
                fmt_num(x[0]),
                fmt_num(x[1]),
                fmt_num(x[2]),
                fmt_num(run.diameter[p]),
                fmt_num(v[0]),
                u8::from(run.fixed[p]).to_string(),
                u8::from(!run.fixed[p] && v[0] >= u_th).to_string(),
            ]
        })
        .collect();
    let p = out.join("bed_frame.csv");
    write_csv(
        &p,
        &[
            "particle", "x", "y", "z", "diameter", "u_x", "fixed", "moving",
        ],
        &rows,
    )?;
    files.push(p);

    if params.figures {
        let tag = summary
            .scale_note
            .as_ref()
            .map(|n| format!(" [SCALED: {n}]"))
            .unwrap_or_default();
        let name = label_of(&summary.run_dir).to_string();
        files.extend(fig3a(
            &out, run, &q_star, &rm, t_start, &summary, &name, &tag,
        )?);
        if let Some(h) = &bed_hist {
            files.extend(fig6(&out, h, bed_fit, &summary, &name, &tag)?);
        }
        if let Some(h) = &e_hist {
            files.extend(fig8(&out, h, e_gauss, e_lap, &summary, &name, &tag)?);
        }
        files.extend(fig5(&out, run, fig_frame, u_th, &name, &tag)?);
    }
    summary.files = files
        .iter()
        .map(|p| p.strip_prefix(&run.dir).unwrap_or(p).display().to_string())
        .collect();
    let p = out.join("summary.json");
    summary
        .files
        .push(p.strip_prefix(&run.dir).unwrap_or(&p).display().to_string());
    let json = serde_json::to_string_pretty(&summary)?;
    std::fs::write(&p, json).with_context(|| format!("cannot write {}", p.display()))?;
    Ok(summary)
}

// ---------------------------------------------------------------------------
// Figures
// ---------------------------------------------------------------------------

#[allow(clippy::too_many_arguments)]
fn fig3a(
    out: &Path,
    run: &RunData,
    q_star: &[f64],
    running: &[f64],
    t_s: f64,
    s: &Summary,
    name: &str,
    tag: &str,
) -> Result<Vec<PathBuf>> {
    let pts: Vec<(f64, f64)> = run
        .time
        .iter()
        .copied()
        .zip(q_star.iter().copied())
        .collect();
    let rm: Vec<(f64, f64)> = run
        .time
        .iter()
        .copied()
        .zip(running.iter().copied())
        .filter(|p| p.1.is_finite())
        .collect();
    let mut p = Panel::new(
        format!(
            "Fig. 3a: transport rate, run {name}, tau* = {:.4}{tag}",
            s.run.tau_star
        ),
        "t (s since flow start)",
        "q* (-)",
    );
    p.series.push(Series::new(
        "q* per frame (eq. 13)",
        colors::SKY,
        Kind::Line(pts),
    ));
    p.series.push(Series::new(
        format!(
            "running mean from t_s; q*_T = {:.4}",
            s.transport.q_star_mean
        ),
        colors::VERMILLION,
        Kind::Line(rm),
    ));
    p.series.push(Series::new(
        format!("t_s = {t_s} s"),
        colors::BLACK,
        Kind::VLine(t_s),
    ));
    p.legend = Legend::UpperRight;
    Figure {
        width: 1100,
        panels: vec![p],
    }
    .render(&out.join("fig3a_q_star"))
}

/// Histogram points with heights in d50 and density per d50.
fn density_per_d50(h: &Histogram, d50: f64) -> Vec<(f64, f64)> {
    h.centres()
        .iter()
        .zip(&h.density)
        .map(|(c, d)| (c / d50, d * d50))
        .collect()
}

/// A fitted density (per m, of a height in m) drawn one bin beyond the
/// histogram on each side, in d50 units.
fn pdf_curve_per_d50(
    h: &Histogram,
    d50: f64,
    n: usize,
    pdf: impl Fn(f64) -> f64,
) -> Vec<(f64, f64)> {
    curve(h.lo - h.width, h.hi + h.width, n, |x| pdf(x) * d50)
        .into_iter()
        .map(|(x, y)| (x / d50, y))
        .collect()
}

fn fig6(
    out: &Path,
    h: &Histogram,
    fit: Option<GaussianFit>,
    s: &Summary,
    name: &str,
    tag: &str,
) -> Result<Vec<PathBuf>> {
    let d50 = s.run.d50;
    let pts = density_per_d50(h, d50);
    let mut p = Panel::new(
        format!(
            "Fig. 6: bed heights, run {name}, tau* = {:.4}{tag}",
            s.run.tau_star
        ),
        "z~ / d50 (-)   [z~ = eta - z_top; negative above the mean bed]",
        "probability density (per d50)",
    );
    p.series.push(Series::new(
        format!("simulation ({} samples)", s.bed.samples),
        colors::BLUE,
        Kind::Points(pts),
    ));
    if let Some(g) = fit {
        let c = pdf_curve_per_d50(h, d50, 200, |x| stats::gaussian_pdf(x, g.mean, g.std));
        p.series.push(Series::new(
            format!("Gaussian fit (eq. 4): s_eta/d50 = {:.3}", g.std / d50),
            colors::BLACK,
            Kind::Line(c),
        ));
    }
    p.legend = Legend::UpperRight;
    Figure {
        width: 1000,
        panels: vec![p],
    }
    .render(&out.join("fig6_bed_heights"))
}

fn fig8(
    out: &Path,
    h: &Histogram,
    g: Option<GaussianFit>,
    l: Option<LaplaceFit>,
    s: &Summary,
    name: &str,
    tag: &str,
) -> Result<Vec<PathBuf>> {
    let d50 = s.run.d50;
    let pts = density_per_d50(h, d50);
    let mut p = Panel::new(
        format!(
            "Fig. 8: entrainment heights, run {name}, tau* = {:.4}{tag}",
            s.run.tau_star
        ),
        "z~ / d50 (-)   [z~ = eta - z at entrainment; negative above the mean bed]",
        "probability density (per d50)",
    );
    p.series.push(Series::new(
        format!("simulation ({} events)", s.entrainment.events),
        colors::BLUE,
        Kind::Points(pts),
    ));
    if let Some(g) = g {
        let c = pdf_curve_per_d50(h, d50, 200, |x| stats::gaussian_pdf(x, g.mean, g.std));
        p.series.push(Series::new(
            format!(
                "Gaussian (eq. 20b): z~_e/d50 = {:.3}, s_e/d50 = {:.3}",
                g.mean / d50,
                g.std / d50
            ),
            colors::BLACK,
            Kind::Line(c),
        ));
    }
    if let Some(l) = l {
        let c = pdf_curve_per_d50(h, d50, 400, |x| stats::laplace_pdf(x, l.offset, l.scale));
        p.series.push(Series::new(
            format!(
                "exponential (eq. 20a, s = s_eta): z~_e/d50 = {:.3}",
                l.offset / d50
            ),
            colors::VERMILLION,
            Kind::Dashed(c),
        ));
    }
    p.legend = Legend::UpperRight;
    Figure {
        width: 1000,
        panels: vec![p],
    }
    .render(&out.join("fig8_entrainment"))
}

/// A circle (x, y, radius).
type Circle3 = (f64, f64, f64);

fn fig5(
    out: &Path,
    run: &RunData,
    k: usize,
    u_th: f64,
    name: &str,
    tag: &str,
) -> Result<Vec<PathBuf>> {
    let m = &run.manifest;
    let mm = 1e3;
    let mut zmax: f64 = 0.0;
    for p in 0..run.n {
        zmax = zmax.max(run.pos_at(k, p)[2] + run.diameter[p]);
    }
    let (lx, ly, zr) = (m.lx * mm, m.ly * mm, zmax * mm);
    // Equal aspect: the same pixels per mm on both axes.
    let scale = (1300.0 / lx).min(700.0 / zr.max(1e-9));
    let width = (scale * lx) as u32 + 110;
    let side_h = (scale * zr) as u32 + 120;
    let top_h = (scale * ly) as u32 + 120;
    let mut order: Vec<usize> = (0..run.n).collect();
    let class = |p: usize| -> usize {
        if run.fixed[p] {
            0
        } else if run.vel_at(k, p)[0] >= u_th {
            2
        } else {
            1
        }
    };
    let names = ["fixed", "stationary (u_x < u_th)", "moving (u_x >= u_th)"];
    let cols = [colors::GREY, colors::BLUE, colors::VERMILLION];
    let n_moving = (0..run.n).filter(|&p| class(p) == 2).count();
    let mut panels = Vec::new();
    for view in 0..2 {
        // side view: far particles (large y) first; top view: low first
        if view == 0 {
            order.sort_by(|&a, &b| run.pos_at(k, b)[1].total_cmp(&run.pos_at(k, a)[1]));
        } else {
            order.sort_by(|&a, &b| run.pos_at(k, a)[2].total_cmp(&run.pos_at(k, b)[2]));
        }
        let mut p = if view == 0 {
            Panel::new(
                format!(
                    "Fig. 5: run {name}, t = {:.2} s, side view (x-z); {} moving, u_th = {:.3} m/s{tag}",
                    run.time[k], n_moving, u_th
                ),
                "x (mm, downstream)",
                "z (mm)",
            )
        } else {
            Panel::new("top view (x-y)", "x (mm, downstream)", "y (mm)")
        };
        p.height = if view == 0 { side_h } else { top_h };
        p.x_range = Some((0.0, lx));
        p.y_range = Some(if view == 0 { (0.0, zr) } else { (0.0, ly) });
        p.legend = if view == 0 {
            Legend::UpperRight
        } else {
            Legend::None
        };
        // Draw in order, grouping consecutive runs of one class into series
        // (keeps the depth order while colouring by class).
        let mut cur: Option<(usize, Vec<Circle3>)> = None;
        let mut labelled = [false; 3];
        let mut flush = |c: usize, v: Vec<(f64, f64, f64)>, panel: &mut Panel| {
            if labelled[c] {
                panel
                    .series
                    .push(Series::unlabelled(cols[c], Kind::Circles(v)));
            } else {
                labelled[c] = true;
                panel
                    .series
                    .push(Series::new(names[c], cols[c], Kind::Circles(v)));
            }
        };
        for &i in &order {
            let x = run.pos_at(k, i);
            let c = class(i);
            let pt = (
                x[0].rem_euclid(m.lx) * mm,
                if view == 0 {
                    x[2]
                } else {
                    x[1].rem_euclid(m.ly)
                } * mm,
                0.5 * run.diameter[i] * mm,
            );
            match &mut cur {
                Some((cc, v)) if *cc == c => v.push(pt),
                _ => {
                    if let Some((cc, v)) = cur.take() {
                        flush(cc, v, &mut p);
                    }
                    cur = Some((c, vec![pt]));
                }
            }
        }
        if let Some((cc, v)) = cur.take() {
            flush(cc, v, &mut p);
        }
        panels.push(p);
    }
    Figure { width, panels }.render(&out.join("fig5_frame"))
}
