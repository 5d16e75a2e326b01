//! How well a calibration recovers a known camera (physics notes §5.3 protocol): patch
//! values of the chart through the true camera, exact spectral integration, Gaussian noise
//! with σ a fraction of the largest value, the fit on the calibration grid, then
//!
//! * the curves' relative RMSE per channel, ‖k ŝ − s‖/‖s‖ on the grid with the per-channel
//!   scale k that minimises it (exposure is unknown in a real capture);
//! * the prediction error of the recovered camera on the chart under D65: the mean over
//!   patches of ‖k ρ̂ − ρ‖/‖ρ‖ with one overall least-squares k, and the mean RGB angle;
//! * the colour error: each camera (true and recovered) gets its least-squares 3 × 3
//!   camera-to-XYZ matrix on the chart under D65 (CIE 1931 2°), and the mean CIEDE2000
//!   between the two cameras' colour-corrected patches is what calibrating cost.
//!
//! [`run_photographed`] makes the trial honest about the capture (issue 14, item 3): the
//! chart photographed the way the `photograph` stage does it ([`photographs`]: perspective,
//! Poisson–Gaussian noise per pixel, the sRGB curve, 8-bit codes), then the whole
//! calibration on those images, patch location and trimmed means included. The images stay
//! in memory (what writing and reading the PNGs would give), so a study of fifty cameras
//! writes no files.
//!
//! **The solve grid must cover the signal.** A photograph integrates over every wavelength
//! the camera, the lamp and the chart share, not over the solve grid: a camera whose curves
//! reach beyond the grid puts light into the patch values that no curve on the grid can
//! explain, and the fit bends the in-grid curve to account for it. The synthetic
//! machine-vision camera takes 29/33/45 % (R/G/B) of its white-patch signal under A from
//! above 720 nm; fitted on 400–720 nm even to exact, noise-free patch values its curves are
//! 77/71/67 % off at the best τ, fitted on 380–780 nm (where the tables of A, D65 and the
//! cameras end) 1.0/0.4/1.0 %. So the curve error is measured over an evaluation range
//! (`curve_range` of [`errors`]) that may be narrower than the grid fitted on.

use rand::SeedableRng;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use super::basis::{Basis, BasisKind};
use super::calibration::{PhotoInput, ResponseMode, Settings, calibrate_images};
use super::grid::Grid;
use super::photo::Photo;
use super::response::ResponseCurve;
use super::sensitivity_fit::{self, Observation, SensitivityFit, Smoothness};
use super::synth::{self, Layout, Sensor};
use crate::spectrum::{Sensitivities, Spectrum};

/// One trial's inputs.
#[derive(Clone, Debug)]
pub struct Trial<'a> {
    /// The camera to recover.
    pub truth: &'a Sensitivities,
    /// The lamps of the photographs (one photo each).
    pub lamps: &'a [Spectrum],
    /// The chart.
    pub reflectances: &'a [Spectrum],
    /// Noise σ as a fraction of the largest patch value of each photograph.
    pub noise: f64,
    /// Seed of the noise.
    pub seed: u64,
}

/// A trial's errors.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Errors {
    /// Curve relative RMSE per channel (after a per-channel scale).
    pub curve_rel_rmse: [f64; 3],
    /// Mean relative RGB error on the chart under the evaluation lamp.
    pub prediction_rel: f64,
    /// Mean RGB angle (degrees) on the chart under the evaluation lamp.
    pub prediction_angle_deg: f64,
    /// Mean ΔE00 between the recovered and the true camera after each one's fitted
    /// camera-to-XYZ matrix, on the chart under the evaluation lamp.
    pub delta_e00: f64,
    /// Per channel, the fraction of wavelengths at which the true curve, scaled onto the fit
    /// ([`scaled_onto`]), lies inside the fit's 95 % band ([`super::band`]).
    pub band_coverage: [f64; 3],
    /// Whether the residuals exceed what the noise explains ([`super::misfit`]); `None`
    /// when the noise is not known (noise-free trials).
    pub outside: Option<bool>,
    /// With a fitted response curve, its relative error over codes [`RESPONSE_CODES`]
    /// against the photographs' true one (mean over the channels); `None` when given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub response_rel: Option<f64>,
}

