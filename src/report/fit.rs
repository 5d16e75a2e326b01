//! The report's fit section: the swept parameter(s) fitted to the metric the manifest's
//! `fit:` names (`crate::manifest::fit`), by `crate::fit`, with its figure and the numbers
//! `summary.json` carries under `fit`.
//!
//! One parameter: a plot of the metric against it (log axis for a log sweep) marking the
//! best grid point, the refined best with its 68 % interval and, when a `truth.json` knows
//! it, the true value. Two: a heat map of the metric with the best cell marked and the
//! cells within the noise of the best outlined.
//!
//! What is fitted is each point's metric less its noise floor's mean, the value the
//! render's Monte Carlo noise alone gives it (`crate::compare::noise`): for an error like
//! the relative MSE, E[metric] ≈ model error + noise variance, and the noise varies along
//! the sweep (a sharper highlight is noisier), so the raw metric's minimum is pulled toward
//! the parameter values whose renders are least noisy; the excess over the floor is not. A
//! metric that is better higher (SSIM) is fitted negated (floor − value).

use serde::Serialize;

use crate::compare::noise::Better;
use crate::fit::{self, CurveFit, Interval, MapFit, MetricMap, Sample, Spacing, curve::TRIALS};
use crate::manifest::fit::FitSpec;
use crate::plot::{Axis, Colour, HeatMap, Mark, Plot, Series};

/// One sweep point's value of the fitted metric.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GridPoint {
    /// The fitted parameters' values, in the order of `parameter`.
    pub at: Vec<f64>,
    /// The metric's value.
    pub value: f64,
    /// Its Monte Carlo noise (noise-floor standard deviation), when the render had a
    /// variance to draw it from.
    pub noise: Option<f64>,
    /// Its noise floor's mean (what noise alone gives it), likewise.
    pub floor: Option<f64>,
}

impl GridPoint {
    /// The metric beyond its noise floor: value − floor mean (the value without a floor).
    pub fn excess(&self) -> f64 {
        self.value - self.floor.unwrap_or(0.0)
    }
}

/// What was fitted.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Fitted {
    /// One parameter.
    Curve(CurveFit),
    /// Two.
    Map(MapFit),
}

/// The fit as the report shows it and `summary.json` carries it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FitReport {
    /// The fitted path, or the two paths.
    pub parameter: serde_json::Value,
    /// `compare.REGION.METRIC`.
    pub metric: String,
    /// `manifest` when `fit:` asked for this fit, `default` when it is the default.
    pub chosen_by: &'static str,
    /// The refined best (one parameter) or the best cell's values (two); `null` without a fit.
    pub best: serde_json::Value,
    /// The 68 % interval of each best value (`{low, high}`, or a list of two); `null`
    /// without a fit.
    pub uncertainty: serde_json::Value,
    /// The result in one sentence (`exponent = 182 (68 %: 171 to 195); truth 180`).
    pub statement: String,
    /// How best and uncertainty were found.
    pub method: String,
    /// The true value(s) from an input's `truth.json`, `null` when none knows them.
    pub truth: serde_json::Value,
    /// Every sweep point that has the metric.
    pub grid: Vec<GridPoint>,
    /// Sweep points without the metric (their compare stage failed or did not record it).
    pub left_out: usize,
    /// The fit's details.
    pub fitted: Option<Fitted>,
    /// Why there is no fit, when there is none.
    pub problem: Option<String>,
}

/// The method, in words, for one parameter.
fn curve_method(c: &CurveFit, noisy: bool) -> String {
    let scale = if c.spacing == Spacing::Log { "in log₁₀ of the parameter (a log-spaced sweep)" } else { "in the parameter" };
    let floor = "fitted: each point's metric less its noise floor's mean, what the render's noise alone gives it";
    let noise = if noisy {
        format!(
            "68 % interval: the 15.9th to 84.1st percentile of the refined best over {TRIALS} refits, each point's metric moved by its Monte Carlo noise (noise-floor standard deviation) times a seeded normal draw"
        )
    } else {
        "no interval: the renders have no variance to draw the metric's Monte Carlo noise from".to_string()
    };
    format!("Best: {}, {scale}; {floor}. {noise}.", c.refinement.describe())
}

