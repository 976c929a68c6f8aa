//! Heat maps over two categorical axes (a value printed in every cell) and horizontal box
//! plots (one row per group), for parameter studies.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{both, range, rgb, tick, DrawResult, Figure, Plot, Rgb, SideBySide};
use crate::error::FileError;
use crate::stats::quantile;

/// A heat map: one value per (column, row) cell, coloured on a sequential scale and printed.
#[derive(Debug, Clone, Default)]
pub struct HeatMap {
    /// Title.
    pub title: String,
    /// Label of the columns' key.
    pub x_label: String,
    /// Label of the rows' key.
    pub y_label: String,
    /// Column labels, left to right.
    pub x_ticks: Vec<String>,
    /// Row labels, bottom to top.
    pub y_ticks: Vec<String>,
    /// `values[row][col]`; NaN: no data (drawn grey).
    pub values: Vec<Vec<f64>>,
    /// Printed in each cell: a main line and a smaller second one (may be empty).
    pub text: Vec<Vec<(String, String)>>,
    /// The ends of the colour scale; values outside are clamped.
    pub range: (f64, f64),
    /// Colour by log10 of the value (for quantities spanning decades).
    pub log: bool,
}

/// Viridis at five stops (perceptually uniform, readable in grey and by colour-blind readers).
const SCALE: [Rgb; 5] = [
    [68, 1, 84],
    [59, 82, 139],
    [33, 145, 140],
    [94, 201, 98],
    [253, 231, 37],
];

/// The colour of `f` ∈ [0, 1] on [`SCALE`].
fn scale(f: f64) -> Rgb {
    let f = if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = f * (SCALE.len() - 1) as f64;
    let i = (x.floor() as usize).min(SCALE.len() - 2);
    let t = x - i as f64;
    let (a, b) = (SCALE[i], SCALE[i + 1]);
    [0, 1, 2].map(|k| (a[k] as f64 + t * (b[k] as f64 - a[k] as f64)).round() as u8)
}

impl HeatMap {
    /// Where `v` falls on the colour scale, 0 … 1.
    fn fraction(&self, v: f64) -> f64 {
        let (lo, hi) = self.range;
        if self.log {
            let (lo, hi) = (lo.max(1e-300).log10(), hi.max(1e-300).log10());
            (v.max(1e-300).log10() - lo) / (hi - lo).max(1e-12)
        } else {
            (v - lo) / (hi - lo).max(1e-12)
        }
    }
}

struct HeatFigure<'a> {
    maps: &'a [HeatMap],
    cols: usize,
}

impl Figure for HeatFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let rows = self.maps.len().div_ceil(self.cols).max(1);
        for (area, m) in root.split_evenly((rows, self.cols)).iter().zip(self.maps) {
            draw_heat(area, m)?;
        }
        Ok(())
    }
}

/// Text at a chart coordinate, drawn on the panel's area (so it may sit in the label areas).
fn label_at<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    px: (i32, i32),
    text: &str,
    size: f64,
    pos: Pos,
    color: RGBColor,
) -> DrawResult<DB> {
    let (bx, by) = area.get_base_pixel();
    let style = ("sans-serif", size).into_font().color(&color).pos(pos);
    area.draw(&Text::new(text.to_string(), (px.0 - bx, px.1 - by), style))
}

