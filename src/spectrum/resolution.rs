//! The colour error of the N-bin representation against exact integration (physics notes
//! §7.1): what `photomatch color --bins N` prints and what the `spectral_resolution` stage
//! tabulates.
//!
//! Exact: XYZ_p = k ∫ S R_p x̄ dλ with k = 100/∫ S ȳ dλ, on the union grid. Binned: each bin
//! carries the exact averages S̄_i and R̄_p,i, and XYZ_p^N = k Σ_i S̄_i R̄_p,i ∫_bin_i x̄ dλ,
//! which is what a renderer carrying N box values per path computes. Both are converted to
//! L*a*b* against the exact white ("abs" in the notes) and compared with ΔE00.
//!
//! Hero wavelengths (§7.3) have no bias but noise: [`hero_error`] gives the RMS ΔE00 of a
//! pixel rendered with `spp` hero samples, over repeated trials.

use serde::{Deserialize, Serialize};

use rand::Rng;

use super::bins::{combine, BoxBins};
use super::hero::{HeroSample, WavelengthSampler};
use super::cie::Observer;
use super::lab::Lab;
use super::xyz::{reflective_k, reflective_xyz, white_point, ColorError};
use super::{Spectrum, Xyz};

/// The binned XYZ of a reflectance (relative, with the exact k of the illuminant).
pub struct BinnedColorimetry {
    bins: BoxBins,
    k: f64,
    illuminant_avg: Vec<f64>,
    cmf_weights: Vec<[f64; 3]>,
}

impl BinnedColorimetry {
    /// Prepares the illuminant's bin averages and the observer's bin weights.
    pub fn new(bins: BoxBins, illuminant: &Spectrum, observer: Observer) -> Result<Self, ColorError> {
        let cmf = observer.cmf();
        Ok(BinnedColorimetry {
            bins,
            k: reflective_k(illuminant, observer)?,
            illuminant_avg: bins.averages(illuminant),
            cmf_weights: bins.weights([&cmf.xyz[0], &cmf.xyz[1], &cmf.xyz[2]]),
        })
    }

    /// XYZ^N = k Σ_i S̄_i R̄_i ∫_bin_i (x̄, ȳ, z̄).
    pub fn xyz(&self, reflectance: &Spectrum) -> Xyz {
        let radiance: Vec<f64> = self.bins.averages(reflectance).iter().zip(&self.illuminant_avg).map(|(r, s)| r * s).collect();
        Xyz::from_array(combine(&radiance, &self.cmf_weights)) * self.k
    }
}

/// ΔE00 of the N-bin representation, per sample and summarised.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BinnedError {
    /// ΔE00 of each sample (Lab against the exact white).
    pub per_sample: Vec<f64>,
    /// Mean over samples.
    pub mean: f64,
    /// Maximum over samples.
    pub max: f64,
    /// Index of the sample with the maximum.
    pub worst: usize,
    /// ΔE00 of the binned perfect white against the exact white.
    pub white: f64,
}

/// Exact L*a*b* of each reflectance under `illuminant` (against the exact white).
pub fn exact_lab(reflectances: &[&Spectrum], illuminant: &Spectrum, observer: Observer) -> Result<Vec<Lab>, ColorError> {
    let white = white_point(illuminant, observer)?;
    reflectances.iter().map(|r| Ok(Lab::from_xyz(reflective_xyz(r, illuminant, observer)?, white))).collect()
}

/// The N-bin representation's ΔE00 for each reflectance under `illuminant`.
pub fn binned_error(reflectances: &[&Spectrum], illuminant: &Spectrum, observer: Observer, bins: BoxBins) -> Result<BinnedError, ColorError> {
    let white = white_point(illuminant, observer)?;
    let exact = exact_lab(reflectances, illuminant, observer)?;
    let binned = BinnedColorimetry::new(bins, illuminant, observer)?;
    let per_sample: Vec<f64> = reflectances.iter().zip(&exact).map(|(r, e)| e.delta_e2000(Lab::from_xyz(binned.xyz(r), white))).collect();
    let (worst, max) = per_sample.iter().copied().enumerate().fold((0, 0.0), |acc, (i, d)| if d > acc.1 { (i, d) } else { acc });
    let mean = per_sample.iter().sum::<f64>() / per_sample.len().max(1) as f64;
    let one = Spectrum::new(vec![1.0, 2.0], vec![1.0, 1.0], super::Outside::Hold).expect("a constant is a valid spectrum");
    let white_err = Lab::from_xyz(white, white).delta_e2000(Lab::from_xyz(binned.xyz(&one), white));
    Ok(BinnedError { per_sample, mean, max, worst, white: white_err })
}

