//! The analysis subcommands of the CLI: `analyze`, `sweep` and `export vtk`
//! (docs/analysis.md). A thin layer over `bedload::analysis` and
//! `bedload::protocol::run`; bad input is a [`InputError`] (exit code 2).

use anyhow::{Context, Result};
use bedload::analysis::{self, AnalysisParams, HeightRef, Summary};
use bedload::config::Config;
use bedload::engine::state::Phase;
use bedload::error::{InputError, RunError};
use bedload::io::vtk;
use bedload::protocol::run::{self, Observer, RunOptions};
use bedload::sweep::{self, SweepSpec};
use clap::{ArgGroup, Args, Subcommand, ValueEnum};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

fn input(msg: impl Into<String>) -> anyhow::Error {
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
    /// Time of the frame drawn in Fig. 5, s [default: the last window frame]
    #[arg(long, value_name = "S")]
    frame_time: Option<f64>,
    /// Write no figures (the CSVs and summary.json are always written)
    #[arg(long)]
    no_figures: bool,
}

impl AnalysisArgs {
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
            },
            figures: !self.no_figures,
            frame_time: self.frame_time,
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
    #[command(flatten)]
    params: AnalysisArgs,
}

/// A run directory the analysis can read, or an input error naming it.
fn check_run_dir(dir: &Path) -> Result<()> {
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
    println!(
        "\n{} files in {}: {}",
        s.files.len(),
        out.display(),
        s.files
            .iter()
            .map(|f| f.strip_prefix("analysis/").unwrap_or(f))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

// ---------------------------------------------------------------- export

/// `bedload export ...`.
#[derive(Subcommand, Debug)]
pub enum ExportCmd {
    /// ParaView: one VTK PolyData file (.vtp) per frame and a run.pvd time series.
    Vtk(VtkArgs),
}

/// `bedload export vtk`.
#[derive(Args, Debug)]
pub struct VtkArgs {
    /// Run directory (with manifest.json and snapshots/)
    run_dir: PathBuf,
    /// Output directory [default: RUN_DIR/vtk]
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write every K-th frame only
    #[arg(long, value_name = "K", default_value_t = 1,
          value_parser = clap::value_parser!(u64).range(1..))]
    every: u64,
    /// a_u of eq. 17 for the `moving` flag
    #[arg(long, value_name = "X", default_value_t = analysis::paper::A_U)]
    a_u: f64,
    /// tau_c* of eq. 17 for the `moving` flag
    #[arg(long, value_name = "X", default_value_t = analysis::paper::TAU_C_STAR)]
    tau_c_star: f64,
}

/// `bedload export`.
pub fn export(cmd: ExportCmd) -> Result<()> {
    match cmd {
        ExportCmd::Vtk(a) => {
            check_run_dir(&a.run_dir)?;
            if !(a.a_u.is_finite() && a.a_u > 0.0) {
                return Err(input(format!("--a-u = {} must be positive", a.a_u)));
            }
            if !(a.tau_c_star.is_finite() && a.tau_c_star >= 0.0) {
                return Err(input(format!(
                    "--tau-c-star = {} must be >= 0",
                    a.tau_c_star
                )));
            }
            let out = a.out.unwrap_or_else(|| a.run_dir.join("vtk"));
            let params = vtk::MovingThreshold {
                a_u: a.a_u,
                tau_c_star: a.tau_c_star,
            };
            let every = usize::try_from(a.every).unwrap_or(usize::MAX);
            let e = vtk::export_vtk_with(&a.run_dir, &out, &params, every)
                .with_context(|| format!("VTK export of {}", a.run_dir.display()))?;
            println!(
                "wrote {} frames (.vtp) and {} (u_th = {:.4} m/s for `moving`); open the .pvd in ParaView (docs/analysis.md)",
                e.frames.len(),
                e.pvd.display(),
                e.u_th
            );
            Ok(())
        }
    }
}

// ---------------------------------------------------------------- sweep

