//! The response curve from every patch, jointly with the sensitivities (issue 14, item 5;
//! physics notes §5.4 and §5.1).
//!
//! The six greys alone give six points on the curve per photograph, and their relative
//! radiances are known only as far as the greys are flat (∫R E dλ for every channel): the
//! curve fitted to them was off by up to 8.8 % over codes 0.05–0.95. Every patch p of every
//! photograph o, in every channel c, is a point on the same curve once the sensitivities are
//! known, and the model of the sensitivity fit is linear in both unknowns:
//!
//! ```text
//! x(v_opc) = Σ_j a_j B_j(v_opc)  =  t_o Σ_λ w_λ R_p(λ) E_o(λ) (F b_c)(λ)  =  (A_c b_c)_op,
//! ```
//!
//! with x the inverse response as a monotone cubic B-spline ([`ResponseCurve::Spline`]:
//! a degree-5 polynomial, the Mitsunaga–Nayar form of the greys fit, cannot come within 2 %
//! of the sRGB curve or 3 % of the filmic S-curve over codes 0.05–0.95, while 8 spline
//! intervals on knots uniform in √v come within 0.1 %). So the joint estimate is one
//! quadratic program in (a, b_0, b_1, b_2):
//!
//! ```text
//! min Σ_opc (Σ_j a_j B_j(v_opc) − (A_c b_c)_op)² + Σ_c μ_c ‖L_c b_c‖² + μ_s ‖Δ³a‖²
//! subject to  a_0 = 0, a_last = 1, a_{j+1} ≥ a_j, F b_c ≥ 0,
//! ```
//!
//! with μ_s from [`SPLINE_SMOOTHNESS`] (the spline's third differences), the sensitivity
//! fit's own residual (in units of the clipping signal), basis, penalty and τ (μ_c = τ_c ·
//! tr(AᵀA)/tr(LᵀL), [`super::sensitivity_fit`], τ as that fit chooses it on the patches
//! linearised through the greys' curve), and the exposures as given (the model of the
//! sensitivity fit: one scale per channel, which a_last = 1 fixes). Relative weights
//! (1/(A b)^p) were tried: p = ½ and 1 left the curve of an 8-bit linear camera 12–34 % off
//! at low codes, where quantisation and the basis's misfit are largest relative to the
//! signal; p = 0, the same residual as the sensitivity fit, 1.2 %.
//!
//! The degeneracy: a warp h of the curve is traded against the sensitivities when a linear
//! model reproduces h of the signals. The six greys (among the 24 patches, in their exact
//! per-channel form) pin it: for a flat reflectance ρ the signal is ρ times one number per
//! lamp and channel, so the linearised greys must be proportional to ρ, and only a scale is
//! left, which a_last = 1 fixes.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::basis::Basis;
use super::calibration::NEAR_BLACK;
use super::grid::Grid;
use super::response::{ResponseCurve, spline_basis};
use super::sensitivity_fit::{self, Observation, Smoothness};

/// The fewest patch values with signal, per channel over all photographs, the joint fit
/// takes: half a chart, twice the six greys, so that the colour patches, not the greys
/// alone, shape the curve.
pub const MIN_VALUES: usize = 12;
/// The weight of the spline's third-difference penalty, relative to its data term. Below
/// the darkest patch's code the curve is extrapolated, and the penalty decides how: at 10⁻⁴
/// the sRGB curve came out 4–12 % off at code 0.05 on the photographs of the tests, at
/// 10⁻² 1.6–4.8 %, for at most 0.16 % more error within the patches' codes.
pub const SPLINE_SMOOTHNESS: f64 = 1e-2;
/// The spline intervals allowed: 2 (5 coefficients) up to 16 (19); 8 represent the sRGB
/// and the S-curve to 0.1 %.
pub const INTERVALS: std::ops::RangeInclusive<usize> = 2..=16;

/// One photograph's patches as the joint fit sees them.
#[derive(Clone, Debug)]
pub struct PhotoCodes {
    /// The lamp on the calibration grid.
    pub lamp: Vec<f64>,
    /// Relative exposure.
    pub exposure: f64,
    /// Code-value mean of each patch (0 … 1).
    pub codes: Vec<[f64; 3]>,
    /// Per patch and channel, whether it has signal: not clipped, not near black.
    pub usable: Vec<[bool; 3]>,
}

