//! A heat map as SVG: a metric over a grid of two parameters, one cell per grid point
//! coloured by value (viridis, on a log scale when every value is positive and they span
//! more than a decade), with a colour bar, the best cell marked and chosen cells outlined.
//!
//! Cells sit at their grid index, evenly, whatever the parameters' spacing: a log sweep's
//! cells are as even as its values are in log, and the ticks name the values. A grid point
//! without a value is drawn grey and said so in the legend.

use plotters::prelude::*;

use super::{Axis, Coord, SIZE, Scale, tick_label};

/// Viridis (matplotlib's, van der Walt & Smith 2015) at five even stops; perceptually
/// even and readable in grey.
const VIRIDIS: [(u8, u8, u8); 5] = [(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)];

/// Steps of the colour bar.
const BAR_STEPS: usize = 64;

/// Width of the colour bar's area, in SVG pixels.
const BAR_WIDTH: u32 = 110;

/// A metric over a grid of two parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct HeatMap {
    /// Caption above the map.
    pub title: String,
    /// The first parameter (horizontal); its scale is not used (cells are even).
    pub x: Axis,
    /// The second parameter (vertical).
    pub y: Axis,
    /// The first parameter's values, one per column.
    pub xs: Vec<f64>,
    /// The second parameter's values, one per row.
    pub ys: Vec<f64>,
    /// The metric at (xs[i], ys[j]) as `values[i][j]`; `None` or non-finite: no value.
    pub values: Vec<Vec<Option<f64>>>,
    /// What the colours show (the colour bar's label).
    pub metric: String,
    /// The cell `[i, j]` marked with a cross, and its legend text.
    pub marked: Option<([usize; 2], String)>,
    /// Cells outlined, and their legend text.
    pub outlined: (Vec<[usize; 2]>, String),
}

