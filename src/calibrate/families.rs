//! Camera families for a leave-one-out that does not flatter (issue 14, item 3): the cameras
//! of `data/cameras/` come from one measurement campaign and several have a near-twin
//! (ILCE-7M3/7SM3, 200D/200D II, R6/RP), so leaving one file out keeps its twin in the prior.
//! A camera's family is every camera of the same maker and every camera whose curves are
//! within [`TWIN_DISTANCE`] of it; the whole family leaves the prior together.

pub use super::cameras::TWIN_DISTANCE;
use super::cameras::distance;
use super::grid::Grid;
use crate::spectrum::Sensitivities;

/// The maker in a camera file name `<source>_<maker>_<model>.csv` (the convention of
/// `data/cameras/`, e.g. `rawtoaces_sony_ilce_7m3.csv` → `sony`); a name without two
/// underscores is its own maker.
pub fn maker(file_name: &str) -> &str {
    let stem = file_name.strip_suffix(".csv").unwrap_or(file_name);
    let mut parts = stem.splitn(3, '_');
    match (parts.next(), parts.next(), parts.next()) {
        (Some(_), Some(maker), Some(_)) => maker,
        _ => stem,
    }
}

/// Whether each camera of `cameras` (`(file name, curves)`) is in the family of camera `k`
/// (itself included): the same maker, or within [`TWIN_DISTANCE`].
pub fn family(k: usize, cameras: &[(String, Sensitivities)], grid: &Grid) -> Vec<bool> {
    let (name, truth) = &cameras[k];
    cameras.iter().map(|(n, c)| maker(n) == maker(name) || distance(truth, c, grid) <= TWIN_DISTANCE).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::cameras::camera_files;
    use std::path::Path;

    #[test]
    fn the_maker_is_the_second_word_of_the_file_name() {
        assert_eq!(maker("rawtoaces_sony_ilce_7m3.csv"), "sony");
        assert_eq!(maker("rawtoaces_canon_eos_r6.csv"), "canon");
        assert_eq!(maker("mine.csv"), "mine");
    }

    /// The shipped near-twins are found by their curves, and a family crosses makers only
    /// through a twin: every Canon is in the family of the 200D, and so is any other camera
    /// closer than 5 %.
    #[test]
    fn families_hold_the_maker_and_the_twins() {
        let files = camera_files(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/cameras"))).unwrap();
        let cameras: Vec<(String, Sensitivities)> =
            files.iter().map(|f| (f.file_name().unwrap().to_string_lossy().into_owned(), Sensitivities::read_csv(f).unwrap())).collect();
        let grid = Grid::new(400.0, 720.0, 10.0).unwrap();
        let index = |n: &str| cameras.iter().position(|c| c.0 == n).unwrap();
        let twins = distance(&cameras[index("rawtoaces_sony_ilce_7m3.csv")].1, &cameras[index("rawtoaces_sony_ilce_7sm3.csv")].1, &grid);
        assert!(twins < TWIN_DISTANCE, "ILCE-7M3 / 7SM3 {twins}");
        let k = index("rawtoaces_canon_eos_200d.csv");
        let fam = family(k, &cameras, &grid);
        for (i, (n, c)) in cameras.iter().enumerate() {
            let want = maker(n) == "canon" || distance(&cameras[k].1, c, &grid) <= TWIN_DISTANCE;
            assert_eq!(fam[i], want, "{n}");
        }
        assert!(fam[index("rawtoaces_canon_eos_200d_ii.csv")] && !fam[index("rawtoaces_hasselblad_l1d_20c.csv")]);
    }
}
