//! Test fixtures: the repository's chart, lamps and cameras sampled on a calibration grid.

use std::path::Path;

use super::grid::Grid;
use crate::spectrum::{ChartSet, Sensitivities, cie};

/// The 24 Ohta ColorChecker reflectances on `grid`.
pub fn chart(grid: &Grid) -> Vec<Vec<f64>> {
    ChartSet::Ohta.patches().iter().map(|p| grid.sample(&p.reflectance)).collect()
}

/// A CIE illuminant by name, on `grid`.
pub fn lamp(name: &str, grid: &Grid) -> Vec<f64> {
    grid.sample(&cie::illuminant(name).expect("known illuminant"))
}

/// Camera `file` of `data/cameras/`.
pub fn camera(file: &str) -> Sensitivities {
    Sensitivities::read_csv(&Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/cameras")).join(file)).unwrap()
}
