//! Garbage collection: remove objects that no record references, and the work directories
//! and temporary files interrupted runs left behind.

use std::collections::HashSet;

use anyhow::Context as _;

use super::{Cache, Hash, Record};

/// What `gc` removed.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct GcStats {
    /// Objects no record references.
    pub objects: usize,
    /// Their total size, bytes.
    pub bytes: u64,
    /// Work directories and temporary files of interrupted runs.
    pub leftovers: usize,
}

/// Runs garbage collection while holding the cache's exclusive lock (so no `run` is in
/// progress: runs hold it shared).
pub(super) fn collect(cache: &Cache) -> anyhow::Result<GcStats> {
    let _exclusive = cache.exclusive()?;
    let mut live = HashSet::new();
    let mut stats = GcStats::default();
    for entry in walkdir::WalkDir::new(cache.root().join("records")).min_depth(2) {
        let entry = entry?;
        let path = entry.path();
        if path.extension().is_some_and(|e| e == "json") {
            let record: Record = serde_json::from_slice(&std::fs::read(path)?).with_context(|| format!("{} is unreadable; delete it", path.display()))?;
            live.extend(record.outputs.values().cloned());
        } else if entry.file_type().is_file() {
            std::fs::remove_file(path)?;
            stats.leftovers += 1;
        }
    }
    for entry in walkdir::WalkDir::new(cache.root().join("objects")).min_depth(2) {
        let entry = entry?;
        if !entry.file_type().is_file() {
            continue;
        }
        let dir = entry.path().parent().and_then(|p| p.file_name()).map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let hex = format!("{dir}{}", entry.file_name().to_string_lossy());
        if Hash::from_hex(&hex).is_ok_and(|h| live.contains(&h)) {
            continue;
        }
        stats.bytes += entry.metadata()?.len();
        stats.objects += 1;
        std::fs::remove_file(entry.path())?;
    }
    for entry in std::fs::read_dir(cache.root().join("tmp"))? {
        let path = entry?.path();
        if path.is_dir() { std::fs::remove_dir_all(&path) } else { std::fs::remove_file(&path) }.with_context(|| format!("removing {}", path.display()))?;
        stats.leftovers += 1;
    }
    Ok(stats)
}
