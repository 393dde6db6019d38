//! The run driver: the protocol of SPEC section 5 (fill, settle, roughen,
//! save the bed, flow) with outputs, the blow-up guard, stage timing and
//! progress reporting through an [`Observer`].

use crate::config::{Config, IntegratorKind};
use crate::engine::stage::{Stage, StageTimes};
use crate::engine::state::{Phase, State};
use crate::error::{InputError, RunError};
use crate::io::checkpoint;
use crate::io::lock::{self, RunLock};
use crate::io::output::{self, Manifest, RunPaths, Status};
use crate::io::rundir::ClassInfo;
use crate::laws::sizes;
use crate::protocol::checks::check_dt;
pub use crate::protocol::observer::{Observer, Progress, Silent};
use crate::protocol::phases::run_phases;
use crate::protocol::setup;
pub use crate::protocol::summary::RunSummary;
use crate::protocol::summary::{summarize, summary_of_finished};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Options of a run that are not physics (not in the config).
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Overwrite an existing run directory.
    pub force: bool,
    /// Threads used (recorded in the manifest).
    pub threads: usize,
    /// Command line, recorded in the manifest.
    pub command: String,
    /// Set to stop the run (Ctrl-C).
    pub stop: Option<Arc<AtomicBool>>,
    /// Recorded as the manifest's `scale_note` (a scaled-down run).
    pub scale_note: Option<String>,
    /// Stop once the bed is saved, at the checkpoint taken at the start of
    /// the flow (status `interrupted`; `resume` continues it bit for bit):
    /// the settle stage of a sweep on a cluster.
    pub stop_after_bed: bool,
}

/// What stays fixed during one session of a run (a `run` or a `resume`).
pub(crate) struct Session<'a> {
    pub(crate) cfg: &'a Config,
    pub(crate) paths: RunPaths,
    opts: &'a RunOptions,
    /// Hash of the resolved config text, recorded in every checkpoint.
    pub(crate) config_hash: u64,
    /// Wall seconds spent by earlier sessions.
    wall_before: f64,
    t_wall: Instant,
    /// Step at which this session started.
    start_step: u64,
}

impl Session<'_> {
    pub(crate) fn stop_requested(&self) -> bool {
        self.opts
            .stop
            .as_ref()
            .map(|s| s.load(Ordering::Relaxed))
            .unwrap_or(false)
    }
    /// Stop at the checkpoint at the start of the flow (the bed is saved).
    pub(crate) fn stop_after_bed(&self) -> bool {
        self.opts.stop_after_bed
    }
    pub(crate) fn wall_seconds(&self) -> f64 {
        self.wall_before + self.t_wall.elapsed().as_secs_f64()
    }
}

/// Refuse a run directory that another live process is writing (the rule:
/// [`crate::io::lock`]); a stale lock is taken over, with a note.
fn check_not_running(dir: &Path, obs: &mut dyn Observer) -> Result<(), InputError> {
    match lock::check(dir) {
        lock::Verdict::Free => Ok(()),
        lock::Verdict::Stale(why) => {
            let msg = format!(
                "taking over {}: its lock is stale ({why})",
                dir.join(lock::LOCK_FILE).display()
            );
            tracing::warn!("{msg}");
            obs.note(&msg);
            Ok(())
        }
        lock::Verdict::Live(why) => Err(InputError::Other(format!(
            "run directory {} is in use: {why} (see {}); stop that process first, or remove the lock file if it is not bedload",
            dir.display(),
            dir.join(lock::LOCK_FILE).display()
        ))),
    }
}

/// Beds from this many grains on get a note when they do not re-sort
/// (`neighbor.resort_every`): their pair data outgrow the last-level cache.
const RESORT_HINT_N: usize = 100_000;

