//! Figures as PNG and SVG (plotters, pure-Rust text through ab_glyph and an embedded font).
//!
//! Trajectory panels in the style of the paper's Fig. 1 (red target, blue shepherd, thin grey
//! others, goal marked), line plots with spread bars or bands (Fig. 2's mean curves,
//! work-precision diagrams, rates against a parameter), and in `maps` heat maps and box
//! plots; each written to `<stem>.png` and `<stem>.svg`.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::error::FileError;

mod maps;

pub use maps::{boxplots, heatmaps, BoxPlot, BoxRow, HeatMap};

/// DejaVu Sans (see `assets/fonts/DejaVuSans-LICENSE.txt`).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font is valid; a failure here would be a build defect.
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("embedded font is not a valid TTF"));
    });
}

pub use crate::style::Rgb;

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// One trajectory panel.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// Target path.
    pub target: Vec<[f64; 2]>,
    /// Shepherd path.
    pub shepherd: Vec<[f64; 2]>,
    /// Paths of the other sheep.
    pub others: Vec<Vec<[f64; 2]>>,
    /// Stop radius around the goal (origin).
    pub stop_radius: f64,
}

/// One curve of a line plot.
#[derive(Debug, Clone, Default)]
pub struct Curve {
    /// Legend label.
    pub label: String,
    /// Colour.
    pub color: Rgb,
    /// How the line is drawn.
    pub dash: Dash,
    /// Draw markers at the points.
    pub markers: bool,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// A vertical bar (low, high) at each point (its spread), or none.
    pub bars: Vec<(f64, f64)>,
    /// A shaded band (low, high) along the curve (an interval), or none.
    pub band: Vec<(f64, f64)>,
    /// A short text by each point (a setting, a value; empty for none), or none.
    pub notes: Vec<String>,
}

/// How a curve's line is drawn: one style per law of a study (the first solid).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Dash {
    /// A solid line.
    #[default]
    Solid,
    /// Long dashes.
    Dashed,
    /// Short dots.
    Dotted,
    /// No line: the points alone (a strip plot).
    Points,
    /// No line and no points: each point's bar alone, drawn wide (intervals, such as the
    /// windows where an outcome holds).
    Bars,
    /// No line: a ring around each point, marking points of other curves (the recommended
    /// cells of a comparison).
    Rings,
}

impl Dash {
    /// The style of the `rank`-th of several (0 solid, 1 dashed, then dotted).
    pub fn for_rank(rank: usize) -> Self {
        match rank {
            0 => Dash::Solid,
            1 => Dash::Dashed,
            _ => Dash::Dotted,
        }
    }
    /// "solid", "dashed" or "dotted", for titles that say which is which.
    pub fn name(&self) -> &'static str {
        match self {
            Dash::Solid => "solid",
            Dash::Dashed => "dashed",
            Dash::Dotted => "dotted",
            Dash::Points => "points",
            Dash::Bars => "bars",
            Dash::Rings => "rings",
        }
    }
}

/// A line plot.
#[derive(Debug, Clone, Default)]
pub struct LinePlot {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// Curves.
    pub curves: Vec<Curve>,
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Something drawable on any backend.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

struct PanelsFigure<'a> {
    panels: &'a [Panel],
    cols: usize,
}

impl Figure for PanelsFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        draw_panels(root, self.panels, self.cols)
    }
}

/// One plot that fills the area it is given.
trait Plot {
    fn draw_in<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

impl Plot for LinePlot {
    fn draw_in<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        draw_lines(area, self)
    }
}

/// Plots side by side, in one row of equal areas.
struct SideBySide<'a, P>(&'a [P]);

impl<P: Plot> Figure for SideBySide<'_, P> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let n = self.0.len().max(1);
        for (area, p) in root.split_evenly((1, n)).iter().zip(self.0) {
            p.draw_in(area)?;
        }
        Ok(())
    }
}

