//! A small figure description rendered with plotters to both PNG (through
//! [`super::png`]) and SVG, with the bundled DejaVu Sans font so that no
//! system font is needed.

use std::fmt::Display;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;

static FONT_OK: OnceLock<bool> = OnceLock::new();

fn ensure_font() -> Result<()> {
    let ok = *FONT_OK.get_or_init(|| {
        plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../../assets/DejaVuSans.ttf"),
        )
        .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(anyhow!(
            "the bundled font assets/DejaVuSans.ttf could not be loaded"
        ))
    }
}

/// Colours used throughout (colour-blind-friendly Okabe-Ito palette).
pub(crate) mod colors {
    use plotters::style::RGBColor;
    pub const BLACK: RGBColor = RGBColor(0, 0, 0);
    pub const BLUE: RGBColor = RGBColor(0, 114, 178);
    pub const ORANGE: RGBColor = RGBColor(230, 159, 0);
    pub const GREEN: RGBColor = RGBColor(0, 158, 115);
    pub const VERMILLION: RGBColor = RGBColor(213, 94, 0);
    pub const PURPLE: RGBColor = RGBColor(204, 121, 167);
    pub const SKY: RGBColor = RGBColor(86, 180, 233);
    pub const GREY: RGBColor = RGBColor(150, 150, 150);
}

/// What a series draws.
#[derive(Debug, Clone)]
pub(crate) enum Kind {
    /// Solid polyline.
    Line(Vec<(f64, f64)>),
    /// Dashed polyline.
    Dashed(Vec<(f64, f64)>),
    /// Filled circle markers.
    Points(Vec<(f64, f64)>),
    /// Vertical error bars (x, low, high).
    ErrorBars(Vec<(f64, f64, f64)>),
    /// Circles (x, y, radius in x-axis units), outlined.
    Circles(Vec<(f64, f64, f64)>),
    /// Dashed vertical line at x.
    VLine(f64),
}

/// One series of a panel.
#[derive(Debug, Clone)]
pub(crate) struct Series {
    pub label: Option<String>,
    pub color: RGBColor,
    pub kind: Kind,
}

impl Series {
    pub fn new(label: impl Into<String>, color: RGBColor, kind: Kind) -> Self {
        Series {
            label: Some(label.into()),
            color,
            kind,
        }
    }
    pub fn unlabelled(color: RGBColor, kind: Kind) -> Self {
        Series {
            label: None,
            color,
            kind,
        }
    }
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Legend {
    UpperLeft,
    UpperRight,
    LowerRight,
    None,
}

/// One chart.
#[derive(Debug, Clone)]
pub(crate) struct Panel {
    pub height: u32,
    pub title: String,
    /// A note under the title in smaller type (e.g. the SCALED mark).
    pub note: Option<String>,
    pub x_label: String,
    pub y_label: String,
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    pub series: Vec<Series>,
    pub legend: Legend,
}

impl Panel {
    /// Set the note line from a title tag such as " [SCALED: ...]" (none
    /// when the tag is blank).
    pub fn set_note(&mut self, tag: &str) {
        let t = tag.trim();
        self.note = (!t.is_empty()).then(|| t.to_string());
    }

    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Panel {
            height: 600,
            title: title.into(),
            note: None,
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_range: None,
            y_range: None,
            series: Vec::new(),
            legend: Legend::UpperLeft,
        }
    }
}

/// A figure: panels stacked vertically.
#[derive(Debug, Clone)]
pub(crate) struct Figure {
    pub width: u32,
    pub panels: Vec<Panel>,
}

fn pe<T, E: Display>(r: Result<T, E>) -> Result<T> {
    r.map_err(|e| anyhow!("plotting: {e}"))
}

fn finite(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite()
}

