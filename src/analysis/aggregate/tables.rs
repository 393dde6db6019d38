//! Tables 3 and 4 of the aggregate (CSV and Markdown).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::{md, md_pct, num, pm, rel, AggregateRow};
use crate::analysis::paper;
use crate::analysis::single::write_csv;
use crate::analysis::stats::{PowerLawFit, TransportFit};

/// `table3.csv` and `table3.md`: per-run statistics beside the paper's
/// Table 3; `tag` marks scaled runs in the title.
pub(super) fn table3(out_dir: &Path, rows: &[AggregateRow], tag: &str) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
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
    for r in rows {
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

    Ok(files)
}

/// One row of Table 4: a fitted constant (value, standard error) from the
/// linearised (or log-log) and the non-linear fit, the paper's simulation
/// value and Wong et al.'s experimental one (all dimensionless).
struct T4 {
    name: &'static str,
    lin: Option<(f64, Option<f64>)>,
    nl: Option<(f64, Option<f64>)>,
    sim: f64,
    exp: f64,
}

/// The four rows of Table 4: a_q, tau_c* (eq. 15), a_eta, b_eta (eq. 18).
fn table4_rows(
    lin: Option<&TransportFit>,
    nl: Option<&TransportFit>,
    rough: Option<&PowerLawFit>,
) -> [T4; 4] {
    let (ps_aq, ps_tc, ps_ae, ps_be) = paper::TABLE4_SIM;
    let (ex_aq, ex_tc, ex_ae, ex_be) = paper::TABLE4_EXP;
    [
        T4 {
            name: "a_q",
            lin: lin.map(|f| (f.a_q, f.se_a_q)),
            nl: nl.map(|f| (f.a_q, f.se_a_q)),
            sim: ps_aq,
            exp: ex_aq,
        },
        T4 {
            name: "tau_c*",
            lin: lin.map(|f| (f.tau_c, f.se_tau_c)),
            nl: nl.map(|f| (f.tau_c, f.se_tau_c)),
            sim: ps_tc,
            exp: ex_tc,
        },
        T4 {
            name: "a_eta",
            lin: rough.map(|f| (f.a, f.se_a)),
            nl: None,
            sim: ps_ae,
            exp: ex_ae,
        },
        T4 {
            name: "b_eta",
            lin: rough.map(|f| (f.b, f.se_b)),
            nl: None,
            sim: ps_be,
            exp: ex_be,
        },
    ]
}

/// `table4.csv` and `table4.md`: the fitted constants of eqs. 15 and 18
/// (linearised, non-linear, roughness) beside the paper's and Wong et al.'s;
/// `consts` = (tau_c* of eq. 18, Brownlie's tau_c*, Re_p).
#[allow(clippy::type_complexity)]
pub(super) fn table4(
    out_dir: &Path,
    fits: (
        Option<&TransportFit>,
        Option<&TransportFit>,
        Option<&PowerLawFit>,
    ),
    consts: (f64, f64, f64),
    fit_rows: &[&AggregateRow],
    tag: &str,
) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let (lin, nl, rough) = fits;
    let (tau_c_r, brownlie, re_p) = consts;
    let t4 = table4_rows(lin, nl, rough);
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

    Ok(files)
}
