//! Line charts: curves with optional shaded bands, on linear or log axes, with horizontal and
//! vertical reference lines; one or several panels stacked vertically in one PNG.
//!
//! Log axes are drawn by plotting log10 of the values on a linear axis aligned to whole
//! decades, with the tick labels written back as values: one coordinate type for every chart,
//! and ticks at decades rather than wherever plotters' nice numbers fall.

use crate::font::{self, FAMILY};
use crate::format::tick;
use crate::palette::category;
use crate::{PlotError, plot_err};
use plotters::prelude::*;
use std::path::Path;

/// One axis of a chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Title, with units.
    pub title: String,
    /// Logarithmic scale (values ≤ 0 are left out of the curves).
    pub log: bool,
    /// Range shown; `None` fits the data (whole decades on a log axis).
    pub range: Option<(f64, f64)>,
}

impl Axis {
    /// A linear axis fitted to the data.
    pub fn linear(title: impl Into<String>) -> Axis {
        Axis {
            title: title.into(),
            log: false,
            range: None,
        }
    }

    /// A log axis fitted to the data.
    pub fn log(title: impl Into<String>) -> Axis {
        Axis {
            log: true,
            ..Axis::linear(title)
        }
    }

    /// The same axis showing `low..high`.
    pub fn with_range(self, low: f64, high: f64) -> Axis {
        Axis {
            range: Some((low, high)),
            ..self
        }
    }

    /// Where `v` goes on the drawn (linear) axis; `None` if a log axis cannot show it.
    fn map(&self, v: f64) -> Option<f64> {
        match (self.log, v.is_finite()) {
            (_, false) => None,
            (true, _) if v <= 0.0 => None,
            (true, _) => Some(v.log10()),
            (false, _) => Some(v),
        }
    }

    /// The drawn range: the given one, or the data's with a margin (whole decades if log).
    fn drawn_range(&self, data: impl Iterator<Item = f64>) -> (f64, f64) {
        if let Some((lo, hi)) = self.range {
            if let (Some(a), Some(b)) = (self.map(lo), self.map(hi)) {
                if b > a {
                    return (a, b);
                }
            }
        }
        let (lo, hi) = data
            .filter_map(|v| self.map(v))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(v), h.max(v))
            });
        if !lo.is_finite() {
            return (0.0, 1.0);
        }
        if self.log {
            let (a, b) = (lo.floor(), hi.ceil());
            (a, if b > a { b } else { a + 1.0 })
        } else {
            let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 };
            (lo - pad, hi + pad)
        }
    }

    fn label(&self, v: f64) -> String {
        tick(if self.log { 10f64.powf(v) } else { v })
    }

    /// Number of tick labels: one per decade on short log axes.
    fn labels(&self, (lo, hi): (f64, f64)) -> usize {
        if self.log {
            ((hi - lo).round() as usize + 1).clamp(2, 12)
        } else {
            10
        }
    }
}

/// The statistical band of a curve at one x: from `low` to `high`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// Where along x.
    pub x: f64,
    /// Lower edge.
    pub low: f64,
    /// Upper edge.
    pub high: f64,
}

/// One curve in the legend.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// The curve, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// A shaded band around it (empty for none).
    pub band: Vec<Band>,
}

/// A reference line across the chart.
#[derive(Debug, Clone, PartialEq)]
pub enum Marker {
    /// A horizontal line at y (e.g. −2Δln L = 3.84).
    Horizontal {
        /// Height.
        y: f64,
        /// Text drawn at its left end.
        label: String,
    },
    /// A vertical line at x (e.g. the optimal threshold).
    Vertical {
        /// Position.
        x: f64,
        /// Text drawn at its top.
        label: String,
    },
}

/// One panel: title, axes, curves and reference lines.
#[derive(Debug, Clone, PartialEq)]
pub struct LineChart {
    /// Title above the panel.
    pub title: String,
    /// The x axis.
    pub x: Axis,
    /// The y axis.
    pub y: Axis,
    /// The curves, coloured in order by the categorical palette.
    pub series: Vec<Series>,
    /// Reference lines.
    pub markers: Vec<Marker>,
}

