//! The run driver: the protocol of SPEC section 5 (fill, settle, roughen,
//! save the bed, flow) with outputs, the blow-up guard, stage timing and
//! progress reporting through an [`Observer`].

use crate::config::{Config, IntegratorKind, WallKind};
use crate::engine::state::{Phase, State};
use crate::engine::stepper::{Stage, StageTimes, StepStats, Stepper};
use crate::engine::tracker::tracker_counts;
use crate::error::{InputError, RunError};
use crate::io::checkpoint::{self, DriverState};
use crate::io::output::{
    self, Manifest, OutputSink, RunPaths, SeriesCsv, SeriesRow, Snapshots, Status,
};
use crate::laws::contact::{hertz_contact_time, Material};
use crate::laws::sizes;
use crate::protocol::setup;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Progress information passed to an [`Observer`].
#[derive(Debug, Clone)]
pub struct Progress {
    pub phase: Phase,
    /// Simulated time in this phase, s.
    pub phase_time: f64,
    /// Expected end of this phase, s (settle: its maximum).
    pub phase_end: f64,
    pub step: u64,
    /// Mean kinetic energy per particle, J (settle only; else NaN).
    pub ke_per_particle: f64,
    /// Latest q* (flow only; else NaN).
    pub q_star: f64,
    /// Particles moving (u_x > u_th) at the latest output.
    pub moving: usize,
}

/// Receives progress; the library never prints. All methods have no-op defaults.
pub trait Observer {
    fn progress(&mut self, _p: &Progress) {}
    fn phase_started(&mut self, _phase: Phase, _expected_duration: f64) {}
    fn note(&mut self, _msg: &str) {}
}

/// An observer that ignores everything.
pub struct Silent;
impl Observer for Silent {}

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
}

/// What a finished run reports.
#[derive(Debug, Clone)]
pub struct RunSummary {
    pub dir: std::path::PathBuf,
    pub n: usize,
    pub fixed: usize,
    pub tau_star: f64,
    pub u_tau: f64,
    pub u_th: f64,
    pub settle_time: Option<f64>,
    /// Mean q* over frames with t >= t_s.
    pub q_star_mean: f64,
    pub q_star_std: f64,
    pub frames_in_window: usize,
    pub z_bed: f64,
    pub moving_mean: f64,
    pub steps: u64,
    pub wall_seconds: f64,
    pub times: StageTimes,
    pub particle_steps_per_s: f64,
    pub d50_realised: f64,
    pub neighbor_builds: u64,
    /// `resume` found the run already finished and changed nothing.
    pub already_finished: bool,
}

impl RunSummary {
    /// One-screen text summary.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        s.push_str(&format!("run directory      {}\n", self.dir.display()));
        s.push_str(&format!(
            "particles          {} ({} fixed), realised volume d50 {:.3} mm\n",
            self.n,
            self.fixed,
            self.d50_realised * 1e3
        ));
        if let Some(t) = self.settle_time {
            s.push_str(&format!("settled in         {t:.3} s simulated\n"));
        }
        s.push_str(&format!(
            "tau*               {:.4}  (u_tau {:.4} m/s, u_th {:.4} m/s)\n",
            self.tau_star, self.u_tau, self.u_th
        ));
        s.push_str(&format!(
            "mean q* (t >= t_s) {:.4} +- {:.4} (std over {} frames)\n",
            self.q_star_mean, self.q_star_std, self.frames_in_window
        ));
        s.push_str(&format!("bed level z_bed    {:.2} mm\n", self.z_bed * 1e3));
        s.push_str(&format!(
            "particles moving   {:.1} on average (u_x > u_th)\n",
            self.moving_mean
        ));
        if self.already_finished {
            s.push_str(&format!(
                "steps              {} in {:.1} s wall (all sessions)\n",
                self.steps, self.wall_seconds
            ));
            return s;
        }
        s.push_str(&format!(
            "steps              {} in {:.1} s wall: {:.2e} particle-steps/s, {} neighbour builds\n",
            self.steps, self.wall_seconds, self.particle_steps_per_s, self.neighbor_builds
        ));
        let total = self.times.total().as_secs_f64().max(1e-12);
        s.push_str("time per stage    ");
        for st in Stage::ALL {
            let t = self.times.get(st).as_secs_f64();
            s.push_str(&format!(
                " {} {:.1} s ({:.0}%);",
                st.name(),
                t,
                100.0 * t / total
            ));
        }
        s.pop();
        s.push('\n');
        s
    }
}

