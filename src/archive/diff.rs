//! Two entries of one experiment side by side: each headline metric at both commits, its
//! difference and whether that is beyond the Monte Carlo uncertainty recorded with it
//! ([`Metric::beyond`]); the stages whose keys differ (their parameters, inputs or code
//! changed), and the input files whose content differs.

use std::collections::{BTreeMap, BTreeSet};

use serde::Serialize;

use super::Entry;
use super::git::Commit;
use super::metrics::Metric;
use crate::cache::Hash;

/// What changed between two entries.
#[derive(Debug, Clone, Serialize)]
pub struct Diff {
    /// The experiment.
    pub experiment: String,
    /// The first commit.
    pub a: Commit,
    /// The second commit.
    pub b: Commit,
    /// Every headline metric of either.
    pub metrics: Vec<MetricDiff>,
    /// The stages whose keys differ, or that only one has.
    pub stages: Vec<Changed>,
    /// The input files whose content differs, or that only one reads.
    pub inputs: Vec<Changed>,
}

/// A metric at both commits.
#[derive(Debug, Clone, Serialize)]
pub struct MetricDiff {
    /// Its name.
    pub name: String,
    /// At the first commit.
    pub a: Option<f64>,
    /// At the second.
    pub b: Option<f64>,
    /// b − a.
    pub difference: Option<f64>,
    /// The standard deviation of the difference, √(σa² + σb²), where both record one.
    pub sigma: Option<f64>,
    /// Whether |b − a| exceeds [`super::metrics::FLAG_SIGMAS`] σ; `None` without σ.
    pub beyond_noise: Option<bool>,
}

/// A stage (by label) or an input file (by path) whose hash differs.
#[derive(Debug, Clone, Serialize)]
pub struct Changed {
    /// The stage's label or the file's path.
    pub name: String,
    /// Its key or content hash at the first commit (`None`: it has none there).
    pub a: Option<Hash>,
    /// At the second.
    pub b: Option<Hash>,
}

/// Entry `b` against entry `a`.
pub fn diff(a: &Entry, b: &Entry) -> Diff {
    let mut names: Vec<&str> = a.metrics.iter().map(|m| m.name.as_str()).collect();
    names.extend(b.metrics.iter().map(|m| m.name.as_str()).filter(|n| !a.metrics.iter().any(|m| m.name == *n)));
    let find = |e: &'_ Entry, n: &str| e.metrics.iter().find(|m| m.name == n).cloned();
    let metrics = names
        .into_iter()
        .map(|name| {
            let (ma, mb): (Option<Metric>, Option<Metric>) = (find(a, name), find(b, name));
            let both = ma.as_ref().zip(mb.as_ref());
            MetricDiff {
                name: name.to_string(),
                a: ma.as_ref().map(|m| m.value),
                b: mb.as_ref().map(|m| m.value),
                difference: both.map(|(x, y)| y.value - x.value),
                sigma: both.and_then(|(x, y)| Some(x.uncertainty?.hypot(y.uncertainty?))),
                beyond_noise: both.and_then(|(x, y)| Metric::beyond(x, y)),
            }
        })
        .collect();
    let (stages, inputs) = (changed(keys(a), keys(b)), changed(files(a), files(b)));
    Diff {
        experiment: b.experiment.clone(),
        a: a.commit.clone(),
        b: b.commit.clone(),
        metrics,
        stages,
        inputs,
    }
}

/// Each stage's label and key.
fn keys(e: &Entry) -> Vec<(&str, Hash)> {
    e.stages.iter().map(|s| (s.label.as_str(), s.key)).collect()
}

/// Each input file's path and content hash.
fn files(e: &Entry) -> Vec<(&str, Hash)> {
    e.inputs.iter().map(|(p, h)| (p.as_str(), *h)).collect()
}

/// The names whose hashes differ between `a` and `b`, in `a`'s order then `b`'s new ones.
fn changed(a: Vec<(&str, Hash)>, b: Vec<(&str, Hash)>) -> Vec<Changed> {
    let (in_a, in_b): (BTreeMap<&str, Hash>, BTreeMap<&str, Hash>) = (a.iter().copied().collect(), b.iter().copied().collect());
    let mut seen = BTreeSet::new();
    a.iter()
        .chain(&b)
        .filter(|(n, _)| seen.insert(*n))
        .map(|(n, _)| Changed {
            name: n.to_string(),
            a: in_a.get(n).copied(),
            b: in_b.get(n).copied(),
        })
        .filter(|c| c.a != c.b)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::archive::entry::{Manifest, Stage, Tool};
    use crate::report::provenance::Machine;

    fn entry(commit: &str, render_key: &[u8], relative_mse: f64) -> Entry {
        let stage = |label: &str, key: &[u8]| Stage {
            label: label.into(),
            kind: "render".into(),
            key: Hash::of(key),
            seconds: 1.0,
            reproducible: true,
            outputs: Default::default(),
        };
        Entry {
            scheme: 1,
            experiment: "e".into(),
            commit: Commit {
                hash: commit.into(),
                date: "d".into(),
                subject: "s".into(),
            },
            dirty: None,
            manifest: Manifest {
                path: "e.yaml".into(),
                object: Hash::of(b"m"),
                parsed: String::new(),
            },
            tool: Tool::this(),
            machine: Machine::this(),
            inputs: [("data/a.csv".to_string(), Hash::of(render_key))].into(),
            stages: vec![stage("e/photo", b"p"), stage("e/render", render_key)],
            report: Default::default(),
            metrics: vec![
                Metric {
                    name: "relative_mse".into(),
                    value: relative_mse,
                    uncertainty: Some(0.01),
                },
                Metric {
                    name: "wall_seconds".into(),
                    value: 2.0,
                    uncertainty: None,
                },
            ],
            sweep: serde_json::Value::Null,
        }
    }

    #[test]
    fn changed_keys_and_metrics_beyond_noise_are_flagged() {
        let (a, b) = (entry("a", b"r1", 0.50), entry("b", b"r2", 0.60));
        let d = diff(&a, &b);
        assert_eq!(
            d.stages.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(),
            ["e/render"],
            "the photo's key is the same"
        );
        assert_eq!(d.inputs.len(), 1);
        let mse = &d.metrics[0];
        assert!((mse.difference.unwrap() - 0.1).abs() < 1e-12 && (mse.sigma.unwrap() - 0.01 * 2f64.sqrt()).abs() < 1e-12);
        assert_eq!((mse.beyond_noise, d.metrics[1].beyond_noise), (Some(true), None));
        let same = diff(&a, &entry("c", b"r1", 0.52));
        assert!(same.stages.is_empty() && same.inputs.is_empty());
        assert_eq!(same.metrics[0].beyond_noise, Some(false), "0.02 is within 3 × 0.014");
    }
}
