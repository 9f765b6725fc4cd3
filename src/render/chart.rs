//! Line charts and heat maps as SVG, drawn with `plotters` at 800 x 500. Text is left to the
//! viewer's sans-serif font, so no font files are needed, and the output depends only on the
//! input: the same chart gives the same bytes.

use plotters::coord::Shift;
use plotters::prelude::*;

/// Size of every chart, pixels: readable on screen and in print.
pub const SIZE: (u32, u32) = (800, 500);

/// Okabe-Ito colours: distinguishable with every common colour-vision deficiency.
const PALETTE: [RGBColor; 8] = [
    RGBColor(0x00, 0x72, 0xB2),
    RGBColor(0xD5, 0x5E, 0x00),
    RGBColor(0x00, 0x9E, 0x73),
    RGBColor(0xCC, 0x79, 0xA7),
    RGBColor(0xE6, 0x9F, 0x00),
    RGBColor(0x56, 0xB4, 0xE9),
    RGBColor(0x00, 0x00, 0x00),
    RGBColor(0xF0, 0xE4, 0x42),
];

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// A line through the points.
    Line,
    /// A line, and a dot on each point.
    LineAndPoints,
    /// Dots only.
    Points,
}

/// One named series of `(x, y)` points; non-finite points (and, on a log axis, non-positive
/// ones) are left out.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Its name in the legend.
    pub name: String,
    /// The points, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub marker: Marker,
    /// Shade the region above the line (a feasible region, say).
    pub fill_above: bool,
}

impl Series {
    /// A series drawn as a line with a dot on each point.
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.into(),
            points,
            marker: Marker::LineAndPoints,
            fill_above: false,
        }
    }
}

/// A line chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// Title above the plot.
    pub title: String,
    /// Horizontal axis label, with its unit.
    pub x_label: String,
    /// Vertical axis label, with its unit.
    pub y_label: String,
    /// A logarithmic vertical axis.
    pub log_y: bool,
    /// The series, one colour each.
    pub series: Vec<Series>,
}

/// A heat map of `z[i][j]` over `x[j]` (columns) and `y[i]` (rows); absent values are grey.
#[derive(Debug, Clone, PartialEq)]
pub struct Heatmap {
    /// Title above the plot.
    pub title: String,
    /// Horizontal axis label, with its unit.
    pub x_label: String,
    /// Vertical axis label, with its unit.
    pub y_label: String,
    /// What the colour shows, with its unit.
    pub z_label: String,
    /// Column coordinates, ascending or descending.
    pub x: Vec<f64>,
    /// Row coordinates.
    pub y: Vec<f64>,
    /// `z[row][column]`.
    pub z: Vec<Vec<Option<f64>>>,
}

/// A chart the drawing backend could not draw; the backend's own words.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the chart could not be drawn: {0}")]
pub struct RenderError(pub String);

type DrawResult<T> = Result<T, RenderError>;

fn failed<E: std::fmt::Debug>(e: E) -> RenderError {
    RenderError(format!("{e:?}"))
}

/// The visible points of `series` on the chart's axes.
fn visible(chart: &Chart, series: &Series) -> Vec<(f64, f64)> {
    series
        .points
        .iter()
        .filter(|(x, y)| x.is_finite() && y.is_finite() && (!chart.log_y || *y > 0.0))
        .map(|&(x, y)| (x, if chart.log_y { y.log10() } else { y }))
        .collect()
}

/// `[lo, hi]` widened by 5% each side, or by a unit around a single value.
fn padded(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(1.0) {
        let half = (0.1 * lo.abs()).max(0.5);
        return (lo - half, hi + half);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

/// A tick label: few digits, no trailing noise.
fn tick(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// A log-axis label: three significant digits, in plain notation from 0.001 to 10^5.
fn significant(v: f64) -> String {
    if (1e-3..1e5).contains(&v) {
        let decimals = (2 - v.log10().floor() as i32).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.2e}")
    }
}

/// The chart as an SVG document.
pub fn render_chart(chart: &Chart) -> DrawResult<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        draw_chart(&root, chart)?;
        root.present().map_err(failed)?;
    }
    Ok(svg)
}