const MAP_METHOD: &str = "Best: the grid cell of lowest metric less its noise floor's mean (what the render's noise alone gives it). Uncertainty: the range of each parameter over the cells whose metric is within one standard deviation of the difference from the best's (√(σ² + σ_best²), σ each cell's Monte Carlo noise).";

impl FitReport {
    /// Fits `points` (the metric was better `better`, and `left_out` points lacked it) as
    /// `spec` asks; `truth` holds the true values where known.
    pub fn build(spec: &FitSpec, better: Better, points: Vec<GridPoint>, left_out: usize, truth: Vec<Option<f64>>) -> FitReport {
        let parameter = match spec.parameters.as_slice() {
            [one] => serde_json::Value::from(one.clone()),
            many => serde_json::Value::from(many.to_vec()),
        };
        let truth = match truth.as_slice() {
            [one] => serde_json::to_value(one).expect("a number serialises"),
            many if many.iter().all(Option::is_some) => serde_json::to_value(many).expect("numbers serialise"),
            _ => serde_json::Value::Null,
        };
        let mut report = FitReport {
            parameter,
            metric: spec.metric_path(),
            chosen_by: if spec.asked { "manifest" } else { "default" },
            best: serde_json::Value::Null,
            uncertainty: serde_json::Value::Null,
            statement: String::new(),
            method: String::new(),
            truth,
            grid: points,
            left_out,
            fitted: None,
            problem: None,
        };
        match report.fit(better) {
            Ok(()) => report.statement = report.statement(),
            Err(e) => {
                report.statement = format!("No fit of {}: {e:#}", report.metric);
                report.problem = Some(format!("{e:#}"));
            }
        }
        report
    }

    /// Runs the fit on the grid.
    fn fit(&mut self, better: Better) -> anyhow::Result<()> {
        let sign = match better {
            Better::Lower => 1.0,
            Better::Higher => -1.0,
            Better::NearOne => anyhow::bail!("{} is best at 1, not at a minimum; fit by another metric", self.metric),
        };
        let noisy = self.grid.iter().any(|p| p.noise.is_some_and(|n| n > 0.0));
        match self.grid.first().map(|p| p.at.len()) {
            None => anyhow::bail!("no sweep point has {}", self.metric),
            Some(1) => {
                let samples: Vec<Sample> = self.grid.iter().map(|p| Sample { x: p.at[0], value: sign * p.excess(), noise: p.noise.unwrap_or(0.0) }).collect();
                let mut c = fit::curve::fit(&samples)?;
                c.grid_value *= sign;
                self.best = c.best.into();
                self.uncertainty = serde_json::to_value(c.uncertainty)?;
                self.method = curve_method(&c, noisy);
                self.fitted = Some(Fitted::Curve(c));
            }
            Some(_) => {
                let points: Vec<(f64, f64, f64, f64)> = self.grid.iter().map(|p| (p.at[0], p.at[1], sign * p.excess(), p.noise.unwrap_or(0.0))).collect();
                let mut m = fit::map::fit(&MetricMap::from_points(&points)?)?;
                m.value *= sign;
                self.best = serde_json::to_value(m.best)?;
                self.uncertainty = serde_json::to_value(m.uncertainty)?;
                self.method = if noisy {
                    MAP_METHOD.to_string()
                } else {
                    format!("{MAP_METHOD} The renders have no variance, so the region is the best cell and its equals.")
                };
                self.fitted = Some(Fitted::Map(m));
            }
        }
        Ok(())
    }

    /// The fitted values in one sentence, by [`CurveFit`] or [`MapFit`].
    fn statement(&self) -> String {
        let paths = self.paths();
        let truth = |k: usize| {
            let t = if paths.len() == 1 { self.truth.as_f64() } else { self.truth.get(k).and_then(serde_json::Value::as_f64) };
            t.map_or_else(String::new, |t| format!("; truth {}", number(t)))
        };
        match &self.fitted {
            Some(Fitted::Curve(c)) => {
                format!(
                    "Fitted by {}: {} = {} (68 %: {} to {}){}",
                    self.metric,
                    paths[0],
                    number(c.best),
                    number(c.uncertainty.low),
                    number(c.uncertainty.high),
                    truth(0)
                )
            }
            Some(Fitted::Map(m)) => {
                let each: Vec<String> = (0..2)
                    .map(|k| {
                        format!(
                            "{} = {} (within noise: {} to {}){}",
                            paths[k],
                            number(m.best[k]),
                            number(m.uncertainty[k].low),
                            number(m.uncertainty[k].high),
                            truth(k)
                        )
                    })
                    .collect();
                format!("Fitted by {}: {}", self.metric, each.join(", "))
            }
            None => String::new(),
        }
    }

