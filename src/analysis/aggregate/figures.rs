//! Figures of the aggregate: Figs. 4a, 4b, 7 and 9 (PNG and SVG).

use std::path::{Path, PathBuf};

use anyhow::Result;

use super::AggregateRow;
use crate::analysis::paper::{self, PUBLISHED_TRANSPORT, WONG_2007_ROUGHNESS};
use crate::analysis::plot::{colors, curve, Figure, Kind, Legend, Panel, Series};
use crate::analysis::stats::{self, PowerLawFit, TransportFit};

/// What the aggregate figures draw.
#[derive(Clone, Copy)]
struct FigInput<'a> {
    out: &'a Path,
    rows: &'a [AggregateRow],
    lin: Option<&'a TransportFit>,
    nl: Option<&'a TransportFit>,
    rough: Option<&'a PowerLawFit>,
    /// tau_c* of eq. 18 and Fig. 9 (dimensionless).
    tau_c_r: f64,
    /// Brownlie's tau_c* (dimensionless).
    brownlie: f64,
    /// Title mark of scaled runs.
    tag: &'a str,
    /// tau* axis range (dimensionless).
    tmin: f64,
    tmax: f64,
}

/// (x(r), y(r)) of the rows in the fits (`used`) or not, where y is known.
fn points(
    rows: &[AggregateRow],
    y: &dyn Fn(&AggregateRow) -> Option<f64>,
    x: &dyn Fn(&AggregateRow) -> f64,
    used: bool,
) -> Vec<(f64, f64)> {
    rows.iter()
        .filter(|r| r.in_fits == used)
        .filter_map(|r| y(r).map(|v| (x(r), v)))
        .collect()
}

/// The runs as points: "simulations" (in the fits) and, when there are
/// any, "not in fits", at (tau*, y(r)) where y is known.
fn push_runs(p: &mut Panel, rows: &[AggregateRow], y: &dyn Fn(&AggregateRow) -> Option<f64>) {
    let ts = |r: &AggregateRow| r.tau_star;
    p.series.push(Series::new(
        "simulations",
        colors::BLUE,
        Kind::Points(points(rows, y, &ts, true)),
    ));
    let excl = points(rows, y, &ts, false);
    if !excl.is_empty() {
        p.series
            .push(Series::new("not in fits", colors::GREY, Kind::Points(excl)));
    }
}

/// Render a one-panel figure 1000 px wide to `stem`.png and .svg.
fn render_one(p: Panel, stem: &Path) -> Result<Vec<PathBuf>> {
    Figure {
        width: 1000,
        panels: vec![p],
    }
    .render(stem)
}

/// Figs. 4a, 4b, 7 and 9 into `out`; returns the files written.
#[allow(clippy::too_many_arguments)]
pub(super) fn figures(
    out: &Path,
    rows: &[AggregateRow],
    lin: Option<&TransportFit>,
    nl: Option<&TransportFit>,
    rough: Option<&PowerLawFit>,
    tau_c_r: f64,
    brownlie: f64,
    tag: &str,
) -> Result<Vec<PathBuf>> {
    let f = FigInput {
        out,
        rows,
        lin,
        nl,
        rough,
        tau_c_r,
        brownlie,
        tag,
        tmin: 0.04,
        tmax: rows.iter().map(|r| r.tau_star).fold(0.125f64, f64::max) + 0.005,
    };
    let mut files = fig4a(&f)?;
    files.extend(fig4b(&f)?);
    files.extend(fig7(&f)?);
    files.extend(fig9(&f)?);
    Ok(files)
}

