//! Per-key locks between processes (`std::fs::File::lock`, an advisory lock released when
//! the file is closed, also when the process dies).

use std::path::Path;

use anyhow::Context as _;

/// A held lock on one stage key; released on drop.
#[derive(Debug)]
pub struct KeyLock {
    _file: std::fs::File,
}

impl KeyLock {
    /// Takes the exclusive lock on `path` (created if missing), waiting for other holders.
    pub fn acquire(path: &Path) -> anyhow::Result<Self> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let file = std::fs::OpenOptions::new().create(true).truncate(false).write(true).open(path).with_context(|| format!("opening the lock {}", path.display()))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                tracing::info!("waiting for another photomatch process that runs the same stage");
                file.lock().with_context(|| format!("locking {}", path.display()))?;
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(e).with_context(|| format!("locking {}", path.display())),
        }
        Ok(KeyLock { _file: file })
    }
}