/// `bedload sweep`.
#[derive(Args, Debug)]
#[command(group(ArgGroup::new("source").required(true).args(["sweep_file", "preset"])))]
pub struct SweepArgs {
    /// Sweep file (TOML; format in docs/analysis.md)
    sweep_file: Option<PathBuf>,
    /// A built-in sweep instead of a file: `paper` (Table 2: runs 1-7, 3a, 3b)
    #[arg(long)]
    preset: Option<String>,
    /// Sweep directory (one run directory per label, tables and figures)
    /// [default: runs/sweep-<name>]
    #[arg(long)]
    out: Option<PathBuf>,
    /// Multiply time.spinup and time.duration of every run by S (0 < S <= 1)
    /// for a quick look; overrides the file's `scale_run`; every output is
    /// marked as scaled
    #[arg(long, value_name = "S")]
    scale_run: Option<f64>,
    /// Runs at the same time (each gets threads / jobs threads)
    #[arg(long, value_name = "N", default_value_t = 1)]
    jobs: usize,
    /// Threads in all [default: all cores]
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Override a config key of every run (repeatable; a run's own `set` wins)
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Print the plan (what would run, which bed each uses) and stop
    #[arg(long)]
    dry_run: bool,
    #[command(flatten)]
    analysis: AnalysisArgs,
}

/// One run of the sweep, resolved.
struct Task {
    label: String,
    cfg: Config,
    dir: PathBuf,
    /// Index of the run whose settled bed this one starts from.
    bed_from: Option<usize>,
    /// Already finished before this invocation: only analysed.
    finished: bool,
    /// Redone from its own earlier bed.csv.
    reuses_own_bed: bool,
    /// Unfinished, with a checkpoint and the same config: continued from
    /// the checkpoint (as `bedload resume`) instead of redone.
    resumable: bool,
    scale_note: Option<String>,
}

#[derive(Debug, Clone)]
enum TaskState {
    Pending,
    Running,
    Done(Box<Summary>),
    Failed(String),
}

struct Shared {
    states: Mutex<(Vec<TaskState>, Vec<bool>)>,
    cv: Condvar,
}

impl Shared {
    fn set_bed_ready(&self, i: usize) {
        let mut g = self.states.lock().unwrap_or_else(|e| e.into_inner());
        g.1[i] = true;
        self.cv.notify_all();
    }
}

/// Per-run observer inside a sweep: no progress bar; tells waiting runs when
/// the bed is saved (the flow phase starts right after `bed.csv` is written).
struct SweepObs {
    shared: Arc<Shared>,
    idx: usize,
    tag: String,
}

impl Observer for SweepObs {
    fn phase_started(&mut self, phase: Phase, _expected: f64) {
        if phase == Phase::Flow {
            self.shared.set_bed_ready(self.idx);
        }
    }
    fn note(&mut self, msg: &str) {
        eprintln!("{}   {msg}", self.tag);
    }
}

/// The parts of a config that decide its settled bed.
fn bed_key(c: &Config) -> String {
    serde_json::to_string(&(
        c.seed,
        &c.domain,
        &c.particles,
        &c.contact,
        &c.settle,
        c.time.dt,
        format!("{:?}", c.time.integrator),
        c.flow.density,
        c.flow.buoyancy,
    ))
    .unwrap_or_default()
}

/// Number of particle rows in a particle CSV (None if unreadable).
fn csv_rows(p: &Path) -> Option<usize> {
    let t = std::fs::read_to_string(p).ok()?;
    Some(
        t.lines()
            .skip(1)
            .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
            .count(),
    )
}

fn toml_str(p: &Path) -> String {
    toml::Value::String(p.display().to_string()).to_string()
}

fn fmt_f(x: f64) -> String {
    // `{:?}` always gives a TOML float (`2.0`, `0.25`, `1e-7`).
    format!("{x:?}")
}

/// A stored config equal to `cfg` up to its name and bed/scene paths?
fn same_config(dir: &Path, cfg: &Config) -> bool {
    let Ok(mut old) = Config::load(&dir.join("config.toml").display().to_string(), &[]) else {
        return false;
    };
    let mut new = cfg.clone();
    for c in [&mut old, &mut new] {
        c.name.clear();
        c.particles.bed.clear();
        c.particles.initial.clear();
    }
    old == new
}

fn load_spec(a: &SweepArgs) -> Result<(SweepSpec, PathBuf)> {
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

/// A run's base: a preset name, or a config path relative to the working
/// directory or else to the sweep file's folder.
fn resolve_base(base: &str, spec_dir: &Path) -> String {
    let p = Path::new(base);
    if Config::preset(base).is_ok() || p.exists() || p.is_absolute() {
        return base.to_string();
    }
    let cand = spec_dir.join(p);
    if cand.exists() {
        cand.display().to_string()
    } else {
        base.to_string()
    }
}

/// Resolve every run: configs (scaled), beds, what is finished.
fn plan_tasks(
    a: &SweepArgs,
    spec: &SweepSpec,
    spec_dir: &Path,
    sweep_dir: &Path,
    scale: Option<f64>,
) -> Result<Vec<Task>> {
    let reqs = sweep::plan(spec, sweep_dir);
    let mut tasks: Vec<Task> = Vec::with_capacity(reqs.len());
    // (base, overrides) of each run, to reload it with a bed
    let mut loaded: Vec<(String, Vec<String>)> = Vec::with_capacity(reqs.len());
    for r in &reqs {
        let base = resolve_base(&r.base, spec_dir);
        let mut ov: Vec<String> = a.set.clone();
        ov.extend(r.overrides.iter().map(|(k, v)| format!("{k}={v}")));
        let named = |e: InputError| input(format!("sweep run `{}`: {e}", r.label));
        let mut cfg = Config::load(&base, &ov).map_err(named)?;
        let mut scale_note = cfg.window_note(&base);
        if let Some(s) = scale {
            let (ts, t) = (cfg.time.spinup, cfg.time.duration);
            ov.push(format!("time.spinup={}", fmt_f(ts * s)));
            ov.push(format!("time.duration={}", fmt_f(t * s)));
            cfg = Config::load(&base, &ov).map_err(named)?;
            scale_note = Some(format!(
                "scaled run: t_s and T x {s} (t_s = {} s, T = {} s instead of {ts} s, {t} s)",
                cfg.time.spinup, cfg.time.duration
            ));
        }
        tasks.push(Task {
            label: r.label.clone(),
            finished: analysis::is_run_finished(&r.dir),
            cfg,
            dir: r.dir.clone(),
            bed_from: None,
            reuses_own_bed: false,
            resumable: false,
            scale_note,
        });
        loaded.push((base, ov));
    }
    // The paper runs every stress on one bed: runs whose bed would be the
    // same (same particles, box, seed, settling) share the first one's.
    let mut owner: BTreeMap<String, usize> = BTreeMap::new();
    for (i, t) in tasks.iter_mut().enumerate() {
        let c = &t.cfg;
        if !(c.particles.bed.is_empty() && c.particles.initial.is_empty() && c.settle.enabled) {
            continue;
        }
        let key = bed_key(c);
        match owner.get(&key) {
            Some(&o) => t.bed_from = Some(o),
            None => {
                owner.insert(key, i);
            }
        }
    }
    for i in 0..tasks.len() {
        let bed = match tasks[i].bed_from {
            Some(o) => tasks[o].dir.join("bed.csv"),
            None => {
                // Resume: a self-settling run that stopped after settling
                // starts again from its own bed.csv.
                let c = &tasks[i].cfg;
                let own = tasks[i].dir.join("bed.csv");
                if tasks[i].finished
                    || !(c.particles.bed.is_empty() && c.particles.initial.is_empty())
                    || csv_rows(&own) != Some(c.particles.n)
                {
                    continue;
                }
                tasks[i].reuses_own_bed = true;
                own
            }
        };
        let (base, ov) = &mut loaded[i];
        ov.push(format!("particles.bed={}", toml_str(&bed)));
        tasks[i].cfg = Config::load(base, ov)
            .map_err(|e| input(format!("sweep run `{}`: {e}", tasks[i].label)))?;
    }
    for t in tasks.iter_mut() {
        t.resumable = !t.finished
            && t.dir.join(bedload::io::checkpoint::FILE).is_file()
            && same_config(&t.dir, &t.cfg);
    }
    Ok(tasks)
}

/// `bedload sweep`.
pub fn sweep(a: SweepArgs) -> Result<()> {
    let t_all = Instant::now();
    let params = a.analysis.params()?;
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
    let tasks = plan_tasks(&a, &spec, &spec_dir, &sweep_dir, scale)?;
    let n = tasks.len();
    let to_run = tasks.iter().filter(|t| !t.finished).count();
    let total_threads = a.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let jobs = a.jobs.min(to_run).max(1);
    let per_run = (total_threads / jobs).max(1);
    eprintln!(
        "bedload sweep `{}`: {n} runs ({} finished, {to_run} to run) in {}; {jobs} at a time, {per_run} thread(s) each{}",
        spec.name,
        n - to_run,
        sweep_dir.display(),
        match (scale, tasks.iter().filter(|t| t.scale_note.is_some()).count()) {
            (Some(s), _) => format!("; SCALED: t_s and T x {s}"),
            (None, 0) => String::new(),
            (None, k) => format!("; {k} run(s) with a changed window (marked in every output)"),
        }
    );
    for (i, t) in tasks.iter().enumerate() {
        let bed = match t.bed_from {
            Some(o) => format!("bed of run {}", tasks[o].label),
            None if t.reuses_own_bed => "its own earlier bed.csv".into(),
            None if !t.cfg.particles.bed.is_empty() => t.cfg.particles.bed.clone(),
            None if !t.cfg.particles.initial.is_empty() => t.cfg.particles.initial.clone(),
            None => "settles its own bed".into(),
        };
        let what = if t.finished {
            if same_config(&t.dir, &t.cfg) {
                "finished, kept".to_string()
            } else {
                "finished with a DIFFERENT config, kept (delete the directory to redo it)"
                    .to_string()
            }
        } else if t.resumable {
            "unfinished: continues from its checkpoint".into()
        } else if t.dir.join("manifest.json").exists() {
            "unfinished: redone from scratch".into()
        } else {
            "to run".into()
        };
        eprintln!(
            "  [{}/{n}] run {:<4} N = {:<6} tau* = {:.4}  t_s = {} s, T = {} s; {bed}; {what}",
            i + 1,
            t.label,
            t.cfg.particles.n,
            t.cfg.tau_star(),
            t.cfg.time.spinup,
            t.cfg.time.duration
        );
    }
    if a.dry_run {
        return Ok(());
    }
    std::fs::create_dir_all(&sweep_dir)
        .map_err(|e| RunError::io(&sweep_dir, e))
        .context("sweep directory")?;
    if let Ok(t) = toml::to_string(&spec) {
        let _ = bedload::io::output::atomic_write(&sweep_dir.join("sweep.toml"), t.as_bytes());
    }

    // ---- run
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed));
    }
    let mut bed_ready = vec![false; n];
    for (i, t) in tasks.iter().enumerate() {
        // a resumable run's bed.csv is final: it is written once settling ends
        bed_ready[i] = (t.finished || t.resumable) && t.dir.join("bed.csv").is_file();
    }
    let shared = Arc::new(Shared {
        states: Mutex::new((vec![TaskState::Pending; n], bed_ready)),
        cv: Condvar::new(),
    });
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let pools: Vec<rayon::ThreadPool> = (0..jobs)
        .map(|_| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(per_run)
                .build()
                .map_err(|e| anyhow::anyhow!("thread pool: {e}"))
        })
        .collect::<Result<_>>()?;
    std::thread::scope(|s| {
        for pool in &pools {
            let (tasks, shared, stop, params, command) =
                (&tasks, &shared, &stop, &params, &command);
            s.spawn(move || worker(pool, tasks, shared, stop, params, command, per_run));
        }
    });

    // ---- aggregate
    let states = shared
        .states
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .0
        .clone();
    let mut sums = Vec::new();
    let mut failed = Vec::new();
    for (t, st) in tasks.iter().zip(states) {
        match st {
            TaskState::Done(s) => sums.push((t.label.clone(), *s)),
            TaskState::Failed(e) => failed.push(format!("{}: {e}", t.label)),
            _ => failed.push(format!("{}: not run", t.label)),
        }
    }
    if !sums.is_empty() {
        let agg = analysis::aggregate_with(
            &sums,
            &sweep_dir,
            &analysis::AggregateOptions {
                figures: params.figures,
                ..Default::default()
            },
        )
        .context("aggregate")?;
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
            sums.len(),
            t_all.elapsed().as_secs_f64(),
            sweep_dir.display()
        );
    }
    if stop.load(Ordering::Relaxed) {
        return Err(anyhow::Error::from(RunError::Interrupted)
            .context("sweep stopped; run the same command again to resume it"));
    }
    if !failed.is_empty() {
        anyhow::bail!(
            "{} of {n} runs failed:\n  {}",
            failed.len(),
            failed.join("\n  ")
        );
    }
    Ok(())
}

