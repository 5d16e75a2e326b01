//! Measured camera sensitivities from `wavelength_nm,r,g,b` CSV files (the format of
//! `data/cameras/`): ground truth for synthetic photographs and the training set of the
//! `prior` basis, and the distance between two cameras by which a prior leaves out the
//! photographed camera and its near-twins.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use serde::{Deserialize, Serialize};

use super::accuracy::scaled_rel_error;
use super::grid::Grid;
use crate::spectrum::Sensitivities;

/// Cameras closer than this to the photographed one are left out of the prior by default:
/// the 40 files in `data/cameras/` come from one campaign and several have a twin within
/// about 3 % per channel (ILCE-7M3/7SM3, 200D/200D II, R6/RP, 7RM2/7RM3; issue 14), and a
/// twin left in the prior leaks the truth into the fit as surely as the file itself.
pub const TWIN_DISTANCE: f64 = 0.05;

/// A camera file left out of a prior's training set, and why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LeftOut {
    /// The file name in the camera directory.
    pub file: String,
    /// Its [`distance`] from the photographed camera, when that was why; `None` when the
    /// manifest's `exclude:` named it.
    pub distance: Option<f64>,
}

/// How far camera `b` is from camera `a`, as the calibration measures a curve's error: the
/// largest over the three channels of the relative RMS difference on `grid` after the best
/// scale of `b`'s channel onto `a`'s (so a copy of a camera scaled by any factor is 0 away).
pub fn distance(a: &Sensitivities, b: &Sensitivities, grid: &Grid) -> f64 {
    (0..3).map(|c| scaled_rel_error(&grid.sample(&b.channels[c]), &grid.sample(&a.channels[c]))).fold(0.0, f64::max)
}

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

    #[test]
    fn distance_ignores_scale_and_sees_a_shifted_camera() {
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/cameras"));
        let grid = Grid::new(400.0, 720.0, 10.0).unwrap();
        let a = Sensitivities::read_csv(&dir.join("rawtoaces_nikon_d5100.csv")).unwrap();
        let scaled = Sensitivities { channels: a.channels.clone().map(|c| c.scaled(1.02)) };
        assert!(distance(&a, &scaled, &grid) < 1e-12);
        let other = Sensitivities::read_csv(&dir.join("rawtoaces_canon_eos_5d_mark_ii.csv")).unwrap();
        assert!(distance(&a, &other, &grid) > TWIN_DISTANCE);
    }
}
