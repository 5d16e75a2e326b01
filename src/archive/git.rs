//! The git repository an experiment is archived from, read through the git command line
//! (`std::process::Command`): which commit holds the manifest, whether the work tree differs
//! from it, the commit's date and subject, and temporary worktrees of a commit for reruns.
//!
//! The git CLI rather than a library (gix, git2): photomatch needs a dozen read-only
//! questions and `worktree add`, each one process start (milliseconds) per archive; the CLI
//! handles every repository layout git itself does (linked worktrees, where `.git` is a
//! file; detached heads; shallow clones, whose missing history is never asked for), with no
//! dependency to keep in step with git's formats.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context as _, bail};

use crate::cache::Hash;

/// A git work tree: its top-level directory.
#[derive(Debug, Clone)]
pub struct Repo {
    root: PathBuf,
}

/// A commit's identity as the archive lists it.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Commit {
    /// The full hash.
    pub hash: String,
    /// The committer date in UTC, ISO 8601 (`2026-12-15T09:12:03Z`), so that dates of
    /// commits made in different time zones sort as text.
    pub date: String,
    /// The first line of its message.
    pub subject: String,
}

/// How the work tree differs from HEAD.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Dirty {
    /// BLAKE3 of `git diff HEAD --binary` (tracked changes, staged or not), hex.
    pub diff: Hash,
    /// The changed files, relative to the repository's top level: tracked files that differ
    /// from HEAD, and files the experiment reads that git does not track.
    pub files: Vec<String>,
}

/// Runs `git -C dir ARGS` and returns its standard output; a failure says what git said.
fn git(dir: &Path, args: &[&str]) -> anyhow::Result<Vec<u8>> {
    let out = Command::new("git")
        .arg("-C")
        .arg(dir)
        // Dates in UTC (see `Commit::date`).
        .env("TZ", "UTC")
        .args(args)
        .output()
        .context("running git (is it installed and on PATH?)")?;
    if !out.status.success() {
        bail!("git {} in {}: {}", args.join(" "), dir.display(), String::from_utf8_lossy(&out.stderr).trim());
    }
    Ok(out.stdout)
}

/// `git`'s output as one trimmed line of text.
fn git_line(dir: &Path, args: &[&str]) -> anyhow::Result<String> {
    Ok(String::from_utf8_lossy(&git(dir, args)?).trim().to_string())
}

impl Repo {
    /// The repository whose work tree contains `path` (a file or a directory); refused,
    /// saying what to do, when there is none.
    pub fn containing(path: &Path) -> anyhow::Result<Repo> {
        let absolute = std::path::absolute(path).with_context(|| format!("resolving {}", path.display()))?;
        let dir = if absolute.is_dir() {
            absolute.clone()
        } else {
            absolute.parent().map(Path::to_path_buf).unwrap_or_default()
        };
        let root = git_line(&dir, &["rev-parse", "--show-toplevel"]).map_err(|_| {
            anyhow::anyhow!(
                "{} is not inside a git repository: an archive entry names the commit that holds the manifest and its data (`git init`, commit them, then archive)",
                path.display()
            )
        })?;
        Ok(Repo { root: PathBuf::from(root) })
    }

    /// The work tree's top-level directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The full hash of `rev` (a full or short hash, a branch, `HEAD~2`), which must name a
    /// commit of this repository.
    pub fn resolve(&self, rev: &str) -> anyhow::Result<String> {
        git_line(
            &self.root,
            &["rev-parse", "--verify", "--quiet", "--end-of-options", &format!("{rev}^{{commit}}")],
        )
        .map_err(|_| {
            anyhow::anyhow!(
                "{rev:?} names no commit of the repository at {} (give a commit hash, or a unique prefix of one)",
                self.root.display()
            )
        })
    }

    /// HEAD's commit (detached or on a branch); refused in a repository without commits.
    pub fn head(&self) -> anyhow::Result<Commit> {
        let hash = self.resolve("HEAD").map_err(|_| {
            anyhow::anyhow!(
                "the repository at {} has no commit yet: commit the manifest and its data first",
                self.root.display()
            )
        })?;
        self.commit(&hash)
    }

    /// The date and subject of commit `hash`.
    pub fn commit(&self, hash: &str) -> anyhow::Result<Commit> {
        let text = String::from_utf8_lossy(&git(
            &self.root,
            &["show", "-s", "--date=format-local:%Y-%m-%dT%H:%M:%SZ", "--format=%H%x00%cd%x00%s", hash, "--"],
        )?)
        .into_owned();
        let mut fields = text.trim_end_matches('\n').splitn(3, '\0');
        let mut next = || fields.next().map(str::to_string).with_context(|| format!("git show of {hash} gave {text:?}"));
        Ok(Commit {
            hash: next()?,
            date: next()?,
            subject: next()?,
        })
    }

