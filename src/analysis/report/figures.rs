//! The per-run figures: Figs. 3a, 5, 6 and 8 (PNG and SVG).

use std::path::{Path, PathBuf};

use anyhow::Result;

use super::super::plot::{colors, curve, Figure, Kind, Legend, Panel, Series};
use super::super::stats::{self, GaussianFit, Histogram, LaplaceFit};
use super::super::summary::Summary;
use crate::io::rundir::RunData;

#[allow(clippy::too_many_arguments)]
pub(crate) fn fig3a(
    out: &Path,
    run: &RunData,
    q_star: &[f64],
    running: &[f64],
    t_s: f64,
    s: &Summary,
    name: &str,
    tag: &str,
) -> Result<Vec<PathBuf>> {
    let pts: Vec<(f64, f64)> = run
        .time
        .iter()
        .copied()
        .zip(q_star.iter().copied())
        .collect();
    let rm: Vec<(f64, f64)> = run
        .time
        .iter()
        .copied()
        .zip(running.iter().copied())
        .filter(|p| p.1.is_finite())
        .collect();
    let mut p = Panel::new(
        format!(
            "Fig. 3a: transport rate, run {name}, tau* = {:.4}",
            s.run.tau_star
        ),
        "t (s since flow start)",
        "q* (-)",
    );
    p.set_note(tag);
    p.series.push(Series::new(
        "q* per frame (eq. 13)",
        colors::SKY,
        Kind::Line(pts),
    ));
    p.series.push(Series::new(
        format!(
            "running mean from t_s; q*_T = {:.4}",
            s.transport.q_star_mean
        ),
        colors::VERMILLION,
        Kind::Line(rm),
    ));
    p.series.push(Series::new(
        format!("t_s = {t_s} s"),
        colors::BLACK,
        Kind::VLine(t_s),
    ));
    p.legend = Legend::UpperRight;
    Figure {
        width: 1100,
        panels: vec![p],
    }
    .render(&out.join("fig3a_q_star"))
}

/// Histogram points with heights in d50 and density per d50.
fn density_per_d50(h: &Histogram, d50: f64) -> Vec<(f64, f64)> {
    h.centres()
        .iter()
        .zip(&h.density)
        .map(|(c, d)| (c / d50, d * d50))
        .collect()
}

/// A fitted density (per m, of a height in m) drawn one bin beyond the
/// histogram on each side, in d50 units.
fn pdf_curve_per_d50(
    h: &Histogram,
    d50: f64,
    n: usize,
    pdf: impl Fn(f64) -> f64,
) -> Vec<(f64, f64)> {
    curve(h.lo - h.width, h.hi + h.width, n, |x| pdf(x) * d50)
        .into_iter()
        .map(|(x, y)| (x / d50, y))
        .collect()
}

/// A probability-density panel (Figs. 6, 8): the simulated density per d50
/// as points, the note `tag` under the title.
fn density_panel(
    title: String,
    xlabel: &str,
    tag: &str,
    label: String,
    pts: Vec<(f64, f64)>,
) -> Panel {
    let mut p = Panel::new(title, xlabel, "probability density (per d50)");
    p.set_note(tag);
    p.series
        .push(Series::new(label, colors::BLUE, Kind::Points(pts)));
    p
}

pub(crate) fn fig6(
    out: &Path,
    h: &Histogram,
    fit: Option<GaussianFit>,
    s: &Summary,
    name: &str,
    tag: &str,
) -> Result<Vec<PathBuf>> {
    let d50 = s.run.d50;
    let mut p = density_panel(
        format!(
            "Fig. 6: bed heights, run {name}, tau* = {:.4}",
            s.run.tau_star
        ),
        "z~ / d50 (-)   [z~ = eta - z_top; negative above the mean bed]",
        tag,
        format!("simulation ({} samples)", s.bed.samples),
        density_per_d50(h, d50),
    );
    if let Some(g) = fit {
        let c = pdf_curve_per_d50(h, d50, 200, |x| stats::gaussian_pdf(x, g.mean, g.std));
        p.series.push(Series::new(
            format!("Gaussian fit (eq. 4): s_eta/d50 = {:.3}", g.std / d50),
            colors::BLACK,
            Kind::Line(c),
        ));
    }
    p.legend = Legend::UpperRight;
    Figure {
        width: 1000,
        panels: vec![p],
    }
    .render(&out.join("fig6_bed_heights"))
}