    /// The paths fitted.
    fn paths(&self) -> Vec<String> {
        match &self.parameter {
            serde_json::Value::Array(v) => v.iter().map(crate::report::cell_text).collect(),
            one => vec![crate::report::cell_text(one)],
        }
    }

    /// What is fitted and plotted: the metric beyond its noise floor, or the metric itself
    /// when no point has a floor.
    fn fitted_name(&self) -> String {
        if self.grid.iter().any(|p| p.floor.is_some()) { format!("{} − its noise floor", self.metric) } else { self.metric.clone() }
    }

    /// The figure (SVG markup): the fitted metric against the parameter, or the heat map.
    pub fn figure(&self) -> anyhow::Result<Option<String>> {
        let paths = self.paths();
        let name = self.fitted_name();
        let title = format!("{name} over the sweep");
        match &self.fitted {
            None => Ok(None),
            Some(Fitted::Curve(c)) => {
                let x = if c.spacing == Spacing::Log { Axis::log(&paths[0], None) } else { Axis::linear(&paths[0], None) };
                let mut plot = Plot::new(&title, x, Axis::linear(&name, None));
                let mut grid: Vec<(f64, f64)> = self.grid.iter().map(|p| (p.at[0], p.excess())).collect();
                grid.sort_by(|a, b| a.0.total_cmp(&b.0));
                let Interval { low, high } = c.uncertainty;
                let y = c.grid_value;
                plot.series.push(Series { name: name.clone(), colour: Colour::nth(2), mark: Mark::Line, points: grid });
                plot.series.push(Series {
                    name: format!("best grid point, {}", number(c.grid_best)),
                    colour: Colour::nth(3),
                    mark: Mark::Dots,
                    points: vec![(c.grid_best, y)],
                });
                plot.series.push(Series {
                    name: format!("refined best {} (68 %: {} to {})", number(c.best), number(low), number(high)),
                    colour: Colour::nth(0),
                    mark: Mark::Dots,
                    points: vec![(c.best, y)],
                });
                plot.series.push(Series {
                    name: "68 % interval from Monte Carlo noise".into(),
                    colour: Colour::nth(0),
                    mark: Mark::Line,
                    points: vec![(low, y), (high, y)],
                });
                if let Some(t) = self.truth.as_f64() {
                    let (lo, hi) = self.grid.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.excess()), hi.max(p.excess())));
                    plot.series.push(Series {
                        name: format!("truth {}", number(t)),
                        colour: Colour::nth(1),
                        mark: Mark::Dashed,
                        points: vec![(t, lo), (t, hi)],
                    });
                }
                Ok(Some(plot.to_svg()?))
            }
            Some(Fitted::Map(m)) => {
                let map = MetricMap::from_points(&self.grid.iter().map(|p| (p.at[0], p.at[1], p.excess(), 0.0)).collect::<Vec<_>>())?;
                let axis = |k: usize| {
                    if m.spacing[k] == Spacing::Log { Axis::log(&paths[k], None) } else { Axis::linear(&paths[k], None) }
                };
                let heat = HeatMap {
                    title,
                    x: axis(0),
                    y: axis(1),
                    xs: map.xs,
                    ys: map.ys,
                    values: map.values,
                    metric: name,
                    marked: Some((m.cell, format!("best ({}, {})", number(m.best[0]), number(m.best[1])))),
                    outlined: (m.region.clone(), "within Monte Carlo noise of the best".into()),
                };
                Ok(Some(heat.to_svg()?))
            }
        }
    }
}