/// Writes `<stem>.png` and `<stem>.svg`, each drawn under a `.partial` name and renamed when
/// complete; returns both paths.
fn both(stem: &Path, size: (u32, u32), fig: &impl Figure) -> Result<Vec<PathBuf>, FileError> {
    register_font();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    // The backends choose the encoding by extension, so the extension stays last.
    let partial = |p: &Path, ext: &str| {
        let name = p.file_stem().map(|s| s.to_string_lossy().into_owned());
        p.with_file_name(format!(".{}.partial.{ext}", name.unwrap_or_default()))
    };
    let failed = |p: &Path, e: &dyn std::fmt::Display| {
        FileError::new("write", p, std::io::Error::other(e.to_string()))
    };
    let (png_tmp, svg_tmp) = (partial(&png, "png"), partial(&svg, "svg"));
    {
        let root = BitMapBackend::new(&png_tmp, size).into_drawing_area();
        fig.draw(&root).map_err(|e| failed(&png, &e))?;
        root.present().map_err(|e| failed(&png, &e))?;
    }
    {
        let root = SVGBackend::new(&svg_tmp, size).into_drawing_area();
        fig.draw(&root).map_err(|e| failed(&svg, &e))?;
        root.present().map_err(|e| failed(&svg, &e))?;
    }
    for (tmp, path) in [(&png_tmp, &png), (&svg_tmp, &svg)] {
        std::fs::rename(tmp, path).map_err(|e| FileError::new("rename", path, e))?;
    }
    Ok(vec![png, svg])
}

/// Bounds of all points of the panels, padded, as a square-ish box.
fn panel_bounds(panels: &[Panel]) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (-1.0f64, 1.0f64, -1.0f64, 1.0f64);
    for p in panels {
        for q in p
            .target
            .iter()
            .chain(&p.shepherd)
            .chain(p.others.iter().flatten())
        {
            if q[0].is_finite() && q[1].is_finite() {
                x0 = x0.min(q[0]);
                x1 = x1.max(q[0]);
                y0 = y0.min(q[1]);
                y1 = y1.max(q[1]);
            }
        }
    }
    let pad = 0.04 * (x1 - x0).max(y1 - y0);
    ((x0 - pad, x1 + pad), (y0 - pad, y1 + pad))
}

fn draw_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: &[Panel],
    cols: usize,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let rows = panels.len().div_ceil(cols);
    let areas = root.split_evenly((rows, cols));
    let ((x0, x1), (y0, y1)) = panel_bounds(panels);
    for (area, p) in areas.iter().zip(panels) {
        let mut chart = ChartBuilder::on(area)
            .caption(&p.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(44)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc("x")
            .y_desc("y")
            .light_line_style(RGBColor(235, 235, 235))
            .label_style(("sans-serif", 13))
            .draw()?;
        let grey = RGBColor(160, 160, 160);
        for path in &p.others {
            chart.draw_series(LineSeries::new(
                path.iter().map(|q| (q[0], q[1])),
                grey.stroke_width(1),
            ))?;
        }
        let red = rgb(crate::style::TARGET);
        let blue = rgb(crate::style::SHEPHERD);
        chart
            .draw_series(LineSeries::new(
                p.target.iter().map(|q| (q[0], q[1])),
                red.stroke_width(2),
            ))?
            .label("target")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], red.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(
                p.shepherd.iter().map(|q| (q[0], q[1])),
                blue.stroke_width(2),
            ))?
            .label("shepherd")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], blue.stroke_width(2)));
        chart
            .draw_series(std::iter::once(PathElement::new(
                [(0.0, 0.0), (0.0, 0.0)],
                grey.stroke_width(1),
            )))?
            .label("other sheep")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], grey.stroke_width(1)));
        // Start markers (hollow) and end markers (filled).
        for (path, c) in [(&p.target, red), (&p.shepherd, blue)] {
            if let (Some(a), Some(b)) = (path.first(), path.last()) {
                chart.draw_series([
                    Circle::new((a[0], a[1]), 4, c.stroke_width(2)),
                    Circle::new((b[0], b[1]), 4, c.filled()),
                ])?;
            }
        }
        draw_goal(&mut chart, p.stop_radius, 6)?;
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(200, 200, 200))
            .label_font(("sans-serif", 13))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
    }
    Ok(())
}

