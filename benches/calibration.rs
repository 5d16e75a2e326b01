//! Cost of one sensitivity fit per basis (24 patches under A and D65, 0.5% noise, 400–720 nm
//! every 10 nm), the response fits, and a chart photograph's patch sampling.
//! `cargo bench --bench calibration`.

use std::hint::black_box;
use std::path::Path;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use photomatch::calibrate::accuracy::{self, Trial, default_smoothness};
use photomatch::calibrate::basis::{Basis, BasisKind};
use photomatch::calibrate::cameras;
use photomatch::calibrate::chart::ChartLocation;
use photomatch::calibrate::grid::Grid;
use photomatch::calibrate::response::ResponseCurve;
use photomatch::calibrate::response_fit::{GreyGroup, fit_polynomial};
use photomatch::calibrate::synth::{self, Layout, Sensor};
use photomatch::spectrum::{ChartSet, Sensitivities, Spectrum, cie};

fn fits(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/cameras");
    let all: Vec<_> = cameras::camera_files(&dir).unwrap().iter().map(|f| Sensitivities::read_csv(f).unwrap()).collect();
    let grid = Grid::new(400.0, 720.0, 10.0).unwrap();
    let chart: Vec<Spectrum> = ChartSet::Ohta.patches().iter().map(|p| p.reflectance.clone()).collect();
    let lamps = [cie::illuminant("A").unwrap(), cie::illuminant("D65").unwrap()];
    let trial = Trial { truth: &all[0], lamps: &lamps, reflectances: &chart, noise: 0.005, seed: 1 };
    let mut g = c.benchmark_group("sensitivity fit (A + D65, 0.5% noise)");
    for kind in [BasisKind::Boxes { n: 9 }, BasisKind::Gaussian { n: 8 }, BasisKind::Fine { step_nm: 10.0 }, BasisKind::Prior { components: 2 }] {
        let basis = Basis::new(&kind, &grid, &all[1..]).unwrap();
        g.bench_with_input(BenchmarkId::from_parameter(format!("{kind:?}")), &basis, |b, basis| {
            b.iter(|| accuracy::run(black_box(&trial), &grid, basis, &default_smoothness(&kind), &lamps[1]).unwrap())
        });
    }
    g.finish();
    let greys = [0.888, 0.584, 0.358, 0.203, 0.092, 0.033];
    let group = GreyGroup { codes: greys.iter().map(|g| ResponseCurve::Srgb.from_linear(0.9 * g)).collect(), relative: greys.to_vec() };
    c.bench_function("response from six greys (degree 5)", |b| b.iter(|| fit_polynomial(black_box(std::slice::from_ref(&group)), 5).unwrap()));
    let layout = Layout { width: 480, height: 330, corners: [[38.0, 33.0], [446.0, 23.0], [442.0, 304.0], [34.0, 297.0]] };
    let sensor = Sensor { shot_noise: 0.005, read_noise: 0.001, response: ResponseCurve::Srgb, seed: 1 };
    let photo = synth::photograph(&all[0], &lamps[0], &chart, 1e-4, &layout, &sensor).unwrap();
    let loc = ChartLocation::new(layout.corners, 480, 330).unwrap();
    c.bench_function("sample 24 patches of a 480 × 330 photograph", |b| b.iter(|| loc.pixels(black_box(&photo), |v, _| v as f64).unwrap()));
}

criterion_group!(benches, fits);
criterion_main!(benches);
