//! Rerunning an archived entry: a temporary `git worktree add --detach` of its commit (the
//! manifest and data as committed), `photomatch run` of its manifest there into a fresh
//! cache, and every stage's key and every output's content hash compared with the
//! archived ones.
//!
//! The rerun uses the **current** binary (this process's executable), not one built from
//! the archived tool's commit: building an old commit takes minutes and may need an old
//! toolchain, and what a rerun asks is whether the results of that commit's manifest and
//! data are reproduced. A stage's key holds its implementation version, so where the
//! current code computes a stage differently its key differs and the stage is reported as
//! changed, not compared; where the key is the same the bytes must be too (renders are
//! deterministic per seed), and a different output is a reproducibility failure. Stages
//! whose product is a measured time (not `reproducible`) have their keys compared only.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context as _, bail};
use serde::Serialize;

use super::Entry;
use super::git::{Commit, Repo};
use crate::cache::{Hash, hash_file};

/// A rerun of one entry.
#[derive(Debug, Clone, Serialize)]
pub struct Rerun {
    /// The experiment.
    pub experiment: String,
    /// The commit rerun.
    pub commit: Commit,
    /// The binary that reran it: its path and version.
    pub binary: String,
    /// Set when the entry was archived from a dirty tree: the rerun has the commit without
    /// those changes, so differences are expected.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// Every stage of either run.
    pub stages: Vec<StageCheck>,
}

/// A stage's key and outputs, archived and rerun.
#[derive(Debug, Clone, Serialize)]
pub struct StageCheck {
    /// Its label.
    pub label: String,
    /// The archived key (`None`: the archived run has no such stage).
    pub archived: Option<Hash>,
    /// The rerun's key (`None`: the rerun has no such stage, or it failed).
    pub rerun: Option<Hash>,
    /// What the comparison found.
    pub verdict: Verdict,
    /// The outputs whose hashes differ, by name: (archived, rerun).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub differing: BTreeMap<String, (Option<Hash>, Option<Hash>)>,
}

/// What comparing a stage found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Same key, every output the same bytes.
    Reproduced,
    /// Same key; its outputs are measured times, so their bytes are not compared.
    KeyReproduced,
    /// Same key, and some output differs: a reproducibility failure.
    Failed,
    /// The key differs: the stage's parameters, inputs or code changed since the archive.
    KeyChanged,
    /// Only the archived run, or only the rerun, has the stage.
    Missing,
}

impl Rerun {
    /// Whether every stage's key and every compared output matched.
    pub fn reproduced(&self) -> bool {
        self.stages.iter().all(|s| matches!(s.verdict, Verdict::Reproduced | Verdict::KeyReproduced))
    }

    /// The stages that failed to reproduce with the same key.
    pub fn failures(&self) -> impl Iterator<Item = &StageCheck> {
        self.stages.iter().filter(|s| s.verdict == Verdict::Failed)
    }
}

/// Reruns `entry` of repository `repo` with the binary `exe`.
pub fn rerun(repo: &Repo, entry: &Entry, exe: &Path) -> anyhow::Result<Rerun> {
    let scratch = tempfile::Builder::new()
        .prefix("photomatch-rerun")
        .tempdir()
        .context("creating a temporary directory for the rerun")?;
    let tree = repo.worktree(&entry.commit.hash, &scratch.path().join("tree"))?;
    let out = Command::new(exe)
        .current_dir(tree.dir())
        .env_remove("PHOTOMATCH_CACHE")
        .arg("-q")
        .arg("--cache")
        .arg(scratch.path().join("cache"))
        .args(["run", "--json", "--reports"])
        .arg(scratch.path().join("reports"))
        .arg(&entry.manifest.path)
        .output()
        .with_context(|| format!("running {}", exe.display()))?;
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).map_err(|_| {
        anyhow::anyhow!(
            "rerunning {} at {}: photomatch run failed: {}",
            entry.manifest.path,
            entry.commit.hash,
            String::from_utf8_lossy(&out.stderr).trim()
        )
    })?;
    let mut rerun: BTreeMap<String, (Option<Hash>, BTreeMap<String, Hash>)> = BTreeMap::new();
    for s in json["stages"].as_array().into_iter().flatten() {
        let label = s["label"].as_str().context("run --json gave a stage without a label")?.to_string();
        let key = s["key"].as_str().map(Hash::from_hex).transpose()?;
        let mut outputs = BTreeMap::new();
        for (name, path) in s["outputs"].as_object().into_iter().flatten() {
            outputs.insert(name.clone(), hash_file(&PathBuf::from(path.as_str().context("an output path is not text")?))?);
        }
        rerun.insert(label, (key, outputs));
    }
    if rerun.is_empty() {
        bail!("rerunning {} at {}: photomatch run planned no stage", entry.manifest.path, entry.commit.hash);
    }
    let mut stages: Vec<StageCheck> = entry.stages.iter().map(|s| check(s, rerun.remove(&s.label))).collect();
    stages.extend(rerun.into_iter().map(|(label, (key, _))| StageCheck {
        label,
        archived: None,
        rerun: key,
        verdict: Verdict::Missing,
        differing: BTreeMap::new(),
    }));
    drop(tree);
    Ok(Rerun {
        experiment: entry.experiment.clone(),
        commit: entry.commit.clone(),
        binary: format!("{} (photomatch {})", exe.display(), env!("CARGO_PKG_VERSION")),
        note: entry.dirty.as_ref().map(|d| {
            format!(
                "archived from a dirty tree (diff {}, changed: {}); the rerun has the commit without those changes",
                d.diff.short(),
                d.files.join(", ")
            )
        }),
        stages,
    })
}

/// The archived stage `s` against its rerun (key, outputs), if the rerun has it.
fn check(s: &super::entry::Stage, rerun: Option<(Option<Hash>, BTreeMap<String, Hash>)>) -> StageCheck {
    let Some((key, outputs)) = rerun else {
        return StageCheck {
            label: s.label.clone(),
            archived: Some(s.key),
            rerun: None,
            verdict: Verdict::Missing,
            differing: BTreeMap::new(),
        };
    };
    let mut differing = BTreeMap::new();
    for name in s.outputs.keys().chain(outputs.keys()) {
        let (a, b) = (s.outputs.get(name).copied(), outputs.get(name).copied());
        if a != b {
            differing.insert(name.clone(), (a, b));
        }
    }
    let verdict = match (key == Some(s.key), s.reproducible, differing.is_empty()) {
        (false, _, _) => Verdict::KeyChanged,
        (true, false, _) => Verdict::KeyReproduced,
        (true, true, true) => Verdict::Reproduced,
        (true, true, false) => Verdict::Failed,
    };
    if verdict == Verdict::KeyReproduced {
        differing.clear();
    }
    StageCheck {
        label: s.label.clone(),
        archived: Some(s.key),
        rerun: key,
        verdict,
        differing,
    }
}