impl Chart {
    /// The chart as an SVG document.
    pub fn to_svg(&self) -> DrawResult<String> {
        render_chart(self)
    }
}

/// Width of the legend column at the right of a chart, pixels.
const LEGEND_WIDTH: u32 = 210;

fn draw_chart(root: &DrawingArea<SVGBackend, Shift>, chart: &Chart) -> DrawResult<()> {
    root.fill(&WHITE).map_err(failed)?;
    let (plot, legend) = root.split_horizontally(SIZE.0 - LEGEND_WIDTH);
    draw_legend(&legend, chart)?;
    let root = &plot;
    let points: Vec<Vec<(f64, f64)>> = chart.series.iter().map(|s| visible(chart, s)).collect();
    let (x0, x1) = padded(points.iter().flatten().map(|p| p.0));
    let (y0, y1) = padded(points.iter().flatten().map(|p| p.1));
    let mut ctx = ChartBuilder::on(root)
        .caption(&chart.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(76)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(failed)?;
    let log_label = |v: &f64| significant(10f64.powf(*v));
    let linear_label = |v: &f64| tick(*v);
    let x_label = |v: &f64| tick(*v);
    let y_label: &dyn Fn(&f64) -> String = if chart.log_y {
        &log_label
    } else {
        &linear_label
    };
    ctx.configure_mesh()
        .x_desc(chart.x_label.as_str())
        .y_desc(chart.y_label.as_str())
        .x_label_formatter(&x_label)
        .y_label_formatter(y_label)
        .axis_desc_style(("sans-serif", 16))
        .label_style(("sans-serif", 13))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(failed)?;
    for (i, (series, pts)) in chart.series.iter().zip(&points).enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        if series.fill_above && !pts.is_empty() {
            ctx.draw_series(AreaSeries::new(pts.iter().copied(), y1, color.mix(0.15)))
                .map_err(failed)?;
        }
        if series.marker != Marker::Points {
            ctx.draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
                .map_err(failed)?;
        }
        if series.marker != Marker::Line {
            ctx.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(failed)?;
        }
    }
    Ok(())
}

/// The legend, one row per series, in a column of its own so that it never hides data.
/// Markers in the legend are squares, so that the chart's circles are its data points.
fn draw_legend(area: &DrawingArea<SVGBackend, Shift>, chart: &Chart) -> DrawResult<()> {
    let style = ("sans-serif", 12).into_font().color(&BLACK);
    for (i, series) in chart.series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let y = 44 + 20 * i as i32;
        if series.marker == Marker::Points {
            area.draw(&Rectangle::new([(8, y - 4), (16, y + 4)], color.filled()))
                .map_err(failed)?;
        } else {
            area.draw(&PathElement::new(
                vec![(4, y), (22, y)],
                color.stroke_width(2),
            ))
            .map_err(failed)?;
        }
        let mut name = series.name.clone();
        if name.chars().count() > 30 {
            name = name.chars().take(29).collect::<String>() + "…";
        }
        area.draw(&Text::new(name, (28, y - 7), style.clone()))
            .map_err(failed)?;
    }
    Ok(())
}