/// Run a whole simulation into `dir`.
pub fn run(
    cfg: &Config,
    dir: &Path,
    opts: &RunOptions,
    obs: &mut dyn Observer,
) -> Result<RunSummary, RunError> {
    let paths = RunPaths::new(dir);
    if dir.join("manifest.json").exists() && !opts.force {
        return Err(InputError::Other(format!(
            "run directory {} already holds a run; choose another --out, pass --force to overwrite it, or continue it with `bedload resume {}`",
            dir.display(),
            dir.display()
        ))
        .into());
    }
    check_not_running(dir, obs)?;
    // Build the initial state before touching the directory, so that bad
    // input leaves nothing half-written.
    let (mut st, bed_source) = initial_state(cfg)?;
    let min_d = st.radius.iter().cloned().fold(f64::INFINITY, f64::min) * 2.0;
    check_dt(cfg, min_d)?;
    if let Some(msg) = crate::protocol::preflight::dt_note(cfg, min_d) {
        tracing::info!("{msg}");
        obs.note(&msg);
    }
    if st.len() >= RESORT_HINT_N && cfg.neighbor.resort_every == 0 && cfg.time.duration > 0.0 {
        let msg = format!(
            "{} grains and neighbor.resort_every = 0: a flowing bed this large wears its memory order down and slows (2.6x with a third of the grains moved, docs/performance.md); neighbor.resort_every = 1 re-sorts it at each output frame",
            st.len()
        );
        tracing::info!("{msg}");
        obs.note(&msg);
    }
    std::fs::create_dir_all(dir).map_err(|e| RunError::io(dir, e))?;
    if opts.force {
        for f in [
            "series.csv",
            "bed.csv",
            "manifest.json",
            checkpoint::FILE,
            checkpoint::PREV_FILE,
            "checkpoint.bin.tmp",
            "timing.json",
        ] {
            let _ = std::fs::remove_file(dir.join(f));
        }
        let _ = std::fs::remove_dir_all(paths.snapshots());
        let _ = std::fs::remove_dir_all(dir.join("analysis"));
    }
    let config_text = cfg.to_commented_toml();
    output::atomic_write(&paths.config(), config_text.as_bytes())
        .map_err(|e| RunError::io(paths.config(), e))?;
    let d50r = sizes::volume_d50(&st.radius.iter().map(|r| 2.0 * r).collect::<Vec<_>>());
    let mut manifest = Manifest {
        program: "bedload".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        git_revision: output::git_revision(),
        seed: cfg.seed,
        threads: opts.threads,
        started: output::now_rfc3339(),
        ended: None,
        status: Status::Running,
        reason: None,
        n_particles: st.len(),
        d50_nominal: cfg.particles.size.d50,
        d50_realised_volume: d50r,
        lx: cfg.domain.lx,
        ly: cfg.domain.ly,
        rho_s: cfg.particles.density,
        rho_f: cfg.flow.density,
        g: cfg.g(),
        tau_star: cfg.tau_star(),
        tau0: cfg.tau0(),
        u_tau: cfg.u_tau(),
        u_th: cfg.u_threshold(),
        nu: cfg.flow.viscosity,
        kappa: Some(cfg.flow.kappa),
        ks_d50: Some(cfg.flow.ks_d50),
        z1_d50: Some(cfg.flow.z1_d50),
        flow_length: Some(cfg.flow_length(&st.radius)),
        added_mass_coefficient: Some(cfg.flow.added_mass_coefficient),
        a_u: Some(cfg.flow.a_u),
        tau_c_star: Some(cfg.flow.tau_c_star),
        spinup: cfg.time.spinup,
        duration: cfg.time.duration,
        output_interval: cfg.time.output_interval,
        integrator: format!("{:?}", cfg.time.integrator).to_lowercase(),
        dt: cfg.time.dt,
        frames: 0,
        steps: 0,
        settle_time: None,
        fixed_particles: st.fixed.iter().filter(|&&f| f).count(),
        wall_seconds: 0.0,
        command: opts.command.clone(),
        bed_source,
        scale_note: opts.scale_note.clone(),
        classes: class_info(cfg),
        resumed: Vec::new(),
    };
    let guard = RunLock::acquire(dir).map_err(|e| RunError::io(dir.join(lock::LOCK_FILE), e))?;
    manifest.write(dir).map_err(|e| RunError::io(dir, e))?;
    let ses = Session {
        cfg,
        paths,
        opts,
        config_hash: checkpoint::config_hash(&config_text),
        wall_before: 0.0,
        t_wall: Instant::now(),
        start_step: 0,
    };
    let result = run_phases(&ses, &mut st, &mut manifest, obs, false);
    finish(&ses, &st, &mut manifest, result, guard)
}

