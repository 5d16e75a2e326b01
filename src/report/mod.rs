//! The per-experiment report: `report.html` (one standalone file: styles, images and plots
//! inlined; it opens from disk in a browser with no server) and `summary.json` (the same
//! content for machines).
//!
//! Sections, in order: the **verdict** (how well the render matches the photograph, from
//! the compare stage: mean and largest CIEDE2000 over the chart, relative MSE over the
//! image, how much is beyond Monte Carlo noise; see [`verdict`]), then one section per
//! kind of stage: **calibration** (`photograph`, `calibrate`, `calibration_accuracy`),
//! **render** (`render`, `spectral_resolution`), **comparison** (`compare`), other
//! results, then the **sweep** (one row per sweep point with the swept values and every
//! scalar metric the variant's stages recorded; see [`sweep`]; and the fit of the swept
//! parameter(s) to a metric, see [`fit`], whose statement also heads the verdict), the
//! **numerical health** of the renders and comparisons (see [`health`]) and **provenance** (the
//! manifest's hash, the tool's version and commit, the machine, and every stage's key and
//! wall time; see [`provenance`]). In its section each stage shows its metrics (formatted by
//! [`format::metric`]: units and three significant digits; `summary.json` keeps the full
//! values) and its figures, captioned by the stage (see [`crate::stages::report`] for the
//! convention). Tables scroll inside their own box, so the page fits 1280 px. A sweep's
//! table is also written whole to [`SWEEP_CSV`] beside the page.
//!
//! `summary.json` holds [`ReportData`]: `metrics` (the verdict's numbers), `provenance`,
//! and `stages`, each with its full key, seconds, metrics (`[name, value]`, full precision)
//! and `outputs`: each output file by name and its path relative to the cache directory
//! (`objects/ab/…`: summary.json is cached, so it names no place outside the cache; `run
//! --json` gives the same paths absolute), so a script finds a render's EXR without reading
//! the cache's internals.
//!
//! Both stay proportionate to what they show at any sweep size: `summary.json` holds each
//! stage once and the sweep table once (a variant's metrics only there); past
//! [`FULL_ROWS`] rows or stages the page summarises the table, lists stages by kind, and
//! embeds only the figures of the sweep points its summary shows.
//!
//! When stages failed, the report is still written: a box at the top says how many of the
//! stages failed or were skipped and lists each failed stage with its error and log file
//! and each skipped stage with the failed stage it waited for; the rest of the report shows
//! the stages that finished, as usual.

pub mod figure;
pub mod fit;
pub mod format;
pub mod health;
pub mod provenance;
pub mod sweep;
pub mod verdict;

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Serialize;

pub use figure::{Body, Figure};
pub use provenance::Provenance;
pub use sweep::{FULL_ROWS, SweepTable};
pub use verdict::Match;

use crate::stage::InputFailure;

