//! The run lock, `run.lock`: which process writes a run directory, so that
//! two processes never write one directory at the same time, and a lock
//! left behind by a crash, a killed job or a lost node does not block the
//! run forever.
//!
//! The lock records the host, the process id, the SLURM job id (when the
//! writer is a SLURM job) and the start time, as JSON; the writer rewrites
//! it every [`HEARTBEAT`] (a heartbeat thread), so its modification time
//! tells how long ago its writer was last alive. A bare process id (the
//! format before the host was recorded) reads as a lock of this host.
//!
//! The rule ([`judge`]), for a lock found in a directory:
//! 1. written by this process: ours (free);
//! 2. same host: live if the process id exists (`/proc/PID`), else stale;
//! 3. other host, same SLURM job id as ours: stale (SLURM runs one
//!    instance of a job at a time: this is its restart, after a requeue or
//!    a node loss);
//! 4. other host with a SLURM job id: `squeue -j ID` answers: live while
//!    the job is running (or completing, suspended...), stale once it is
//!    pending, requeued, finished or unknown to SLURM;
//! 5. other host, no job id or no answer from `squeue`: live until the
//!    lock's heartbeat is older than [`STALE_AFTER`], stale after.
//!
//! A stale lock is taken over (with a note saying whose it was); a live one
//! refuses the run with a message naming the host, process and job.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::io::output::{atomic_write, now_rfc3339};

/// Name of the lock file in a run directory.
pub const LOCK_FILE: &str = "run.lock";

/// How often the writer rewrites its lock.
pub const HEARTBEAT: Duration = Duration::from_secs(60);

/// Age of the heartbeat after which a lock of another host whose job SLURM
/// cannot vouch for is stale (10 heartbeats).
pub const STALE_AFTER: Duration = Duration::from_secs(600);

/// What `run.lock` holds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LockInfo {
    /// Process id of the writer.
    pub pid: u32,
    /// Host name of the writer (`/proc/sys/kernel/hostname`).
    pub host: String,
    /// `SLURM_JOB_ID` of the writer, when it is a SLURM job.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slurm_job_id: Option<String>,
    /// When the writer took the lock, RFC 3339 (UTC).
    #[serde(default)]
    pub started: String,
}

impl LockInfo {
    /// This process.
    pub fn me() -> LockInfo {
        LockInfo {
            pid: std::process::id(),
            host: host_name(),
            slurm_job_id: std::env::var("SLURM_JOB_ID")
                .ok()
                .filter(|s| !s.trim().is_empty()),
            started: now_rfc3339(),
        }
    }

    /// Parse a lock file's text: JSON, or a bare process id (of `this_host`).
    pub fn parse(text: &str, this_host: &str) -> Option<LockInfo> {
        if let Ok(pid) = text.trim().parse::<u32>() {
            return Some(LockInfo {
                pid,
                host: this_host.to_string(),
                slurm_job_id: None,
                started: String::new(),
            });
        }
        serde_json::from_str(text).ok()
    }

    fn describe(&self) -> String {
        let mut s = format!("process {} on host {}", self.pid, self.host);
        if let Some(j) = &self.slurm_job_id {
            s += &format!(" (SLURM job {j})");
        }
        s
    }
}

/// This machine's host name (empty if unknown).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_default()
}

/// What SLURM says of a job.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobState {
    /// Its processes may be running (RUNNING, COMPLETING, SUSPENDED, ...).
    Active,
    /// None of its processes run: pending, requeued, ended or unknown.
    Inactive,
    /// No answer (no `squeue`, or it failed).
    Unknown,
}

/// `squeue -h -j ID -o %T`: the job's state.
pub fn squeue_state(job: &str) -> JobState {
    let out = match std::process::Command::new("squeue")
        .args(["-h", "-j", job, "-o", "%T"])
        .stdin(std::process::Stdio::null())
        .output()
    {
        Ok(o) => o,
        Err(_) => return JobState::Unknown,
    };
    let text = String::from_utf8_lossy(&out.stdout);
    let err = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        // a job SLURM has forgotten
        return if err.contains("Invalid job id") {
            JobState::Inactive
        } else {
            JobState::Unknown
        };
    }
    let states: Vec<&str> = text.split_whitespace().collect();
    if states.is_empty() {
        return JobState::Inactive;
    }
    // the states in which a job's processes may run; every other one
    // (PENDING, REQUEUED, COMPLETED, FAILED, CANCELLED, TIMEOUT, NODE_FAIL,
    // PREEMPTED, ...) means they do not
    let active = [
        "RUNNING",
        "COMPLETING",
        "CONFIGURING",
        "SUSPENDED",
        "STOPPED",
        "SIGNALING",
        "STAGE_OUT",
        "RESIZING",
    ];
    if states.iter().any(|s| active.contains(s)) {
        JobState::Active
    } else {
        JobState::Inactive
    }
}