/// The viridis colour at `t` ∈ [0, 1].
fn viridis(t: f64) -> RGBColor {
    let at = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let k = (at.floor() as usize).min(VIRIDIS.len() - 2);
    let f = at - k as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

impl HeatMap {
    /// The finite values.
    fn finite(&self) -> impl Iterator<Item = f64> + Clone + '_ {
        self.values.iter().flatten().filter_map(|v| v.filter(|v| v.is_finite()))
    }

    /// The colour scale: log when every value is positive and they span more than a decade.
    fn scale(&self) -> Scale {
        let (lo, hi) = self.finite().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        if lo > 0.0 && hi > 10.0 * lo { Scale::Log } else { Scale::Linear }
    }

    /// The SVG document.
    pub fn to_svg(&self) -> anyhow::Result<String> {
        let mut svg = String::new();
        self.draw(&mut svg).map_err(|e| anyhow::anyhow!("drawing the heat map \"{}\": {e}", self.title))?;
        Ok(svg)
    }

    fn draw(&self, svg: &mut String) -> Result<(), Box<dyn std::error::Error>> {
        let scale = self.scale();
        let bar_axis = Axis { label: self.metric.clone(), unit: None, scale };
        let g = |v: f64| if scale == Scale::Log { v.log10() } else { v };
        let (lo, hi) = self.finite().map(g).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        let t = |v: f64| if hi > lo { (g(v) - lo) / (hi - lo) } else { 0.5 };
        let root = SVGBackend::with_string(svg, SIZE).into_drawing_area();
        root.fill(&WHITE)?;
        let (left, right) = root.split_horizontally(SIZE.0 - BAR_WIDTH);
        let (n, m) = (self.xs.len(), self.ys.len());
        let label = |values: &[f64], v: f64| {
            let k = v.round();
            let span = values.iter().fold(0.0f64, |s, x| s.max(x.abs()));
            if (v - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < values.len() { tick_label(values[k as usize], span) } else { String::new() }
        };
        let (x_label, y_label) = (|v: &f64| label(&self.xs, *v), |v: &f64| label(&self.ys, *v));
        let mut chart = ChartBuilder::on(&left)
            .caption(&self.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5..n as f64 - 0.5, -0.5..m as f64 - 0.5)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(n.max(2))
            .y_labels(m.max(2))
            .x_desc(self.x.description())
            .y_desc(self.y.description())
            .x_label_formatter(&x_label)
            .y_label_formatter(&y_label)
            .draw()?;
        let cell = |i: usize, j: usize| [(i as f64 - 0.5, j as f64 - 0.5), (i as f64 + 0.5, j as f64 + 0.5)];
        let grey = RGBColor(200, 200, 200);
        let cells = (0..n).flat_map(|i| (0..m).map(move |j| (i, j)));
        let missing = cells.clone().filter(|&(i, j)| !self.values[i][j].is_some_and(f64::is_finite)).count();
        chart.draw_series(cells.map(|(i, j)| {
            let colour = self.values[i][j].filter(|v| v.is_finite()).map_or(grey, |v| viridis(t(v)));
            Rectangle::new(cell(i, j), colour.filled())
        }))?;
        if missing > 0 {
            chart
                .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())?
                .label(format!("no value ({missing} grid points)"))
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], grey.filled()));
        }
        let (outlined, outline_text) = &self.outlined;
        chart
            .draw_series(outlined.iter().map(|&[i, j]| Rectangle::new(cell(i, j), RED.stroke_width(2))))?
            .label(outline_text.as_str())
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], RED.stroke_width(2)));
        if let Some(([i, j], text)) = &self.marked {
            let at = (*i as f64, *j as f64);
            chart
                .draw_series([Cross::new(at, 8, WHITE.stroke_width(3)), Cross::new(at, 8, BLACK.stroke_width(1))])?
                .label(text.as_str())
                .legend(|(x, y)| Cross::new((x + 5, y), 5, BLACK.stroke_width(1)));
        }
        chart.configure_series_labels().position(SeriesLabelPosition::UpperRight).background_style(WHITE.mix(0.85)).border_style(BLACK).draw()?;
        // The colour bar: the same colours against the metric's values on its own axis.
        let back = |u: f64| if scale == Scale::Log { 10f64.powf(u) } else { u };
        let (lo, hi) = if hi > lo { (lo, hi) } else { (lo - 0.5, hi + 0.5) };
        let steps: Vec<(f64, f64)> =
            (0..BAR_STEPS).map(|k| (back(lo + (hi - lo) * k as f64 / BAR_STEPS as f64), back(lo + (hi - lo) * (k + 1) as f64 / BAR_STEPS as f64))).collect();
        let coord: Coord = bar_axis.coord([back(lo), back(hi)].into_iter(), 0.0, 0.0);
        let span = back(hi) - back(lo);
        let bar_label = |v: &f64| tick_label(*v, span);
        let mut bar = ChartBuilder::on(&right).margin_top(44).margin_bottom(52).margin_right(8).y_label_area_size(64).build_cartesian_2d(0.0..1.0, coord)?;
        bar.configure_mesh().disable_mesh().disable_x_axis().y_desc(bar_axis.description()).y_label_formatter(&bar_label).draw()?;
        bar.draw_series(
            steps.iter().enumerate().map(|(k, &(a, b))| Rectangle::new([(0.0, a), (1.0, b)], viridis((k as f64 + 0.5) / BAR_STEPS as f64).filled())),
        )?;
        root.present()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map() -> HeatMap {
        let values = (0..4).map(|i| (0..3).map(|j| if (i, j) == (3, 2) { None } else { Some(1e-3 * 10f64.powi(i + j)) }).collect()).collect();
        HeatMap {
            title: "relative MSE over the sweep".into(),
            x: Axis::log("exponent", None),
            y: Axis::linear("albedo", None),
            xs: vec![10.0, 100.0, 1000.0, 10000.0],
            ys: vec![0.25, 0.5, 0.75],
            values,
            metric: "relative MSE".into(),
            marked: Some(([0, 0], "best (10, 0.25)".into())),
            outlined: (vec![[0, 0], [1, 0]], "within noise of the best".into()),
        }
    }

    #[test]
    fn cells_colour_bar_marks_and_legend_are_drawn() {
        let h = map();
        assert_eq!(h.scale(), Scale::Log, "positive values over decades");
        let svg = h.to_svg().unwrap();
        for text in [
            "relative MSE over the sweep",
            "exponent",
            "albedo",
            "relative MSE",
            "best (10, 0.25)",
            "within noise of the best",
            "no value (1 grid points)",
            "10000",
            "0.75",
        ] {
            assert!(svg.contains(text), "{text} missing");
        }
        let rects = svg.matches("<rect").count();
        // Background, 12 cells, 2 outlines, 3 legend samples plus the legend box, 64 bar steps.
        assert!(rects >= 12 + 2 + BAR_STEPS, "{rects}");
        let fills = |c: &str| svg.matches(&format!("fill=\"#{c}\"")).count();
        assert!(
            fills("440154") == 1 && fills("FDE725") >= 1,
            "the lowest cell is viridis' first colour, the highest its last (and the bar's last step rounds to it)"
        );
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
    }

    #[test]
    fn viridis_runs_from_purple_to_yellow_and_a_flat_map_draws() {
        assert_eq!((viridis(0.0), viridis(1.0), viridis(0.5)), (RGBColor(68, 1, 84), RGBColor(253, 231, 37), RGBColor(33, 145, 140)));
        let mut flat = map();
        flat.values = vec![vec![Some(2.0); 3]; 4];
        assert_eq!(flat.scale(), Scale::Linear);
        assert!(flat.to_svg().unwrap().contains("relative MSE"));
    }
}