/// Fig. 4a: q*^(2/3) vs tau* with the linearised eq. 15 fit.
fn fig4a(f: &FigInput) -> Result<Vec<PathBuf>> {
    let FigInput {
        out,
        lin,
        brownlie,
        tag,
        tmin,
        tmax,
        ..
    } = *f;
    let mut p = Panel::new(
        "Fig. 4a: q*^(2/3) vs tau* (eq. 15, linearised)",
        "tau* (-)",
        "q*^(2/3) (-)",
    );
    p.set_note(tag);
    let q23 = |r: &AggregateRow| (r.q_star >= 0.0).then(|| libm::pow(r.q_star, 2.0 / 3.0));
    push_runs(&mut p, f.rows, &q23);
    if let Some(f) = lin {
        p.series.push(Series::new(
            format!(
                "linearised fit: a_q = {:.3}, tau_c* = {:.4}",
                f.a_q, f.tau_c
            ),
            colors::BLACK,
            Kind::Line(curve(f.tau_c.min(tmin), tmax, 50, |t| {
                libm::pow(f.a_q, 2.0 / 3.0) * (t - f.tau_c)
            })),
        ));
    }
    let pt = paper::PAPER_TRANSPORT;
    p.series.push(Series::new(
        format!("paper: a_q = {}, tau_c* = {}", pt.a_q, pt.tau_c),
        colors::GREEN,
        Kind::Dashed(curve(pt.tau_c, tmax, 50, |t| {
            libm::pow(pt.a_q, 2.0 / 3.0) * (t - pt.tau_c)
        })),
    ));
    p.series.push(Series::new(
        format!("Brownlie tau_c* = {brownlie:.4}"),
        colors::VERMILLION,
        Kind::VLine(brownlie),
    ));
    p.x_range = Some((tmin, tmax));
    p.legend = Legend::UpperLeft;
    render_one(p, &out.join("fig4a_q23_vs_tau"))
}

/// Fig. 4b: q* vs tau* with the fits and the published relations.
fn fig4b(f: &FigInput) -> Result<Vec<PathBuf>> {
    let FigInput {
        out,
        lin,
        nl,
        tag,
        tmin,
        tmax,
        ..
    } = *f;
    let mut p = Panel::new(
        "Fig. 4b: q* vs tau* with published relations",
        "tau* (-)",
        "q* (-)",
    );
    p.set_note(tag);
    let qs = |r: &AggregateRow| Some(r.q_star);
    push_runs(&mut p, f.rows, &qs);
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
    render_one(p, &out.join("fig4b_q_vs_tau"))
}

/// Fig. 7: s_eta/d50 vs tau* with the eq. 18 fit.
fn fig7(f: &FigInput) -> Result<Vec<PathBuf>> {
    let FigInput {
        out,
        rough,
        tag,
        tmax,
        ..
    } = *f;
    let mut p = Panel::new(
        "Fig. 7: bed roughness s_eta/d50 vs tau* (eq. 18)",
        "tau* (-)",
        "s_eta / d50 (-)",
    );
    p.set_note(tag);
    let se = |r: &AggregateRow| r.s_eta_d50;
    push_runs(&mut p, f.rows, &se);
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
    render_one(p, &out.join("fig7_s_eta_vs_tau"))
}

/// Fig. 9: peak entrainment height and 2 s_eta vs tau* - tau_c*.
fn fig9(f: &FigInput) -> Result<Vec<PathBuf>> {
    let FigInput {
        out,
        rows,
        rough,
        tau_c_r,
        tag,
        ..
    } = *f;
    let pts = |y: &dyn Fn(&AggregateRow) -> Option<f64>,
               x: &dyn Fn(&AggregateRow) -> f64,
               used: bool| points(rows, y, x, used);
    let mut p = Panel::new(
        format!(
            "Fig. 9: peak entrainment height and 2 s_eta vs excess Shields stress (tau_c* = {tau_c_r:.4})"
        ),
        "tau* - tau_c* (-)",
        "height above the mean bed / d50 (-)",
    );
    p.set_note(tag);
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
            Kind::Line(curve(1e-3, xmax, 200, |x| 2.0 * f.a * libm::pow(x, f.b))),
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
    render_one(p, &out.join("fig9_entrainment_vs_excess"))
}