pub(crate) fn fig8(
    out: &Path,
    h: &Histogram,
    g: Option<GaussianFit>,
    l: Option<LaplaceFit>,
    s: &Summary,
    name: &str,
    tag: &str,
) -> Result<Vec<PathBuf>> {
    let d50 = s.run.d50;
    let mut p = density_panel(
        format!(
            "Fig. 8: entrainment heights, run {name}, tau* = {:.4}",
            s.run.tau_star
        ),
        "z~ / d50 (-)   [z~ = eta - z at entrainment; negative above the mean bed]",
        tag,
        format!("simulation ({} events)", s.entrainment.events),
        density_per_d50(h, d50),
    );
    if let Some(g) = g {
        let c = pdf_curve_per_d50(h, d50, 200, |x| stats::gaussian_pdf(x, g.mean, g.std));
        p.series.push(Series::new(
            format!(
                "Gaussian (eq. 20b): z~_e/d50 = {:.3}, s_e/d50 = {:.3}",
                g.mean / d50,
                g.std / d50
            ),
            colors::BLACK,
            Kind::Line(c),
        ));
    }
    if let Some(l) = l {
        let c = pdf_curve_per_d50(h, d50, 400, |x| stats::laplace_pdf(x, l.offset, l.scale));
        p.series.push(Series::new(
            format!(
                "exponential (eq. 20a, s = s_eta): z~_e/d50 = {:.3}",
                l.offset / d50
            ),
            colors::VERMILLION,
            Kind::Dashed(c),
        ));
    }
    p.legend = Legend::UpperRight;
    Figure {
        width: 1000,
        panels: vec![p],
    }
    .render(&out.join("fig8_entrainment"))
}

/// A circle (x, y, radius).
type Circle3 = (f64, f64, f64);

/// The circle and its images shifted by the periods `lx` and `ly` (NaN: not
/// periodic in y) that overlap the box [0, lx] x [0, ly].
fn periodic_images(c: Circle3, lx: f64, ly: f64) -> Vec<Circle3> {
    let shifts = |x: f64, l: f64| -> Vec<f64> {
        if l.is_nan() {
            return vec![0.0];
        }
        [-l, 0.0, l]
            .into_iter()
            .filter(|d| x + d + c.2 > 0.0 && x + d - c.2 < l)
            .collect()
    };
    let mut out = Vec::new();
    for dx in shifts(c.0, lx) {
        for dy in shifts(c.1, ly) {
            out.push((c.0 + dx, c.1 + dy, c.2));
        }
    }
    out
}

