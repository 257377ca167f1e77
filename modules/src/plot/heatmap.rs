//! A 2D histogram as a heatmap with a colour bar.

use crate::histograms::axis::Axis;
use hh4b_plot::font::{self, FAMILY};
use hh4b_plot::format::tick;
use hh4b_plot::palette::density;
use hh4b_plot::plotters::prelude::*;
use hh4b_plot::{PlotError, plot_err};
use std::path::Path;

/// What a heatmap shows: `values` row-major with the x bin outermost (as the sinks store them).
pub struct Heatmap<'a> {
    /// Title above the plot.
    pub title: &'a str,
    /// The x axis (title with units, edges).
    pub x: &'a Axis,
    /// The y axis.
    pub y: &'a Axis,
    /// One value per cell, `values[i * ny + j]` for x bin i, y bin j.
    pub values: &'a [f64],
    /// Title of the colour bar.
    pub z_title: &'a str,
}

/// Pixel size of a heatmap, and the width of its colour-bar column.
const SIZE: (u32, u32) = (900, 760);
const BAR_WIDTH: u32 = 150;
/// Shared by the plot and the colour bar so that their vertical extents line up.
const CAPTION: u32 = 28;
const MARGIN: u32 = 20;
const X_LABELS: u32 = 65;

/// Draws `map` to a PNG at `path`. Empty cells stay white; the colour scale runs from 0 to
/// the largest cell.
pub fn heatmap(path: &Path, map: &Heatmap) -> Result<(), PlotError> {
    font::ensure()?;
    let ny = map.y.bins();
    if map.values.len() != map.x.bins() * ny {
        return Err(PlotError(format!(
            "{} values for a {} × {ny} grid",
            map.values.len(),
            map.x.bins()
        )));
    }
    let z_max = map
        .values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let z_max = if z_max > 0.0 { z_max } else { 1.0 };
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (plane, bar) = root.split_horizontally(SIZE.0 - BAR_WIDTH);
    let ((x0, x1), (y0, y1)) = (map.x.range(), map.y.range());
    let mut chart = ChartBuilder::on(&plane)
        .caption(map.title, (FAMILY, CAPTION))
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(85)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(plot_err)?;
    let (xe, ye) = (&map.x.edges, &map.y.edges);
    chart
        .draw_series(
            map.values
                .iter()
                .enumerate()
                .filter(|(_, v)| **v > 0.0)
                .map(|(k, &v)| {
                    let (i, j) = (k / ny, k % ny);
                    Rectangle::new(
                        [(xe[i], ye[j]), (xe[i + 1], ye[j + 1])],
                        density(v / z_max).filled(),
                    )
                }),
        )
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(&map.x.title)
        .y_desc(&map.y.title)
        .label_style((FAMILY, 18))
        .axis_desc_style((FAMILY, 22))
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .draw()
        .map_err(plot_err)?;
    colour_bar(&bar, z_max, map.z_title)
}

/// The colour bar: the scale from 0 to `z_max`, labelled on its right.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, hh4b_plot::plotters::coord::Shift>,
    z_max: f64,
    title: &str,
) -> Result<(), PlotError> {
    let mut bar = ChartBuilder::on(area)
        // An empty caption of the plot's size keeps the bar level with the plot.
        .caption(" ", (FAMILY, CAPTION))
        .margin_top(MARGIN)
        .margin_bottom(MARGIN)
        .margin_left(5)
        .margin_right(5)
        .x_label_area_size(X_LABELS)
        .right_y_label_area_size(105)
        .build_cartesian_2d(0.0..1.0, 0.0..z_max)
        .map_err(plot_err)?;
    const STEPS: usize = 200;
    bar.draw_series((0..STEPS).map(|k| {
        let (lo, hi) = (k as f64 / STEPS as f64, (k + 1) as f64 / STEPS as f64);
        Rectangle::new([(0.0, lo * z_max), (1.0, hi * z_max)], density(lo).filled())
    }))
    .map_err(plot_err)?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(title)
        .label_style((FAMILY, 16))
        .axis_desc_style((FAMILY, 18))
        .y_label_formatter(&|v| tick(*v))
        .draw()
        .map_err(plot_err)?;
    area.present().map_err(plot_err)
}
