//! x–y line plots as SVG text (plotters, SVG backend): a typed description of a figure
//! (title, axes with units on a linear or log scale, series of points each with a name, a
//! colour and a mark), drawn one way for every stage that plots.
//!
//! Points that cannot be drawn (a coordinate NaN, ±∞ or beyond ±1e300, or ≤ 0 on a log
//! axis) are left out and counted, never drawn somewhere wrong: the series' legend entry
//! says how many of its points are missing (an empty series reads "(no points)") and a
//! warning is logged, so a curve never vanishes silently. Axis ranges cover the drawable
//! points only. Nothing panics; the only error is plotters failing to draw.
//!
//! A metric over two parameters is a [`HeatMap`] ([`heatmap`]).

pub mod heatmap;

pub use heatmap::HeatMap;

use std::ops::Range;
use std::path::Path;

use anyhow::Context as _;
use plotters::coord::combinators::{BindKeyPoints, IntoLogRange, LogCoord, WithKeyPoints};
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

/// The size of every plot, in SVG pixels.
const SIZE: (u32, u32) = (760, 520);

/// Magnitudes beyond this (and, on a log axis, below its inverse) are not drawable: no
/// quantity plotted here comes near, and it keeps every axis span finite.
const LIMIT: f64 = 1e300;

/// A figure: a title, two axes and the series drawn on them.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    /// Caption above the plot.
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// Drawn in order (later on top); listed in the legend in order.
    pub series: Vec<Series>,
}

/// One axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// What is plotted (`wavelength`).
    pub label: String,
    /// Its unit (`nm`), shown in parentheses after the label; `None` for a pure number.
    pub unit: Option<String>,
    /// Linear or logarithmic.
    pub scale: Scale,
}

/// How values map to positions along an axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// Equal differences, equal distances.
    Linear,
    /// Equal ratios, equal distances (base 10 ticks); only values > 0 can be drawn.
    Log,
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    /// A solid line through the points in order.
    Line,
    /// A dashed line through the points in order (reference values).
    Dashed,
    /// A dot at each point.
    Dots,
    /// A cross (×) at each point: a second set of points, told from dots without colour.
    Crosses,
    /// A filled triangle at each point: a third set of points.
    Triangles,
    /// A translucent area enclosed by the points in order: a band, its lower edge left to
    /// right and then its upper edge right to left.
    Band,
}

impl Mark {
    /// The point marks, in the order sets of points take them (photo 1, 2, 3, …), so that
    /// sets of points that share a colour still differ in shape.
    pub const POINTS: [Mark; 3] = [Mark::Dots, Mark::Crosses, Mark::Triangles];
}

/// An sRGB colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Colour(pub u8, pub u8, pub u8);

impl Colour {
    /// Red (a camera's red channel).
    pub const RED: Colour = Colour(200, 30, 30);
    /// Green.
    pub const GREEN: Colour = Colour(20, 140, 40);
    /// Blue.
    pub const BLUE: Colour = Colour(30, 60, 200);
    /// Grey.
    pub const GREY: Colour = Colour(90, 90, 90);

    /// The `i`-th colour of a palette of eight that stay apart on white (red, green, blue
    /// and grey first, so channel `c` of a camera is `nth(c)`), repeating after eight.
    pub fn nth(i: usize) -> Colour {
        const PALETTE: [Colour; 8] =
            [Colour::RED, Colour::GREEN, Colour::BLUE, Colour::GREY, Colour(230, 120, 0), Colour(130, 50, 160), Colour(0, 140, 140), Colour(140, 90, 40)];
        PALETTE[i % PALETTE.len()]
    }

    fn rgb(self) -> RGBColor {
        RGBColor(self.0, self.1, self.2)
    }
}

/// One series of points.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text; an empty name keeps the series out of the legend (e.g. dots that
    /// belong to the line of the same colour, as the axis label explains).
    pub name: String,
    /// Its colour.
    pub colour: Colour,
    /// How it is drawn.
    pub mark: Mark,
    /// (x, y) points, in drawing order for lines.
    pub points: Vec<(f64, f64)>,
}

impl Axis {
    /// A linear axis.
    pub fn linear(label: &str, unit: Option<&str>) -> Axis {
        Axis { label: label.to_string(), unit: unit.map(str::to_string), scale: Scale::Linear }
    }

