//! `bedload` command-line interface: a thin layer over the library.

use anyhow::Result;
use bedload::config::{Config, PRESETS};
use bedload::error::{InputError, RunError};
use bedload::protocol::preflight;
use bedload::protocol::run::{self, RunOptions};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

mod cli;
use cli::progress::Reporter;
use cli::{bench, commands, estimate, exner, export, progress, report, summary};

#[derive(Parser)]
#[command(
    name = "bedload",
    version,
    about = "DEM simulator of gravel bedload transport (Ghasemi, Borhani, Viparelli & Hill)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Option<Cmd>,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a preset or a config file (default: the `demo` preset).
    Run {
        /// Preset name (see `bedload presets`) or path to a TOML config.
        #[arg(default_value = "demo")]
        preset_or_config: String,
        /// Output directory (default: runs/<name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a config key, e.g. --set flow.tau_star=0.09 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Worker threads [default: $BEDLOAD_THREADS, else $RAYON_NUM_THREADS,
        /// else $SLURM_CPUS_PER_TASK, else all cores]. Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Overwrite an existing run directory.
        #[arg(long)]
        force: bool,
        /// No progress bar or progress lines.
        #[arg(long, short)]
        quiet: bool,
        /// When stderr is not a terminal: a progress line every SECONDS of
        /// wall time [default: $BEDLOAD_PROGRESS_EVERY, else 30]
        #[arg(long, value_name = "SECONDS")]
        progress_every: Option<f64>,
    },
    /// Continue an interrupted or crashed run from its latest checkpoint.
    Resume {
        /// The run directory (holds config.toml, manifest.json, checkpoint.bin).
        dir: PathBuf,
        /// Worker threads [default: $BEDLOAD_THREADS, else $RAYON_NUM_THREADS,
        /// else $SLURM_CPUS_PER_TASK, else all cores]. Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar or progress lines.
        #[arg(long, short)]
        quiet: bool,
        /// When stderr is not a terminal: a progress line every SECONDS of
        /// wall time [default: $BEDLOAD_PROGRESS_EVERY, else 30]
        #[arg(long, value_name = "SECONDS")]
        progress_every: Option<f64>,
    },
    /// List the built-in presets, with the expected wall time of each on this machine.
    Presets {
        /// Threads the estimate assumes [default: 1]
        #[arg(long, default_value_t = 1)]
        threads: usize,
    },
    /// Resolve and check a preset (or config file), then print it as a
    /// complete, commented TOML file. Makes every check a run makes before
    /// it starts (exit 2 on bad input).
    Config {
        /// Preset name or config path.
        #[arg(default_value = "demo")]
        preset_or_config: String,
        /// Override a config key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Benchmark the stepper on a settled bed (particle-steps per second, time per stage).
    Bench(bench::BenchArgs),
    /// Analyse a run directory: the paper's statistics (q*, bed surface, entrainment) and figures.
    Analyze(commands::AnalyzeArgs),
    /// Run a set of runs (e.g. the paper's Table 2) on one bed, analyse them and compare with the paper.
    Sweep(commands::SweepArgs),
    /// Mark the grains of the top layer of a run at one time and follow them: tracer fraction per depth bin and in transport (docs/exner.md).
    Tracers(exner::TracersArgs),
    /// The probabilistic Exner tracer model fed by a run's (or a sweep's) closures, against the run's own tracers (docs/exner.md).
    Exner(exner::ExnerArgs),
    /// The validation report of a sweep: every Table 3 and 4 number beside the paper's, with
    /// intervals, the figures, the readings and a verdict per claim (docs/validation.md).
    Report(report::ReportArgs),
    /// Export a run's snapshots for other tools.
    Export {
        #[command(subcommand)]
        what: export::ExportCmd,
    },
}

fn exit_code(e: &anyhow::Error) -> i32 {
    if e.downcast_ref::<InputError>().is_some() {
        return 2;
    }
    if let Some(RunError::Input(_)) = e.downcast_ref::<RunError>() {
        return 2;
    }
    if let Some(RunError::Interrupted) = e.downcast_ref::<RunError>() {
        return 130;
    }
    1
}

