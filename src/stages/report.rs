//! The `report` stage: one per experiment, planned after every other stage of the
//! experiment and depending on all of them; writes `report.html` and `summary.json`, and for
//! a sweep `sweep.csv` (see [`crate::report`]). `photomatch run` copies them to
//! `reports/<experiment>/` and prints where they are.
//!
//! # How a stage contributes to the report
//!
//! Write a file under `report/` in the stage's output directory:
//!
//! - `report/NAME.svg`: a plot, inlined;
//! - `report/NAME.png`: an image, inlined as a `data:` URI;
//! - `report/NAME.html`: an HTML fragment, inlined as is;
//! - `report/NAME.json`: an array of objects (a table, one row each), an object of scalars
//!   (a two-column table) or other JSON (shown pretty-printed).
//!
//! - `report/NAME.caption`: one line of text, the caption of `report/NAME.*`: say what the
//!   figure shows (`The render at 16 spp, sRGB at exposure 1.86e-5`); without one the
//!   caption is `NAME` made readable (`crop_left_wall` → "Crop left wall"), never a path.
//!
//! A `report/NAME.json` beside a `report/NAME.html` is that table for machines: the page
//! shows the fragment only, and `summary.json` names the JSON among the stage's outputs.
//!
//! They appear in the section of the stage's kind ([`crate::report::section`]:
//! calibration, render, comparison, other results), under the stage's label, after its
//! metrics. Every scalar the stage records with `StageContext::set_meta` appears there as a
//! metric, formatted by its name ([`crate::report::format::metric`]: `*seconds` as a
//! duration, `*fraction` as a percentage, `*_cd_m2`, `*_px`, `*_nm` and `*_per_second` with
//! their unit, other numbers to three significant digits), or, for a stage a sweep point has
//! of its own (one not shared by every point), as a column `role.name` of the sweep table
//! instead. Name metrics with fixed strings, never with a value that may be swept, or every
//! point adds a column. Files listed in the manifest's `report.include` come first. When the
//! sweep table is summarised (past [`crate::report::FULL_ROWS`] points), only the stages of
//! the points the summary shows contribute figures.
//!
//! A `render` stage's `health.json` (invalid samples, fireflies) and a `compare` stage's z
//! summary make the numerical health section ([`crate::report::health`]).
//!
//! A `compare` stage's metrics make the verdict at the top ([`crate::report::verdict`]):
//! `chart.patch_NN.delta_e2000`, `image.relative_mse`, `beyond_noise` and the whole image's
//! z summary in its `comparison.json`.
//!
//! The executor adds `photomatch.key` and `photomatch.seconds` to every input artifact's
//! metadata (the input's stage key and the wall time of the run that made it); the report's
//! provenance shows them, with the machine and the binary's commit, so the report is not
//! [reproducible](Stage::reproducible).
//!
//! # The fit
//!
//! For a sweep with a fit (`crate::manifest::fit`), the report reads each point's
//! `compare` stage's `comparison.json` for the metric's value, which way it is better and
//! its noise floor's mean (subtracted before the fit) and standard deviation (the Monte
//! Carlo noise the fit's interval comes from), and any input's `truth.json` (`{"parameters": {PATH: VALUE, …}}`, what a
//! `photograph` stage knows) for the true values; see [`crate::report::fit`].
//!
//! The report [tolerates failed inputs](Stage::tolerates_failed_inputs): when stages fail,
//! it is still written, headed by what failed and why (see [`crate::report`]), with the
//! figures and metrics of the stages that finished.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use serde::{Deserialize, Serialize};

use super::PlannedVariant;
use crate::compare::noise::Better;
use crate::dag::{META_KEY, META_SECONDS, NodeId, PlanBuilder};
use crate::manifest::fit::{COMPARE, FitSpec};
use crate::manifest::{Experiment, Reads};
use crate::report::figure::{EXTENSIONS, caption};
use crate::report::fit::{FitReport, GridPoint};
use crate::report::health::{HealthSection, RenderHealth};
use crate::report::{Figure, Match, Provenance, ReportData, SWEEP_CSV, StageRow, SweepTable, cell_text, incomplete, section};
use crate::stage::{Artifact, Stage, StageContext};

