//! Every check that can be made before a run, without writing anything:
//! the config's ranges (already made by `Config::load`), the particle file
//! (exists, parses, fits the box), the sizes a fill would draw, and the time
//! step against the contact time of the smallest grain. `bedload config`,
//! `bedload run`, `bedload sweep` (at planning, also with `--dry-run`) call
//! [`check`]; the run driver makes the same checks again when it starts.

use crate::config::Config;
use crate::error::InputError;
use crate::protocol::checks::{check_dt, contact_time};
use crate::protocol::run::initial_state;
use rand::SeedableRng;

/// Steps per contact below which the dt note is given (for a median grain).
pub const DT_NOTE_STEPS: f64 = 5.0;

/// What the checks found.
#[derive(Debug, Clone)]
pub struct Preflight {
    /// Particles of the run.
    pub n: usize,
    /// Smallest diameter, m (of the file, or of the sizes the fill draws).
    pub min_diameter: f64,
    /// Steps per contact of the stiffest contact (smallest grain).
    pub steps_stiffest: f64,
    /// Steps per contact of a median (d50) grain on the wall.
    pub steps_median: f64,
    /// Whether the run fills and settles its own bed.
    pub fills: bool,
}

/// Run every pre-run check on a loaded (validated) config.
pub fn check(cfg: &Config) -> Result<Preflight, InputError> {
    let p = &cfg.particles;
    let fills = p.bed.is_empty() && p.initial.is_empty();
    let (n, min_d) = if fills {
        // exactly the diameters `setup::fill` draws first, from the seed
        let mut rng = rand_pcg::Pcg64::seed_from_u64(cfg.seed);
        let (d, _) = p.draw(p.n, &mut rng);
        (d.len(), d.iter().cloned().fold(f64::INFINITY, f64::min))
    } else {
        let (st, _) = initial_state(cfg)?;
        let min_r = st.radius.iter().cloned().fold(f64::INFINITY, f64::min);
        (st.len(), 2.0 * min_r)
    };
    let steps_stiffest = check_dt(cfg, min_d)?;
    let steps_median = contact_time(cfg, p.size.d50) / cfg.time.dt;
    Ok(Preflight {
        n,
        min_diameter: min_d,
        steps_stiffest,
        steps_median,
        fills,
    })
}

impl Preflight {
    /// The time-step note of [`dt_note`] for this run.
    pub fn dt_note(&self, cfg: &Config) -> Option<String> {
        dt_note(cfg, self.min_diameter)
    }
}

/// A note when the time step resolves a typical (median-grain) contact in
/// fewer than [`DT_NOTE_STEPS`] steps; `None` otherwise. The paper's dt
/// resolves the median grain in about 5.4 steps and the stiffest contact
/// (the smallest grain, `min_diameter`, on the rigid wall at
/// `time.max_impact_speed`) in about 3.1, which `check_dt` accepts: no note.
pub fn dt_note(cfg: &Config, min_diameter: f64) -> Option<String> {
    let dt = cfg.time.dt;
    let steps_median = contact_time(cfg, cfg.particles.size.d50) / dt;
    (steps_median < DT_NOTE_STEPS).then(|| {
        format!(
            "warning: dt = {} s resolves the stiffest contact of a median grain (d50 on the wall at {} m/s) in only {steps_median:.1} steps (< {DT_NOTE_STEPS}) and the smallest grain's in {:.1}; results may depend on dt: try dt <= {:.2e} s",
            crate::config::num(dt),
            crate::config::num(cfg.time.max_impact_speed),
            contact_time(cfg, min_diameter) / dt,
            dt * steps_median / DT_NOTE_STEPS
        )
    })
}

/// [`check`] for a run planned by a sweep: a run that will start from a bed
/// another run of the sweep has not settled yet (`bed_pending`) is checked
/// as the fill that will make that bed (same seed, sizes, box and dt).
pub fn check_planned(cfg: &Config, bed_pending: bool) -> Result<Preflight, InputError> {
    if bed_pending && !std::path::Path::new(&cfg.particles.bed).is_file() {
        let mut c = cfg.clone();
        c.particles.bed.clear();
        return check(&c);
    }
    check(cfg)
}