/// The goal (a cross of `size` px at the origin) and its stop radius, in green.
fn draw_goal<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    r: f64,
    size: i32,
) -> DrawResult<DB> {
    draw_goal_at(chart, [0.0, 0.0], r, size)
}

/// A goal at `g` with its stop circle of radius `r`.
fn draw_goal_at<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    g: [f64; 2],
    r: f64,
    size: i32,
) -> DrawResult<DB> {
    let green = RGBColor(44, 160, 44);
    chart.draw_series([Cross::new((g[0], g[1]), size, green.stroke_width(2))])?;
    chart.draw_series(LineSeries::new(
        (0..=48).map(|k| {
            let a = k as f64 / 48.0 * std::f64::consts::TAU;
            (g[0] + r * a.cos(), g[1] + r * a.sin())
        }),
        green.stroke_width(1),
    ))?;
    Ok(())
}

/// One frame of the field: every sheep now, the targets' and the shepherds' trails, the goals
/// and their stop radius, in fixed bounds, +y up as the figures (an environment's picture);
/// a team's agents labelled (T0, S0, …).
#[derive(Debug, Clone, Default)]
pub struct Frame {
    /// Title (e.g. the time).
    pub title: String,
    /// Every sheep position now.
    pub sheep: Vec<[f64; 2]>,
    /// The targets' indices in `sheep`.
    pub targets: Vec<usize>,
    /// Every shepherd now.
    pub shepherds: Vec<[f64; 2]>,
    /// Where each target has been.
    pub target_trails: Vec<Vec<[f64; 2]>>,
    /// Where each shepherd has been.
    pub shepherd_trails: Vec<Vec<[f64; 2]>>,
    /// Each target's goal (the origin, for the paper's one).
    pub goals: Vec<[f64; 2]>,
    /// Stop radius around each goal.
    pub stop_radius: f64,
    /// The axes' bounds ((x0, x1), (y0, y1)).
    pub bounds: ((f64, f64), (f64, f64)),
}

/// The frame drawn into a `width` × `height` RGB image (row-major, 3 bytes per pixel).
pub fn frame_rgb(frame: &Frame, width: u32, height: u32) -> Result<Vec<u8>, String> {
    register_font();
    let mut buf = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        draw_frame(&root, frame).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(buf)
}

fn draw_frame<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, f: &Frame) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let ((x0, x1), (y0, y1)) = f.bounds;
    let mut chart = ChartBuilder::on(root)
        .caption(&f.title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(26)
        .y_label_area_size(34)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .light_line_style(RGBColor(235, 235, 235))
        .label_style(("sans-serif", 11))
        .draw()?;
    let mut goals: Vec<[f64; 2]> = Vec::new();
    for g in &f.goals {
        if !goals.contains(g) {
            goals.push(*g);
        }
    }
    for g in &goals {
        draw_goal_at(&mut chart, *g, f.stop_radius, 5)?;
    }
    let team = f.targets.len() > 1 || f.shepherds.len() > 1;
    let target_color = |k: usize| rgb(crate::style::target_color(k));
    let shepherd_color = |j: usize| rgb(crate::style::shepherd_color(j));
    for (k, trail) in f.target_trails.iter().enumerate() {
        chart.draw_series(LineSeries::new(
            trail.iter().map(|q| (q[0], q[1])),
            target_color(k).mix(0.6).stroke_width(1),
        ))?;
    }
    for (j, trail) in f.shepherd_trails.iter().enumerate() {
        chart.draw_series(LineSeries::new(
            trail.iter().map(|q| (q[0], q[1])),
            shepherd_color(j).mix(0.6).stroke_width(1),
        ))?;
    }
    let grey = RGBColor(120, 120, 120);
    chart.draw_series(
        f.sheep
            .iter()
            .enumerate()
            .filter(|(i, _)| !f.targets.contains(i))
            .map(|(_, q)| Circle::new((q[0], q[1]), 3, grey.filled())),
    )?;
    let mut labels: Vec<(String, [f64; 2], RGBColor)> = Vec::new();
    for (k, &i) in f.targets.iter().enumerate() {
        if let Some(q) = f.sheep.get(i) {
            chart.draw_series([Circle::new((q[0], q[1]), 5, target_color(k).filled())])?;
            labels.push((format!("T{k}"), *q, target_color(k)));
        }
    }
    for (j, y) in f.shepherds.iter().enumerate() {
        chart.draw_series([TriangleMarker::new(
            (y[0], y[1]),
            6,
            shepherd_color(j).filled(),
        )])?;
        labels.push((format!("S{j}"), *y, shepherd_color(j)));
    }
    if team {
        let at: Vec<(i32, i32)> = labels
            .iter()
            .map(|(_, q, _)| chart.backend_coord(&(q[0], q[1])))
            .collect();
        let texts: Vec<&str> = labels.iter().map(|(t, _, _)| t.as_str()).collect();
        for (((text, _, c), anchor), place) in labels.iter().zip(&at).zip(place_labels(&at, &texts))
        {
            if place.leader {
                root.draw(&PathElement::new(
                    [*anchor, place.line_end],
                    c.mix(0.7).stroke_width(1),
                ))?;
            }
            root.draw(&Text::new(
                text.clone(),
                place.at,
                ("sans-serif", 12).into_font().color(c),
            ))?;
        }
    }
    Ok(())
}