fn draw_heat<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, m: &HeatMap) -> DrawResult<DB> {
    let (nx, ny) = (m.x_ticks.len().max(1), m.y_ticks.len().max(1));
    let y_label_w = 30
        + 8 * m
            .y_ticks
            .iter()
            .map(|t| t.chars().count())
            .max()
            .unwrap_or(1) as u32;
    // A caption that fits its panel: DejaVu Sans averages about 0.56 em a character.
    let width = area.dim_in_pixel().0 as f64;
    let caption = 17f64.min((width - 24.0) / (0.56 * m.title.chars().count().max(1) as f64));
    let mut chart = ChartBuilder::on(area)
        .caption(&m.title, ("sans-serif", caption.max(9.0)))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(y_label_w)
        .build_cartesian_2d(0f64..nx as f64, 0f64..ny as f64)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(0)
        .y_labels(0)
        .x_desc(m.x_label.as_str())
        .y_desc(m.y_label.as_str())
        .axis_desc_style(("sans-serif", 15))
        .draw()?;
    for (j, row) in m.values.iter().enumerate() {
        for (i, &v) in row.iter().enumerate() {
            let (x, y) = (i as f64, j as f64);
            let fill = if v.is_finite() {
                rgb(scale(m.fraction(v)))
            } else {
                RGBColor(215, 215, 215)
            };
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x, y), (x + 1.0, y + 1.0)],
                fill.filled(),
            )))?;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x, y), (x + 1.0, y + 1.0)],
                WHITE.stroke_width(1),
            )))?;
            let dark = v.is_finite() && {
                let c = scale(m.fraction(v));
                0.299 * c[0] as f64 + 0.587 * c[1] as f64 + 0.114 * c[2] as f64 <= 140.0
            };
            let ink = if dark { WHITE } else { BLACK };
            let (main, sub) = m
                .text
                .get(j)
                .and_then(|r| r.get(i))
                .cloned()
                .unwrap_or_default();
            let centre = chart.backend_coord(&(x + 0.5, y + 0.5));
            let mid = Pos::new(HPos::Center, VPos::Center);
            if sub.is_empty() {
                label_at(area, centre, &main, 15.0, mid, ink)?;
            } else {
                label_at(area, (centre.0, centre.1 - 8), &main, 15.0, mid, ink)?;
                label_at(area, (centre.0, centre.1 + 9), &sub, 11.0, mid, ink)?;
            }
        }
    }
    for (i, t) in m.x_ticks.iter().enumerate() {
        let p = chart.backend_coord(&(i as f64 + 0.5, 0.0));
        let top = Pos::new(HPos::Center, VPos::Top);
        label_at(area, (p.0, p.1 + 6), t, 13.0, top, BLACK)?;
    }
    for (j, t) in m.y_ticks.iter().enumerate() {
        let p = chart.backend_coord(&(0.0, j as f64 + 0.5));
        let right = Pos::new(HPos::Right, VPos::Center);
        label_at(area, (p.0 - 6, p.1), t, 13.0, right, BLACK)?;
    }
    Ok(())
}

/// Heat maps in a grid of `cols` columns, written to `<stem>.png` and `<stem>.svg`; a cell is
/// about 76×58 pixels.
pub fn heatmaps(stem: &Path, maps: &[HeatMap], cols: usize) -> Result<Vec<PathBuf>, FileError> {
    let cols = cols.clamp(1, maps.len().max(1));
    let rows = maps.len().div_ceil(cols).max(1) as u32;
    let (nx, ny) = maps
        .first()
        .map_or((1, 1), |m| (m.x_ticks.len().max(1), m.y_ticks.len().max(1)));
    let w = (150 + 76 * nx as u32).max(460);
    let h = 120 + 58 * ny as u32;
    both(
        stem,
        (w * cols as u32, h * rows),
        &HeatFigure { maps, cols },
    )
}

/// One row of a box plot: a group's values.
#[derive(Debug, Clone)]
pub struct BoxRow {
    /// Row label (the group).
    pub label: String,
    /// The values; a row without values says so.
    pub values: Vec<f64>,
    /// Colour.
    pub color: Rgb,
}

/// Horizontal box plots, one row per group: box from the 25 % to the 75 % quantile, the
/// median as a bar, whiskers from 10 % to 90 %, the values beyond them as dots.
#[derive(Debug, Clone, Default)]
pub struct BoxPlot {
    /// Title.
    pub title: String,
    /// The values' axis label.
    pub x_label: String,
    /// Logarithmic value axis.
    pub log_x: bool,
    /// Rows, top to bottom.
    pub rows: Vec<BoxRow>,
    /// A value marked by a dashed vertical line (e.g. the stop radius; say so in the title).
    pub marker: Option<f64>,
}

impl Plot for BoxPlot {
    fn draw_in<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        draw_boxes(area, self)
    }
}

/// The value axis of `p`: every row's values and the marker, widened where they are all equal
/// (one value would give a span of rounding noise).
fn value_range(p: &BoxPlot) -> (f64, f64) {
    let xs = p
        .rows
        .iter()
        .flat_map(|r| r.values.iter().copied())
        .chain(p.marker);
    let (x0, x1) = range(xs, p.log_x);
    let mid = 0.5 * (x0 + x1);
    if !p.log_x && x1 - x0 < 1e-6 * mid.abs().max(1.0) {
        let half = (0.05 * mid.abs()).max(0.5);
        return (mid - half, mid + half);
    }
    (x0, x1)
}