/// Record the outcome of a session in the manifest (the status always tells
/// the truth) and summarise.
fn finish(
    ses: &Session,
    st: &State,
    manifest: &mut Manifest,
    result: Result<(StageTimes, u64), RunError>,
    lock: RunLock,
) -> Result<RunSummary, RunError> {
    let dir = &ses.paths.dir;
    manifest.wall_seconds = ses.wall_seconds();
    manifest.ended = Some(output::now_rfc3339());
    manifest.steps = st.step;
    manifest.frames = st.frames;
    match &result {
        Ok(_) => {
            manifest.status = Status::Finished;
            manifest.reason = None;
        }
        Err(RunError::Interrupted) if ses.opts.stop_after_bed && !ses.stop_requested() => {
            manifest.status = Status::Interrupted;
            manifest.reason = Some(format!(
                "stopped after saving the bed (the settle stage of a sweep); checkpoint written at the start of the flow; continue with `bedload resume {}`",
                dir.display()
            ));
        }
        Err(RunError::Interrupted) => {
            manifest.status = Status::Interrupted;
            manifest.reason = Some(format!(
                "interrupted by signal; checkpoint written; continue with `bedload resume {}`",
                dir.display()
            ));
        }
        Err(e) => {
            manifest.status = Status::Failed;
            manifest.reason = Some(e.to_string());
        }
    }
    let written = manifest.write(dir);
    drop(lock);
    let (times, builds) = result?;
    written.map_err(|e| RunError::io(dir.join("manifest.json"), e))?;
    let _ = output::atomic_write(
        &dir.join("timing.json"),
        serde_json::to_string_pretty(
            &Stage::ALL
                .iter()
                .map(|s| (s.name().to_string(), times.get(*s).as_secs_f64()))
                .collect::<std::collections::BTreeMap<_, _>>(),
        )
        .unwrap_or_default()
        .as_bytes(),
    );
    let session_steps = st.step - ses.start_step;
    summarize(ses.cfg, dir, st, manifest, times, builds, session_steps)
}

/// Continue the run in `dir` from its latest checkpoint, with the run
/// directory's `config.toml`. Snapshots and `series.csv` carry on from the
/// checkpoint's frame count (later frames are discarded), so the outputs are
/// byte-identical to those of an uninterrupted run. A finished run is left
/// untouched and reported with `already_finished` set.
pub fn resume(
    dir: &Path,
    opts: &RunOptions,
    obs: &mut dyn Observer,
) -> Result<RunSummary, RunError> {
    let paths = RunPaths::new(dir);
    let not_run = |msg: String| {
        RunError::from(InputError::Other(format!(
            "{} is not a run directory that can be resumed: {msg}",
            dir.display()
        )))
    };
    if !dir.is_dir() {
        return Err(not_run("no such directory".into()));
    }
    let mut manifest = Manifest::read(dir).map_err(|e| {
        not_run(format!(
            "cannot read {}: {e}",
            dir.join("manifest.json").display()
        ))
    })?;
    let config_path = paths.config();
    let text = std::fs::read_to_string(&config_path).map_err(|e| InputError::Parse {
        source_name: config_path.display().to_string(),
        msg: format!("cannot read: {e}"),
    })?;
    // parsed as written (no path resolution), so that its text hashes as it did
    let mut cfg = Config::from_toml_str(&text, &config_path.display().to_string(), &[])?;
    cfg.as_run_made_it(&text);
    if manifest.status == Status::Finished {
        return summary_of_finished(&cfg, dir, &manifest);
    }
    check_not_running(dir, obs)?;
    // the hash of config.toml as the run wrote it (the text it hashed when it
    // started), not of this version's re-serialisation of it: a checkpoint
    // written by an older bedload resumes in a newer one that has added
    // config keys (with defaults), while any edit of the file is refused
    let config_hash = checkpoint::config_hash(&text);
    let (mut st, ck_hash, ck_path) = checkpoint::read_latest(dir)?;
    if ck_hash != config_hash {
        return Err(InputError::Other(format!(
            "run directory from another config: {} does not match the config the checkpoint {} was written with (config hash {config_hash:016x}, checkpoint {ck_hash:016x}); restore the run's original config.toml, or start a new run with `bedload run {} --out NEW_DIR`",
            config_path.display(),
            ck_path.display(),
            config_path.display()
        ))
        .into());
    }
    if st.len() != manifest.n_particles {
        return Err(InputError::Other(format!(
            "checkpoint {} holds {} particles, the manifest {}; the run directory mixes two runs",
            ck_path.display(),
            st.len(),
            manifest.n_particles
        ))
        .into());
    }
    check_outputs(&cfg, &paths, &st)?;
    // From here on the directory is ours.
    let guard = RunLock::acquire(dir).map_err(|e| RunError::io(dir.join(lock::LOCK_FILE), e))?;
    manifest.status = Status::Running;
    manifest.reason = None;
    manifest.ended = None;
    manifest.threads = opts.threads;
    manifest.steps = st.step;
    manifest.frames = st.frames;
    manifest.resumed.push(crate::io::rundir::Resumption {
        at: output::now_rfc3339(),
        version: env!("CARGO_PKG_VERSION").to_string(),
        git_revision: output::git_revision(),
        step: st.step,
        threads: opts.threads,
    });
    manifest.write(dir).map_err(|e| RunError::io(dir, e))?;
    obs.note(&format!(
        "resuming from {} at step {} ({} phase, t = {:.4} s, {} frames written)",
        ck_path.display(),
        st.step,
        st.phase.name(),
        st.phase_step as f64 * cfg.time.dt,
        st.frames
    ));
    let ses = Session {
        cfg: &cfg,
        paths,
        opts,
        config_hash,
        wall_before: st.wall_seconds,
        t_wall: Instant::now(),
        start_step: st.step,
    };
    manifest.settle_time = st.settle_time;
    manifest.fixed_particles = st.fixed.iter().filter(|&&f| f).count();
    let result = run_phases(&ses, &mut st, &mut manifest, obs, true);
    finish(&ses, &st, &mut manifest, result, guard)
}