/// The global thread pool, sized by [`cli::threads::choose`].
fn setup_threads(threads: Option<usize>) -> Result<usize> {
    let n = cli::threads::choose(threads)?.n;
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build_global()
        .map_err(|e| anyhow::anyhow!("thread pool: {e}"))?;
    Ok(n)
}

/// Run `f` on a worker thread of the global pool, so that the stepper's
/// parallel loops run where they are called instead of being handed from
/// the main thread to the pool and back several times a step. That hand-off
/// (a `LockLatch` wait per loop) made `run` and `resume` on one thread about
/// half as fast as the same run inside a sweep, with the main thread
/// spinning on the latch's mutex (docs/performance.md, "Where a run's
/// thread waits"). The work and its order are the same, so the bits are.
fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    rayon::scope(|_| f())
}

fn main() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("BEDLOAD_LOG")
                .unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let res = match cli.cmd.unwrap_or(Cmd::Run {
        preset_or_config: "demo".into(),
        out: None,
        set: vec![],
        threads: None,
        force: false,
        quiet: false,
        progress_every: None,
    }) {
        Cmd::Run {
            preset_or_config,
            out,
            set,
            threads,
            force,
            quiet,
            progress_every,
        } => reporter(quiet, progress_every)
            .and_then(|rep| cmd_run(&preset_or_config, out, &set, threads, force, quiet, rep)),
        Cmd::Resume {
            dir,
            threads,
            quiet,
            progress_every,
        } => reporter(quiet, progress_every).and_then(|rep| cmd_resume(&dir, threads, quiet, rep)),
        Cmd::Presets { threads } => cmd_presets(threads),
        Cmd::Config {
            preset_or_config,
            set,
        } => cmd_config(&preset_or_config, &set),
        Cmd::Bench(args) => bench::run(args),
        Cmd::Analyze(args) => commands::analyze(args),
        Cmd::Sweep(args) => commands::sweep(args),
        Cmd::Tracers(args) => exner::tracers(args),
        Cmd::Exner(args) => exner::exner(args),
        Cmd::Report(args) => report::report(args),
        Cmd::Export { what } => export::export(what),
    };
    if let Err(e) = res {
        if let Some(RunError::Interrupted) = e.downcast_ref::<RunError>() {
            // with what to do next (the context)
            eprintln!("error: {e:#}");
        } else if let Some(re) = e.downcast_ref::<RunError>() {
            // its message already holds the OS error
            eprintln!("error: {re}");
        } else {
            eprintln!("error: {e:#}");
        }
        std::process::exit(exit_code(&e));
    }
}

fn cmd_run(
    preset_or_config: &str,
    out: Option<PathBuf>,
    set: &[String],
    threads: Option<usize>,
    force: bool,
    quiet: bool,
    mut rep: Reporter,
) -> Result<()> {
    let cfg = Config::load(preset_or_config, set)?;
    preflight::check(&cfg)?;
    let threads = setup_threads(threads)?;
    let dir = out.unwrap_or_else(|| PathBuf::from("runs").join(&cfg.name));
    let opts = RunOptions {
        force,
        threads,
        command: std::env::args().collect::<Vec<_>>().join(" "),
        stop: Some(stop_flag(quiet)),
        scale_note: cfg.window_note(preset_or_config),
        stop_after_bed: false,
    };
    if !quiet {
        progress::eline(&format!(
            "bedload {}: {} ({} particles, tau* = {:.4}, {}, dt = {:.1e} s, t_s = {} s, T = {} s) -> {} on {} threads",
            env!("CARGO_PKG_VERSION"),
            cfg.name,
            if cfg.particles.bed.is_empty() && cfg.particles.initial.is_empty() { cfg.particles.n.to_string() } else { "file".into() },
            cfg.tau_star(),
            run::integrator_name(cfg.time.integrator),
            cfg.time.dt,
            cfg.time.spinup,
            cfg.time.duration,
            dir.display(),
            threads
        ));
    }
    let res = on_pool(|| run::run(&cfg, &dir, &opts, &mut rep));
    rep.finish(outcome(&res));
    hint_resume(&res, &dir);
    let s = res?;
    println!("\n{}", summary::with_eta(&s.to_text(), &dir));
    Ok(())
}