/// The codes over which a fitted response is scored (issue 14, item 5): the darkest and
/// brightest 5 % are left out, where 8-bit codes carry little signal or clip.
pub const RESPONSE_CODES: [f64; 2] = [0.05, 0.95];

/// Simulates the photographs, fits, and measures the errors against `truth` under `eval`.
pub fn run(trial: &Trial, grid: &Grid, basis: &Basis, smoothness: &Smoothness, eval: &Spectrum) -> anyhow::Result<Errors> {
    use rand::Rng as _;
    let mut rng = Pcg64::seed_from_u64(trial.seed);
    let chart: Vec<Vec<f64>> = trial.reflectances.iter().map(|r| grid.sample(r)).collect();
    let observations: Vec<Observation> = trial
        .lamps
        .iter()
        .map(|lamp| {
            let clean = synth::signals(trial.truth, lamp, trial.reflectances, 1.0);
            let top = clean.iter().flatten().copied().fold(0.0, f64::max);
            let rgb = clean
                .iter()
                .map(|v| {
                    v.map(|x| {
                        // Box–Muller from two uniforms.
                        let (u1, u2): (f64, f64) = (1.0 - rng.random::<f64>(), rng.random());
                        x + trial.noise * top * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
                    })
                })
                .collect();
            Observation {
                lamp: grid.sample(lamp),
                exposure: 1.0,
                valid: vec![[true; 3]; clean.len()],
                noise: Some(vec![[trial.noise * top; 3]; clean.len()]),
                rgb,
            }
        })
        .collect();
    let fit = sensitivity_fit::fit(grid, &chart, &observations, basis, smoothness)?;
    errors(trial.truth, &fit, grid, trial.reflectances, eval, grid.range())
}

/// The errors of a fit on `grid` against `truth` under `eval`; the curve error and the
/// band's coverage over the grid's samples in `curve_range` (nm, inclusive; see the module
/// header), the prediction over the whole grid.
pub fn errors(truth: &Sensitivities, fit: &SensitivityFit, grid: &Grid, reflectances: &[Spectrum], eval: &Spectrum, curve_range: (f64, f64)) -> anyhow::Result<Errors> {
    let inside: Vec<usize> = (0..grid.len()).filter(|&i| (curve_range.0 - 1e-9..=curve_range.1 + 1e-9).contains(&grid.wavelengths()[i])).collect();
    anyhow::ensure!(!inside.is_empty(), "no wavelength of the {}–{} nm solve grid lies in the curve range {}–{} nm", grid.range().0, grid.range().1, curve_range.0, curve_range.1);
    let pick = |v: &[f64]| inside.iter().map(|&i| v[i]).collect::<Vec<f64>>();
    let curve_rel_rmse = std::array::from_fn(|c| scaled_rel_error(&pick(&fit.channels[c].curve), &pick(&grid.sample(&truth.channels[c]))));
    let band_coverage = std::array::from_fn(|c| {
        let ch = &fit.channels[c];
        let band = super::band::Band { lower: pick(&ch.band.lower), upper: pick(&ch.band.upper) };
        band.coverage(&scaled_onto(&pick(&grid.sample(&truth.channels[c])), &pick(&ch.curve)))
    });
    let outside = super::misfit::test(fit).map(|m| m.outside);
    let curve = |c: usize| grid.to_spectrum(fit.channels[c].curve.clone());
    let recovered = Sensitivities { channels: [curve(0)?, curve(1)?, curve(2)?] };
    let want = synth::signals(truth, eval, reflectances, 1.0);
    let got = synth::signals(&recovered, eval, reflectances, 1.0);
    let (prediction_rel, prediction_angle_deg) = prediction_errors(&want, &got);
    let delta_e00 = colour_error(&want, &got, reflectances, eval)?;
    Ok(Errors { curve_rel_rmse, prediction_rel, prediction_angle_deg, delta_e00, band_coverage, outside, response_rel: None })
}

/// Image size of the photographed trials: the `photograph` stage's default.
pub const PHOTO_SIZE: [usize; 2] = [480, 330];
/// Brightest patch at this fraction of clipping (the `photograph` stage's default).
pub const WHITE_LEVEL: f64 = 0.85;