/// Draws `panels` one above the other into a PNG at `path` (1000 px wide, 700 px a panel).
pub fn line_chart(path: &Path, panels: &[LineChart]) -> Result<(), PlotError> {
    font::ensure()?;
    if panels.is_empty() {
        return Err(PlotError("no panels to draw".into()));
    }
    let root = BitMapBackend::new(path, (1000, 700 * panels.len() as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    for (area, panel) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
        draw_panel(area, panel)?;
    }
    root.present()
        .map_err(|e| PlotError(format!("cannot write {}: {e}", path.display())))
}

fn draw_panel(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    chart: &LineChart,
) -> Result<(), PlotError> {
    let xs = chart
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0));
    let x_range = chart.x.drawn_range(xs);
    let ys = chart.series.iter().flat_map(|s| {
        s.points
            .iter()
            .map(|p| p.1)
            .chain(s.band.iter().flat_map(|b| [b.low, b.high]))
    });
    let y_range = chart.y.drawn_range(ys);
    let mut ctx = ChartBuilder::on(area)
        .caption(&chart.title, (FAMILY, 28))
        .margin(20)
        .x_label_area_size(65)
        .y_label_area_size(95)
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)
        .map_err(plot_err)?;
    ctx.configure_mesh()
        .x_desc(chart.x.title.as_str())
        .y_desc(chart.y.title.as_str())
        .x_labels(chart.x.labels(x_range))
        .y_labels(chart.y.labels(y_range))
        .x_label_formatter(&|v| chart.x.label(*v))
        .y_label_formatter(&|v| chart.y.label(*v))
        .label_style((FAMILY, 18))
        .axis_desc_style((FAMILY, 22))
        .draw()
        .map_err(plot_err)?;
    let inside =
        |(x, y): (f64, f64)| -> Option<(f64, f64)> { Some((chart.x.map(x)?, chart.y.map(y)?)) };
    for (k, series) in chart.series.iter().enumerate() {
        let colour = category(k);
        let band: Vec<(f64, f64, f64)> = series
            .band
            .iter()
            .filter_map(|b| {
                let x = chart.x.map(b.x)?;
                // A band reaching zero on a log axis is drawn down to the axis.
                let low = chart.y.map(b.low).unwrap_or(y_range.0);
                Some((x, low, chart.y.map(b.high)?))
            })
            .collect();
        if band.len() > 1 {
            let outline: Vec<(f64, f64)> = band
                .iter()
                .map(|b| (b.0, b.2))
                .chain(band.iter().rev().map(|b| (b.0, b.1)))
                .collect();
            ctx.draw_series(std::iter::once(Polygon::new(outline, colour.mix(0.2))))
                .map_err(plot_err)?;
        }
        let points: Vec<(f64, f64)> = series.points.iter().filter_map(|&p| inside(p)).collect();
        ctx.draw_series(LineSeries::new(points, colour.stroke_width(3)))
            .map_err(plot_err)?
            .label(series.name.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 25, y)], colour.stroke_width(3))
            });
    }
    for marker in &chart.markers {
        let (line, label, at) = match marker {
            Marker::Horizontal { y, label } => match chart.y.map(*y) {
                Some(y) => (
                    [(x_range.0, y), (x_range.1, y)],
                    label,
                    (x_range.0 + 0.01 * (x_range.1 - x_range.0), y),
                ),
                None => continue,
            },
            Marker::Vertical { x, label } => match chart.x.map(*x) {
                Some(x) => (
                    [(x, y_range.0), (x, y_range.1)],
                    label,
                    (x, y_range.1 - 0.04 * (y_range.1 - y_range.0)),
                ),
                None => continue,
            },
        };
        ctx.draw_series(std::iter::once(PathElement::new(
            line.to_vec(),
            BLACK.mix(0.6).stroke_width(2),
        )))
        .map_err(plot_err)?;
        ctx.draw_series(std::iter::once(Text::new(
            label.clone(),
            at,
            (FAMILY, 18).into_font(),
        )))
        .map_err(plot_err)?;
    }
    if !chart.series.is_empty() {
        ctx.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FAMILY, 20))
            .draw()
            .map_err(plot_err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roc_like() -> LineChart {
        let points: Vec<(f64, f64)> = (1..50).map(|i| (i as f64, (i * i) as f64 * 0.3)).collect();
        LineChart {
            title: "test".into(),
            x: Axis::linear("signal"),
            y: Axis::log("background"),
            series: vec![Series {
                name: "curve".into(),
                band: points
                    .iter()
                    .map(|&(x, y)| Band {
                        x,
                        low: 0.5 * y,
                        high: 2.0 * y,
                    })
                    .collect(),
                points,
            }],
            markers: vec![
                Marker::Horizontal {
                    y: 3.84,
                    label: "95% CL".into(),
                },
                Marker::Vertical {
                    x: 20.0,
                    label: "optimum".into(),
                },
            ],
        }
    }

    #[test]
    fn log_axis_spans_whole_decades_and_drops_non_positive() {
        let axis = Axis::log("y");
        assert_eq!(
            axis.drawn_range([0.3, 0.0, -1.0, 250.0].into_iter()),
            (-1.0, 3.0)
        );
        assert_eq!(axis.map(0.0), None);
        assert_eq!(axis.label(2.0), "100");
        let linear = Axis::linear("x").with_range(-5.0, 15.0);
        assert_eq!(linear.drawn_range([1.0].into_iter()), (-5.0, 15.0));
    }

    #[test]
    fn draws_two_panels_to_a_png() {
        let dir = std::env::temp_dir().join(format!("hh4b-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("lines.png");
        line_chart(&path, &[roc_like(), roc_like()]).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn no_panels_is_an_error() {
        assert!(line_chart(Path::new("unused.png"), &[]).is_err());
    }
}