/// Where a label of a frame goes: its text's top-left pixel, and a leader line back to its
/// agent when it had to move away from it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LabelPlace {
    at: (i32, i32),
    leader: bool,
    line_end: (i32, i32),
}

/// Places the labels `texts` of agents at the pixels `at` so that no two overlap and none
/// covers another agent: each takes the first free spot of a ring of eight about its agent
/// (right first), then of a ring twice as far with a leader line back; where every spot is
/// taken, the last one tried. About 7 px a character, 12 px high (the frame's label font).
fn place_labels(at: &[(i32, i32)], texts: &[&str]) -> Vec<LabelPlace> {
    type Box2 = (i32, i32, i32, i32);
    let overlaps = |a: Box2, b: Box2| a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3;
    // Every agent's marker, kept free of labels.
    let markers: Vec<Box2> = at
        .iter()
        .map(|&(x, y)| (x - 5, y - 5, x + 5, y + 5))
        .collect();
    let mut taken: Vec<Box2> = Vec::new();
    let mut out = Vec::with_capacity(at.len());
    for (&(x, y), text) in at.iter().zip(texts) {
        let (w, h) = (7 * text.chars().count() as i32, 12);
        let spots = |r: i32| {
            [
                (x + r, y - h / 2),
                (x + r, y - h - r / 2),
                (x + r, y + r / 2),
                (x - w / 2, y - h - r),
                (x - w / 2, y + r),
                (x - w - r, y - h / 2),
                (x - w - r, y - h - r / 2),
                (x - w - r, y + r / 2),
            ]
        };
        let candidates = spots(8)
            .into_iter()
            .map(|p| (p, false))
            .chain(spots(22).into_iter().map(|p| (p, true)));
        let mut chosen = None;
        let mut last = ((x + 8, y - h / 2), false);
        for (p, leader) in candidates {
            last = (p, leader);
            let b = (p.0, p.1, p.0 + w, p.1 + h);
            if taken.iter().chain(&markers).all(|&o| !overlaps(b, o)) {
                chosen = Some((p, leader));
                break;
            }
        }
        let (p, leader) = chosen.unwrap_or(last);
        taken.push((p.0, p.1, p.0 + w, p.1 + h));
        // The leader runs to the label's nearest edge midpoint.
        let line_end = (x.clamp(p.0, p.0 + w), p.1 + h / 2);
        out.push(LabelPlace {
            at: p,
            leader,
            line_end,
        });
    }
    out
}

/// Trajectory panels in a grid of `cols` columns, written to `<stem>.png` and `<stem>.svg`.
pub fn trajectories(stem: &Path, panels: &[Panel], cols: usize) -> Result<Vec<PathBuf>, FileError> {
    let rows = panels.len().div_ceil(cols) as u32;
    let size = (560 * cols as u32, 540 * rows);
    both(stem, size, &PanelsFigure { panels, cols })
}

