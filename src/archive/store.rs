//! The archive's objects: every file an entry keeps (outputs, the report, the manifest, the
//! entry itself) under `objects/ab/cdef…`, named by the BLAKE3 hash of its content, as the
//! cache names its objects. A file whose hash is already there is not copied again, so
//! entries share what they have in common (a render unchanged between two commits is kept
//! once). Each object is written atomically and durably ([`crate::cache::atomic::write`]:
//! a temporary file beside it, fsynced, renamed, the directory fsynced), so a crash leaves a
//! whole object or none, never a torn one under a hash.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};

use crate::cache::{Hash, atomic};

/// The objects of an archive directory.
#[derive(Debug, Clone)]
pub struct Store {
    dir: PathBuf,
}

/// What storing a file did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Stored {
    /// Objects written.
    pub new: usize,
    /// Their bytes.
    pub bytes: u64,
    /// Objects that were already there.
    pub held: usize,
}

impl Store {
    /// The objects of the archive at `dir` (created when the first object is stored).
    pub fn new(dir: &Path) -> Store {
        Store { dir: dir.join("objects") }
    }

    /// Where the object `h` is.
    pub fn path(&self, h: &Hash) -> PathBuf {
        let hex = h.to_hex();
        self.dir.join(&hex[..2]).join(&hex[2..])
    }

    /// Stores `bytes` unless an object of their hash is there; returns the hash.
    pub fn put(&self, bytes: &[u8], stored: &mut Stored) -> anyhow::Result<Hash> {
        let h = Hash::of(bytes);
        let path = self.path(&h);
        if std::fs::metadata(&path).is_ok_and(|m| m.len() == bytes.len() as u64) {
            stored.held += 1;
            return Ok(h);
        }
        atomic::write(&path, bytes).with_context(|| format!("archiving an object into {}", self.dir.display()))?;
        stored.new += 1;
        stored.bytes += bytes.len() as u64;
        Ok(h)
    }

    /// Stores the file `src`, which must hash to `expected` (its name in the cache), unless
    /// that object is there already, in which case `src` is not read.
    pub fn put_file(&self, src: &Path, expected: &Hash, stored: &mut Stored) -> anyhow::Result<()> {
        if self.path(expected).is_file() {
            stored.held += 1;
            return Ok(());
        }
        let bytes = std::fs::read(src).with_context(|| format!("reading {}", src.display()))?;
        if Hash::of(&bytes) != *expected {
            bail!(
                "{} does not hash to its name {expected}: the cache is damaged; `photomatch verify --repair` removes it and the next run recomputes it",
                src.display()
            );
        }
        self.put(&bytes, stored).map(drop)
    }

    /// The content of object `h`, checked against its name.
    pub fn get(&self, h: &Hash) -> anyhow::Result<Vec<u8>> {
        let path = self.path(h);
        let bytes = std::fs::read(&path).with_context(|| format!("reading the archived object {}", path.display()))?;
        if Hash::of(&bytes) != *h {
            bail!("the archived object {} does not hash to its name: it is damaged", path.display());
        }
        Ok(bytes)
    }

    /// How many objects there are (not counting the temporary files an interrupted archive
    /// leaves, whose names start with a dot).
    pub fn count(&self) -> usize {
        let object = |e: &walkdir::DirEntry| e.file_type().is_file() && !e.file_name().to_string_lossy().starts_with('.');
        walkdir::WalkDir::new(&self.dir).into_iter().filter_map(Result::ok).filter(object).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_object_is_stored_once_and_checked_when_read() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::new(dir.path());
        let mut stored = Stored::default();
        let h = store.put(b"render", &mut stored).unwrap();
        assert_eq!(store.put(b"render", &mut stored).unwrap(), h);
        std::fs::write(dir.path().join("src"), b"render").unwrap();
        store.put_file(&dir.path().join("src"), &h, &mut stored).unwrap();
        assert_eq!(stored, Stored { new: 1, bytes: 6, held: 2 });
        assert_eq!((store.get(&h).unwrap(), store.count()), (b"render".to_vec(), 1));

        std::fs::write(dir.path().join("bad"), b"other").unwrap();
        let err = store
            .put_file(&dir.path().join("bad"), &Hash::of(b"else"), &mut stored)
            .unwrap_err()
            .to_string();
        assert!(err.contains("does not hash to its name"), "{err}");
        std::fs::write(store.path(&h), b"damage").unwrap();
        assert!(store.get(&h).unwrap_err().to_string().contains("damaged"));
    }
}
