//! SVG plots of a calibration (plotters, SVG backend): one linear x–y plot with lines,
//! dashed lines and dots, which the calibration's four figures are made of.

use std::path::Path;

use anyhow::Context as _;
use plotters::prelude::*;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A solid line.
    Line,
    /// A dashed line (reference values).
    Dashed,
    /// Dots.
    Dots,
}

/// One series of a plot.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub style: Style,
    /// Colour: 0 red, 1 green, 2 blue, 3 grey.
    pub colour: usize,
}

const COLOURS: [RGBColor; 4] = [RGBColor(200, 30, 30), RGBColor(20, 140, 40), RGBColor(30, 60, 200), RGBColor(90, 90, 90)];

/// Writes an SVG plot of `series` to `path`.
pub fn plot(path: &Path, title: &str, x_desc: &str, y_desc: &str, series: &[Series]) -> anyhow::Result<()> {
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let pts = || series.iter().flat_map(|s| s.points.iter()).filter(|p| p.0.is_finite() && p.1.is_finite());
        let (x0, x1) = pts().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let (y0, y1) = pts().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let (x0, x1) = if x0 < x1 { (x0, x1) } else { (0.0, 1.0) };
        let (y0, y1) = if y0 < y1 { (y0, y1) } else { (y0.min(0.0) - 1.0, y1.max(0.0) + 1.0) };
        let pad = 0.05 * (y1 - y0);
        let root = SVGBackend::new(path, (720, 480)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))?;
        chart.configure_mesh().x_desc(x_desc).y_desc(y_desc).draw()?;
        for s in series {
            let colour = COLOURS[s.colour % COLOURS.len()];
            let points = s.points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite());
            match s.style {
                Style::Line => {
                    chart
                        .draw_series(LineSeries::new(points, colour.stroke_width(2)))?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
                }
                Style::Dashed => {
                    chart
                        .draw_series(DashedLineSeries::new(points, 6, 4, colour.stroke_width(1)))?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(1)));
                }
                Style::Dots => {
                    chart
                        .draw_series(points.map(|p| Circle::new(p, 3, colour.filled())))?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| Circle::new((x + 9, y), 3, colour.filled()));
                }
            }
        }
        chart.configure_series_labels().position(SeriesLabelPosition::UpperRight).background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| anyhow::anyhow!("{e}")).with_context(|| format!("drawing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_an_svg_with_every_series_in_the_legend() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.svg");
        let series = [
            Series { label: "fitted red".into(), points: vec![(400.0, 0.0), (500.0, 0.2), (600.0, 1.0)], style: Style::Line, colour: 0 },
            Series { label: "true red".into(), points: vec![(400.0, 0.0), (600.0, 0.9)], style: Style::Dashed, colour: 0 },
            Series { label: "greys".into(), points: vec![(0.5, 0.2), (f64::NAN, 1.0)], style: Style::Dots, colour: 3 },
        ];
        plot(&path, "Sensitivities", "wavelength (nm)", "relative", &series).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(svg.starts_with("<svg") && ["fitted red", "true red", "greys", "wavelength (nm)"].iter().all(|s| svg.contains(s)));
    }
}