/// Refuse a time step that resolves the stiffest contact in too few steps.
pub fn check_dt(cfg: &Config, min_diameter: f64) -> Result<f64, InputError> {
    let mat = Material {
        e: cfg.particles.youngs_modulus,
        nu: cfg.particles.poisson_ratio,
        mu: cfg.particles.friction,
        alpha: cfg.contact.damping_alpha,
    };
    let r = 0.5 * min_diameter;
    let m = cfg.particles.density * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let v = cfg.time.max_impact_speed;
    let tc_pair = hertz_contact_time(0.5 * r, 0.5 * m, mat.e_eff_pair(), v);
    let (ew, _) = mat.wall_moduli(cfg.contact.wall == WallKind::Rigid);
    let tc_wall = hertz_contact_time(r, m, ew, v);
    let tc = tc_pair.min(tc_wall);
    let steps = tc / cfg.time.dt;
    if steps < cfg.time.min_steps_per_contact {
        return Err(InputError::key(
            "time.dt",
            format!(
                "dt = {:.3e} s resolves the stiffest contact (d = {:.3} mm at {} m/s, contact time {:.3e} s) in only {:.1} steps; need >= {} (time.min_steps_per_contact): use dt <= {:.3e} s",
                cfg.time.dt,
                min_diameter * 1e3,
                v,
                tc,
                steps,
                cfg.time.min_steps_per_contact,
                tc / cfg.time.min_steps_per_contact
            ),
        ));
    }
    Ok(steps)
}

fn series_row(
    cfg: &Config,
    st: &State,
    stepper: &Stepper,
    time: f64,
    stats: &StepStats,
    u_th: f64,
) -> SeriesRow {
    let d50 = cfg.particles.size.d50;
    let mut vsum = 0.0;
    let mut ke = 0.0;
    let mut moving = 0;
    for i in 0..st.len() {
        let r = st.radius[i];
        let vol = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        vsum += vol * st.vel[i].x;
        let m = stepper.mass(i);
        ke += 0.5 * m * st.vel[i].length_squared()
            + 0.5 * 0.4 * m * r * r * st.omega[i].length_squared();
        if st.vel[i].x > u_th {
            moving += 1;
        }
    }
    let q = vsum / (cfg.domain.lx * cfg.domain.ly);
    let s = cfg.particles.density / cfg.flow.density;
    let q_star = q / (((s - 1.0) * cfg.g() * d50).sqrt() * d50);
    SeriesRow {
        time,
        q,
        q_star,
        z_bed: st.tracker.z_bed,
        moving,
        kinetic_energy: ke,
        max_overlap_d50: stats.max_overlap / d50,
        contacts: stats.contacts,
    }
}

fn check_finite(st: &State) -> Option<String> {
    for i in 0..st.len() {
        let (p, v, w) = (st.pos[i], st.vel[i], st.omega[i]);
        if !(p.is_finite() && v.is_finite() && w.is_finite()) {
            return Some(format!(
                "particle {i} has non-finite values: position {p:?}, velocity {v:?}, angular velocity {w:?}"
            ));
        }
    }
    None
}

