//! Noise-awareness: does a difference exceed what Monte Carlo noise explains?
//!
//! * **z-scores.** Per pixel and channel, z = (t − r) / √(σ_t² + σ_r²), t the render, r the
//!   photo × s, σ_t² the variance of the render's estimate and σ_r² the photo's own (× s²),
//!   when given. A pixel whose σ² is 0 (a black background with spp > 1, or any pixel at
//!   spp = 1) has no z: it is counted and left out. If the render is the photo's scene
//!   rendered without model error, z is close to standard normal: |z| > [`Z_THRESHOLD`] in
//!   0.27 % of pixels and mean z² ≈ 1. Σ z² over n pixels is χ² with n degrees of freedom;
//!   its upper tail is the p-value that the differences are noise alone. Pixels are
//!   independent (each has its own sample stream); a pixel's channels are not (the same
//!   paths make them), so each channel gets its own summary and the image's p-value is the
//!   smallest channel's × the channel count (Bonferroni, valid whatever their correlation).
//! * **Noise floor of any metric.** [`NOISE_DRAWS`] = 19 synthetic renders of a perfect
//!   model, the reference plus Gaussian noise of the same per-pixel σ, each scored by the
//!   same metric: the metric's noise floor, their mean m and standard deviation s. The
//!   metric's excess is how many s it is worse than m (for a ratio, |v − m| / s); beyond
//!   [`EXCESS_THRESHOLD`] = 3 it is beyond noise. For a metric whose noise is near
//!   Gaussian, noise alone gets there with probability about 0.5 % (Student's t with 18
//!   degrees of freedom, since m and s are estimated from 19 draws), rather than the 5 % of
//!   a rank test against 19 draws, which would flag one metric in twenty of a report that
//!   lists hundreds. The draws are seeded, so a comparison is reproducible.

use rand::SeedableRng;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};
use statrs::distribution::{ChiSquared, ContinuousCDF};

use super::image::Image;
use crate::calibrate::synth::normal;

/// |z| beyond this counts as beyond noise in the summary.
pub const Z_THRESHOLD: f64 = 3.0;

/// P(|z| > 3) for a standard normal z: 2 (1 − Φ(3)).
pub const EXPECTED_BEYOND: f64 = 0.002_699_796_063_260_2;

/// How many perfect-model renders make a metric's noise floor.
pub const NOISE_DRAWS: usize = 19;

/// A metric more than this many standard deviations of its noise floor worse than the
/// floor's mean is beyond noise.
pub const EXCESS_THRESHOLD: f64 = 3.0;

/// A z summary whose p-value is below this is beyond noise: noise alone gets there once in
/// a thousand comparisons.
pub const P_THRESHOLD: f64 = 1e-3;

/// The seed of the first draw (draw k uses SEED + k).
const SEED: u64 = 0x5eed_c0de;

/// The total variance σ_t² + σ_r² of every value, or an error naming what is missing.
pub fn total_variance(render: &Image, reference: &Image) -> anyhow::Result<Vec<Vec<f64>>> {
    let Some(vt) = &render.variance else {
        anyhow::bail!(
            "the render has no variance for channels {}, so no z-score or noise floor can be computed (a photomatch render EXR holds the σ of R, G, B and Y in its `sigma` layer: is this one from an older photomatch? rerun the render)",
            render.channel_list()
        );
    };
    Ok(match &reference.variance {
        None => vt.clone(),
        Some(vr) => vt.iter().zip(vr).map(|(a, b)| a.iter().zip(b).map(|(x, y)| x + y).collect()).collect(),
    })
}

/// The z-score of every value, `None` where σ² = 0; one plane per channel.
pub fn z_scores(render: &Image, reference: &Image) -> anyhow::Result<Vec<Vec<Option<f64>>>> {
    let var = total_variance(render, reference)?;
    Ok((0..render.planes.len())
        .map(|c| (0..render.pixels()).map(|i| (var[c][i] > 0.0).then(|| (render.planes[c][i] - reference.planes[c][i]) / var[c][i].sqrt())).collect())
        .collect())
}