fn auto_range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo <= 1e-300 {
        let d = if lo.abs() > 0.0 { 0.1 * lo.abs() } else { 1.0 };
        return (lo - d, hi + d);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

fn ranges(p: &Panel) -> ((f64, f64), (f64, f64)) {
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for s in &p.series {
        match &s.kind {
            Kind::Line(v) | Kind::Dashed(v) | Kind::Points(v) => {
                for q in v.iter().filter(|q| finite(q)) {
                    xs.push(q.0);
                    ys.push(q.1);
                }
            }
            Kind::ErrorBars(v) => {
                for &(x, a, b) in v {
                    xs.push(x);
                    ys.push(a);
                    ys.push(b);
                }
            }
            Kind::Circles(v) => {
                for &(x, y, r) in v {
                    xs.extend([x - r, x + r]);
                    ys.extend([y - r, y + r]);
                }
            }
            Kind::VLine(x) => xs.push(*x),
        }
    }
    (
        p.x_range.unwrap_or_else(|| auto_range(xs.into_iter())),
        p.y_range.unwrap_or_else(|| auto_range(ys.into_iter())),
    )
}

/// Outer margin of a panel (pixels).
const MARGIN: i32 = 12;
/// Space for the x and y tick labels and descriptions (pixels).
const X_LABEL_AREA: i32 = 50;
const Y_LABEL_AREA: i32 = 80;
/// Normal title size, the size of the note (subtitle) lines and the legend
/// font (pixels).
const TITLE_SIZE: f64 = 20.0;
const NOTE_SIZE: f64 = 13.0;
const LEGEND_SIZE: f64 = 14.0;
/// Legend geometry (pixels): row height, inner padding, marker width, the
/// gap between a marker and its label, the inset from the plot frame, and
/// the clearance kept between the legend and any drawn datum.
const ROW_H: i32 = 20;
const PAD: i32 = 8;
const MARK_W: i32 = 20;
const MARK_GAP: i32 = 8;
const INSET: i32 = 8;
const CLEAR: i32 = 4;
/// Gap between two legend entries side by side in a band.
const ENTRY_GAP: i32 = 24;

fn text_size(text: &str, size: f64) -> (i32, i32) {
    let (w, h) = ("sans-serif", size).into_font().box_size(text).unwrap_or((
        (0.6 * size * text.chars().count() as f64) as u32,
        size as u32,
    ));
    (w as i32, h as i32)
}

/// Height taken by `titled` for one line of text of `size`.
fn titled_height(text: &str, size: f64) -> i32 {
    let h = text_size(text, size).1;
    h + 2 * (h / 2).min(5)
}

/// The title size: normal unless the title alone is wider than the panel.
fn title_size(title: &str, width: i32) -> f64 {
    let w = text_size(title, TITLE_SIZE).0.max(1) as f64;
    let avail = (width - 2 * MARGIN - 12) as f64;
    (TITLE_SIZE * (avail / w).min(1.0)).max(12.0).floor()
}

/// The note split into lines that fit `width` at [`NOTE_SIZE`].
fn wrap(note: &str, width: i32) -> Vec<String> {
    let avail = width - 2 * MARGIN - 12;
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for w in note.split_whitespace() {
        let cand = if cur.is_empty() {
            w.to_string()
        } else {
            format!("{cur} {w}")
        };
        if !cur.is_empty() && text_size(&cand, NOTE_SIZE).0 > avail {
            lines.push(std::mem::replace(&mut cur, w.to_string()));
        } else {
            cur = cand;
        }
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}

/// Whether a series has anything to draw.
fn has_data(k: &Kind) -> bool {
    match k {
        Kind::Line(v) | Kind::Dashed(v) | Kind::Points(v) => v.iter().any(finite),
        Kind::ErrorBars(v) => v
            .iter()
            .any(|q| q.0.is_finite() && q.1.is_finite() && q.2.is_finite()),
        Kind::Circles(v) => v.iter().any(|q| finite(&(q.0, q.1)) && q.2.is_finite()),
        Kind::VLine(x) => x.is_finite(),
    }
}

/// One legend entry: label, colour, dashed, point marker.
struct Entry {
    label: String,
    color: RGBColor,
    dashed: bool,
    point: bool,
    text_w: i32,
}

/// Legend entries of the labelled series that have data (an empty series
/// gets no entry).
fn entries(p: &Panel) -> Vec<Entry> {
    p.series
        .iter()
        .filter(|s| has_data(&s.kind))
        .filter_map(|s| {
            s.label.as_ref().map(|l| Entry {
                label: l.clone(),
                color: s.color,
                dashed: matches!(s.kind, Kind::Dashed(_) | Kind::VLine(_)),
                point: matches!(s.kind, Kind::Points(_) | Kind::Circles(_)),
                text_w: text_size(l, LEGEND_SIZE).0,
            })
        })
        .collect()
}

/// A rectangle in pixels (x0, y0, x1, y1).
type Rect = (i32, i32, i32, i32);

/// Where a legend goes once the data are known.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Placement {
    Nowhere,
    /// Inside the plot frame, in a corner (0 upper left, 1 upper right,
    /// 2 lower right, 3 lower left) that no datum lies under.
    Corner(usize),
    /// In a band of `rows` rows between the title and the plot frame.
    Band {
        rows: i32,
    },
}

/// The layout of a panel of `width` x `height` pixels (before any band).
struct Layout {
    title_size: f64,
    note: Vec<String>,
    placement: Placement,
}

/// Linear map from data to pixels for a plot frame.
struct Map {
    frame: Rect,
    x: (f64, f64),
    y: (f64, f64),
}

impl Map {
    fn px(&self, q: (f64, f64)) -> (f64, f64) {
        let (fx0, fy0, fx1, fy1) = self.frame;
        (
            fx0 as f64 + (q.0 - self.x.0) / (self.x.1 - self.x.0) * (fx1 - fx0) as f64,
            fy1 as f64 - (q.1 - self.y.0) / (self.y.1 - self.y.0) * (fy1 - fy0) as f64,
        )
    }
}

/// Pixel samples (x, y, half-size) of everything a panel draws.
fn samples(p: &Panel, m: &Map) -> Vec<(f64, f64, f64)> {
    let mut out = Vec::new();
    let seg = |a: (f64, f64), b: (f64, f64), out: &mut Vec<(f64, f64, f64)>| {
        let n = ((b.0 - a.0).hypot(b.1 - a.1) / 2.0).ceil().clamp(1.0, 1e5) as usize;
        for i in 0..=n {
            let t = i as f64 / n as f64;
            out.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1), 1.5));
        }
    };
    let px_per_x = (m.frame.2 - m.frame.0) as f64 / (m.x.1 - m.x.0);
    for s in &p.series {
        match &s.kind {
            Kind::Line(v) | Kind::Dashed(v) => {
                let pts: Vec<(f64, f64)> =
                    v.iter().copied().filter(finite).map(|q| m.px(q)).collect();
                for w in pts.windows(2) {
                    seg(w[0], w[1], &mut out);
                }
                if pts.len() == 1 {
                    out.push((pts[0].0, pts[0].1, 1.5));
                }
            }
            Kind::Points(v) => {
                out.extend(v.iter().copied().filter(finite).map(|q| {
                    let (x, y) = m.px(q);
                    (x, y, 5.0)
                }));
            }
            Kind::ErrorBars(v) => {
                for &(x, a, b) in v {
                    if x.is_finite() && a.is_finite() && b.is_finite() {
                        seg(m.px((x, a)), m.px((x, b)), &mut out);
                    }
                }
            }
            Kind::Circles(v) => {
                out.extend(v.iter().map(|&(x, y, r)| {
                    let (a, b) = m.px((x, y));
                    (a, b, (r * px_per_x).round().max(1.0))
                }));
            }
            Kind::VLine(x) => seg(m.px((*x, m.y.0)), m.px((*x, m.y.1)), &mut out),
        }
    }
    out
}