fn guard(
    cfg: &Config,
    st: &State,
    stepper: &Stepper,
    stats: &StepStats,
    phase: Phase,
    time: f64,
) -> Result<(), RunError> {
    let d50 = cfg.particles.size.d50;
    let blow = |what: String| RunError::BlowUp {
        step: st.step,
        time,
        phase: phase.name().into(),
        what,
    };
    if !stats.max_overlap.is_finite() || st.step.is_multiple_of(100) {
        if let Some(w) = check_finite(st) {
            return Err(blow(w));
        }
    }
    if stats.max_overlap > cfg.guard.max_overlap_d50 * d50 {
        let (i, j, ov) = stepper.worst_overlap(st);
        let who = match j {
            Some(j) => format!("particles {i} and {j}"),
            None => format!("particle {i} and the wall"),
        };
        return Err(blow(format!(
            "overlap of {who} is {:.3e} m = {:.4} d50 > guard.max_overlap_d50 = {} (velocity of {i}: {:?} m/s); reduce time.dt",
            ov,
            ov / d50,
            cfg.guard.max_overlap_d50,
            st.vel[i]
        )));
    }
    Ok(())
}

/// What stays fixed during one session of a run (a `run` or a `resume`).
struct Session<'a> {
    cfg: &'a Config,
    paths: RunPaths,
    opts: &'a RunOptions,
    /// Hash of the resolved config text, recorded in every checkpoint.
    config_hash: u64,
    /// Wall seconds spent by earlier sessions.
    wall_before: f64,
    t_wall: Instant,
    /// Step at which this session started.
    start_step: u64,
}

impl Session<'_> {
    fn stop_requested(&self) -> bool {
        self.opts
            .stop
            .as_ref()
            .map(|s| s.load(Ordering::Relaxed))
            .unwrap_or(false)
    }
    fn wall_seconds(&self) -> f64 {
        self.wall_before + self.t_wall.elapsed().as_secs_f64()
    }
}

/// Name of the lock file that holds the process id of the process writing a
/// run directory.
const LOCK_FILE: &str = "run.lock";

/// True when the process `pid` exists (Linux `/proc`; elsewhere: unknown, false).
fn process_alive(pid: u32) -> bool {
    pid != std::process::id() && Path::new(&format!("/proc/{pid}")).exists()
}

/// Refuse a run directory that another live process is writing.
fn check_not_running(dir: &Path) -> Result<(), InputError> {
    if let Ok(s) = std::fs::read_to_string(dir.join(LOCK_FILE)) {
        if let Ok(pid) = s.trim().parse::<u32>() {
            if process_alive(pid) {
                return Err(InputError::Other(format!(
                    "run directory {} is in use by process {pid} (see {}); stop that process first, or remove the lock file if it is not bedload",
                    dir.display(),
                    dir.join(LOCK_FILE).display()
                )));
            }
        }
    }
    Ok(())
}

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
    check_not_running(dir)?;
    // Build the initial state before touching the directory, so that bad
    // input leaves nothing half-written.
    let (mut st, bed_source) = initial_state(cfg)?;
    let min_d = st.radius.iter().cloned().fold(f64::INFINITY, f64::min) * 2.0;
    let steps_per_contact = check_dt(cfg, min_d)?;
    if steps_per_contact < 5.0 {
        let msg = format!(
            "warning: dt = {:.2e} s resolves the stiffest contact (smallest grain, {} m/s) in only {steps_per_contact:.1} steps (< 5); typical contacts take more",
            cfg.time.dt, cfg.time.max_impact_speed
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
    };
    output::atomic_write(
        &dir.join(LOCK_FILE),
        std::process::id().to_string().as_bytes(),
    )
    .map_err(|e| RunError::io(dir.join(LOCK_FILE), e))?;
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
    let result = run_phases(&ses, &mut st, &mut manifest, obs, None);
    finish(&ses, &st, &mut manifest, result)
}

