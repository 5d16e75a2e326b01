//! The per-experiment report: `report.html` (one standalone file: styles, images and plots
//! inlined; it opens from disk in a browser with no server) and `summary.json` (the same
//! content for machines).
//!
//! Sections: the stage table (label, kind, key prefix, seconds of the run that made the
//! result), the sweep table (one row per sweep point with the swept values and every
//! scalar metric the variant's stages recorded), metrics (each stage's scalar metadata) and
//! figures (files the stages contributed; see [`crate::stages::report`] for the convention).

pub mod figure;

use serde::Serialize;

pub use figure::{Body, Figure};

/// Everything a report shows.
#[derive(Debug, Clone, Serialize)]
pub struct ReportData {
    /// The experiment's name.
    pub experiment: String,
    /// The heading.
    pub title: String,
    /// What the experiment is for.
    pub description: Option<String>,
    /// One row per stage, in plan order.
    pub stages: Vec<StageRow>,
    /// The sweep, if any.
    pub sweep: Option<SweepTable>,
    /// Embedded files.
    pub figures: Vec<Figure>,
}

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
    /// Scalar metadata the stage recorded (`name`, value as text).
    pub metrics: Vec<(String, String)>,
}

/// The sweep, aggregated into one table.
#[derive(Debug, Clone, Serialize)]
pub struct SweepTable {
    /// Column names: the swept paths, then `role.metric` for every metric any variant has.
    pub columns: Vec<String>,
    /// One row per sweep point; cells as text (empty where a variant lacks a metric).
    pub rows: Vec<Vec<String>>,
}

/// A JSON value as a table cell: strings as they are, anything else as JSON.
pub fn cell_text(v: &serde_json::Value) -> String {
    v.as_str().map_or_else(|| v.to_string(), str::to_string)
}

const TEMPLATE: &str = include_str!("report.html.j2");

/// Renders the standalone HTML report.
pub fn render_html(data: &ReportData) -> anyhow::Result<String> {
    let mut env = minijinja::Environment::new();
    env.add_template("report.html", TEMPLATE)?;
    let html = env.get_template("report.html")?.render(minijinja::context! { r => data })?;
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
            stages: vec![StageRow { label: "demo/load".into(), kind: "load".into(), key: "0123456789ab".into(), seconds: 0.25, metrics: vec![("rows".into(), "24".into())] }],
            sweep: Some(SweepTable { columns: vec!["spp".into(), "render.error".into()], rows: vec![vec!["4".into(), "0.5".into()]] }),
            figures: vec![Figure { name: "plot".into(), body: Body::Svg { markup: "<svg></svg>".into() } }],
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
}
