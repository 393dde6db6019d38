//! The analysis subcommands of the CLI: `analyze` and `sweep`
//! (docs/analysis.md; `export` is in [`super::export`]). A thin layer over `bedload::analysis` and
//! `bedload::sweep`: argument parsing and printing only; bad input is a [`InputError`] (exit code 2).

use anyhow::{Context, Result};
use bedload::analysis::summary::{EntrainTest, EventFrame, Stationary};
use bedload::analysis::{self, AnalysisParams, HeightRef, Summary};
use bedload::error::{InputError, RunError};
use bedload::protocol::run;
use bedload::sweep::{
    self, PlanInput, PlanState, RunOutcome, ScheduleOptions, SweepObserver, SweepSpec, Task,
};
use clap::{ArgGroup, Args, ValueEnum};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// A bad-input error (exit status 2).
pub(crate) fn input(msg: impl Into<String>) -> anyhow::Error {
    InputError::Other(msg.into()).into()
}

// ---------------------------------------------------------------- analysis

/// Entrainment-height reference point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Height {
    /// The particle top z + r (the bed surface's reference).
    Top,
    /// The particle centre z.
    Centre,
    /// The particle bottom z - r.
    Bottom,
}

/// Frame at which an entrained grain's height is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EventFrameArg {
    /// Where the displacement test first holds (default)
    Trigger,
    /// The last stationary frame before the grain is first seen moving
    LastStationary,
    /// The first frame it is seen moving
    FirstMoving,
    /// The highest over the preceding entrain-dt
    MaxBefore,
    /// The mean over the preceding entrain-dt
    MeanBefore,
}

/// Stationary test of the bed surface and the events.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum StationaryArg {
    /// u_x < u_th (default)
    Ux,
    /// |u| < u_th
    Speed,
    /// u_x < u_f, the log-law fluid velocity at the grain's centre with the
    /// frame's zero plane (the paper's words for the bed tracker,
    /// `flow.tracker = "fluid"`; needs series.csv)
    Fluid,
}

/// Entrainment test over the look-ahead.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EntrainTestArg {
    /// Net streamwise displacement (default)
    Net,
    /// Path length (sum of |dx| over the frames)
    Path,
}

/// Every `AnalysisParams` field (SPEC section 6; docs/analysis.md).
#[derive(Args, Debug, Clone)]
pub struct AnalysisArgs {
    /// Start of the statistics window t_s, s since the flow started
    /// [default: the run's time.spinup]
    #[arg(long, value_name = "S")]
    t_start: Option<f64>,
    /// Length of the statistics window T, s [default: the run's time.duration]
    #[arg(long, value_name = "S")]
    window: Option<f64>,
    /// a_u of eq. 17: threshold velocity u_th = a_u (u_tau - u_tauc)
    #[arg(long, value_name = "X", default_value_t = analysis::paper::A_U)]
    a_u: f64,
    /// tau_c* in u_tauc of eq. 17
    #[arg(long, value_name = "X", default_value_t = analysis::paper::TAU_C_STAR)]
    tau_c_star: f64,
    /// Bed-surface column size, in d50 (2: 25 x 6 columns in the paper's box)
    #[arg(long = "column-d50", value_name = "X", default_value_t = 2.0)]
    column_d50: f64,
    /// Histogram bins (equal width, min to max)
    #[arg(long, value_name = "N", default_value_t = 10)]
    bins: usize,
    /// Look-ahead delta t of the entrainment criterion (eq. 19), s
    #[arg(long, value_name = "S", default_value_t = 0.5)]
    entrain_dt: f64,
    /// Entrainment height from the particle top or its centre
    #[arg(long, value_enum, default_value_t = Height::Top)]
    height: Height,
    /// Frame at which an event's height is read
    #[arg(long, value_enum, default_value_t = EventFrameArg::Trigger)]
    event_frame: EventFrameArg,
    /// Stationary test of the bed surface and the entrainment events
    #[arg(long, value_enum, default_value_t = StationaryArg::Ux)]
    stationary: StationaryArg,
    /// Entrainment test of eq. 19
    #[arg(long, value_enum, default_value_t = EntrainTestArg::Net)]
    entrain_test: EntrainTestArg,
    /// Time of the frame drawn in Fig. 5, s [default: the last window frame]
    #[arg(long, value_name = "S")]
    frame_time: Option<f64>,
    /// Read one frame in K (1-10000): a run written every 10 ms read with
    /// --frame-stride 5 is seen at the paper's 50-ms frames
    #[arg(long, value_name = "K", default_value_t = 1)]
    frame_stride: usize,
    /// Write no figures (the CSVs and summary.json are always written)
    #[arg(long)]
    no_figures: bool,
}