/// Record the outcome of a session in the manifest (the status always tells
/// the truth) and summarise.
fn finish(
    ses: &Session,
    st: &State,
    manifest: &mut Manifest,
    result: Result<(StageTimes, u64), RunError>,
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
    let _ = std::fs::remove_file(dir.join(LOCK_FILE));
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
    let cfg = Config::from_toml_str(&text, &config_path.display().to_string(), &[])?;
    if manifest.status == Status::Finished {
        return summary_of_finished(&cfg, dir, &manifest);
    }
    check_not_running(dir)?;
    let config_hash = checkpoint::config_hash(&cfg.to_commented_toml());
    let (ck, ck_hash, ck_path) = checkpoint::read_latest(dir)?;
    if ck_hash != config_hash {
        return Err(InputError::Other(format!(
            "run directory from another config: {} does not match the config the checkpoint {} was written with (config hash {config_hash:016x}, checkpoint {ck_hash:016x}); restore the run's original config.toml, or start a new run with `bedload run {} --out NEW_DIR`",
            config_path.display(),
            ck_path.display(),
            config_path.display()
        ))
        .into());
    }
    let mut st = ck.state;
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
    output::atomic_write(
        &dir.join(LOCK_FILE),
        std::process::id().to_string().as_bytes(),
    )
    .map_err(|e| RunError::io(dir.join(LOCK_FILE), e))?;
    manifest.status = Status::Running;
    manifest.reason = None;
    manifest.ended = None;
    manifest.threads = opts.threads;
    manifest.steps = st.step;
    manifest.frames = st.frames;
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
        wall_before: ck.driver.wall_seconds,
        t_wall: Instant::now(),
        start_step: st.step,
    };
    let result = run_phases(&ses, &mut st, &mut manifest, obs, Some(ck.driver));
    finish(&ses, &st, &mut manifest, result)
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

/// The summary of a run that is already finished, from its outputs.
fn summary_of_finished(
    cfg: &Config,
    dir: &Path,
    manifest: &Manifest,
) -> Result<RunSummary, RunError> {
    let n = manifest.n_particles;
    let mut st = State::new(
        vec![glam::DVec3::ZERO; n],
        vec![glam::DVec3::ZERO; n],
        vec![glam::DVec3::ZERO; n],
        vec![0.0; n],
        vec![false; n],
        rand::SeedableRng::seed_from_u64(0),
    );
    for f in st.fixed.iter_mut().take(manifest.fixed_particles) {
        *f = true;
    }
    st.step = manifest.steps;
    st.frames = manifest.frames;
    if let Ok(text) = std::fs::read_to_string(dir.join("series.csv")) {
        if let Some(z) = text
            .lines()
            .last()
            .and_then(|l| l.split(',').nth(3))
            .and_then(|z| z.parse().ok())
        {
            st.tracker.z_bed = z;
        }
    }
    let mut s = summarize(cfg, dir, &st, manifest, StageTimes::default(), 0, 0)?;
    s.already_finished = true;
    Ok(s)
}

fn summarize(
    cfg: &Config,
    dir: &Path,
    st: &State,
    manifest: &Manifest,
    times: StageTimes,
    builds: u64,
    session_steps: u64,
) -> Result<RunSummary, RunError> {
    let text = std::fs::read_to_string(dir.join("series.csv"))
        .map_err(|e| RunError::io(dir.join("series.csv"), e))?;
    let mut qs = vec![];
    let mut moving = vec![];
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let t: f64 = f[0].parse().unwrap_or(f64::NAN);
        if t + 1e-9 >= cfg.time.spinup {
            qs.push(f[2].parse::<f64>().unwrap_or(f64::NAN));
            moving.push(f[4].parse::<f64>().unwrap_or(f64::NAN));
        }
    }
    let mean = |v: &[f64]| {
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let qm = mean(&qs);
    let qsd = if qs.len() > 1 {
        (qs.iter().map(|q| (q - qm).powi(2)).sum::<f64>() / (qs.len() - 1) as f64).sqrt()
    } else {
        f64::NAN
    };
    Ok(RunSummary {
        dir: dir.to_path_buf(),
        n: st.len(),
        fixed: st.fixed.iter().filter(|&&f| f).count(),
        tau_star: cfg.tau_star(),
        u_tau: cfg.u_tau(),
        u_th: cfg.u_threshold(),
        settle_time: manifest.settle_time,
        q_star_mean: qm,
        q_star_std: qsd,
        frames_in_window: qs.len(),
        z_bed: st.tracker.z_bed,
        moving_mean: mean(&moving),
        steps: st.step,
        wall_seconds: manifest.wall_seconds,
        particle_steps_per_s: session_steps as f64 * st.len() as f64
            / times.total().as_secs_f64().max(1e-12),
        times,
        d50_realised: manifest.d50_realised_volume,
        neighbor_builds: builds,
        already_finished: false,
    })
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
        let mut st = setup::state_from_set(set, cfg.seed);
        if !p.bed.is_empty() || !cfg.settle.enabled {
            st.phase = Phase::Flow;
        }
        Ok((st, path.clone()))
    } else {
        Ok((setup::fill(cfg)?, "fill".into()))
    }
}