/// Size (w, h) of a boxed legend of `es`.
fn box_size(es: &[Entry]) -> (i32, i32) {
    let tw = es.iter().map(|e| e.text_w).max().unwrap_or(0);
    (
        2 * PAD + MARK_W + MARK_GAP + tw,
        2 * (PAD - 2) + ROW_H * es.len() as i32,
    )
}

/// The legend box in corner `c` of `frame`.
fn corner_rect(frame: Rect, c: usize, (w, h): (i32, i32)) -> Rect {
    let (fx0, fy0, fx1, fy1) = frame;
    let x = if c == 0 || c == 3 {
        fx0 + INSET
    } else {
        fx1 - INSET - w
    };
    let y = if c <= 1 { fy0 + INSET } else { fy1 - INSET - h };
    (x, y, x + w, y + h)
}

/// Band rows: entries laid out left to right, wrapped at `avail` pixels.
fn band_rows(es: &[Entry], avail: i32) -> Vec<Vec<usize>> {
    let mut rows: Vec<Vec<usize>> = Vec::new();
    let mut w = 0;
    for (i, e) in es.iter().enumerate() {
        let ew = MARK_W + MARK_GAP + e.text_w;
        match rows.last_mut() {
            Some(r) if w + ENTRY_GAP + ew <= avail => {
                r.push(i);
                w += ENTRY_GAP + ew;
            }
            _ => {
                rows.push(vec![i]);
                w = ew;
            }
        }
    }
    rows
}