pub(crate) fn fig5(
    out: &Path,
    run: &RunData,
    k: usize,
    u_th: f64,
    name: &str,
    tag: &str,
) -> Result<Vec<PathBuf>> {
    let m = &run.manifest;
    let mm = 1e3;
    let mut zmax: f64 = 0.0;
    for p in 0..run.n {
        zmax = zmax.max(run.pos_at(k, p)[2] + run.diameter[p]);
    }
    let (lx, ly, zr) = (m.lx * mm, m.ly * mm, zmax * mm);
    // Equal aspect: the same pixels per mm on both axes.
    let scale = (1300.0 / lx).min(700.0 / zr.max(1e-9));
    let width = (scale * lx) as u32 + 110;
    let side_h = (scale * zr) as u32 + 120;
    let top_h = (scale * ly) as u32 + 120;
    let mut order: Vec<usize> = (0..run.n).collect();
    let class = |p: usize| -> usize {
        if run.fixed[p] {
            0
        } else if run.vel_at(k, p)[0] >= u_th {
            2
        } else {
            1
        }
    };
    let names = ["fixed", "stationary (u_x < u_th)", "moving (u_x >= u_th)"];
    let cols = [colors::GREY, colors::BLUE, colors::VERMILLION];
    let n_moving = (0..run.n).filter(|&p| class(p) == 2).count();
    let mut panels = Vec::new();
    for view in 0..2 {
        // side view: far particles (large y) first; top view: low first
        if view == 0 {
            order.sort_by(|&a, &b| run.pos_at(k, b)[1].total_cmp(&run.pos_at(k, a)[1]));
        } else {
            order.sort_by(|&a, &b| run.pos_at(k, a)[2].total_cmp(&run.pos_at(k, b)[2]));
        }
        let mut p = if view == 0 {
            Panel::new(
                format!(
                    "Fig. 5: run {name}, t = {:.2} s, side view (x-z); {} moving, u_th = {:.3} m/s",
                    run.time[k], n_moving, u_th
                ),
                "x (mm, downstream)",
                "z (mm)",
            )
        } else {
            Panel::new("top view (x-y)", "x (mm, downstream)", "y (mm)")
        };
        if view == 0 {
            p.set_note(tag);
        }
        p.height = if view == 0 { side_h } else { top_h };
        p.x_range = Some((0.0, lx));
        p.y_range = Some(if view == 0 { (0.0, zr) } else { (0.0, ly) });
        p.legend = if view == 0 {
            Legend::UpperRight
        } else {
            Legend::None
        };
        // Draw in order, grouping consecutive runs of one class into series
        // (keeps the depth order while colouring by class).
        let mut cur: Option<(usize, Vec<Circle3>)> = None;
        let mut labelled = [false; 3];
        let mut flush = |c: usize, v: Vec<(f64, f64, f64)>, panel: &mut Panel| {
            if labelled[c] {
                panel
                    .series
                    .push(Series::unlabelled(cols[c], Kind::Circles(v)));
            } else {
                labelled[c] = true;
                panel
                    .series
                    .push(Series::new(names[c], cols[c], Kind::Circles(v)));
            }
        };
        for &i in &order {
            let x = run.pos_at(k, i);
            let c = class(i);
            let pt = (
                x[0].rem_euclid(m.lx) * mm,
                if view == 0 {
                    x[2]
                } else {
                    x[1].rem_euclid(m.ly)
                } * mm,
                0.5 * run.diameter[i] * mm,
            );
            if !matches!(&cur, Some((cc, _)) if *cc == c) {
                if let Some((cc, v)) = cur.take() {
                    flush(cc, v, &mut p);
                }
                cur = Some((c, Vec::new()));
            }
            if let Some((_, v)) = &mut cur {
                // periodic images of a grain that crosses the box's edges
                // (x always; y in the top view), clipped by the frame
                let ly_view = if view == 0 { f64::NAN } else { ly };
                v.extend(periodic_images(pt, lx, ly_view));
            }
        }
        if let Some((cc, v)) = cur.take() {
            flush(cc, v, &mut p);
        }
        panels.push(p);
    }
    Figure { width, panels }.render(&out.join("fig5_frame"))
}

#[cfg(test)]
mod tests {
    use super::periodic_images;

    #[test]
    fn a_grain_across_the_periodic_edges_is_drawn_on_both_sides() {
        // inside: itself only
        assert_eq!(periodic_images((30.0, 20.0, 3.0), 60.0, 40.0).len(), 1);
        // across x = 0: also at x + 60
        let v = periodic_images((1.0, 20.0, 3.0), 60.0, 40.0);
        assert_eq!(v, vec![(1.0, 20.0, 3.0), (61.0, 20.0, 3.0)]);
        // across the corner (x = 60, y = 0): four copies
        assert_eq!(periodic_images((59.0, 1.0, 3.0), 60.0, 40.0).len(), 4);
        // side view, not periodic in z: only the x image
        assert_eq!(periodic_images((59.0, 1.0, 3.0), 60.0, f64::NAN).len(), 2);
    }
}