fn range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (1e-3, 1.0) } else { (0.0, 1.0) };
    }
    if log {
        // Whole decades around data that spans one or more; data within less than a decade
        // (swarm sizes 10 to 50) gets its own span, 5 % wider on each side in log units, so
        // that it fills the axis instead of half of it.
        let (a, b) = (lo.log10(), hi.log10());
        if b - a >= 1.0 {
            (10f64.powf(a.floor()), 10f64.powf(b.ceil()))
        } else {
            let pad = (0.05 * (b - a)).max(0.04);
            (10f64.powf(a - pad), 10f64.powf(b + pad))
        }
    } else {
        let pad = 0.05 * (hi - lo).max(1e-12);
        (lo - pad, hi + pad)
    }
}

/// The plot area of a panel of `(width, height)` px, about: less the caption, the margins
/// and the axis labels.
fn plot_area((width, height): (u32, u32)) -> (f64, f64) {
    (
        (f64::from(width) - 100.0).max(100.0),
        (f64::from(height) - 110.0).max(100.0),
    )
}

/// What a legend must not cover: the points, spread bars, the lines between points and the
/// notes by the points of `plot`, sampled, in the axes' own (log or linear) unit square.
fn data_cloud(
    plot: &LinePlot,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    size: (u32, u32),
) -> Vec<(f64, f64)> {
    let unit = |v: f64, lo: f64, hi: f64, log: bool| {
        if log {
            (v.max(f64::MIN_POSITIVE).log10() - lo.log10()) / (hi.log10() - lo.log10())
        } else {
            (v - lo) / (hi - lo)
        }
    };
    let to_unit = |(x, y): (f64, f64)| (unit(x, x0, x1, plot.log_x), unit(y, y0, y1, plot.log_y));
    let (area_w, area_h) = plot_area(size);
    let mut cloud: Vec<(f64, f64)> = Vec::new();
    for c in &plot.curves {
        let pts: Vec<(f64, f64)> = c
            .points
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .map(to_unit)
            .collect();
        cloud.extend(&pts);
        for w in pts.windows(2) {
            cloud.extend((1..16).map(|k| {
                let f = f64::from(k) / 16.0;
                (
                    w[0].0 + f * (w[1].0 - w[0].0),
                    w[0].1 + f * (w[1].1 - w[0].1),
                )
            }));
        }
        for (p, b) in c.points.iter().zip(&c.bars) {
            let (lo, hi) = (to_unit((p.0, b.0)), to_unit((p.0, b.1)));
            if lo.1.is_finite() && hi.1.is_finite() {
                cloud.extend((0..=8).map(|k| (lo.0, lo.1 + f64::from(k) / 8.0 * (hi.1 - lo.1))));
            }
        }
        // A note runs from 5 px right of its point, about 6 px a character, 15 px above it.
        for (p, note) in c.points.iter().zip(&c.notes) {
            let (x, y) = to_unit(*p);
            if note.is_empty() || !x.is_finite() || !y.is_finite() {
                continue;
            }
            let len = (5.0 + 6.0 * note.chars().count() as f64) / area_w;
            let up = 15.0 / area_h;
            cloud.extend((0..=8).map(|k| (x + f64::from(k) / 8.0 * len, y + up)));
        }
    }
    cloud.retain(|p| p.0.is_finite() && p.1.is_finite());
    cloud
}

/// The legend's box as fractions of the plot area: about 17 px an entry and 12 of padding,
/// as wide as the longest label (about 7 px a character) and the sample line before it.
fn legend_box(plot: &LinePlot, size: (u32, u32)) -> (f64, f64) {
    let (area_w, area_h) = plot_area(size);
    let labelled = plot.curves.iter().filter(|c| !c.label.is_empty());
    let (n, longest) = labelled.fold((0usize, 0usize), |(n, l), c| {
        (n + 1, l.max(c.label.chars().count()))
    });
    (
        ((40.0 + 7.0 * longest as f64) / area_w).min(0.9),
        ((n as f64 * 17.0 + 12.0) / area_h).min(0.9),
    )
}