/// Take runs off the queue (each when its bed is ready), run and analyse them.
fn worker(
    pool: &rayon::ThreadPool,
    tasks: &[Task],
    shared: &Arc<Shared>,
    stop: &Arc<AtomicBool>,
    params: &AnalysisParams,
    command: &str,
    threads: usize,
) {
    let n = tasks.len();
    loop {
        let next = {
            let mut g = shared.states.lock().unwrap_or_else(|e| e.into_inner());
            loop {
                if stop.load(Ordering::Relaxed) {
                    break None;
                }
                let mut found = None;
                let mut any_pending = false;
                for i in 0..n {
                    if !matches!(g.0[i], TaskState::Pending) {
                        continue;
                    }
                    match tasks[i].bed_from {
                        Some(o) if !tasks[i].finished && !g.1[o] => {
                            if let TaskState::Failed(_) = g.0[o] {
                                g.0[i] = TaskState::Failed(format!(
                                    "not run: run {} that settles its bed failed",
                                    tasks[o].label
                                ));
                                continue;
                            }
                            if matches!(g.0[o], TaskState::Done(_)) {
                                g.0[i] = TaskState::Failed(format!(
                                    "not run: run {} has no bed.csv (delete its directory to redo it)",
                                    tasks[o].label
                                ));
                                continue;
                            }
                            any_pending = true;
                        }
                        _ => {
                            found = Some(i);
                            break;
                        }
                    }
                }
                if let Some(i) = found {
                    g.0[i] = TaskState::Running;
                    break Some(i);
                }
                if !any_pending {
                    break None;
                }
                g = shared
                    .cv
                    .wait_timeout(g, Duration::from_millis(500))
                    .unwrap_or_else(|e| e.into_inner())
                    .0;
            }
        };
        let Some(i) = next else { break };
        let t = &tasks[i];
        let tag = format!("[{}/{n}] run {}:", i + 1, t.label);
        let result = pool.install(|| run_one(t, i, shared, stop, params, command, threads, &tag));
        let mut g = shared.states.lock().unwrap_or_else(|e| e.into_inner());
        match result {
            Ok(s) => {
                if t.dir.join("bed.csv").is_file() {
                    g.1[i] = true;
                }
                g.0[i] = TaskState::Done(Box::new(s));
            }
            Err(e) if matches!(e.downcast_ref::<RunError>(), Some(RunError::Interrupted)) => {
                eprintln!("{tag} interrupted");
                g.0[i] = TaskState::Failed("interrupted".into());
            }
            Err(e) => {
                eprintln!("{tag} FAILED: {e:#}");
                g.0[i] = TaskState::Failed(format!("{e:#}"));
            }
        }
        shared.cv.notify_all();
    }
}

