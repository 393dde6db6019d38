//! Running a planned sweep: worker threads take runs off the queue (each
//! once the bed it starts from is saved), run or resume them, analyse them,
//! and the analysed runs are aggregated. The library prints nothing: what
//! happens goes to a [`SweepObserver`] and comes back as a [`SweepReport`]
//! with one [`RunOutcome`] per run (also written to `sweep.json`).

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use crate::analysis::{self, Aggregate, AnalysisParams, Summary};
use crate::engine::state::Phase;
use crate::error::RunError;
use crate::io::output::atomic_write;
use crate::protocol::run::{self, Observer, Progress, RunOptions, RunSummary};
use crate::sweep::plan::{PlanState, Task};
use crate::sweep::spec::SweepSpec;

/// What the sweep did with one run in this invocation.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "outcome", content = "reason")]
pub enum RunOutcome {
    /// Finished before this invocation: not redone, only analysed.
    Kept,
    /// Unfinished, continued from its checkpoint.
    Resumed,
    /// Run for the first time.
    Started,
    /// Unfinished without a usable checkpoint: redone from scratch.
    Redone,
    /// Run, resumed or analysed, and it failed (the error).
    Failed(String),
    /// Not run: its bed's run failed, or the sweep was interrupted.
    NotRun(String),
}

/// Something that hears what the sweep does. Called from the worker
/// threads (hence `Sync`); every method defaults to a no-op.
pub trait SweepObserver: Sync {
    /// Run `idx` (of `tasks`) starts: `outcome` is `Kept` (only analysed),
    /// `Resumed`, `Started` or `Redone`; `threads` the threads it gets.
    fn run_started(&self, _idx: usize, _task: &Task, _outcome: &RunOutcome, _threads: usize) {}
    /// A note of the run driver for run `idx` (e.g. the settle phase).
    fn run_note(&self, _idx: usize, _task: &Task, _msg: &str) {}
    /// The run driver's progress report of run `idx` (as a single run's
    /// progress bar gets it).
    fn run_progress(&self, _idx: usize, _task: &Task, _p: &Progress) {}
    /// Run `idx` ran to its end (not called for kept runs).
    fn run_finished(&self, _idx: usize, _task: &Task, _summary: &RunSummary) {}
    /// Run `idx` is analysed; `wall_seconds` (s) covers run and analysis.
    fn run_analysed(&self, _idx: usize, _task: &Task, _summary: &Summary, _wall_seconds: f64) {}
    /// Run `idx` was interrupted (the stop flag).
    fn run_interrupted(&self, _idx: usize, _task: &Task) {}
    /// Run `idx` failed (run or analysis), with the error.
    fn run_failed(&self, _idx: usize, _task: &Task, _error: &str) {}
}

/// A [`SweepObserver`] that ignores everything.
pub struct SilentSweep;
impl SweepObserver for SilentSweep {}

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct ScheduleOptions {
    /// Runs at the same time (>= 1).
    pub jobs: usize,
    /// Threads of each run (>= 1).
    pub threads_per_run: usize,
    /// Analysis of each run.
    pub params: AnalysisParams,
    /// Command line, recorded in each run's manifest (with ` [run LABEL]`).
    pub command: String,
    /// Set to stop: running runs stop at their next step (resumable),
    /// queued ones are not started.
    pub stop: Arc<AtomicBool>,
}

/// What a sweep did.
#[derive(Debug)]
pub struct SweepReport {
    /// One outcome per run, in plan order.
    pub outcomes: Vec<RunOutcome>,
    /// The analysed runs (label, summary), in plan order.
    pub summaries: Vec<(String, Summary)>,
    /// `label: error` of each run that failed or was not run.
    pub failed: Vec<String>,
    /// The aggregate of the analysed runs (None when none was).
    pub aggregate: Option<Aggregate>,
    /// Whether the stop flag was set.
    pub interrupted: bool,
}

/// `sweep.json`: the outcome of each run in the latest invocation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRecord {
    /// Format version (1).
    pub schema: u32,
    /// (label, outcome) in plan order.
    pub runs: Vec<SweepRecordRun>,
}

/// One run of [`SweepRecord`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRecordRun {
    pub label: String,
    #[serde(flatten)]
    pub outcome: RunOutcome,
}

