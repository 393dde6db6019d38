//! `bedload sweep --slurm` (submit the sweep as SLURM jobs) and
//! `bedload sweep --stage settle|run|aggregate` (what those jobs run): a
//! thin layer over `bedload::sweep::slurm` and the sweep's schedule
//! (docs/cluster.md).

use anyhow::{Context, Result};
use bedload::analysis::AnalysisParams;
use bedload::error::RunError;
use bedload::sweep::slurm::{self, SlurmSpec, StageCommand, Stages, Submission};
use bedload::sweep::{schedule, ScheduleOptions, SweepSpec, Task};
use clap::ValueEnum;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use super::commands::{fail_on_failed, input, print_report, SweepArgs, SweepPrinter};
use super::progress::eline;

/// A stage of a sweep on SLURM.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum StageArg {
    /// Settle the shared beds (the first job).
    Settle,
    /// Run one run, `--index N` (a task of the job array).
    Run,
    /// Tables and figures of the finished runs (the last job).
    Aggregate,
}

/// The arguments of `bedload sweep` that select and plan this sweep, for
/// the job scripts (absolute paths).
fn stage_args(a: &SweepArgs, sweep_dir: &Path) -> Vec<String> {
    let mut v = Vec::new();
    if let Some(p) = &a.preset {
        v.extend(["--preset".to_string(), p.clone()]);
    } else if let Some(f) = &a.sweep_file {
        v.push(
            std::path::absolute(f)
                .unwrap_or(f.clone())
                .display()
                .to_string(),
        );
    }
    v.extend(["--out".to_string(), sweep_dir.display().to_string()]);
    for s in &a.set {
        v.extend(["--set".to_string(), s.clone()]);
    }
    if let Some(s) = a.scale_run {
        v.extend(["--scale-run".to_string(), s.to_string()]);
    }
    if let Some(t) = a.threads {
        v.extend(["--threads".to_string(), t.to_string()]);
    }
    v.extend(a.analysis.to_args());
    v
}

/// The command that submits the sweep again.
fn resubmit_hint(a: &SweepArgs, sweep_dir: &Path) -> String {
    let words: Vec<String> = stage_args(a, sweep_dir)
        .iter()
        .map(|w| slurm::sh_quote(w))
        .collect();
    format!("bedload sweep {} --slurm", words.join(" "))
}

/// Default `--signal` lead: twice the largest run's expected wall time per
/// output frame (one thread, documented rates) plus a minute, at least 120 s.
fn default_lead(tasks: &[Task]) -> u32 {
    let frame = tasks
        .iter()
        .filter(|t| !t.finished)
        .map(|t| super::estimate::frame_seconds(&t.cfg))
        .fold(0.0, f64::max);
    (2.0 * frame + 60.0).max(120.0).ceil().min(86_400.0) as u32
}

/// `bedload sweep --slurm [--dry-run]`: write the job scripts, submit them.
pub fn submit(
    a: &SweepArgs,
    spec: &SweepSpec,
    _spec_dir: &Path,
    tasks: &[Task],
    sweep_dir: &Path,
) -> Result<()> {
    let cli = SlurmSpec {
        partition: a.partition.clone(),
        account: a.account.clone(),
        time: a.time.clone(),
        cpus_per_task: a.cpus_per_task,
        throttle: a.throttle,
        signal_lead: a.signal_lead,
        ..Default::default()
    };
    let s = spec.slurm.clone().unwrap_or_default().merged(&cli);
    s.validate().map_err(|e| {
        input(format!(
            "{e:#} (set by the sweep file's [slurm] table or the option of the same name)"
        ))
    })?;
    let lead = s.signal_lead.unwrap_or_else(|| default_lead(tasks));
    if let Some(t) = &s.time {
        let limit = slurm::time_seconds(t).unwrap_or(0);
        if u64::from(lead) >= limit {
            return Err(input(format!(
                "the time limit {t} ({limit} s) leaves no room for the checkpoint signal {lead} s before it: raise --time (slurm.time) or set --signal-lead (slurm.signal_lead)"
            )));
        }
    }
    std::fs::create_dir_all(sweep_dir)
        .with_context(|| format!("cannot create {}", sweep_dir.display()))?;
    let stages = Stages::of(tasks);
    let cmd = StageCommand {
        program: std::env::current_exe().context("the path of the bedload program")?,
        args: std::iter::once("sweep".to_string())
            .chain(stage_args(a, sweep_dir))
            .collect(),
        cwd: std::env::current_dir().unwrap_or_else(|_| PathBuf::from("/")),
    };
    let scripts = slurm::write_scripts(&spec.name, sweep_dir, &s, lead, &cmd, &stages, tasks)?;
    let label = |i: &usize| tasks[*i].label.clone();
    eprintln!(
        "job scripts in {}: {}{}aggregate.sh, submit.sh (logs: {}/logs/)",
        scripts.dir.display(),
        if scripts.settle.is_some() {
            format!(
                "settle.sh (settles the bed of {}), ",
                stages.settle.join(", ")
            )
        } else {
            String::new()
        },
        if scripts.run.is_some() {
            format!(
                "run.sh (array of {} task(s): {}; {} CPU(s) each{}; SIGTERM {lead} s before the time limit), ",
                stages.runs.len(),
                stages.runs.iter().map(label).collect::<Vec<_>>().join(", "),
                s.cpus_per_task.unwrap_or(1),
                s.throttle.map(|k| format!(", at most {k} at a time")).unwrap_or_default()
            )
        } else {
            "no run.sh (every run is finished), ".to_string()
        },
        scripts.dir.display()
    );
    if a.dry_run {
        println!(
            "dry run: nothing submitted; submit by hand with `bash {}`",
            scripts.submit.display()
        );
        return Ok(());
    }
    let sub = slurm::submit(&scripts, sweep_dir, Submission::planned(tasks))?;
    let ids: Vec<&str> = [&sub.settle_job, &sub.run_job, &sub.aggregate_job]
        .into_iter()
        .flatten()
        .map(|s| s.as_str())
        .collect();
    println!(
        "submitted sweep `{}`: settle job {}, run array {}, aggregate job {}",
        spec.name,
        sub.settle_job.as_deref().unwrap_or("(none)"),
        sub.run_job.as_deref().unwrap_or("(none)"),
        sub.aggregate_job.as_deref().unwrap_or("(none)")
    );
    println!(
        "follow it with `squeue -j {}`; logs in {}/logs/; tables and figures in {} when the aggregate job ends",
        ids.join(","),
        scripts.dir.display(),
        sweep_dir.display()
    );
    Ok(())
}

