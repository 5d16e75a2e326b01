//! The `fit:` section: which swept parameter(s) the report fits, and by which metric.
//!
//! ```yaml
//! fit:
//!   parameter: scene.materials.ball.phong.exponent   # a swept path; or two: [a, b]
//!   metric: compare.ball.relative_mse             # compare.REGION.METRIC (default
//!                                                 # compare.image.relative_mse)
//! ```
//!
//! The parameters must be paths of `sweep:` with numeric values, each value (or pair) at one
//! sweep point only: another swept path with several values must be fitted too, or swept
//! over one value. Two need the cartesian product (not `zip: true`). The metric is one the compare stage records,
//! `compare.REGION.METRIC`: REGION is `image` or a region of `compare.regions`, METRIC one
//! of `compare.metrics` that is better lower or higher (not `mean_ratio`, best at 1). The
//! fit itself is `crate::fit`'s; the report shows it and writes it to `summary.json`.
//!
//! Without `fit:`, a sweep of one or two numeric parameters (not zipped) in a manifest with
//! a `compare:` section that keeps `relative_mse` is fitted by `compare.image.relative_mse`, the whole image's
//! relative MSE: a sweep compared with a photo is nearly always there to find the best
//! value, and the report says the fit was chosen by default. Any other sweep has no fit.

use serde::{Deserialize, Serialize};
use serde_saphyr::Spanned;

use super::Manifest;
use super::check::CheckCx;
use super::compare::{METRICS, WHOLE};
use super::diagnostics::did_you_mean;
use super::sweep::SweepSection;

/// The metric fitted when the manifest names none.
pub const DEFAULT_METRIC: &str = "compare.image.relative_mse";

/// The stage role whose metrics a fit can use.
pub const COMPARE: &str = "compare";

/// The `fit:` section.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FitSection {
    /// The swept path, or two.
    pub parameter: Spanned<Parameters>,
    /// `compare.REGION.METRIC`; [`DEFAULT_METRIC`] when absent.
    #[serde(default)]
    pub metric: Option<Spanned<String>>,
}

/// One swept path or a list of them.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum Parameters {
    /// One path.
    One(String),
    /// A list of paths (one or two).
    List(Vec<String>),
}

impl Parameters {
    /// The paths, in order.
    pub fn paths(&self) -> Vec<String> {
        match self {
            Parameters::One(p) => vec![p.clone()],
            Parameters::List(v) => v.clone(),
        }
    }
}

/// What the report fits, resolved from the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitSpec {
    /// The swept paths fitted (one or two).
    pub parameters: Vec<String>,
    /// The compare stage's region.
    pub region: String,
    /// The metric's name in that region (`relative_mse`).
    pub metric: String,
    /// Whether the manifest's `fit:` asked for it (else the default).
    pub asked: bool,
}

impl FitSpec {
    /// The metric's full name, `compare.REGION.METRIC`.
    pub fn metric_path(&self) -> String {
        format!("{COMPARE}.{}.{}", self.region, self.metric)
    }

    /// What the manifest fits: its `fit:` section, else the default of the module
    /// documentation, else nothing. Call on a checked manifest.
    pub fn of(manifest: &Manifest) -> Option<FitSpec> {
        let sweep = manifest.sweep.as_ref()?;
        match &manifest.fit {
            Some(f) => {
                let metric = f.metric.as_ref().map_or(DEFAULT_METRIC, |m| m.value.as_str());
                let (region, metric) = split_metric(metric)?;
                Some(FitSpec { parameters: f.parameter.value.paths(), region, metric, asked: true })
            }
            None => {
                let parameters: Vec<String> = sweep.params.iter().map(|p| p.path.value.clone()).collect();
                let keeps = manifest.compare.as_ref().is_some_and(|c| c.metrics.as_ref().is_none_or(|m| m.iter().any(|m| m.value == "relative_mse")));
                let fittable = keeps && (1..=2).contains(&parameters.len()) && !zipped(sweep) && parameters.iter().all(|p| numeric(sweep, p));
                let (region, metric) = split_metric(DEFAULT_METRIC)?;
                fittable.then_some(FitSpec { parameters, region, metric, asked: false })
            }
        }
    }
}

/// `compare.REGION.METRIC` as `(REGION, METRIC)` (a region may hold dots: `chart.patch_13`).
fn split_metric(path: &str) -> Option<(String, String)> {
    let rest = path.strip_prefix(COMPARE)?.strip_prefix('.')?;
    let (region, metric) = rest.rsplit_once('.')?;
    (!region.is_empty()).then(|| (region.to_string(), metric.to_string()))
}

fn zipped(sweep: &SweepSection) -> bool {
    sweep.zip.as_ref().is_some_and(|z| z.value)
}