/// One channel's z-scores over a region.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ZSummary {
    /// The channel.
    pub channel: String,
    /// Pixels with a z.
    pub pixels: usize,
    /// Pixels of the region left out for σ² = 0.
    pub without_variance: usize,
    /// The fraction of `pixels` with |z| > [`Z_THRESHOLD`] ([`EXPECTED_BEYOND`] for noise).
    pub beyond_threshold: f64,
    /// The mean of z² (1 for noise).
    pub mean_z2: f64,
    /// P(χ²ₙ ≥ Σ z²), n = `pixels`: small when the differences are more than noise.
    pub p_value: f64,
}

/// The z-scores of a region: each channel's summary, and the image's p-value.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ZReport {
    /// Per channel.
    pub channels: Vec<ZSummary>,
    /// min over channels of the p-value × the channel count, at most 1.
    pub p_value: f64,
}

impl ZReport {
    /// True when the p-value is below [`P_THRESHOLD`]: the differences are more than noise.
    pub fn beyond_noise(&self) -> bool {
        self.p_value < P_THRESHOLD
    }
}

/// Summarises `z` (from [`z_scores`]) over `mask`; channel names from `names`.
pub fn summarise(z: &[Vec<Option<f64>>], names: &[String], mask: &[bool]) -> anyhow::Result<ZReport> {
    let channels: Vec<ZSummary> = z
        .iter()
        .zip(names)
        .map(|(plane, name)| {
            let values: Vec<f64> = plane.iter().zip(mask).filter(|(_, m)| **m).filter_map(|(z, _)| *z).collect();
            let n = values.len();
            let sum_z2: f64 = values.iter().map(|z| z * z).sum();
            let p_value = if n == 0 { 1.0 } else { ChiSquared::new(n as f64).map(|d| d.sf(sum_z2)).unwrap_or(1.0) };
            ZSummary {
                channel: name.clone(),
                pixels: n,
                without_variance: mask.iter().filter(|&&m| m).count() - n,
                beyond_threshold: values.iter().filter(|z| z.abs() > Z_THRESHOLD).count() as f64 / n.max(1) as f64,
                mean_z2: sum_z2 / n.max(1) as f64,
                p_value,
            }
        })
        .collect();
    anyhow::ensure!(
        channels.iter().any(|c| c.pixels > 0),
        "no pixel of the region has a variance > 0, so it has no z-score (was the render made with 1 sample per pixel?)"
    );
    let p_value = (channels.iter().map(|c| c.p_value).fold(1.0, f64::min) * channels.len() as f64).min(1.0);
    Ok(ZReport { channels, p_value })
}

/// `score` of each of [`NOISE_DRAWS`] perfect-model renders: `reference` plus Gaussian
/// noise of variance `variance` (from [`total_variance`]). Returns one vector per draw.
pub fn noise_draws<T>(reference: &Image, variance: &[Vec<f64>], mut score: impl FnMut(&Image) -> anyhow::Result<T>) -> anyhow::Result<Vec<T>> {
    (0..NOISE_DRAWS as u64)
        .map(|k| {
            let mut rng = Pcg64::seed_from_u64(SEED + k);
            let planes =
                reference.planes.iter().zip(variance).map(|(p, v)| p.iter().zip(v).map(|(x, s2)| x + s2.sqrt() * normal(&mut rng)).collect()).collect();
            score(&Image { planes, variance: None, ..reference.clone() })
        })
        .collect()
}

/// Which way a metric gets better.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Better {
    /// An error: 0 is a match.
    Lower,
    /// A similarity: 1 is a match.
    Higher,
    /// A ratio: 1 is a match, either side is worse.
    NearOne,
}

/// A metric beside its noise floor.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NoiseFloor {
    /// The mean m over the perfect-model draws.
    pub mean: f64,
    /// Their standard deviation s.
    pub std_dev: f64,
    /// How many s the metric is worse than m (negative: better than the typical draw).
    pub excess: f64,
    /// True when the excess is above [`EXCESS_THRESHOLD`]: the difference is more than noise.
    pub beyond: bool,
}