    /// A logarithmic axis.
    pub fn log(label: &str, unit: Option<&str>) -> Axis {
        Axis { label: label.to_string(), unit: unit.map(str::to_string), scale: Scale::Log }
    }

    /// The text under or beside the axis: `label (unit)`.
    fn description(&self) -> String {
        match &self.unit {
            Some(unit) => format!("{} ({unit})", self.label),
            None => self.label.clone(),
        }
    }

    /// Whether `v` can be placed on this axis: within ±[`LIMIT`] (so spans and padded
    /// ends stay finite), and on a log axis also in (1/[`LIMIT`], [`LIMIT`]).
    fn drawable(&self, v: f64) -> bool {
        match self.scale {
            Scale::Linear => v.abs() <= LIMIT,
            Scale::Log => v > 1.0 / LIMIT && v <= LIMIT,
        }
    }

    /// The axis's coordinate over `values` (drawable ones), widened by `pad` of the span on
    /// a linear axis and by `pad_decades` on a log axis at each end; a single value gets
    /// room around it, no value the range 0–1 (1–10 on a log axis).
    fn coord(&self, values: impl Iterator<Item = f64>, pad: f64, pad_decades: f64) -> Coord {
        let log = self.scale == Scale::Log;
        let to = |v: f64| if log { v.log10() } else { v };
        let (lo, hi) = values.map(to).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        let (lo, hi) = match (lo <= hi, lo < hi) {
            (false, _) => (0.0, 1.0),
            (true, false) if log => (lo - 1.0, hi + 1.0),
            (true, false) => {
                let room = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
                (lo - room, hi + room)
            }
            (true, true) => (lo, hi),
        };
        if log {
            let range = 10f64.powf(lo - pad_decades)..10f64.powf(hi + pad_decades);
            let (bold, light) = log_ticks(&range);
            Coord::Log(range.log_scale().with_key_points(bold).with_light_points(light))
        } else {
            let pad = pad * (hi - lo);
            Coord::Linear((lo - pad..hi + pad).into())
        }
    }
}

/// Tick values of a log axis over `range`: bold at each decade (and at 2× and 5× when the
/// range spans three decades or fewer), light at 1× … 9× each decade.
fn log_ticks(range: &Range<f64>) -> (Vec<f64>, Vec<f64>) {
    let (k0, k1) = (range.start.log10().floor() as i32, range.end.log10().ceil() as i32);
    let few_decades = (range.end / range.start).log10() <= 3.0;
    let at = |mantissas: &[f64]| (k0..=k1).flat_map(|k| mantissas.iter().map(move |m| m * 10f64.powi(k))).filter(|v| range.contains(v)).collect::<Vec<f64>>();
    let bold = if few_decades { at(&[1.0, 2.0, 5.0]) } else { at(&[1.0]) };
    (bold, at(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]))
}

/// A tick label: the value rounded to 6 significant digits in its shortest form (`10`,
/// `0.01`, `450`), not plotters' `10.0`; `0` for a tick within 1e-9 of the axis's `span` of
/// zero (a linear tick computed as 0 ± rounding).
fn tick_label(v: f64, span: f64) -> String {
    if v.abs() <= 1e-9 * span {
        return "0".to_string();
    }
    let rounded: f64 = format!("{v:.5e}").parse().unwrap_or(v);
    format!("{rounded}")
}

/// Where the legend goes: the corner of the plot whose quarter-width, third-height box
/// holds the fewest drawn points (upper right on a tie), so it hides as little as it can.
/// `at` are the points as fractions of the axes' ranges.
fn legend_corner(at: impl Iterator<Item = (f64, f64)>) -> SeriesLabelPosition {
    let corners = [SeriesLabelPosition::UpperRight, SeriesLabelPosition::UpperLeft, SeriesLabelPosition::LowerRight, SeriesLabelPosition::LowerLeft];
    let mut count = [0usize; 4];
    for (x, y) in at {
        let (right, left, upper, lower) = (x > 0.75, x < 0.25, y > 2.0 / 3.0, y < 1.0 / 3.0);
        for (c, inside) in count.iter_mut().zip([right && upper, left && upper, right && lower, left && lower]) {
            *c += inside as usize;
        }
    }
    let best = (0..4).min_by_key(|&i| count[i]).unwrap_or(0);
    corners[best].clone()
}