/// The report stage's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportParams {
    /// The experiment's name.
    pub experiment: String,
    /// The heading.
    pub title: String,
    /// What the experiment is for.
    pub description: Option<String>,
    /// The stages reported on, in plan order: `(input role = node label, kind)`.
    pub stages: Vec<(String, String)>,
    /// The sweep: swept paths and, per point, its values and its nodes by role.
    pub sweep: Option<SweepParams>,
    /// Captions of the manifest's `report.include` files (the files are `Stage::files`).
    pub includes: Vec<String>,
    /// What the sweep's fit fits, when it has one (absent, not `null`, without: the keys of
    /// reports without a fit stay as they were).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<FitSpec>,
    /// The manifest's file name (not its path, which depends on where `run` was started).
    pub manifest: String,
    /// BLAKE3 of the whole manifest as parsed, hex: see [`crate::report::Provenance`]. (Its
    /// name sorts last, so `status` names a changed title or sweep first, not the hash.)
    pub whole_manifest_hash: String,
}

/// The sweep as the report needs it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepParams {
    /// The swept paths.
    pub paths: Vec<String>,
    /// One entry per point.
    pub points: Vec<SweepPoint>,
}

impl SweepParams {
    /// The labels of the stages a sweep point has of its own: those bound to a role whose
    /// stage is not the same in every point. Their metrics are the sweep table's columns;
    /// a stage every point shares would only repeat one value down a column.
    fn own_stages(&self) -> BTreeSet<&str> {
        let mut roles: BTreeSet<&str> = self.points.iter().flat_map(|p| p.roles.keys().map(String::as_str)).collect();
        roles.retain(|&role| self.points.iter().any(|p| p.roles.get(role) != self.points[0].roles.get(role)));
        self.points.iter().flat_map(|p| p.roles.iter().filter(|(role, _)| roles.contains(role.as_str())).map(|(_, label)| label.as_str())).collect()
    }
}

/// One sweep point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    /// The values, in the order of `paths`.
    pub values: Vec<serde_json::Value>,
    /// The variant's nodes: role → input role of the report (node label).
    pub roles: BTreeMap<String, String>,
}

/// The report stage.
#[derive(Debug, Clone)]
pub struct ReportStage {
    params: ReportParams,
    includes: Vec<PathBuf>,
}

/// Plans the report of `exp`, depending on every node its variants planned; its includes
/// are resolved through `reads`.
pub fn plan(exp: &Experiment, variants: &[PlannedVariant], reads: &mut Reads, builder: &mut PlanBuilder) -> anyhow::Result<NodeId> {
    let mut ids: Vec<NodeId> = variants.iter().flat_map(|v| v.nodes.values().copied()).collect();
    ids.sort();
    ids.dedup();
    let label = |id: NodeId| builder.nodes()[id.0].label.clone();
    let stages = ids.iter().map(|&id| (label(id), builder.nodes()[id.0].stage.kind().to_string())).collect();
    let sweep = exp.manifest.sweep.as_ref().filter(|s| !s.params.is_empty()).map(|s| SweepParams {
        paths: s.params.iter().map(|p| p.path.value.clone()).collect(),
        points: variants
            .iter()
            .map(|v| SweepPoint { values: v.point.values.iter().map(|(_, x)| x.clone()).collect(), roles: v.nodes.iter().map(|(role, &id)| (role.clone(), label(id))).collect() })
            .collect(),
    });
    let report = exp.manifest.report.clone().unwrap_or_default();
    let fit = sweep.as_ref().and_then(|_| FitSpec::of(&exp.manifest));
    let params = ReportParams {
        experiment: exp.name.clone(),
        // Without a `report.title`, the name made readable ("Cornell box"), not the slug.
        title: report.title.clone().unwrap_or_else(|| crate::report::format::readable(&exp.name)),
        description: exp.manifest.description.clone(),
        stages,
        sweep,
        includes: report.include.iter().map(|p| p.value.display().to_string()).collect(),
        fit,
        manifest: exp.source.file.file_name().map_or_else(|| exp.source.file.display().to_string(), |n| n.to_string_lossy().into_owned()),
        whole_manifest_hash: blake3::hash(&serde_json::to_vec(&exp.manifest)?).to_hex().to_string(),
    };
    let includes = report.include.iter().map(|p| reads.resolve(&p.value)).collect();
    let deps: Vec<(String, NodeId)> = ids.iter().map(|&id| (label(id), id)).collect();
    let deps = deps.iter().map(|(role, id)| (role.as_str(), *id)).collect();
    Ok(builder.add(format!("{}/report", exp.name), Box::new(ReportStage { params, includes }), deps))
}

