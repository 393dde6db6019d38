//! Across-run analysis: Tables 3 and 4 beside the paper's values, the fits of
//! eqs. 15 and 18, Brownlie's reference Shields number, and Figs. 4a, 4b, 7
//! and 9.

use std::path::Path;

use anyhow::{bail, Context, Result};

mod figures;
pub mod intervals;
mod tables;
pub mod validation;
use serde::{Deserialize, Serialize};

use super::paper;
use super::single::Summary;
use super::stats::{self, PowerLawFit, TransportFit};

/// Options of [`aggregate_with`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AggregateOptions {
    /// Run labels left out of the fits (still tabulated and plotted).
    /// Default `["3a", "3b"]`: the paper fits the 3000-particle runs 1-7.
    pub fit_exclude: Vec<String>,
    /// tau_c* in eq. 18 and on the x axis of Fig. 9. Default (None): the
    /// tau_c* of the linearised eq. 15 fit, as in the paper ("tau_c* is the
    /// reference shear stress derived from the transport data").
    pub tau_c_roughness: Option<f64>,
    /// Write the figures (default true).
    pub figures: bool,
    /// Labels of runs kept from an earlier sweep made with other options:
    /// the tables, figures and warnings say so.
    pub stale: Vec<String>,
}

impl Default for AggregateOptions {
    fn default() -> Self {
        AggregateOptions {
            fit_exclude: vec!["3a".into(), "3b".into()],
            tau_c_roughness: None,
            figures: true,
            stale: Vec::new(),
        }
    }
}

/// One run in the aggregate (Table 3 equivalent).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AggregateRow {
    /// Run label.
    pub label: String,
    /// tau*.
    pub tau_star: f64,
    /// q*_T.
    pub q_star: f64,
    /// Standard deviation of q* over the window.
    pub q_star_std: Option<f64>,
    /// eta (mm).
    pub eta_mm: f64,
    /// s_eta / d50 (moments).
    pub s_eta_d50: Option<f64>,
    /// z~_e / d50 (Gaussian).
    pub z_e_d50: Option<f64>,
    /// s_e / d50 (Gaussian).
    pub s_e_d50: Option<f64>,
    /// z~_e / d50 (Laplace).
    pub z_e_laplace_d50: Option<f64>,
    /// z~_e / s_eta.
    pub z_e_over_s_eta: Option<f64>,
    /// Which entrainment density fits better.
    pub better_fit: Option<String>,
    /// Entrainment events.
    pub events: usize,
    /// Whether the run entered the fits.
    pub in_fits: bool,
    /// The run's scale note.
    pub scale_note: Option<String>,
    /// The run's block-bootstrap intervals (from its summary.json).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intervals: Option<crate::analysis::uncertainty::RunIntervals>,
}

/// The across-run results; written to `aggregate.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Aggregate {
    /// Runs, in the order given.
    pub runs: Vec<AggregateRow>,
    /// Linearised fit of eq. 15 (the paper's method).
    pub transport_linearised: Option<TransportFit>,
    /// Non-linear least-squares fit of eq. 15.
    pub transport_nonlinear: Option<TransportFit>,
    /// Power-law fit of eq. 18.
    pub roughness: Option<PowerLawFit>,
    /// Particle Reynolds number of the (first run's) grains.
    pub re_p: Option<f64>,
    /// Brownlie's reference Shields number.
    pub brownlie_tau_c: Option<f64>,
    /// Distinct scale notes of the runs (non-empty: results are scaled).
    pub scale_notes: Vec<String>,
    /// Anything doubtful.
    pub warnings: Vec<String>,
    /// Files written (relative to the output directory).
    pub files: Vec<String>,
    /// Intervals of the fits propagated from the runs' intervals.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit_intervals: Option<intervals::FitIntervals>,
}

/// [`aggregate_with`] with default options.
pub fn aggregate(summaries: &[(String, Summary)], out_dir: &Path) -> Result<Aggregate> {
    aggregate_with(summaries, out_dir, &AggregateOptions::default())
}

fn rel(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) if b != 0.0 && a.is_finite() => Some((a - b) / b.abs()),
        _ => None,
    }
}

fn num(v: Option<f64>) -> String {
    v.filter(|x| x.is_finite())
        .map_or(String::new(), |x| format!("{x}"))
}

fn md(v: Option<f64>, p: usize) -> String {
    v.filter(|x| x.is_finite())
        .map_or("–".to_string(), |x| format!("{x:.p$}"))
}

