//! Checks before and during a run: the time step against the contact
//! time, and the blow-up guard.

use crate::config::{Config, WallKind};
use crate::engine::stage::StepStats;
use crate::engine::state::{Phase, State};
use crate::engine::stepper::{material, Stepper};
use crate::error::{InputError, RunError};
use crate::laws::contact::hertz_contact_time;

/// Hertz contact time, s, of the stiffest contact of a grain of diameter
/// `d` at `time.max_impact_speed`: the shorter of a pair of such grains and
/// one such grain on the wall. The grain has the bed's lightest density
/// (`particles.density`, or the lightest class of a mixture).
pub fn contact_time(cfg: &Config, d: f64) -> f64 {
    let mat = material(cfg);
    let r = 0.5 * d;
    let m = cfg.particles.min_density() * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let v = cfg.time.max_impact_speed;
    let tc_pair = hertz_contact_time(0.5 * r, 0.5 * m, mat.e_eff_pair(), v);
    let (ew, _) = mat.wall_moduli(cfg.contact.wall == WallKind::Rigid);
    let tc_wall = hertz_contact_time(r, m, ew, v);
    tc_pair.min(tc_wall)
}

/// Refuse a time step that resolves the stiffest contact in too few steps.
pub fn check_dt(cfg: &Config, min_diameter: f64) -> Result<f64, InputError> {
    let v = cfg.time.max_impact_speed;
    let tc = contact_time(cfg, min_diameter);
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

pub(crate) fn check_finite(st: &State) -> Option<String> {
    for i in 0..st.len() {
        let (p, v, w) = (st.pos[i], st.vel[i], st.omega[i]);
        if !(p.is_finite() && v.is_finite() && w.is_finite()) {
            return Some(format!(
                "particle {} has non-finite values: position {p:?}, velocity {v:?}, angular velocity {w:?}",
                st.id_of(i)
            ));
        }
    }
    None
}

pub(crate) fn guard(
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
        // particles by id (the rows of the outputs), not by slot
        let id = st.id_of(i);
        let who = match j {
            Some(j) => format!("particles {id} and {}", st.id_of(j)),
            None => format!("particle {id} and the wall"),
        };
        return Err(blow(format!(
            "overlap of {who} is {:.3e} m = {:.4} d50 > guard.max_overlap_d50 = {} (velocity of {id}: {:?} m/s); reduce time.dt",
            ov,
            ov / d50,
            cfg.guard.max_overlap_d50,
            st.vel[i]
        )));
    }
    Ok(())
}