/// Everything a report shows.
#[derive(Debug, Clone, Serialize)]
pub struct ReportData {
    /// The experiment's name.
    pub experiment: String,
    /// The heading.
    pub title: String,
    /// What the experiment is for.
    pub description: Option<String>,
    /// `"2 of 9 stages failed, 1 skipped"` when some stage did not finish; see
    /// [`incomplete`]. Absent when every stage finished.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub incomplete: Option<String>,
    /// One row per stage, in plan order.
    pub stages: Vec<StageRow>,
    /// The verdict's match quality (of the best sweep point's comparison in a sweep), when
    /// the experiment compares with a photograph.
    pub metrics: Option<Match>,
    /// How many comparisons the verdict chose `metrics` from (one per sweep point).
    pub comparisons: usize,
    /// The sweep, if any.
    pub sweep: Option<SweepTable>,
    /// The fit of the swept parameter(s), when the sweep has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit: Option<fit::FitReport>,
    /// Invalid samples and fireflies of the renders, extreme z-scores of the comparisons.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub health: Option<health::HealthSection>,
    /// Manifest, tool, commit and machine.
    pub provenance: Provenance,
    /// Embedded files, each with the stage that contributed it.
    pub figures: Vec<Figure>,
    /// Figure files of sweep points a summarised sweep table does not show, left out.
    #[serde(skip_serializing_if = "is_zero")]
    pub figures_left_out: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// The file, beside `report.html`, that holds the whole sweep table as CSV.
pub const SWEEP_CSV: &str = "sweep.csv";

/// A stage in the stage table.
#[derive(Debug, Clone, Serialize)]
pub struct StageRow {
    /// `experiment/role`.
    pub label: String,
    /// The stage kind.
    pub kind: String,
    /// Its key (hex; empty when it did not finish). The page shows the first 12 digits.
    pub key: String,
    /// The report section it is shown in: see [`section`].
    pub section: &'static str,
    /// Wall time of the run that made the result, seconds.
    pub seconds: f64,
    /// Scalar metadata the stage recorded (`name`, value as text); empty for a stage of a
    /// sweep point, whose metrics are in the sweep table.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub metrics: Vec<(String, String)>,
    /// Its output files by name, at their paths relative to the cache directory.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub outputs: BTreeMap<String, PathBuf>,
    /// Why the stage has no result (it failed, or was skipped); absent when it finished.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure: Option<InputFailure>,
}

/// The headline of a report some of whose stages did not finish (`"2 of 9 stages failed"`,
/// `"1 of 3 stages failed, 1 skipped"`), or `None` when all finished.
pub fn incomplete(stages: &[StageRow]) -> Option<String> {
    let count = |f: fn(&InputFailure) -> bool| stages.iter().filter(|s| s.failure.as_ref().is_some_and(f)).count();
    let failed = count(|f| matches!(f, InputFailure::Failed { .. }));
    let skipped = count(|f| matches!(f, InputFailure::Skipped { .. }));
    match (failed, skipped) {
        (0, 0) => None,
        (_, 0) => Some(format!("{failed} of {} stages failed", stages.len())),
        _ => Some(format!("{failed} of {} stages failed, {skipped} skipped", stages.len())),
    }
}

/// The sections stages are shown in, in page order, with their headings.
const SECTIONS: &[(&str, &str)] = &[
    ("calibration", "Calibration"),
    ("render", "Render"),
    ("comparison", "Comparison with the photograph"),
    ("other", "Other results"),
];

/// The section (of [`SECTIONS`]) a stage of `kind` is shown in.
pub fn section(kind: &str) -> &'static str {
    match kind {
        "photograph" | "calibrate" | "calibration_accuracy" => "calibration",
        "render" | "spectral_resolution" | "convergence" => "render",
        "compare" => "comparison",
        _ => "other",
    }
}

/// A JSON value as a table cell: strings as they are, anything else as JSON.
pub fn cell_text(v: &serde_json::Value) -> String {
    v.as_str().map_or_else(|| v.to_string(), str::to_string)
}

const TEMPLATE: &str = include_str!("report.html.j2");
/// One embedded figure with its caption, included by [`TEMPLATE`] for each.
const FIGURE_TEMPLATE: &str = include_str!("figure.html.j2");

/// One row of the stage table of a report with more than [`FULL_ROWS`] stages.
#[derive(Debug, Serialize)]
struct KindRow {
    kind: String,
    stages: usize,
    not_finished: usize,
    seconds: f64,
}

/// The stage table by kind, in order of first appearance.
fn kinds(stages: &[StageRow]) -> Vec<KindRow> {
    let mut rows: Vec<KindRow> = Vec::new();
    for s in stages {
        let i = rows.iter().position(|r| r.kind == s.kind).unwrap_or_else(|| {
            rows.push(KindRow { kind: s.kind.clone(), stages: 0, not_finished: 0, seconds: 0.0 });
            rows.len() - 1
        });
        rows[i].stages += 1;
        rows[i].not_finished += usize::from(s.failure.is_some());
        rows[i].seconds += s.seconds;
    }
    rows
}

/// A section of the page: its heading and the stages shown in it.
#[derive(Debug, Serialize)]
struct Section<'a> {
    id: &'static str,
    title: &'static str,
    stages: Vec<StageBlock<'a>>,
}