impl Stage for ReportStage {
    fn kind(&self) -> &'static str {
        "report"
    }

    fn version(&self) -> u32 {
        // 2: failed and skipped stages are shown (and the page's styles changed).
        // 3: sweep.csv; a sweep point's metrics only in the sweep table, summarised when
        // long; failure logs named relative to the cache.
        // 4: the verdict, sections by stage kind, provenance, formatted metrics, captions,
        // each stage's outputs in summary.json; the fit of a sweep.
        4
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).expect("report parameters serialise")
    }

    fn files(&self) -> Vec<PathBuf> {
        self.includes.clone()
    }

    fn tolerates_failed_inputs(&self) -> bool {
        true
    }

    /// The stage table shows each stage's seconds.
    fn reproducible(&self) -> bool {
        false
    }

    fn run(&self, ctx: &mut StageContext) -> anyhow::Result<()> {
        let p = &self.params;
        let own = p.sweep.as_ref().map(SweepParams::own_stages).unwrap_or_default();
        let sweep = p.sweep.as_ref().map(|s| sweep_table(s, &own, ctx.inputs()));
        // The own stages of the points a summarised table shows; `None`: it shows all.
        let shown: Option<BTreeSet<&str>> = p
            .sweep
            .as_ref()
            .zip(sweep.as_ref().and_then(SweepTable::shown_rows))
            .map(|(s, rows)| rows.iter().flat_map(|(i, _)| s.points[*i].roles.values().map(String::as_str)).collect());
        let mut figures = Vec::new();
        for (name, path) in p.includes.iter().zip(&self.includes) {
            figures.extend(Figure::load(name, name, path)?);
        }
        let mut figures_left_out = 0;
        let mut stages = Vec::with_capacity(p.stages.len());
        let mut matches = Vec::new();
        let mut renders = Vec::new();
        for (role, kind) in &p.stages {
            let row = |key: String, seconds: f64, metrics, outputs, failure| StageRow { label: role.clone(), kind: kind.clone(), key, section: section(kind), seconds, metrics, outputs, failure };
            if let Some(failure) = ctx.failed_inputs().get(role) {
                stages.push(row(String::new(), 0.0, Vec::new(), BTreeMap::new(), Some(failure.clone())));
                continue;
            }
            let input = ctx.input(role)?;
            let is_own = own.contains(role.as_str());
            // A stage's JSON beside an HTML fragment of the same name is that table for
            // machines; the page shows the fragment only.
            let shown_on_page = |n: &&String| !(n.ends_with(".json") && input.files.contains_key(&n.replace(".json", ".html")));
            let contributed = input.files.keys().filter(|n| n.starts_with("report/")).filter(shown_on_page);
            if is_own && shown.as_ref().is_some_and(|s| !s.contains(role.as_str())) {
                figures_left_out += contributed.filter(|n| Path::new(n).extension().is_some_and(|e| EXTENSIONS.iter().any(|x| e == *x))).count();
            } else {
                for name in contributed {
                    if let Some(mut figure) = Figure::load(&caption(name, &input.files)?, name, &input.files[name])? {
                        figure.stage = Some(role.clone());
                        figures.push(figure);
                    }
                }
            }
            if kind == "compare" {
                matches.push(Match::of(role, input)?);
            }
            if kind == "render" {
                renders.extend(RenderHealth::of(role, input)?);
            }
            let outputs = input.files.iter().map(|(n, path)| (n.clone(), in_cache(path))).collect();
            let key = input.meta.get(META_KEY).and_then(|k| k.as_str()).unwrap_or_default().to_string();
            let seconds = input.meta.get(META_SECONDS).and_then(serde_json::Value::as_f64).unwrap_or(0.0);
            stages.push(row(key, seconds, if is_own { Vec::new() } else { metrics(input) }, outputs, None));
        }
        if let Some(table) = &sweep {
            std::fs::write(ctx.out_dir().join(SWEEP_CSV), table.to_csv()).with_context(|| format!("writing {SWEEP_CSV}"))?;
        }
        let fit = p.sweep.as_ref().zip(p.fit.as_ref()).map(|(s, spec)| fit(s, spec, ctx.inputs())).transpose()?;
        let data = ReportData {
            experiment: p.experiment.clone(),
            title: p.title.clone(),
            description: p.description.clone(),
            incomplete: incomplete(&stages),
            stages,
            comparisons: matches.len(),
            health: HealthSection::new(renders, &matches),
            metrics: crate::report::verdict::best(matches),
            sweep,
            fit,
            provenance: Provenance::now(p.manifest.clone(), p.whole_manifest_hash.clone()),
            figures,
            figures_left_out,
        };
        std::fs::write(ctx.out_dir().join("report.html"), crate::report::render_html(&data)?)?;
        ctx.write_json("summary.json", &data)?;
        ctx.set_meta("figures", data.figures.len());
        Ok(())
    }
}

