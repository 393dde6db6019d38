//! Tables 3 and 4 of the aggregate (CSV and Markdown).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::intervals::FitIntervals;
use super::{md, md_pct, num, pm, rel, AggregateRow};
use crate::analysis::paper;
use crate::analysis::single::write_csv;
use crate::analysis::stats::{Interval, PowerLawFit, TransportFit};
use crate::analysis::uncertainty::RunIntervals;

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
    ]
    .into_iter()
    .map(String::from)
    .chain(interval_header())
    .collect::<Vec<_>>();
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
        csv.push(
            vec![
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
            ]
            .into_iter()
            .chain(interval_cells(r, p))
            .collect(),
        );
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
    interval_md(&mut mdt, rows);
    let p = out_dir.join("table3.csv");
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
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
    fit_iv: Option<&FitIntervals>,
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
    let ivs = t4_intervals(fit_iv);
    for (t, (iv_lin, iv_nl)) in t4.iter().zip(ivs) {
        let v = t.lin.map(|x| x.0);
        let lohi = |iv: Option<Interval>| [num(iv.map(|i| i.lo)), num(iv.map(|i| i.hi))];
        let inside = |iv: Option<Interval>| {
            iv.map_or(String::new(), |i| u8::from(i.contains(t.sim)).to_string())
        };
        csv4.push(
            vec![
                t.name.to_string(),
                num(v),
                num(t.lin.and_then(|x| x.1)),
                num(t.nl.map(|x| x.0)),
                num(t.nl.and_then(|x| x.1)),
                num(Some(t.sim)),
                num(rel(v, Some(t.sim))),
                num(Some(t.exp)),
                num(rel(v, Some(t.exp))),
            ]
            .into_iter()
            .chain(lohi(iv_lin))
            .chain(lohi(iv_nl))
            .chain([inside(iv_lin), inside(iv_nl)])
            .collect(),
        );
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
    let mut brow = vec![
        "tau_c*_brownlie".into(),
        num(Some(brownlie)),
        String::new(),
        String::new(),
        String::new(),
        num(Some(paper::BROWNLIE_STANDARD)),
        num(rel(Some(brownlie), Some(paper::BROWNLIE_STANDARD))),
        String::new(),
        String::new(),
    ];
    brow.resize(15, String::new());
    csv4.push(brow);
    let _ = writeln!(
        md4,
        "\nBrownlie's reference Shields number for these grains: {brownlie:.4} \
         (Re_p = {re_p:.0}; the paper's grains: {}).",
        paper::BROWNLIE_STANDARD
    );
    t4_interval_md(&mut md4, fit_iv);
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
            "ours_lo",
            "ours_hi",
            "ours_nonlinear_lo",
            "ours_nonlinear_hi",
            "paper_sim_inside",
            "paper_sim_inside_nonlinear",
        ],
        &csv4,
    )?;
    files.push(p);
    let p = out_dir.join("table4.md");
    std::fs::write(&p, &md4).with_context(|| format!("cannot write {}", p.display()))?;
    files.push(p);

    Ok(files)
}

/// The Table 3 quantities with intervals: (CSV key, Markdown label,
/// decimals, the run's interval, the paper's value).
type IvQuantity = (
    &'static str,
    &'static str,
    usize,
    fn(&RunIntervals) -> Option<Interval>,
    fn(&paper::Table3Row) -> Option<f64>,
);

const IV_QUANTITIES: [IvQuantity; 7] = [
    ("q_star", "q*", 4, |i| i.q_star, |p| Some(p.q_star)),
    ("eta_mm", "eta mm", 2, |i| i.eta_mm, |p| Some(p.eta_mm)),
    (
        "s_eta_d50",
        "s_eta/d50",
        3,
        |i| i.s_eta_d50,
        |p| Some(p.s_eta_hat),
    ),
    ("z_e_d50", "z~_e/d50", 2, |i| i.z_e_d50, |p| Some(p.z_e_hat)),
    ("s_e_d50", "s_e/d50", 3, |i| i.s_e_d50, |p| Some(p.s_e_hat)),
    // the paper gives no Laplace peak
    (
        "z_e_laplace_d50",
        "z~_e/d50 (Laplace)",
        2,
        |i| i.z_e_laplace_d50,
        |_| None,
    ),
    (
        "z_e_over_s_eta",
        "z~_e/s_eta",
        2,
        |i| i.z_e_over_s_eta,
        |p| Some(p.z_e_hat / p.s_eta_hat),
    ),
];

/// The interval columns appended to table3.csv.
fn interval_header() -> Vec<String> {
    let mut h = Vec::new();
    for (k, ..) in IV_QUANTITIES {
        h.push(format!("{k}_lo"));
        h.push(format!("{k}_hi"));
        h.push(format!("{k}_paper_inside"));
    }
    h.extend(
        [
            "block_s",
            "tau_int_q_star_s",
            "tau_int_eta_s",
            "tau_int_s_eta_s",
            "tau_int_events_s",
        ]
        .map(String::from),
    );
    h
}

