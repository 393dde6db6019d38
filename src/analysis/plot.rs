//! A small figure description rendered with plotters to both PNG (through
//! [`super::png`]) and SVG, with the bundled DejaVu Sans font so that no
//! system font is needed.

use std::fmt::Display;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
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
    pub x_label: String,
    pub y_label: String,
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    pub series: Vec<Series>,
    pub legend: Legend,
}

impl Panel {
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Panel {
            height: 600,
            title: title.into(),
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

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<()> {
    let ((x0, x1), (y0, y1)) = ranges(p);
    // Shrink long titles (e.g. with a SCALED note) to fit the panel width.
    let width = area.dim_in_pixel().0 as f64;
    let chars = p.title.chars().count().max(1) as f64;
    let title_size = (20.0f64).min((width - 24.0) / (0.56 * chars)).max(9.0);
    let mut chart = pe(ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", title_size))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(80)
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
    let mut any_label = false;
    for s in &p.series {
        let c = s.color;
        let anno = match &s.kind {
            Kind::Line(v) => Some(pe(chart.draw_series(LineSeries::new(
                v.iter().copied().filter(finite),
                c.stroke_width(2),
            )))?),
            Kind::Dashed(v) => {
                let pts: Vec<(f64, f64)> = v.iter().copied().filter(finite).collect();
                Some(pe(chart.draw_series(DashedLineSeries::new(
                    pts,
                    8,
                    5,
                    c.stroke_width(2),
                )))?)
            }
            Kind::Points(v) => Some(pe(chart.draw_series(
                v.iter()
                    .copied()
                    .filter(finite)
                    .map(|q| Circle::new(q, 5, c.filled())),
            ))?),
            Kind::ErrorBars(v) => Some(pe(chart.draw_series(
                v.iter()
                    .filter(|q| q.0.is_finite() && q.1.is_finite() && q.2.is_finite())
                    .map(|&(x, a, b)| PathElement::new(vec![(x, a), (x, b)], c.stroke_width(1))),
            ))?),
            Kind::Circles(v) => Some(pe(chart.draw_series(v.iter().map(|&(x, y, r)| {
                let rp = ((r * px_per_x).round() as i32).max(1);
                EmptyElement::at((x, y))
                    + Circle::new((0, 0), rp, c.mix(0.75).filled())
                    + Circle::new((0, 0), rp, BLACK.mix(0.6).stroke_width(1))
            })))?),
            Kind::VLine(x) => Some(pe(chart.draw_series(DashedLineSeries::new(
                vec![(*x, y0), (*x, y1)],
                6,
                6,
                c.stroke_width(2),
            )))?),
        };
        if let (Some(a), Some(l)) = (anno, &s.label) {
            any_label = true;
            let dashed = matches!(s.kind, Kind::Dashed(_) | Kind::VLine(_));
            let point = matches!(s.kind, Kind::Points(_) | Kind::Circles(_));
            let (seg, dot): (ShapeStyle, ShapeStyle) = if point {
                (c.mix(0.0).into(), c.filled())
            } else {
                (c.stroke_width(2), c.mix(0.0).filled())
            };
            let gap = if dashed { 3 } else { 0 };
            a.label(l.as_str()).legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (10 - gap, 0)], seg)
                    + PathElement::new(vec![(10 + gap, 0), (20, 0)], seg)
                    + Circle::new((10, 0), 5, dot)
            });
        }
    }
    let pos = match p.legend {
        Legend::UpperLeft => Some(SeriesLabelPosition::UpperLeft),
        Legend::UpperRight => Some(SeriesLabelPosition::UpperRight),
        Legend::LowerRight => Some(SeriesLabelPosition::LowerRight),
        Legend::None => None,
    };
    if let (true, Some(pos)) = (any_label, pos) {
        pe(chart
            .configure_series_labels()
            .position(pos)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw())?;
    }
    Ok(())
}

fn draw_figure<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure) -> Result<()> {
    pe(root.fill(&WHITE))?;
    let mut rest = root.clone();
    for (i, p) in fig.panels.iter().enumerate() {
        if i + 1 < fig.panels.len() {
            let (top, bottom) = rest.split_vertically(p.height);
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
        self.panels.iter().map(|p| p.height).sum::<u32>().max(1)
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