fn band_height(rows: i32) -> i32 {
    if rows == 0 {
        0
    } else {
        ROW_H * rows + 8
    }
}

/// Lay a panel out: title, note lines, and a legend that hides no datum
/// (the preferred corner, else any free corner, else a band above the
/// plot frame).
fn layout(p: &Panel, width: i32, height: i32) -> Layout {
    let ts = title_size(&p.title, width);
    let note = p
        .note
        .as_deref()
        .map(|n| wrap(n, width))
        .unwrap_or_default();
    let mut top = MARGIN + titled_height(&p.title, ts);
    for l in &note {
        top += titled_height(l, NOTE_SIZE);
    }
    let es = entries(p);
    let pref = match p.legend {
        Legend::UpperLeft => Some(0),
        Legend::UpperRight => Some(1),
        Legend::LowerRight => Some(2),
        Legend::None => None,
    };
    let placement = match pref {
        None => Placement::Nowhere,
        Some(_) if es.is_empty() => Placement::Nowhere,
        Some(c0) => {
            let ((x0, x1), (y0, y1)) = ranges(p);
            let frame = (
                MARGIN + Y_LABEL_AREA,
                top,
                width - MARGIN,
                height - MARGIN - X_LABEL_AREA,
            );
            let m = Map {
                frame,
                x: (x0, x1),
                y: (y0, y1),
            };
            let pts = samples(p, &m);
            let size = box_size(&es);
            let free = |c: usize| {
                let (a, b, cc, d) = corner_rect(frame, c, size);
                let fits = a >= frame.0 && cc <= frame.2 && b >= frame.1 && d <= frame.3;
                fits && !pts.iter().any(|&(x, y, r)| {
                    let r = r + CLEAR as f64;
                    x + r >= a as f64
                        && x - r <= cc as f64
                        && y + r >= b as f64
                        && y - r <= d as f64
                })
            };
            match [c0, 0, 1, 2, 3].into_iter().find(|&c| free(c)) {
                Some(c) => Placement::Corner(c),
                None => Placement::Band {
                    rows: band_rows(&es, width - 2 * MARGIN - Y_LABEL_AREA).len() as i32,
                },
            }
        }
    };
    Layout {
        title_size: ts,
        note,
        placement,
    }
}

/// Extra height a panel needs for a legend band above its plot frame.
fn extra_height(p: &Panel, width: u32) -> u32 {
    match layout(p, width as i32, p.height as i32).placement {
        Placement::Band { rows } => band_height(rows) as u32,
        _ => 0,
    }
}

/// Draw one legend entry with its marker starting at (x, y) (row centre).
fn draw_entry<DB: DrawingBackend>(
    a: &DrawingArea<DB, Shift>,
    e: &Entry,
    x: i32,
    y: i32,
) -> Result<()> {
    let c = e.color;
    let (seg, dot): (ShapeStyle, ShapeStyle) = if e.point {
        (c.mix(0.0).into(), c.filled())
    } else {
        (c.stroke_width(2), c.mix(0.0).filled())
    };
    let gap = if e.dashed { 3 } else { 0 };
    pe(a.draw(&PathElement::new(vec![(x, y), (x + 10 - gap, y)], seg)))?;
    pe(a.draw(&PathElement::new(vec![(x + 10 + gap, y), (x + 20, y)], seg)))?;
    pe(a.draw(&Circle::new((x + 10, y), 5, dot)))?;
    let style = TextStyle::from(("sans-serif", LEGEND_SIZE).into_font())
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    // a Text element, not `draw_text`: the latter offsets by the area's
    // origin while the shapes above take absolute (screen) coordinates, which
    // put the labels of every panel but the first off their place
    pe(a.draw(&Text::new(
        e.label.as_str(),
        (x + MARK_W + MARK_GAP, y),
        style,
    )))?;
    Ok(())
}

