//! `bedload` command-line interface: a thin layer over the library.

use anyhow::Result;
use bedload::config::{Config, PRESETS};
use bedload::engine::state::Phase;
use bedload::error::{InputError, RunError};
use bedload::protocol::run::{self, Observer, Progress, RunOptions};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

mod cli;
use cli::{bench, commands};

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
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Overwrite an existing run directory.
        #[arg(long)]
        force: bool,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Continue an interrupted or crashed run from its latest checkpoint.
    Resume {
        /// The run directory (holds config.toml, manifest.json, checkpoint.bin).
        dir: PathBuf,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
    },
    /// List the built-in presets.
    Presets,
    /// Print a preset (or config file) as a complete, commented TOML file.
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
    /// Export a run's snapshots for other tools.
    Export {
        #[command(subcommand)]
        what: commands::ExportCmd,
    },
}

struct Bar {
    bar: Option<ProgressBar>,
    quiet: bool,
    start: Instant,
    phase_start_step: u64,
}

impl Bar {
    fn new(quiet: bool) -> Self {
        Bar {
            bar: None,
            quiet,
            start: Instant::now(),
            phase_start_step: 0,
        }
    }
}

impl Observer for Bar {
    fn phase_started(&mut self, phase: Phase, expected: f64) {
        if let Some(b) = self.bar.take() {
            b.finish();
        }
        self.start = Instant::now();
        self.phase_start_step = u64::MAX;
        if self.quiet {
            return;
        }
        let b = ProgressBar::new((expected * 1000.0).round() as u64);
        b.set_style(
            ProgressStyle::with_template(
                "{prefix:>7} [{bar:30.cyan/blue}] {pos}/{len} ms simulated | {msg} | elapsed {elapsed_precise} ETA {eta_precise}",
            )
            .expect("template")
            .progress_chars("=> "),
        );
        b.set_prefix(phase.name());
        self.bar = Some(b);
    }
    fn progress(&mut self, p: &Progress) {
        if self.phase_start_step == u64::MAX {
            self.phase_start_step = p.step;
            self.start = Instant::now();
        }
        let Some(b) = &self.bar else { return };
        let el = self.start.elapsed().as_secs_f64().max(1e-9);
        let sps = (p.step - self.phase_start_step) as f64 / el;
        b.set_position((p.phase_time * 1000.0).round() as u64);
        let msg = match p.phase {
            Phase::Settle => format!("{sps:.0} steps/s | KE/particle {:.2e} J", p.ke_per_particle),
            _ => format!(
                "{sps:.0} steps/s | q* {:.4} | moving {}",
                p.q_star, p.moving
            ),
        };
        b.set_message(msg);
    }
    fn note(&mut self, msg: &str) {
        match &self.bar {
            Some(b) => b.println(format!("  {msg}")),
            None if !self.quiet => eprintln!("  {msg}"),
            None => {}
        }
    }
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

fn setup_threads(threads: Option<usize>) -> Result<usize> {
    let n = threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    if n == 0 {
        return Err(InputError::Other("--threads must be >= 1".into()).into());
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build_global()
        .map_err(|e| anyhow::anyhow!("thread pool: {e}"))?;
    Ok(n)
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
    }) {
        Cmd::Run {
            preset_or_config,
            out,
            set,
            threads,
            force,
            quiet,
        } => cmd_run(&preset_or_config, out, &set, threads, force, quiet),
        Cmd::Resume {
            dir,
            threads,
            quiet,
        } => cmd_resume(&dir, threads, quiet),
        Cmd::Presets => {
            println!("{:<10} description", "preset");
            for (n, d) in PRESETS {
                println!("{n:<10} {d}");
            }
            Ok(())
        }
        Cmd::Config {
            preset_or_config,
            set,
        } => Config::load(&preset_or_config, &set)
            .map(|c| print!("{}", c.to_commented_toml()))
            .map_err(Into::into),
        Cmd::Bench(args) => bench::run(args),
        Cmd::Analyze(args) => commands::analyze(args),
        Cmd::Sweep(args) => commands::sweep(args),
        Cmd::Export { what } => commands::export(what),
    };
    if let Err(e) = res {
        if let Some(re) = e.downcast_ref::<RunError>() {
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
) -> Result<()> {
    let cfg = Config::load(preset_or_config, set)?;
    let threads = setup_threads(threads)?;
    let dir = out.unwrap_or_else(|| PathBuf::from("runs").join(&cfg.name));
    let opts = RunOptions {
        force,
        threads,
        command: std::env::args().collect::<Vec<_>>().join(" "),
        stop: Some(stop_flag(quiet)),
        scale_note: cfg.window_note(preset_or_config),
    };
    if !quiet {
        eprintln!(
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
        );
    }
    let mut bar = Bar::new(quiet);
    let res = run::run(&cfg, &dir, &opts, &mut bar);
    if let Some(b) = bar.bar.take() {
        b.finish();
    }
    hint_resume(&res, &dir);
    let summary = res?;
    println!("\n{}", summary.to_text());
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
            eprintln!(
                "\ninterrupt: writing a checkpoint at the next output frame, then stopping (interrupt again to exit at once)"
            );
        }
    });
    stop
}

fn cmd_resume(dir: &std::path::Path, threads: Option<usize>, quiet: bool) -> Result<()> {
    let threads = setup_threads(threads)?;
    let opts = RunOptions {
        force: false,
        threads,
        command: std::env::args().collect::<Vec<_>>().join(" "),
        stop: Some(stop_flag(quiet)),
        scale_note: None,
    };
    if !quiet {
        eprintln!(
            "bedload {}: resuming {} on {} threads",
            env!("CARGO_PKG_VERSION"),
            dir.display(),
            threads
        );
    }
    let mut bar = Bar::new(quiet);
    let res = run::resume(dir, &opts, &mut bar);
    if let Some(b) = bar.bar.take() {
        b.finish();
    }
    hint_resume(&res, dir);
    let summary = res?;
    if summary.already_finished {
        println!(
            "run {} is already finished; nothing to do\n\n{}",
            dir.display(),
            summary.to_text()
        );
    } else {
        println!("\n{}", summary.to_text());
    }
    Ok(())
}

/// After an interrupt or an I/O failure, say how to continue.
fn hint_resume<T>(res: &std::result::Result<T, RunError>, dir: &std::path::Path) {
    match res {
        Err(RunError::Interrupted) => eprintln!(
            "stopped: checkpoint written; continue with `bedload resume {}`",
            dir.display()
        ),
        Err(RunError::Io { .. }) if dir.join(bedload::io::checkpoint::FILE).exists() => eprintln!(
            "the last checkpoint in {} is intact: fix the problem, then `bedload resume {}`",
            dir.display(),
            dir.display()
        ),
        _ => {}
    }
}
