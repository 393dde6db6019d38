//! Planning a sweep: every run's resolved (and possibly scaled) config, the
//! shared bed it starts from and what state its directory is in. Pure
//! planning: reads run directories, writes nothing, prints nothing.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Result;

use crate::config::Config;
use crate::error::InputError;
use crate::io::rundir::is_run_finished;
use crate::sweep::spec::{plan, SweepSpec};

fn input(msg: impl Into<String>) -> anyhow::Error {
    InputError::Other(msg.into()).into()
}

/// What the sweep will do with a run directory, decided at planning time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanState {
    /// Finished with the same config: kept, only analysed.
    Kept,
    /// Finished with a different config: kept anyway (delete the directory
    /// to redo it), only analysed.
    KeptDifferentConfig,
    /// Unfinished, with a checkpoint and the same config: continued from it.
    Resume,
    /// Unfinished without a usable checkpoint: redone from scratch.
    Redo,
    /// No run directory yet.
    New,
}

/// One run of the sweep, resolved.
#[derive(Debug, Clone)]
pub struct Task {
    /// The run's label (its directory name).
    pub label: String,
    /// The config it runs with (scaled, and pointing at its shared bed).
    pub cfg: Config,
    /// Its run directory, `sweep_dir/label`.
    pub dir: PathBuf,
    /// Index of the run whose settled bed this one starts from.
    pub bed_from: Option<usize>,
    /// Already finished before this invocation: only analysed.
    pub finished: bool,
    /// Redone from its own earlier bed.csv.
    pub reuses_own_bed: bool,
    /// Unfinished, with a checkpoint and the same config: continued from
    /// the checkpoint (as `bedload resume`) instead of redone.
    pub resumable: bool,
    /// The note marking a scaled (or re-windowed) run in every output.
    pub scale_note: Option<String>,
    /// What the sweep will do with it.
    pub state: PlanState,
}

impl Task {
    /// Whether this run's `bed.csv` is final (for the runs that start from
    /// it): the run is finished, or resumable (a checkpoint, which is taken
    /// only once settling ended) with its `bed.csv` written.
    pub fn bed_ready(&self) -> bool {
        (self.finished || self.resumable) && self.dir.join("bed.csv").is_file()
    }

    /// Whether other runs of `tasks` start from this one's bed.
    pub fn shares_bed(&self, idx: usize, tasks: &[Task]) -> bool {
        tasks.iter().any(|t| t.bed_from == Some(idx))
    }

    /// Where the run's bed comes from, in words (`tasks` is the whole plan).
    pub fn bed_description(&self, tasks: &[Task]) -> String {
        match self.bed_from {
            Some(o) => format!("bed of run {}", tasks[o].label),
            None if self.reuses_own_bed => "its own earlier bed.csv".into(),
            None if !self.cfg.particles.bed.is_empty() => self.cfg.particles.bed.clone(),
            None if !self.cfg.particles.initial.is_empty() => self.cfg.particles.initial.clone(),
            None => "settles its own bed".into(),
        }
    }
}

/// How a sweep is planned: the spec, where relative bases are looked up,
/// the sweep directory, the time scale and `--set` overrides of every run.
#[derive(Debug, Clone)]
pub struct PlanInput<'a> {
    pub spec: &'a SweepSpec,
    /// Folder of the sweep file (relative config paths are tried there).
    pub spec_dir: &'a Path,
    /// The sweep directory (one run directory per label).
    pub sweep_dir: &'a Path,
    /// Multiply time.spinup and time.duration of every run by this
    /// (dimensionless, in (0, 1]).
    pub scale: Option<f64>,
    /// Overrides of every run (`key=value`; a run's own `set` wins).
    pub set: &'a [String],
    /// Which finished runs are redone.
    pub redo: Redo,
}

/// Which finished runs a sweep redoes (unfinished ones always continue or
/// start again).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Redo {
    /// None: a finished run is kept, even one made with other options
    /// (then marked in the tables and the final lines).
    #[default]
    Nothing,
    /// Those made with other options than the sweep now asks for
    /// (`--force`).
    Stale,
    /// Every run (`--redo-all`).
    All,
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
    // always a TOML float (`2.0`, `0.25`, `1e-7`), without float noise
    // (20 x 0.3 gives 6.0, not 6.000000000000001)
    crate::config::toml_float(x)
}

