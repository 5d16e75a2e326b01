//! Results archived per commit: each experiment's results stored against the git commit
//! that produced them ([`record`]), so that a user can say which code and data gave which
//! numbers, see what changed between two commits ([`diff`]), rerun any of them and check
//! that it reproduces bit for bit ([`rerun`]), and plot the headline metrics across commits
//! ([`history`]).
//!
//! An archive directory (`archive/` by default) holds content-addressed [`store`] objects
//! (outputs, reports, manifests and the [`entry`] documents themselves, each kept once however
//! many entries name it) and the [`index`], one JSON line per entry. The commit is read
//! with the git CLI ([`git`]); the headline metrics and their Monte Carlo uncertainty come
//! from the report ([`metrics`]).

pub mod diff;
pub mod entry;
pub mod git;
pub mod history;
pub mod index;
pub mod metrics;
pub mod record;
pub mod rerun;
pub mod store;

use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};

pub use entry::Entry;
pub use index::{Index, Line};
pub use store::Store;

/// The default archive directory.
pub const DEFAULT_DIR: &str = "archive";

/// An archive directory: its objects and its index.
#[derive(Debug, Clone)]
pub struct Archive {
    dir: PathBuf,
    /// The objects.
    pub store: Store,
    /// The index.
    pub index: Index,
}

impl Archive {
    /// The archive at `dir` (created by the first entry archived).
    pub fn open(dir: &Path) -> Archive {
        Archive {
            dir: dir.to_path_buf(),
            store: Store::new(dir),
            index: Index::new(dir),
        }
    }

    /// Its directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The entry an index line names.
    pub fn entry(&self, line: &Line) -> anyhow::Result<Entry> {
        let bytes = self.store.get(&line.entry)?;
        serde_json::from_slice(&bytes).with_context(|| format!("the archived entry of {} at {} is not an entry", line.experiment, line.commit.hash))
    }

    /// The entry of each experiment (only `experiment` when given) at commit `commit` (a
    /// full hash): the commit's own results, or where only a dirty tree's were archived, the
    /// latest of those; an error, saying what to do, when there is none.
    pub fn at(&self, commit: &str, experiment: Option<&str>) -> anyhow::Result<Vec<Line>> {
        let mut lines: Vec<Line> = Vec::new();
        for l in self
            .index
            .current()?
            .into_iter()
            .filter(|l| l.commit.hash == commit && experiment.is_none_or(|e| l.experiment == e))
        {
            match lines.iter_mut().find(|m| m.experiment == l.experiment) {
                Some(m) if m.dirty.is_some() => *m = l,
                Some(_) => {}
                None => lines.push(l),
            }
        }
        if lines.is_empty() {
            let of = experiment.map_or_else(String::new, |e| format!(" of experiment {e}"));
            bail!(
                "{} has no entry{of} at commit {commit}; `photomatch archive list` shows what it has",
                self.dir.display()
            );
        }
        Ok(lines)
    }

    /// The full hash of `rev`: resolved by git in the repository of the working directory
    /// when there is one (short hashes, branches, `HEAD~1`), else a unique prefix of an
    /// archived commit's hash.
    pub fn resolve(&self, rev: &str) -> anyhow::Result<String> {
        let by_git = git::Repo::containing(Path::new(".")).and_then(|r| r.resolve(rev));
        if let Ok(hash) = by_git {
            return Ok(hash);
        }
        let mut hashes: Vec<String> = self
            .index
            .current()?
            .into_iter()
            .map(|l| l.commit.hash)
            .filter(|h| h.starts_with(&rev.to_lowercase()))
            .collect();
        hashes.dedup();
        match hashes.as_slice() {
            [one] => Ok(one.clone()),
            [] => bail!(
                "{rev:?} is not a commit of the repository here, nor the start of an archived commit's hash in {}",
                self.dir.display()
            ),
            many => bail!(
                "{rev:?} is the start of {} archived commits' hashes ({}); give more digits",
                many.len(),
                many.join(", ")
            ),
        }
    }
}