/// A linear or log axis coordinate, as one type so that one drawing routine serves both.
enum Coord {
    Linear(RangedCoordf64),
    Log(WithKeyPoints<LogCoord<f64>>),
}

impl Ranged for Coord {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        match self {
            Coord::Linear(c) => c.map(value, limit),
            Coord::Log(c) => c.map(value, limit),
        }
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        match self {
            Coord::Linear(c) => c.key_points(hint),
            Coord::Log(c) => c.key_points(hint),
        }
    }

    fn range(&self) -> Range<f64> {
        match self {
            Coord::Linear(c) => c.range(),
            Coord::Log(c) => c.range(),
        }
    }
}

impl Plot {
    /// A plot with no series yet.
    pub fn new(title: &str, x: Axis, y: Axis) -> Plot {
        Plot { title: title.to_string(), x, y, series: Vec::new() }
    }

    /// The drawable points of `s`.
    fn drawable<'a>(&'a self, s: &'a Series) -> impl Iterator<Item = (f64, f64)> + Clone + 'a {
        s.points.iter().copied().filter(|&(x, y)| self.x.drawable(x) && self.y.drawable(y))
    }

    /// The legend text of `s`, saying how many of its points are not drawn.
    fn legend_text(&self, s: &Series) -> String {
        let drawn = self.drawable(s).count();
        if drawn == 0 {
            format!("{} (no points)", s.name)
        } else if drawn == s.points.len() {
            s.name.clone()
        } else {
            format!("{} ({} of {} points not drawable, left out)", s.name, s.points.len() - drawn, s.points.len())
        }
    }

    /// The SVG document.
    pub fn to_svg(&self) -> anyhow::Result<String> {
        for s in &self.series {
            let left_out = s.points.len() - self.drawable(s).count();
            if left_out > 0 {
                tracing::warn!("plot \"{}\", series \"{}\": {left_out} of {} points not drawable (NaN, ±∞, beyond ±1e300, or ≤ 0 on a log axis), left out", self.title, s.name, s.points.len());
            }
        }
        let mut svg = String::new();
        self.draw(&mut svg).map_err(|e| anyhow::anyhow!("{e}")).with_context(|| format!("drawing the plot \"{}\"", self.title))?;
        Ok(svg)
    }

    /// Writes the SVG document to `path`.
    pub fn write_svg(&self, path: &Path) -> anyhow::Result<()> {
        let svg = self.to_svg().with_context(|| format!("writing {}", path.display()))?;
        std::fs::write(path, svg).with_context(|| format!("writing {}", path.display()))
    }

