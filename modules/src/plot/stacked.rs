//! 1D histograms of several processes stacked, with a legend.

use crate::histograms::axis::Axis;
use hh4b_plot::font::{self, FAMILY};
use hh4b_plot::format::tick;
use hh4b_plot::palette::category;
use hh4b_plot::plotters::prelude::*;
use hh4b_plot::{PlotError, plot_err};
use std::path::Path;

/// What a stacked plot shows: one series of bin values per process, stacked in order.
pub struct Stack<'a> {
    /// Title above the plot.
    pub title: &'a str,
    /// The x axis (title with units, edges).
    pub x: &'a Axis,
    /// Title of the y axis.
    pub y_title: &'a str,
    /// (process, one value per bin), bottom of the stack first.
    pub series: Vec<(&'a str, &'a [f64])>,
}

/// Draws `stack` to a PNG at `path`; negative bins are drawn as zero.
pub fn stacked(path: &Path, stack: &Stack) -> Result<(), PlotError> {
    font::ensure()?;
    let bins = stack.x.bins();
    if let Some((name, _)) = stack.series.iter().find(|(_, v)| v.len() != bins) {
        return Err(PlotError(format!(
            "series '{name}' does not have {bins} bins"
        )));
    }
    let mut base = vec![0.0; bins];
    let mut layers = Vec::with_capacity(stack.series.len());
    for (name, values) in &stack.series {
        let bottom = base.clone();
        for (b, v) in base.iter_mut().zip(*values) {
            *b += v.max(0.0);
        }
        layers.push((*name, bottom, base.clone()));
    }
    let top = base
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    // Headroom for the legend in the upper right.
    let y_max = if top > 0.0 { top * 1.3 } else { 1.0 };
    let root = BitMapBackend::new(path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (x0, x1) = stack.x.range();
    let mut chart = ChartBuilder::on(&root)
        .caption(stack.title, (FAMILY, 28))
        .margin(20)
        .x_label_area_size(65)
        .y_label_area_size(95)
        .build_cartesian_2d(x0..x1, 0.0..y_max)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .light_line_style(WHITE)
        .bold_line_style(RGBColor(225, 225, 225))
        .x_desc(&stack.x.title)
        .y_desc(stack.y_title)
        .label_style((FAMILY, 18))
        .axis_desc_style((FAMILY, 22))
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .draw()
        .map_err(plot_err)?;
    let edges = &stack.x.edges;
    for (k, (name, bottom, upper)) in layers.iter().enumerate() {
        let colour = category(k);
        let boxes = (0..bins).filter(|&b| upper[b] > bottom[b]).map(|b| {
            Rectangle::new(
                [(edges[b], bottom[b]), (edges[b + 1], upper[b])],
                colour.filled(),
            )
        });
        chart
            .draw_series(boxes)
            .map_err(plot_err)?
            .label(*name)
            .legend(move |(x, y)| Rectangle::new([(x, y - 7), (x + 18, y + 7)], colour.filled()));
    }
    // The outline of the total, so the stack reads as one distribution.
    let outline = (0..bins).flat_map(|b| [(edges[b], base[b]), (edges[b + 1], base[b])]);
    chart
        .draw_series(std::iter::once(PathElement::new(
            outline.collect::<Vec<_>>(),
            BLACK.stroke_width(1),
        )))
        .map_err(plot_err)?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font((FAMILY, 18))
        .draw()
        .map_err(plot_err)?;
    root.present().map_err(plot_err)
}
