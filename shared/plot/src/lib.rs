//! Figures for uavmp's reports: a figure is a grid of panels, each with lines, markers and
//! circles in data coordinates; the same description is drawn to SVG and to PNG (plotters,
//! with the DejaVu Sans font embedded so that no system font is needed).

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// An RGB colour.
pub type Colour = (u8, u8, u8);

pub const BLUE: Colour = (31, 119, 180);
pub const ORANGE: Colour = (255, 127, 14);
pub const GREEN: Colour = (44, 160, 44);
pub const RED: Colour = (214, 39, 40);
pub const PURPLE: Colour = (148, 103, 189);
pub const BROWN: Colour = (140, 86, 75);
pub const PINK: Colour = (227, 119, 194);
pub const GREY: Colour = (127, 127, 127);
/// A palette for series drawn side by side.
pub const PALETTE: [Colour; 8] = [BLUE, ORANGE, GREEN, RED, PURPLE, BROWN, PINK, GREY];

#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    pub label: Option<String>,
    pub colour: Colour,
    pub points: Vec<(f64, f64)>,
    pub dashed: bool,
    pub width: u32,
}

impl Line {
    pub fn new(points: Vec<(f64, f64)>, colour: Colour) -> Self {
        Line {
            label: None,
            colour,
            points,
            dashed: false,
            width: 2,
        }
    }
    pub fn label(mut self, l: impl Into<String>) -> Self {
        self.label = Some(l.into());
        self
    }
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    Square,
    Circle,
    HollowCircle,
    Cross,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Markers {
    pub label: Option<String>,
    pub colour: Colour,
    pub shape: Shape,
    pub points: Vec<(f64, f64)>,
}

/// A circle of a radius in data units (equal-aspect panels only look round).
#[derive(Debug, Clone, PartialEq)]
pub struct Disc {
    pub centre: (f64, f64),
    pub radius: f64,
    pub colour: Colour,
    pub filled: bool,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub lines: Vec<Line>,
    pub markers: Vec<Markers>,
    pub discs: Vec<Disc>,
    /// Same scale on both axes (plan views).
    pub equal_aspect: bool,
    /// Names of x = 0, 1, 2, … for categorical axes.
    pub x_categories: Option<Vec<String>>,
    /// Fixed y range; data range (with a margin) when absent.
    pub y_range: Option<(f64, f64)>,
}

/// A grid of panels, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    pub title: String,
    pub rows: usize,
    pub cols: usize,
    pub panels: Vec<Panel>,
    pub width: u32,
    pub height: u32,
}

#[derive(Debug, thiserror::Error)]
#[error("figure {path}: {message}")]
pub struct PlotError {
    pub path: String,
    pub message: String,
}

const FONT: &str = "sans-serif";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is embedded, valid TTF; a failure here would be a packaging bug.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
    });
}

fn rgb(c: Colour) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