/// A stage as its section shows it: its metrics, then its figures.
#[derive(Debug, Serialize)]
struct StageBlock<'a> {
    row: &'a StageRow,
    figures: Vec<&'a Figure>,
    /// The stage contributed an HTML fragment: its own formatted table of what it found, so
    /// the list of its metrics, which would repeat it, is folded away.
    has_table: bool,
}

/// The stages of each of [`SECTIONS`] that have something to show (metrics or figures), in
/// plan order; sections with none are left out.
fn sections(data: &ReportData) -> Vec<Section<'_>> {
    let mut by_stage: BTreeMap<&str, Vec<&Figure>> = BTreeMap::new();
    for f in &data.figures {
        if let Some(stage) = &f.stage {
            by_stage.entry(stage).or_default().push(f);
        }
    }
    SECTIONS
        .iter()
        .map(|&(id, title)| Section {
            id,
            title,
            stages: data
                .stages
                .iter()
                .filter(|s| s.section == id)
                .map(|row| {
                    let figures = by_stage.remove(row.label.as_str()).unwrap_or_default();
                    StageBlock { row, has_table: figures.iter().any(|f| matches!(f.body, Body::Html { .. })), figures }
                })
                .filter(|b| !b.row.metrics.is_empty() || !b.figures.is_empty())
                .collect(),
        })
        .filter(|s| !s.stages.is_empty())
        .collect()
}