/// The photographs of a trial the way the `photograph` stage makes them, kept in memory:
/// one per lamp, the chart slightly in perspective on [`PHOTO_SIZE`], the brightest patch
/// at [`WHITE_LEVEL`], shot noise `trial.noise` at full scale and read noise a tenth of it,
/// the sRGB curve, 8-bit codes. Returns what a photographer knows and the images.
pub fn photographs(trial: &Trial) -> anyhow::Result<(Vec<PhotoInput>, Vec<Photo>)> {
    photographs_through(trial, &ResponseCurve::Srgb)
}

/// As [`photographs`], through the camera's `response` curve instead of sRGB.
pub fn photographs_through(trial: &Trial, response: &ResponseCurve) -> anyhow::Result<(Vec<PhotoInput>, Vec<Photo>)> {
    bracketed(trial, response, &[0.0])
}

/// As [`photographs_through`], each lamp photographed once at every exposure of `stops`
/// (in EV relative to the one that puts the brightest patch at [`WHITE_LEVEL`]): a bracket,
/// whose darker frames bring the dark patches' codes down where one frame has no patch.
pub fn bracketed(trial: &Trial, response: &ResponseCurve, stops: &[f64]) -> anyhow::Result<(Vec<PhotoInput>, Vec<Photo>)> {
    let [width, height] = PHOTO_SIZE;
    let layout = Layout { width, height, corners: crate::stages::photograph::default_corners(width, height) };
    let mut inputs = Vec::new();
    let mut images = Vec::new();
    for (k, stop) in stops.iter().enumerate() {
        for (l, lamp) in trial.lamps.iter().enumerate() {
            let t = synth::exposure_for(trial.truth, lamp, trial.reflectances, WHITE_LEVEL)? * stop.exp2();
            let seed = trial.seed * 64 + (k * trial.lamps.len() + l) as u64;
            let sensor = Sensor { shot_noise: trial.noise, read_noise: 0.1 * trial.noise, response: response.clone(), seed };
            let mut photo = synth::photograph(trial.truth, lamp, trial.reflectances, t, &layout, &sensor)?;
            // What `Photo::write` with `Format::Png8` and reading back give.
            for v in photo.pixels.iter_mut().flatten() {
                *v = (v.clamp(0.0, 1.0) * 255.0).round() / 255.0;
            }
            photo.bits = 8;
            let path = format!("photo {} (lamp {}, {stop:+} EV)", inputs.len() + 1, l + 1).into();
            inputs.push(PhotoInput { path, lamp: lamp.clone(), exposure: t, corners: layout.corners, mosaic: None, flat_field: None });
            images.push(photo);
        }
    }
    Ok((inputs, images))
}

/// One trial through photographs at each exposure of `bracket_ev` ([`bracketed`], sRGB) and
/// the whole calibration with each of `settings` (whose chart must be the trial's) on the
/// same photographs, against the truth under `eval` (and the sRGB curve, when the settings
/// fit the response), curves compared over `curve_range` ([`errors`]).
pub fn run_photographed(trial: &Trial, bracket_ev: &[f64], settings: &[Settings], eval: &Spectrum, curve_range: (f64, f64)) -> anyhow::Result<Vec<Errors>> {
    let (inputs, images) = bracketed(trial, &ResponseCurve::Srgb, bracket_ev)?;
    settings
        .iter()
        .map(|s| {
            let cal = calibrate_images(&inputs, images.clone(), s)?;
            // The mean over the channels: a per-channel mode fits three curves.
            let response_rel = (!matches!(s.response, ResponseMode::Given(_))).then(|| cal.response.iter().map(|r| r.relative_difference_over(&ResponseCurve::Srgb, RESPONSE_CODES[0], RESPONSE_CODES[1])).sum::<f64>() / 3.0);
            Ok(Errors { response_rel, ..errors(trial.truth, &cal.fit, &s.grid, trial.reflectances, eval, curve_range)? })
        })
        .collect()
}

