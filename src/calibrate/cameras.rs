//! Measured camera sensitivities from `wavelength_nm,r,g,b` CSV files (the format of
//! `data/cameras/`): ground truth for synthetic photographs and the training set of the
//! `prior` basis.

use std::path::{Path, PathBuf};

use anyhow::Context as _;

/// The camera CSV files in `dir` (every `*.csv` except `INDEX.csv`), sorted by name.
pub fn camera_files(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading the camera directory {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "csv") && p.file_name().is_some_and(|n| n != "INDEX.csv"))
        .collect();
    files.sort();
    anyhow::ensure!(!files.is_empty(), "no camera CSV files in {}", dir.display());
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::Sensitivities;

    #[test]
    fn reads_every_shipped_camera() {
        let files = camera_files(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/cameras"))).unwrap();
        assert_eq!(files.len(), 40);
        for f in &files {
            let cam = Sensitivities::read_csv(f).unwrap();
            assert_eq!(cam.channels[1].range(), (380.0, 780.0), "{}", f.display());
            assert!(cam.channels.iter().all(|c| c.max_value() > 0.0));
        }
    }

    #[test]
    fn a_file_without_rgb_columns_is_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cam.csv");
        std::fs::write(&path, "wavelength_nm,red,green,blue\n400,1,1,1\n410,1,1,1\n").unwrap();
        let err = Sensitivities::read_csv(&path).unwrap_err().to_string();
        assert!(err.contains("cam.csv") && err.contains("`r`"), "{err}");
    }
}