/// The colour of `t` in `[0, 1]` on a perceptually ordered dark-blue to yellow scale.
fn scale_colour(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f64;
    let mix = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Cell edges around sorted-or-not coordinates: midpoints between neighbours, half a step beyond
/// the ends.
fn edges(c: &[f64]) -> Vec<f64> {
    match c {
        [] => vec![],
        [only] => vec![only - 0.5, only + 0.5],
        _ => {
            let mut e = Vec::with_capacity(c.len() + 1);
            e.push(c[0] - 0.5 * (c[1] - c[0]));
            e.extend(c.windows(2).map(|w| 0.5 * (w[0] + w[1])));
            let n = c.len();
            e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
            e
        }
    }
}

/// The heat map as an SVG document, with a colour bar.
pub fn render_heatmap(map: &Heatmap) -> DrawResult<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(failed)?;
        let (main, bar) = root.split_horizontally(680);
        let values = map
            .z
            .iter()
            .flatten()
            .flatten()
            .copied()
            .filter(|v| v.is_finite());
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        let span = if hi > lo { hi - lo } else { 1.0 };
        let (xe, ye) = (edges(&map.x), edges(&map.y));
        let (x0, x1) = padded(xe.iter().copied());
        let (y0, y1) = padded(ye.iter().copied());
        let mut ctx = ChartBuilder::on(&main)
            .caption(&map.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(76)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(failed)?;
        let label = |v: &f64| tick(*v);
        ctx.configure_mesh()
            .disable_mesh()
            .x_desc(map.x_label.as_str())
            .y_desc(map.y_label.as_str())
            .x_label_formatter(&label)
            .y_label_formatter(&label)
            .axis_desc_style(("sans-serif", 16))
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(failed)?;
        let cells = map.z.iter().enumerate().flat_map(|(i, row)| {
            let (xe, ye) = (&xe, &ye);
            row.iter().enumerate().map(move |(j, z)| {
                let colour = match z {
                    Some(v) if v.is_finite() => scale_colour((v - lo) / span).filled(),
                    _ => RGBColor(200, 200, 200).filled(),
                };
                Rectangle::new([(xe[j], ye[i]), (xe[j + 1], ye[i + 1])], colour)
            })
        });
        ctx.draw_series(cells).map_err(failed)?;
        let mut legend = ChartBuilder::on(&bar)
            .margin_top(44)
            .margin_bottom(60)
            .margin_right(8)
            .y_label_area_size(64)
            .caption(map.z_label.as_str(), ("sans-serif", 13))
            .build_cartesian_2d(0.0..1.0, lo..(lo + span))
            .map_err(failed)?;
        legend
            .configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_label_formatter(&label)
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(failed)?;
        const BANDS: usize = 64;
        legend
            .draw_series((0..BANDS).map(|k| {
                let (a, b) = (k as f64 / BANDS as f64, (k + 1) as f64 / BANDS as f64);
                Rectangle::new(
                    [(0.0, lo + a * span), (1.0, lo + b * span)],
                    scale_colour(0.5 * (a + b)).filled(),
                )
            }))
            .map_err(failed)?;
        root.present().map_err(failed)?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart() -> Chart {
        Chart {
            title: "t".into(),
            x_label: "x (s)".into(),
            y_label: "y".into(),
            log_y: false,
            series: vec![
                Series::new("a", vec![(0.0, 1.0), (1.0, 2.0), (2.0, f64::NAN)]),
                Series::new("b", vec![(0.0, 0.5), (1.0, 0.7)]),
            ],
        }
    }

    #[test]
    fn the_same_chart_gives_the_same_bytes() {
        let a = chart().to_svg().unwrap();
        assert_eq!(a, chart().to_svg().unwrap());
        assert!(a.starts_with("<svg"));
        assert!(a.contains("x (s)"));
        // One dot per finite point: two per series here.
        assert_eq!(a.matches("<circle").count(), 4);
    }

    #[test]
    fn a_log_axis_leaves_out_non_positive_values() {
        let mut c = chart();
        c.log_y = true;
        c.series[1].points.push((2.0, 0.0));
        let svg = c.to_svg().unwrap();
        assert_eq!(svg.matches("<circle").count(), 4);
    }

    #[test]
    fn heatmaps_shade_every_cell() {
        let map = Heatmap {
            title: "h".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            z_label: "cost".into(),
            x: vec![0.0, 1.0, 2.0],
            y: vec![0.0, 1.0],
            z: vec![
                vec![Some(1.0), Some(2.0), None],
                vec![Some(3.0), Some(4.0), Some(5.0)],
            ],
        };
        let svg = render_heatmap(&map).unwrap();
        assert_eq!(svg, render_heatmap(&map).unwrap());
        // Six cells, 64 colour-bar bands, and the backgrounds.
        assert!(svg.matches("<rect").count() >= 6 + 64);
    }

    #[test]
    fn log_labels_keep_three_digits() {
        assert_eq!(significant(0.0631), "0.0631");
        assert_eq!(significant(1.58), "1.58");
        assert_eq!(significant(250.0), "250");
        assert_eq!(significant(1.5e-7), "1.50e-7");
    }

    #[test]
    fn the_scale_runs_from_dark_to_light() {
        assert_eq!(scale_colour(0.0), RGBColor(68, 1, 84));
        assert_eq!(scale_colour(1.0), RGBColor(253, 231, 37));
    }
}