/// Springs of the neighbour list into the state, bit for bit (a spring with
/// a negative zero component is kept as it is).
fn export_springs(stepper: &Stepper, st: &mut State) {
    st.springs = stepper
        .nl
        .pairs
        .iter()
        .filter(|p| p.spring.to_array().iter().any(|c| c.to_bits() != 0))
        .map(|p| (p.i, p.j, p.spring))
        .collect();
}

/// Rebuild the neighbour list now (wrapping positions into the box). Done at
/// every point where a checkpoint may be taken, in every run, so that a
/// resumed run rebuilds at exactly the same steps as an uninterrupted one.
fn forced_rebuild(stepper: &mut Stepper, st: &mut State) {
    stepper.force_rebuild = true;
    stepper.maybe_rebuild(st);
}

/// Write a checkpoint of the current state (right after a forced rebuild):
/// flush the outputs first, so that the frames it counts are on disk; then
/// the checkpoint, atomically; then the manifest.
fn write_checkpoint(
    ses: &Session,
    st: &mut State,
    stepper: &Stepper,
    manifest: &mut Manifest,
    outputs: Option<(&mut SeriesCsv, Option<&mut Snapshots>)>,
) -> Result<(), RunError> {
    let t0 = Instant::now();
    if let Some((series, snaps)) = outputs {
        series
            .sync()
            .map_err(|e| RunError::io(ses.paths.series(), e))?;
        if let Some(s) = snaps {
            s.sync()
                .map_err(|e| RunError::io(ses.paths.snapshots(), e))?;
        }
    }
    export_springs(stepper, st);
    let driver = DriverState {
        z_zero: stepper.z_zero,
        drag_on: stepper.drag_on,
        settle_time: manifest.settle_time,
        fixed_particles: manifest.fixed_particles,
        wall_seconds: ses.wall_seconds(),
    };
    let bytes = checkpoint::encode(st, &driver, ses.config_hash);
    st.springs = Vec::new();
    checkpoint::write_atomic(&ses.paths.dir, &bytes).map_err(|(p, e)| RunError::io(p, e))?;
    manifest.steps = st.step;
    manifest.frames = st.frames;
    manifest.wall_seconds = ses.wall_seconds();
    manifest
        .write(&ses.paths.dir)
        .map_err(|e| RunError::io(ses.paths.dir.join("manifest.json"), e))?;
    tracing::debug!(
        "checkpoint at step {} ({} bytes, {:.3} s)",
        st.step,
        bytes.len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Steps between checkpoints: a multiple of `unit` steps (the output or
/// settle-check interval) close to `output.checkpoint_interval`; 0: none.
fn checkpoint_every(cfg: &Config, unit: u64) -> u64 {
    let iv = cfg.output.checkpoint_interval;
    if iv <= 0.0 {
        return 0;
    }
    let per = iv / (unit as f64 * cfg.time.dt);
    unit * (per.round() as u64).max(1)
}

fn run_phases(
    ses: &Session,
    st: &mut State,
    manifest: &mut Manifest,
    obs: &mut dyn Observer,
    resumed: Option<DriverState>,
) -> Result<(StageTimes, u64), RunError> {
    let cfg = ses.cfg;
    let paths = &ses.paths;
    let mut stepper = Stepper::from_config(cfg, st);
    let dt = cfg.time.dt;
    let is_resumed = resumed.is_some();
    if let Some(d) = &resumed {
        // the checkpoint was taken right after a forced rebuild: redo it on
        // the same positions, then put the springs back
        stepper.drag_on = d.drag_on;
        stepper.z_zero = d.z_zero;
        forced_rebuild(&mut stepper, st);
        stepper.import_springs(st);
        st.springs = Vec::new();
        manifest.settle_time = d.settle_time;
        manifest.fixed_particles = d.fixed_particles;
    }
    // a checkpoint taken at the start of the flow, before its first frame
    let resumed_at_flow_start = is_resumed && st.phase == Phase::Flow && st.frames == 0;
    let mut stop_noted = false;

    // ---- settle
    if st.phase == Phase::Settle {
        let max_steps = (cfg.settle.max_time / dt).ceil() as u64;
        let min_steps = (cfg.settle.min_time / dt).ceil() as u64;
        let check_every = ((0.01 / dt).round() as u64).max(1);
        let ckpt_every = checkpoint_every(cfg, check_every);
        obs.phase_started(Phase::Settle, cfg.settle.max_time);
        stepper.drag_on = false;
        if !is_resumed {
            stepper.init_forces(st);
        }
        let mut settled = false;
        let mut ke_pp = f64::NAN;
        while st.phase_step < max_steps {
            let stats = stepper.step(st);
            let t = st.phase_step as f64 * dt;
            guard(cfg, st, &stepper, &stats, Phase::Settle, t)?;
            if st.phase_step.is_multiple_of(check_every) {
                let ke: f64 = (0..st.len())
                    .map(|i| {
                        let m = stepper.mass(i);
                        let r = st.radius[i];
                        0.5 * m * st.vel[i].length_squared()
                            + 0.2 * m * r * r * st.omega[i].length_squared()
                    })
                    .sum();
                ke_pp = ke / st.len() as f64;
                obs.progress(&Progress {
                    phase: Phase::Settle,
                    phase_time: t,
                    phase_end: cfg.settle.max_time,
                    step: st.step,
                    ke_per_particle: ke_pp,
                    q_star: f64::NAN,
                    moving: 0,
                });
                if st.phase_step >= min_steps && ke_pp < cfg.settle.ke_threshold {
                    settled = true;
                    break;
                }
                // a possible checkpoint point: rebuild here in every run
                forced_rebuild(&mut stepper, st);
                let stopping = ses.stop_requested();
                if stopping || (ckpt_every > 0 && st.phase_step.is_multiple_of(ckpt_every)) {
                    write_checkpoint(ses, st, &stepper, manifest, None)?;
                }
                if stopping {
                    return Err(RunError::Interrupted);
                }
            }
        }
        let t_settle = st.phase_step as f64 * dt;
        if !settled {
            return Err(RunError::BlowUp {
                step: st.step,
                time: t_settle,
                phase: "settle".into(),
                what: format!(
                    "bed not at rest after settle.max_time = {} s (kinetic energy per particle {:.3e} J > settle.ke_threshold = {:.3e} J); raise settle.max_time",
                    cfg.settle.max_time, ke_pp, cfg.settle.ke_threshold
                ),
            });
        }
        manifest.settle_time = Some(t_settle);
        obs.note(&format!(
            "settled after {t_settle:.3} s (kinetic energy per particle {ke_pp:.2e} J)"
        ));
        // ---- roughen: fix particles touching the wall
        if cfg.settle.roughen && cfg.domain.wall {
            for i in 0..st.len() {
                if st.pos[i].z - st.radius[i] <= 1e-3 * st.radius[i] {
                    st.fixed[i] = true;
                    st.vel[i] = glam::DVec3::ZERO;
                    st.omega[i] = glam::DVec3::ZERO;
                }
            }
            stepper.set_properties(cfg, st);
            manifest.fixed_particles = st.fixed.iter().filter(|&&f| f).count();
            obs.note(&format!(
                "roughened: {} particles fixed to the wall",
                manifest.fixed_particles
            ));
        }
        setup::write_particle_csv(&paths.bed(), st, cfg.domain.lx, cfg.domain.ly)
            .map_err(|e| RunError::io(paths.bed(), e))?;
        // Start the flow from exactly what bed.csv holds (wrapped positions,
        // no contact history), so that this run and any run given
        // `particles.bed = "<this run>/bed.csv"` are the same computation.
        restart_from_saved_bed(cfg, st, &mut stepper);
        st.phase = Phase::Flow;
        st.phase_step = 0;
    } else if !is_resumed {
        // a given bed or scene is saved as is
        setup::write_particle_csv(&paths.bed(), st, cfg.domain.lx, cfg.domain.ly)
            .map_err(|e| RunError::io(paths.bed(), e))?;
    }
    if st.frames == 0 && !resumed_at_flow_start {
        // checkpoint at the start of the flow (end of settle)
        forced_rebuild(&mut stepper, st);
        write_checkpoint(ses, st, &stepper, manifest, None)?;
        if ses.stop_requested() {
            return Err(RunError::Interrupted);
        }
    }

    // ---- flow
    let t_end = cfg.time.spinup + cfg.time.duration;
    let total_steps = (t_end / dt).round() as u64;
    let out_every = ((cfg.time.output_interval / dt).round() as u64).max(1);
    let ckpt_every = checkpoint_every(cfg, out_every);
    let track_every = ((cfg.flow.tracker_interval / dt).round() as u64).max(1);
    let u_th = cfg.u_threshold();
    let fluid_on = cfg.flow.enabled;
    stepper.drag_on = fluid_on;
    // resumed from a checkpoint taken right after a frame: continue after it
    let mut at_resume_point = is_resumed && st.frames > 0;
    let mut stats = if at_resume_point {
        // not used: the next frame comes after at least one step
        StepStats::default()
    } else {
        // tracker initialised from all particles
        st.tracker.update(
            cfg.flow.tracker_bins,
            cfg.domain.lx,
            &st.pos,
            &st.radius,
            |_| true,
        );
        stepper.z_zero = st.tracker.z_bed - cfg.flow.z1_d50 * cfg.particles.size.d50;
        stepper.init_forces(st)
    };
    let keep = if is_resumed {
        Some(st.frames as usize)
    } else {
        None
    };
    let mut series =
        SeriesCsv::open(&paths.series(), keep).map_err(|e| RunError::io(paths.series(), e))?;
    let mut snaps = if cfg.output.snapshots {
        Some(
            Snapshots::open(
                &paths.snapshots(),
                st,
                (cfg.domain.lx, cfg.domain.ly),
                cfg.output.precision,
                keep,
            )
            .map_err(|e| RunError::io(paths.snapshots(), e))?,
        )
    } else {
        None
    };
    obs.phase_started(Phase::Flow, t_end);
    let mut last_q = f64::NAN;
    let mut last_moving = 0;
    loop {
        let t = st.phase_step as f64 * dt;
        if !at_resume_point && st.phase_step.is_multiple_of(out_every) {
            let t0 = Instant::now();
            let row = series_row(cfg, st, &stepper, t, &stats, u_th);
            last_q = row.q_star;
            last_moving = row.moving;
            if let Some(w) = check_finite(st) {
                return Err(RunError::BlowUp {
                    step: st.step,
                    time: t,
                    phase: "flow".into(),
                    what: w,
                });
            }
            series
                .frame(st, &row)
                .map_err(|e| RunError::io(paths.series(), e))?;
            if let Some(s) = snaps.as_mut() {
                s.frame(st, &row)
                    .map_err(|e| RunError::io(paths.snapshots(), e))?;
            }
            st.frames += 1;
            stepper.times.add(Stage::Output, t0.elapsed());
            if st.phase_step < total_steps {
                // a possible checkpoint point: rebuild here in every run
                forced_rebuild(&mut stepper, st);
                let stopping = ses.stop_requested();
                let due =
                    ckpt_every > 0 && st.phase_step > 0 && st.phase_step.is_multiple_of(ckpt_every);
                if stopping || due {
                    let t0 = Instant::now();
                    write_checkpoint(
                        ses,
                        st,
                        &stepper,
                        manifest,
                        Some((&mut series, snaps.as_mut())),
                    )?;
                    stepper.times.add(Stage::Output, t0.elapsed());
                }
                if stopping {
                    return Err(RunError::Interrupted);
                }
            }
        }
        if !at_resume_point && st.phase_step.is_multiple_of(200) {
            obs.progress(&Progress {
                phase: Phase::Flow,
                phase_time: t,
                phase_end: t_end,
                step: st.step,
                ke_per_particle: f64::NAN,
                q_star: last_q,
                moving: last_moving,
            });
            if ses.stop_requested() && !stop_noted {
                stop_noted = true;
                let next = (st.phase_step / out_every + 1) * out_every;
                obs.note(&format!(
                    "stop requested: continuing to the next output frame (t = {:.4} s) to write a checkpoint there",
                    next as f64 * dt
                ));
            }
        }
        at_resume_point = false;
        if st.phase_step >= total_steps {
            break;
        }
        if fluid_on && st.phase_step.is_multiple_of(track_every) && st.phase_step > 0 {
            let t0 = Instant::now();
            let z_zero = stepper.z_zero;
            let fl = &stepper.fluid;
            let (pos, vel, fixed) = (&st.pos, &st.vel, &st.fixed);
            let crit = cfg.flow.tracker;
            st.tracker
                .update(cfg.flow.tracker_bins, cfg.domain.lx, pos, &st.radius, |i| {
                    tracker_counts(crit, fl, u_th, z_zero, pos[i], vel[i], fixed[i])
                });
            stepper.z_zero = st.tracker.z_bed - cfg.flow.z1_d50 * cfg.particles.size.d50;
            stepper.times.add(Stage::Fluid, t0.elapsed());
        }
        stats = stepper.step(st);
        guard(
            cfg,
            st,
            &stepper,
            &stats,
            Phase::Flow,
            st.phase_step as f64 * dt,
        )?;
    }
    series.sync().map_err(|e| RunError::io(paths.series(), e))?;
    if let Some(s) = snaps.as_mut() {
        s.sync().map_err(|e| RunError::io(paths.snapshots(), e))?;
    }
    st.phase = Phase::Done;
    Ok((stepper.times.clone(), stepper.nl.builds))
}

/// Reset the state to what `bed.csv` stores: positions wrapped into the box
/// (as `write_particle_csv` writes them), image counters zero, no tangential
/// springs; the neighbour list is rebuilt at the next step.
fn restart_from_saved_bed(cfg: &Config, st: &mut State, stepper: &mut Stepper) {
    let (lx, ly) = (cfg.domain.lx, cfg.domain.ly);
    for p in st.pos.iter_mut() {
        p.x = p.x.rem_euclid(lx);
        p.y = p.y.rem_euclid(ly);
    }
    st.image.iter_mut().for_each(|im| *im = [0, 0]);
    st.springs.clear();
    st.wall_springs
        .iter_mut()
        .for_each(|s| *s = glam::DVec3::ZERO);
    stepper.nl = Default::default();
    stepper.force_rebuild = true;
}

/// Integrator name for messages.
pub fn integrator_name(k: IntegratorKind) -> &'static str {
    match k {
        IntegratorKind::Rk4 => "RK4",
        IntegratorKind::Verlet => "velocity Verlet",
    }
}
