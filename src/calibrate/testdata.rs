//! Test fixtures: the repository's chart, lamp and camera tables on a calibration grid.

use super::grid::Grid;
use crate::spectrum::{Outside, Sensitivities, Spectrum};

/// Reads columns of a `data/` CSV (header line, then numbers) as spectra.
pub fn columns(rel: &str, outside: Outside) -> Vec<(String, Spectrum)> {
    let path = format!("{}/data/{rel}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let names: Vec<String> = lines.next().unwrap().split(',').skip(1).map(str::to_string).collect();
    let rows: Vec<Vec<f64>> = lines.filter(|l| !l.trim().is_empty()).map(|l| l.split(',').map(|v| v.trim().parse().unwrap()).collect()).collect();
    let wl: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    names.into_iter().enumerate().map(|(k, n)| (n, Spectrum::new(wl.clone(), rows.iter().map(|r| r[k + 1]).collect(), outside).unwrap())).collect()
}

/// The 24 Ohta ColorChecker reflectances on `grid`.
pub fn chart(grid: &Grid) -> Vec<Vec<f64>> {
    columns("colorchecker/colorchecker_classic_ohta_5nm.csv", Outside::Hold).iter().map(|(_, s)| grid.sample(s)).collect()
}

/// A named illuminant column on `grid`.
pub fn lamp(file: &str, name: &str, grid: &Grid) -> Vec<f64> {
    let cols = columns(file, Outside::Zero);
    grid.sample(&cols.iter().find(|(n, _)| n == name).unwrap().1)
}

/// Camera `file` of `data/cameras/`.
pub fn camera(file: &str) -> Sensitivities {
    let cols = columns(&format!("cameras/{file}"), Outside::Zero);
    Sensitivities { channels: [cols[0].1.clone(), cols[1].1.clone(), cols[2].1.clone()] }
}

/// Every camera file name in `data/cameras/`, sorted.
pub fn camera_files() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/data/cameras"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.starts_with("rawtoaces_"))
        .collect();
    v.sort();
    v
}