    fn draw(&self, svg: &mut String) -> Result<(), Box<dyn std::error::Error>> {
        let all = || self.series.iter().flat_map(|s| self.drawable(s));
        let x = self.x.coord(all().map(|p| p.0), 0.02, 0.1);
        let y = self.y.coord(all().map(|p| p.1), 0.05, 0.3);
        const N: i32 = 1 << 20;
        let fraction = |c: &Coord, v: f64| c.map(&v, (0, N)) as f64 / N as f64;
        let legend_at = legend_corner(all().map(|(px, py)| (fraction(&x, px), fraction(&y, py))));
        let span = |c: &Coord| c.range().end - c.range().start;
        let (x_span, y_span) = (span(&x), span(&y));
        let (x_label, y_label) = (|v: &f64| tick_label(*v, x_span), |v: &f64| tick_label(*v, y_span));
        let root = SVGBackend::with_string(svg, SIZE).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root).caption(&self.title, ("sans-serif", 20)).margin(12).x_label_area_size(40).y_label_area_size(60).build_cartesian_2d(x, y)?;
        chart.configure_mesh().x_desc(self.x.description()).y_desc(self.y.description()).x_label_formatter(&x_label).y_label_formatter(&y_label).draw()?;
        for s in &self.series {
            let colour = s.colour.rgb();
            let points = self.drawable(s);
            let drawn = match s.mark {
                Mark::Line => chart.draw_series(LineSeries::new(points, colour.stroke_width(2)))?,
                Mark::Dashed => chart.draw_series(DashedLineSeries::new(points, 6, 4, colour.stroke_width(1)))?,
                Mark::Dots => chart.draw_series(points.map(|p| Circle::new(p, 3, colour.filled())))?,
                Mark::Crosses => chart.draw_series(points.map(|p| Cross::new(p, 4, colour.stroke_width(2))))?,
                Mark::Triangles => chart.draw_series(points.map(|p| TriangleMarker::new(p, 4, colour.filled())))?,
                Mark::Band => chart.draw_series(std::iter::once(Polygon::new(points.collect::<Vec<_>>(), colour.mix(0.2).filled())))?,
            };
            if !s.name.is_empty() {
                drawn.label(self.legend_text(s));
                match s.mark {
                    Mark::Line => {
                        drawn.legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
                    }
                    Mark::Dashed => {
                        drawn.legend(move |(x, y)| DashedPathElement::new(vec![(x, y), (x + 18, y)], 5, 3, colour.stroke_width(1)));
                    }
                    Mark::Dots => {
                        drawn.legend(move |(x, y)| Circle::new((x + 9, y), 3, colour.filled()));
                    }
                    Mark::Crosses => {
                        drawn.legend(move |(x, y)| Cross::new((x + 9, y), 4, colour.stroke_width(2)));
                    }
                    Mark::Triangles => {
                        drawn.legend(move |(x, y)| TriangleMarker::new((x + 9, y), 4, colour.filled()));
                    }
                    Mark::Band => {
                        drawn.legend(move |(x, y)| Rectangle::new([(x, y - 4), (x + 18, y + 4)], colour.mix(0.2).filled()));
                    }
                }
            }
        }
        chart.configure_series_labels().position(legend_at).background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
        root.present()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn known() -> Plot {
        let mut p = Plot::new("Sensitivities", Axis::linear("wavelength", Some("nm")), Axis::linear("relative sensitivity", None));
        p.series.push(Series { name: "fitted red".into(), colour: Colour::RED, mark: Mark::Line, points: vec![(400.0, 0.0), (500.0, 0.2), (600.0, 1.0)] });
        p.series.push(Series { name: "fitted blue".into(), colour: Colour::BLUE, mark: Mark::Line, points: vec![(400.0, 0.9), (500.0, 0.3), (600.0, 0.0)] });
        p.series.push(Series { name: "greys".into(), colour: Colour::GREY, mark: Mark::Dots, points: vec![(450.0, 0.2), (550.0, 0.6)] });
        p
    }

    /// `rgb(r,g,b)` as plotters writes a colour in SVG attributes.
    fn svg_colour(c: Colour) -> String {
        format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
    }