/// A cached object's path relative to the cache directory (`objects/ab/cdef…`), so that
/// summary.json, itself cached, does not depend on where the cache is (`run --json` gives
/// absolute paths); a path outside a cache as it is.
fn in_cache(path: &Path) -> PathBuf {
    let parts: Vec<_> = path.components().collect();
    match parts.iter().rposition(|c| c.as_os_str() == "objects") {
        Some(at) => parts[at..].iter().collect(),
        None => path.to_path_buf(),
    }
}

/// A stage's scalar metadata as `(name, text)`, without the executor's own entries.
fn metrics(a: &Artifact) -> Vec<(String, String)> {
    a.meta
        .iter()
        .filter(|(k, v)| !k.starts_with("photomatch.") && !v.is_object() && !v.is_array())
        .map(|(k, v)| (k.clone(), cell_text(v)))
        .collect()
}

/// The part of a compare stage's `comparison.json` a fit reads.
#[derive(Deserialize)]
struct Comparison {
    camera: CameraComparison,
}

#[derive(Deserialize)]
struct CameraComparison {
    regions: Vec<RegionMetrics>,
}

#[derive(Deserialize)]
struct RegionMetrics {
    region: String,
    metrics: Vec<Metric>,
}

#[derive(Deserialize)]
struct Metric {
    name: String,
    /// `null` when it was not finite.
    value: Option<f64>,
    better: Better,
    noise: Option<NoiseFloor>,
}

#[derive(Deserialize)]
struct NoiseFloor {
    mean: Option<f64>,
    std_dev: Option<f64>,
}