/// Mean ΔE00 between two cameras' colour-corrected values of `reflectances` under `lamp`:
/// each camera's RGB goes through its own least-squares 3 × 3 matrix onto the true XYZ.
pub fn colour_error(a: &[[f64; 3]], b: &[[f64; 3]], reflectances: &[Spectrum], lamp: &Spectrum) -> anyhow::Result<f64> {
    use super::colour_matrix::{OBSERVER, apply, least_squares};
    use crate::spectrum::{lab::Lab, xyz};
    let white = xyz::white_point(lamp, OBSERVER)?;
    let targets: Vec<[f64; 3]> = reflectances.iter().map(|r| xyz::reflective_xyz(r, lamp, OBSERVER).map(|x| x.to_array())).collect::<Result<_, _>>()?;
    let corrected = |rgb: &[[f64; 3]]| -> anyhow::Result<Vec<Lab>> {
        let m = least_squares(rgb, &targets)?;
        Ok(rgb.iter().map(|c| Lab::from_xyz(xyz::Xyz::from_array(apply(&m, *c)), white)).collect())
    };
    let (la, lb) = (corrected(a)?, corrected(b)?);
    Ok(la.iter().zip(&lb).map(|(x, y)| x.delta_e2000(*y)).sum::<f64>() / la.len() as f64)
}

/// `truth` times the k that minimises ‖k t − f‖: a known camera in the units of a fit (the
/// exposure and lamp power of a real capture are relative).
pub fn scaled_onto(truth: &[f64], fitted: &[f64]) -> Vec<f64> {
    let tt: f64 = truth.iter().map(|t| t * t).sum();
    let k = fitted.iter().zip(truth).map(|(f, t)| f * t).sum::<f64>() / tt.max(f64::MIN_POSITIVE);
    truth.iter().map(|t| k * t).collect()
}

/// min_k ‖k f − t‖ / ‖t‖.
pub fn scaled_rel_error(fitted: &[f64], truth: &[f64]) -> f64 {
    let ff: f64 = fitted.iter().map(|f| f * f).sum();
    let ft: f64 = fitted.iter().zip(truth).map(|(f, t)| f * t).sum();
    let k = if ff > 0.0 { ft / ff } else { 0.0 };
    let num: f64 = fitted.iter().zip(truth).map(|(f, t)| (k * f - t).powi(2)).sum();
    (num / truth.iter().map(|t| t * t).sum::<f64>()).sqrt()
}

/// Mean relative error (after one overall least-squares scale) and mean angle (degrees)
/// between predicted and true RGB triples.
pub fn prediction_errors(want: &[[f64; 3]], got: &[[f64; 3]]) -> (f64, f64) {
    let norm = |v: &[f64; 3]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let dot = |a: &[f64; 3], b: &[f64; 3]| (0..3).map(|c| a[c] * b[c]).sum::<f64>();
    let gg: f64 = got.iter().map(|g| dot(g, g)).sum();
    let k = if gg > 0.0 { want.iter().zip(got).map(|(w, g)| dot(w, g)).sum::<f64>() / gg } else { 0.0 };
    let n = want.len() as f64;
    let rel = want.iter().zip(got).map(|(w, g)| norm(&std::array::from_fn(|c| k * g[c] - w[c])) / norm(w)).sum::<f64>() / n;
    let angle = want
        .iter()
        .zip(got)
        .map(|(w, g)| {
            let cos = dot(w, g) / (norm(w) * norm(g)).max(f64::MIN_POSITIVE);
            cos.clamp(-1.0, 1.0).acos().to_degrees()
        })
        .sum::<f64>()
        / n;
    (rel, angle)
}

