//! A sweep on a SLURM cluster (docs/cluster.md): the `[slurm]` table of a
//! sweep file ([`SlurmSpec`]), the job scripts written into
//! `SWEEP_DIR/slurm/` and their submission with `sbatch`, in three stages:
//!
//! 1. `settle.sh`: one job that settles every shared bed
//!    ([`crate::sweep::schedule::settle_beds`]);
//! 2. `run.sh`: a job array, one task per unfinished run (the index is the
//!    run's place in the plan), after the settle job succeeded
//!    (`afterok`, `--kill-on-invalid-dep=yes`), at most `throttle` at a time
//!    ([`crate::sweep::schedule::run_task`]);
//! 3. `aggregate.sh`: after every task ended, however (`afterany`), the
//!    tables and figures ([`crate::sweep::schedule::aggregate_only`]).
//!
//! Each script `exec`s `bedload sweep ... --stage settle|run|aggregate`,
//! which plans the sweep again (so a resubmission runs only what is
//! missing) and asks for `SIGTERM` `signal_lead` seconds before the time
//! limit, on which the run writes a checkpoint and stops. Writes files and
//! runs `sbatch`; prints nothing.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use crate::io::output::atomic_write;
use crate::sweep::plan::Task;
use crate::sweep::schedule::{planned_outcome, RunOutcome};

/// The `[slurm]` table of a sweep file; every key is optional, and the
/// command line's options win over it.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlurmSpec {
    /// `--partition` of every job.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub partition: Option<String>,
    /// `--account` of every job.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub account: Option<String>,
    /// Time limit of each run task (SLURM's `MM`, `HH:MM:SS`, `D-HH:MM`...);
    /// default: the partition's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<String>,
    /// Time limit of the settle job [default: `time`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settle_time: Option<String>,
    /// Time limit of the aggregate job [default: `time`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aggregate_time: Option<String>,
    /// CPUs of each job (`--cpus-per-task`; the runs use that many
    /// threads) [default: 1].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpus_per_task: Option<u32>,
    /// Array tasks running at the same time (`%K`) [default: no limit].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub throttle: Option<u32>,
    /// Seconds before the time limit at which a job gets SIGTERM and
    /// checkpoints (`--signal=B:TERM@S`) [default: from the largest run's
    /// expected wall time per output frame, at least 120].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub signal_lead: Option<u32>,
    /// `--mem` of every job (e.g. `4G`) [default: the partition's].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mem: Option<String>,
    /// Further `sbatch` options for every job, e.g. `["--qos=long"]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sbatch: Vec<String>,
}

/// Seconds of a SLURM time limit: `M`, `M:S`, `H:M:S`, `D-H`, `D-H:M`,
/// `D-H:M:S` (None if malformed).
pub fn time_seconds(t: &str) -> Option<u64> {
    let t = t.trim();
    let num = |s: &str| -> Option<u64> {
        (!s.is_empty() && s.chars().all(|c| c.is_ascii_digit()))
            .then(|| s.parse().ok())
            .flatten()
    };
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(num(d)?), r),
        None => (None, t),
    };
    let f: Vec<u64> = rest.split(':').map(num).collect::<Option<_>>()?;
    let s = match (days, f.as_slice()) {
        (None, [m]) => m * 60,
        (None, [m, s]) => m * 60 + s,
        (None, [h, m, s]) => h * 3600 + m * 60 + s,
        (Some(d), [h]) => d * 86400 + h * 3600,
        (Some(d), [h, m]) => d * 86400 + h * 3600 + m * 60,
        (Some(d), [h, m, s]) => d * 86400 + h * 3600 + m * 60 + s,
        _ => return None,
    };
    Some(s)
}

impl SlurmSpec {
    /// `over`'s keys where set, else ours.
    pub fn merged(&self, over: &SlurmSpec) -> SlurmSpec {
        fn pick<T: Clone>(a: &Option<T>, b: &Option<T>) -> Option<T> {
            b.clone().or_else(|| a.clone())
        }
        SlurmSpec {
            partition: pick(&self.partition, &over.partition),
            account: pick(&self.account, &over.account),
            time: pick(&self.time, &over.time),
            settle_time: pick(&self.settle_time, &over.settle_time),
            aggregate_time: pick(&self.aggregate_time, &over.aggregate_time),
            cpus_per_task: pick(&self.cpus_per_task, &over.cpus_per_task),
            throttle: pick(&self.throttle, &over.throttle),
            signal_lead: pick(&self.signal_lead, &over.signal_lead),
            mem: pick(&self.mem, &over.mem),
            sbatch: self.sbatch.iter().chain(&over.sbatch).cloned().collect(),
        }
    }