/// The corners a legend may take: (position, on the left, at the bottom).
const CORNERS: [(SeriesLabelPosition, bool, bool); 4] = [
    (SeriesLabelPosition::UpperRight, false, false),
    (SeriesLabelPosition::LowerLeft, true, true),
    (SeriesLabelPosition::UpperLeft, true, false),
    (SeriesLabelPosition::LowerRight, false, true),
];

/// The corner whose legend box covers the least of the data ([`data_cloud`]), with how much
/// of it that corner still covers (0: none).
fn legend_corner(
    plot: &LinePlot,
    x: (f64, f64),
    y: (f64, f64),
    size: (u32, u32),
) -> (SeriesLabelPosition, usize) {
    least_covered(&data_cloud(plot, x, y, size), legend_box(plot, size))
}

/// The corner whose box of `(w, h)` covers the fewest points of `cloud`, and how many.
fn least_covered(cloud: &[(f64, f64)], (w, h): (f64, f64)) -> (SeriesLabelPosition, usize) {
    let covered = |left: bool, low: bool| {
        cloud
            .iter()
            .filter(|&&(x, y)| {
                let inx = if left { x <= w } else { x >= 1.0 - w };
                let iny = if low { y <= h } else { y >= 1.0 - h };
                inx && iny
            })
            .count()
    };
    CORNERS
        .into_iter()
        .map(|(p, left, low)| (p, covered(left, low)))
        .min_by_key(|c| c.1)
        .unwrap_or((SeriesLabelPosition::UpperRight, 0))
}

/// The y range with room above the data for the legend, when every corner of `(y0, y1)`
/// would cover some of the data: the top raised just enough that the data under the upper
/// corner that needs the least room end below the legend's box (in the axis's own unit, log
/// or linear). Unchanged where a corner is free.
fn legend_room(
    plot: &LinePlot,
    x: (f64, f64),
    (y0, y1): (f64, f64),
    size: (u32, u32),
) -> (f64, f64) {
    let cloud = data_cloud(plot, x, (y0, y1), size);
    let (w, h) = legend_box(plot, size);
    if least_covered(&cloud, (w, h)).1 == 0 {
        return (y0, y1);
    }
    // The highest data under each upper corner's width, as a share of the axis.
    let top = |left: bool| {
        cloud
            .iter()
            .filter(|&&(x, _)| if left { x <= w } else { x >= 1.0 - w })
            .map(|p| p.1)
            .fold(0.0f64, f64::max)
    };
    let need = top(true).min(top(false));
    // The axis stretched so that `need` ends 2 % below the box.
    let stretch = (need / (1.0 - h - 0.02).max(0.1)).max(1.0);
    if plot.log_y {
        let (a, b) = (y0.log10(), y1.log10());
        (y0, 10f64.powf(a + (b - a) * stretch))
    } else {
        (y0, y0 + (y1 - y0) * stretch)
    }
}

/// Axis numbers: plain in [0.01, 10⁴), else 1e-5 style.
fn tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-2..1e4).contains(&a) {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.0e}")
    }
}

/// Whether (x, y) can be drawn on these axes (finite, and positive on a log axis).
fn drawable(x: f64, y: f64, log_x: bool, log_y: bool) -> bool {
    x.is_finite() && y.is_finite() && (!log_x || x > 0.0) && (!log_y || y > 0.0)
}

/// The polygon of a curve's band: along its lower edge and back along its upper one, where
/// both can be drawn.
fn band_outline(c: &Curve, log_x: bool, log_y: bool) -> Vec<(f64, f64)> {
    let edge: Vec<(f64, (f64, f64))> = c
        .points
        .iter()
        .zip(&c.band)
        .filter(|(p, b)| drawable(p.0, b.0, log_x, log_y) && drawable(p.0, b.1, log_x, log_y))
        .map(|(p, b)| (p.0, *b))
        .collect();
    edge.iter()
        .map(|(x, b)| (*x, b.0))
        .chain(edge.iter().rev().map(|(x, b)| (*x, b.1)))
        .collect()
}

