//! Across-run analysis: Tables 3 and 4 beside the paper's values, the fits of
//! eqs. 15 and 18, Brownlie's reference Shields number, and Figs. 4a, 4b, 7
//! and 9.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use super::paper::{self, PUBLISHED_TRANSPORT, WONG_2007_ROUGHNESS};
use super::plot::{colors, curve, Figure, Kind, Legend, Panel, Series};
use super::single::{write_csv, Summary};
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
}

impl Default for AggregateOptions {
    fn default() -> Self {
        AggregateOptions {
            fit_exclude: vec!["3a".into(), "3b".into()],
            tau_c_roughness: None,
            figures: true,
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
    let tag = if notes.is_empty() {
        String::new()
    } else {
        format!(" [SCALED: {}]", notes.join("; "))
    };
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
        })
        .collect();
    let fit_rows: Vec<&AggregateRow> = rows.iter().filter(|r| r.in_fits).collect();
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

    let mut files: Vec<PathBuf> = Vec::new();

    // ---- Table 3
    let header = [
        "run",
        "tau_star",
        "tau_star_paper",
        "q_star",
        "q_star_std",
        "q_star_paper",
        "q_star_rel_diff",
        "eta_mm",
        "eta_mm_paper",
        "eta_rel_diff",
        "s_eta_d50",
        "s_eta_d50_paper",
        "s_eta_rel_diff",
        "z_e_d50",
        "z_e_d50_paper",
        "z_e_rel_diff",
        "s_e_d50",
        "s_e_d50_paper",
        "s_e_rel_diff",
        "z_e_laplace_d50",
        "z_e_over_s_eta",
        "z_e_over_s_eta_paper",
        "better_fit",
        "events",
        "in_fits",
        "scale_note",
    ];
    let mut csv = Vec::new();
    let mut mdt = String::new();
    let _ = writeln!(mdt, "# Table 3: bed surface statistics{tag}\n");
    let _ = writeln!(
        mdt,
        "Hatted quantities are divided by d50; z~ < 0 is above the mean bed. \
         Paper values (Table 3 of Ghasemi et al.) in brackets, relative difference after.\n"
    );
    let _ = writeln!(
        mdt,
        "| run | tau* | q* [paper] (diff) | eta mm [paper] (diff) | s_eta/d50 [paper] (diff) | z~_e/d50 [paper] (diff) | s_e/d50 [paper] (diff) | z~_e/s_eta [paper] | better fit | events |"
    );
    let _ = writeln!(mdt, "|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let p = paper::table3_row(&r.label);
        let pv = |f: fn(&paper::Table3Row) -> f64| p.map(f);
        let z_ratio_p = p.map(|p| p.z_e_hat / p.s_eta_hat);
        csv.push(vec![
            r.label.clone(),
            num(Some(r.tau_star)),
            num(pv(|p| p.tau_star)),
            num(Some(r.q_star)),
            num(r.q_star_std),
            num(pv(|p| p.q_star)),
            num(rel(Some(r.q_star), pv(|p| p.q_star))),
            num(Some(r.eta_mm)),
            num(pv(|p| p.eta_mm)),
            num(rel(Some(r.eta_mm), pv(|p| p.eta_mm))),
            num(r.s_eta_d50),
            num(pv(|p| p.s_eta_hat)),
            num(rel(r.s_eta_d50, pv(|p| p.s_eta_hat))),
            num(r.z_e_d50),
            num(pv(|p| p.z_e_hat)),
            num(rel(r.z_e_d50, pv(|p| p.z_e_hat))),
            num(r.s_e_d50),
            num(pv(|p| p.s_e_hat)),
            num(rel(r.s_e_d50, pv(|p| p.s_e_hat))),
            num(r.z_e_laplace_d50),
            num(r.z_e_over_s_eta),
            num(z_ratio_p),
            r.better_fit.clone().unwrap_or_default(),
            r.events.to_string(),
            u8::from(r.in_fits).to_string(),
            r.scale_note.clone().unwrap_or_default().replace(',', ";"),
        ]);
        let cell = |v: Option<f64>, pv: Option<f64>, d: usize| -> String {
            format!("{} [{}] ({})", md(v, d), md(pv, d), md_pct(rel(v, pv)))
        };
        let _ = writeln!(
            mdt,
            "| {}{} | {:.4} | {} | {} | {} | {} | {} | {} [{}] | {} | {} |",
            r.label,
            if r.in_fits { "" } else { " (not in fits)" },
            r.tau_star,
            cell(Some(r.q_star), pv(|p| p.q_star), 4),
            cell(Some(r.eta_mm), pv(|p| p.eta_mm), 2),
            cell(r.s_eta_d50, pv(|p| p.s_eta_hat), 3),
            cell(r.z_e_d50, pv(|p| p.z_e_hat), 2),
            cell(r.s_e_d50, pv(|p| p.s_e_hat), 3),
            md(r.z_e_over_s_eta, 2),
            md(z_ratio_p, 2),
            r.better_fit.as_deref().unwrap_or("–"),
            r.events
        );
    }
    let p = out_dir.join("table3.csv");
    write_csv(&p, &header, &csv)?;
    files.push(p);
    let p = out_dir.join("table3.md");
    std::fs::write(&p, &mdt).with_context(|| format!("cannot write {}", p.display()))?;
    files.push(p);

