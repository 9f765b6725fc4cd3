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
    /// The `x` where the series has no value (an infeasible design, say): each is marked with a
    /// cross along the bottom of the plot, so that a gap is never mistaken for missing data.
    pub missing: Vec<f64>,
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
            missing: Vec::new(),
            marker: Marker::LineAndPoints,
            fill_above: false,
        }
    }

    /// A series over `x`, with a value at some of them: a point where there is one, a cross
    /// where there is none.
    pub fn with_gaps(
        name: impl Into<String>,
        values: impl IntoIterator<Item = (f64, Option<f64>)>,
    ) -> Self {
        let mut series = Self::new(name, Vec::new());
        for (x, y) in values {
            match y {
                Some(y) => series.points.push((x, y)),
                None => series.missing.push(x),
            }
        }
        series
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

/// A linear axis over a range with ticks of our choosing (plotters' own are not at 1-2-5
/// steps on a log axis drawn as `log10` values); its labels come from the chart's formatter.
struct Ticked {
    range: plotters::coord::types::RangedCoordf64,
    ticks: Vec<f64>,
}

impl Ticked {
    fn new(range: std::ops::Range<f64>, ticks: Vec<f64>) -> Self {
        Self {
            range: range.into(),
            ticks,
        }
    }
}

impl Ranged for Ticked {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.range.map(value, limit)
    }

    fn key_points<Hint: plotters::coord::ranged1d::KeyPointHint>(&self, _: Hint) -> Vec<f64> {
        self.ticks.clone()
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.range.range()
    }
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

/// The `x` where `series` has no value to draw: its missing values and, on a log axis, its
/// values of 0 or less.
fn gaps(chart: &Chart, series: &Series) -> Vec<f64> {
    let not_drawn = series
        .points
        .iter()
        .filter(|(_, y)| chart.log_y && *y <= 0.0)
        .map(|p| p.0);
    let gaps = series.missing.iter().copied().chain(not_drawn);
    gaps.filter(|x| x.is_finite()).collect()
}

/// `[lo, hi]` widened by 5% each side, or by a tenth around a single value (by 1 around 0);
/// with `floor_at_zero`, a range of values that are all non-negative never starts below 0.
fn padded(values: impl Iterator<Item = f64>, floor_at_zero: bool) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    let (a, b) = if span <= 1e-12 * lo.abs().max(1.0) {
        let half = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - half, hi + half)
    } else {
        (lo - 0.05 * span, hi + 0.05 * span)
    };
    if floor_at_zero && lo >= 0.0 {
        (a.max(0.0), b)
    } else {
        (a, b)
    }
}

/// Most ticks an axis gets.
const MAX_TICKS: usize = 10;

/// Ticks at 1, 2 or 5 times a power of ten across `[lo, hi]`, the finest step that gives at most
/// [`MAX_TICKS`] of them, and that step.
fn linear_ticks(lo: f64, hi: f64) -> (Vec<f64>, f64) {
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
        return (Vec::new(), 1.0);
    }
    let span = (hi - lo).max(f64::MIN_POSITIVE);
    let mut decade = 10f64.powf((span / MAX_TICKS as f64).log10().floor());
    loop {
        for m in [1.0, 2.0, 5.0] {
            let step = m * decade;
            let first = (lo / step - 1e-9).ceil() as i64;
            let last = (hi / step + 1e-9).floor() as i64;
            if last - first < MAX_TICKS as i64 {
                let ticks = (first..=last).map(|i| i as f64 * step).collect();
                return (ticks, step);
            }
        }
        decade *= 10.0;
    }
}

/// Ticks of a log axis over `[lo, hi]` (decades, as `log10` of the values): at 1-2-5 steps, or
/// at powers of ten (every few decades) when those are too many, or at every digit when a
/// 1-2-5 step gives fewer than three. A range narrower than that gets linear ticks.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let at = |mantissas: &[f64], every: i64| -> Vec<f64> {
        let (first, last) = (lo.floor() as i64, hi.ceil() as i64);
        (first..=last)
            .filter(|d| d.rem_euclid(every) == 0)
            .flat_map(|d| mantissas.iter().map(move |m| m.log10() + d as f64))
            .filter(|t| *t >= lo - 1e-9 && *t <= hi + 1e-9)
            .collect()
    };
    let steps = at(&[1.0, 2.0, 5.0], 1);
    if steps.len() > MAX_TICKS {
        let decades = (hi - lo).ceil() as i64;
        let every = (decades + MAX_TICKS as i64 - 1) / MAX_TICKS as i64;
        return at(&[1.0], every.max(1));
    }
    if steps.len() >= 3 {
        return steps;
    }
    let digits = at(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0], 1);
    if digits.len() >= 3 {
        return digits;
    }
    let (ticks, _) = linear_ticks(10f64.powf(lo), 10f64.powf(hi));
    ticks
        .into_iter()
        .filter(|v| *v > 0.0)
        .map(f64::log10)
        .collect()
}

