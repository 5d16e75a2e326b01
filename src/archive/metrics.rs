//! An entry's headline metrics, each with the Monte Carlo uncertainty recorded with it, so
//! that a change between two commits can be told from render noise ([`Metric::beyond`]).
//!
//! From the report's `summary.json` and the verdict's `compare` stage's `comparison.json`
//! ([`crate::stages::compare`]):
//!
//! - `fit.best` (one fitted parameter): the fit's refined best; its uncertainty is half the
//!   width of its 68 % interval from Monte Carlo noise (one standard deviation of a normal);
//! - `relative_mse` over the whole image: the noise floor's standard deviation of that
//!   metric, what a perfect model's render would scatter by;
//! - `mean_delta_e2000` over the chart's patches: √(Σ sᵢ²)/n from the patches' noise floors
//!   sᵢ (independent patches); `max_delta_e2000`: the noise floor of the patch that has it;
//! - `z_beyond_fraction` and `wall_seconds` (the stages' wall times): no uncertainty is
//!   recorded, so a difference is shown, never flagged.

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// How many standard deviations of the difference a change must exceed to be flagged: a
/// difference of noise alone (normal) exceeds 3 σ in 0.27 % of comparisons.
pub const FLAG_SIGMAS: f64 = 3.0;

/// A headline metric.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metric {
    /// `relative_mse`, `fit.best`, ….
    pub name: String,
    /// Its value.
    pub value: f64,
    /// Its Monte Carlo standard deviation, where one is recorded.
    pub uncertainty: Option<f64>,
}

impl Metric {
    /// Whether `b` differs from `a` by more than [`FLAG_SIGMAS`] standard deviations of the
    /// difference √(σa² + σb²) (the two runs' noise independent; renders sharing a seed are
    /// correlated, which makes the flag conservative); `None` when either lacks an
    /// uncertainty.
    pub fn beyond(a: &Metric, b: &Metric) -> Option<bool> {
        let sigma = a.uncertainty?.hypot(b.uncertainty?);
        Some((b.value - a.value).abs() > FLAG_SIGMAS * sigma)
    }
}

/// The headline metrics of a report's `summary.json`, with uncertainties from
/// `comparison` (the verdict's compare stage's `comparison.json`, when there is one), and
/// the stages' total wall time.
pub fn headline(summary: &Value, comparison: Option<&Value>, wall_seconds: f64) -> Vec<Metric> {
    let null = Value::Null;
    let comparison = comparison.unwrap_or(&null);
    let mut out = Vec::new();
    let fit = &summary["fit"];
    if let (Some(best), Some(low), Some(high)) = (fit["best"].as_f64(), fit["uncertainty"]["low"].as_f64(), fit["uncertainty"]["high"].as_f64()) {
        out.push(Metric {
            name: "fit.best".into(),
            value: best,
            uncertainty: Some((high - low) / 2.0),
        });
    }
    let verdict = &summary["metrics"];
    let patches: Vec<(f64, Option<f64>)> = comparison["chart"]["patches"]
        .as_array()
        .map(|p| {
            p.iter()
                .filter_map(|p| Some((p["delta_e2000"].as_f64()?, p["noise"]["std_dev"].as_f64())))
                .collect()
        })
        .unwrap_or_default();
    let floors: Option<Vec<f64>> = patches.iter().map(|p| p.1).collect();
    let mean_sigma = floors
        .filter(|f| !f.is_empty())
        .map(|f| f.iter().map(|s| s * s).sum::<f64>().sqrt() / f.len() as f64);
    let max_sigma = patches.iter().max_by(|a, b| a.0.total_cmp(&b.0)).and_then(|p| p.1);
    let image_sigma = comparison["camera"]["regions"]
        .as_array()
        .and_then(|r| r.iter().find(|r| r["region"] == crate::manifest::compare::WHOLE))
        .and_then(|r| r["metrics"].as_array()?.iter().find(|m| m["name"] == "relative_mse")?["noise"]["std_dev"].as_f64());
    for (name, uncertainty) in [
        ("relative_mse", image_sigma),
        ("mean_delta_e2000", mean_sigma),
        ("max_delta_e2000", max_sigma),
        ("z_beyond_fraction", None),
    ] {
        if let Some(value) = verdict[name].as_f64() {
            out.push(Metric {
                name: name.into(),
                value,
                uncertainty,
            });
        }
    }
    out.push(Metric {
        name: "wall_seconds".into(),
        value: wall_seconds,
        uncertainty: None,
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uncertainties_come_from_the_fit_interval_and_the_noise_floors() {
        let summary = serde_json::json!({
            "fit": {"best": 180.0, "uncertainty": {"low": 170.0, "high": 194.0}},
            "metrics": {"relative_mse": 0.5, "mean_delta_e2000": 1.5, "max_delta_e2000": 3.0, "z_beyond_fraction": 0.01},
        });
        let comparison = serde_json::json!({
            "camera": {"regions": [{"region": "ball", "metrics": []}, {"region": "image", "metrics": [{"name": "rmse", "noise": {"std_dev": 9.0}}, {"name": "relative_mse", "noise": {"std_dev": 0.02}}]}]},
            "chart": {"patches": [{"delta_e2000": 1.0, "noise": {"std_dev": 0.3}}, {"delta_e2000": 3.0, "noise": {"std_dev": 0.4}}]},
        });
        let m = headline(&summary, Some(&comparison), 12.0);
        let get = |n: &str| m.iter().find(|m| m.name == n).unwrap();
        assert_eq!(get("fit.best").uncertainty, Some(12.0));
        assert_eq!(get("relative_mse").uncertainty, Some(0.02));
        assert!((get("mean_delta_e2000").uncertainty.unwrap() - 0.25).abs() < 1e-12, "√(0.09 + 0.16) / 2");
        assert_eq!(get("max_delta_e2000").uncertainty, Some(0.4));
        assert_eq!((get("z_beyond_fraction").uncertainty, get("wall_seconds").value), (None, 12.0));

        let (a, b) = (
            get("relative_mse").clone(),
            Metric {
                value: 0.5 + 3.0 * 0.02 * 2f64.sqrt() * 1.01,
                ..get("relative_mse").clone()
            },
        );
        assert_eq!(Metric::beyond(&a, &b), Some(true));
        assert_eq!(Metric::beyond(&a, &Metric { value: 0.55, ..a.clone() }), Some(false));
        assert_eq!(Metric::beyond(get("wall_seconds"), get("wall_seconds")), None);
        assert_eq!(headline(&Value::Null, None, 1.0).len(), 1, "wall time only");
    }
}
