//! Archiving a finished run of one experiment: which commit it is of ([`Source::of`],
//! checked before the run so a dirty tree is refused before anything runs), then
//! [`record`]: every output object first, then the report's, the manifest's and the entry's
//! objects, and the index line last, so that the entry is listed only once everything it
//! names is durable. An interrupted archive leaves objects no line names (the next archive
//! of the same results finds them there and does not copy them again) and no entry.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};

use super::entry::{Entry, Manifest, SCHEME, Stage, Tool};
use super::git::{Commit, Dirty, Repo};
use super::store::Stored;
use super::{Archive, Line, metrics};
use crate::cache::{Cache, Hash, hash_file};
use crate::report::provenance::Machine;

/// The commit an experiment's manifest is archived against.
#[derive(Debug, Clone)]
pub struct Source {
    /// The repository holding the manifest.
    pub repo: Repo,
    /// Its HEAD.
    pub commit: Commit,
    /// How the tree differs from HEAD, when `--allow-dirty` let it.
    pub dirty: Option<Dirty>,
    /// The manifest's path relative to the repository's top level.
    pub manifest: String,
}

impl Source {
    /// The commit of `manifest`, whose experiment reads the files `reads`; a dirty tree is
    /// refused (listing the changed files) unless `allow_dirty`.
    pub fn of(manifest: &Path, reads: &[PathBuf], allow_dirty: bool) -> anyhow::Result<Source> {
        let repo = Repo::containing(manifest)?;
        let commit = repo.head()?;
        let dirty = repo.dirty(reads)?;
        if let (Some(d), false) = (&dirty, allow_dirty) {
            bail!(
                "{} has changes that are not committed ({}): an entry must be the commit's results; commit them, or pass --allow-dirty to archive anyway with the diff's hash and the changed files recorded",
                repo.root().display(),
                d.files.join(", ")
            );
        }
        let path = repo
            .relative(manifest)
            .with_context(|| format!("{} is not inside {}", manifest.display(), repo.root().display()))?;
        Ok(Source {
            repo,
            commit,
            dirty,
            manifest: path,
        })
    }
}

/// One experiment's finished run, as the command line knows it.
#[derive(Debug, Clone)]
pub struct Finished {
    /// The experiment.
    pub experiment: String,
    /// The manifest file.
    pub manifest: PathBuf,
    /// Every file the experiment reads.
    pub reads: Vec<PathBuf>,
    /// Every stage, in plan order, with its result's output objects in `cache`.
    pub stages: Vec<Stage>,
    /// The label of its report stage.
    pub report: String,
}

/// Archives `run` against `source`, taking its objects from `cache`; returns the index line
/// and what was stored.
pub fn record(archive: &Archive, source: &Source, run: &Finished, cache: &Cache) -> anyhow::Result<(Line, Stored)> {
    let mut stored = Stored::default();
    for stage in &run.stages {
        for object in stage.outputs.values() {
            archive.store.put_file(&cache.object_path(object), object, &mut stored)?;
        }
    }
    let report = run
        .stages
        .iter()
        .find(|s| s.label == run.report)
        .with_context(|| format!("the report stage {} did not finish", run.report))?;
    let json = |outputs: &BTreeMap<String, Hash>, name: &str| -> anyhow::Result<Option<serde_json::Value>> {
        let Some(h) = outputs.get(name) else { return Ok(None) };
        let path = cache.object_path(h);
        let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
        serde_json::from_slice(&bytes)
            .map(Some)
            .with_context(|| format!("{} ({name}) is not JSON", path.display()))
    };
    let summary = json(&report.outputs, "summary.json")?.with_context(|| format!("the report stage {} wrote no summary.json", run.report))?;
    let verdict = summary["metrics"]["stage"]
        .as_str()
        .and_then(|label| run.stages.iter().find(|s| s.label == label));
    let comparison = verdict.map(|s| json(&s.outputs, "comparison.json")).transpose()?.flatten();
    let text = std::fs::read(&run.manifest).with_context(|| format!("reading {}", run.manifest.display()))?;
    let mut inputs = BTreeMap::new();
    for path in run.reads.iter().filter(|p| p.is_file()) {
        let name = source
            .repo
            .relative(path)
            .unwrap_or_else(|| std::path::absolute(path).unwrap_or_else(|_| path.clone()).display().to_string());
        inputs.insert(name, hash_file(path)?);
    }
    let wall: f64 = run.stages.iter().map(|s| s.seconds).sum();
    let entry = Entry {
        scheme: SCHEME,
        experiment: run.experiment.clone(),
        commit: source.commit.clone(),
        dirty: source.dirty.clone(),
        manifest: Manifest {
            path: source.manifest.clone(),
            object: archive.store.put(&text, &mut stored)?,
            parsed: summary["provenance"]["manifest_hash"].as_str().unwrap_or_default().to_string(),
        },
        tool: Tool::this(),
        machine: Machine::this(),
        inputs,
        stages: run.stages.clone(),
        report: report.outputs.clone(),
        metrics: metrics::headline(&summary, comparison.as_ref(), wall),
        sweep: summary["sweep"].clone(),
    };
    let hash = archive.store.put(&serde_json::to_vec_pretty(&entry)?, &mut stored)?;
    let line = Line {
        experiment: entry.experiment,
        commit: entry.commit,
        dirty: entry.dirty.map(|d| d.diff),
        entry: hash,
        metrics: entry.metrics,
    };
    archive.index.append(&line)?;
    Ok((line, stored))
}