/// The interval cells of one run (empty where it has none).
fn interval_cells(r: &AggregateRow, p: Option<&paper::Table3Row>) -> Vec<String> {
    let mut c = Vec::new();
    for (_, _, _, f, pf) in IV_QUANTITIES {
        let iv = r.intervals.as_ref().and_then(f);
        c.push(num(iv.map(|i| i.lo)));
        c.push(num(iv.map(|i| i.hi)));
        c.push(match (iv, p.and_then(pf)) {
            (Some(i), Some(v)) => u8::from(i.contains(v)).to_string(),
            _ => String::new(),
        });
    }
    match &r.intervals {
        Some(i) => {
            let t = &i.correlation;
            c.push(num(Some(i.block_s)));
            for s in [t.q_star, t.eta, t.s_eta, t.events] {
                c.push(num(Some(s.tau_int_s)));
            }
        }
        None => c.extend((0..5).map(|_| String::new())),
    }
    c
}

/// The Markdown table of the intervals, appended to table3.md.
fn interval_md(md: &mut String, rows: &[AggregateRow]) {
    let Some(first) = rows.iter().find_map(|r| r.intervals.as_ref()) else {
        return;
    };
    let _ = writeln!(
        md,
        "\n## 95 % block-bootstrap intervals\n\n\
         Percentile intervals from {} circular-block resamples of the window's frames \
         (blocks of 10 integrated correlation times, at most a fifth of the window; \
         docs/analysis.md, \"Intervals\"). A paper value inside the interval is marked ✓.\n",
        first.resamples
    );
    let labels: Vec<&str> = IV_QUANTITIES.iter().map(|q| q.1).collect();
    let _ = writeln!(
        md,
        "| run | {} | block s | tau_int s (q*, eta, s_eta, events) |",
        labels.join(" | ")
    );
    let _ = writeln!(md, "|---|{}---|---|", "---|".repeat(labels.len()));
    for r in rows {
        let Some(i) = &r.intervals else {
            let _ = writeln!(md, "| {} | {}– | – |", r.label, "– | ".repeat(labels.len()));
            continue;
        };
        let p = paper::table3_row(&r.label);
        let cells: Vec<String> = IV_QUANTITIES
            .iter()
            .map(|(_, _, d, f, pf)| match f(i) {
                Some(iv) => format!(
                    "[{:.d$}, {:.d$}]{}",
                    iv.lo,
                    iv.hi,
                    match p.and_then(pf) {
                        Some(v) if iv.contains(v) => " ✓",
                        _ => "",
                    }
                ),
                None => "–".into(),
            })
            .collect();
        let t = &i.correlation;
        let _ = writeln!(
            md,
            "| {} | {} | {:.2}{} | {:.3}, {:.3}, {:.3}, {:.3} |",
            r.label,
            cells.join(" | "),
            i.block_s,
            if i.block_capped { " (capped)" } else { "" },
            t.q_star.tau_int_s,
            t.eta.tau_int_s,
            t.s_eta.tau_int_s,
            t.events.tau_int_s
        );
    }
}

/// (linearised, non-linear) intervals of the four Table 4 rows.
fn t4_intervals(f: Option<&FitIntervals>) -> [(Option<Interval>, Option<Interval>); 4] {
    match f {
        Some(f) => [
            (f.a_q, f.a_q_nonlinear),
            (f.tau_c, f.tau_c_nonlinear),
            (f.a_eta, None),
            (f.b_eta, None),
        ],
        None => [(None, None); 4],
    }
}

/// The Markdown table of the propagated intervals, appended to table4.md.
fn t4_interval_md(md: &mut String, f: Option<&FitIntervals>) {
    let Some(f) = f else {
        return;
    };
    let _ = writeln!(
        md,
        "\n## 95 % intervals propagated from Table 3\n\n\
         Parametric bootstrap ({} resamples): each run's q*, s_eta/d50, z~_e/d50 and s_e/d50 \
         drawn from a normal distribution with its estimate and block-bootstrap standard \
         error, refitted; 2.5 and 97.5 percentiles. A paper value inside is marked ✓.\n",
        f.resamples
    );
    let _ = writeln!(
        md,
        "| quantity | linearised / log-log | non-linear | paper |"
    );
    let _ = writeln!(md, "|---|---|---|---|");
    let (s_aq, s_tc, s_ae, s_be) = paper::TABLE4_SIM;
    let cell = |iv: Option<Interval>, pv: f64| {
        iv.map_or("–".to_string(), |i| {
            format!(
                "[{:.4}, {:.4}]{}",
                i.lo,
                i.hi,
                if i.contains(pv) { " ✓" } else { "" }
            )
        })
    };
    for (name, a, b, pv) in [
        ("a_q", f.a_q, f.a_q_nonlinear, s_aq),
        ("tau_c*", f.tau_c, f.tau_c_nonlinear, s_tc),
        ("a_eta", f.a_eta, None, s_ae),
        ("b_eta", f.b_eta, None, s_be),
    ] {
        let _ = writeln!(md, "| {name} | {} | {} | {pv} |", cell(a, pv), cell(b, pv));
    }
    let sl = |iv: Option<Interval>| {
        iv.map_or("–".to_string(), |i| {
            format!("{:.3} [{:.3}, {:.3}]", i.estimate, i.lo, i.hi)
        })
    };
    let _ = writeln!(
        md,
        "\nTrends with tau* (least-squares slopes): d(z~_e/d50)/d tau* = {}; d(s_e/d50)/d tau* = {}.",
        sl(f.z_e_slope),
        sl(f.s_e_slope)
    );
}