/// A stored config equal to `cfg` up to its name and bed/scene paths, and
/// up to `settle.order` where both runs start from a given bed or scene
/// (the order renumbers only a bed a run fills and settles itself, so
/// there it cannot change a bit; a run made before the default order
/// changed is then kept, not redone)? The stored config's missing keys take
/// the values its run had ([`Config::as_run_made_it`]).
pub fn same_config(dir: &Path, cfg: &Config) -> bool {
    let path = dir.join("config.toml");
    let Ok(mut old) = Config::load(&path.display().to_string(), &[]) else {
        return false;
    };
    old.as_run_made_it(&std::fs::read_to_string(&path).unwrap_or_default());
    let mut new = cfg.clone();
    let given = |c: &Config| !c.particles.bed.is_empty() || !c.particles.initial.is_empty();
    if given(&old) && given(&new) {
        old.settle.order = new.settle.order;
    }
    for c in [&mut old, &mut new] {
        c.name.clear();
        c.particles.bed.clear();
        c.particles.initial.clear();
    }
    old == new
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

/// Resolve every run: configs (scaled), shared beds, what is finished,
/// what can be resumed. Errors (a bad key or value of a run) name the run.
pub fn plan_tasks(p: &PlanInput) -> Result<Vec<Task>> {
    let (mut tasks, mut loaded) = load_tasks(p)?;
    // finished runs to redo: from scratch, from a new bed
    let mut forced = vec![false; tasks.len()];
    for (t, f) in tasks.iter_mut().zip(forced.iter_mut()) {
        *f = t.finished
            && match p.redo {
                Redo::Nothing => false,
                Redo::Stale => !same_config(&t.dir, &t.cfg),
                Redo::All => true,
            };
        if *f {
            t.finished = false;
        }
    }
    // The paper runs every stress on one bed: runs whose bed would be the
    // same (same particles, box, seed, settling) share the first one's.
    let mut owner: BTreeMap<String, usize> = BTreeMap::new();
    for (i, t) in tasks.iter_mut().enumerate() {
        let c = &t.cfg;
        if !(c.particles.bed.is_empty() && c.particles.initial.is_empty() && c.settle.enabled) {
            continue;
        }
        match owner.get(&bed_key(c)) {
            Some(&o) => t.bed_from = Some(o),
            None => {
                owner.insert(bed_key(c), i);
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
                    || forced[i]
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
    for (t, &f) in tasks.iter_mut().zip(&forced) {
        t.resumable = !t.finished
            && !f
            && t.dir.join(crate::io::checkpoint::FILE).is_file()
            && same_config(&t.dir, &t.cfg);
        t.state = if t.finished {
            if same_config(&t.dir, &t.cfg) {
                PlanState::Kept
            } else {
                PlanState::KeptDifferentConfig
            }
        } else if t.resumable {
            PlanState::Resume
        } else if t.dir.join("manifest.json").exists() {
            PlanState::Redo
        } else {
            PlanState::New
        };
    }
    Ok(tasks)
}

/// Each run's config (scaled) before beds are shared, with the (base,
/// overrides) to reload it with a bed.
#[allow(clippy::type_complexity)]
fn load_tasks(p: &PlanInput) -> Result<(Vec<Task>, Vec<(String, Vec<String>)>)> {
    let reqs = plan(p.spec, p.sweep_dir);
    let mut tasks: Vec<Task> = Vec::with_capacity(reqs.len());
    let mut loaded: Vec<(String, Vec<String>)> = Vec::with_capacity(reqs.len());
    for r in &reqs {
        let base = resolve_base(&r.base, p.spec_dir);
        let mut ov: Vec<String> = p.set.to_vec();
        ov.extend(r.overrides.iter().map(|(k, v)| format!("{k}={v}")));
        let named = |e: InputError| input(format!("sweep run `{}`: {e}", r.label));
        let mut cfg = Config::load(&base, &ov).map_err(named)?;
        let mut scale_note = cfg.window_note(&base);
        if let Some(s) = p.scale {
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
            finished: is_run_finished(&r.dir),
            cfg,
            dir: r.dir.clone(),
            bed_from: None,
            reuses_own_bed: false,
            resumable: false,
            scale_note,
            state: PlanState::New,
        });
        loaded.push((base, ov));
    }
    Ok((tasks, loaded))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::BedOrder;

    fn stored(cfg: &Config) -> tempfile::TempDir {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("config.toml"), cfg.to_commented_toml()).unwrap();
        d
    }

    #[test]
    fn the_bed_order_matters_only_to_a_bed_the_run_settles() {
        let mut a = Config::load("demo", &[]).unwrap();
        a.settle.order = BedOrder::Morton;
        let mut b = a.clone();
        b.settle.order = BedOrder::Slabs;
        // a fill: the order renumbers the settled bed, so it is another run
        assert!(same_config(stored(&a).path(), &a));
        assert!(!same_config(stored(&a).path(), &b));
        // a given bed: the order is never applied
        for c in [&mut a, &mut b] {
            c.particles.bed = "runs/x/bed.csv".into();
        }
        assert!(same_config(stored(&a).path(), &b));
        // any other key still counts
        let mut c = b.clone();
        c.flow.z1_d50 += 0.25;
        assert!(!same_config(stored(&a).path(), &c));
    }
}