/// The default smoothness of each basis in the study: plain NNLS for the parametric bases
/// (the notes' baseline), cross-validated Tikhonov for the fine one and for the prior's
/// residual.
pub fn default_smoothness(kind: &BasisKind) -> Smoothness {
    match kind {
        BasisKind::Fine { .. } | BasisKind::PriorResidual { .. } => Smoothness::CrossValidated,
        _ => Smoothness::None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::calibration::ResponseMode;
    use crate::calibrate::{cameras, synthetic_cameras};
    use crate::spectrum::{ChartSet, cie};
    use rayon::prelude::*;
    use std::path::Path;

    /// Exact patch values of `trial` (no noise), for a fit on `grid`.
    fn observe(trial: &Trial, grid: &Grid) -> Vec<Observation> {
        let valid = vec![[true; 3]; trial.reflectances.len()];
        trial.lamps.iter().map(|lamp| Observation { lamp: grid.sample(lamp), exposure: 1.0, rgb: synth::signals(trial.truth, lamp, trial.reflectances, 1.0), valid: valid.clone(), noise: None }).collect()
    }

    fn sampled(chart: &[Spectrum], grid: &Grid) -> Vec<Vec<f64>> {
        chart.iter().map(|r| grid.sample(r)).collect()
    }

    #[test]
    fn metrics_are_zero_for_a_perfect_fit_and_scale_free() {
        let t = [0.1, 0.5, 0.9];
        assert!(scaled_rel_error(&[0.2, 1.0, 1.8], &t) < 1e-12);
        assert!((scaled_rel_error(&[1.0, 0.0, 0.0], &[0.0, 1.0, 0.0]) - 1.0).abs() < 1e-12);
        let w = [[1.0, 2.0, 3.0], [0.5, 0.1, 0.2]];
        let (rel, ang) = prediction_errors(&w, &w.map(|v| v.map(|x| 3.0 * x)));
        assert!(rel < 1e-12 && ang < 1e-6);
    }

    /// The module header's finding: the synthetic machine-vision camera (light above
    /// 720 nm) from exact, noise-free patch values under A and D65, fine 10 nm basis at
    /// τ = 10⁻³ (the best of a half-decade scan on 380–780 nm), curves compared over
    /// 400–720 nm. Fitted on 400–720 nm the data are inconsistent with every curve on the
    /// grid (measured 89/86/85 %); fitted on 380–780 nm, 1.1/0.7/1.0 %.
    #[test]
    fn a_camera_with_light_beyond_the_grid_needs_a_grid_that_reaches_it() {
        let chart: Vec<Spectrum> = ChartSet::Ohta.patches().iter().map(|p| p.reflectance.clone()).collect();
        let lamps = [cie::illuminant("A").unwrap(), cie::illuminant("D65").unwrap()];
        let (_, truth) = synthetic_cameras::cameras().into_iter().find(|(n, _)| n.starts_with("machine vision")).unwrap();
        let trial = Trial { truth: &truth, lamps: &lamps, reflectances: &chart, noise: 0.0, seed: 0 };
        let error = |first: f64, last: f64| {
            let grid = Grid::new(first, last, 10.0).unwrap();
            let basis = Basis::new(&BasisKind::Fine { step_nm: 10.0 }, &grid, &[]).unwrap();
            let observations = observe(&trial, &grid);
            let fit = sensitivity_fit::fit(&grid, &sampled(&chart, &grid), &observations, &basis, &Smoothness::Fixed { tau: 1e-3 }).unwrap();
            errors(&truth, &fit, &grid, &chart, &lamps[1], (400.0, 720.0)).unwrap().curve_rel_rmse
        };
        let (narrow, wide) = (error(400.0, 720.0), error(380.0, 780.0));
        assert!(narrow.iter().all(|&e| e > 0.5), "400–720 nm: {narrow:?}");
        assert!(wide.iter().all(|&e| e < 0.03), "380–780 nm: {wide:?}");
    }

    /// The design that meets issue 14's targets on the six synthetic out-of-family cameras
    /// (`calibration_accuracy`'s photographed evaluation: 8-bit sRGB photos under A and D65,
    /// 0.5 % noise, the same seeds): the fine 10 nm basis with cross-validated smoothness
    /// fitted on 380–780 nm, curves compared over 400–720 nm. Measured mean curve error
    /// R/G/B 4.1/1.7/3.1 %, prediction 0.17 %, 6 of 6 cameras meeting both targets (fitted
    /// on 400–720 nm: 19.1/16.5/23.5 %, 0.41 %). Asserted: the targets (≤ 10 % per channel,
    /// ≤ 1.5 %) on 380–780 nm, and missed on 400–720 nm. About 7 s in the debug build.
    #[test]
    fn fitting_on_380_to_780_nm_meets_the_targets_on_the_synthetic_cameras() {
        let chart: Vec<Spectrum> = ChartSet::Ohta.patches().iter().map(|p| p.reflectance.clone()).collect();
        let lamps = [cie::illuminant("A").unwrap(), cie::illuminant("D65").unwrap()];
        let cameras = synthetic_cameras::cameras();
        let settings = |first: f64, last: f64| Settings {
            grid: Grid::new(first, last, 10.0).unwrap(),
            basis: BasisKind::Fine { step_nm: 10.0 },
            smoothness: Smoothness::CrossValidated,
            response: ResponseMode::Given(ResponseCurve::Srgb),
            reflectances: chart.clone(),
            training: Vec::new(),
            candidates: Vec::new(),
            illumination: Default::default(),
        };
        let both = [settings(400.0, 720.0), settings(380.0, 780.0)];
        let per_camera: Vec<Vec<Errors>> = cameras
            .par_iter()
            .enumerate()
            .map(|(k, (_, truth))| {
                // The stage's seeds: the synthetic cameras follow the 40 of `data/cameras/`.
                let trial = Trial { truth, lamps: &lamps, reflectances: &chart, noise: 0.005, seed: 1_000_040 + k as u64 };
                run_photographed(&trial, &[0.0], &both, &lamps[1], (400.0, 720.0)).unwrap()
            })
            .collect();
        let mean = |s: usize, f: &dyn Fn(&Errors) -> f64| per_camera.iter().map(|e| f(&e[s])).sum::<f64>() / cameras.len() as f64;
        let summary = |s: usize| ([0, 1, 2].map(|c| mean(s, &|e| e.curve_rel_rmse[c])), mean(s, &|e| e.prediction_rel));
        let ((narrow, _), (wide, prediction)) = (summary(0), summary(1));
        assert!(wide.iter().all(|&e| e <= 0.10) && prediction <= 0.015, "380–780 nm: curves {wide:?}, prediction {prediction}");
        assert!(narrow.iter().any(|&e| e > 0.10), "400–720 nm: curves {narrow:?}");
    }

    /// Leave-one-camera-out on a fixed subset (every eighth camera): the prior basis (mean
    /// and two components), one photo under A plus one under D65, 0.5% noise. On average
    /// over the subset it meets the targets (curve relRMSE ≤ 10% per channel,
    /// prediction ≤ 1.5% under D65); not every camera does (see the experiment's table).
    /// The nine-box baseline is measured beside it and must be worse in curve error.
    #[test]
    fn leave_one_out_prior_meets_the_targets_on_average_over_a_subset() {
        let files = cameras::camera_files(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/cameras"))).unwrap();
        let all: Vec<Sensitivities> = files.iter().map(|f| Sensitivities::read_csv(f).unwrap()).collect();
        let grid = Grid::new(400.0, 720.0, 10.0).unwrap();
        let chart: Vec<Spectrum> = ChartSet::Ohta.patches().iter().map(|p| p.reflectance.clone()).collect();
        let lamps = [cie::illuminant("A").unwrap(), cie::illuminant("D65").unwrap()];
        let subset: Vec<usize> = (0..all.len()).step_by(8).collect();
        let (mut prior_mean, mut boxes_mean, mut pred_mean) = ([0.0; 3], [0.0; 3], 0.0);
        for &k in &subset {
            let training: Vec<Sensitivities> = all.iter().enumerate().filter(|&(i, _)| i != k).map(|(_, c)| c.clone()).collect();
            let trial = Trial { truth: &all[k], lamps: &lamps, reflectances: &chart, noise: 0.005, seed: k as u64 };
            let prior = Basis::new(&BasisKind::Prior { components: 2 }, &grid, &training).unwrap();
            let e = run(&trial, &grid, &prior, &Smoothness::None, &lamps[1]).unwrap();
            let boxes = Basis::new(&BasisKind::Boxes { n: 9 }, &grid, &[]).unwrap();
            let b = run(&trial, &grid, &boxes, &Smoothness::None, &lamps[1]).unwrap();
            for c in 0..3 {
                prior_mean[c] += e.curve_rel_rmse[c] / subset.len() as f64;
                boxes_mean[c] += b.curve_rel_rmse[c] / subset.len() as f64;
            }
            pred_mean += e.prediction_rel / subset.len() as f64;
        }
        assert!(prior_mean.iter().all(|&x| x <= 0.10), "prior mean curve relRMSE {prior_mean:?}");
        assert!(pred_mean <= 0.015, "prior mean prediction error {pred_mean}");
        assert!(boxes_mean.iter().zip(&prior_mean).all(|(b, p)| b > p), "boxes {boxes_mean:?} vs prior {prior_mean:?}");
    }
}