    /// How the work tree differs from HEAD (`None`: it does not), counting also the files of
    /// `reads` (absolute paths) inside the work tree that git does not track: a commit
    /// without them cannot be rerun.
    pub fn dirty(&self, reads: &[PathBuf]) -> anyhow::Result<Option<Dirty>> {
        let status = git(&self.root, &["status", "--porcelain=v1", "-z", "--untracked-files=no"])?;
        let mut files: BTreeSet<String> = BTreeSet::new();
        let mut entries = status.split(|&b| b == 0).filter(|e| !e.is_empty());
        while let Some(entry) = entries.next() {
            let text = String::from_utf8_lossy(entry);
            // `XY path`; a rename or copy is followed by its source path as its own entry.
            if matches!(entry.first(), Some(b'R' | b'C')) {
                entries.next();
            }
            files.insert(text.get(3..).unwrap_or_default().to_string());
        }
        let inside: Vec<String> = reads.iter().filter_map(|p| self.relative(p)).collect();
        if !inside.is_empty() {
            let mut args = vec!["ls-files", "-z", "--full-name", "--"];
            args.extend(inside.iter().map(String::as_str));
            let tracked = git(&self.root, &args)?;
            let tracked: BTreeSet<String> = tracked
                .split(|&b| b == 0)
                .filter(|e| !e.is_empty())
                .map(|e| String::from_utf8_lossy(e).into_owned())
                .collect();
            files.extend(inside.into_iter().filter(|f| !tracked.contains(f)));
        }
        if files.is_empty() {
            return Ok(None);
        }
        let diff = Hash::of(&git(&self.root, &["diff", "HEAD", "--binary"])?);
        Ok(Some(Dirty {
            diff,
            files: files.into_iter().collect(),
        }))
    }

    /// `path` relative to the top level, with `/` separators, when it is inside the work
    /// tree (symbolic links resolved on both sides).
    pub fn relative(&self, path: &Path) -> Option<String> {
        let root = self.root.canonicalize().ok()?;
        let full = path.canonicalize().ok()?;
        let rel = full.strip_prefix(&root).ok()?;
        Some(rel.components().map(|c| c.as_os_str().to_string_lossy()).collect::<Vec<_>>().join("/"))
    }

    /// A new worktree of `commit` (detached) at `dir`, which must not exist; removed again
    /// when the returned value is dropped.
    pub fn worktree(&self, commit: &str, dir: &Path) -> anyhow::Result<Worktree> {
        let path = dir.to_str().with_context(|| format!("{} is not UTF-8", dir.display()))?;
        git(&self.root, &["worktree", "add", "--quiet", "--detach", path, commit])?;
        Ok(Worktree {
            repo: self.clone(),
            dir: dir.to_path_buf(),
        })
    }
}

/// A temporary linked worktree; `git worktree remove --force` when dropped.
#[derive(Debug)]
pub struct Worktree {
    repo: Repo,
    dir: PathBuf,
}

impl Worktree {
    /// Its top-level directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

impl Drop for Worktree {
    fn drop(&mut self) {
        let dir = self.dir.to_string_lossy().into_owned();
        if let Err(e) = git(self.repo.root(), &["worktree", "remove", "--force", &dir]) {
            tracing::warn!("{e:#}; `git worktree prune` removes what is left");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs git in `dir` with a fixed identity, panicking on failure.
    fn run(dir: &Path, args: &[&str]) {
        let out = Command::new("git")
            .arg("-C")
            .arg(dir)
            .args(["-c", "user.name=Test", "-c", "user.email=test@example.org", "-c", "commit.gpgsign=false"])
            .args(args)
            .output()
            .unwrap();
        assert!(out.status.success(), "git {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    }

    #[test]
    fn commits_changes_and_worktrees_are_read_from_a_real_repository() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        run(d, &["init", "--quiet"]);
        std::fs::write(d.join("a.yaml"), "x").unwrap();
        let err = Repo::containing(&d.join("a.yaml")).unwrap().head().unwrap_err().to_string();
        assert!(err.contains("has no commit yet"), "{err}");
        run(d, &["add", "a.yaml"]);
        run(d, &["commit", "--quiet", "-m", "first: the manifest"]);
        let repo = Repo::containing(&d.join("a.yaml")).unwrap();
        let head = repo.head().unwrap();
        assert_eq!((head.hash.len(), head.subject.as_str()), (40, "first: the manifest"));
        assert!(head.date.len() == 20 && head.date.ends_with('Z'), "UTC: {}", head.date);
        assert_eq!(repo.resolve(&head.hash[..7]).unwrap(), head.hash);
        assert!(repo.resolve("0000000").unwrap_err().to_string().contains("names no commit"));
        assert_eq!(repo.dirty(&[d.join("a.yaml")]).unwrap(), None);

        std::fs::write(d.join("a.yaml"), "y").unwrap();
        std::fs::write(d.join("untracked.csv"), "1").unwrap();
        let dirty = repo.dirty(&[d.join("a.yaml"), d.join("untracked.csv")]).unwrap().unwrap();
        assert_eq!(dirty.files, ["a.yaml", "untracked.csv"]);

        // A worktree of a detached head is a repository of its own, at the same commit.
        let scratch = tempfile::tempdir().unwrap();
        let tree = repo.worktree(&head.hash, &scratch.path().join("tree")).unwrap();
        assert_eq!(std::fs::read_to_string(tree.dir().join("a.yaml")).unwrap(), "x");
        let linked = Repo::containing(tree.dir()).unwrap();
        assert_eq!(linked.head().unwrap(), head);
        let at = tree.dir().to_path_buf();
        drop(tree);
        assert!(!at.exists(), "the worktree is removed");

        let outside = tempfile::tempdir().unwrap();
        let err = Repo::containing(&outside.path().join("m.yaml")).unwrap_err().to_string();
        assert!(err.contains("is not inside a git repository"), "{err}");
    }
}