/// What the joint fit did (`fit.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointReport {
    /// Spline intervals.
    pub intervals: usize,
    /// How far the result is from the greys' curve ([`ResponseCurve::relative_difference`]).
    pub from_greys: f64,
    /// Patch values used, red, green, blue.
    pub values: [usize; 3],
    /// The lowest and highest code among them: below and above, the curve is extrapolated.
    pub codes: [f64; 2],
    /// RMS of the residuals x(v) − A b (units of the clipping signal): the misfit between the
    /// curve and the sensitivities.
    pub rms_residual: f64,
}

const CHANNEL: [&str; 3] = ["red", "green", "blue"];

/// One channel's rows (observation, patch), A = G F, LᵀL and the τ of the sensitivity fit.
type ChannelDesign = (Vec<(usize, usize)>, DMatrix<f64>, DMatrix<f64>, f64);

/// Fits the curve and the sensitivities to `photos`, with the sensitivity fit's `basis` and
/// `smoothness` (τ as that fit chooses it through `start`, the greys' curve); returns the
/// curve.
pub fn fit(grid: &Grid, reflectances: &[Vec<f64>], photos: &[PhotoCodes], basis: &Basis, smoothness: &Smoothness, start: &ResponseCurve, intervals: usize) -> anyhow::Result<(ResponseCurve, JointReport)> {
    anyhow::ensure!(INTERVALS.contains(&intervals), "the joint response's spline needs {} … {} intervals, got {intervals}", INTERVALS.start(), INTERVALS.end());
    let values: [usize; 3] = std::array::from_fn(|c| photos.iter().map(|p| p.usable.iter().filter(|u| u[c]).count()).sum());
    for c in 0..3 {
        anyhow::ensure!(
            values[c] >= MIN_VALUES,
            "the joint response needs at least {MIN_VALUES} patch values with signal (not clipped, above {:.1} % of clipping) in each channel over all photographs; \
             the {} channel has {}: expose so that the white patch is bright but not clipped, add a photograph under another lamp, or use `response: {{greys: {{order: 5}}}}`",
            100.0 * NEAR_BLACK,
            CHANNEL[c],
            values[c]
        );
    }
    let observations: Vec<Observation> = photos
        .iter()
        .map(|p| Observation {
            lamp: p.lamp.clone(),
            exposure: p.exposure,
            rgb: p.codes.iter().map(|v| v.map(|v| start.to_linear(v))).collect(),
            valid: p.usable.clone(),
            noise: None,
        })
        .collect();
    let first = sensitivity_fit::fit(grid, reflectances, &observations, basis, smoothness)?;
    let channels: Vec<ChannelDesign> = (0..3)
        .map(|c| {
            let (rows, g, _) = sensitivity_fit::design(grid, reflectances, &observations, c);
            let l = sensitivity_fit::penalty(grid, basis, c);
            (rows, g * &basis.matrices[c], l.transpose() * l, first.channels[c].tau)
        })
        .collect();
    let n = intervals + 3;
    let mut offsets = [n; 3];
    for c in 1..3 {
        offsets[c] = offsets[c - 1] + basis.matrices[c - 1].ncols();
    }
    let unknowns = offsets[2] + basis.matrices[2].ncols();
    // Spline values at every row's code.
    let splines: Vec<Vec<Vec<f64>>> = channels.iter().enumerate().map(|(c, ch)| ch.0.iter().map(|&(o, p)| spline_basis(intervals, photos[o].codes[p][c])).collect()).collect();
    // Constraints: a_{j+1} − a_j ≥ 0, then F b_c ≥ 0; a_0 = 0 and a_last = 1.
    let positivity: usize = basis.matrices.iter().map(|f| f.nrows()).sum();
    let mut constraints = DMatrix::zeros(n - 1 + positivity, unknowns);
    for j in 0..n - 1 {
        constraints[(j, j)] = -1.0;
        constraints[(j, j + 1)] = 1.0;
    }
    let mut row = n - 1;
    for (c, f) in basis.matrices.iter().enumerate() {
        constraints.view_mut((row, offsets[c]), f.shape()).copy_from(f);
        row += f.nrows();
    }
    let mut ends = DMatrix::zeros(2, unknowns);
    ends[(0, 0)] = 1.0;
    ends[(1, n - 1)] = 1.0;
    let ends_value = DVector::from_vec(vec![0.0, 1.0]);

    let total: usize = channels.iter().map(|ch| ch.0.len()).sum();
    let mut design = DMatrix::zeros(total, unknowns);
    let mut regularisation = DMatrix::zeros(unknowns, unknowns);
    let mut r0 = 0;
    for (c, (rows, a, ltl, tau)) in channels.iter().enumerate() {
        let k = a.ncols();
        for r in 0..rows.len() {
            for (j, s) in splines[c][r].iter().enumerate() {
                design[(r0 + r, j)] = *s;
            }
            for j in 0..k {
                design[(r0 + r, offsets[c] + j)] = -a[(r, j)];
            }
        }
        if ltl.trace() > 0.0 {
            let mu = tau * (a.transpose() * a).trace() / ltl.trace();
            regularisation.view_mut((offsets[c], offsets[c]), (k, k)).copy_from(&(ltl * mu));
        }
        r0 += rows.len();
    }
    // The spline's own smoothness, relative to its data term like τ.
    let spline = design.columns(0, n);
    let d3 = third_difference(n);
    let dtd = d3.transpose() * &d3;
    regularisation.view_mut((0, 0), (n, n)).copy_from(&(&dtd * (SPLINE_SMOOTHNESS * (spline.transpose() * spline).trace() / dtd.trace())));
    let p = 2.0 * (design.transpose() * &design + regularisation);
    let x = super::qp::solve(&p, &DVector::zeros(unknowns), &constraints, Some((&ends, &ends_value)))?;
    // The solver meets the constraints to its tolerance; the curve's are made exact.
    let mut coefficients: Vec<f64> = x.iter().take(n).copied().collect();
    coefficients[0] = 0.0;
    coefficients[n - 1] = 1.0;
    for j in 1..n {
        coefficients[j] = coefficients[j].clamp(coefficients[j - 1], 1.0);
    }
    let curve = ResponseCurve::Spline { coefficients };
    curve.validate()?;
    let rms_residual = ((&design * &x).norm_squared() / total as f64).sqrt();
    let from_greys = curve.relative_difference(start);
    let used = channels.iter().enumerate().flat_map(|(c, ch)| ch.0.iter().map(move |&(o, p)| photos[o].codes[p][c]));
    let codes = used.fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], v| [lo.min(v), hi.max(v)]);
    Ok((curve, JointReport { intervals, from_greys, values, codes, rms_residual }))
}