    /// Check every key; errors name it (`slurm.KEY`) and the allowed values.
    pub fn validate(&self) -> Result<()> {
        for (k, v) in [
            ("partition", &self.partition),
            ("account", &self.account),
            ("mem", &self.mem),
        ] {
            if let Some(v) = v {
                if v.is_empty() || !v.chars().all(|c| c.is_ascii_graphic() && c != '\'') {
                    bail!("slurm.{k} = {v:?} must be a non-empty word (no spaces or quotes)");
                }
            }
        }
        for (k, v) in [
            ("time", &self.time),
            ("settle_time", &self.settle_time),
            ("aggregate_time", &self.aggregate_time),
        ] {
            if let Some(v) = v {
                match time_seconds(v) {
                    Some(s) if s > 0 => {}
                    _ => bail!(
                        "slurm.{k} = {v:?} must be a SLURM time limit: MINUTES, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS, not zero"
                    ),
                }
            }
        }
        for (k, v) in [
            ("cpus_per_task", self.cpus_per_task),
            ("throttle", self.throttle),
            ("signal_lead", self.signal_lead),
        ] {
            if v == Some(0) {
                bail!("slurm.{k} must be >= 1");
            }
        }
        if let (Some(lead), Some(t)) = (self.signal_lead, &self.time) {
            let s = time_seconds(t).unwrap_or(0);
            if u64::from(lead) >= s {
                bail!(
                    "slurm.signal_lead = {lead} s must be shorter than the time limit slurm.time = {t} ({s} s)"
                );
            }
        }
        for o in &self.sbatch {
            if !o.starts_with("--") || o.contains('\n') {
                bail!("slurm.sbatch entry {o:?} must be one long option, e.g. \"--qos=long\"");
            }
        }
        Ok(())
    }
}

/// What the stages of a submission do, from the plan.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Stages {
    /// Labels of the runs whose bed the settle job makes (empty: no settle
    /// job; the runs' beds are ready or their own).
    pub settle: Vec<String>,
    /// Plan indices of the unfinished runs: the array's indices.
    pub runs: Vec<usize>,
}

impl Stages {
    /// The stages of `tasks` (a fresh plan).
    pub fn of(tasks: &[Task]) -> Stages {
        Stages {
            settle: tasks
                .iter()
                .enumerate()
                .filter(|(i, t)| !t.finished && !t.bed_ready() && t.shares_bed(*i, tasks))
                .map(|(_, t)| t.label.clone())
                .collect(),
            runs: tasks
                .iter()
                .enumerate()
                .filter(|(_, t)| !t.finished)
                .map(|(i, _)| i)
                .collect(),
        }
    }
}