impl SweepRecord {
    /// Read `sweep_dir/sweep.json`; errors name the file.
    pub fn load(sweep_dir: &Path) -> Result<SweepRecord> {
        let p = sweep_dir.join("sweep.json");
        let t =
            std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
        serde_json::from_str(&t).with_context(|| format!("{}: not a sweep record", p.display()))
    }
}

#[derive(Debug, Clone)]
enum TaskState {
    Pending,
    Running,
    Done(Box<Summary>),
    Failed(String),
}

/// The queue: each run's state and whether its bed.csv is ready.
struct Shared {
    states: Mutex<(Vec<TaskState>, Vec<bool>)>,
    cv: Condvar,
}

impl Shared {
    fn lock(&self) -> std::sync::MutexGuard<'_, (Vec<TaskState>, Vec<bool>)> {
        self.states.lock().unwrap_or_else(|e| e.into_inner())
    }
    fn set_bed_ready(&self, i: usize) {
        self.lock().1[i] = true;
        self.cv.notify_all();
    }
}

/// Per-run observer inside a sweep: tells waiting runs when the bed is
/// saved (the flow phase starts right after `bed.csv` is written) and
/// forwards the driver's notes.
struct RunObs<'a> {
    shared: Option<&'a Shared>,
    idx: usize,
    task: &'a Task,
    obs: &'a dyn SweepObserver,
}

impl Observer for RunObs<'_> {
    fn progress(&mut self, p: &Progress) {
        self.obs.run_progress(self.idx, self.task, p);
    }
    fn phase_started(&mut self, phase: Phase, _expected: f64) {
        if let (Phase::Flow, Some(sh)) = (phase, self.shared) {
            sh.set_bed_ready(self.idx);
        }
    }
    fn note(&mut self, msg: &str) {
        self.obs.run_note(self.idx, self.task, msg);
    }
}

/// The outcome a run will have if it succeeds.
pub fn planned_outcome(t: &Task) -> RunOutcome {
    if t.finished {
        RunOutcome::Kept
    } else if t.resumable {
        RunOutcome::Resumed
    } else if t.dir.join("manifest.json").exists() {
        RunOutcome::Redone
    } else {
        RunOutcome::Started
    }
}

/// Run the planned `tasks` of `spec` in `sweep_dir` (created if needed;
/// gets `sweep.toml`, the spec as run, and `sweep.json`), analyse each, aggregate those analysed (tables and
/// figures in `sweep_dir`). Failed runs do not stop the others; they are in
/// the report. Errors: the thread pools or the aggregate.
pub fn run_sweep(
    spec: &SweepSpec,
    tasks: &[Task],
    sweep_dir: &Path,
    opts: &ScheduleOptions,
    obs: &dyn SweepObserver,
) -> Result<SweepReport> {
    write_spec(spec, sweep_dir)?;
    let n = tasks.len();
    let bed_ready: Vec<bool> = tasks.iter().map(Task::bed_ready).collect();
    let shared = Shared {
        states: Mutex::new((vec![TaskState::Pending; n], bed_ready)),
        cv: Condvar::new(),
    };
    let outcomes: Vec<RunOutcome> = tasks.iter().map(planned_outcome).collect();
    let pools: Vec<rayon::ThreadPool> = (0..opts.jobs.max(1))
        .map(|_| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(opts.threads_per_run.max(1))
                .build()
                .map_err(|e| anyhow::anyhow!("thread pool: {e}"))
        })
        .collect::<Result<_>>()?;
    std::thread::scope(|s| {
        for pool in &pools {
            let (shared, outcomes) = (&shared, &outcomes);
            s.spawn(move || worker(pool, tasks, outcomes, shared, opts, obs));
        }
    });
    let states = shared.lock().0.clone();
    let mut summaries = Vec::new();
    let mut done = Vec::with_capacity(n);
    for ((t, st), planned) in tasks.iter().zip(states).zip(outcomes) {
        done.push(match st {
            TaskState::Done(s) => {
                summaries.push((t.label.clone(), *s));
                planned
            }
            TaskState::Failed(e) if e.starts_with("not run") => RunOutcome::NotRun(e),
            TaskState::Failed(e) => RunOutcome::Failed(e),
            _ => RunOutcome::NotRun("not run".into()),
        });
    }
    let interrupted = opts.stop.load(Ordering::Relaxed);
    conclude(tasks, done, summaries, sweep_dir, &opts.params, interrupted)
}