/// The stop flag, set by the first SIGINT / SIGTERM: the run continues to
/// the next output frame, writes a checkpoint there and stops. A second
/// signal exits at once (the previous checkpoint stays valid).
fn stop_flag(quiet: bool) -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let _ = ctrlc::set_handler(move || {
        if s.swap(true, Ordering::SeqCst) {
            eprintln!("\nsecond interrupt: exiting without a new checkpoint");
            std::process::exit(130);
        }
        if !quiet {
            eprintln!();
            progress::eline(
                "interrupt: writing a checkpoint at the next output frame, then stopping (interrupt again to exit at once)",
            );
        }
    });
    stop
}

fn cmd_resume(
    dir: &std::path::Path,
    threads: Option<usize>,
    quiet: bool,
    mut rep: Reporter,
) -> Result<()> {
    let threads = setup_threads(threads)?;
    let opts = RunOptions {
        force: false,
        threads,
        command: std::env::args().collect::<Vec<_>>().join(" "),
        stop: Some(stop_flag(quiet)),
        scale_note: None,
        stop_after_bed: false,
    };
    if !quiet {
        progress::eline(&format!(
            "bedload {}: resuming {} on {} threads",
            env!("CARGO_PKG_VERSION"),
            dir.display(),
            threads
        ));
    }
    let res = on_pool(|| run::resume(dir, &opts, &mut rep));
    rep.finish(outcome(&res));
    hint_resume(&res, dir);
    let s = res?;
    let text = summary::with_eta(&s.to_text(), dir);
    if s.already_finished {
        println!(
            "run {} is already finished; nothing to do\n\n{text}",
            dir.display()
        );
    } else {
        println!("\n{text}");
    }
    Ok(())
}

/// The progress observer for `--quiet` and `--progress-every`.
fn reporter(quiet: bool, every: Option<f64>) -> Result<Reporter> {
    let every = progress::interval(every).map_err(InputError::Other)?;
    Ok(Reporter::new(quiet, every))
}

/// How the progress display ends: `None` for a finished run.
fn outcome<T>(res: &std::result::Result<T, RunError>) -> Option<&'static str> {
    match res {
        Ok(_) => None,
        Err(RunError::Interrupted) => Some("interrupted (not finished)"),
        Err(_) => Some("failed"),
    }
}

/// `bedload presets`: each preset with its expected wall time here.
fn cmd_presets(threads: usize) -> Result<()> {
    if threads == 0 {
        return Err(InputError::Other("--threads must be >= 1".into()).into());
    }
    let rate = estimate::calibrate(threads);
    println!("{:<10} {:>10}  description", "preset", "wall time");
    for (n, d) in PRESETS {
        let c = Config::preset(n)?;
        let t = estimate::run_seconds(&c, c.particles.n, &rate);
        println!("{n:<10} {:>10}  {d}", estimate::approx(t));
    }
    println!(
        "\nwall time: an estimate for this machine ({}); steps x N / rate, with 0.45 s of settling",
        rate.source
    );
    Ok(())
}

/// `bedload config`: resolve, make every pre-run check, print.
fn cmd_config(preset_or_config: &str, set: &[String]) -> Result<()> {
    let cfg = Config::load(preset_or_config, set)?;
    let pre = preflight::check(&cfg)?;
    if let Some(note) = pre.dt_note(&cfg) {
        eprintln!("{note}");
    }
    print!("{}", cfg.to_commented_toml());
    Ok(())
}

/// After an interrupt or an I/O failure, say how to continue.
fn hint_resume<T>(res: &std::result::Result<T, RunError>, dir: &std::path::Path) {
    match res {
        Err(RunError::Interrupted) => progress::eline(&format!(
            "stopped: checkpoint written; continue with `bedload resume {}`",
            dir.display()
        )),
        Err(RunError::Io { .. }) if dir.join(bedload::io::checkpoint::FILE).exists() => eprintln!(
            "the last checkpoint in {} is intact: fix the problem, then `bedload resume {}`",
            dir.display(),
            dir.display()
        ),
        _ => {}
    }
}