/// A word for a shell script: as is when safe, else single-quoted.
pub fn sh_quote(s: &str) -> String {
    let safe = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@%".contains(c));
    if safe {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// The job scripts of a submission, in `SWEEP_DIR/slurm/`.
#[derive(Debug, Clone)]
pub struct Scripts {
    /// `SWEEP_DIR/slurm`.
    pub dir: PathBuf,
    /// `settle.sh` (None: no settle job).
    pub settle: Option<PathBuf>,
    /// `run.sh` (None: every run is finished).
    pub run: Option<PathBuf>,
    /// `aggregate.sh`.
    pub aggregate: PathBuf,
    /// `submit.sh`: the three `sbatch` calls, to resubmit by hand.
    pub submit: PathBuf,
}

/// How the job scripts call bedload: the program and the arguments of
/// `bedload sweep` that select and plan the sweep (the sweep file or
/// preset, `--out`, `--set`, `--scale-run`, the analysis options), to which
/// each script adds `--stage ...`.
#[derive(Debug, Clone)]
pub struct StageCommand {
    pub program: PathBuf,
    pub args: Vec<String>,
    /// Working directory of the jobs (`--chdir`).
    pub cwd: PathBuf,
}

impl StageCommand {
    fn line(&self, stage: &[&str]) -> String {
        std::iter::once(self.program.display().to_string())
            .chain(self.args.iter().cloned())
            .chain(stage.iter().map(|s| s.to_string()))
            .map(|w| {
                if w == "\"$SLURM_ARRAY_TASK_ID\"" {
                    w
                } else {
                    sh_quote(&w)
                }
            })
            .collect::<Vec<_>>()
            .join(" ")
    }
}

fn header(name: &str, stage: &str, what: &str, s: &SlurmSpec, time: &Option<String>) -> String {
    let mut h = format!("#!/bin/bash\n# bedload sweep `{name}`, {what}\n");
    h += "# Written by `bedload sweep --slurm` (docs/cluster.md); submit it again by hand with\n";
    h += "# sbatch, or run SWEEP_DIR/slurm/submit.sh: the stage plans the sweep again and does\n";
    h += "# only what is missing.\n";
    h += &format!("#SBATCH --job-name=bedload-{name}-{stage}\n");
    h += &format!("#SBATCH --cpus-per-task={}\n", s.cpus_per_task.unwrap_or(1));
    for (k, v) in [
        ("partition", &s.partition),
        ("account", &s.account),
        ("time", time),
        ("mem", &s.mem),
    ] {
        if let Some(v) = v {
            h += &format!("#SBATCH --{k}={v}\n");
        }
    }
    for o in &s.sbatch {
        h += &format!("#SBATCH {o}\n");
    }
    h
}

/// Write the job scripts for `stages` into `sweep_dir/slurm/` (and the
/// `logs/` folder the jobs write to). `lead`: seconds of `--signal`.
pub fn write_scripts(
    name: &str,
    sweep_dir: &Path,
    slurm: &SlurmSpec,
    lead: u32,
    cmd: &StageCommand,
    stages: &Stages,
    tasks: &[Task],
) -> Result<Scripts> {
    let dir = sweep_dir.join("slurm");
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("cannot create {}", logs.display()))?;
    let common = |log: &str| {
        format!(
            "#SBATCH --output={}\n#SBATCH --open-mode=append\n#SBATCH --chdir={}\n#SBATCH --kill-on-invalid-dep=yes\n",
            logs.join(log).display(),
            cmd.cwd.display()
        )
    };
    let signal = format!("#SBATCH --signal=B:TERM@{lead}\n#SBATCH --requeue\n");
    let write = |file: &str, text: String| -> Result<PathBuf> {
        let p = dir.join(file);
        atomic_write(&p, text.as_bytes())
            .with_context(|| format!("cannot write {}", p.display()))?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755));
        }
        Ok(p)
    };
    let settle_time = slurm.settle_time.clone().or(slurm.time.clone());
    let settle = if stages.settle.is_empty() {
        None
    } else {
        let text = header(
            name,
            "settle",
            &format!(
                "stage 1 of 3: settle the shared bed(s) of run(s) {}",
                stages.settle.join(", ")
            ),
            slurm,
            &settle_time,
        ) + &common("settle-%j.out")
            + &signal
            + &format!("exec {}\n", cmd.line(&["--stage", "settle"]));
        Some(write("settle.sh", text)?)
    };
    let run = if stages.runs.is_empty() {
        None
    } else {
        let array = stages
            .runs
            .iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(",");
        let throttle = slurm.throttle.map(|k| format!("%{k}")).unwrap_or_default();
        let mut text = header(
            name,
            "run",
            "stage 2 of 3: one array task per run (the index is the run's place in the sweep)",
            slurm,
            &slurm.time,
        ) + &common("run-%A_%a.out")
            + &signal
            + &format!("#SBATCH --array={array}{throttle}\n");
        text += "# index -> run:";
        for i in &stages.runs {
            text += &format!(" {i}={}", tasks[*i].label);
        }
        text += "\n";
        text += &format!(
            "exec {}\n",
            cmd.line(&["--stage", "run", "--index", "\"$SLURM_ARRAY_TASK_ID\""])
        );
        Some(write("run.sh", text)?)
    };
    let agg_time = slurm.aggregate_time.clone().or(slurm.time.clone());
    let aggregate = write(
        "aggregate.sh",
        header(
            name,
            "aggregate",
            "stage 3 of 3: Table 3, Table 4 and the figures of the finished runs",
            slurm,
            &agg_time,
        ) + &common("aggregate-%j.out")
            + &format!("exec {}\n", cmd.line(&["--stage", "aggregate"])),
    )?;
    let mut sub = String::from(
        "#!/bin/bash\n# Submit the sweep's stages as `bedload sweep --slurm` did (docs/cluster.md).\nset -euo pipefail\ncd \"$(dirname \"$0\")\"\n",
    );
    let has = (settle.is_some(), run.is_some());
    for (stage, file) in [
        (Stage::Settle, has.0.then_some("settle.sh")),
        (Stage::Run, has.1.then_some("run.sh")),
        (Stage::Aggregate, Some("aggregate.sh")),
    ] {
        let Some(file) = file else { continue };
        let deps = dependency(stage, has.0.then_some("$settle"), has.1.then_some("$runs"));
        let var = match stage {
            Stage::Settle => "settle",
            Stage::Run => "runs",
            Stage::Aggregate => "aggregate",
        };
        let dep = deps
            .map(|d| format!(" --dependency={d}"))
            .unwrap_or_default();
        sub += &format!("{var}=$(sbatch --parsable{dep} {file} | cut -d';' -f1)\n");
    }
    sub += "echo \"submitted: settle ${settle:-none}, runs ${runs:-none}, aggregate $aggregate\"\n";
    let submit = write("submit.sh", sub)?;
    Ok(Scripts {
        dir,
        settle,
        run,
        aggregate,
        submit,
    })
}