/// The fit `spec` asks for over sweep `s`, from each point's compare stage among `inputs`
/// (a point whose stage failed, or lacks the metric, is left out and counted) and the true
/// values from any input's `truth.json`.
fn fit(s: &SweepParams, spec: &FitSpec, inputs: &BTreeMap<String, Artifact>) -> anyhow::Result<FitReport> {
    let columns: Vec<usize> = spec.parameters.iter().map(|p| s.paths.iter().position(|q| q == p).with_context(|| format!("the fitted parameter {p} is not swept"))).collect::<anyhow::Result<_>>()?;
    let (mut points, mut left_out, mut better) = (Vec::new(), 0, Better::Lower);
    for pt in &s.points {
        let Some(artifact) = pt.roles.get(COMPARE).and_then(|label| inputs.get(label)) else {
            left_out += 1;
            continue;
        };
        let comparison: Comparison = artifact.read_json("comparison.json")?;
        let metric = comparison.camera.regions.iter().filter(|r| r.region == spec.region).flat_map(|r| &r.metrics).find(|m| m.name == spec.metric);
        let at: Option<Vec<f64>> = columns.iter().map(|&c| pt.values[c].as_f64()).collect();
        match (metric, at) {
            (Some(m @ Metric { value: Some(value), .. }), Some(at)) => {
                better = m.better;
                let floor = |f: fn(&NoiseFloor) -> Option<f64>| m.noise.as_ref().and_then(f).filter(|s| s.is_finite());
                points.push(GridPoint { at, value: *value, noise: floor(|n| n.std_dev), floor: floor(|n| n.mean) });
            }
            _ => left_out += 1,
        }
    }
    let truth = truth(inputs)?;
    let known = spec.parameters.iter().map(|p| truth.get(p).and_then(serde_json::Value::as_f64)).collect();
    Ok(FitReport::build(spec, better, points, left_out, known))
}

/// The true parameter values any input's `truth.json` holds, by path (empty when none has).
fn truth(inputs: &BTreeMap<String, Artifact>) -> anyhow::Result<serde_json::Map<String, serde_json::Value>> {
    #[derive(Deserialize)]
    struct Truth {
        #[serde(default)]
        parameters: serde_json::Map<String, serde_json::Value>,
    }
    let mut known = serde_json::Map::new();
    for a in inputs.values().filter(|a| a.files.contains_key("truth.json")) {
        known.extend(a.read_json::<Truth>("truth.json")?.parameters);
    }
    Ok(known)
}

