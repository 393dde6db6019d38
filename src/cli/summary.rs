//! The bed level of a finished run as the analysis defines it, for the
//! summary printed by `bedload run` and `bedload resume`.

use bedload::analysis::single::{bed_surface, threshold_velocity, window_frames};
use bedload::analysis::{paper, AnalysisParams, RunData};
use std::path::Path;

/// eta (m): the mean over the statistics window [t_s, t_s + T] and over
/// columns of about 2 d50 of the top of the highest stationary
/// (u_x < u_th), non-fixed grain: `bedload analyze`'s definition, with its
/// defaults. `None` without snapshots or frames in the window.
pub fn eta(dir: &Path) -> Option<f64> {
    let run = RunData::load(dir).ok()?;
    let m = &run.manifest;
    let params = AnalysisParams::default();
    let frames = window_frames(
        &run.time,
        m.spinup,
        m.spinup + m.duration,
        m.output_interval,
    );
    if frames.is_empty() {
        return None;
    }
    let (_, u_th) = threshold_velocity(
        m.u_tau,
        paper::TAU_C_STAR,
        m.rho_s,
        m.rho_f,
        m.g,
        m.d50_nominal,
        paper::A_U,
    );
    let bed = bed_surface(&run, frames, u_th, params.column_size_d50);
    (!bed.z_top.is_empty()).then(|| bed.z_top.iter().sum::<f64>() / bed.z_top.len() as f64)
}

/// The summary line for eta, or a line saying why there is none.
pub fn bed_surface_line(dir: &Path) -> String {
    match eta(dir) {
        Some(e) => format!(
            "bed surface eta    {:.2} mm (as `bedload analyze`: mean top of the highest stationary grain per 2 d50 column over t_s..t_s+T; compare this with the paper's eta)\n",
            e * 1e3
        ),
        None => "bed surface eta    - (needs snapshots and frames in t_s..t_s+T; see `bedload analyze`)\n".into(),
    }
}

/// The run summary with the eta line after the tracker's z_bed.
pub fn with_eta(text: &str, dir: &Path) -> String {
    let line = bed_surface_line(dir);
    match text.find("tracker z_bed") {
        Some(i) => {
            let end = text[i..]
                .find('\n')
                .map(|k| i + k + 1)
                .unwrap_or(text.len());
            format!("{}{line}{}", &text[..end], &text[end..])
        }
        None => format!("{text}{line}"),
    }
}