/// The three stages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Settle,
    Run,
    Aggregate,
}

/// The `--dependency` of a stage, given the ids of the earlier jobs
/// submitted: the runs wait for the settle job to succeed; the aggregate
/// for the settle job to succeed and for every run task to end.
pub fn dependency(stage: Stage, settle: Option<&str>, runs: Option<&str>) -> Option<String> {
    let mut d = Vec::new();
    if matches!(stage, Stage::Run | Stage::Aggregate) {
        if let Some(s) = settle {
            d.push(format!("afterok:{s}"));
        }
    }
    if stage == Stage::Aggregate {
        if let Some(r) = runs {
            d.push(format!("afterany:{r}"));
        }
    }
    (!d.is_empty()).then(|| d.join(","))
}

/// The jobs of a submission.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Submission {
    /// Format version (1).
    pub schema: u32,
    /// Job ids (None: not submitted).
    pub settle_job: Option<String>,
    pub run_job: Option<String>,
    pub aggregate_job: Option<String>,
    /// What each run was submitted for (`started`, `resumed`, `redone`,
    /// `kept`), by label: the aggregate stage records it in `sweep.json`.
    pub planned: BTreeMap<String, RunOutcome>,
}

/// `SWEEP_DIR/slurm/submission.json`.
pub fn submission_path(sweep_dir: &Path) -> PathBuf {
    sweep_dir.join("slurm").join("submission.json")
}

impl Submission {
    /// The planned outcome of every run of `tasks`, no jobs yet.
    pub fn planned(tasks: &[Task]) -> Submission {
        Submission {
            schema: 1,
            settle_job: None,
            run_job: None,
            aggregate_job: None,
            planned: tasks
                .iter()
                .map(|t| (t.label.clone(), planned_outcome(t)))
                .collect(),
        }
    }

    /// Write it (atomically).
    pub fn write(&self, sweep_dir: &Path) -> Result<()> {
        let p = submission_path(sweep_dir);
        let t = serde_json::to_string_pretty(self)? + "\n";
        atomic_write(&p, t.as_bytes()).with_context(|| format!("cannot write {}", p.display()))
    }

    /// Read it; None when absent or unreadable.
    pub fn load(sweep_dir: &Path) -> Option<Submission> {
        let t = std::fs::read_to_string(submission_path(sweep_dir)).ok()?;
        serde_json::from_str(&t).ok()
    }
}