fn data_range(p: &Panel) -> ((f64, f64), (f64, f64)) {
    let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
    let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
    let mut add = |x: f64, y: f64| {
        if x.is_finite() && y.is_finite() {
            xs = (xs.0.min(x), xs.1.max(x));
            ys = (ys.0.min(y), ys.1.max(y));
        }
    };
    for l in &p.lines {
        l.points.iter().for_each(|&(x, y)| add(x, y));
    }
    for m in &p.markers {
        m.points.iter().for_each(|&(x, y)| add(x, y));
    }
    for d in &p.discs {
        add(d.centre.0 - d.radius, d.centre.1 - d.radius);
        add(d.centre.0 + d.radius, d.centre.1 + d.radius);
    }
    if !xs.0.is_finite() {
        xs = (0.0, 1.0);
        ys = (0.0, 1.0);
    }
    let pad = |r: (f64, f64)| {
        let w = (r.1 - r.0).abs().max(1e-9);
        (r.0 - 0.05 * w, r.1 + 0.05 * w)
    };
    let (mut xs, mut ys) = (pad(xs), pad(ys));
    if let Some(c) = &p.x_categories {
        xs = (-0.5, c.len() as f64 - 0.5);
    }
    if let Some(r) = p.y_range {
        ys = r;
    }
    (xs, ys)
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<(), String> {
    let ((mut x0, mut x1), (mut y0, mut y1)) = data_range(p);
    let (w, h) = area.dim_in_pixel();
    if p.equal_aspect {
        // Widen the narrower range so that a metre is as long on both axes.
        let (pw, ph) = ((w as f64 - 90.0).max(1.0), (h as f64 - 80.0).max(1.0));
        let sx = (x1 - x0) / pw;
        let sy = (y1 - y0) / ph;
        if sx > sy {
            let c = 0.5 * (y0 + y1);
            let half = 0.5 * sx * ph;
            (y0, y1) = (c - half, c + half);
        } else {
            let c = 0.5 * (x0 + x1);
            let half = 0.5 * sy * pw;
            (x0, x1) = (c - half, c + half);
        }
    }
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FONT, 18))
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    let cats = p.x_categories.clone();
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14));
    let fmt = move |x: &f64| match &cats {
        Some(c) => {
            let k = x.round();
            if (x - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < c.len() {
                c[k as usize].clone()
            } else {
                String::new()
            }
        }
        None => format!("{}", (x * 1000.0).round() / 1000.0),
    };
    if let Some(c) = &p.x_categories {
        mesh.x_labels(c.len() * 2 + 1);
    }
    mesh.x_label_formatter(&fmt)
        .draw()
        .map_err(|e| e.to_string())?;
    for d in &p.discs {
        // A polygon in data coordinates keeps the circle exact on any aspect.
        let pts: Vec<(f64, f64)> = (0..=72)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 72.0;
                (
                    d.centre.0 + d.radius * a.cos(),
                    d.centre.1 + d.radius * a.sin(),
                )
            })
            .collect();
        if d.filled {
            chart
                .draw_series(std::iter::once(Polygon::new(
                    pts.clone(),
                    rgb(d.colour).mix(0.25).filled(),
                )))
                .map_err(|e| e.to_string())?;
        }
        chart
            .draw_series(std::iter::once(PathElement::new(
                pts,
                rgb(d.colour).stroke_width(1),
            )))
            .map_err(|e| e.to_string())?;
    }
    let mut labelled = false;
    for l in &p.lines {
        let style = rgb(l.colour).stroke_width(l.width);
        let series = if l.dashed {
            chart
                .draw_series(DashedLineSeries::new(l.points.iter().copied(), 6, 4, style))
                .map_err(|e| e.to_string())?
        } else {
            chart
                .draw_series(LineSeries::new(l.points.iter().copied(), style))
                .map_err(|e| e.to_string())?
        };
        if let Some(label) = &l.label {
            let c = rgb(l.colour);
            series.label(label.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
            });
            labelled = true;
        }
    }
    for m in &p.markers {
        let c = rgb(m.colour);
        let pts = m.points.iter().copied();
        let label = m.label.clone();
        // One concrete element type per shape (plotters' dynamic elements need 'static backends).
        macro_rules! series {
            ($elem:expr, $legend:expr) => {{
                let s = chart
                    .draw_series(pts.map($elem))
                    .map_err(|e| e.to_string())?;
                if let Some(l) = &label {
                    s.label(l.as_str()).legend($legend);
                    labelled = true;
                }
            }};
        }
        match m.shape {
            Shape::Square => series!(
                |q| EmptyElement::at(q) + Rectangle::new([(-5, -5), (5, 5)], c.filled()),
                move |(x, y)| Rectangle::new([(x + 4, y - 4), (x + 12, y + 4)], c.filled())
            ),
            Shape::Circle => series!(
                |q| Circle::new(q, 4, c.filled()),
                move |(x, y)| Circle::new((x + 9, y), 4, c.filled())
            ),
            Shape::HollowCircle => {
                series!(|q| Circle::new(q, 5, c.stroke_width(2)), move |(x, y)| {
                    Circle::new((x + 9, y), 5, c.stroke_width(2))
                })
            }
            Shape::Cross => series!(|q| Cross::new(q, 4, c.stroke_width(2)), move |(x, y)| {
                Cross::new((x + 9, y), 4, c.stroke_width(2))
            }),
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .label_font((FONT, 12))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK.mix(0.3))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, f: &Figure) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let body = if f.title.is_empty() {
        root.clone()
    } else {
        root.titled(&f.title, (FONT, 22))
            .map_err(|e| e.to_string())?
    };
    let areas = body.split_evenly((f.rows.max(1), f.cols.max(1)));
    for (area, p) in areas.iter().zip(&f.panels) {
        draw_panel(area, p)?;
    }
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}

/// Writes `stem.svg` and `stem.png`; returns both paths.
pub fn write(f: &Figure, stem: &Path) -> Result<(PathBuf, PathBuf), PlotError> {
    register_font();
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    let err = |p: &Path, m: String| PlotError {
        path: p.display().to_string(),
        message: m,
    };
    draw(
        SVGBackend::new(&svg, (f.width, f.height)).into_drawing_area(),
        f,
    )
    .map_err(|m| err(&svg, m))?;
    draw(
        BitMapBackend::new(&png, (f.width, f.height)).into_drawing_area(),
        f,
    )
    .map_err(|m| err(&png, m))?;
    Ok((svg, png))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_both_files() {
        let dir = std::env::temp_dir().join(format!("uavmp-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = Figure {
            title: "test".into(),
            rows: 1,
            cols: 2,
            width: 800,
            height: 400,
            panels: vec![
                Panel {
                    title: "plan".into(),
                    x_label: "x km".into(),
                    y_label: "y km".into(),
                    equal_aspect: true,
                    lines: vec![Line::new(vec![(0.0, 0.0), (3.0, 4.0)], BLUE).label("path")],
                    markers: vec![Markers {
                        label: Some("entry".into()),
                        colour: RED,
                        shape: Shape::Square,
                        points: vec![(0.0, 0.0)],
                    }],
                    discs: vec![Disc {
                        centre: (1.0, 1.0),
                        radius: 0.5,
                        colour: RED,
                        filled: true,
                    }],
                    ..Panel::default()
                },
                Panel {
                    title: "classes".into(),
                    x_categories: Some(vec!["A".into(), "B".into()]),
                    lines: vec![Line::new(vec![(0.0, 1.0), (1.0, 2.0)], GREEN).dashed()],
                    ..Panel::default()
                },
            ],
        };
        let (svg, png) = write(&f, &dir.join("fig")).unwrap();
        let svg_text = std::fs::read_to_string(svg).unwrap();
        assert!(svg_text.starts_with("<svg") && svg_text.contains("plan"));
        let bytes = std::fs::read(png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
    }
}
