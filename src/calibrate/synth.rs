//! Synthetic photographs of a chart through a known camera (physics notes §1.6):
//!
//! ```text
//! x_c = t ∫ E(λ) R_p(λ) r_c(λ) dλ          (signal, 1 = clipping)
//! x̃_c = x_c + n,  n ~ N(0, a x_c + b²)      (Poisson–Gaussian sensor noise, in the
//!                                            normal approximation of Foi et al. 2008)
//! v_c = f(clamp(x̃_c, 0, 1))                 (response curve), quantised when written.
//! ```
//!
//! The integral is exact for the piecewise-linear tables ([`integrate_product`]).

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use super::chart::{COLUMNS, ChartLocation, ROWS};
use super::photo::Photo;
use super::response::ResponseCurve;
use crate::spectrum::integrate::integrate_product;
use crate::spectrum::{Sensitivities, Spectrum};

/// The sensor between light and code values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sensor {
    /// Shot noise: standard deviation at full scale, so σ²(x) = shot² · x (0.005 = 0.5%).
    pub shot_noise: f64,
    /// Read noise: standard deviation in units of the clipping signal.
    pub read_noise: f64,
    /// The response curve from signal to code value.
    pub response: ResponseCurve,
    /// Seed of the noise.
    pub seed: u64,
}

/// How the chart sits in the image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Layout {
    /// Image width (pixels).
    pub width: usize,
    /// Image height (pixels).
    pub height: usize,
    /// The patch grid's outer corners (pixels), in the order of [`super::chart`].
    pub corners: [[f64; 2]; 4],
}

/// Fraction of a patch cell covered by the patch; the rest is the chart's black frame.
const PATCH_FRACTION: f64 = 0.84;
/// Reflectance of the frame between patches and of the background (flat).
const FRAME_REFLECTANCE: f64 = 0.03;
/// Reflectance of the background around the chart (flat grey).
const BACKGROUND_REFLECTANCE: f64 = 0.18;

/// Linear signal of each reflectance under `lamp` through `camera` at exposure `t`:
/// x_c = t ∫ E R r_c dλ, over the camera's tabulated range.
pub fn signals(camera: &Sensitivities, lamp: &Spectrum, reflectances: &[Spectrum], t: f64) -> Vec<[f64; 3]> {
    reflectances
        .iter()
        .map(|r| {
            std::array::from_fn(|c| {
                let s = &camera.channels[c];
                let (lo, hi) = s.range();
                t * integrate_product(&[lamp, r, s], lo, hi)
            })
        })
        .collect()
}

/// Linear signal of a spectrally flat reflectance `rho` (frame, background).
fn flat_signal(camera: &Sensitivities, lamp: &Spectrum, rho: f64, t: f64) -> [f64; 3] {
    std::array::from_fn(|c| {
        let s = &camera.channels[c];
        let (lo, hi) = s.range();
        rho * t * integrate_product(&[lamp, s], lo, hi)
    })
}

/// The exposure at which the largest signal among `reflectances` is `level` of clipping.
pub fn exposure_for(camera: &Sensitivities, lamp: &Spectrum, reflectances: &[Spectrum], level: f64) -> anyhow::Result<f64> {
    let top = signals(camera, lamp, reflectances, 1.0).iter().flatten().copied().fold(0.0, f64::max);
    anyhow::ensure!(top > 0.0, "the camera sees nothing of this lamp: their spectra do not overlap");
    Ok(level / top)
}

/// One standard normal deviate (Box–Muller).
pub fn normal(rng: &mut Pcg64) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Adds Poisson–Gaussian noise to signal `x` and clamps to the sensor's range.
pub fn noisy(sensor: &Sensor, x: f64, rng: &mut Pcg64) -> f64 {
    let sigma = (sensor.shot_noise.powi(2) * x.max(0.0) + sensor.read_noise.powi(2)).sqrt();
    (x + sigma * normal(rng)).clamp(0.0, 1.0)
}

/// Renders the chart: each pixel (one sample at its centre) gets the signal of the patch,
/// frame or background it sees, then noise and the response curve. Returns code values.
pub fn photograph(camera: &Sensitivities, lamp: &Spectrum, reflectances: &[Spectrum], t: f64, layout: &Layout, sensor: &Sensor) -> anyhow::Result<Photo> {
    photograph_lit(camera, lamp, reflectances, t, layout, sensor, 0.0)
}