/// Renders the standalone HTML report.
pub fn render_html(data: &ReportData) -> anyhow::Result<String> {
    let mut env = minijinja::Environment::new();
    env.add_template("report.html", TEMPLATE)?;
    env.add_template("figure", FIGURE_TEMPLATE)?;
    // `{{ text | metric(name) }}`: a metric's text (a JSON value) as the page shows it.
    env.add_filter("metric", |text: String, name: String| {
        serde_json::from_str(&text).map_or(text, |v| format::metric(&name, &v))
    });
    env.add_filter("seconds", format::seconds);
    env.add_filter("number", format::number);
    env.add_filter("percent", format::percent);
    let summary = data.sweep.as_ref().map(SweepTable::summary).transpose()?.flatten();
    let kinds = (data.stages.len() > FULL_ROWS).then(|| kinds(&data.stages));
    // A summary has its plots; a table shown whole gets them here.
    let plots = if summary.is_none() { data.sweep.as_ref().map(SweepTable::plots).transpose()?.map(|p| p.0) } else { None };
    let fit_figure = data.fit.as_ref().map(fit::FitReport::figure).transpose()?.flatten();
    let html = env.get_template("report.html")?.render(minijinja::context! { r => data, summary => summary, plots => plots, kinds => kinds, csv => SWEEP_CSV, fit_figure => fit_figure, sections => sections(data), included => data.figures.iter().filter(|f| f.stage.is_none()).collect::<Vec<_>>(), wall => data.stages.iter().map(|s| s.seconds).sum::<f64>() })?;
    Ok(html)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data() -> ReportData {
        ReportData {
            experiment: "demo".into(),
            title: "Demo <&>".into(),
            description: Some("what it is for".into()),
            incomplete: None,
            stages: vec![StageRow {
                label: "demo/render".into(),
                kind: "render".into(),
                key: "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef".into(),
                section: section("render"),
                seconds: 12.34,
                metrics: vec![("paths".into(), "1310720".into()), ("preview_exposure".into(), "0.0000186234".into())],
                outputs: [("render.exr".to_string(), PathBuf::from("/cache/objects/ab/cd"))].into(),
                failure: None,
            }],
            metrics: Some(Match {
                stage: "demo/compare".into(),
                patches: 24,
                mean_delta_e2000: Some(1.234),
                max_delta_e2000: Some(4.5678),
                relative_mse: Some(0.0123),
                beyond_noise: Some(true),
                z_beyond_fraction: Some(0.0412),
                z_expected_fraction: 0.0027,
                z_p_value: Some(1e-12),
            }),
            comparisons: 1,
            sweep: Some(SweepTable {
                columns: vec!["spp".into(), "render.error".into()],
                swept: 1,
                rows: vec![vec!["4".into(), "0.5".into()]],
            }),
            fit: None,
            health: health::HealthSection::new(
                vec![health::RenderHealth {
                    stage: "demo/render".into(),
                    paths: 1310720,
                    invalid_samples: 3,
                    invalid_fraction: 3.0 / 1310720.0,
                    firefly_fraction: 0.0125,
                    largest_sample_ratio: 812.0,
                    largest_at: Some([17, 4]),
                }],
                &[],
            ),
            provenance: Provenance {
                manifest: "experiments/demo.yaml".into(),
                manifest_hash: "fedcba9876543210".repeat(4),
                tool: "photomatch 0.1.0".into(),
                commit: Some("0123456789abcdef0123456789abcdef01234567-dirty".into()),
                machine: provenance::Machine {
                    cores: 2,
                    cpu: Some("Test CPU @ 2.0GHz".into()),
                    os: "linux x86_64".into(),
                },
            },
            figures: vec![Figure {
                name: "The luminance".into(),
                file: "report/luminance.svg".into(),
                stage: Some("demo/render".into()),
                body: Body::Svg { markup: "<svg></svg>".into() },
            }],
            figures_left_out: 0,
        }
    }

    #[test]
    fn html_escapes_text_inlines_figures_and_needs_no_server() {
        let html = render_html(&data()).unwrap();
        assert!(html.contains("Demo &lt;&amp;&gt;"));
        assert!(html.contains("<svg></svg>"), "figures are inlined");
        assert!(!html.contains("src=\"http") && !html.contains("href=\"http"), "nothing is fetched");
        let order = [
            "<h1>Demo &lt;&amp;&gt;</h1>",
            "<h2>Verdict</h2>",
            "<h2>Render</h2>",
            "<h2>Numerical health</h2>",
            "<h2>Sweep</h2>",
            "<h2>Provenance</h2>",
        ]
        .map(|h| html.find(h).unwrap_or_else(|| panic!("{h} missing")));
        assert!(order.is_sorted(), "the title, then verdict, render, sweep and provenance: {order:?}");
        for shown in [
            "1.23 over 24 patches",
            "4.57",
            "4.12%",
            "0.27%",
            "1e-12",
            "<dd>1,310,720</dd>",
            "<dd>1.86e-5</dd>",
            "12.3 s",
            "title=\"0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef\">0123456789ab</code>",
            "with uncommitted changes",
            "2 cores, Test CPU @ 2.0GHz",
            "<figcaption>The luminance</figcaption>",
        ] {
            assert!(html.contains(shown), "{shown} missing");
        }
        insta::assert_snapshot!(html);
    }

    #[test]
    fn a_partial_report_heads_with_what_failed_and_why_and_keeps_the_rest() {
        let mut d = data();
        let row = |label: &str, failure| StageRow { label: label.into(), kind: "render".into(), key: String::new(), section: "render", seconds: 0.0, metrics: vec![], outputs: BTreeMap::new(), failure: Some(failure) };
        d.stages.push(row("demo/render", InputFailure::Failed { error: "reading scene.obj: <no such file>".into(), log: Some("logs/ab/cd.log".into()) }));
        d.stages.push(row("demo/compare", InputFailure::Skipped { because: "demo/render".into() }));
        assert_eq!(incomplete(&d.stages).as_deref(), Some("1 of 3 stages failed, 1 skipped"));
        assert_eq!(incomplete(&d.stages[..2]).as_deref(), Some("1 of 2 stages failed"));
        assert_eq!(incomplete(&d.stages[..1]), None);
        d.incomplete = incomplete(&d.stages);
        let html = render_html(&d).unwrap();
        let top = html.find("1 of 3 stages failed, 1 skipped").expect("the headline");
        assert!(top < html.find("<h2>Verdict</h2>").unwrap(), "the failures come first");
        assert!(html.contains("reading scene.obj: &lt;no such file&gt;"), "the error, escaped");
        assert!(html.contains("<svg></svg>"), "what finished is still shown");
        insta::assert_snapshot!(html);
    }
}