impl NoiseFloor {
    /// The floor of `value` from the draws' values of the same metric.
    pub fn new(value: f64, draws: &[f64], better: Better) -> NoiseFloor {
        let n = draws.len() as f64;
        let mean = draws.iter().sum::<f64>() / n;
        let std_dev = (draws.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let worse = match better {
            Better::Lower => value - mean,
            Better::Higher => mean - value,
            Better::NearOne => (value - mean).abs(),
        };
        // Draws that all agree (a metric blind to noise) leave any worse value beyond noise.
        let excess = if std_dev > 0.0 {
            worse / std_dev
        } else if worse > 0.0 {
            f64::INFINITY
        } else {
            0.0
        };
        NoiseFloor { mean, std_dev, excess, beyond: excess > EXCESS_THRESHOLD }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use statrs::distribution::{Binomial, DiscreteCDF};

    /// Two images of the same truth, each with its own known Gaussian noise (σ varying per
    /// pixel over a decade), compared with both variances given: z is standard normal, so
    /// the count of |z| > 3 among n = 10⁶ values is Binomial(n, 0.0027). The test accepts
    /// the count between the binomial's 0.00005 and 0.99995 quantiles, so a correct z
    /// fails it with probability < 1e-4 for any seed (the seed is fixed, so it never flaps);
    /// that is 0.27 % ± 0.021 %. Mean z² gets the same 1e-4 two-sided band from its normal
    /// approximation (var z² = 2/n, ±3.9 standard errors), and the p-value is not small.
    #[test]
    fn z_is_standard_normal_when_the_difference_is_noise() {
        let (w, h) = (1000u32, 1000u32);
        let n = (w * h) as usize;
        let mut rng = Pcg64::seed_from_u64(7);
        let truth: Vec<f64> = (0..n).map(|i| 1.0 + (i % 97) as f64).collect();
        let sigma = |i: usize| 0.01 * (1.0 + (i % 10) as f64) * truth[i];
        let noisy = |rng: &mut Pcg64, scale: f64| -> Vec<f64> { (0..n).map(|i| truth[i] + scale * sigma(i) * normal(rng)).collect() };
        let var = |scale: f64| vec![(0..n).map(|i| (scale * sigma(i)).powi(2)).collect::<Vec<f64>>()];
        let render = Image::new(w, h, vec![("Y", noisy(&mut rng, 1.0))]).unwrap().with_variance(var(1.0)).unwrap();
        let photo = Image::new(w, h, vec![("Y", noisy(&mut rng, 0.5))]).unwrap().with_variance(var(0.5)).unwrap();
        let z = z_scores(&render, &photo).unwrap();
        let report = summarise(&z, &render.names, &vec![true; n]).unwrap();
        let s = &report.channels[0];
        let binomial = Binomial::new(EXPECTED_BEYOND, n as u64).unwrap();
        let (lo, hi) = (binomial.inverse_cdf(0.00005), binomial.inverse_cdf(0.99995));
        let count = (s.beyond_threshold * n as f64).round() as u64;
        assert!((lo..=hi).contains(&count), "{count} of {n} beyond 3σ, expected {lo}..={hi}");
        assert!((s.mean_z2 - 1.0).abs() < 3.9 * (2.0 / n as f64).sqrt(), "mean z² {}", s.mean_z2);
        assert!(report.p_value > 1e-4, "p {}", report.p_value);
        assert_eq!((s.pixels, s.without_variance), (n, 0));
    }

    /// Two renders of the Cornell box (48 × 48, 64 spp, hero wavelengths) that differ only
    /// in their seed, compared on luminance with both variances, of `kind`.
    fn two_renders(kind: crate::render::sampler::SamplerKind) -> crate::compare::noise::ZSummary {
        use crate::manifest::render::SpectralSpec;
        use crate::render::sensor::LUMINANCE;
        use crate::spectrum::WavelengthSampler;
        use crate::stages::render::tests::{cornell, render_params};
        let image = |seed: u32| {
            let mut p = cornell(48, 64, SpectralSpec::Hero(WavelengthSampler::Visible));
            p.render.seed = seed;
            p.render.sampler = kind;
            let (film, _) = render_params(&p);
            Image::new(48, 48, vec![("Y", film.mean.iter().map(|m| m[LUMINANCE]).collect())]).unwrap().with_variance(vec![film.sigma.iter().map(|s| s[LUMINANCE].powi(2)).collect()]).unwrap()
        };
        let (a, b) = (image(1), image(2));
        let report = summarise(&z_scores(&a, &b).unwrap(), &a.names, &vec![true; 48 * 48]).unwrap();
        let s = report.channels[0].clone();
        // Some pixels have every sample alike, so no variance: they are counted, not used.
        assert!(s.pixels > 2000 && s.without_variance > 0, "{s:?}");
        s
    }

    /// The count of |z| > 3 among `n` pixels is at most the Binomial(n, 0.0027) 0.99995
    /// quantile, and mean z² at most 1 + 3.9 √(2/n): bounds a calibrated z exceeds with
    /// probability < 1e-4 each.
    fn within_noise(s: &crate::compare::noise::ZSummary) -> (u64, u64) {
        let n = s.pixels as u64;
        let count = (s.beyond_threshold * n as f64).round() as u64;
        let hi = Binomial::new(EXPECTED_BEYOND, n).unwrap().inverse_cdf(0.99995);
        assert!(count <= hi, "{count} of {n} beyond 3σ (at most {hi} for noise)");
        assert!(s.mean_z2 < 1.0 + 3.9 * (2.0 / n as f64).sqrt(), "{s:?}");
        (count, n)
    }

    /// Plain Monte Carlo (independent samples): the sample variance estimates each pixel
    /// mean's error without bias, so the z map is calibrated, as issue 13 asks: |z| > 3 in
    /// about 0.27 % of pixels and mean z² ≈ 1. Measured: mean z² = 1.034 (the t-distribution's
    /// 63/61 = 1.033), |z| > 3 at 6 of 2256 pixels (0.27 %).
    /// Asserted both ways: at most the noise bounds above, and at least their lower
    /// counterparts (mean z² > 1 − 3.9 √(2/n) allowing for the t-distribution of z with
    /// 63 degrees of freedom per render, whose mean square is 63/61 > 1, so the lower bound
    /// is looser than needed). The renders are bit-reproducible, so the test cannot flap.
    #[test]
    fn independent_renders_of_one_scene_have_a_calibrated_z_map() {
        let s = two_renders(crate::render::sampler::SamplerKind::Independent);
        let (count, n) = within_noise(&s);
        assert!(s.mean_z2 > 1.0 - 3.9 * (2.0 / n as f64).sqrt(), "{s:?}");
        assert!(count >= 1, "{count} of {n}: a calibrated z map has some pixels beyond 3");
    }

    /// The same with the renderer's Owen-scrambled Sobol points, which make a pixel mean's
    /// error smaller than the i.i.d. sample variance / spp it writes, so z is conservative
    /// here: mean z² = 0.61, |z| > 3 at 1 of 2256 pixels (0.04 %; 16 spp gives 0.63–0.65
    /// and the same count). Asserted: the z map never calls this noise a model error (the
    /// noise bounds), and is not uselessly conservative (mean z² > 0.4).
    #[test]
    fn two_renders_of_one_scene_differ_by_noise_alone() {
        let s = two_renders(crate::render::sampler::SamplerKind::Sobol);
        within_noise(&s);
        assert!(s.mean_z2 > 0.4, "{s:?}");
    }

    /// The same images, but the render 1 % too bright: the z-scores see it (the fraction
    /// beyond 3 and mean z² rise, p collapses) although 1 % is within a single pixel's noise.
    #[test]
    fn a_one_percent_model_error_is_beyond_noise() {
        let (w, h) = (200u32, 200u32);
        let n = (w * h) as usize;
        let mut rng = Pcg64::seed_from_u64(8);
        let truth = vec![1.0; n];
        let render: Vec<f64> = truth.iter().map(|t| 1.01 * t + 0.02 * normal(&mut rng)).collect();
        let render = Image::new(w, h, vec![("Y", render)]).unwrap().with_variance(vec![vec![0.02f64.powi(2); n]]).unwrap();
        let photo = Image::new(w, h, vec![("Y", truth)]).unwrap();
        let report = summarise(&z_scores(&render, &photo).unwrap(), &render.names, &vec![true; n]).unwrap();
        let s = &report.channels[0];
        // z ~ N(0.5, 1): P(|z| > 3) = 0.0062 + 0.0002, mean z² = 1.25.
        assert!(s.beyond_threshold > 0.004 && (s.mean_z2 - 1.25).abs() < 0.05, "{s:?}");
        assert!(report.p_value < 1e-100);
    }

    #[test]
    fn missing_or_zero_variance_is_reported_not_hidden() {
        let img = Image::new(3, 1, vec![("R", vec![1.0, 2.0, 3.0]), ("G", vec![1.0; 3])]).unwrap();
        let e = z_scores(&img, &img).unwrap_err().to_string();
        assert!(e.contains("the render has no variance for channels R, G"), "{e}");
        let render = img.clone().with_variance(vec![vec![0.0, 1.0, 1.0], vec![0.0; 3]]).unwrap();
        let z = z_scores(&render, &img).unwrap();
        assert_eq!(z[0], vec![None, Some(0.0), Some(0.0)]);
        let report = summarise(&z, &render.names, &[true; 3]).unwrap();
        assert_eq!((report.channels[0].pixels, report.channels[0].without_variance), (2, 1));
        assert_eq!((report.channels[1].pixels, report.channels[1].without_variance, report.channels[1].p_value), (0, 3, 1.0));
        let none = img.with_variance(vec![vec![0.0; 3]; 2]).unwrap();
        assert!(summarise(&z_scores(&none, &none).unwrap(), &none.names, &[true; 3]).is_err());
    }

    /// The draws are reproducible and have the variance asked for; the floor measures
    /// the excess in the metric's own direction.
    #[test]
    fn noise_draws_and_the_floor() {
        let reference = Image::new(100, 100, vec![("Y", vec![5.0; 10_000])]).unwrap();
        let var = vec![vec![4.0; 10_000]];
        let sd = |img: &Image| -> anyhow::Result<f64> { Ok((img.planes[0].iter().map(|v| (v - 5.0).powi(2)).sum::<f64>() / 10_000.0).sqrt()) };
        let a = noise_draws(&reference, &var, sd).unwrap();
        assert_eq!(a, noise_draws(&reference, &var, sd).unwrap());
        assert_eq!(a.len(), NOISE_DRAWS);
        // Each sd estimate from 10⁴ values has a standard error of 2/√(2·10⁴) = 0.014.
        assert!(a.iter().all(|s| (s - 2.0).abs() < 0.1), "{a:?}");
        let draws = [1.0, 2.0, 3.0];
        let f = NoiseFloor::new(6.0, &draws, Better::Lower);
        assert_eq!((f.mean, f.std_dev, f.excess, f.beyond), (2.0, 1.0, 4.0, true));
        assert_eq!(NoiseFloor::new(6.0, &draws, Better::Higher).excess, -4.0);
        assert!(!NoiseFloor::new(4.5, &draws, Better::Lower).beyond);
        let ratio = NoiseFloor::new(-2.0, &draws, Better::NearOne);
        assert!(ratio.excess == 4.0 && ratio.beyond);
        assert!(NoiseFloor::new(1.5, &[1.0, 1.0], Better::Lower).beyond && !NoiseFloor::new(1.0, &[1.0, 1.0], Better::Lower).beyond);
    }
}