fn draw_boxes<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &BoxPlot) -> DrawResult<DB> {
    let n = p.rows.len().max(1);
    let label_w = 24
        + 7 * p
            .rows
            .iter()
            .map(|r| r.label.chars().count())
            .max()
            .unwrap_or(4) as u32;
    let (x0, x1) = value_range(p);
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(&p.title, ("sans-serif", 17))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(label_w);
    // The first row on top.
    let y_of = |i: usize| (n - 1 - i) as f64;
    macro_rules! finish {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .y_labels(0)
                .disable_y_mesh()
                .x_desc(p.x_label.as_str())
                .x_label_formatter(&|v: &f64| tick(*v))
                .light_line_style(RGBColor(235, 235, 235))
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 15))
                .draw()?;
            if let Some(m) = p.marker {
                chart.draw_series(DashedLineSeries::new(
                    [(m, -0.6), (m, n as f64 - 0.4)],
                    6,
                    4,
                    RGBColor(130, 130, 130).stroke_width(1),
                ))?;
            }
            for (i, r) in p.rows.iter().enumerate() {
                let y = y_of(i);
                let color = rgb(r.color);
                let v: Vec<f64> = r
                    .values
                    .iter()
                    .copied()
                    .filter(|v| v.is_finite() && (!p.log_x || *v > 0.0))
                    .collect();
                let at = chart.backend_coord(&(x0, y));
                let right = Pos::new(HPos::Right, VPos::Center);
                label_at(area, (at.0 - 6, at.1), &r.label, 12.0, right, BLACK)?;
                if v.is_empty() {
                    let left = Pos::new(HPos::Left, VPos::Center);
                    let grey = RGBColor(120, 120, 120);
                    label_at(area, (at.0 + 6, at.1), "no values", 12.0, left, grey)?;
                    continue;
                }
                let q = |f: f64| quantile(&v, f);
                let (p10, p25, p50, p75, p90) = (q(0.1), q(0.25), q(0.5), q(0.75), q(0.9));
                chart.draw_series(std::iter::once(PathElement::new(
                    [(p10, y), (p90, y)],
                    color.stroke_width(1),
                )))?;
                for w in [p10, p90] {
                    chart.draw_series(std::iter::once(PathElement::new(
                        [(w, y - 0.15), (w, y + 0.15)],
                        color.stroke_width(1),
                    )))?;
                }
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(p25, y - 0.3), (p75, y + 0.3)],
                    color.mix(0.35).filled(),
                )))?;
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(p25, y - 0.3), (p75, y + 0.3)],
                    color.stroke_width(1),
                )))?;
                chart.draw_series(std::iter::once(PathElement::new(
                    [(p50, y - 0.3), (p50, y + 0.3)],
                    BLACK.stroke_width(2),
                )))?;
                chart.draw_series(
                    v.iter()
                        .filter(|x| **x < p10 || **x > p90)
                        .map(|&x| Circle::new((x, y), 2, color.filled())),
                )?;
            }
        }};
    }
    let ys = -0.6..(n as f64 - 0.4);
    if p.log_x {
        finish!(builder.build_cartesian_2d((x0..x1).log_scale(), ys)?)
    } else {
        finish!(builder.build_cartesian_2d(x0..x1, ys)?)
    }
    Ok(())
}

/// Box plots side by side (sharing their rows), written to `<stem>.png` and `<stem>.svg`.
pub fn boxplots(stem: &Path, plots: &[BoxPlot]) -> Result<Vec<PathBuf>, FileError> {
    let n = plots.len().max(1) as u32;
    let rows = plots.iter().map(|p| p.rows.len()).max().unwrap_or(1) as u32;
    let label = plots
        .iter()
        .flat_map(|p| p.rows.iter().map(|r| r.label.chars().count()))
        .max()
        .unwrap_or(4) as u32;
    let w = 560 + 7 * label;
    // Rows tall enough to read a box and its whiskers, and a panel at least a third as tall
    // as it is wide: two panels of a few rows were a strip (1484 × 206 for four rows).
    let h = (110 + 32 * rows).max(w / 3 + 60);
    both(stem, (w * n, h), &SideBySide(plots))
}
