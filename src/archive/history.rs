//! The history page: for each experiment, its archived entries in commit order (by
//! committer date; entries of one date in the order they were archived) as a table of
//! commits and headline metrics, and one plot per headline metric (fit result, ΔE00,
//! relative MSE, wall time, …) against the commit's number in that order, with the
//! metric's Monte Carlo uncertainty as ±σ marks where one is recorded. One standalone HTML
//! file, rendered by the report's template engine (minijinja) with the report's plot code.

use serde::Serialize;

use super::Line;
use crate::plot::{Axis, Colour, Mark, Plot, Series};

/// The page's template.
const TEMPLATE: &str = include_str!("history.html.j2");

/// An experiment's part of the page.
#[derive(Debug, Serialize)]
struct Experiment {
    name: String,
    metrics: Vec<String>,
    rows: Vec<Row>,
    plots: Vec<String>,
}

/// A commit's row.
#[derive(Debug, Serialize)]
struct Row {
    number: usize,
    commit: String,
    date: String,
    subject: String,
    dirty: bool,
    /// The metrics' values as text, in the order of the experiment's `metrics`.
    cells: Vec<String>,
}

/// The entries of `lines` (the index's current lines), in commit order.
pub fn in_commit_order(lines: &[Line]) -> Vec<&Line> {
    let mut sorted: Vec<&Line> = lines.iter().collect();
    // Stable: one date keeps the archive's order.
    sorted.sort_by(|a, b| a.commit.date.cmp(&b.commit.date));
    sorted
}

/// The page for the experiments of `lines`.
pub fn page(lines: &[Line]) -> anyhow::Result<String> {
    let mut names: Vec<&str> = lines.iter().map(|l| l.experiment.as_str()).collect();
    names.sort();
    names.dedup();
    let mut experiments = Vec::new();
    for name in names {
        let entries: Vec<&Line> = in_commit_order(lines).into_iter().filter(|l| l.experiment == name).collect();
        let mut metrics: Vec<String> = Vec::new();
        for m in entries.iter().flat_map(|l| &l.metrics) {
            if !metrics.contains(&m.name) {
                metrics.push(m.name.clone());
            }
        }
        let rows = entries
            .iter()
            .enumerate()
            .map(|(i, l)| Row {
                number: i + 1,
                commit: l.commit.hash.chars().take(12).collect(),
                date: l.commit.date.clone(),
                subject: l.commit.subject.clone(),
                dirty: l.dirty.is_some(),
                cells: metrics
                    .iter()
                    .map(|n| {
                        l.metrics
                            .iter()
                            .find(|m| &m.name == n)
                            .map_or_else(String::new, |m| crate::report::format::number(m.value))
                    })
                    .collect(),
            })
            .collect();
        let plots = metrics.iter().map(|n| plot(name, n, &entries)).collect::<anyhow::Result<_>>()?;
        experiments.push(Experiment {
            name: name.to_string(),
            metrics,
            rows,
            plots,
        });
    }
    let mut env = minijinja::Environment::new();
    env.add_template("history.html", TEMPLATE)?;
    Ok(env.get_template("history.html")?.render(minijinja::context! { experiments => experiments })?)
}

/// Metric `metric` of `entries` against their number in commit order, SVG.
fn plot(experiment: &str, metric: &str, entries: &[&Line]) -> anyhow::Result<String> {
    let mut p = Plot::new(
        &format!("{experiment}: {metric}"),
        Axis::linear("commit (in commit order)", None),
        Axis::linear(metric, None),
    );
    let values: Vec<(f64, f64, Option<f64>)> = entries
        .iter()
        .enumerate()
        .filter_map(|(i, l)| l.metrics.iter().find(|m| m.name == metric).map(|m| ((i + 1) as f64, m.value, m.uncertainty)))
        .collect();
    p.series.push(Series {
        name: metric.to_string(),
        colour: Colour::BLUE,
        mark: Mark::Line,
        points: values.iter().map(|v| (v.0, v.1)).collect(),
    });
    p.series.push(Series {
        name: String::new(),
        colour: Colour::BLUE,
        mark: Mark::Dots,
        points: values.iter().map(|v| (v.0, v.1)).collect(),
    });
    let sigma: Vec<(f64, f64)> = values.iter().filter_map(|v| v.2.map(|s| [(v.0, v.1 - s), (v.0, v.1 + s)])).flatten().collect();
    if !sigma.is_empty() {
        p.series.push(Series {
            name: "± σ (Monte Carlo)".into(),
            colour: Colour::GREY,
            mark: Mark::Crosses,
            points: sigma,
        });
    }
    p.to_svg()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::archive::git::Commit;
    use crate::archive::metrics::Metric;
    use crate::cache::Hash;

    #[test]
    fn the_page_lists_commits_in_date_order_with_a_plot_per_metric() {
        let line = |hash: &str, date: &str, mse: f64| Line {
            experiment: "e".into(),
            commit: Commit {
                hash: hash.into(),
                date: date.into(),
                subject: format!("commit {hash} <&>"),
            },
            dirty: None,
            entry: Hash::of(hash.as_bytes()),
            metrics: vec![
                Metric {
                    name: "relative_mse".into(),
                    value: mse,
                    uncertainty: Some(0.01),
                },
                Metric {
                    name: "wall_seconds".into(),
                    value: 3.0,
                    uncertainty: None,
                },
            ],
        };
        let lines = [line("bbbb", "2026-12-15T10:00:00+00:00", 0.4), line("aaaa", "2026-12-14T10:00:00+00:00", 0.5)];
        assert_eq!(
            in_commit_order(&lines).iter().map(|l| l.commit.hash.as_str()).collect::<Vec<_>>(),
            ["aaaa", "bbbb"]
        );
        let html = page(&lines).unwrap();
        assert!(html.find("aaaa").unwrap() < html.find("bbbb").unwrap());
        assert!(html.contains("commit aaaa &lt;&amp;&gt;"), "subjects are escaped");
        assert_eq!(html.matches("<svg").count(), 2, "a plot per metric");
        assert!(html.contains("e: relative_mse") && html.contains("± σ (Monte Carlo)"));
    }
}
