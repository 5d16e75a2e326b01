//! Crash-safe file writes: temp file in the target's directory, fsync, rename, fsync the
//! directory.

use std::io::Write as _;
use std::path::Path;

use anyhow::Context as _;

/// Writes `bytes` to `path` atomically: a reader sees the old file or the whole new one.
pub fn write(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let dir = parent(path)?;
    let mut tmp = tempfile::NamedTempFile::new_in(dir).with_context(|| format!("creating a temporary file in {}", dir.display()))?;
    tmp.write_all(bytes).and_then(|()| tmp.as_file().sync_all()).with_context(|| format!("writing {}", path.display()))?;
    tmp.persist(path).with_context(|| format!("renaming into {}", path.display()))?;
    sync_dir(dir)
}

/// Moves `src` (on the same file system) to `dst` after fsyncing it, makes it read-only, and
/// fsyncs `dst`'s directory.
pub fn move_into_place(src: &Path, dst: &Path) -> anyhow::Result<()> {
    let dir = parent(dst)?;
    let file = std::fs::File::open(src).with_context(|| format!("opening {}", src.display()))?;
    file.sync_all().with_context(|| format!("syncing {}", src.display()))?;
    let mut perms = file.metadata()?.permissions();
    perms.set_readonly(true);
    std::fs::set_permissions(src, perms)?;
    std::fs::rename(src, dst).with_context(|| format!("moving {} to {}", src.display(), dst.display()))?;
    sync_dir(dir)
}

fn parent(path: &Path) -> anyhow::Result<&Path> {
    let dir = path.parent().with_context(|| format!("{} has no directory", path.display()))?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    Ok(dir)
}

/// Makes a rename in `dir` durable.
fn sync_dir(dir: &Path) -> anyhow::Result<()> {
    std::fs::File::open(dir).and_then(|d| d.sync_all()).with_context(|| format!("syncing {}", dir.display()))
}