impl AnalysisArgs {
    /// The options as given, as command-line words (for the job scripts of
    /// `--slurm`): only those that differ from the defaults.
    pub fn to_args(&self) -> Vec<String> {
        let mut v = Vec::new();
        let mut opt = |name: &str, x: Option<String>| {
            if let Some(x) = x {
                v.push(format!("--{name}"));
                v.push(x);
            }
        };
        let differs = |x: f64, d: f64| (x != d).then(|| x.to_string());
        opt("t-start", self.t_start.map(|x| x.to_string()));
        opt("window", self.window.map(|x| x.to_string()));
        opt("a-u", differs(self.a_u, analysis::paper::A_U));
        opt(
            "tau-c-star",
            differs(self.tau_c_star, analysis::paper::TAU_C_STAR),
        );
        opt("column-d50", differs(self.column_d50, 2.0));
        opt("bins", (self.bins != 10).then(|| self.bins.to_string()));
        opt("entrain-dt", differs(self.entrain_dt, 0.5));
        opt(
            "height",
            (self.height == Height::Centre).then(|| "centre".to_string()),
        );
        opt("frame-time", self.frame_time.map(|x| x.to_string()));
        opt(
            "frame-stride",
            (self.frame_stride != 1).then(|| self.frame_stride.to_string()),
        );
        if self.no_figures {
            v.push("--no-figures".into());
        }
        v
    }

    /// Validated parameters.
    pub fn params(&self) -> Result<AnalysisParams> {
        let pos = |name: &str, v: f64| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(input(format!("--{name} = {v} must be a positive number")))
            }
        };
        if let Some(t) = self.t_start {
            if !(t.is_finite() && t >= 0.0) {
                return Err(input(format!("--t-start = {t} must be >= 0")));
            }
        }
        if let Some(w) = self.window {
            pos("window", w)?;
        }
        if let Some(t) = self.frame_time {
            if !t.is_finite() {
                return Err(input(format!("--frame-time = {t} must be a number")));
            }
        }
        pos("a-u", self.a_u)?;
        if !(self.tau_c_star.is_finite() && self.tau_c_star >= 0.0) {
            return Err(input(format!(
                "--tau-c-star = {} must be >= 0",
                self.tau_c_star
            )));
        }
        pos("column-d50", self.column_d50)?;
        pos("entrain-dt", self.entrain_dt)?;
        if self.frame_stride == 0 || self.frame_stride > 10_000 {
            return Err(input(format!(
                "--frame-stride = {} must be between 1 and 10000",
                self.frame_stride
            )));
        }
        if self.bins == 0 || self.bins > 100_000 {
            return Err(input(format!(
                "--bins = {} must be between 1 and 100000",
                self.bins
            )));
        }
        Ok(AnalysisParams {
            t_start: self.t_start,
            window: self.window,
            a_u: self.a_u,
            tau_c_star: self.tau_c_star,
            column_size_d50: self.column_d50,
            bins: self.bins,
            entrain_dt: self.entrain_dt,
            height_ref: match self.height {
                Height::Top => HeightRef::Top,
                Height::Centre => HeightRef::Centre,
                Height::Bottom => HeightRef::Bottom,
            },
            event_frame: match self.event_frame {
                EventFrameArg::Trigger => EventFrame::Trigger,
                EventFrameArg::LastStationary => EventFrame::LastStationary,
                EventFrameArg::FirstMoving => EventFrame::FirstMoving,
                EventFrameArg::MaxBefore => EventFrame::MaxBefore,
                EventFrameArg::MeanBefore => EventFrame::MeanBefore,
            },
            stationary: match self.stationary {
                StationaryArg::Ux => Stationary::Ux,
                StationaryArg::Speed => Stationary::Speed,
                StationaryArg::Fluid => Stationary::Fluid,
            },
            entrain_test: match self.entrain_test {
                EntrainTestArg::Net => EntrainTest::Net,
                EntrainTestArg::Path => EntrainTest::Path,
            },
            figures: !self.no_figures,
            frame_time: self.frame_time,
            frame_stride: self.frame_stride,
        })
    }
}