    #[test]
    fn svg_has_the_title_axis_labels_and_one_line_per_series() {
        let svg = known().to_svg().unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..80]);
        for text in ["Sensitivities", "wavelength (nm)", "relative sensitivity", "fitted red", "fitted blue", "greys"] {
            assert!(svg.contains(text), "{text} missing");
        }
        // Each line series is one polyline through its points, plus its legend sample.
        for c in [Colour::RED, Colour::BLUE] {
            let lines = svg.lines().filter(|l| l.contains("<polyline") && l.contains(&svg_colour(c))).count();
            assert_eq!(lines, 2, "{c:?}");
        }
        // Dots: one circle per point, plus the legend's.
        assert_eq!(svg.lines().filter(|l| l.contains("<circle") && l.contains(&svg_colour(Colour::GREY))).count(), 3);
    }

    #[test]
    fn undrawable_points_are_left_out_and_said_so_and_empty_series_do_not_panic() {
        let mut p = known();
        p.series[0].points.push((650.0, f64::NAN));
        p.series[1].points.push((f64::INFINITY, 0.5));
        p.series.push(Series { name: "nothing".into(), colour: Colour::nth(4), mark: Mark::Dashed, points: vec![] });
        let svg = p.to_svg().unwrap();
        assert!(svg.contains("fitted red (1 of 4 points not drawable, left out)") && svg.contains("fitted blue (1 of 4 points not drawable, left out)"));
        assert!(svg.contains("nothing (no points)"));
        assert!(!svg.contains("NaN") && !svg.contains("inf"), "no coordinate is written from an undrawable point");
        // Only empty series, and a log axis with nothing positive: still a plot, no panic.
        let mut empty = Plot::new("Empty", Axis::log("spp", None), Axis::log("error", Some("%")));
        empty.series.push(Series { name: "none".into(), colour: Colour::RED, mark: Mark::Line, points: vec![(0.0, -1.0), (-2.0, 3.0)] });
        let svg = empty.to_svg().unwrap();
        assert!(svg.contains("Empty") && svg.contains("none (no points)") && svg.contains("error (%)"));
    }

    #[test]
    fn log_axes_tick_at_decades_and_label_them_plainly() {
        let (bold, light) = log_ticks(&(0.8..320.0));
        assert_eq!(bold.iter().map(|&v| tick_label(v, 1.0)).collect::<Vec<_>>(), ["1", "2", "5", "10", "20", "50", "100", "200"]);
        assert_eq!(light.len(), 2 + 9 + 9 + 3);
        let (bold, _) = log_ticks(&(5e-4..2e3));
        assert_eq!(bold.iter().map(|&v| tick_label(v, 1.0)).collect::<Vec<_>>(), ["0.001", "0.01", "0.1", "1", "10", "100", "1000"]);
        assert_eq!((tick_label(0.1 + 0.2, 1.0), tick_label(-2.2e-16, 2.0), tick_label(1e-12, 1e-6)), ("0.3".into(), "0".into(), "0.000000000001".into()));
        let mut p = Plot::new("Noise", Axis::log("paths per pixel", None), Axis::log("RMS ΔE00 per pixel", None));
        p.series.push(Series { name: "A".into(), colour: Colour::nth(0), mark: Mark::Line, points: vec![(1.0, 12.0), (256.0, 0.8)] });
        let svg = p.to_svg().unwrap();
        assert!(svg.contains("\n100\n") && !svg.contains("\n100.0\n"), "plain tick labels");
    }

    #[test]
    fn the_legend_goes_to_the_emptiest_corner() {
        let diagonal = (0..=20).map(|i| (i as f64 / 20.0, i as f64 / 20.0));
        assert!(matches!(legend_corner(diagonal.clone()), SeriesLabelPosition::UpperLeft));
        assert!(matches!(legend_corner(diagonal.map(|(x, y)| (x, 1.0 - y))), SeriesLabelPosition::UpperRight));
        assert!(matches!(legend_corner([(0.9, 0.9), (0.1, 0.9)].into_iter()), SeriesLabelPosition::LowerRight));
        assert!(matches!(legend_corner(std::iter::empty()), SeriesLabelPosition::UpperRight));
    }

    #[test]
    fn extreme_and_single_values_give_finite_axes() {
        for (x, y) in [(Axis::linear("x", None), Axis::linear("y", None)), (Axis::log("x", None), Axis::log("y", None))] {
            let mut p = Plot::new("Extremes", x, y);
            let points = vec![(1e308, 1.0), (-1e301, 2.0), (1.0, 5e-324), (1e-310, 3.0), (2.0, 1e299)];
            p.series.push(Series { name: "wild".into(), colour: Colour::nth(9), mark: Mark::Line, points });
            p.series.push(Series { name: "one".into(), colour: Colour::nth(1), mark: Mark::Dots, points: vec![(5.0, 5.0)] });
            let svg = p.to_svg().unwrap();
            let scale = p.x.scale;
            let left_out = if scale == Scale::Log { 4 } else { 2 };
            assert!(svg.contains(&format!("wild ({left_out} of 5 points not drawable, left out)")), "{scale:?}");
            assert!(!svg.contains("NaN") && !svg.contains("inf"), "{scale:?}");
        }
        let mut single = Plot::new("Single", Axis::log("x", None), Axis::linear("y", None));
        single.series.push(Series { name: "one".into(), colour: Colour::RED, mark: Mark::Dots, points: vec![(3.0, 0.0)] });
        let svg = single.to_svg().unwrap();
        assert_eq!(svg.lines().filter(|l| l.contains("<circle") && l.contains(&svg_colour(Colour::RED))).count(), 2);
    }
}