/// A linear tick label with as many decimals as the step between ticks needs.
fn tick(v: f64, step: f64) -> String {
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s.trim_start_matches(['-', '0', '.']).is_empty() {
        s[1..].into()
    } else {
        s
    }
}

/// A log-axis label: at most three significant digits, in plain notation from 0.001 to 10^5.
fn significant(v: f64) -> String {
    let trim = |s: String| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').into()
        } else {
            s
        }
    };
    if (1e-3..1e5).contains(&v) {
        let decimals = (2 - v.log10().floor() as i32).max(0) as usize;
        trim(format!("{v:.decimals$}"))
    } else {
        let s = format!("{v:.2e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        format!("{}e{exponent}", trim(mantissa.to_string()))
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
    let points: Vec<Vec<(f64, f64)>> = chart.series.iter().map(|s| visible(chart, s)).collect();
    let gaps: Vec<Vec<f64>> = chart.series.iter().map(|s| gaps(chart, s)).collect();
    draw_legend(&legend, chart, &points, &gaps)?;
    let root = &plot;
    let xs = points.iter().flatten().map(|p| p.0);
    let (x0, x1) = padded(xs.chain(gaps.iter().flatten().copied()), true);
    let (y0, y1) = padded(points.iter().flatten().map(|p| p.1), !chart.log_y);
    let (x_ticks, x_step) = linear_ticks(x0, x1);
    let (y_ticks, y_step) = if chart.log_y {
        (log_ticks(y0, y1), 0.0)
    } else {
        linear_ticks(y0, y1)
    };
    let mut ctx = ChartBuilder::on(root)
        .caption(&chart.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(76)
        .build_cartesian_2d(Ticked::new(x0..x1, x_ticks), Ticked::new(y0..y1, y_ticks))
        .map_err(failed)?;
    let log_label = |v: &f64| significant(10f64.powf(*v));
    let linear_label = |v: &f64| tick(*v, y_step);
    let x_label = |v: &f64| tick(*v, x_step);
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
    let gap_y = y0 + 0.03 * (y1 - y0);
    for (i, ((series, pts), gaps)) in chart.series.iter().zip(&points).zip(&gaps).enumerate() {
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
        ctx.draw_series(
            gaps.iter()
                .map(|&x| Cross::new((x, gap_y), 5, color.stroke_width(2))),
        )
        .map_err(failed)?;
    }
    Ok(())
}

/// The legend, one row per series, in a column of its own so that it never hides data.
/// Markers in the legend are squares, so that the chart's circles are its data points; a
/// series with nothing to draw says so, and a last row explains the crosses of missing values.
fn draw_legend(
    area: &DrawingArea<SVGBackend, Shift>,
    chart: &Chart,
    points: &[Vec<(f64, f64)>],
    gaps: &[Vec<f64>],
) -> DrawResult<()> {
    let style = ("sans-serif", 12).into_font().color(&BLACK);
    let row = |i: usize| 44 + 20 * i as i32;
    let fit = |name: String| -> String {
        if name.chars().count() > 30 {
            name.chars().take(29).collect::<String>() + "…"
        } else {
            name
        }
    };
    for (i, (series, pts)) in chart.series.iter().zip(points).enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let y = row(i);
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
        let name = if pts.is_empty() {
            format!("{} (no value)", fit(series.name.clone()))
        } else {
            fit(series.name.clone())
        };
        area.draw(&Text::new(name, (28, y - 7), style.clone()))
            .map_err(failed)?;
    }
    if gaps.iter().any(|g| !g.is_empty()) {
        let y = row(chart.series.len());
        area.draw(&Cross::new((13, y), 5, BLACK.stroke_width(2)))
            .map_err(failed)?;
        let says = if chart.log_y {
            "no value, or 0 (log axis)"
        } else {
            "no value (infeasible)"
        };
        area.draw(&Text::new(says, (28, y - 7), style))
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
        let lo = if lo.is_finite() { lo } else { 0.0 };
        let span = if hi > lo { hi - lo } else { 1.0 };
        let (z_ticks, z_step) = linear_ticks(lo, lo + span);
        let (xe, ye) = (edges(&map.x), edges(&map.y));
        let (x0, x1) = padded(xe.iter().copied(), false);
        let (y0, y1) = padded(ye.iter().copied(), false);
        let ((x_ticks, x_step), (y_ticks, y_step)) = (linear_ticks(x0, x1), linear_ticks(y0, y1));
        let mut ctx = ChartBuilder::on(&main)
            .caption(&map.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(76)
            .build_cartesian_2d(Ticked::new(x0..x1, x_ticks), Ticked::new(y0..y1, y_ticks))
            .map_err(failed)?;
        let (x_label, y_label) = (|v: &f64| tick(*v, x_step), |v: &f64| tick(*v, y_step));
        ctx.configure_mesh()
            .disable_mesh()
            .x_desc(map.x_label.as_str())
            .y_desc(map.y_label.as_str())
            .x_label_formatter(&x_label)
            .y_label_formatter(&y_label)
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
            .build_cartesian_2d(0.0..1.0, Ticked::new(lo..lo + span, z_ticks))
            .map_err(failed)?;
        let z_label = |v: &f64| tick(*v, z_step);
        legend
            .configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_label_formatter(&z_label)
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
    fn log_labels_keep_three_digits_and_no_trailing_zeros() {
        assert_eq!(significant(0.0631), "0.0631");
        assert_eq!(significant(1.58), "1.58");
        assert_eq!(significant(250.0), "250");
        assert_eq!(significant(0.05), "0.05");
        assert_eq!(significant(10f64.powf(2f64.log10() - 3.0)), "0.002");
        assert_eq!(significant(1.5e-7), "1.5e-7");
        assert_eq!(significant(2e5), "2e5");
    }

    fn labels(ticks: &[f64]) -> Vec<String> {
        ticks.iter().map(|t| significant(10f64.powf(*t))).collect()
    }

    #[test]
    fn log_ticks_step_one_two_five() {
        // 0.012 to 3.4: 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2.
        let ticks = log_ticks(0.012f64.log10(), 3.4f64.log10());
        assert_eq!(
            labels(&ticks),
            ["0.02", "0.05", "0.1", "0.2", "0.5", "1", "2"]
        );
        // Twelve decades: a tick every other power of ten.
        let ticks = log_ticks(-9.5, 2.5);
        assert_eq!(labels(&ticks), ["1e-8", "1e-6", "1e-4", "0.01", "1", "100"]);
        // Within a factor of three: every digit.
        let ticks = log_ticks(1.5f64.log10(), 4.5f64.log10());
        assert_eq!(labels(&ticks), ["2", "3", "4"]);
        // Narrower still: linear steps.
        let ticks = log_ticks(1.1f64.log10(), 1.3f64.log10());
        assert_eq!(labels(&ticks), ["1.1", "1.15", "1.2", "1.25", "1.3"]);
    }

    #[test]
    fn linear_ticks_step_one_two_five_with_the_digits_they_need() {
        let (ticks, step) = linear_ticks(-0.03, 0.61);
        assert_eq!(step, 0.1);
        let shown: Vec<String> = ticks.iter().map(|t| tick(*t, step)).collect();
        assert_eq!(shown, ["0.0", "0.1", "0.2", "0.3", "0.4", "0.5", "0.6"]);
        let (ticks, step) = linear_ticks(0.0447, 0.0553);
        assert_eq!(step, 0.002);
        let shown: Vec<String> = ticks.iter().map(|t| tick(*t, step)).collect();
        assert_eq!(shown, ["0.046", "0.048", "0.050", "0.052", "0.054"]);
        assert_eq!(tick(-1e-17, 0.1), "0.0");
    }

    #[test]
    fn a_constant_series_gets_an_axis_around_its_value() {
        // A constant MATI of 0.05 s: 0.045 to 0.055, not -0.45 to 0.55.
        let (lo, hi) = padded([0.05, 0.05].into_iter(), true);
        assert!(
            (lo - 0.045).abs() < 1e-15 && (hi - 0.055).abs() < 1e-15,
            "{lo} {hi}"
        );
        assert_eq!(padded([0.0].into_iter(), true), (0.0, 1.0));
        assert_eq!(padded([-2.0].into_iter(), true), (-2.2, -1.8));
        // Non-negative values never get an axis below 0; others are padded as they are.
        assert_eq!(padded([0.01, 1.01].into_iter(), true), (0.0, 1.06));
        let (lo, _) = padded([0.01, 1.01].into_iter(), false);
        assert!((lo + 0.04).abs() < 1e-15);
    }

    #[test]
    fn missing_values_are_crossed_and_explained() {
        let mut c = chart();
        c.series[1] = Series::with_gaps("b", [(0.0, Some(0.5)), (1.0, None), (2.0, None)]);
        c.series.push(Series::with_gaps("c", [(0.0, None)]));
        let svg = c.to_svg().unwrap();
        assert_eq!(c.series[1].missing, [1.0, 2.0]);
        assert_eq!(svg.matches("<circle").count(), 3);
        assert!(svg.contains("no value (infeasible)"));
        assert!(svg.contains("c (no value)"));
        assert!(!svg.contains("a (no value)"));
        // Each cross is two lines 2 px wide: three crosses in the plot, one in the legend.
        let crossing = |s: &str| s.matches(r#"stroke-width="2" x1="#).count();
        assert_eq!(crossing(&chart().to_svg().unwrap()), 0);
        assert_eq!(crossing(&svg), 2 * 4);
    }

    #[test]
    fn the_scale_runs_from_dark_to_light() {
        assert_eq!(scale_colour(0.0), RGBColor(68, 1, 84));
        assert_eq!(scale_colour(1.0), RGBColor(253, 231, 37));
    }
}