/// Why the fitted `paths` do not tell the sweep points apart (another swept path varies at
/// the same values), if they do not.
fn repeated(sweep: &SweepSection, paths: &[String]) -> Option<String> {
    let points = sweep.points().ok()?;
    let mut seen: Vec<Vec<&serde_json::Value>> = Vec::new();
    for p in &points {
        let at: Vec<&serde_json::Value> = p.values.iter().filter(|(q, _)| paths.contains(q)).map(|(_, v)| v).collect();
        if seen.contains(&at) {
            let others: Vec<&str> = sweep.params.iter().map(|q| q.path.value.as_str()).filter(|q| !paths.iter().any(|p| p == q)).collect();
            return Some(format!("the fitted values repeat over the sweep, since {} vary too: fit them as well (at most two parameters) or sweep them over one value", others.join(", ")));
        }
        seen.push(at);
    }
    None
}

/// Whether every value the sweep gives `path` is a number.
fn numeric(sweep: &SweepSection, path: &str) -> bool {
    sweep.params.iter().find(|p| p.path.value == path).and_then(|p| p.values.value.values().ok()).is_some_and(|v| v.iter().all(serde_json::Value::is_number))
}

impl FitSection {
    /// Records every problem of the section; `manifest` gives the sweep and the compare
    /// section the names must be in.
    pub fn check_with(&self, manifest: &Manifest, cx: &mut CheckCx) {
        let paths = self.parameter.value.paths();
        let count_ok = (1..=2).contains(&paths.len());
        if !count_ok {
            cx.error(&self.parameter, format!("`fit.parameter` names {} paths; a fit takes one swept path or two", paths.len()));
        }
        match &manifest.sweep {
            _ if !count_ok => {}
            None if !cx.left_out("sweep") => cx.error(&self.parameter, "`fit:` needs a `sweep:` section: it fits a swept parameter"),
            None => {}
            Some(sweep) => {
                let swept: Vec<&str> = sweep.params.iter().map(|p| p.path.value.as_str()).collect();
                let mut paths_ok = true;
                for (k, path) in paths.iter().enumerate() {
                    paths_ok &= !paths[..k].contains(path) && swept.contains(&path.as_str()) && numeric(sweep, path);
                    if paths[..k].contains(path) {
                        cx.error(&self.parameter, format!("`{path}` is named twice; fit two different swept paths"));
                    } else if !swept.contains(&path.as_str()) {
                        let hint = did_you_mean(path, swept.iter().copied());
                        cx.error(
                            &self.parameter,
                            format!("`{path}` is not swept{hint}; `fit.parameter` names a key of `sweep:` (swept: {})", swept.join(", ")),
                        );
                    } else if !numeric(sweep, path) {
                        cx.error(&self.parameter, format!("`{path}` is swept over values that are not all numbers; a fit needs a numeric parameter"));
                    }
                }
                if paths.len() == 2 && zipped(sweep) {
                    cx.error(&self.parameter, "a fit of two parameters needs their cartesian product; remove `zip: true` from `sweep:`");
                } else if let Some(repeated) = repeated(sweep, &paths).filter(|_| paths_ok) {
                    cx.error(&self.parameter, repeated);
                }
            }
        }
        if let Some(metric) = &self.metric {
            self.check_metric(metric, manifest, cx);
        } else if manifest.compare.is_none() && !cx.left_out("compare") {
            cx.error(&self.parameter, format!("`fit:` fits {DEFAULT_METRIC} by default, which needs a `compare:` section; add one, or name a `metric`"));
        }
    }

