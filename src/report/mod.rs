//! The per-experiment report: `report.html` (one standalone file: styles, images and plots
//! inlined; it opens from disk in a browser with no server) and `summary.json` (the same
//! content for machines).
//!
//! Sections: the stage table (label, kind, key prefix, seconds of the run that made the
//! result), the sweep table (one row per sweep point with the swept values and every
//! scalar metric the variant's stages recorded; see [`sweep`]), the fit of the swept
//! parameter(s) to a metric (see [`fit`]), metrics (each other stage's
//! scalar metadata) and figures (files the stages contributed; see
//! [`crate::stages::report`] for the convention). A sweep's table is also written whole to
//! [`SWEEP_CSV`] beside the page.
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
pub mod sweep;

use serde::Serialize;

pub use figure::{Body, Figure};
pub use sweep::{FULL_ROWS, SweepTable};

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
    /// The sweep, if any.
    pub sweep: Option<SweepTable>,
    /// The fit of the swept parameter(s), when the sweep has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit: Option<fit::FitReport>,
    /// Embedded files.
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
    /// The first 12 hex digits of its key.
    pub key: String,
    /// Wall time of the run that made the result, seconds.
    pub seconds: f64,
    /// Scalar metadata the stage recorded (`name`, value as text); empty for a stage of a
    /// sweep point, whose metrics are in the sweep table.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub metrics: Vec<(String, String)>,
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

/// A JSON value as a table cell: strings as they are, anything else as JSON.
pub fn cell_text(v: &serde_json::Value) -> String {
    v.as_str().map_or_else(|| v.to_string(), str::to_string)
}

const TEMPLATE: &str = include_str!("report.html.j2");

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

/// Renders the standalone HTML report.
pub fn render_html(data: &ReportData) -> anyhow::Result<String> {
    let mut env = minijinja::Environment::new();
    env.add_template("report.html", TEMPLATE)?;
    let summary = data.sweep.as_ref().map(SweepTable::summary).transpose()?.flatten();
    let kinds = (data.stages.len() > FULL_ROWS).then(|| kinds(&data.stages));
    // A summary has its plots; a table shown whole gets them here.
    let plots = if summary.is_none() { data.sweep.as_ref().map(SweepTable::plots).transpose()?.map(|p| p.0) } else { None };
    let fit_figure = data.fit.as_ref().map(fit::FitReport::figure).transpose()?.flatten();
    let html = env.get_template("report.html")?.render(minijinja::context! { r => data, summary => summary, plots => plots, kinds => kinds, csv => SWEEP_CSV, fit_figure => fit_figure })?;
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
            stages: vec![StageRow { label: "demo/load".into(), kind: "load".into(), key: "0123456789ab".into(), seconds: 0.25, metrics: vec![("rows".into(), "24".into())], failure: None }],
            sweep: Some(SweepTable { columns: vec!["spp".into(), "render.error".into()], swept: 1, rows: vec![vec!["4".into(), "0.5".into()]] }),
            fit: None,
            figures: vec![Figure { name: "plot".into(), body: Body::Svg { markup: "<svg></svg>".into() } }],
            figures_left_out: 0,
        }
    }

    #[test]
    fn html_escapes_text_inlines_figures_and_needs_no_server() {
        let html = render_html(&data()).unwrap();
        assert!(html.contains("Demo &lt;&amp;&gt;"));
        assert!(html.contains("<svg></svg>"), "figures are inlined");
        assert!(!html.contains("src=\"http") && !html.contains("href=\"http"), "nothing is fetched");
        insta::assert_snapshot!(html);
    }

    #[test]
    fn a_partial_report_heads_with_what_failed_and_why_and_keeps_the_rest() {
        let mut d = data();
        let row = |label: &str, failure| StageRow { label: label.into(), kind: "render".into(), key: String::new(), seconds: 0.0, metrics: vec![], failure: Some(failure) };
        d.stages.push(row("demo/render", InputFailure::Failed { error: "reading scene.obj: <no such file>".into(), log: Some("logs/ab/cd.log".into()) }));
        d.stages.push(row("demo/compare", InputFailure::Skipped { because: "demo/render".into() }));
        assert_eq!(incomplete(&d.stages).as_deref(), Some("1 of 3 stages failed, 1 skipped"));
        assert_eq!(incomplete(&d.stages[..2]).as_deref(), Some("1 of 2 stages failed"));
        assert_eq!(incomplete(&d.stages[..1]), None);
        d.incomplete = incomplete(&d.stages);
        let html = render_html(&d).unwrap();
        let top = html.find("1 of 3 stages failed, 1 skipped").expect("the headline");
        assert!(top < html.find("<h2>Stages</h2>").unwrap(), "the failures come first");
        assert!(html.contains("reading scene.obj: &lt;no such file&gt;"), "the error, escaped");
        assert!(html.contains("<svg></svg>"), "what finished is still shown");
        insta::assert_snapshot!(html);
    }
}
