//! The end-of-run summary.

use crate::config::Config;
use crate::engine::stage::{Stage, StageTimes};
use crate::engine::state::State;
use crate::error::RunError;
use crate::io::output::{read_series, Manifest};
use std::path::Path;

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
        s.push_str(&format!(
            "tracker z_bed      {:.2} mm (bed tracker at the end: mean of the bin maxima; the log law's reference, not the analysis' eta)\n",
            self.z_bed * 1e3
        ));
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

/// The summary of a run that is already finished, from its outputs.
pub(crate) fn summary_of_finished(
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
    if let Some(last) = read_series(&dir.join("series.csv"))
        .ok()
        .and_then(|rows| rows.last().cloned())
    {
        st.tracker.z_bed = last.z_bed;
    }
    let mut s = summarize(cfg, dir, &st, manifest, StageTimes::default(), 0, 0)?;
    s.already_finished = true;
    Ok(s)
}

pub(crate) fn summarize(
    cfg: &Config,
    dir: &Path,
    st: &State,
    manifest: &Manifest,
    times: StageTimes,
    builds: u64,
    session_steps: u64,
) -> Result<RunSummary, RunError> {
    let rows = read_series(&dir.join("series.csv"))
        .map_err(|e| RunError::from(crate::error::InputError::Other(format!("{e:#}"))))?;
    let window = rows.iter().filter(|r| r.time + 1e-9 >= cfg.time.spinup);
    let (qs, moving): (Vec<f64>, Vec<f64>) = window.map(|r| (r.q_star, r.moving as f64)).unzip();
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
