//! The report's verdict: how well the render matches the photograph, read from a `compare`
//! stage's metrics and its `comparison.json` (see [`crate::stages::compare`]): mean and
//! largest CIEDE2000 over the chart's patches (the record's `chart`), relative MSE
//! over the whole image, and how much of the difference is beyond the render's Monte Carlo
//! noise (the stage's `beyond_noise` and the whole image's z summary: the share of pixels
//! with |z| > 3, against the 0.27% noise alone gives, and the χ² p-value).

use serde::{Deserialize, Serialize};

use crate::compare::noise::EXPECTED_BEYOND;
use crate::manifest::compare::WHOLE;
use crate::stage::Artifact;

/// Match quality of one comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Match {
    /// The compare stage's label.
    pub stage: String,
    /// Chart patches with a CIEDE2000.
    pub patches: usize,
    /// Mean CIEDE2000 over the chart patches.
    pub mean_delta_e2000: Option<f64>,
    /// Largest CIEDE2000 over the chart patches.
    pub max_delta_e2000: Option<f64>,
    /// Relative MSE over the whole image (0 = identical).
    pub relative_mse: Option<f64>,
    /// Whether some metric or z summary says the difference is more than Monte Carlo noise;
    /// `None` when the render has no variance to judge by.
    pub beyond_noise: Option<bool>,
    /// The largest share, over the camera channels, of the whole image's pixels with
    /// |z| > 3.
    pub z_beyond_fraction: Option<f64>,
    /// That share when the difference is noise alone.
    pub z_expected_fraction: f64,
    /// The whole image's χ² p-value (small: more than noise).
    pub z_p_value: Option<f64>,
}

impl Match {
    /// The match quality of compare stage `stage`'s result `a`.
    pub fn of(stage: &str, a: &Artifact) -> anyhow::Result<Match> {
        let number = |k: &str| a.meta.get(k).and_then(serde_json::Value::as_f64);
        let record: serde_json::Value = match a.files.get("comparison.json") {
            Some(path) => {
                let text = crate::userfile::read_to_string(path, super::figure::MAX_FIGURE_BYTES)?;
                serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{} is not JSON: {e}", path.display()))?
            }
            None => serde_json::Value::Null,
        };
        let chart = &record["chart"];
        let regions = record["camera"]["regions"].as_array().cloned().unwrap_or_default();
        let z = regions.into_iter().find(|r| r["region"] == WHOLE).map(|r| r["z"].clone()).filter(|z| !z.is_null());
        let z_beyond_fraction = z
            .as_ref()
            .and_then(|z| {
                z["channels"]
                    .as_array()
                    .map(|c| c.iter().filter_map(|c| c["beyond_threshold"].as_f64()).fold(f64::NAN, f64::max))
            })
            .filter(|f| f.is_finite());
        Ok(Match {
            stage: stage.to_string(),
            patches: chart["patches"].as_array().map_or(0, Vec::len),
            mean_delta_e2000: chart["mean"].as_f64(),
            max_delta_e2000: chart["max"].as_f64(),
            relative_mse: number(&format!("{WHOLE}.relative_mse")),
            beyond_noise: a.meta.get("beyond_noise").and_then(serde_json::Value::as_bool),
            z_beyond_fraction,
            z_expected_fraction: EXPECTED_BEYOND,
            z_p_value: z.as_ref().and_then(|z| z["p_value"].as_f64()),
        })
    }
}

/// The match the verdict shows of several (a sweep's comparisons, one per point): the one
/// with the lowest relative MSE over the image, the first on a tie or without one.
pub fn best(matches: Vec<Match>) -> Option<Match> {
    matches.into_iter().reduce(|best, m| match (best.relative_mse, m.relative_mse) {
        (Some(b), Some(x)) if x < b => m,
        (None, Some(_)) => m,
        _ => best,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn artifact(meta: serde_json::Value, comparison: Option<&serde_json::Value>, dir: &std::path::Path) -> Artifact {
        let mut files = std::collections::BTreeMap::new();
        if let Some(c) = comparison {
            let path = dir.join("comparison.json");
            std::fs::write(&path, c.to_string()).unwrap();
            files.insert("comparison.json".to_string(), path);
        }
        Artifact {
            files,
            meta: meta.as_object().unwrap().clone(),
        }
    }

    #[test]
    fn the_verdict_reads_the_chart_the_image_and_the_noise() {
        let dir = tempfile::tempdir().unwrap();
        let meta = serde_json::json!({"image.relative_mse": 0.02, "beyond_noise": true});
        let z = serde_json::json!({"chart": {"patches": [{"value": 1.0}, {"value": 3.0}], "mean": 2.0, "max": 3.0}, "camera": {"regions": [
            {"region": "image", "z": {"channels": [{"beyond_threshold": 0.01}, {"beyond_threshold": 0.04}, {"beyond_threshold": 0.02}], "p_value": 1e-9}},
            {"region": "ball", "z": {"channels": [{"beyond_threshold": 0.5}], "p_value": 0.0}}]}});
        let m = Match::of("e/compare", &artifact(meta, Some(&z), dir.path())).unwrap();
        assert_eq!(
            (m.patches, m.mean_delta_e2000, m.max_delta_e2000),
            (2, Some(2.0), Some(3.0))
        );
        assert_eq!(
            (m.relative_mse, m.beyond_noise, m.z_beyond_fraction, m.z_p_value),
            (Some(0.02), Some(true), Some(0.04), Some(1e-9))
        );
        let none = Match::of("e/compare", &artifact(serde_json::json!({}), None, dir.path())).unwrap();
        assert_eq!(
            (none.patches, none.mean_delta_e2000, none.relative_mse, none.z_beyond_fraction),
            (0, None, None, None)
        );
    }

    #[test]
    fn the_best_of_a_sweep_has_the_lowest_relative_mse() {
        let at = |stage: &str, mse: Option<f64>| Match {
            stage: stage.into(),
            relative_mse: mse,
            ..Match::of(
                stage,
                &Artifact {
                    files: Default::default(),
                    meta: Default::default(),
                },
            )
            .unwrap()
        };
        let best = best(vec![at("a", None), at("b", Some(0.3)), at("c", Some(0.1)), at("d", Some(0.1))]).unwrap();
        assert_eq!(best.stage, "c");
    }
}