/// Create the sweep directory and write `sweep.toml` (the spec as run).
pub fn write_spec(spec: &SweepSpec, sweep_dir: &Path) -> Result<()> {
    std::fs::create_dir_all(sweep_dir)
        .map_err(|e| RunError::io(sweep_dir, e))
        .context("sweep directory")?;
    if let Ok(t) = toml::to_string(spec) {
        let _ = atomic_write(&sweep_dir.join("sweep.toml"), t.as_bytes());
    }
    Ok(())
}

/// The end of a sweep: `sweep.json` from the `outcomes` (plan order), then
/// the aggregate (tables and figures) of the analysed runs' `summaries`.
pub fn conclude(
    tasks: &[Task],
    outcomes: Vec<RunOutcome>,
    summaries: Vec<(String, Summary)>,
    sweep_dir: &Path,
    params: &AnalysisParams,
    interrupted: bool,
) -> Result<SweepReport> {
    let failed = tasks
        .iter()
        .zip(&outcomes)
        .filter_map(|(t, o)| match o {
            RunOutcome::Failed(e) | RunOutcome::NotRun(e) => Some(format!("{}: {e}", t.label)),
            _ => None,
        })
        .collect();
    write_record(tasks, &outcomes, sweep_dir)?;
    let mut report = SweepReport {
        outcomes,
        summaries,
        failed,
        aggregate: None,
        interrupted,
    };
    if !report.summaries.is_empty() {
        report.aggregate = Some(
            analysis::aggregate_with(
                &report.summaries,
                sweep_dir,
                &analysis::AggregateOptions {
                    figures: params.figures,
                    stale: tasks
                        .iter()
                        .filter(|t| t.state == PlanState::KeptDifferentConfig)
                        .map(|t| t.label.clone())
                        .collect(),
                    ..Default::default()
                },
            )
            .context("aggregate")?,
        );
    }
    Ok(report)
}

fn write_record(tasks: &[Task], outcomes: &[RunOutcome], sweep_dir: &Path) -> Result<()> {
    let rec = SweepRecord {
        schema: 1,
        runs: tasks
            .iter()
            .zip(outcomes)
            .map(|(t, o)| SweepRecordRun {
                label: t.label.clone(),
                outcome: o.clone(),
            })
            .collect(),
    };
    let p = sweep_dir.join("sweep.json");
    let text = serde_json::to_string_pretty(&rec).context("sweep.json")? + "\n";
    atomic_write(&p, text.as_bytes()).with_context(|| format!("cannot write {}", p.display()))
}

/// The next run whose bed is ready (marked running), or None when nothing
/// is left to start (or the sweep is stopped). Runs whose bed's run failed
/// are marked failed on the way.
fn next_task(tasks: &[Task], shared: &Shared, stop: &AtomicBool) -> Option<usize> {
    let mut g = shared.lock();
    loop {
        if stop.load(Ordering::Relaxed) {
            return None;
        }
        let mut any_pending = false;
        for i in 0..tasks.len() {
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
                    g.0[i] = TaskState::Running;
                    return Some(i);
                }
            }
        }
        if !any_pending {
            return None;
        }
        g = shared
            .cv
            .wait_timeout(g, Duration::from_millis(500))
            .unwrap_or_else(|e| e.into_inner())
            .0;
    }
}

/// Take runs off the queue (each when its bed is ready), run and analyse them.
fn worker(
    pool: &rayon::ThreadPool,
    tasks: &[Task],
    outcomes: &[RunOutcome],
    shared: &Shared,
    opts: &ScheduleOptions,
    obs: &dyn SweepObserver,
) {
    while let Some(i) = next_task(tasks, shared, &opts.stop) {
        let t = &tasks[i];
        let result = pool.install(|| run_one(t, i, &outcomes[i], Some(shared), opts, obs));
        let mut g = shared.lock();
        match result {
            Ok(s) => {
                if t.dir.join("bed.csv").is_file() {
                    g.1[i] = true;
                }
                g.0[i] = TaskState::Done(Box::new(s));
            }
            Err(e) if matches!(e.downcast_ref::<RunError>(), Some(RunError::Interrupted)) => {
                obs.run_interrupted(i, t);
                g.0[i] = TaskState::Failed("interrupted".into());
            }
            Err(e) => {
                let msg = format!("{e:#}");
                obs.run_failed(i, t, &msg);
                g.0[i] = TaskState::Failed(msg);
            }
        }
        shared.cv.notify_all();
    }
}