/// A circle of radius `r` pixels about (`cx`, `cy`) as a 64-gon (pixels).
fn circle_polygon(cx: i32, cy: i32, r: i32) -> Vec<(f64, f64)> {
    (0..64)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / 64.0;
            (
                cx as f64 + r as f64 * libm::cos(a),
                cy as f64 + r as f64 * libm::sin(a),
            )
        })
        .collect()
}

/// Sutherland-Hodgman clipping of a polygon to the pixel rectangle
/// `(x0, y0, x1, y1)`; returns the clipped polygon in whole pixels.
fn clip_to_frame(poly: &[(f64, f64)], frame: (i32, i32, i32, i32)) -> Vec<(i32, i32)> {
    let (x0, y0, x1, y1) = (
        frame.0 as f64,
        frame.1 as f64,
        frame.2 as f64,
        frame.3 as f64,
    );
    // each edge: inside test and intersection with the segment a-b
    type Edge = (fn(&(f64, f64), f64) -> bool, bool, f64);
    let edges: [Edge; 4] = [
        (|p, v| p.0 >= v, true, x0),
        (|p, v| p.0 <= v, true, x1),
        (|p, v| p.1 >= v, false, y0),
        (|p, v| p.1 <= v, false, y1),
    ];
    let mut out: Vec<(f64, f64)> = poly.to_vec();
    for (inside, vertical, v) in edges {
        let input = std::mem::take(&mut out);
        for (i, b) in input.iter().enumerate() {
            let a = input[(i + input.len() - 1) % input.len()];
            let cut = |a: (f64, f64), b: (f64, f64)| {
                if vertical {
                    let t = (v - a.0) / (b.0 - a.0);
                    (v, a.1 + t * (b.1 - a.1))
                } else {
                    let t = (v - a.1) / (b.1 - a.1);
                    (a.0 + t * (b.0 - a.0), v)
                }
            };
            match (inside(&a, v), inside(b, v)) {
                (true, true) => out.push(*b),
                (true, false) => out.push(cut(a, *b)),
                (false, true) => {
                    out.push(cut(a, *b));
                    out.push(*b);
                }
                (false, false) => {}
            }
        }
        if out.is_empty() {
            break;
        }
    }
    out.iter()
        .map(|p| (p.0.round() as i32, p.1.round() as i32))
        .collect()
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<()> {
    let ((x0, x1), (y0, y1)) = ranges(p);
    let (w, h) = area.dim_in_pixel();
    let band = match layout(p, w as i32, p.height as i32).placement {
        Placement::Band { rows } => band_height(rows),
        _ => 0,
    };
    let lay = layout(p, w as i32, h as i32 - band);
    let mut rest = pe(area
        .margin(MARGIN, MARGIN, MARGIN, MARGIN)
        .titled(&p.title, ("sans-serif", lay.title_size)))?;
    for l in &lay.note {
        rest = pe(rest.titled(l, ("sans-serif", NOTE_SIZE).into_font().color(&BLACK)))?;
    }
    let (band_area, plot_area) = if band > 0 {
        let (b, r) = rest.split_vertically(band);
        (Some(b), r)
    } else {
        (None, rest)
    };
    let mut chart = pe(ChartBuilder::on(&plot_area)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x0..x1, y0..y1))?;
    pe(chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(RGBColor(235, 235, 235))
        .draw())?;
    let px_per_x = {
        let (xr, _) = chart.plotting_area().get_pixel_range();
        (xr.end - xr.start) as f64 / (x1 - x0)
    };
    for s in &p.series {
        let c = s.color;
        match &s.kind {
            Kind::Line(v) => {
                pe(chart.draw_series(LineSeries::new(
                    v.iter().copied().filter(finite),
                    c.stroke_width(2),
                )))?;
            }
            Kind::Dashed(v) => {
                let pts: Vec<(f64, f64)> = v.iter().copied().filter(finite).collect();
                pe(chart.draw_series(DashedLineSeries::new(pts, 8, 5, c.stroke_width(2))))?;
            }
            Kind::Points(v) => {
                pe(chart.draw_series(
                    v.iter()
                        .copied()
                        .filter(finite)
                        .map(|q| Circle::new(q, 5, c.filled())),
                ))?;
            }
            Kind::ErrorBars(v) => {
                pe(chart.draw_series(
                    v.iter()
                        .filter(|q| q.0.is_finite() && q.1.is_finite() && q.2.is_finite())
                        .map(|&(x, a, b)| {
                            PathElement::new(vec![(x, a), (x, b)], c.stroke_width(1))
                        }),
                ))?;
            }
            Kind::Circles(v) => {
                // Circles wholly inside the frame are drawn as circles; those
                // that cross it are clipped to it, so that no grain covers
                // the axes, the tick labels or the next panel's title.
                let (xr, yr) = chart.plotting_area().get_pixel_range();
                let frame = (xr.start, yr.start, xr.end - 1, yr.end - 1);
                let screen = area.use_screen_coord();
                for &(x, y, r) in v {
                    let rp = ((r * px_per_x).round() as i32).max(1);
                    let (cx, cy) = chart.backend_coord(&(x, y));
                    let inside = cx - rp >= frame.0
                        && cy - rp >= frame.1
                        && cx + rp <= frame.2
                        && cy + rp <= frame.3;
                    if inside {
                        pe(chart.draw_series(std::iter::once(
                            EmptyElement::at((x, y))
                                + Circle::new((0, 0), rp, c.mix(0.75).filled())
                                + Circle::new((0, 0), rp, BLACK.mix(0.6).stroke_width(1)),
                        )))?;
                        continue;
                    }
                    let poly = clip_to_frame(&circle_polygon(cx, cy, rp), frame);
                    if poly.len() < 3 {
                        continue;
                    }
                    pe(screen.draw(&Polygon::new(poly.clone(), c.mix(0.75).filled())))?;
                    let mut ring = poly;
                    ring.push(ring[0]);
                    pe(screen.draw(&PathElement::new(ring, BLACK.mix(0.6).stroke_width(1))))?;
                }
            }
            Kind::VLine(x) => {
                pe(chart.draw_series(DashedLineSeries::new(
                    vec![(*x, y0), (*x, y1)],
                    6,
                    6,
                    c.stroke_width(2),
                )))?;
            }
        }
    }
    let es = entries(p);
    let screen = area.use_screen_coord();
    match lay.placement {
        Placement::Nowhere => {}
        Placement::Corner(c) => {
            let (xr, yr) = chart.plotting_area().get_pixel_range();
            let frame = (xr.start, yr.start, xr.end, yr.end);
            let (a, b, cc, d) = corner_rect(frame, c, box_size(&es));
            pe(screen.draw(&Rectangle::new([(a, b), (cc, d)], WHITE.mix(0.85).filled())))?;
            pe(screen.draw(&Rectangle::new([(a, b), (cc, d)], BLACK.stroke_width(1))))?;
            for (i, e) in es.iter().enumerate() {
                draw_entry(
                    &screen,
                    e,
                    a + PAD,
                    b + PAD - 2 + ROW_H * i as i32 + ROW_H / 2,
                )?;
            }
        }
        Placement::Band { .. } => {
            if let Some(ba) = band_area {
                let (xr, _) = chart.plotting_area().get_pixel_range();
                let (_, byr) = ba.get_pixel_range();
                let rows = band_rows(&es, xr.end - xr.start);
                for (j, r) in rows.iter().enumerate() {
                    let y = byr.start + 4 + ROW_H * j as i32 + ROW_H / 2;
                    let mut x = xr.start;
                    for &i in r {
                        draw_entry(&screen, &es[i], x, y)?;
                        x += MARK_W + MARK_GAP + es[i].text_w + ENTRY_GAP;
                    }
                }
            }
        }
    }
    Ok(())
}