fn md_pct(v: Option<f64>) -> String {
    v.filter(|x| x.is_finite())
        .map_or("–".to_string(), |x| format!("{:+.1} %", 100.0 * x))
}

fn pm(v: f64, se: Option<f64>, p: usize) -> String {
    match se {
        Some(s) => format!("{v:.p$} ± {s:.p$}"),
        None => format!("{v:.p$}"),
    }
}

/// Tables 3 and 4 and Figs. 4a, 4b, 7 and 9 from per-run summaries
/// (`(label, summary)`; labels `1`..`7` are matched to the paper's Table 3).
/// Writes into `out_dir`: `table3.{csv,md}`, `table4.{csv,md}`,
/// `aggregate.json` and the figures (PNG and SVG).
pub fn aggregate_with(
    summaries: &[(String, Summary)],
    out_dir: &Path,
    opts: &AggregateOptions,
) -> Result<Aggregate> {
    if summaries.is_empty() {
        bail!("aggregate: no run summaries given");
    }
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))?;
    let mut warnings = Vec::new();
    let mut notes: Vec<String> = Vec::new();
    for (_, s) in summaries {
        if let Some(n) = &s.scale_note {
            if !notes.contains(n) {
                notes.push(n.clone());
            }
        }
    }
    let mut stale = String::new();
    if !opts.stale.is_empty() {
        let w = format!(
            "runs {} were kept from an earlier sweep made with other options (their config.toml differs from what the sweep asks for now); `bedload sweep ... --force` redoes them",
            opts.stale.join(", ")
        );
        stale = format!(" [STALE: {} from other options]", opts.stale.join(", "));
        warnings.push(w);
    }
    let rows: Vec<AggregateRow> = summaries
        .iter()
        .map(|(l, s)| AggregateRow {
            label: l.clone(),
            tau_star: s.run.tau_star,
            q_star: s.transport.q_star_mean,
            q_star_std: s.transport.q_star_std,
            eta_mm: s.bed.eta_mm,
            s_eta_d50: s.bed.s_eta_d50,
            z_e_d50: s.entrainment.z_e_d50,
            s_e_d50: s.entrainment.s_e_d50,
            z_e_laplace_d50: s.entrainment.z_e_laplace_d50,
            z_e_over_s_eta: s.entrainment.z_e_over_s_eta,
            better_fit: s.entrainment.better_fit.clone(),
            events: s.entrainment.events,
            in_fits: !opts.fit_exclude.contains(l),
            scale_note: s.scale_note.clone(),
            intervals: s.intervals.clone(),
        })
        .collect();
    let fit_rows: Vec<&AggregateRow> = rows.iter().filter(|r| r.in_fits).collect();
    // Table 3 and the figures show every run; Table 4 fits only `fit_rows`,
    // so it is marked only for the scaled runs among those
    let tag = scale_tag(rows.iter()) + &stale;
    let fit_tag = scale_tag(fit_rows.iter().copied()) + &stale;
    let tau: Vec<f64> = fit_rows.iter().map(|r| r.tau_star).collect();
    let q: Vec<f64> = fit_rows.iter().map(|r| r.q_star).collect();
    let lin = match stats::fit_eq15_linearised(&tau, &q) {
        Ok(f) => Some(f),
        Err(e) => {
            warnings.push(format!("eq. 15 linearised fit: {e}"));
            None
        }
    };
    let nl = match stats::fit_eq15_nonlinear(&tau, &q, lin.as_ref().map(|l| (l.a_q, l.tau_c))) {
        Ok(f) => Some(f),
        Err(e) => {
            warnings.push(format!("eq. 15 non-linear fit: {e}"));
            None
        }
    };
    let tau_c_r = opts
        .tau_c_roughness
        .or(lin.as_ref().map(|l| l.tau_c))
        .unwrap_or(paper::TAU_C_STAR);
    let (st, ss): (Vec<f64>, Vec<f64>) = fit_rows
        .iter()
        .filter_map(|r| r.s_eta_d50.map(|s| (r.tau_star, s)))
        .unzip();
    let rough = match stats::fit_eq18(&st, &ss, tau_c_r) {
        Ok(f) => {
            if f.excluded > 0 {
                warnings.push(format!(
                    "eq. 18 fit: {} run(s) with tau* <= tau_c* = {tau_c_r:.4} left out",
                    f.excluded
                ));
            }
            Some(f)
        }
        Err(e) => {
            warnings.push(format!("eq. 18 fit: {e}"));
            None
        }
    };
    let first = &summaries[0].1.run;
    let re_p = stats::particle_reynolds(first.d50, first.s, first.g, first.nu);
    let brownlie = stats::brownlie_tau_c(re_p);

    let fit_iv = match intervals::fit_intervals(
        &fit_rows,
        (lin.as_ref(), nl.as_ref(), rough.as_ref()),
        opts.tau_c_roughness,
        tau_c_r,
    ) {
        Ok(f) => Some(f),
        Err(e) => {
            warnings.push(format!("Table 4 intervals: {e}"));
            None
        }
    };

    let mut files = tables::table3(out_dir, &rows, &tag)?;
    files.extend(tables::table4(
        out_dir,
        (lin.as_ref(), nl.as_ref(), rough.as_ref()),
        (tau_c_r, brownlie, re_p),
        &fit_rows,
        &fit_tag,
        fit_iv.as_ref(),
    )?);

    if opts.figures {
        files.extend(figures::figures(
            out_dir,
            &rows,
            lin.as_ref(),
            nl.as_ref(),
            rough.as_ref(),
            tau_c_r,
            brownlie,
            &tag,
        )?);
    }

    let mut agg = Aggregate {
        runs: rows,
        transport_linearised: lin,
        transport_nonlinear: nl,
        roughness: rough,
        re_p: Some(re_p),
        brownlie_tau_c: Some(brownlie),
        scale_notes: notes,
        warnings,
        files: files
            .iter()
            .map(|p| p.strip_prefix(out_dir).unwrap_or(p).display().to_string())
            .collect(),
        fit_intervals: fit_iv,
    };
    agg.files.push("aggregate.json".into());
    let p = out_dir.join("aggregate.json");
    std::fs::write(&p, serde_json::to_string_pretty(&agg)?)
        .with_context(|| format!("cannot write {}", p.display()))?;
    Ok(agg)
}