/// The error of hero-wavelength Monte Carlo with `spp` paths per pixel (physics notes §7.3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeroError {
    /// √(mean ΔE00²) over samples × trials: the per-pixel colour noise.
    pub rms: f64,
    /// Wavelengths that could not be evaluated (pdf 0 or a non-finite term); they count as 0.
    pub dropped: usize,
}

/// Renders each reflectance `trials` times with `spp` hero samples (4 wavelengths each, drawn
/// with `sampler` from `rng`) and compares the estimate k (1/spp) Σ ⟨∫ S R x̄⟩ to the exact XYZ.
pub fn hero_error(
    reflectances: &[&Spectrum],
    illuminant: &Spectrum,
    observer: Observer,
    sampler: WavelengthSampler,
    spp: usize,
    trials: usize,
    rng: &mut impl Rng,
) -> Result<HeroError, ColorError> {
    let white = white_point(illuminant, observer)?;
    let k = reflective_k(illuminant, observer)?;
    let exact = exact_lab(reflectances, illuminant, observer)?;
    let cmf = observer.cmf();
    let (mut sum_sq, mut count, mut dropped) = (0.0, 0usize, 0usize);
    for (r, e) in reflectances.iter().zip(&exact) {
        for _ in 0..trials {
            let mut xyz = [0.0; 3];
            for _ in 0..spp {
                let h = HeroSample::new(sampler, rng.random::<f64>());
                let radiance = std::array::from_fn(|j| illuminant.eval(h.lambda[j]) * r.eval(h.lambda[j]));
                let (est, d) = h.estimate(radiance, [&cmf.xyz[0], &cmf.xyz[1], &cmf.xyz[2]]);
                dropped += d;
                xyz.iter_mut().zip(est).for_each(|(x, v)| *x += v);
            }
            let xyz = Xyz::from_array(xyz) * (k / spp.max(1) as f64);
            sum_sq += e.delta_e2000(Lab::from_xyz(xyz, white)).powi(2);
            count += 1;
        }
    }
    Ok(HeroError { rms: (sum_sq / count.max(1) as f64).sqrt(), dropped })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::blackbody::cie_a_spectrum;
    use crate::spectrum::cie::ChartSet;

    fn chart() -> Vec<&'static Spectrum> {
        ChartSet::Ohta.patches().iter().map(|p| &p.reflectance).collect()
    }

    #[test]
    fn nine_boxes_under_a_reproduce_the_notes_within_10_percent() {
        // Notes §7.2, ColorChecker N Ohta under A (closed form), CIE 1931 2°, 380–780 nm:
        // mean 1.23, max 2.71 ΔE00 (abs); 400–700: 0.82 / 1.76; 16 boxes 0.42 / 1.00.
        let a = cie_a_spectrum();
        for (lo, hi, n, mean, max) in [(380.0, 780.0, 9, 1.23, 2.71), (400.0, 700.0, 9, 0.82, 1.76), (380.0, 780.0, 16, 0.42, 1.00)] {
            let e = binned_error(&chart(), &a, Observer::Cie1931TwoDegree, BoxBins::new(lo, hi, n).unwrap()).unwrap();
            assert!((e.mean / mean - 1.0).abs() < 0.1 && (e.max / max - 1.0).abs() < 0.1, "{n} over {lo}-{hi}: {} / {}", e.mean, e.max);
        }
    }

    #[test]
    fn hero_noise_falls_like_one_over_root_spp() {
        // Notes §7.3 (4 hero λ, visible pdf): RMS ΔE00 10.7 at 1 spp, 2.9 at 16, 0.8 at 256.
        // 20 trials per patch here, so each figure is an average over 480 pixels.
        use rand::SeedableRng;
        let a = cie_a_spectrum();
        let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
        let rms: Vec<f64> = [1, 16, 256]
            .iter()
            .map(|&spp| {
                let e = hero_error(&chart(), &a, Observer::Cie1931TwoDegree, WavelengthSampler::Visible, spp, 20, &mut rng).unwrap();
                assert_eq!(e.dropped, 0);
                e.rms
            })
            .collect();
        for (got, notes) in rms.iter().zip([10.7, 2.9, 0.8]) {
            assert!((got / notes - 1.0).abs() < 0.35, "{rms:?}");
        }
    }

    #[test]
    fn error_falls_with_bin_count() {
        let a = cie_a_spectrum();
        let errs: Vec<f64> = [3, 9, 32, 81].iter().map(|&n| binned_error(&chart(), &a, Observer::Cie1931TwoDegree, BoxBins::new(380.0, 780.0, n).unwrap()).unwrap().mean).collect();
        assert!(errs.windows(2).all(|w| w[1] < w[0]), "{errs:?}");
        assert!(errs[3] < 0.05, "{errs:?}");
    }
}