fn draw_figure<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure) -> Result<()> {
    pe(root.fill(&WHITE))?;
    let mut rest = root.clone();
    for (i, p) in fig.panels.iter().enumerate() {
        if i + 1 < fig.panels.len() {
            let (top, bottom) = rest.split_vertically(p.height + extra_height(p, fig.width));
            draw_panel(&top, p)?;
            rest = bottom;
        } else {
            draw_panel(&rest, p)?;
        }
    }
    pe(root.present())
}

impl Figure {
    fn height(&self) -> u32 {
        self.panels
            .iter()
            .map(|p| p.height + extra_height(p, self.width))
            .sum::<u32>()
            .max(1)
    }

    /// Write `stem.png` and `stem.svg`; returns both paths.
    pub fn render(&self, stem: &Path) -> Result<Vec<PathBuf>> {
        ensure_font()?;
        let (w, h) = (self.width, self.height());
        let png_path = stem.with_extension("png");
        let svg_path = stem.with_extension("svg");
        let mut buf = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            draw_figure(root, self)?;
        }
        write_png(&png_path, &buf, w, h)
            .with_context(|| format!("cannot write {}", png_path.display()))?;
        {
            let root = SVGBackend::new(&svg_path, (w, h)).into_drawing_area();
            draw_figure(root, self).with_context(|| format!("writing {}", svg_path.display()))?;
        }
        Ok(vec![png_path, svg_path])
    }
}