/// `sbatch --parsable [--dependency=D] SCRIPT`: the job id.
pub fn sbatch(script: &Path, dependency: Option<&str>) -> Result<String> {
    let mut c = std::process::Command::new("sbatch");
    c.arg("--parsable");
    if let Some(d) = dependency {
        c.arg(format!("--dependency={d}"));
    }
    c.arg(script);
    let out = c.output().map_err(|e| {
        anyhow::anyhow!(
            "cannot run `sbatch` ({e}): --slurm needs SLURM's client commands on the PATH (run it on the cluster's login node)"
        )
    })?;
    if !out.status.success() {
        bail!(
            "sbatch {} failed: {}",
            script.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let id = String::from_utf8_lossy(&out.stdout);
    let id = id.trim().split(';').next().unwrap_or("").trim().to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        bail!("sbatch {} printed no job id: {id:?}", script.display());
    }
    Ok(id)
}

/// Submit the scripts' stages in order, each depending on the earlier
/// ones; record the job ids in `submission.json` (`sub` holds the plan).
/// On a failed `sbatch`, the jobs already submitted are cancelled.
pub fn submit(scripts: &Scripts, sweep_dir: &Path, mut sub: Submission) -> Result<Submission> {
    sub.write(sweep_dir)?;
    let mut submitted: Vec<String> = Vec::new();
    let mut step = |script: &Path, dep: Option<String>| -> Result<String> {
        match sbatch(script, dep.as_deref()) {
            Ok(id) => {
                submitted.push(id.clone());
                Ok(id)
            }
            Err(e) => {
                if !submitted.is_empty() {
                    let _ = std::process::Command::new("scancel")
                        .args(&submitted)
                        .status();
                    return Err(e.context(format!(
                        "the jobs submitted before ({}) are cancelled",
                        submitted.join(", ")
                    )));
                }
                Err(e)
            }
        }
    };
    if let Some(s) = &scripts.settle {
        sub.settle_job = Some(step(s, None)?);
    }
    if let Some(r) = &scripts.run {
        sub.run_job = Some(step(
            r,
            dependency(Stage::Run, sub.settle_job.as_deref(), None),
        )?);
    }
    sub.aggregate_job = Some(step(
        &scripts.aggregate,
        dependency(
            Stage::Aggregate,
            sub.settle_job.as_deref(),
            sub.run_job.as_deref(),
        ),
    )?);
    sub.write(sweep_dir)?;
    Ok(sub)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_limits_in_slurm_formats() {
        assert_eq!(time_seconds("30"), Some(1800));
        assert_eq!(time_seconds("30:15"), Some(1815));
        assert_eq!(time_seconds("2:00:00"), Some(7200));
        assert_eq!(time_seconds("1-0"), Some(86400));
        assert_eq!(time_seconds("1-2:30"), Some(86400 + 9000));
        assert_eq!(time_seconds("1-00:00:10"), Some(86410));
        for bad in ["", "1:2:3:4", "a", "1-", "-1", "1h"] {
            assert_eq!(time_seconds(bad), None, "{bad}");
        }
    }

    #[test]
    fn keys_are_checked_and_named() {
        let ok = SlurmSpec {
            time: Some("1:00:00".into()),
            signal_lead: Some(300),
            ..Default::default()
        };
        ok.validate().unwrap();
        let e = SlurmSpec {
            time: Some("10".into()),
            signal_lead: Some(600),
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("slurm.signal_lead"), "{e}");
        let e = SlurmSpec {
            time: Some("1h".into()),
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("slurm.time"), "{e}");
        let e = SlurmSpec {
            throttle: Some(0),
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("slurm.throttle"), "{e}");
        let e = SlurmSpec {
            partition: Some("a b".into()),
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("slurm.partition"), "{e}");
    }

    #[test]
    fn the_command_line_wins_over_the_table() {
        let file = SlurmSpec {
            partition: Some("long".into()),
            throttle: Some(4),
            sbatch: vec!["--qos=a".into()],
            ..Default::default()
        };
        let cli = SlurmSpec {
            partition: Some("short".into()),
            sbatch: vec!["--nice=5".into()],
            ..Default::default()
        };
        let m = file.merged(&cli);
        assert_eq!(m.partition.as_deref(), Some("short"));
        assert_eq!(m.throttle, Some(4));
        assert_eq!(m.sbatch, ["--qos=a", "--nice=5"]);
    }

    #[test]
    fn dependencies_chain_the_stages() {
        assert_eq!(dependency(Stage::Settle, None, None), None);
        assert_eq!(
            dependency(Stage::Run, Some("7"), None).as_deref(),
            Some("afterok:7")
        );
        assert_eq!(
            dependency(Stage::Aggregate, Some("7"), Some("8")).as_deref(),
            Some("afterok:7,afterany:8")
        );
        // a resubmission with the beds ready: no settle job
        assert_eq!(
            dependency(Stage::Aggregate, None, Some("8")).as_deref(),
            Some("afterany:8")
        );
        assert_eq!(dependency(Stage::Run, None, None), None);
    }

    #[test]
    fn shell_words() {
        assert_eq!(sh_quote("/a/b-c.toml"), "/a/b-c.toml");
        assert_eq!(sh_quote("flow.tau_star=0.1"), "flow.tau_star=0.1");
        assert_eq!(sh_quote("a b"), "'a b'");
        assert_eq!(sh_quote("it's"), r"'it'\''s'");
        assert_eq!(sh_quote("x=\"f4\""), "'x=\"f4\"'");
        assert_eq!(sh_quote(""), "''");
    }
}