/// One curve of a line plot on `chart`: its line (solid, dashed or dotted), points or bars, its
/// legend entry, its markers and its spread bars; what a log axis cannot show is left out.
fn draw_curve<DB: DrawingBackend, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    c: &Curve,
    log_x: bool,
    log_y: bool,
) -> DrawResult<DB>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let color = rgb(c.color);
    let pts: Vec<(f64, f64)> = c
        .points
        .iter()
        .copied()
        .filter(|&(x, y)| drawable(x, y, log_x, log_y))
        .collect();
    let style = color.stroke_width(2);
    // (dash, gap) in pixels along the curve, and in the legend's short sample.
    let pattern = match c.dash {
        Dash::Solid | Dash::Points | Dash::Bars | Dash::Rings => None,
        Dash::Dashed => Some(((8, 5), (5, 3))),
        Dash::Dotted => Some(((2, 4), (2, 3))),
    };
    if c.dash == Dash::Bars {
        // The legend's sample is a short bar; the bars are drawn below.
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label(c.label.as_str())
            .legend(move |(x, y)| {
                PathElement::new([(x + 11, y - 6), (x + 11, y + 6)], color.stroke_width(4))
            });
    } else if c.dash == Dash::Rings {
        let ring = color.stroke_width(2);
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 8, ring)))?
            .label(c.label.as_str())
            .legend(move |(x, y)| Circle::new((x + 11, y), 6, ring));
    } else if c.dash == Dash::Points {
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))?
            .label(c.label.as_str())
            .legend(move |(x, y)| Circle::new((x + 11, y), 3, color.filled()));
    } else if let Some(((on, off), (lon, loff))) = pattern {
        chart
            .draw_series(DashedLineSeries::new(pts.clone(), on, off, style))?
            .label(c.label.as_str())
            .legend(move |(x, y)| {
                plotters::element::DashedPathElement::new([(x, y), (x + 22, y)], lon, loff, style)
            });
    } else {
        chart
            .draw_series(LineSeries::new(pts.clone(), style))?
            .label(c.label.as_str())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 22, y)], style));
    }
    if c.markers {
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
    }
    // Notes sit just above and right of their points, in the curve's colour.
    let notes = c
        .points
        .iter()
        .zip(&c.notes)
        .filter(|(&(x, y), note)| !note.is_empty() && drawable(x, y, log_x, log_y))
        .map(|(&p, note)| {
            EmptyElement::at(p)
                + Text::new(
                    note.clone(),
                    (5, -15),
                    ("sans-serif", 11).into_font().color(&color),
                )
        });
    chart.draw_series(notes)?;
    let ok = |v: f64| v.is_finite() && (!log_y || v > 0.0);
    let width = if c.dash == Dash::Bars { 4 } else { 1 };
    let bars = c
        .points
        .iter()
        .zip(&c.bars)
        .filter(|&(&(x, _), &(lo, hi))| x.is_finite() && ok(lo) && ok(hi) && (!log_x || x > 0.0))
        .map(|(&(x, _), &(lo, hi))| {
            PathElement::new([(x, lo), (x, hi)], color.stroke_width(width))
        });
    chart.draw_series(bars)?;
    Ok(())
}