/// The third-difference operator ((n−3) × n) on the spline's coefficients.
fn third_difference(n: usize) -> DMatrix<f64> {
    DMatrix::from_fn(n - 3, n, |i, j| match j as isize - i as isize {
        0 => -1.0,
        1 => 3.0,
        2 => -3.0,
        3 => 1.0,
        _ => 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::accuracy::{self, Trial};
    use crate::calibrate::basis::BasisKind;
    use crate::calibrate::calibration::{Calibration, ResponseMode, Settings, calibrate_images};
    use crate::calibrate::{synthetic_cameras, testdata};
    use crate::spectrum::{ChartSet, Sensitivities, Spectrum, cie};

    fn chart() -> Vec<Spectrum> {
        ChartSet::Ohta.patches().iter().map(|p| p.reflectance.clone()).collect()
    }

    /// `truth` photographed under A and D65 at each of `stops` (EV) through `curve` the way
    /// the `photograph` stage does it (8-bit, 0.5 % noise, perspective,
    /// [`accuracy::bracketed`]) and calibrated with nine boxes (the issue's measurement) and
    /// `mode`.
    fn calibrated(truth: &Sensitivities, curve: &ResponseCurve, mode: ResponseMode, seed: u64, stops: &[f64]) -> Calibration {
        let lamps = [cie::illuminant("A").unwrap(), cie::illuminant("D65").unwrap()];
        let trial = Trial { truth, lamps: &lamps, reflectances: &chart(), noise: 0.005, seed };
        let (inputs, images) = accuracy::bracketed(&trial, curve, stops).unwrap();
        let settings = Settings {
            grid: Grid::new(400.0, 720.0, 10.0).unwrap(),
            basis: BasisKind::Boxes { n: 9 },
            smoothness: Smoothness::None,
            response: mode,
            reflectances: chart(),
            training: Vec::new(),
            candidates: Vec::new(),
            illumination: Default::default(),
        };
        calibrate_images(&inputs, images, &settings).unwrap()
    }

    /// The mean relative RGB error under D65 of the camera a calibration recovered.
    fn prediction(truth: &Sensitivities, cal: &Calibration) -> f64 {
        let grid = Grid::new(400.0, 720.0, 10.0).unwrap();
        accuracy::errors(truth, &cal.fit, &grid, &chart(), &cie::illuminant("D65").unwrap(), grid.range()).unwrap().prediction_rel
    }

    const GREYS: ResponseMode = ResponseMode::Greys { order: 5, per_channel: false };
    const JOINT: ResponseMode = ResponseMode::Joint { intervals: 8 };

    /// Greys-only against joint on the same photographs (seeds fixed): the measured D5100
    /// and three synthetic out-of-family cameras, through sRGB and a filmic S-curve. Over
    /// the codes the patches cover the joint curve is within 1.25 % on every one (measured
    /// ≤ 0.9 %); over 0.05–0.95 the S-curve within 2 % (measured ≤ 1.5 %) where the greys'
    /// is off by more than 4 % (measured ≥ 4.7 %); the greys' curve is off by more than
    /// 1.25 % over the patches' codes on average (measured 1.55 %); and the recovered camera
    /// predicts the chart under D65 better on average (measured 0.35 % against 0.46 %).
    #[test]
    fn the_joint_response_beats_the_greys_on_every_camera_and_curve() {
        let mut cameras = vec![("D5100".to_string(), testdata::camera("rawtoaces_nikon_d5100.csv"))];
        cameras.extend(synthetic_cameras::cameras().into_iter().filter(|(n, _)| ["layered sensor", "phone, narrow", "peaks +20 nm"].contains(&n.as_str())));
        let s_curve = ResponseCurve::SCurve { gamma: 2.2, contrast: 0.4 };
        let (mut greys_in_range, mut pred) = (0.0, [0.0; 2]);
        let cases = 2.0 * cameras.len() as f64;
        for (k, (name, truth)) in cameras.iter().enumerate() {
            for curve in [&ResponseCurve::Srgb, &s_curve] {
                let greys = calibrated(truth, curve, GREYS, 40 + k as u64, &[0.0]);
                let joint = calibrated(truth, curve, JOINT, 40 + k as u64, &[0.0]);
                let report = joint.joint_response.clone().unwrap();
                let lo = report.codes[0].max(0.05);
                let error = |cal: &Calibration, lo: f64| cal.response[1].relative_difference_over(curve, lo, 0.95);
                let label: String = format!("{curve:?}").chars().take(6).collect();
                println!(
                    "{name:<16} {label:<6} 0.05–0.95: greys {:5.2} % joint {:5.2} %; {lo:.3}–0.95: greys {:5.2} % joint {:5.2} %; prediction greys {:.2} % joint {:.2} %",
                    100.0 * error(&greys, 0.05),
                    100.0 * error(&joint, 0.05),
                    100.0 * error(&greys, lo),
                    100.0 * error(&joint, lo),
                    100.0 * prediction(truth, &greys),
                    100.0 * prediction(truth, &joint)
                );
                assert!(error(&joint, lo) < 0.0125, "{name} {label}: {report:?}");
                if curve == &s_curve {
                    assert!(error(&joint, 0.05) < 0.02 && error(&greys, 0.05) > 0.04, "{name}: {report:?}");
                }
                greys_in_range += error(&greys, lo) / cases;
                pred[0] += prediction(truth, &greys) / cases;
                pred[1] += prediction(truth, &joint) / cases;
            }
        }
        println!("mean greys error over the patches' codes {:.2} %; mean prediction greys {:.2} %, joint {:.2} %", 100.0 * greys_in_range, 100.0 * pred[0], 100.0 * pred[1]);
        assert!(greys_in_range > 0.0125, "the greys' curve within the patches' codes {greys_in_range}");
        assert!(pred[1] < pred[0] - 0.0005, "prediction greys {} joint {}", pred[0], pred[1]);
    }

    /// The issue's target, ≤ 1 % over codes 0.05–0.95 at 0.5 % noise in 8-bit photographs:
    /// one frame per lamp has no patch below code ≈ 0.08–0.14, where the curve is
    /// extrapolated (sRGB 1.6–4.8 % off over the whole range, the test above); a bracket of 0
    /// and −2 EV under each lamp brings the darkest patch to code ≈ 0.04–0.055, so the range
    /// is measured. On the four cameras and two curves of the test above, the 8-interval
    /// curve is within 1.25 % on every one (measured ≤ 1.17 %) and 0.9 % on average (measured
    /// 0.78 %). Measured, not asserted: 12 intervals 0.67 % on average, worst 1.02 %; a
    /// bracket of 0 and −1 EV leaves the darkest patch at code 0.06–0.09 (worst 1.38 %).
    #[test]
    fn a_bracket_brings_the_joint_response_within_one_percent_over_the_whole_range() {
        let mut cameras = vec![("D5100".to_string(), testdata::camera("rawtoaces_nikon_d5100.csv"))];
        cameras.extend(synthetic_cameras::cameras().into_iter().filter(|(n, _)| ["layered sensor", "phone, narrow", "peaks +20 nm"].contains(&n.as_str())));
        let s_curve = ResponseCurve::SCurve { gamma: 2.2, contrast: 0.4 };
        let mut mean = 0.0;
        for (k, (name, truth)) in cameras.iter().enumerate() {
            for curve in [&ResponseCurve::Srgb, &s_curve] {
                let joint = calibrated(truth, curve, JOINT, 40 + k as u64, &[0.0, -2.0]);
                let report = joint.joint_response.clone().unwrap();
                let error = joint.response[1].relative_difference_over(curve, 0.05, 0.95);
                println!("{name:<16} {curve:?}: darkest code {:.3}, curve off by {:.2} % over 0.05–0.95", report.codes[0], 100.0 * error);
                assert!(report.codes[0] < 0.06 && error < 0.0125, "{name} {curve:?}: {:.2} % ({report:?})", 100.0 * error);
                mean += error / (2 * cameras.len()) as f64;
            }
        }
        assert!(mean < 0.009, "mean response error {:.2} % over 0.05–0.95", 100.0 * mean);
    }

    /// A linear camera (an 8-bit linear photograph): the joint curve stays linear to 1.75 %
    /// over codes 0.05–0.95 (measured 1.2 %, the 8-bit codes of the dark patches) and the
    /// prediction is within 0.1 % of that with the response given (measured 0.28 / 0.25 %).
    #[test]
    fn the_joint_response_does_not_degrade_a_linear_camera() {
        let truth = testdata::camera("rawtoaces_nikon_d5100.csv");
        let linear = ResponseCurve::Linear { black: 0.0, saturation: 1.0 };
        let joint = calibrated(&truth, &linear, JOINT, 7, &[0.0]);
        let given = calibrated(&truth, &linear, ResponseMode::Given(linear.clone()), 7, &[0.0]);
        let error = joint.response[1].relative_difference(&linear);
        let (joint_pred, given_pred) = (prediction(&truth, &joint), prediction(&truth, &given));
        println!("linear camera: joint curve {:.2} %, prediction {:.2} % (given {:.2} %)", 100.0 * error, 100.0 * joint_pred, 100.0 * given_pred);
        assert!(error < 0.0175, "joint curve of a linear camera off by {error}");
        assert!(joint_pred < given_pred + 0.001, "prediction {joint_pred} with the joint curve, {given_pred} with the curve given");
    }

    /// Too few patches with signal (a nearly black photograph) is an error that names the
    /// channel, the count and what to do.
    #[test]
    fn too_few_patches_with_signal_is_a_clear_error() {
        let grid = Grid::new(400.0, 720.0, 10.0).unwrap();
        let basis = Basis::new(&BasisKind::Boxes { n: 9 }, &grid, &[]).unwrap();
        let reflectances = testdata::chart(&grid);
        let usable: Vec<[bool; 3]> = (0..24).map(|p| [true, true, p < 10]).collect();
        let photo = PhotoCodes { lamp: testdata::lamp("D65", &grid), exposure: 1.0, codes: vec![[0.5; 3]; 24], usable };
        let err = fit(&grid, &reflectances, std::slice::from_ref(&photo), &basis, &Smoothness::None, &ResponseCurve::Srgb, 8).unwrap_err().to_string();
        assert!(err.contains("at least 12 patch values") && err.contains("blue channel has 10") && err.contains("expose"), "{err}");
        let err = fit(&grid, &reflectances, &[photo], &basis, &Smoothness::None, &ResponseCurve::Srgb, 40).unwrap_err().to_string();
        assert!(err.contains("2 … 16 intervals, got 40"), "{err}");
    }
}
