//! Test fixtures: the repository's chart, lamps and cameras sampled on a calibration grid.

use std::path::Path;

use super::accuracy::Trial;
use super::basis::BasisKind;
use super::calibration::{Calibration, ResponseMode, Settings, calibrate_images};
use super::grid::Grid;
use super::response::ResponseCurve;
use super::sensitivity_fit::{Observation, Smoothness, predict};
use crate::spectrum::{ChartSet, Sensitivities, Spectrum, cie};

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

/// Every camera of `data/cameras/`, in file order.
pub fn measured() -> Vec<Sensitivities> {
    let files = super::cameras::camera_files(&Path::new(env!("CARGO_MANIFEST_DIR")).join("data/cameras")).unwrap();
    files.iter().map(|f| Sensitivities::read_csv(f).unwrap()).collect()
}

/// `truth` photographed under A and D65 as the `photograph` stage does it (8-bit sRGB,
/// perspective, 0.5 % noise, `seed`: [`super::accuracy::photographs`]) and calibrated on the
/// 400–720 nm, 10 nm grid with `basis` and `smoothness`, the prior trained on `training`.
pub fn photographed(truth: &Sensitivities, training: &[Sensitivities], seed: u64, basis: BasisKind, smoothness: Smoothness) -> Calibration {
    let chart: Vec<Spectrum> = ChartSet::Ohta.patches().iter().map(|p| p.reflectance.clone()).collect();
    let lamps = [cie::illuminant("A").unwrap(), cie::illuminant("D65").unwrap()];
    let trial = Trial { truth, lamps: &lamps, reflectances: &chart, noise: 0.005, seed };
    let (inputs, images) = super::accuracy::photographs(&trial).unwrap();
    let settings = Settings {
        grid: Grid::new(400.0, 720.0, 10.0).unwrap(),
        basis,
        smoothness,
        response: ResponseMode::Given(ResponseCurve::Srgb),
        reflectances: chart,
        training: training.to_vec(),
        candidates: Vec::new(),
        illumination: Default::default(),
    };
    calibrate_images(&inputs, images, &settings).unwrap()
}

/// Chart values of `truth` (curves on `grid`) under A and D65, exposure 1, with Gaussian
/// noise of σ `noise` × each photograph's largest value (fixed `seed`), the noise known to
/// the fit when it is not zero.
pub fn chart_values(grid: &Grid, truth: &[Vec<f64>; 3], noise: f64, seed: u64) -> Vec<Observation> {
    use rand::SeedableRng;
    let reflectances = chart(grid);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    ["A", "D65"]
        .iter()
        .map(|name| {
            let lamp = lamp(name, grid);
            let clean = predict(grid, truth, &lamp, &reflectances);
            let top = clean.iter().flatten().copied().fold(0.0, f64::max);
            let rgb = clean.iter().map(|v| v.map(|x| x + noise * top * super::synth::normal(&mut rng))).collect();
            let known = (noise > 0.0).then(|| vec![[noise * top; 3]; reflectances.len()]);
            Observation { lamp, exposure: 1.0, valid: vec![[true; 3]; reflectances.len()], rgb, noise: known }
        })
        .collect()
}