/// `bedload analyze`.
#[derive(Args, Debug)]
pub struct AnalyzeArgs {
    /// Run directory (with manifest.json and snapshots/)
    run_dir: PathBuf,
    /// Output directory [default: RUN_DIR/analysis] (e.g. to analyse one run
    /// over several windows side by side)
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Also compare the analysis readings (height reference, event frame,
    /// stationary and entrainment tests, tau_c*), each changing one option:
    /// readings.csv and readings.md
    #[arg(long)]
    readings: bool,
    #[command(flatten)]
    params: AnalysisArgs,
}

/// A run directory the analysis can read, or an input error naming it.
pub(crate) fn check_run_dir(dir: &Path) -> Result<()> {
    if !dir.exists() {
        return Err(input(format!(
            "run directory {} does not exist",
            dir.display()
        )));
    }
    if !dir.is_dir() {
        return Err(input(format!("{} is not a directory", dir.display())));
    }
    if !dir.join("manifest.json").is_file() {
        return Err(input(format!(
            "{} is not a run directory: it has no manifest.json",
            dir.display()
        )));
    }
    if !dir.join("snapshots").join("time.npy").is_file() {
        return Err(input(format!(
            "run directory {} has no snapshots/time.npy (the run wrote no snapshots: output.snapshots = false, or it stopped before the flow)",
            dir.display()
        )));
    }
    Ok(())
}

/// `bedload analyze RUN_DIR`: analyse, print the summary and the files.
pub fn analyze(a: AnalyzeArgs) -> Result<()> {
    let params = a.params.params()?;
    check_run_dir(&a.run_dir)?;
    let out = a.out.clone().unwrap_or_else(|| a.run_dir.join("analysis"));
    let s = analysis::RunData::load(&a.run_dir)
        .and_then(|run| analysis::analyze_data_to(&run, &params, &out))
        .with_context(|| format!("analysis of {}", a.run_dir.display()))?;
    print!("{}", s.to_text());
    let mut files = s.files.clone();
    if a.readings {
        let run = analysis::RunData::load(&a.run_dir)?;
        let rows = analysis::readings::readings(&run, &params)
            .with_context(|| format!("readings of {}", a.run_dir.display()))?;
        let paths = analysis::readings::write_readings(&rows, &out)?;
        println!("\nreadings (each changes one option from the above):");
        print!("{}", std::fs::read_to_string(&paths[1])?);
        files.extend([
            "analysis/readings.csv".into(),
            "analysis/readings.md".into(),
        ]);
    }
    println!(
        "\n{} files in {}: {}",
        files.len(),
        out.display(),
        files
            .iter()
            .map(|f| f.strip_prefix("analysis/").unwrap_or(f))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

// ---------------------------------------------------------------- sweep

/// `bedload sweep`.
#[derive(Args, Debug)]
#[command(group(ArgGroup::new("source").required(true).args(["sweep_file", "preset"])))]
pub struct SweepArgs {
    /// Sweep file (TOML; format in docs/analysis.md)
    pub(crate) sweep_file: Option<PathBuf>,
    /// A built-in sweep instead of a file: `paper` (Table 2: runs 1-7, 3a, 3b)
    #[arg(long)]
    pub(crate) preset: Option<String>,
    /// Sweep directory (one run directory per label, tables and figures)
    /// [default: runs/sweep-<name>]
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Multiply time.spinup and time.duration of every run by S (0 < S <= 1)
    /// for a quick look; overrides the file's `scale_run`; every output is
    /// marked as scaled
    #[arg(long, value_name = "S")]
    pub(crate) scale_run: Option<f64>,
    /// Runs at the same time (each gets threads / jobs threads)
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub(crate) jobs: usize,
    /// Threads in all [default: $BEDLOAD_THREADS, else $RAYON_NUM_THREADS,
    /// else $SLURM_CPUS_PER_TASK, else all cores]
    #[arg(long, value_name = "N")]
    pub(crate) threads: Option<usize>,
    /// Override a config key of every run (repeatable; a run's own `set` wins)
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
    /// Print the plan (what would run, which bed each uses) and stop; with
    /// --slurm: write the job scripts, submit nothing
    #[arg(long)]
    pub(crate) dry_run: bool,
    /// A progress line per running run (simulated time, steps/s, q*, ETA)
    /// every SECONDS of wall time; 0: none [default:
    /// $BEDLOAD_PROGRESS_EVERY, else 300]
    #[arg(long, value_name = "SECONDS")]
    pub(crate) progress_every: Option<f64>,
    /// Redo the finished runs made with other options than the sweep asks
    /// for now (by default they are kept, and marked STALE in the tables)
    #[arg(long)]
    pub(crate) force: bool,
    /// Redo every run, finished or not
    #[arg(long, conflicts_with = "force")]
    pub(crate) redo_all: bool,
    /// Submit the sweep to SLURM (docs/cluster.md): a settle job, a job
    /// array of one task per unfinished run, an aggregate job; the scripts
    /// are written to SWEEP_DIR/slurm/
    #[arg(long, conflicts_with_all = ["force", "redo_all", "jobs", "stage"])]
    pub(crate) slurm: bool,
    /// With --slurm: the partition of every job [default: slurm.partition]
    #[arg(long, value_name = "NAME", requires = "slurm")]
    pub(crate) partition: Option<String>,
    /// With --slurm: the account of every job [default: slurm.account]
    #[arg(long, value_name = "NAME", requires = "slurm")]
    pub(crate) account: Option<String>,
    /// With --slurm: the time limit of each run task, e.g. 12:00:00
    /// [default: slurm.time, else the partition's]
    #[arg(long, value_name = "LIMIT", requires = "slurm")]
    pub(crate) time: Option<String>,
    /// With --slurm: CPUs (and threads) of each job [default:
    /// slurm.cpus_per_task, else 1]
    #[arg(long, value_name = "N", requires = "slurm")]
    pub(crate) cpus_per_task: Option<u32>,
    /// With --slurm: array tasks running at the same time [default:
    /// slurm.throttle, else no limit]
    #[arg(long, value_name = "K", requires = "slurm")]
    pub(crate) throttle: Option<u32>,
    /// With --slurm: seconds before the time limit at which a job is told
    /// to checkpoint and stop [default: slurm.signal_lead, else from the
    /// runs' expected wall time per output frame, at least 120]
    #[arg(long, value_name = "S", requires = "slurm")]
    pub(crate) signal_lead: Option<u32>,
    /// One stage of a sweep submitted with --slurm, as its job script runs
    /// it: `settle` (the shared beds), `run` (the run --index N),
    /// `aggregate` (tables and figures of the finished runs)
    #[arg(long, value_enum, conflicts_with_all = ["force", "redo_all", "dry_run"])]
    pub(crate) stage: Option<super::slurm::StageArg>,
    /// With --stage run: the run's place in the sweep (0-based; the array
    /// task id)
    #[arg(long, value_name = "N")]
    pub(crate) index: Option<usize>,
    /// After the analysis, run the Exner tracer check (`bedload exner`) on
    /// every analysed run (docs/exner.md)
    #[arg(long, conflicts_with = "slurm")]
    pub(crate) exner: bool,
    #[command(flatten)]
    pub(crate) analysis: AnalysisArgs,
}

pub(crate) fn load_spec(a: &SweepArgs) -> Result<(SweepSpec, PathBuf)> {
    if let Some(name) = &a.preset {
        let spec = SweepSpec::builtin(name).ok_or_else(|| {
            input(format!(
                "unknown built-in sweep `{name}` (built-in: {})",
                SweepSpec::builtin_names().join(", ")
            ))
        })?;
        return Ok((spec, PathBuf::from(".")));
    }
    let path = a.sweep_file.as_ref().expect("clap requires a source");
    if !path.is_file() {
        return Err(input(format!(
            "sweep file {} does not exist (or is not a file); built-in sweeps: --preset {}",
            path.display(),
            SweepSpec::builtin_names().join(", ")
        )));
    }
    let spec = SweepSpec::load(path).map_err(|e| input(format!("{e:#}")))?;
    let base = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();
    Ok((spec, base))
}

/// Default interval between a sweep's progress lines, s (a sweep's runs
/// take minutes to hours; `bedload run`'s 30 s would flood its log).
pub(crate) const SWEEP_PROGRESS_EVERY: f64 = 300.0;

/// The interval of a sweep's progress lines: `--progress-every`, else
/// `BEDLOAD_PROGRESS_EVERY`, else [`SWEEP_PROGRESS_EVERY`]; 0 means none.
pub(crate) fn progress_every(a: &SweepArgs) -> Result<Option<std::time::Duration>> {
    let flag = match a.progress_every {
        Some(v) => Some(v),
        None if std::env::var(super::progress::EVERY_ENV).is_ok() => None,
        None => Some(SWEEP_PROGRESS_EVERY),
    };
    let d = super::progress::interval(flag).map_err(input)?;
    Ok((!d.is_zero()).then_some(d))
}

/// Prints what the sweep does, one stderr line per event, and every
/// `every` of wall time a progress line per running run with its ETA (as
/// `bedload run` writes them when stderr is not a terminal).
pub(crate) struct SweepPrinter {
    pub(crate) n: usize,
    pub(crate) every: Option<std::time::Duration>,
    /// Per run: the estimator, the phase it follows and when its last line
    /// was printed.
    pub(crate) eta: std::sync::Mutex<
        std::collections::HashMap<
            usize,
            (
                super::progress::Eta,
                bedload::engine::state::Phase,
                std::time::Instant,
            ),
        >,
    >,
}

impl SweepPrinter {
    /// Progress lines every `every` (`None`: none).
    pub(crate) fn new(n: usize, every: Option<std::time::Duration>) -> Self {
        SweepPrinter {
            n,
            every,
            eta: Default::default(),
        }
    }

    fn tag(&self, i: usize, t: &Task) -> String {
        format!("[{}/{}] run {}:", i + 1, self.n, t.label)
    }
}

impl SweepObserver for SweepPrinter {
    fn run_started(&self, i: usize, t: &Task, outcome: &RunOutcome, threads: usize) {
        let tag = self.tag(i, t);
        if *outcome == RunOutcome::Kept {
            super::progress::eline(&format!("{tag} already finished, not redone; analysing"));
            return;
        }
        let how = if *outcome == RunOutcome::Resumed {
            "resuming from its checkpoint"
        } else {
            "started"
        };
        super::progress::eline(&format!(
            "{tag} {how} (N = {}, tau* = {:.4}, {threads} thread{}) -> {}",
            t.cfg.particles.n,
            t.cfg.tau_star(),
            if threads == 1 { "" } else { "s" },
            t.dir.display()
        ));
    }
    fn run_note(&self, i: usize, t: &Task, msg: &str) {
        super::progress::eline(&format!("{}   {msg}", self.tag(i, t)));
    }
    fn run_progress(&self, i: usize, t: &Task, p: &bedload::protocol::run::Progress) {
        let Some(every) = self.every else { return };
        let mut m = self.eta.lock().unwrap_or_else(|e| e.into_inner());
        let now = std::time::Instant::now();
        let (eta, phase, last) = m.entry(i).or_insert_with(|| {
            let mut e = super::progress::Eta::default();
            e.phase_started();
            (e, p.phase, now)
        });
        if *phase != p.phase {
            eta.phase_started();
            *phase = p.phase;
        }
        let est = eta.update(p);
        if now.duration_since(*last) >= every {
            *last = now;
            super::progress::eline(&format!(
                "{}   {}",
                self.tag(i, t),
                super::progress::describe(p, &est)
            ));
        }
    }
    fn run_finished(&self, i: usize, t: &Task, r: &run::RunSummary) {
        super::progress::eline(&format!(
            "{} run finished in {:.1} s wall: q* (t >= t_s) = {:.4}",
            self.tag(i, t),
            r.wall_seconds,
            r.q_star_mean
        ));
    }
    fn run_analysed(&self, i: usize, t: &Task, s: &Summary, wall: f64) {
        super::progress::eline(&format!(
            "{} analysed: q*_T = {:.4}, s_eta/d50 = {}, {} entrainment events ({wall:.1} s wall in all){}",
            self.tag(i, t),
            s.transport.q_star_mean,
            s.bed
                .s_eta_d50
                .map_or("n/a".into(), |x| format!("{x:.3}")),
            s.entrainment.events,
            if s.scale_note.is_some() { " [SCALED]" } else { "" }
        ));
    }
    fn run_interrupted(&self, i: usize, t: &Task) {
        super::progress::eline(&format!("{} interrupted", self.tag(i, t)));
    }
    fn run_failed(&self, i: usize, t: &Task, e: &str) {
        super::progress::eline(&format!("{} FAILED: {e}", self.tag(i, t)));
    }
}

/// The plan, one stderr line per run.
pub(crate) fn print_plan(tasks: &[Task]) {
    let n = tasks.len();
    // the labels in one column, however long the longest
    let w = tasks
        .iter()
        .map(|t| t.label.len())
        .max()
        .unwrap_or(0)
        .max(4);
    for (i, t) in tasks.iter().enumerate() {
        let what = match t.state {
            PlanState::Kept => "finished, kept",
            PlanState::KeptDifferentConfig => {
                "finished with a DIFFERENT config, kept and marked STALE (--force redoes it)"
            }
            PlanState::Resume => "unfinished: continues from its checkpoint",
            PlanState::Redo => "redone from scratch",
            PlanState::New => "to run",
        };
        eprintln!(
            "  [{}/{n}] run {:<w$} N = {:<6} tau* = {:.4}  t_s = {} s, T = {} s; {}; {what}",
            i + 1,
            t.label,
            t.cfg.particles.n,
            t.cfg.tau_star(),
            t.cfg.time.spinup,
            t.cfg.time.duration,
            t.bed_description(tasks),
        );
    }
}

/// `bedload sweep`.
pub fn sweep(a: SweepArgs) -> Result<()> {
    let t_all = Instant::now();
    let params = a.analysis.params()?;
    let every = progress_every(&a)?;
    let (mut spec, spec_dir) = load_spec(&a)?;
    let scale = a.scale_run.or(spec.scale_run);
    if let Some(s) = scale {
        let what = if a.scale_run.is_some() {
            "--scale-run"
        } else {
            "scale_run"
        };
        if !(s.is_finite() && s > 0.0 && s <= 1.0) {
            return Err(input(format!("{what} = {s} must be in (0, 1]")));
        }
    }
    spec.scale_run = scale;
    if a.jobs == 0 {
        return Err(input("--jobs must be >= 1"));
    }
    if a.threads == Some(0) {
        return Err(input("--threads must be >= 1"));
    }
    let sweep_dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("sweep-{}", spec.name)));
    let sweep_dir = std::path::absolute(&sweep_dir).unwrap_or(sweep_dir);
    if sweep_dir.exists() && !sweep_dir.is_dir() {
        return Err(input(format!(
            "sweep directory {} is a file",
            sweep_dir.display()
        )));
    }
    let tasks = sweep::plan_tasks(&PlanInput {
        spec: &spec,
        spec_dir: &spec_dir,
        sweep_dir: &sweep_dir,
        scale,
        set: &a.set,
        redo: if a.redo_all {
            sweep::Redo::All
        } else if a.force {
            sweep::Redo::Stale
        } else {
            sweep::Redo::Nothing
        },
    })?;
    // every check a run makes before it starts, now rather than hours in
    for t in tasks.iter().filter(|t| !t.finished) {
        bedload::protocol::preflight::check_planned(&t.cfg, t.bed_from.is_some())
            .map_err(|e| input(format!("sweep run `{}`: {e}", t.label)))?;
    }
    let n = tasks.len();
    let to_run = tasks.iter().filter(|t| !t.finished).count();
    let total_threads = super::threads::choose(a.threads)?.n;
    if let Some(stage) = a.stage {
        return super::slurm::stage(&a, stage, &spec, &tasks, &sweep_dir, params, total_threads);
    }
    let jobs = if a.slurm {
        1
    } else {
        a.jobs.min(to_run).max(1)
    };
    let per_run = (total_threads / jobs).max(1);
    let how = if a.slurm {
        "one SLURM job per run".to_string()
    } else {
        format!("{jobs} at a time, {per_run} thread(s) each")
    };
    eprintln!(
        "bedload sweep `{}`: {n} runs ({} finished, {to_run} to run) in {}; {how}{}",
        spec.name,
        n - to_run,
        sweep_dir.display(),
        match (
            scale,
            tasks.iter().filter(|t| t.scale_note.is_some()).count()
        ) {
            (Some(s), _) => format!("; SCALED: t_s and T x {s}"),
            (None, 0) => String::new(),
            (None, k) => format!("; {k} run(s) with a changed window (marked in every output)"),
        }
    );
    print_plan(&tasks);
    if a.slurm {
        return super::slurm::submit(&a, &spec, &spec_dir, &tasks, &sweep_dir);
    }
    if a.dry_run {
        super::estimate::print_sweep_plan(
            tasks.iter().map(|t| (t.label.as_str(), &t.cfg, t.finished)),
            jobs,
            per_run,
        );
        return Ok(());
    }
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed));
    }
    let opts = ScheduleOptions {
        jobs,
        threads_per_run: per_run,
        params,
        command: std::env::args().collect::<Vec<_>>().join(" "),
        stop,
    };
    let report = sweep::run_sweep(
        &spec,
        &tasks,
        &sweep_dir,
        &opts,
        &SweepPrinter::new(n, every),
    )?;
    print_report(&report, n, &sweep_dir, t_all)?;
    if a.exner && !report.interrupted && !report.summaries.is_empty() {
        super::exner::sweep_hook(&sweep_dir)?;
    }
    if report.interrupted {
        return Err(anyhow::Error::from(RunError::Interrupted)
            .context("sweep stopped; run the same command again to resume it"));
    }
    fail_on_failed(&report, n)
}