/// The verdict on a lock found in a run directory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// No lock, or our own.
    Free,
    /// Left by a writer that is gone: taken over; the words say whose.
    Stale(String),
    /// Held by a live writer: the words say whose and why.
    Live(String),
}

/// The rule of the module docs. `age`: time since the lock was last
/// written (None: unknown); `pid_alive` and `job_state` answer for this
/// host's processes and SLURM's jobs.
pub fn judge(
    lock: &LockInfo,
    me: &LockInfo,
    age: Option<Duration>,
    pid_alive: &dyn Fn(u32) -> bool,
    job_state: &dyn Fn(&str) -> JobState,
) -> Verdict {
    let who = lock.describe();
    if lock.host == me.host {
        if lock.pid == me.pid {
            return Verdict::Free;
        }
        return if pid_alive(lock.pid) {
            Verdict::Live(format!("{who} is running on this host"))
        } else {
            Verdict::Stale(format!("{who} no longer exists"))
        };
    }
    if let Some(job) = &lock.slurm_job_id {
        if me.slurm_job_id.as_deref() == Some(job.as_str()) {
            return Verdict::Stale(format!(
                "{who} was an earlier start of this SLURM job (requeued or restarted)"
            ));
        }
        match job_state(job) {
            JobState::Active => {
                return Verdict::Live(format!("{who}: SLURM says the job is still running"))
            }
            JobState::Inactive => {
                return Verdict::Stale(format!("{who}: SLURM says the job no longer runs"))
            }
            JobState::Unknown => {}
        }
    }
    match age {
        Some(a) if a > STALE_AFTER => Verdict::Stale(format!(
            "{who} last wrote its lock {} s ago (stale after {} s)",
            a.as_secs(),
            STALE_AFTER.as_secs()
        )),
        _ => Verdict::Live(format!(
            "{who} wrote its lock {} ago; it is taken as live until its heartbeat is {} s old",
            age.map_or("an unknown time".into(), |a| format!("{} s", a.as_secs())),
            STALE_AFTER.as_secs()
        )),
    }
}

/// The verdict on `dir/run.lock` for this process.
pub fn check(dir: &Path) -> Verdict {
    let p = dir.join(LOCK_FILE);
    let Ok(text) = std::fs::read_to_string(&p) else {
        return Verdict::Free;
    };
    let me = LockInfo::me();
    let Some(lock) = LockInfo::parse(&text, &me.host) else {
        return Verdict::Stale(format!("{} is not a lock file bedload wrote", p.display()));
    };
    let age = std::fs::metadata(&p)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok());
    judge(&lock, &me, age, &pid_alive, &squeue_state)
}