/// The options of a run of the sweep.
fn run_options(t: &Task, opts: &ScheduleOptions, stop_after_bed: bool) -> RunOptions {
    RunOptions {
        force: true,
        threads: opts.threads_per_run.max(1),
        command: format!("{} [run {}]", opts.command, t.label),
        stop: Some(opts.stop.clone()),
        scale_note: t.scale_note.clone(),
        stop_after_bed,
    }
}

/// Run (or resume) one run unless it is kept, then analyse it.
fn run_one(
    t: &Task,
    idx: usize,
    outcome: &RunOutcome,
    shared: Option<&Shared>,
    opts: &ScheduleOptions,
    obs: &dyn SweepObserver,
) -> Result<Summary> {
    let t0 = Instant::now();
    obs.run_started(idx, t, outcome, opts.threads_per_run.max(1));
    if !t.finished {
        let ropts = run_options(t, opts, false);
        let mut robs = RunObs {
            shared,
            idx,
            task: t,
            obs,
        };
        let r = if t.resumable {
            run::resume(&t.dir, &ropts, &mut robs)?
        } else {
            run::run(&t.cfg, &t.dir, &ropts, &mut robs)?
        };
        obs.run_finished(idx, t, &r);
    }
    if t.finished {
        if let Some(s) = analysis::stored_summary(&t.dir, &opts.params) {
            obs.run_note(
                idx,
                t,
                "its snapshots are not here (a collected copy): its analysis, made with the same options, is kept",
            );
            obs.run_analysed(idx, t, &s, t0.elapsed().as_secs_f64());
            return Ok(s);
        }
    }
    let s = analysis::analyze_run(&t.dir, &opts.params)
        .with_context(|| format!("analysis of {}", t.dir.display()))?;
    obs.run_analysed(idx, t, &s, t0.elapsed().as_secs_f64());
    Ok(s)
}

/// Run (or resume) run `idx` of `tasks` alone, as one worker of
/// [`run_sweep`] would, and analyse it; a kept run is only analysed. Its
/// bed must be ready ([`Task::bed_ready`] of the run it starts from): the
/// entry point of one task of a sweep on a cluster. Errors: as the run's
/// (an interrupted run: [`RunError::Interrupted`], checkpoint written).
pub fn run_task(
    tasks: &[Task],
    idx: usize,
    opts: &ScheduleOptions,
    obs: &dyn SweepObserver,
) -> Result<Summary> {
    let t = &tasks[idx];
    if let Some(o) = t.bed_from.filter(|_| !t.finished) {
        if !tasks[o].bed_ready() {
            anyhow::bail!(
                "run {} starts from the bed of run {}, which is not saved yet ({} has no final bed.csv): the settle stage has not run or failed",
                t.label,
                tasks[o].label,
                tasks[o].dir.display()
            );
        }
    }
    run_one(t, idx, &planned_outcome(t), None, opts, obs)
}

/// Settle the beds other runs start from: each run of `tasks` that shares
/// its bed and has none ready yet runs (or resumes) until its bed is saved
/// and stops there, at the checkpoint at the start of its flow; its own
/// task later continues it bit for bit. Returns the labels settled.
/// Errors: the first run that fails (or the stop flag).
pub fn settle_beds(
    tasks: &[Task],
    opts: &ScheduleOptions,
    obs: &dyn SweepObserver,
) -> Result<Vec<String>> {
    let mut settled = Vec::new();
    for (i, t) in tasks.iter().enumerate() {
        if t.finished || t.bed_ready() || !t.shares_bed(i, tasks) {
            continue;
        }
        obs.run_started(i, t, &planned_outcome(t), opts.threads_per_run.max(1));
        let ropts = run_options(t, opts, true);
        let mut robs = RunObs {
            shared: None,
            idx: i,
            task: t,
            obs,
        };
        let r = if t.resumable {
            run::resume(&t.dir, &ropts, &mut robs)
        } else {
            run::run(&t.cfg, &t.dir, &ropts, &mut robs)
        };
        let saved = t.dir.join("bed.csv").is_file() && !opts.stop.load(Ordering::Relaxed);
        match r {
            Err(RunError::Interrupted) if saved => settled.push(t.label.clone()),
            // settled in an earlier session: the flow start was passed
            Ok(_) => settled.push(t.label.clone()),
            Err(e) => {
                let e = anyhow::Error::from(e).context(format!(
                    "settling the bed of run {} in {}",
                    t.label,
                    t.dir.display()
                ));
                obs.run_failed(i, t, &format!("{e:#}"));
                return Err(e);
            }
        }
    }
    Ok(settled)
}

