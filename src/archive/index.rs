//! The archive's index, `index.jsonl`: one JSON line per archived entry (experiment, commit
//! with date and subject, whether the tree was dirty, the entry's object and its headline
//! metrics), appended as entries are archived; when an experiment is archived again at the
//! same commit and tree (the same diff, or none), the later line is the entry.
//!
//! JSON lines rather than SQLite: every question the archive answers (`list`, `show`,
//! `diff`, `rerun`, `history`) reads all lines of a few experiments, which for thousands of
//! entries is one sequential read of a few megabytes (milliseconds), with no query a table
//! index would speed up; appending is one `write`; the file is readable with `jq`; and
//! there is no native library to build.
//!
//! Crashes: a line is appended with one `write` and fsynced, after every object the entry
//! names is durable, so an entry is listed only when it is whole. A crash mid-write can
//! leave a torn last line; the reader skips any line that does not parse (with a warning
//! naming it), and the next append first ends a torn line, so the new line stays its own.

use std::io::{Read as _, Seek as _, Write as _};
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use serde::{Deserialize, Serialize};

use super::git::Commit;
use super::metrics::Metric;
use crate::cache::Hash;

/// A line of the index.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Line {
    /// The experiment.
    pub experiment: String,
    /// The commit.
    pub commit: Commit,
    /// The hash of the diff from the commit when the tree was dirty (the entry lists the
    /// changed files); `None`: the commit's own results.
    pub dirty: Option<Hash>,
    /// The entry's object.
    pub entry: Hash,
    /// The entry's headline metrics.
    pub metrics: Vec<Metric>,
}

/// The index of an archive directory.
#[derive(Debug, Clone)]
pub struct Index {
    path: PathBuf,
}

impl Index {
    /// The index of the archive at `dir`.
    pub fn new(dir: &Path) -> Index {
        Index { path: dir.join("index.jsonl") }
    }

    /// Appends `line` durably, unless the entry it names is already the current one of its
    /// experiment and commit.
    pub fn append(&self, line: &Line) -> anyhow::Result<bool> {
        if self.current()?.iter().any(|l| l.entry == line.entry && l.same_run(line)) {
            return Ok(false);
        }
        let dir = self.path.parent().expect("the index is in the archive directory");
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .append(true)
            .create(true)
            .open(&self.path)
            .with_context(|| format!("opening {}", self.path.display()))?;
        let mut text = serde_json::to_string(line)?;
        text.push('\n');
        if !ends_a_line(&mut file)? {
            text.insert(0, '\n');
        }
        file.write_all(text.as_bytes())
            .and_then(|()| file.sync_all())
            .with_context(|| format!("appending to {}", self.path.display()))?;
        Ok(true)
    }

    /// Every line that parses, in order; a torn or damaged one is skipped with a warning.
    pub fn read(&self) -> anyhow::Result<Vec<Line>> {
        let text = match std::fs::read_to_string(&self.path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
            Err(e) => return Err(e).with_context(|| format!("reading {}", self.path.display())),
        };
        let mut lines = Vec::new();
        for (n, l) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
            match serde_json::from_str(l) {
                Ok(line) => lines.push(line),
                Err(e) => tracing::warn!(
                    "{}:{}: skipped a line that is not an entry ({e}); an archive interrupted mid-write leaves one",
                    self.path.display(),
                    n + 1
                ),
            }
        }
        Ok(lines)
    }

    /// The current entries: the last line of each (experiment, commit, diff), in the order
    /// of their first archiving.
    pub fn current(&self) -> anyhow::Result<Vec<Line>> {
        let mut out: Vec<Line> = Vec::new();
        for line in self.read()? {
            match out.iter_mut().find(|l| l.same_run(&line)) {
                Some(l) => *l = line,
                None => out.push(line),
            }
        }
        Ok(out)
    }
}

impl Line {
    /// Whether `other` is of the same experiment, commit and tree (so it replaces this).
    pub fn same_run(&self, other: &Line) -> bool {
        self.experiment == other.experiment && self.commit.hash == other.commit.hash && self.dirty == other.dirty
    }
}

/// Whether `file` is empty or ends with a newline.
fn ends_a_line(file: &mut std::fs::File) -> anyhow::Result<bool> {
    if file.metadata()?.len() == 0 {
        return Ok(true);
    }
    file.seek(std::io::SeekFrom::End(-1))?;
    let mut last = [0u8];
    file.read_exact(&mut last)?;
    Ok(last[0] == b'\n')
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(experiment: &str, commit: &str, entry: &[u8]) -> Line {
        Line {
            experiment: experiment.into(),
            commit: Commit {
                hash: commit.into(),
                date: "2026-12-15T09:00:00+00:00".into(),
                subject: "s".into(),
            },
            dirty: None,
            entry: Hash::of(entry),
            metrics: vec![Metric {
                name: "wall_seconds".into(),
                value: 1.0,
                uncertainty: None,
            }],
        }
    }

    #[test]
    fn a_torn_last_line_is_skipped_and_the_next_append_stays_whole() {
        let dir = tempfile::tempdir().unwrap();
        let index = Index::new(dir.path());
        assert!(index.read().unwrap().is_empty());
        assert!(index.append(&line("e", "a", b"1")).unwrap());
        assert!(!index.append(&line("e", "a", b"1")).unwrap(), "the same entry again adds no line");
        // A crash mid-append: half a line, no newline.
        let whole = serde_json::to_string(&line("e", "b", b"2")).unwrap();
        let mut f = std::fs::OpenOptions::new().append(true).open(dir.path().join("index.jsonl")).unwrap();
        f.write_all(&whole.as_bytes()[..whole.len() / 2]).unwrap();
        drop(f);
        assert_eq!(index.read().unwrap(), [line("e", "a", b"1")]);
        assert!(index.append(&line("e", "b", b"3")).unwrap());
        assert!(index.append(&line("e", "a", b"4")).unwrap());
        assert_eq!(index.read().unwrap().len(), 3);
        assert_eq!(
            index.current().unwrap(),
            [line("e", "a", b"4"), line("e", "b", b"3")],
            "the later line of a commit is its entry"
        );
        let dirty = Line {
            dirty: Some(Hash::of(b"diff")),
            ..line("e", "a", b"5")
        };
        assert!(index.append(&dirty).unwrap());
        assert_eq!(index.current().unwrap().len(), 3, "a dirty tree's entry does not replace the commit's own");
    }
}