/// `bedload sweep --stage ...`: one stage, as its job runs it.
pub fn stage(
    a: &SweepArgs,
    stage: StageArg,
    spec: &SweepSpec,
    tasks: &[Task],
    sweep_dir: &Path,
    params: AnalysisParams,
    threads: usize,
) -> Result<()> {
    let t0 = Instant::now();
    let n = tasks.len();
    let job = std::env::var("SLURM_JOB_ID")
        .map(|j| format!(", SLURM job {j}"))
        .unwrap_or_default();
    eprintln!(
        "bedload sweep `{}`, stage {}: {n} runs in {}; {threads} thread(s) on {}{job}",
        spec.name,
        stage
            .to_possible_value()
            .map(|v| v.get_name().to_string())
            .unwrap_or_default(),
        sweep_dir.display(),
        bedload::io::lock::host_name()
    );
    super::commands::print_plan(tasks);
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || {
            if !stop.swap(true, Ordering::SeqCst) {
                eline("signal: writing a checkpoint at the next output frame, then stopping");
            }
        });
    }
    let opts = ScheduleOptions {
        jobs: 1,
        threads_per_run: threads,
        params,
        command: std::env::args().collect::<Vec<_>>().join(" "),
        stop: stop.clone(),
    };
    let obs = SweepPrinter::new(n, super::commands::progress_every(a)?);
    let again = resubmit_hint(a, sweep_dir);
    let stopped = |what: String| {
        Err(anyhow::Error::from(RunError::Interrupted).context(format!(
            "{what} stopped by a signal (time limit or scancel): checkpoint written; the aggregate job lists it as unfinished; continue it with `{again}`"
        )))
    };
    match stage {
        StageArg::Settle => match schedule::settle_beds(tasks, &opts, &obs) {
            Ok(v) if v.is_empty() => {
                eline("settle stage: no bed to settle (every shared bed is saved)");
                Ok(())
            }
            Ok(v) => {
                eline(&format!(
                    "settle stage: bed of run(s) {} saved; the run tasks start from it",
                    v.join(", ")
                ));
                Ok(())
            }
            Err(_) if stop.load(Ordering::Relaxed) => stopped("the settle stage".into()),
            Err(e) => {
                // said here in full: `main` prints a run error without its context
                eline(&format!(
                    "settle stage FAILED: SLURM cancels the run tasks and the aggregate job, which wait for this job to succeed (--kill-on-invalid-dep=yes); fix the cause, then submit again with `{again}`; the cause: {e:#}"
                ));
                Err(e)
            }
        },
        StageArg::Run => {
            let i = a.index.ok_or_else(|| {
                input("--stage run needs --index N (the run's place in the sweep)")
            })?;
            if i >= n {
                return Err(input(format!(
                    "--index {i} is out of range: the sweep has {n} runs (0 to {})",
                    n - 1
                )));
            }
            let t = &tasks[i];
            if t.finished {
                eline(&format!(
                    "[{}/{n}] run {}: already finished, nothing to do",
                    i + 1,
                    t.label
                ));
                return Ok(());
            }
            match schedule::run_task(tasks, i, &opts, &obs) {
                Ok(_) => Ok(()),
                Err(_) if stop.load(Ordering::Relaxed) => {
                    stopped(format!("run {} ({})", t.label, t.dir.display()))
                }
                Err(e) => Err(e),
            }
        }
        StageArg::Aggregate => {
            let planned = Submission::load(sweep_dir)
                .map(|s| s.planned)
                .unwrap_or_default();
            let report = schedule::aggregate_only(spec, tasks, sweep_dir, &opts, &planned, &obs)?;
            print_report(&report, n, sweep_dir, t0)?;
            if report.summaries.is_empty() {
                eline("aggregate stage: no run is finished; no tables written");
            }
            fail_on_failed(&report, n).map_err(|e| {
                e.context(format!(
                    "aggregate stage: tables hold the finished runs only; finish the others with `{again}`"
                ))
            })
        }
    }
}