/// A parameter value with four significant digits, for legends.
fn number(x: f64) -> String {
    let rounded: f64 = format!("{x:.3e}").parse().unwrap_or(x);
    format!("{rounded}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(parameters: &[&str]) -> FitSpec {
        FitSpec { parameters: parameters.iter().map(|p| p.to_string()).collect(), region: "ball".into(), metric: "relative_mse".into(), asked: true }
    }

    #[test]
    fn one_parameter_is_fitted_plotted_and_summarised() {
        let points: Vec<GridPoint> = [10.0, 30.0, 100.0, 300.0, 1000.0]
            .iter()
            .map(|&x: &f64| GridPoint { at: vec![x], value: (x.log10() - 180f64.log10()).powi(2) + 0.01, noise: Some(0.002), floor: Some(0.01) })
            .collect();
        let r = FitReport::build(&spec(&["exponent"]), Better::Lower, points, 1, vec![Some(180.0)]);
        assert_eq!(r.problem, None);
        let best = r.best.as_f64().unwrap();
        assert!((best / 180.0 - 1.0).abs() < 1e-9, "{best}");
        let (low, high) = (r.uncertainty["low"].as_f64().unwrap(), r.uncertainty["high"].as_f64().unwrap());
        assert!(low < best && best < high && high / low < 1.5, "{low} … {high}");
        assert_eq!((r.truth.as_f64(), r.left_out, r.chosen_by, r.metric.as_str()), (Some(180.0), 1, "manifest", "compare.ball.relative_mse"));
        assert!(r.method.contains("log₁₀") && r.method.contains("parabola"), "{}", r.method);
        let svg = r.figure().unwrap().unwrap();
        for text in ["compare.ball.relative_mse − its noise floor over the sweep", "best grid point, 300", "refined best 180", "68 % interval", "truth 180"] {
            assert!(svg.contains(text), "{text} missing");
        }
        let json = serde_json::to_value(&r).unwrap();
        assert_eq!((json["parameter"].as_str(), json["fitted"]["curve"]["refinement"].as_str()), (Some("exponent"), Some("parabola")));
    }

    #[test]
    fn a_similarity_is_fitted_at_its_maximum_and_a_ratio_is_refused() {
        let points: Vec<GridPoint> = [1.0, 2.0, 3.0].iter().map(|&x: &f64| GridPoint { at: vec![x], value: 1.0 - (x - 2.2).powi(2), noise: None, floor: None }).collect();
        let r = FitReport::build(&spec(&["a"]), Better::Higher, points.clone(), 0, vec![None]);
        assert!((r.best.as_f64().unwrap() - 2.2).abs() < 1e-12 && r.truth.is_null(), "{r:?}");
        assert_eq!(r.uncertainty, serde_json::json!({"low": r.best, "high": r.best}));
        assert!(r.method.contains("no variance"), "{}", r.method);
        let r = FitReport::build(&spec(&["a"]), Better::NearOne, points, 0, vec![None]);
        assert!(r.problem.unwrap().contains("best at 1") && r.best.is_null());
        let none = FitReport::build(&spec(&["a"]), Better::Lower, vec![], 3, vec![None]);
        assert!(none.problem.as_deref().unwrap().contains("no sweep point") && none.figure().unwrap().is_none());
    }

    #[test]
    fn two_parameters_give_a_map() {
        let mut points = Vec::new();
        for a in [1.0, 2.0, 3.0] {
            for b in [0.1, 0.2, 0.3, 0.4] {
                points.push(GridPoint { at: vec![a, b], value: (a - 2.0).powi(2) + 10.0 * (b - 0.3f64).powi(2), noise: Some(0.05), floor: None });
            }
        }
        let r = FitReport::build(&spec(&["exponent", "albedo"]), Better::Lower, points, 0, vec![Some(2.0), None]);
        assert_eq!((r.best.clone(), r.truth.clone()), (serde_json::json!([2.0, 0.3]), serde_json::Value::Null));
        assert_eq!(r.parameter, serde_json::json!(["exponent", "albedo"]));
        let svg = r.figure().unwrap().unwrap();
        assert!(svg.contains("best (2, 0.3)") && svg.contains("within Monte Carlo noise of the best"));
    }
}