/// As [`photograph`], with the light falling linearly across the chart's width:
/// E(u) = 1 + `gradient` (½ − u) in chart coordinates, on the chart and its surround alike,
/// so 0.1 is 10 % brighter at the left edge than at the right (a lamp to one side).
pub fn photograph_lit(
    camera: &Sensitivities,
    lamp: &Spectrum,
    reflectances: &[Spectrum],
    t: f64,
    layout: &Layout,
    sensor: &Sensor,
    gradient: f64,
) -> anyhow::Result<Photo> {
    anyhow::ensure!(reflectances.len() == COLUMNS * ROWS, "a chart photograph needs {} patch reflectances, got {}", COLUMNS * ROWS, reflectances.len());
    anyhow::ensure!(t > 0.0 && t.is_finite(), "exposure must be positive, got {t}");
    anyhow::ensure!(sensor.shot_noise >= 0.0 && sensor.read_noise >= 0.0, "noise levels must be ≥ 0");
    sensor.response.validate()?;
    let location = ChartLocation::new(layout.corners, layout.width, layout.height)?;
    let patches = signals(camera, lamp, reflectances, t);
    let frame = flat_signal(camera, lamp, FRAME_REFLECTANCE, t);
    let background = flat_signal(camera, lamp, BACKGROUND_REFLECTANCE, t);
    let mut rng = Pcg64::seed_from_u64(sensor.seed);
    let mut photo = Photo::new(layout.width, layout.height, 16);
    let margin = 0.5 * (1.0 - PATCH_FRACTION);
    for y in 0..layout.height {
        for x in 0..layout.width {
            let [u, v] = location.homography().to_chart(x as f64 + 0.5, y as f64 + 0.5);
            let (cu, cv) = (u * COLUMNS as f64, v * ROWS as f64);
            let signal = if !(0.0..COLUMNS as f64).contains(&cu) || !(0.0..ROWS as f64).contains(&cv) {
                background
            } else if (cu.fract() - 0.5).abs() <= 0.5 - margin && (cv.fract() - 0.5).abs() <= 0.5 - margin {
                patches[cv as usize * COLUMNS + cu as usize]
            } else {
                frame
            };
            let light = (1.0 + gradient * (0.5 - u)).max(0.0);
            photo.pixels[y * layout.width + x] = std::array::from_fn(|c| sensor.response.from_linear(noisy(sensor, light * signal[c], &mut rng)) as f32);
        }
    }
    Ok(photo)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::chart;
    use crate::calibrate::testdata;
    use crate::spectrum::{ChartSet, cie};

    fn setup() -> (Sensitivities, Spectrum, Vec<Spectrum>) {
        let cam = testdata::camera("rawtoaces_nikon_d5100.csv");
        let lamp = cie::illuminant("A").unwrap();
        let refl = ChartSet::Ohta.patches().iter().map(|p| p.reflectance.clone()).collect();
        (cam, lamp, refl)
    }

    #[test]
    fn exposure_puts_the_brightest_patch_at_the_level() {
        let (cam, lamp, refl) = setup();
        let t = exposure_for(&cam, &lamp, &refl, 0.8).unwrap();
        let top = signals(&cam, &lamp, &refl, t).iter().flatten().copied().fold(0.0, f64::max);
        assert!((top - 0.8).abs() < 1e-12);
        // The white patch (19) is the brightest; the black patch (24) about 3% of it.
        let s = signals(&cam, &lamp, &refl, t);
        assert!((s[18][1] / s[23][1] - 29.0).abs() < 6.0, "{}", s[18][1] / s[23][1]);
    }

    #[test]
    fn noise_has_the_poisson_gaussian_variance() {
        // Sample variance of 20000 draws at x = 0.25 against shot²·x + read², within 5%
        // (the standard error of a variance estimate from n = 20000 is √(2/n) = 1%: five σ).
        let sensor = Sensor { shot_noise: 0.02, read_noise: 0.004, response: ResponseCurve::Srgb, seed: 7 };
        let mut rng = Pcg64::seed_from_u64(1);
        let v: Vec<f64> = (0..20000).map(|_| noisy(&sensor, 0.25, &mut rng)).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
        let want = 0.02f64.powi(2) * 0.25 + 0.004f64.powi(2);
        assert!((var / want - 1.0).abs() < 0.05, "variance {var} vs {want}");
        assert!((mean - 0.25).abs() < 5.0 * (want / v.len() as f64).sqrt());
    }

    #[test]
    fn sampling_the_photograph_gives_back_the_patch_signals() {
        let (cam, lamp, refl) = setup();
        let t = exposure_for(&cam, &lamp, &refl, 0.85).unwrap();
        let layout = Layout { width: 240, height: 170, corners: [[15.0, 20.0], [225.0, 12.0], [230.0, 160.0], [10.0, 150.0]] };
        let sensor = Sensor { shot_noise: 0.0, read_noise: 0.0, response: ResponseCurve::Gamma { gamma: 2.2 }, seed: 1 };
        let photo = photograph(&cam, &lamp, &refl, t, &layout, &sensor).unwrap();
        let loc = chart::ChartLocation::new(layout.corners, 240, 170).unwrap();
        let px = loc.pixels(&photo, |v, _| sensor.response.to_linear(v as f64)).unwrap();
        let truth = signals(&cam, &lamp, &refl, t);
        for (p, pixels) in px.iter().enumerate() {
            let s = chart::summarise(pixels, 1.0);
            for (c, (mean, truth)) in s.mean.iter().zip(&truth[p]).enumerate() {
                assert!((mean - truth).abs() < 1e-5, "patch {p} channel {c}: {mean} vs {truth}");
            }
        }
    }
}