/// One row per sweep point: the swept values, then each `role.metric` of its `own` stages.
fn sweep_table(s: &SweepParams, own: &BTreeSet<&str>, inputs: &BTreeMap<String, Artifact>) -> SweepTable {
    let per_point: Vec<BTreeMap<String, String>> = s
        .points
        .iter()
        .map(|pt| {
            pt.roles
                .iter()
                .filter(|(_, label)| own.contains(label.as_str()))
                .filter_map(|(role, label)| inputs.get(label).map(|a| (role, a)))
                .flat_map(|(role, a)| metrics(a).into_iter().map(move |(k, v)| (format!("{role}.{k}"), v)))
                .collect()
        })
        .collect();
    let mut metric_columns: Vec<String> = per_point.iter().flat_map(|m| m.keys().cloned()).collect();
    metric_columns.sort();
    metric_columns.dedup();
    let rows = s
        .points
        .iter()
        .zip(&per_point)
        .map(|(pt, m)| {
            let swept = pt.values.iter().map(cell_text);
            swept.chain(metric_columns.iter().map(|c| m.get(c).cloned().unwrap_or_default())).collect()
        })
        .collect();
    SweepTable { columns: s.paths.iter().cloned().chain(metric_columns).collect(), swept: s.paths.len(), rows }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cache::Cache;
    use crate::dag::{Force, RunOptions, State};
    use crate::manifest::{Source, from_source};

    /// Contributes a plot (of a typical plot's size, 10 kB), a table and a metric to the
    /// report.
    struct Contributor(u32);

    impl Stage for Contributor {
        fn kind(&self) -> &'static str {
            "contributor"
        }
        fn version(&self) -> u32 {
            1
        }
        fn params(&self) -> serde_json::Value {
            serde_json::json!({ "n": self.0 })
        }
        fn run(&self, ctx: &mut StageContext) -> anyhow::Result<()> {
            std::fs::create_dir(ctx.out_dir().join("report"))?;
            std::fs::write(ctx.out_dir().join("report/plot.svg"), format!("<svg id=\"plot{}\"><desc>{}</desc></svg>", self.0, "x".repeat(10_000)))?;
            ctx.write_json("report/table.json", &serde_json::json!([{ "n": self.0, "square": self.0 * self.0 }]))?;
            std::fs::write(ctx.out_dir().join("not-for-the-report.svg"), "<svg id=\"hidden\"></svg>")?;
            ctx.set_meta("square", self.0 * self.0);
            Ok(())
        }
    }

    /// Fails with a message that needs escaping.
    struct Failing;

    impl Stage for Failing {
        fn kind(&self) -> &'static str {
            "failing"
        }
        fn version(&self) -> u32 {
            1
        }
        fn params(&self) -> serde_json::Value {
            serde_json::json!({})
        }
        fn run(&self, _: &mut StageContext) -> anyhow::Result<()> {
            anyhow::bail!("photo <1> is unreadable")
        }
    }

    #[test]
    fn a_failed_stage_and_its_dependents_are_reported_beside_what_finished() {
        let dir = tempfile::tempdir().unwrap();
        let exp = from_source(Source { file: "e.yaml".into(), text: "version: 1\nsweep:\n  description: [a, b]\n".into() }, dir.path().to_path_buf()).unwrap();
        let mut builder = PlanBuilder::default();
        let bad = builder.add("e/bad", Box::new(Failing), vec![]);
        let variants: Vec<PlannedVariant> = exp
            .variants
            .iter()
            .zip(2..)
            .map(|(v, n)| {
                let label = v.point.label();
                let fig = builder.add(format!("e[{label}]/fig"), Box::new(Contributor(n)), vec![]);
                // The second variant's `after` reads the failed stage.
                let after = builder.add(format!("e[{label}]/after"), Box::new(Contributor(10 * n)), if n == 3 { vec![("bad", bad)] } else { vec![] });
                PlannedVariant { point: v.point.clone(), nodes: [("bad".to_string(), bad), ("fig".to_string(), fig), ("after".to_string(), after)].into() }
            })
            .collect();
        let report = plan(&exp, &variants, &mut exp.resolver(), &mut builder).unwrap();
        let nodes = builder.into_nodes();
        let cache = Cache::open(dir.path().join("cache")).unwrap();
        let out = crate::dag::run(&nodes, &cache, &RunOptions { jobs: 2, force: Force::Nothing, dry_run: false }).unwrap();
        assert_eq!(out[report.0].state, State::Ran, "{out:?}");
        let record = cache.record(&out[report.0].key.unwrap()).unwrap().unwrap();
        let html = std::fs::read_to_string(cache.object_path(&record.outputs["report.html"])).unwrap();
        for expected in ["1 of 5 stages failed, 1 skipped", "<strong>e&#x2f;bad</strong> (failing) failed:", "photo &lt;1&gt; is unreadable", "Log: <code>", "<strong>e[description=b]&#x2f;after</strong> (contributor) was skipped because <strong>e&#x2f;bad</strong> failed.", "<svg id=\"plot2\">", "<svg id=\"plot3\">", "<svg id=\"plot20\">"] {
            assert!(html.contains(expected), "{expected} missing from the report:\n{html}");
        }
        assert!(!html.contains("plot30"), "the skipped stage contributed nothing");
        let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(cache.object_path(&record.outputs["summary.json"])).unwrap()).unwrap();
        assert_eq!(summary["incomplete"], "1 of 5 stages failed, 1 skipped");
        let bad_row = summary["stages"].as_array().unwrap().iter().find(|s| s["label"] == "e/bad").unwrap();
        assert_eq!(bad_row["failure"]["failed"]["error"], "photo <1> is unreadable");
        // The log is named within the cache, so the report does not depend on where the cache is.
        let log = bad_row["failure"]["failed"]["log"].as_str().unwrap();
        assert!(log.starts_with("logs/") && cache.root().join(log).is_file(), "{log}");
        // The sweep table: the second point's `after` has no metric.
        assert_eq!(summary["sweep"]["columns"], serde_json::json!(["description", "after.square", "fig.square"]));
        assert_eq!(summary["sweep"]["rows"], serde_json::json!([["a", "400", "4"], ["b", "", "9"]]));
    }

    #[test]
    fn stage_contributions_and_sweep_metrics_reach_the_report() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("note.html"), "<p id=\"note\">setup</p>").unwrap();
        let text = "version: 1\nreport:\n  title: T\n  include: [note.html]\nsweep:\n  description: [a, b]\n";
        let exp = from_source(Source { file: "e.yaml".into(), text: text.into() }, dir.path().to_path_buf()).unwrap();
        let mut builder = PlanBuilder::default();
        let variants: Vec<PlannedVariant> = exp
            .variants
            .iter()
            .zip(2..)
            .map(|(v, n)| {
                let id = builder.add(format!("e[{}]/fig", v.point.label()), Box::new(Contributor(n)), vec![]);
                PlannedVariant { point: v.point.clone(), nodes: [("fig".to_string(), id)].into() }
            })
            .collect();
        let report = plan(&exp, &variants, &mut exp.resolver(), &mut builder).unwrap();
        let nodes = builder.into_nodes();
        let cache = Cache::open(dir.path().join("cache")).unwrap();
        let out = crate::dag::run(&nodes, &cache, &RunOptions { jobs: 2, force: Force::Nothing, dry_run: false }).unwrap();
        assert!(out.iter().all(|o| o.state == State::Ran), "{out:?}");
        let record = cache.record(&out[report.0].key.unwrap()).unwrap().unwrap();
        let html = std::fs::read_to_string(cache.object_path(&record.outputs["report.html"])).unwrap();
        for expected in ["<p id=\"note\">setup</p>", "<svg id=\"plot2\">", "<svg id=\"plot3\">", "<th>fig.square</th>", "<td>9</td>", "<a href=\"sweep.csv\">", "<figcaption>Plot</figcaption>"] {
            assert!(html.contains(expected), "{expected} missing from the report");
        }
        assert!(!html.contains("<dt>square</dt>"), "a sweep point's metrics are in the sweep table only");
        assert!(!html.contains("hidden"), "only files under report/ are embedded");
        let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(cache.object_path(&record.outputs["summary.json"])).unwrap()).unwrap();
        assert_eq!(summary["sweep"]["rows"], serde_json::json!([["a", "4"], ["b", "9"]]));
        let stage = &summary["stages"][0];
        assert_eq!(stage["key"].as_str().unwrap().len(), 64, "the whole key: {stage}");
        let plot = std::path::Path::new(stage["outputs"]["report/plot.svg"].as_str().unwrap());
        assert!(plot.starts_with("objects") && std::fs::read_to_string(cache.root().join(plot)).unwrap().starts_with("<svg id=\"plot2\">"), "each output by name, at its path in the cache: {stage}");
        assert_eq!(std::fs::read_to_string(cache.object_path(&record.outputs["sweep.csv"])).unwrap(), "description,fig.square\na,4\nb,9\n");
    }

    /// A 5,000-point sweep (each point one stage, plus one stage all share) gives a report
    /// under 10 MB: the table summarised on the page and whole in sweep.csv and
    /// summary.json, figures only of the points shown, each stage once in summary.json.
    #[test]
    fn a_five_thousand_point_sweep_gives_a_report_under_ten_megabytes() {
        const POINTS: u32 = 5_000;
        let dir = tempfile::tempdir().unwrap();
        let values: Vec<String> = (0..POINTS).map(|n| format!("'{n}'")).collect();
        let text = format!("version: 1\nsweep:\n  description: [{}]\n", values.join(", "));
        let exp = from_source(Source { file: "e.yaml".into(), text }, dir.path().to_path_buf()).unwrap();
        let mut builder = PlanBuilder::default();
        let shared = builder.add("e/shared", Box::new(Contributor(POINTS + 1)), vec![]);
        let variants: Vec<PlannedVariant> = exp
            .variants
            .iter()
            .zip(0..)
            .map(|(v, i)| {
                // The lowest and highest metric in the middle of the sweep, not at its ends.
                let id = builder.add(format!("e[{}]/fig", v.point.label()), Box::new(Contributor((i + POINTS / 2) % POINTS)), vec![]);
                PlannedVariant { point: v.point.clone(), nodes: [("fig".to_string(), id), ("shared".to_string(), shared)].into() }
            })
            .collect();
        let report = plan(&exp, &variants, &mut exp.resolver(), &mut builder).unwrap();
        let nodes = builder.into_nodes();
        // Each stage runs for real into its own directory; the report reads their files as it
        // would read them from the cache (5,000 cached stages would take minutes of fsyncs).
        let mut inputs = BTreeMap::new();
        for (i, node) in nodes.iter().enumerate().filter(|(i, _)| *i != report.0) {
            let out = dir.path().join(format!("stage{i}"));
            std::fs::create_dir(&out).unwrap();
            let mut ctx = StageContext::new(BTreeMap::new(), out.clone(), crate::progress::Progress::hidden());
            node.stage.run(&mut ctx).unwrap();
            let files = walkdir::WalkDir::new(&out)
                .into_iter()
                .map(|e| e.unwrap())
                .filter(|e| e.file_type().is_file())
                .map(|e| (e.path().strip_prefix(&out).unwrap().to_string_lossy().into_owned(), e.path().to_path_buf()))
                .collect();
            let mut meta = ctx.meta().clone();
            meta.insert(META_KEY.into(), format!("{i:064x}").into());
            meta.insert(META_SECONDS.into(), 0.01.into());
            inputs.insert(node.label.clone(), Artifact { files, meta });
        }
        let out = dir.path().join("report");
        std::fs::create_dir(&out).unwrap();
        let mut ctx = StageContext::new(inputs, out.clone(), crate::progress::Progress::hidden());
        nodes[report.0].stage.run(&mut ctx).unwrap();

        let size = |name: &str| std::fs::metadata(out.join(name)).map_or(0, |m| m.len());
        let (html_bytes, json_bytes) = (size("report.html"), size("summary.json"));
        eprintln!("5,000-point sweep: report.html {html_bytes} bytes, summary.json {json_bytes} bytes, sweep.csv {} bytes", size("sweep.csv"));
        assert!(html_bytes + json_bytes < 10_000_000, "report.html {html_bytes} + summary.json {json_bytes} bytes");
        let csv = std::fs::read_to_string(out.join("sweep.csv")).expect("the whole table as CSV");
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!((lines.len(), lines[0], lines[2501]), (1 + POINTS as usize, "description,fig.square", "2500,0"));
        let html = std::fs::read_to_string(out.join("report.html")).unwrap();
        // The first, the last and the extremes of each metric are shown, with their figures.
        for shown in [
            "<td>1</td><td>first</td><td>0</td><td>6,250,000</td>",
            "<td>2500</td><td>highest fig.square</td><td>2,499</td><td>24,990,001</td>",
            "<td>2501</td><td>lowest fig.square</td><td>2,500</td><td>0</td>",
            "<td>5000</td><td>last</td><td>4,999</td>",
            "<svg id=\"plot2500\">",
            "<svg id=\"plot4999\">",
            "<svg id=\"plot0\">",
            "<svg id=\"plot2499\">",
            "fig.square over the sweep",
            "<a href=\"sweep.csv\">",
        ] {
            assert!(html.contains(shown), "{shown} missing from the report");
        }
        assert!(!html.contains("<svg id=\"plot3500\">"), "a point the summary does not show contributes no figure");
        let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        assert_eq!(summary["sweep"]["rows"].as_array().unwrap().len(), POINTS as usize);
        assert_eq!(summary["stages"].as_array().unwrap().len(), 1 + POINTS as usize);
        let shared = &summary["stages"][0];
        let shared_metrics = (&shared["label"], &shared["metrics"]);
        assert_eq!(shared_metrics, (&"e/shared".into(), &serde_json::json!([["square", "25010001"]])), "the shared stage's metric is a stage metric, not a column");
        assert!(summary["stages"][1].get("metrics").is_none(), "a point's metrics are in the sweep table only");
    }
}