/// True when the process `pid` exists on this host (Linux `/proc`).
fn pid_alive(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

/// The lock this process holds on a run directory: written on
/// [`RunLock::acquire`], rewritten every [`HEARTBEAT`], removed on drop.
pub struct RunLock {
    path: PathBuf,
    stop: Option<mpsc::Sender<()>>,
    beat: Option<JoinHandle<()>>,
}

impl RunLock {
    /// Write `dir/run.lock` for this process and start its heartbeat. Call
    /// after [`check`] found the directory free (or took over a stale lock).
    pub fn acquire(dir: &Path) -> std::io::Result<RunLock> {
        let path = dir.join(LOCK_FILE);
        let text = serde_json::to_string(&LockInfo::me()).map_err(std::io::Error::other)? + "\n";
        atomic_write(&path, text.as_bytes())?;
        let (tx, rx) = mpsc::channel::<()>();
        let p = path.clone();
        let beat = std::thread::Builder::new()
            .name("run-lock-heartbeat".into())
            .spawn(move || {
                while let Err(mpsc::RecvTimeoutError::Timeout) = rx.recv_timeout(HEARTBEAT) {
                    if let Err(e) = atomic_write(&p, text.as_bytes()) {
                        tracing::warn!("cannot refresh {}: {e}", p.display());
                    }
                }
            })?;
        Ok(RunLock {
            path,
            stop: Some(tx),
            beat: Some(beat),
        })
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(b) = self.beat.take() {
            let _ = b.join();
        }
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lock(host: &str, pid: u32, job: Option<&str>) -> LockInfo {
        LockInfo {
            pid,
            host: host.into(),
            slurm_job_id: job.map(String::from),
            started: String::new(),
        }
    }

    const MIN: Duration = Duration::from_secs(60);

    fn verdict(l: &LockInfo, me: &LockInfo, age: u64, alive: bool, job: JobState) -> Verdict {
        judge(l, me, Some(Duration::from_secs(age)), &|_| alive, &|_| job)
    }

    #[test]
    fn same_host_is_judged_by_the_process_id() {
        let me = lock("n1", 10, Some("7"));
        // another live process here, whatever the job or the age
        let other = lock("n1", 11, Some("7"));
        assert!(matches!(
            verdict(&other, &me, 9999, true, JobState::Inactive),
            Verdict::Live(_)
        ));
        assert!(matches!(
            verdict(&other, &me, 0, false, JobState::Active),
            Verdict::Stale(_)
        ));
        // our own lock
        assert_eq!(verdict(&me, &me, 0, true, JobState::Active), Verdict::Free);
    }

    #[test]
    fn other_host_is_judged_by_slurm_then_by_the_heartbeat() {
        let me = lock("n2", 10, Some("8"));
        let theirs = lock("n1", 10, Some("7"));
        // the pid is meaningless across hosts: `alive` is never asked
        assert!(matches!(
            verdict(&theirs, &me, 9999, true, JobState::Active),
            Verdict::Live(_)
        ));
        assert!(matches!(
            verdict(&theirs, &me, 0, true, JobState::Inactive),
            Verdict::Stale(_)
        ));
        // squeue gives no answer: the heartbeat decides
        let young = STALE_AFTER.as_secs() - MIN.as_secs();
        let old = STALE_AFTER.as_secs() + 1;
        assert!(matches!(
            verdict(&theirs, &me, young, false, JobState::Unknown),
            Verdict::Live(_)
        ));
        assert!(matches!(
            verdict(&theirs, &me, old, false, JobState::Unknown),
            Verdict::Stale(_)
        ));
        // the same job restarted on another node (requeue, node loss)
        let mine_before = lock("n1", 99, Some("8"));
        assert!(matches!(
            verdict(&mine_before, &me, 0, true, JobState::Active),
            Verdict::Stale(_)
        ));
        // no job id: the heartbeat only
        let plain = lock("n1", 10, None);
        assert!(matches!(
            verdict(&plain, &me, young, false, JobState::Inactive),
            Verdict::Live(_)
        ));
        assert!(matches!(
            verdict(&plain, &me, old, false, JobState::Active),
            Verdict::Stale(_)
        ));
    }

    #[test]
    fn lock_files_old_and_new() {
        assert_eq!(LockInfo::parse("4242\n", "h"), Some(lock("h", 4242, None)));
        let l = lock("n1", 5, Some("12_3"));
        let t = serde_json::to_string(&l).unwrap();
        assert_eq!(LockInfo::parse(&t, "other"), Some(l));
        assert_eq!(LockInfo::parse("garbage", "h"), None);
    }

    #[test]
    fn acquire_writes_and_drop_removes() {
        let d = tempfile::tempdir().unwrap();
        assert_eq!(check(d.path()), Verdict::Free);
        let g = RunLock::acquire(d.path()).unwrap();
        let text = std::fs::read_to_string(d.path().join(LOCK_FILE)).unwrap();
        let l = LockInfo::parse(&text, "").unwrap();
        assert_eq!((l.pid, l.host), (std::process::id(), host_name()));
        // our own lock does not refuse us
        assert_eq!(check(d.path()), Verdict::Free);
        drop(g);
        assert!(!d.path().join(LOCK_FILE).exists());
        // a bare pid of a process that does not exist here: stale
        std::fs::write(d.path().join(LOCK_FILE), "4294967294").unwrap();
        assert!(matches!(check(d.path()), Verdict::Stale(_)));
    }
}