/// Why an unfinished run has no result, from its manifest: the outcome to
/// record for it when the sweep's runs ran elsewhere (as jobs).
pub fn unfinished_outcome(t: &Task) -> RunOutcome {
    use crate::io::rundir::{run_status, Manifest, Status};
    match run_status(&t.dir) {
        Ok(Some(Status::Interrupted)) => RunOutcome::NotRun(format!(
            "not run to its end: interrupted (time limit, signal or a stopped settle stage); checkpoint in {}; submit the sweep again to continue it",
            t.dir.display()
        )),
        Ok(Some(Status::Failed)) => RunOutcome::Failed(
            Manifest::load(&t.dir)
                .ok()
                .and_then(|m| m.reason)
                .unwrap_or_else(|| "failed (see its job's log)".into()),
        ),
        Ok(Some(Status::Running)) => RunOutcome::NotRun(format!(
            "not run to its end: {} still says `running` (its job is running, or was killed without a checkpoint, e.g. a lost node); submit the sweep again to continue it",
            t.dir.join("manifest.json").display()
        )),
        Ok(_) => RunOutcome::NotRun(
            "not run: its job did not run (the settle stage failed, or the job was cancelled)".into(),
        ),
        Err(e) => RunOutcome::Failed(format!("{e:#}")),
    }
}

/// The aggregate stage of a sweep whose runs ran elsewhere: analyse every
/// finished run (as the local sweep analyses a kept one), record the others
/// with [`unfinished_outcome`], and [`conclude`]. `planned`: the outcome
/// each finished run was submitted for, by label (`started`, `resumed`...;
/// default `kept`). Runs nothing.
pub fn aggregate_only(
    spec: &SweepSpec,
    tasks: &[Task],
    sweep_dir: &Path,
    opts: &ScheduleOptions,
    planned: &std::collections::BTreeMap<String, RunOutcome>,
    obs: &dyn SweepObserver,
) -> Result<SweepReport> {
    write_spec(spec, sweep_dir)?;
    let mut outcomes = Vec::with_capacity(tasks.len());
    let mut summaries = Vec::new();
    for (i, t) in tasks.iter().enumerate() {
        if !t.finished {
            outcomes.push(unfinished_outcome(t));
            continue;
        }
        match run_one(t, i, &RunOutcome::Kept, None, opts, obs) {
            Ok(s) => {
                summaries.push((t.label.clone(), s));
                outcomes.push(planned.get(&t.label).cloned().unwrap_or(RunOutcome::Kept));
            }
            Err(e) => {
                let msg = format!("{e:#}");
                obs.run_failed(i, t, &msg);
                outcomes.push(RunOutcome::Failed(msg));
            }
        }
    }
    conclude(tasks, outcomes, summaries, sweep_dir, &opts.params, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_record_format() {
        let rec = SweepRecord {
            schema: 1,
            runs: vec![
                SweepRecordRun {
                    label: "hi".into(),
                    outcome: RunOutcome::Kept,
                },
                SweepRecordRun {
                    label: "lo".into(),
                    outcome: RunOutcome::Failed("blow-up".into()),
                },
            ],
        };
        let t = serde_json::to_string(&rec).unwrap();
        assert_eq!(
            t,
            r#"{"schema":1,"runs":[{"label":"hi","outcome":"kept"},{"label":"lo","outcome":"failed","reason":"blow-up"}]}"#
        );
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("sweep.json"), &t).unwrap();
        assert_eq!(SweepRecord::load(d.path()).unwrap(), rec);
        let e = SweepRecord::load(&d.path().join("none")).unwrap_err();
        assert!(format!("{e:#}").contains("sweep.json"), "{e:#}");
    }
}