fn draw_lines<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plot: &LinePlot,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let xs = plot
        .curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.0));
    // The spread bars belong in the frame too.
    let ys = plot.curves.iter().flat_map(|c| {
        c.points
            .iter()
            .map(|p| p.1)
            .chain(c.bars.iter().chain(&c.band).flat_map(|b| [b.0, b.1]))
    });
    // Integer data (swarm sizes, team sizes) gets integer ticks only: no shepherd 2.5.
    let integer_x = plot
        .curves
        .iter()
        .flat_map(|c| &c.points)
        .all(|p| p.0.fract() == 0.0);
    let x_tick = |v: &f64| {
        if integer_x && v.fract() != 0.0 {
            String::new()
        } else {
            tick(*v)
        }
    };
    let (x0, x1) = range(xs, plot.log_x);
    // Room for the legend above the data where no corner is free of it.
    let (y0, y1) = legend_room(plot, (x0, x1), range(ys, plot.log_y), root.dim_in_pixel());
    let mut builder = ChartBuilder::on(root);
    builder
        .caption(&plot.title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(64);
    macro_rules! finish {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(plot.x_label.as_str())
                .y_desc(plot.y_label.as_str())
                .x_label_formatter(&x_tick)
                .y_label_formatter(&|v: &f64| tick(*v))
                .light_line_style(RGBColor(235, 235, 235))
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 15))
                .draw()?;
            // Bands first, under every line.
            for c in plot.curves.iter().filter(|c| !c.band.is_empty()) {
                let outline = band_outline(c, plot.log_x, plot.log_y);
                if outline.len() >= 4 {
                    chart.draw_series(std::iter::once(Polygon::new(
                        outline,
                        rgb(c.color).mix(0.18).filled(),
                    )))?;
                }
            }
            for c in &plot.curves {
                draw_curve(&mut chart, c, plot.log_x, plot.log_y)?;
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(200, 200, 200))
                .label_font(("sans-serif", 13))
                .position(legend_corner(plot, (x0, x1), (y0, y1), root.dim_in_pixel()).0)
                .draw()?;
        }};
    }
    match (plot.log_x, plot.log_y) {
        (false, false) => finish!(builder.build_cartesian_2d(x0..x1, y0..y1)?),
        (true, false) => finish!(builder.build_cartesian_2d((x0..x1).log_scale(), y0..y1)?),
        (false, true) => finish!(builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale())?),
        (true, true) => {
            finish!(builder.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?)
        }
    }
    Ok(())
}

/// A line plot written to `<stem>.png` and `<stem>.svg` (900×600).
pub fn lines(stem: &Path, plot: &LinePlot) -> Result<Vec<PathBuf>, FileError> {
    both(stem, (900, 600), &SideBySide(std::slice::from_ref(plot)))
}

/// Several line plots side by side (760×560 each), written to `<stem>.png` and `<stem>.svg`.
pub fn lines_side_by_side(stem: &Path, plots: &[LinePlot]) -> Result<Vec<PathBuf>, FileError> {
    let n = plots.len().max(1) as u32;
    both(stem, (760 * n, 560), &SideBySide(plots))
}

#[cfg(test)]
mod tests {
    use super::place_labels;

    /// The pixel box of a placed label of `text`.
    fn bbox(at: (i32, i32), text: &str) -> (i32, i32, i32, i32) {
        (
            at.0,
            at.1,
            at.0 + 7 * text.chars().count() as i32,
            at.1 + 12,
        )
    }

    #[test]
    fn labels_of_agents_close_together_do_not_overlap_or_cover_an_agent() {
        // Ten agents within a few pixels of each other (two targets under eight shepherds:
        // more than the first ring's eight spots), and one far away whose label stays beside it.
        let mut at: Vec<(i32, i32)> = (0..10).map(|i| (100 + i % 4, 100 + i / 4)).collect();
        at.push((300, 300));
        let texts = [
            "T0", "T1", "S0", "S1", "S2", "S3", "S4", "S5", "S6", "S7", "S8",
        ];
        let places = place_labels(&at, &texts);
        let boxes: Vec<_> = places
            .iter()
            .zip(texts)
            .map(|(p, t)| bbox(p.at, t))
            .collect();
        let overlaps = |a: (i32, i32, i32, i32), b: (i32, i32, i32, i32)| {
            a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3
        };
        for i in 0..boxes.len() {
            for j in i + 1..boxes.len() {
                assert!(
                    !overlaps(boxes[i], boxes[j]),
                    "{} and {}",
                    texts[i],
                    texts[j]
                );
            }
            for &(x, y) in &at {
                assert!(
                    !overlaps(boxes[i], (x - 5, y - 5, x + 5, y + 5)),
                    "{}",
                    texts[i]
                );
            }
        }
        // The lone agent's label sits right beside it, with no leader line.
        assert_eq!(places[10].at, (308, 294));
        assert!(!places[10].leader);
        // In the crowd some label had to move out, and is tied back by its line.
        assert!(places.iter().any(|p| p.leader));
    }
}