/// The SCALED mark of a table or figure of `rows`: none when no run is
/// scaled; the note alone when every run is scaled the same way (" [SCALED:
/// N/10, T/10]"); else each scaled run's label with its note, so that a
/// table of full-length runs with one shortened run says which it is.
fn scale_tag<'a>(rows: impl Iterator<Item = &'a AggregateRow>) -> String {
    let (mut total, mut scaled) = (0, Vec::<(&str, &str)>::new());
    for r in rows {
        total += 1;
        if let Some(n) = &r.scale_note {
            scaled.push((&r.label, n));
        }
    }
    if scaled.is_empty() {
        return String::new();
    }
    let same = scaled.iter().all(|s| s.1 == scaled[0].1);
    if scaled.len() == total && same {
        return format!(" [SCALED: {}]", scaled[0].1);
    }
    let parts: Vec<String> = scaled
        .iter()
        .map(|(l, n)| format!("run {l}: {n}"))
        .collect();
    format!(" [SCALED: {}]", parts.join("; "))
}

#[cfg(test)]
mod scale_tag_tests {
    use super::*;

    fn row(label: &str, note: Option<&str>) -> AggregateRow {
        AggregateRow {
            label: label.into(),
            tau_star: 0.1,
            q_star: 0.03,
            q_star_std: None,
            eta_mm: 30.0,
            s_eta_d50: None,
            z_e_d50: None,
            s_e_d50: None,
            z_e_laplace_d50: None,
            z_e_over_s_eta: None,
            better_fit: None,
            events: 0,
            in_fits: true,
            scale_note: note.map(String::from),
            intervals: None,
        }
    }

    /// Unmarked without scaled runs; the bare note when all are scaled
    /// alike; the run named when only some are (a full-length Table 2 with
    /// a shortened 3a: Table 3 names 3a, Table 4 fitted without it is bare).
    #[test]
    fn the_scaled_mark_names_the_runs_it_concerns() {
        let full = [row("1", None), row("3", None)];
        assert_eq!(scale_tag(full.iter()), "");
        let short = [row("1", Some("T/10")), row("3", Some("T/10"))];
        assert_eq!(scale_tag(short.iter()), " [SCALED: T/10]");
        let mixed = [row("1", None), row("3", None), row("3a", Some("T = 10 s"))];
        assert_eq!(scale_tag(mixed.iter()), " [SCALED: run 3a: T = 10 s]");
        assert_eq!(scale_tag(mixed[..2].iter()), "");
    }
}