    /// `compare.REGION.METRIC` names a region and a kept metric of the compare section.
    fn check_metric(&self, metric: &Spanned<String>, manifest: &Manifest, cx: &mut CheckCx) {
        let Some((region, name)) = split_metric(&metric.value) else {
            cx.error(metric, format!("`fit.metric: {}` is not of the form compare.REGION.METRIC (e.g. {DEFAULT_METRIC})", metric.value));
            return;
        };
        let Some(compare) = &manifest.compare else {
            if !cx.left_out("compare") {
                cx.error(metric, format!("`fit.metric: {}` is a compare metric, but the manifest has no `compare:` section", metric.value));
            }
            return;
        };
        let regions: Vec<&str> = std::iter::once(WHOLE).chain(compare.regions.iter().filter_map(|r| r.name())).collect();
        if !regions.contains(&region.as_str()) {
            let hint = did_you_mean(&region, regions.iter().copied());
            cx.error(metric, format!("`fit.metric` names no region {region:?}{hint}; the regions are {}", regions.join(", ")));
        }
        let kept: Vec<&str> = compare.metrics.as_ref().map_or_else(|| METRICS.to_vec(), |m| m.iter().map(|m| m.value.as_str()).collect());
        if name.starts_with("mean_ratio") {
            cx.error(metric, "a mean ratio is best at 1, not at a minimum; fit by relative_mse, smape, rmse, delta_e2000, ssim or flip");
        } else if !METRICS.contains(&name.as_str()) {
            let hint = did_you_mean(&name, METRICS.iter().copied());
            cx.error(metric, format!("`fit.metric` names no metric `{name}`{hint}; the metrics are {}", METRICS.join(", ")));
        } else if !kept.contains(&name.as_str()) {
            cx.error(metric, format!("`{name}` is not among `compare.metrics` ({}); add it there to fit by it", kept.join(", ")));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stages::calibrate::tests::check_yaml;

    /// The compare tests' manifest (a ball and a chart at 16 × 12 pixels) compared with a
    /// grey photo over the ball and the whole image, sweeping the spp and the seed, with
    /// `extra` appended.
    fn manifest(dir: &std::path::Path, extra: &str) -> String {
        let photo = crate::manifest::compare::tests::photo(dir, "photo.png", 16, 12);
        crate::manifest::compare::tests::manifest(&format!(
            "  photo: {photo}\n  regions: [{{object: ball}}]\n  metrics: [relative_mse, ssim, mean_ratio]\nsweep:\n  render.seed: [1]\n  render.spp: [1, 2]\n{extra}"
        ))
    }

    #[test]
    fn a_good_section_validates_and_resolves() {
        let dir = tempfile::tempdir().unwrap();
        for fit in [
            "fit: {parameter: render.spp, metric: compare.ball.relative_mse}",
            "fit: {parameter: [render.seed, render.spp], metric: compare.image.ssim}",
            "fit: {parameter: render.spp}",
            "",
        ] {
            let d = check_yaml(&manifest(dir.path(), fit));
            assert!(d.is_empty(), "{fit}: {d:#?}");
        }
        let file = dir.path().join("e.yaml");
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/e.yaml");
        let load =
            |text: String| crate::manifest::from_source(crate::manifest::Source { file: file.clone(), text }, path.parent().unwrap().to_path_buf()).unwrap();
        let spec = FitSpec::of(&load(manifest(dir.path(), "fit: {parameter: render.spp, metric: compare.ball.relative_mse}")).manifest).unwrap();
        assert_eq!(spec, FitSpec { parameters: vec!["render.spp".into()], region: "ball".into(), metric: "relative_mse".into(), asked: true });
        assert_eq!(spec.metric_path(), "compare.ball.relative_mse");
        let default = FitSpec::of(&load(manifest(dir.path(), "")).manifest).unwrap();
        assert_eq!(
            default,
            FitSpec { parameters: vec!["render.seed".into(), "render.spp".into()], region: "image".into(), metric: "relative_mse".into(), asked: false }
        );
        assert_eq!(FitSpec::of(&load("version: 1\nsweep:\n  description: [a, b]\n".into()).manifest), None, "no compare, no default fit");
    }

    /// Each mistake at its place, with a suggestion where one fits.
    #[test]
    fn mistakes_are_refused_where_written() {
        let dir = tempfile::tempdir().unwrap();
        let cases = [
            ("fit: {parameter: render.sede}", 26, 18, "`render.sede` is not swept (did you mean `render.seed`?)"),
            ("fit: {parameter: [render.spp, render.spp]}", 26, 18, "`render.spp` is named twice"),
            ("fit: {parameter: [a, b, c]}", 26, 18, "names 3 paths; a fit takes one swept path or two"),
            ("fit: {parameter: render.spp, metric: compare.bal.relative_mse}", 26, 38, "names no region \"bal\" (did you mean `ball`?)"),
            ("fit: {parameter: render.spp, metric: compare.ball.relative_mes}", 26, 38, "names no metric `relative_mes` (did you mean `relative_mse`?)"),
            ("fit: {parameter: render.spp, metric: compare.ball.flip}", 26, 38, "`flip` is not among `compare.metrics` (relative_mse, ssim, mean_ratio)"),
            ("fit: {parameter: render.spp, metric: compare.ball.mean_ratio_R}", 26, 38, "a mean ratio is best at 1"),
            ("fit: {parameter: render.spp, metric: render.ball}", 26, 38, "is not of the form compare.REGION.METRIC"),
            ("fit: {parameter: render.spp, metrc: compare.ball.ssim}", 26, 30, "did you mean `metric`"),
            ("fit: {parameter: render.seed}", 26, 18, "the fitted values repeat over the sweep, since render.spp vary too"),
        ];
        for (fit, line, column, message) in cases {
            let d = check_yaml(&manifest(dir.path(), fit));
            assert!(d.len() == 1 && (d[0].line, d[0].column) == (line, column) && d[0].message.contains(message), "{fit}: {d:#?}");
        }
        let zipped = manifest(dir.path(), "  zip: true\nfit: {parameter: [render.seed, render.spp]}").replace("render.spp: [1, 2]", "render.spp: [1]");
        let d = check_yaml(&zipped);
        assert!(d.len() == 1 && d[0].message.contains("remove `zip: true`"), "{d:#?}");
        let d = check_yaml("version: 1\nfit: {parameter: render.spp}\n");
        let messages: Vec<&str> = d.iter().map(|d| d.message.as_str()).collect();
        assert!(d.len() == 2 && messages[0].contains("needs a `sweep:` section") && messages[1].contains("needs a `compare:` section"), "{messages:#?}");
        let d = check_yaml("version: 1\nsweep:\n  description: [a, b]\nfit: {parameter: description, metric: compare.image.rmse}\n");
        let messages: Vec<&str> = d.iter().map(|d| d.message.as_str()).collect();
        assert!(d.len() == 2 && messages[0].contains("not all numbers") && messages[1].contains("no `compare:` section"), "{messages:#?}");
    }
}