    // ---- Table 4
    let (ps_aq, ps_tc, ps_ae, ps_be) = paper::TABLE4_SIM;
    let (ex_aq, ex_tc, ex_ae, ex_be) = paper::TABLE4_EXP;
    struct T4 {
        name: &'static str,
        lin: Option<(f64, Option<f64>)>,
        nl: Option<(f64, Option<f64>)>,
        sim: f64,
        exp: f64,
    }
    let t4 = [
        T4 {
            name: "a_q",
            lin: lin.as_ref().map(|f| (f.a_q, f.se_a_q)),
            nl: nl.as_ref().map(|f| (f.a_q, f.se_a_q)),
            sim: ps_aq,
            exp: ex_aq,
        },
        T4 {
            name: "tau_c*",
            lin: lin.as_ref().map(|f| (f.tau_c, f.se_tau_c)),
            nl: nl.as_ref().map(|f| (f.tau_c, f.se_tau_c)),
            sim: ps_tc,
            exp: ex_tc,
        },
        T4 {
            name: "a_eta",
            lin: rough.as_ref().map(|f| (f.a, f.se_a)),
            nl: None,
            sim: ps_ae,
            exp: ex_ae,
        },
        T4 {
            name: "b_eta",
            lin: rough.as_ref().map(|f| (f.b, f.se_b)),
            nl: None,
            sim: ps_be,
            exp: ex_be,
        },
    ];
    let mut csv4 = Vec::new();
    let mut md4 = String::new();
    let _ = writeln!(
        md4,
        "# Table 4: fitted bed-stress dependence (eqs. 15 and 18){tag}\n"
    );
    let _ = writeln!(
        md4,
        "a_q and tau_c* from eq. 15 (linearised: straight line through q*^(2/3) vs tau*, \
         the paper's method; non-linear: Levenberg-Marquardt on q*). a_eta and b_eta from a \
         log-log straight line of eq. 18 with tau_c* = {tau_c_r:.4}. ± is one standard error. \
         Runs in the fits: {}.\n",
        fit_rows
            .iter()
            .map(|r| r.label.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        md4,
        "| quantity | ours (linearised / log-log) | ours (non-linear) | paper (simulations) | diff | Wong et al. 2007 (experiments) | diff |"
    );
    let _ = writeln!(md4, "|---|---|---|---|---|---|---|");
    for t in &t4 {
        let v = t.lin.map(|x| x.0);
        csv4.push(vec![
            t.name.to_string(),
            num(v),
            num(t.lin.and_then(|x| x.1)),
            num(t.nl.map(|x| x.0)),
            num(t.nl.and_then(|x| x.1)),
            num(Some(t.sim)),
            num(rel(v, Some(t.sim))),
            num(Some(t.exp)),
            num(rel(v, Some(t.exp))),
        ]);
        let _ = writeln!(
            md4,
            "| {} | {} | {} | {} | {} | {} | {} |",
            t.name,
            t.lin.map_or("–".into(), |(v, s)| pm(v, s, 4)),
            t.nl.map_or("–".into(), |(v, s)| pm(v, s, 4)),
            t.sim,
            md_pct(rel(v, Some(t.sim))),
            t.exp,
            md_pct(rel(v, Some(t.exp)))
        );
    }
    csv4.push(vec![
        "tau_c*_brownlie".into(),
        num(Some(brownlie)),
        String::new(),
        String::new(),
        String::new(),
        num(Some(paper::BROWNLIE_STANDARD)),
        num(rel(Some(brownlie), Some(paper::BROWNLIE_STANDARD))),
        String::new(),
        String::new(),
    ]);
    let _ = writeln!(
        md4,
        "\nBrownlie's reference Shields number for these grains: {brownlie:.4} \
         (Re_p = {re_p:.0}; the paper's grains: {}).",
        paper::BROWNLIE_STANDARD
    );
    let p = out_dir.join("table4.csv");
    write_csv(
        &p,
        &[
            "quantity",
            "ours",
            "ours_se",
            "ours_nonlinear",
            "ours_nonlinear_se",
            "paper_sim",
            "rel_diff_paper",
            "wong2007_exp",
            "rel_diff_exp",
        ],
        &csv4,
    )?;
    files.push(p);
    let p = out_dir.join("table4.md");
    std::fs::write(&p, &md4).with_context(|| format!("cannot write {}", p.display()))?;
    files.push(p);

    if opts.figures {
        files.extend(figures(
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
    };
    agg.files.push("aggregate.json".into());
    let p = out_dir.join("aggregate.json");
    std::fs::write(&p, serde_json::to_string_pretty(&agg)?)
        .with_context(|| format!("cannot write {}", p.display()))?;
    Ok(agg)
}

#[allow(clippy::too_many_arguments)]
fn figures(
    out: &Path,
    rows: &[AggregateRow],
    lin: Option<&TransportFit>,
    nl: Option<&TransportFit>,
    rough: Option<&PowerLawFit>,
    tau_c_r: f64,
    brownlie: f64,
    tag: &str,
) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let pts =
        |f: &dyn Fn(&AggregateRow) -> Option<f64>, x: &dyn Fn(&AggregateRow) -> f64, used: bool| {
            rows.iter()
                .filter(|r| r.in_fits == used)
                .filter_map(|r| f(r).map(|y| (x(r), y)))
                .collect::<Vec<(f64, f64)>>()
        };
    let tmax = rows.iter().map(|r| r.tau_star).fold(0.125f64, f64::max) + 0.005;
    let tmin = 0.04;

    // Fig. 4a
    let mut p = Panel::new(
        format!("Fig. 4a: q*^(2/3) vs tau* (eq. 15, linearised){tag}"),
        "tau* (-)",
        "q*^(2/3) (-)",
    );
    let q23 = |r: &AggregateRow| (r.q_star >= 0.0).then(|| r.q_star.powf(2.0 / 3.0));
    let ts = |r: &AggregateRow| r.tau_star;
    p.series.push(Series::new(
        "simulations",
        colors::BLUE,
        Kind::Points(pts(&q23, &ts, true)),
    ));
    let excl = pts(&q23, &ts, false);
    if !excl.is_empty() {
        p.series
            .push(Series::new("not in fits", colors::GREY, Kind::Points(excl)));
    }
    if let Some(f) = lin {
        p.series.push(Series::new(
            format!(
                "linearised fit: a_q = {:.3}, tau_c* = {:.4}",
                f.a_q, f.tau_c
            ),
            colors::BLACK,
            Kind::Line(curve(f.tau_c.min(tmin), tmax, 50, |t| {
                f.a_q.powf(2.0 / 3.0) * (t - f.tau_c)
            })),
        ));
    }
    let pt = paper::PAPER_TRANSPORT;
    p.series.push(Series::new(
        format!("paper: a_q = {}, tau_c* = {}", pt.a_q, pt.tau_c),
        colors::GREEN,
        Kind::Dashed(curve(pt.tau_c, tmax, 50, |t| {
            pt.a_q.powf(2.0 / 3.0) * (t - pt.tau_c)
        })),
    ));
    p.series.push(Series::new(
        format!("Brownlie tau_c* = {brownlie:.4}"),
        colors::VERMILLION,
        Kind::VLine(brownlie),
    ));
    p.x_range = Some((tmin, tmax));
    p.legend = Legend::UpperLeft;
    files.extend(
        Figure {
            width: 1000,
            panels: vec![p],
        }
        .render(&out.join("fig4a_q23_vs_tau"))?,
    );

    // Fig. 4b
    let mut p = Panel::new(
        format!("Fig. 4b: q* vs tau* with published relations{tag}"),
        "tau* (-)",
        "q* (-)",
    );
    let qs = |r: &AggregateRow| Some(r.q_star);
    p.series.push(Series::new(
        "simulations",
        colors::BLUE,
        Kind::Points(pts(&qs, &ts, true)),
    ));
    let excl = pts(&qs, &ts, false);
    if !excl.is_empty() {
        p.series
            .push(Series::new("not in fits", colors::GREY, Kind::Points(excl)));
    }
    if let Some(f) = lin {
        p.series.push(Series::new(
            format!(
                "eq. 15 fit (linearised): {:.3} (tau* - {:.4})^1.5",
                f.a_q, f.tau_c
            ),
            colors::BLACK,
            Kind::Line(curve(tmin, tmax, 200, |t| stats::eq15(t, f.a_q, f.tau_c))),
        ));
    }
    if let Some(f) = nl {
        p.series.push(Series::new(
            format!(
                "eq. 15 fit (non-linear): {:.3} (tau* - {:.4})^1.5",
                f.a_q, f.tau_c
            ),
            colors::GREY,
            Kind::Dashed(curve(tmin, tmax, 200, |t| stats::eq15(t, f.a_q, f.tau_c))),
        ));
    }
    let pc = [
        colors::GREEN,
        colors::ORANGE,
        colors::PURPLE,
        colors::VERMILLION,
    ];
    for (rel, c) in PUBLISHED_TRANSPORT.iter().zip(pc) {
        p.series.push(Series::new(
            format!("{}: {} (tau* - {})^1.5", rel.name, rel.a_q, rel.tau_c),
            c,
            Kind::Dashed(curve(tmin, tmax, 200, |t| rel.q_star(t))),
        ));
    }
    p.x_range = Some((tmin, tmax));
    p.legend = Legend::UpperLeft;
    files.extend(
        Figure {
            width: 1000,
            panels: vec![p],
        }
        .render(&out.join("fig4b_q_vs_tau"))?,
    );

    // Fig. 7
    let mut p = Panel::new(
        format!("Fig. 7: bed roughness s_eta/d50 vs tau* (eq. 18){tag}"),
        "tau* (-)",
        "s_eta / d50 (-)",
    );
    let se = |r: &AggregateRow| r.s_eta_d50;
    p.series.push(Series::new(
        "simulations",
        colors::BLUE,
        Kind::Points(pts(&se, &ts, true)),
    ));
    let excl = pts(&se, &ts, false);
    if !excl.is_empty() {
        p.series
            .push(Series::new("not in fits", colors::GREY, Kind::Points(excl)));
    }
    let t0: f64 = 0.06;
    if let Some(f) = rough {
        p.series.push(Series::new(
            format!("eq. 18 fit: {:.3} (tau* - {:.4})^{:.3}", f.a, f.tau_c, f.b),
            colors::BLACK,
            Kind::Line(curve(t0.max(f.tau_c + 1e-4), tmax, 200, |t| {
                stats::eq18(t, f.a, f.b, f.tau_c)
            })),
        ));
    }
    for (rel, c) in [
        (paper::PAPER_ROUGHNESS, colors::GREEN),
        (WONG_2007_ROUGHNESS, colors::ORANGE),
    ] {
        p.series.push(Series::new(
            format!(
                "{}: {} (tau* - {})^{}",
                rel.name, rel.a_eta, rel.tau_c, rel.b_eta
            ),
            c,
            Kind::Dashed(curve(t0.max(rel.tau_c + 1e-4), tmax, 200, |t| rel.s_hat(t))),
        ));
    }
    p.x_range = Some((t0, tmax));
    p.legend = Legend::UpperLeft;
    files.extend(
        Figure {
            width: 1000,
            panels: vec![p],
        }
        .render(&out.join("fig7_s_eta_vs_tau"))?,
    );

    // Fig. 9
    let mut p = Panel::new(
        format!(
            "Fig. 9: peak entrainment height and 2 s_eta vs excess Shields stress (tau_c* = {tau_c_r:.4}){tag}"
        ),
        "tau* - tau_c* (-)",
        "height above the mean bed / d50 (-)",
    );
    let ex = |r: &AggregateRow| r.tau_star - tau_c_r;
    let ze = |r: &AggregateRow| r.z_e_d50.map(|z| -z);
    let s2 = |r: &AggregateRow| r.s_eta_d50.map(|s| 2.0 * s);
    let bars: Vec<(f64, f64, f64)> = rows
        .iter()
        .filter_map(|r| match (r.z_e_d50, r.s_e_d50) {
            (Some(z), Some(s)) => Some((ex(r), -z - s, -z + s)),
            _ => None,
        })
        .collect();
    let mut all = pts(&ze, &ex, true);
    all.extend(pts(&ze, &ex, false));
    p.series.push(Series::new(
        "-z~_e/d50 (Gaussian peak; bars: ± s_e/d50)",
        colors::BLUE,
        Kind::Points(all),
    ));
    p.series
        .push(Series::unlabelled(colors::BLUE, Kind::ErrorBars(bars)));
    let mut all = pts(&s2, &ex, true);
    all.extend(pts(&s2, &ex, false));
    p.series.push(Series::new(
        "2 s_eta/d50",
        colors::ORANGE,
        Kind::Points(all),
    ));
    let xmax = rows.iter().map(ex).fold(0.07f64, f64::max) + 0.005;
    if let Some(f) = rough {
        p.series.push(Series::new(
            "2 x eq. 18 fit",
            colors::BLACK,
            Kind::Line(curve(1e-3, xmax, 200, |x| 2.0 * f.a * x.powf(f.b))),
        ));
    }
    let paper_pts: Vec<(f64, f64)> = paper::TABLE3
        .iter()
        .map(|r| (r.tau_star - paper::TAU_C_STAR, -r.z_e_hat))
        .collect();
    p.series.push(Series::new(
        "paper Table 3: -z~_e/d50 (tau_c* = 0.051)",
        colors::GREY,
        Kind::Points(paper_pts),
    ));
    p.x_range = Some((0.0, xmax));
    p.legend = Legend::LowerRight;
    files.extend(
        Figure {
            width: 1000,
            panels: vec![p],
        }
        .render(&out.join("fig9_entrainment_vs_excess"))?,
    );
    Ok(files)
}