#[allow(clippy::too_many_arguments)]
fn run_one(
    t: &Task,
    idx: usize,
    shared: &Arc<Shared>,
    stop: &Arc<AtomicBool>,
    params: &AnalysisParams,
    command: &str,
    threads: usize,
    tag: &str,
) -> Result<Summary> {
    let t0 = Instant::now();
    let opts = RunOptions {
        force: true,
        threads,
        command: format!("{command} [run {}]", t.label),
        stop: Some(stop.clone()),
        scale_note: t.scale_note.clone(),
    };
    let mut obs = SweepObs {
        shared: shared.clone(),
        idx,
        tag: tag.to_string(),
    };
    if t.finished {
        eprintln!("{tag} already finished, not redone; analysing");
    } else {
        let (how, threads_s) = (
            if t.resumable {
                "resuming from its checkpoint"
            } else {
                "started"
            },
            if threads == 1 { "" } else { "s" },
        );
        eprintln!(
            "{tag} {how} (N = {}, tau* = {:.4}, {threads} thread{threads_s}) -> {}",
            t.cfg.particles.n,
            t.cfg.tau_star(),
            t.dir.display()
        );
        let r = if t.resumable {
            run::resume(&t.dir, &opts, &mut obs)?
        } else {
            run::run(&t.cfg, &t.dir, &opts, &mut obs)?
        };
        eprintln!(
            "{tag} run finished in {:.1} s wall: q* (t >= t_s) = {:.4}",
            r.wall_seconds, r.q_star_mean
        );
    }
    let s = analysis::analyze_run(&t.dir, params)
        .with_context(|| format!("analysis of {}", t.dir.display()))?;
    eprintln!(
        "{tag} analysed: q*_T = {:.4}, s_eta/d50 = {}, {} entrainment events ({:.1} s wall in all){}",
        s.transport.q_star_mean,
        s.bed
            .s_eta_d50
            .map_or("n/a".into(), |x| format!("{x:.3}")),
        s.entrainment.events,
        t0.elapsed().as_secs_f64(),
        if s.scale_note.is_some() { " [SCALED]" } else { "" }
    );
    Ok(s)
}