/// Check, before touching anything, that the outputs hold at least the
/// frames the checkpoint counts.
fn check_outputs(cfg: &Config, paths: &RunPaths, st: &State) -> Result<(), InputError> {
    if st.frames == 0 {
        return Ok(());
    }
    let need = st.frames as usize;
    let rows = std::fs::read_to_string(paths.series())
        .map(|t| t.lines().count().saturating_sub(1))
        .map_err(|e| {
            InputError::Other(format!(
                "cannot resume: cannot read {}: {e}",
                paths.series().display()
            ))
        })?;
    if rows < need {
        return Err(InputError::Other(format!(
            "cannot resume: {} has {rows} rows, the checkpoint needs {need}",
            paths.series().display()
        )));
    }
    if cfg.output.snapshots {
        for f in ["time.npy", "pos.npy", "image.npy", "vel.npy", "omega.npy"] {
            let p = paths.snapshots().join(f);
            let frames = crate::io::npy::read_header(&p)
                .map(|h| h.shape.first().copied().unwrap_or(0))
                .map_err(|e| InputError::Other(format!("cannot resume: {}: {e}", p.display())))?;
            if frames < need {
                return Err(InputError::Other(format!(
                    "cannot resume: {} has {frames} frames, the checkpoint needs {need}",
                    p.display()
                )));
            }
        }
    }
    Ok(())
}

/// The initial state and a description of where it came from.
pub fn initial_state(cfg: &Config) -> Result<(State, String), InputError> {
    let p = &cfg.particles;
    if !p.bed.is_empty() || !p.initial.is_empty() {
        let path = if p.bed.is_empty() { &p.initial } else { &p.bed };
        let set = setup::read_particle_csv(Path::new(path))?;
        setup::check_particles(&set, cfg, path)?;
        let dmax = set.diameter.iter().cloned().fold(0.0, f64::max);
        let cut = dmax + cfg.neighbor.skin_d50 * p.size.d50;
        for (key, l) in [("domain.lx", cfg.domain.lx), ("domain.ly", cfg.domain.ly)] {
            if l < 3.0 * cut {
                return Err(InputError::key(
                    key,
                    format!(
                        "box too small for these particles: need >= {:.4} m",
                        3.0 * cut
                    ),
                ));
            }
        }
        setup::check_classes(&set, cfg, path)?;
        let mut st = setup::state_from_set(set, cfg.seed);
        if !p.bed.is_empty() || !cfg.settle.enabled {
            st.phase = Phase::Flow;
        }
        Ok((st, path.clone()))
    } else {
        Ok((setup::fill(cfg)?, "fill".into()))
    }
}

/// The grain classes of a mixture as the manifest records them.
pub fn class_info(cfg: &Config) -> Vec<ClassInfo> {
    let p = &cfg.particles;
    p.classes
        .iter()
        .map(|c| ClassInfo {
            name: c.name.clone(),
            fraction: c.fraction,
            d50: c.d50,
            sigma_g: c.sigma_g,
            density: p.class_density(c),
        })
        .collect()
}

/// Integrator name for messages.
pub fn integrator_name(k: IntegratorKind) -> &'static str {
    match k {
        IntegratorKind::Rk4 => "RK4",
        IntegratorKind::Verlet => "velocity Verlet",
    }
}