/// Points of `f` on `n` equal steps over [a, b].
pub(crate) fn curve(a: f64, b: f64, n: usize, f: impl Fn(f64) -> f64) -> Vec<(f64, f64)> {
    (0..=n)
        .map(|i| {
            let x = a + (b - a) * i as f64 / n as f64;
            (x, f(x))
        })
        .collect()
}

/// Write an RGB8 image (`w` x `h` pixels, rows top to bottom) to `path` as
/// PNG with the `png` crate.
fn write_png(path: &Path, rgb: &[u8], w: u32, h: u32) -> Result<()> {
    let file = std::fs::File::create(path)?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panel(series: Vec<Series>, legend: Legend) -> Panel {
        let mut p = Panel::new("t", "x", "y");
        p.x_range = Some((0.0, 1.0));
        p.y_range = Some((0.0, 1.0));
        p.series = series;
        p.legend = legend;
        p
    }

    /// Shoelace area of a polygon (pixels^2).
    fn area(p: &[(i32, i32)]) -> f64 {
        let n = p.len();
        0.5 * (0..n)
            .map(|i| {
                let (a, b) = (p[i], p[(i + 1) % n]);
                (a.0 as f64) * (b.1 as f64) - (b.0 as f64) * (a.1 as f64)
            })
            .sum::<f64>()
            .abs()
    }

    #[test]
    fn a_circle_on_the_frame_is_clipped_to_it() {
        let frame = (100, 100, 500, 400);
        let r = 40;
        let full = std::f64::consts::PI * (r * r) as f64;
        // centred on the left edge: half of it stays, none of it left of x0
        let half = clip_to_frame(&circle_polygon(100, 250, r), frame);
        assert!(half.iter().all(|p| p.0 >= 100 && p.1 >= 100 && p.1 <= 400));
        assert!(
            (area(&half) / full - 0.5).abs() < 0.01,
            "{}",
            area(&half) / full
        );
        // on the corner: a quarter
        let quarter = clip_to_frame(&circle_polygon(500, 400, r), frame);
        assert!((area(&quarter) / full - 0.25).abs() < 0.01);
        // inside: the whole 64-gon (area 64/2 r^2 sin(2 pi/64))
        let whole = clip_to_frame(&circle_polygon(300, 250, r), frame);
        let gon = 32.0 * (r * r) as f64 * (std::f64::consts::TAU / 64.0).sin();
        assert!((area(&whole) - gon).abs() / gon < 0.01);
        // outside: nothing
        assert!(clip_to_frame(&circle_polygon(10, 10, r), frame).is_empty());
    }

    #[test]
    fn a_lower_panel_draws_its_legend_labels_beside_their_markers() {
        ensure_font().unwrap();
        let mk = |h: u32, label: &str| {
            let mut p = panel(
                vec![Series::new(
                    label,
                    colors::BLUE,
                    Kind::Points(vec![(0.5, 0.5)]),
                )],
                Legend::UpperLeft,
            );
            p.height = h;
            p
        };
        let fig = Figure {
            width: 600,
            panels: vec![mk(500, "upper"), mk(300, "lower")],
        };
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (600, fig.height())).into_drawing_area();
            draw_figure(root, &fig).unwrap();
        }
        // the y of the <text> holding `label`, and the cy of the legend
        // marker (the circle of radius 5) just before it
        let at = |label: &str| -> (f64, f64) {
            let i = svg.find(&format!(">\n{label}")).expect("label drawn");
            let head = &svg[..i];
            let num = |s: &str, key: &str| -> f64 {
                let k = s.rfind(key).unwrap() + key.len();
                s[k..].split('"').next().unwrap().parse().unwrap()
            };
            (num(head, " y=\""), num(head, "cy=\""))
        };
        for label in ["upper", "lower"] {
            let (y, cy) = at(label);
            assert_eq!(y, cy, "{label}: text at y = {y}, its marker at {cy}");
        }
        assert!(at("lower").0 > 500.0 && at("lower").0 < fig.height() as f64);
    }

    #[test]
    fn empty_series_get_no_legend_entry() {
        ensure_font().unwrap();
        let p = panel(
            vec![
                Series::new("empty", colors::BLUE, Kind::Points(vec![])),
                Series::new("nan", colors::BLUE, Kind::Points(vec![(f64::NAN, 1.0)])),
                Series::new("one", colors::BLACK, Kind::Points(vec![(0.5, 0.5)])),
            ],
            Legend::UpperLeft,
        );
        let es = entries(&p);
        assert_eq!(es.len(), 1);
        assert_eq!(es[0].label, "one");
        let none = panel(
            vec![Series::new("empty", colors::BLUE, Kind::Points(vec![]))],
            Legend::UpperLeft,
        );
        assert_eq!(layout(&none, 1000, 600).placement, Placement::Nowhere);
    }

    #[test]
    fn legend_avoids_the_data() {
        ensure_font().unwrap();
        // data in the upper left: the preferred corner is taken
        let p = panel(
            vec![Series::new(
                "d",
                colors::BLUE,
                Kind::Points(vec![(0.02, 0.98), (0.5, 0.5)]),
            )],
            Legend::UpperLeft,
        );
        assert_eq!(layout(&p, 1000, 600).placement, Placement::Corner(1));
        // data everywhere near the top: a band above the plot
        let top: Vec<(f64, f64)> = (0..=100).map(|i| (i as f64 / 100.0, 0.97)).collect();
        let bottom: Vec<(f64, f64)> = (0..=100).map(|i| (i as f64 / 100.0, 0.03)).collect();
        let p = panel(
            vec![
                Series::new("top", colors::BLUE, Kind::Line(top)),
                Series::new("bottom", colors::BLUE, Kind::Line(bottom)),
            ],
            Legend::UpperRight,
        );
        assert_eq!(layout(&p, 1000, 600).placement, Placement::Band { rows: 1 });
        assert!(extra_height(&p, 1000) > 0);
    }

    #[test]
    fn long_notes_keep_the_title_size() {
        ensure_font().unwrap();
        let mut p = panel(vec![], Legend::None);
        p.title = "Fig. 9: peak entrainment height".into();
        p.set_note(&format!(" [SCALED: {}]", "t_s and T x 0.05; ".repeat(20)));
        let l = layout(&p, 1000, 600);
        assert_eq!(l.title_size, TITLE_SIZE);
        assert!(l.note.len() > 1);
        assert!(l.note[0].starts_with("[SCALED"));
    }
}
