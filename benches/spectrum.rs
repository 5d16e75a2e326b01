//! Cost of the spectral core: exact colorimetry, bin projection and N-bin / hero per-path
//! evaluation. `cargo bench --bench spectrum`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use photomatch::spectrum::bins::combine;
use photomatch::spectrum::blackbody::cie_a_spectrum;
use photomatch::spectrum::xyz::reflective_xyz;
use photomatch::spectrum::{BoxBins, ChartSet, HeroSample, Observer, WavelengthSampler};

fn colorimetry(c: &mut Criterion) {
    let a = cie_a_spectrum();
    let red = &ChartSet::Ohta.patches()[14].reflectance;
    c.bench_function("reflective_xyz (exact, A × Ohta red × CIE 1931)", |b| b.iter(|| reflective_xyz(black_box(red), &a, Observer::Cie1931TwoDegree)));
    let mut g = c.benchmark_group("bin averages of a 5 nm reflectance");
    for n in [9, 32, 81] {
        let bins = BoxBins::new(380.0, 780.0, n).unwrap();
        g.bench_with_input(BenchmarkId::from_parameter(n), &bins, |b, bins| b.iter(|| bins.averages(black_box(red))));
    }
    g.finish();
}

fn per_path(c: &mut Criterion) {
    let a = cie_a_spectrum();
    let cmf = Observer::Cie1931TwoDegree.cmf();
    let patches = ChartSet::Ohta.patches();
    let mut g = c.benchmark_group("per path: light × 4 reflectances → XYZ");
    for n in [9, 16, 32, 81] {
        let bins = BoxBins::new(380.0, 780.0, n).unwrap();
        let w = bins.weights([&cmf.xyz[0], &cmf.xyz[1], &cmf.xyz[2]]);
        let emit = bins.averages(&a);
        let albedo: Vec<Vec<f64>> = patches.iter().take(4).map(|p| bins.averages(&p.reflectance)).collect();
        g.bench_with_input(BenchmarkId::new("bins", n), &n, |b, _| {
            b.iter(|| {
                let mut carried = emit.clone();
                for r in &albedo {
                    carried.iter_mut().zip(r).for_each(|(c, r)| *c *= r);
                }
                combine(black_box(&carried), &w)
            })
        });
    }
    g.bench_function("hero 4λ (sample + eval 5 spectra + estimate)", |b| {
        let mut u = 0.0f64;
        b.iter(|| {
            u = (u + 0.618_033_988_749_895).fract();
            let h = HeroSample::new(WavelengthSampler::Visible, u);
            let mut carried = h.eval(&a);
            for p in patches.iter().take(4) {
                let r = h.eval(&p.reflectance);
                carried.iter_mut().zip(r).for_each(|(c, r)| *c *= r);
            }
            h.estimate(black_box(carried), [&cmf.xyz[0], &cmf.xyz[1], &cmf.xyz[2]])
        })
    });
    g.finish();
}

criterion_group!(benches, colorimetry, per_path);
criterion_main!(benches);