/// The tables, the fit and the final line of a sweep, on stdout.
pub(crate) fn print_report(
    report: &sweep::SweepReport,
    n: usize,
    sweep_dir: &Path,
    t_all: Instant,
) -> Result<()> {
    if let Some(agg) = &report.aggregate {
        if let Ok(t) = std::fs::read_to_string(sweep_dir.join("table3.md")) {
            println!("{t}");
        }
        if let Some(f) = &agg.transport_linearised {
            println!(
                "eq. 15 (linearised): a_q = {:.3}, tau_c* = {:.4} (paper 2.59, 0.051)",
                f.a_q, f.tau_c
            );
        }
        for w in &agg.warnings {
            println!("warning: {w}");
        }
        println!(
            "{} of {n} runs analysed in {:.1} s; tables and figures in {}",
            report.summaries.len(),
            t_all.elapsed().as_secs_f64(),
            sweep_dir.display()
        );
    }
    Ok(())
}

/// An error listing the runs that failed or were not run, if any.
pub(crate) fn fail_on_failed(report: &sweep::SweepReport, n: usize) -> Result<()> {
    if !report.failed.is_empty() {
        anyhow::bail!(
            "{} of {n} runs failed:\n  {}",
            report.failed.len(),
            report.failed.join("\n  ")
        );
    }
    Ok(())
}
