//! The whole calibration from chart photographs: read each photo, locate and sample the
//! patches, find the response curve (given, from the greys, or from a bracket), linearise,
//! flag unusable patches, check the orientation, and fit the sensitivities.

use std::path::PathBuf;

use anyhow::Context as _;
use serde::{Deserialize, Serialize};

use super::basis::{Basis, BasisKind};
use super::bracket::{self, Dropped};
use super::chart::{self, ChartLocation, NEUTRALS, Orientation, PatchSample};
use super::grid::Grid;
use super::model_selection::{self, Candidate, Selection};
use super::illumination::Gradient;
use super::joint_response::{self, JointReport, PhotoCodes};
use super::misfit::{self, Misfit};
use super::mosaic::{self, Pattern};
use super::photo::Photo;
use super::refine::{self, Placement};
use super::response::ResponseCurve;
use super::response_fit;
use super::sensitivity_fit::{self, Observation, SensitivityFit, Smoothness};
use crate::spectrum::integrate::integrate_product;
use crate::spectrum::{Sensitivities, Spectrum};

/// Linear patch values below this fraction of clipping are "near black" and not fitted.
pub const NEAR_BLACK: f64 = 0.002;

/// How the response curve is found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ResponseMode {
    /// Known (raw/EXR `linear`, `srgb`, `gamma`).
    Given(ResponseCurve),
    /// Fitted to the six neutral patches of the first photograph (Mitsunaga–Nayar).
    Greys {
        /// Polynomial degree (5 for S-shaped curves, see [`response_fit::fit_polynomial`]).
        order: usize,
        /// One curve per channel instead of one shared by all three (JPEG pipelines share
        /// one tone curve; a shared fit sees more of the code range).
        per_channel: bool,
    },
    /// Debevec–Malik from all photographs, which must show the same chart under the same
    /// lamp at different exposures.
    Bracket {
        /// The smoothness weight λ.
        smoothness: f64,
    },
    /// Jointly with the sensitivities from every patch of every photograph, starting from
    /// the greys' curve ([`joint_response`]): one curve shared by the channels, a monotone
    /// spline.
    Joint {
        /// Spline intervals ([`joint_response::INTERVALS`]; 8 by default).
        intervals: usize,
    },
}

/// One photograph and what the user knows about it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PhotoInput {
    /// The image file.
    pub path: PathBuf,
    /// The lamp's spectral power distribution (relative units shared by all photos).
    pub lamp: Spectrum,
    /// Relative exposure (time × gain) of this photograph.
    pub exposure: f64,
    /// The patch grid's corners in pixels (order as in [`chart`]).
    pub corners: [[f64; 2]; 4],
    /// The Bayer pattern of a raw mosaic saved as a one-channel image, demosaiced when read
    /// ([`mosaic`]); `None` for a colour image.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mosaic: Option<Pattern>,
    /// A photograph of a grey card in the chart's place, under the same light, from the same
    /// camera position and with the same settings ([`Illumination::FlatField`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flat_field: Option<PathBuf>,
}

/// Everything the calibration needs beside the photographs.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Settings {
    /// The wavelengths on which the sensitivities are solved.
    pub grid: Grid,
    /// The basis.
    pub basis: BasisKind,
    /// The smoothness regularisation.
    pub smoothness: Smoothness,
    /// How to find the response curve.
    pub response: ResponseMode,
    /// The chart's 24 reflectances, in chart order.
    pub reflectances: Vec<Spectrum>,
    /// Training cameras for the `prior` basis (must not include the camera calibrated).
    pub training: Vec<Sensitivities>,
    /// `basis: auto`: when not empty, the fit uses the candidate that predicts held-out
    /// chart values best ([`model_selection`]) instead of `basis` and `smoothness`.
    #[serde(default)]
    pub candidates: Vec<Candidate>,
    /// How the chart was lit; absent from the key when evenly.
    #[serde(default, skip_serializing_if = "Illumination::is_even")]
    pub illumination: Illumination,
}

/// How the light falls across the chart.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Illumination {
    /// Evenly: patch values are used as they are.
    #[default]
    Even,
    /// A linear gradient fitted from within-patch slopes and divided out ([`Gradient`]).
    FittedGradient,
    /// Each photograph divided, pixel by pixel, by the linear values of its flat field (a
    /// grey card in the chart's place, [`PhotoInput::flat_field`]) scaled to mean 1 over the
    /// patches: any shape of light, not only a plane, at the cost of one more photograph.
    FlatField,
}

impl Illumination {
    /// Whether this is [`Illumination::Even`].
    pub fn is_even(&self) -> bool {
        *self == Illumination::Even
    }
}

/// Why a patch value is not used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Flag {
    /// Used in the fit.
    Ok,
    /// Too many pixels at the clipping level.
    Clipped,
    /// Below [`NEAR_BLACK`] of clipping.
    NearBlack,
}

/// One photograph's measured patches.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PhotoPatches {
    /// The file, as given.
    pub file: String,
    /// Linear statistics of each patch (1 = clipping).
    pub linear: Vec<PatchSample>,
    /// Code-value means of each patch (the response fit's input).
    pub codes: Vec<[f64; 3]>,
    /// Per patch and channel, whether it is used.
    pub flags: Vec<[Flag; 3]>,
    /// The relative exposure given.
    pub exposure: f64,
    /// The corners the patches were sampled at, when the given ones were off the patch grid
    /// and refined ([`refine`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refined_corners: Option<[[f64; 2]; 4]>,
    /// The illumination gradient fitted across the chart and divided out, with
    /// [`Illumination::FittedGradient`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub illumination: Option<Gradient>,
}

/// The result.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Calibration {
    /// Inverse response per channel.
    pub response: [ResponseCurve; 3],
    /// Measured patches of every photograph.
    pub photos: Vec<PhotoPatches>,
    /// The sensitivity fit with its diagnostics.
    pub fit: SensitivityFit,
    /// The recovered camera (zero outside the grid), in the same units as the fit: signal
    /// (1 = clipping) per unit of relative exposure × lamp power × nm.
    pub sensitivities: Sensitivities,
    /// The grid's wavelengths.
    pub wavelengths: Vec<f64>,
    /// The basis fitted (the chosen one with `basis: auto`).
    pub basis: BasisKind,
    /// With `basis: auto`, every candidate's held-out errors and why the winner won.
    pub selection: Option<Selection>,
    /// Whether the residuals exceed what the patches' noise explains ([`misfit`]): the
    /// camera is outside what the basis (the prior) can represent.
    pub misfit: Option<Misfit>,
    /// Photographs left out as too dark or clipped ([`bracket`]); `photos` holds the others.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub dropped: Vec<Dropped>,
    /// With [`ResponseMode::Joint`], what the joint fit of curve and sensitivities did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_response: Option<JointReport>,
}

/// A photograph read and its chart located: the image, each patch's code values, the
/// refined corners if the given ones were off, and where the chart is.
type Located = (Photo, Vec<Vec<[f64; 3]>>, Option<[[f64; 2]; 4]>, ChartLocation);

/// Runs the calibration on the photographs' files.
pub fn calibrate(photos: &[PhotoInput], settings: &Settings) -> anyhow::Result<Calibration> {
    let images = photos.iter().map(|p| Photo::read(&p.path)).collect::<anyhow::Result<Vec<_>>>()?;
    calibrate_images(photos, images, settings)
}

/// Runs the calibration on images already in memory, `images[k]` being the content of
/// `photos[k].path` (the accuracy study photographs cameras without writing files).
pub fn calibrate_images(photos: &[PhotoInput], images: Vec<Photo>, settings: &Settings) -> anyhow::Result<Calibration> {
    anyhow::ensure!(!photos.is_empty(), "calibration needs at least one photograph");
    anyhow::ensure!(images.len() == photos.len(), "{} images for {} photographs", images.len(), photos.len());
    anyhow::ensure!(settings.reflectances.len() == chart::PATCHES, "the chart needs {} reflectances, got {}", chart::PATCHES, settings.reflectances.len());
    for (k, p) in photos.iter().enumerate() {
        settings.grid.check_covered(&p.lamp, &format!("the lamp of photograph {} ({})", k + 1, p.path.display()))?;
    }
    // Code values of every patch's pixels, then the response, then linear statistics.
    let mut located = Vec::new();
    for (p, photo) in photos.iter().zip(images) {
        let photo = mosaic::prepare(photo, p.mosaic).map_err(|e| anyhow::anyhow!("{}: {e}", p.path.display()))?;
        let at = |e: anyhow::Error| anyhow::anyhow!("{}: {e}", p.path.display());
        let (corners, refined) = match refine::place(&photo, p.corners).map_err(at)? {
            Placement::AsGiven => (p.corners, None),
            Placement::Refined { corners, spread } => {
                let r = |c: [[f64; 2]; 4]| c.map(|[x, y]| [(10.0 * x).round() / 10.0, (10.0 * y).round() / 10.0]);
                tracing::warn!(
                    "{}: {spread} of the 24 patches varied far more than the image noise at the corners given (on the board's edge?); refined to the patch grid at {:?} (put these in the manifest)",
                    p.path.display(),
                    r(corners)
                );
                (corners, Some(corners))
            }
        };
        let location = ChartLocation::new(corners, photo.width, photo.height).map_err(at)?;
        let codes = location.pixels(&photo, |v, _| v as f64).map_err(at)?;
        located.push((photo, codes, refined, location));
    }
    // Clipping in code units: half a code below the largest code of an integer file; for
    // float EXR the saturation of a linear response, if one is given.
    let code_clip = |photo: &Photo| match (photo.max_code(), &settings.response) {
        (Some(m), _) => m as f64 - 0.5 / ((1u64 << photo.bits) - 1) as f64,
        (None, ResponseMode::Given(ResponseCurve::Linear { saturation, .. })) => *saturation,
        (None, _) => f64::INFINITY,
    };
    let code_means: Vec<Vec<PatchSample>> = located.iter().map(|(photo, px, _, _)| px.iter().map(|v| chart::summarise(v, code_clip(photo))).collect()).collect();
    let dropped = drop_unusable(photos, &located, &code_means, &settings.response)?;
    let keep = |k: &usize| !dropped.iter().any(|d| d.index == *k);
    let photos: Vec<PhotoInput> = photos.iter().enumerate().filter(|(k, _)| keep(k)).map(|(_, p)| p.clone()).collect();
    let located: Vec<_> = located.into_iter().enumerate().filter(|(k, _)| keep(k)).map(|(_, l)| l).collect();
    let code_means: Vec<_> = code_means.into_iter().enumerate().filter(|(k, _)| keep(k)).map(|(_, c)| c).collect();
    let first = (settings.basis.clone(), settings.smoothness.clone());
    let (response, joint_response) = find_response(&photos, settings, &first, &code_means)?;
    let (out, observations) = linearise(&photos, &located, &code_means, &response, settings)?;
    let reflectances: Vec<Vec<f64>> = settings.reflectances.iter().map(|r| settings.grid.sample(r)).collect();
    let (kind, smoothness, selection) = if settings.candidates.is_empty() {
        (settings.basis.clone(), settings.smoothness.clone(), None)
    } else {
        let selection = model_selection::select(&settings.grid, &reflectances, &observations, &settings.training, &settings.candidates)?;
        let Candidate { basis, smoothness } = selection.scores[selection.chosen].candidate.clone();
        (basis, smoothness, Some(selection))
    };
    // The joint response was fitted with the basis given (with `auto`, the first candidate);
    // when the selection chose another, the curve is fitted again with the chosen one, so
    // that the response and the sensitivities come from one model.
    let (response, joint_response, out, observations) = if joint_response.is_some() && (kind != first.0 || smoothness != first.1) {
        let (response, joint_response) = find_response(&photos, settings, &(kind.clone(), smoothness.clone()), &code_means)?;
        let (out, observations) = linearise(&photos, &located, &code_means, &response, settings)?;
        (response, joint_response, out, observations)
    } else {
        (response, joint_response, out, observations)
    };
    let basis = Basis::new(&kind, &settings.grid, &settings.training)?;
    let fit = sensitivity_fit::fit(&settings.grid, &reflectances, &observations, &basis, &smoothness)?;
    let curve = |c: usize| settings.grid.to_spectrum(fit.channels[c].curve.clone());
    let sensitivities = Sensitivities { channels: [curve(0)?, curve(1)?, curve(2)?] };
    let misfit = misfit::test(&fit);
    Ok(Calibration { response, photos: out, fit, sensitivities, wavelengths: settings.grid.wavelengths().to_vec(), basis: kind, selection, dropped, misfit, joint_response })
}

/// Each photograph's patches through the `response`, divided by the light across the chart
/// ([`Illumination`]), flagged and gathered as the sensitivity fit's observations.
fn linearise(photos: &[PhotoInput], located: &[Located], code_means: &[Vec<PatchSample>], response: &[ResponseCurve; 3], settings: &Settings) -> anyhow::Result<(Vec<PhotoPatches>, Vec<Observation>)> {
    let mut out = Vec::new();
    let mut observations = Vec::new();
    for ((p, (photo, codes, refined_corners, location)), code_stats) in photos.iter().zip(located).zip(code_means) {
        let lin: Vec<Vec<[f64; 3]>> = codes.iter().map(|px| px.iter().map(|v| std::array::from_fn(|c| response[c].to_linear(v[c]))).collect()).collect();
        let (gradient, lin) = match settings.illumination {
            Illumination::Even => (None, lin),
            Illumination::FittedGradient => (Some(Gradient::fit(&lin, &location.positions(photo)).map_err(|e| anyhow::anyhow!("{}: {e}", p.path.display()))?), lin),
            Illumination::FlatField => (None, flat_fielded(p, photo, location, response, lin)?),
        };
        let linear: Vec<PatchSample> = lin
            .iter()
            .zip(code_stats)
            .enumerate()
            .map(|(k, (px, cs))| {
                // Each patch's values divided by the light at its centre (`illumination`).
                let e = gradient.map_or(1.0, |g| g.at((k % chart::COLUMNS) as f64 / chart::COLUMNS as f64 + 0.5 / chart::COLUMNS as f64, (k / chart::COLUMNS) as f64 / chart::ROWS as f64 + 0.5 / chart::ROWS as f64));
                let s = chart::summarise(px, f64::INFINITY);
                PatchSample { clipped: cs.clipped, mean: s.mean.map(|m| m / e), spread: s.spread.map(|m| m / e), ..s }
            })
            .collect();
        check_orientation(&linear).map_err(|e| anyhow::anyhow!("{}: {e}", p.path.display()))?;
        let flags: Vec<[Flag; 3]> = linear
            .iter()
            .map(|s| std::array::from_fn(|c| if s.clipped[c] { Flag::Clipped } else if s.mean[c] < NEAR_BLACK { Flag::NearBlack } else { Flag::Ok }))
            .collect();
        observations.push(Observation {
            lamp: settings.grid.sample(&p.lamp),
            exposure: p.exposure,
            rgb: linear.iter().map(|s| s.mean).collect(),
            valid: flags.iter().map(|f| f.map(|f| f == Flag::Ok)).collect(),
            noise: Some(linear.iter().map(misfit::patch_noise).collect()),
        });
        out.push(PhotoPatches {
            file: p.path.display().to_string(),
            codes: code_stats.iter().map(|s| s.mean).collect(),
            linear,
            flags,
            exposure: p.exposure,
            refined_corners: *refined_corners,
            illumination: gradient,
        });
    }
    Ok((out, observations))
}

/// `lin` (each patch's linear pixel values) divided by the light the flat field of `p`
/// shows at the same pixels, scaled to mean 1 per channel over all the patches' pixels
/// ([`Illumination::FlatField`]). The flat goes through the photograph's response.
fn flat_fielded(p: &PhotoInput, photo: &Photo, location: &ChartLocation, response: &[ResponseCurve; 3], lin: Vec<Vec<[f64; 3]>>) -> anyhow::Result<Vec<Vec<[f64; 3]>>> {
    let file = p.flat_field.as_ref().with_context(|| format!("{}: `illumination: flat_field` needs a flat field for every photograph", p.path.display()))?;
    let at = |e: anyhow::Error| anyhow::anyhow!("{} (flat field of {}): {e:#}", file.display(), p.path.display());
    let flat = mosaic::prepare(Photo::read(file).map_err(at)?, p.mosaic).map_err(at)?;
    anyhow::ensure!(
        (flat.width, flat.height) == (photo.width, photo.height),
        "{}: the flat field is {}×{} but its photograph {} is {}×{}; photograph the grey card from the same place with the same camera settings",
        file.display(),
        flat.width,
        flat.height,
        p.path.display(),
        photo.width,
        photo.height
    );
    let light: Vec<Vec<[f64; 3]>> = location.pixels(&flat, |v, c| response[c].to_linear(v as f64)).map_err(at)?;
    let n = light.iter().map(Vec::len).sum::<usize>() as f64;
    let mean: [f64; 3] = std::array::from_fn(|c| light.iter().flatten().map(|v| v[c]).sum::<f64>() / n);
    let dark = light.iter().position(|px| px.iter().any(|v| (0..3).any(|c| v[c] <= 1e-3 * mean[c])));
    anyhow::ensure!(dark.is_none(), "{}: the flat field is black under patch {} of the chart; it must be a grey card lit like the chart", file.display(), dark.map_or(0, |k| k + 1));
    Ok(lin.into_iter().zip(&light).map(|(px, l)| px.iter().zip(l).map(|(v, e)| std::array::from_fn(|c| v[c] * mean[c] / e[c])).collect()).collect())
}

/// The frames too dark or clipped to use ([`bracket`]), each with a warning; an error when
/// too few would remain: one photograph, two for a bracket's response.
fn drop_unusable(photos: &[PhotoInput], located: &[Located], codes: &[Vec<PatchSample>], response: &ResponseMode) -> anyhow::Result<Vec<Dropped>> {
    let dropped: Vec<Dropped> = photos
        .iter()
        .zip(located)
        .zip(codes)
        .enumerate()
        .filter_map(|(index, ((p, (photo, ..)), c))| {
            // A float EXR has no code floor: it is judged against its own brightest patch.
            let (why, detail) = bracket::unusable(c, photo.max_code().map_or_else(|| c.iter().flat_map(|s| s.mean).fold(f64::MIN_POSITIVE, f64::max), f64::from))?;
            Some(Dropped { index, file: p.path.display().to_string(), why, detail })
        })
        .collect();
    let needed = if matches!(response, ResponseMode::Bracket { .. }) { 2 } else { 1 };
    let list = || dropped.iter().map(|d| format!("{} ({:?}: {})", d.file, d.why, d.detail)).collect::<Vec<_>>().join("; ");
    anyhow::ensure!(
        photos.len() - dropped.len() >= needed,
        "only {} of {} photographs can be used ({needed} needed): {}; retake them exposed so that the white patch is bright but not clipped",
        photos.len() - dropped.len(),
        photos.len(),
        list()
    );
    for d in &dropped {
        tracing::warn!("calibration: photograph {} dropped ({:?}): {}; the fit goes on with the others", d.file, d.why, d.detail);
    }
    Ok(dropped)
}

/// The neutral row must be where the corners say; anything else is reported, not fitted.
fn check_orientation(linear: &[PatchSample]) -> anyhow::Result<()> {
    let brightness: Vec<f64> = linear.iter().map(|s| s.mean.iter().sum()).collect();
    let hint = match chart::orientation(&brightness)? {
        Orientation::AsGiven => return Ok(()),
        Orientation::Rotated180 => "rotated by 180°: list the corners starting from the one by dark skin (swap the first two with the last two)",
        Orientation::MirroredHorizontally => "mirrored left to right: swap the first two corners and the last two",
        Orientation::MirroredVertically => "mirrored top to bottom: the corners by white and black come first",
    };
    anyhow::bail!("the chart's neutral row is not the last row: the chart is {hint}")
}

/// Relative radiance of each neutral patch under `lamp`: ∫ R E dλ over the grid (greys are
/// nearly flat, so every channel sees nearly the same ratios).
fn grey_radiances(settings: &Settings, lamp: &Spectrum) -> Vec<f64> {
    let (lo, hi) = settings.grid.range();
    NEUTRALS.iter().map(|&p| integrate_product(&[&settings.reflectances[p], lamp], lo, hi)).collect()
}

/// The greys' curve: fitted to the six neutral patches of the first photograph, one curve
/// per channel or one shared.
fn greys_response(photos: &[PhotoInput], settings: &Settings, codes: &[Vec<PatchSample>], order: usize, per_channel: bool) -> anyhow::Result<[ResponseCurve; 3]> {
    let radiance = grey_radiances(settings, &photos[0].lamp);
    // Unclipped greys with signal above the first code levels.
    let group = |c: usize| {
        let (codes, relative) = NEUTRALS
            .iter()
            .zip(&radiance)
            .filter(|&(&p, _)| !codes[0][p].clipped[c] && codes[0][p].mean[c] > MIN_CODE)
            .map(|(&p, &r)| (codes[0][p].mean[c], r))
            .unzip();
        response_fit::GreyGroup { codes, relative }
    };
    let fit = |groups: &[response_fit::GreyGroup], what: &str| {
        response_fit::fit_polynomial(groups, order).map_err(|e| anyhow::anyhow!("{}: {what}: {e}", photos[0].path.display()))
    };
    if per_channel {
        Ok([fit(&[group(0)], "red channel")?, fit(&[group(1)], "green channel")?, fit(&[group(2)], "blue channel")?])
    } else {
        let shared = fit(&[group(0), group(1), group(2)], "shared response")?;
        Ok([shared.clone(), shared.clone(), shared])
    }
}

/// Code values at or below this (two 8-bit codes) carry no usable signal for a response fit.
const MIN_CODE: f64 = 2.0 / 255.0;

/// The degree of the greys' polynomial the joint fit starts from (S-shaped curves need 5,
/// [`response_fit::fit_polynomial`]).
const JOINT_START_ORDER: usize = 5;

fn find_response(photos: &[PhotoInput], settings: &Settings, (kind, smoothness): &(BasisKind, Smoothness), codes: &[Vec<PatchSample>]) -> anyhow::Result<([ResponseCurve; 3], Option<JointReport>)> {
    match &settings.response {
        ResponseMode::Given(curve) => {
            curve.validate()?;
            Ok(([curve.clone(), curve.clone(), curve.clone()], None))
        }
        ResponseMode::Greys { order, per_channel } => Ok((greys_response(photos, settings, codes, *order, *per_channel)?, None)),
        ResponseMode::Bracket { smoothness } => {
            let channel = |c: usize| {
                let shots: Vec<response_fit::BracketShot> = photos
                    .iter()
                    .zip(codes)
                    .map(|(p, cs)| response_fit::BracketShot { exposure: p.exposure, codes: cs.iter().map(|s| (!s.clipped[c]).then_some(s.mean[c])).collect() })
                    .collect();
                response_fit::debevec_malik(&shots, 256, *smoothness)
            };
            Ok(([channel(0)?, channel(1)?, channel(2)?], None))
        }
        ResponseMode::Joint { intervals } => {
            let [start, ..] = greys_response(photos, settings, codes, JOINT_START_ORDER, false)?;
            let grid = &settings.grid;
            let with_signal = |s: &PatchSample, c: usize| !s.clipped[c] && s.mean[c] > MIN_CODE && start.to_linear(s.mean[c]) >= NEAR_BLACK;
            let shots: Vec<PhotoCodes> = photos
                .iter()
                .zip(codes)
                .map(|(p, cs)| PhotoCodes {
                    lamp: grid.sample(&p.lamp),
                    exposure: p.exposure,
                    codes: cs.iter().map(|s| s.mean).collect(),
                    usable: cs.iter().map(|s| std::array::from_fn(|c| with_signal(s, c))).collect(),
                })
                .collect();
            let reflectances: Vec<Vec<f64>> = settings.reflectances.iter().map(|r| grid.sample(r)).collect();
            let basis = Basis::new(kind, grid, &settings.training)?;
            let (curve, report) = joint_response::fit(grid, &reflectances, &shots, &basis, smoothness, &start, *intervals)?;
            Ok(([curve.clone(), curve.clone(), curve], Some(report)))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::photo::Format;
    use crate::calibrate::synth::{self, Layout, Sensor};
    use crate::calibrate::testdata;
    use crate::spectrum::{ChartSet, cie};

    const CORNERS: [[f64; 2]; 4] = [[20.0, 25.0], [300.0, 15.0], [310.0, 205.0], [12.0, 195.0]];

    fn chart() -> Vec<Spectrum> {
        ChartSet::Ohta.patches().iter().map(|p| p.reflectance.clone()).collect()
    }

    /// Writes a synthetic photo of the D5100 under `lamp` and returns its input description.
    fn shoot(dir: &std::path::Path, name: &str, lamp: &str, level: f64, response: ResponseCurve, format: Format) -> PhotoInput {
        let cam = testdata::camera("rawtoaces_nikon_d5100.csv");
        let lamp = cie::illuminant(lamp).unwrap();
        let t = synth::exposure_for(&cam, &lamp, &chart(), level).unwrap();
        let layout = Layout { width: 320, height: 220, corners: CORNERS };
        let sensor = Sensor { shot_noise: 0.01, read_noise: 0.002, response, seed: 3 };
        let photo = synth::photograph(&cam, &lamp, &chart(), t, &layout, &sensor).unwrap();
        let path = dir.join(format!("{name}.{}", format.extension()));
        photo.write(&path, format).unwrap();
        PhotoInput { path, lamp, exposure: t, corners: CORNERS, mosaic: None, flat_field: None }
    }

    fn settings(response: ResponseMode) -> Settings {
        Settings {
            grid: Grid::new(400.0, 720.0, 10.0).unwrap(),
            basis: BasisKind::Gaussian { n: 8 },
            smoothness: Smoothness::None,
            response,
            reflectances: chart(),
            training: Vec::new(),
            candidates: Vec::new(),
            illumination: Illumination::Even,
        }
    }

    #[test]
    fn a_synthetic_photograph_calibrates_end_to_end() {
        let dir = tempfile::tempdir().unwrap();
        let photos = [
            shoot(dir.path(), "a", "A", 0.85, ResponseCurve::Srgb, Format::Png16),
            shoot(dir.path(), "d65", "D65", 0.85, ResponseCurve::Srgb, Format::Png16),
        ];
        let cal = calibrate(&photos, &settings(ResponseMode::Greys { order: 5, per_channel: false })).unwrap();
        // The response from the greys is close to sRGB.
        for c in 0..3 {
            let rms = cal.response[c].rms_difference(&ResponseCurve::Srgb);
            assert!(rms < 0.015, "channel {c}: response RMS {rms}");
        }
        // The fit reproduces the measured patches it used.
        for ch in &cal.fit.channels {
            let rms = (ch.residuals.iter().map(|r| r * r).sum::<f64>() / ch.residuals.len() as f64).sqrt();
            assert!(rms < 0.02, "residual RMS {rms}");
        }
        // The recovered camera predicts the chart under D65 to a few percent.
        let truth = testdata::camera("rawtoaces_nikon_d5100.csv");
        let d65 = cie::illuminant("D65").unwrap();
        let want = synth::signals(&truth, &d65, &chart(), 1.0);
        let got = synth::signals(&cal.sensitivities, &d65, &chart(), 1.0);
        let k = want.iter().flatten().zip(got.iter().flatten()).map(|(w, g)| w * g).sum::<f64>() / got.iter().flatten().map(|g| g * g).sum::<f64>();
        let err: f64 = want.iter().zip(&got).map(|(w, g)| {
            let d: f64 = (0..3).map(|c| (w[c] - k * g[c]).powi(2)).sum::<f64>().sqrt();
            d / w.iter().map(|v| v * v).sum::<f64>().sqrt()
        }).sum::<f64>() / 24.0;
        assert!(err < 0.03, "mean relative RGB error under D65 {err}");
    }

    #[test]
    fn a_linear_exr_and_an_8_bit_bracket_calibrate_through_real_files() {
        let dir = tempfile::tempdir().unwrap();
        let linear = ResponseCurve::Linear { black: 0.0, saturation: 1.0 };
        let exr = shoot(dir.path(), "lin", "A", 0.85, linear.clone(), Format::Exr);
        let cal = calibrate(&[exr], &settings(ResponseMode::Given(linear))).unwrap();
        assert!(cal.photos[0].flags.iter().flatten().all(|f| *f != Flag::Clipped));
        // A ±2 EV bracket of 8-bit PNGs through an S-curve: Debevec–Malik on the patches.
        let truth = ResponseCurve::SCurve { gamma: 2.2, contrast: 0.4 };
        let mut shots = Vec::new();
        for (k, ev) in [-2.0f64, -1.0, 0.0, 1.0, 2.0].iter().enumerate() {
            let mut p = shoot(dir.path(), &format!("b{k}"), "D65", 0.5 * 2f64.powf(*ev), truth.clone(), Format::Png8);
            p.exposure = 2f64.powf(*ev);
            shots.push(p);
        }
        let cal = calibrate(&shots, &settings(ResponseMode::Bracket { smoothness: 20.0 })).unwrap();
        let rms = cal.response[1].rms_difference(&truth);
        assert!(rms < 0.02, "bracket response RMS {rms}");
    }

    /// A Bayer mosaic saved as a grey 16-bit PNG: before, it loaded with R = G = B and was
    /// "calibrated" into three curves from identical channels; now it is refused unless its
    /// pattern is declared, and then calibrates like the colour photo.
    #[test]
    fn a_mosaic_is_refused_unless_declared_and_then_demosaiced() {
        let dir = tempfile::tempdir().unwrap();
        let colour = shoot(dir.path(), "colour", "D65", 0.85, ResponseCurve::Srgb, Format::Png16);
        let raw = mosaic::mosaiced(&Photo::read(&colour.path).unwrap(), Pattern::GBRG);
        let path = dir.path().join("mosaic.png");
        raw.write(&path, Format::Png16).unwrap();
        let mut photo = PhotoInput { path, ..colour.clone() };
        let given = settings(ResponseMode::Given(ResponseCurve::Srgb));
        let err = format!("{:#}", calibrate(std::slice::from_ref(&photo), &given).unwrap_err());
        assert!(err.contains("mosaic.png") && err.contains("R = G = B") && err.contains("mosaic: {pattern: RGGB}"), "{err}");
        photo.mosaic = Some(Pattern::GBRG);
        let demosaiced = calibrate(&[photo], &given).unwrap();
        let reference = calibrate(&[colour], &given).unwrap();
        for (a, b) in demosaiced.photos[0].linear.iter().zip(&reference.photos[0].linear) {
            for c in 0..3 {
                assert!((a.mean[c] - b.mean[c]).abs() <= 0.01 * b.mean[c] + 1e-4, "{:?} vs {:?}", a.mean, b.mean);
            }
        }
    }

    /// One frame of a bracket far under-exposed: before, it aborted the whole calibration
    /// with a message about the corners; now it is dropped by name and the fit goes on.
    #[test]
    fn a_dark_frame_in_a_bracket_is_dropped_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let truth = ResponseCurve::SCurve { gamma: 2.2, contrast: 0.4 };
        let mut shots = Vec::new();
        for (k, ev) in [-10.0f64, -2.0, -1.0, 0.0, 1.0, 2.0].iter().enumerate() {
            let mut p = shoot(dir.path(), &format!("b{k}"), "D65", 0.5 * 2f64.powf(*ev), truth.clone(), Format::Png8);
            p.exposure = 2f64.powf(*ev);
            shots.push(p);
        }
        let bracket = settings(ResponseMode::Bracket { smoothness: 20.0 });
        let cal = calibrate(&shots, &bracket).unwrap();
        assert_eq!(cal.dropped.len(), 1, "{:?}", cal.dropped);
        assert!(cal.dropped[0].file.ends_with("b0.png") && cal.dropped[0].why == bracket::Unusable::TooDark, "{:?}", cal.dropped);
        assert_eq!(cal.photos.len(), 5);
        let rms = cal.response[1].rms_difference(&truth);
        assert!(rms < 0.02, "bracket response RMS {rms}");
        // With one usable frame left a bracket cannot be fitted: the error names the others.
        let err = calibrate(&[shots[0].clone(), shots[3].clone()], &bracket).unwrap_err().to_string();
        assert!(err.contains("only 1 of 2 photographs") && err.contains("b0.png (TooDark"), "{err}");
    }

    /// Corners on the board's outer edge: before, the patches were sampled across their
    /// borders and the fit degraded silently; now the corners are refined to the patch grid
    /// (recorded) and the patch values are those at the right corners.
    #[test]
    fn corners_on_the_board_edge_are_refined_and_recorded() {
        let dir = tempfile::tempdir().unwrap();
        let good = shoot(dir.path(), "edge", "D65", 0.85, ResponseCurve::Srgb, Format::Png8);
        let h = ChartLocation::new(CORNERS, 320, 220).unwrap();
        let h = h.homography();
        let edge = PhotoInput { corners: [h.to_image(-0.02, -0.05), h.to_image(1.02, -0.05), h.to_image(1.02, 1.05), h.to_image(-0.02, 1.05)], ..good.clone() };
        let given = settings(ResponseMode::Given(ResponseCurve::Srgb));
        let refined = calibrate(&[edge], &given).unwrap();
        let reference = calibrate(&[good], &given).unwrap();
        assert_eq!(reference.photos[0].refined_corners, None);
        let corners = refined.photos[0].refined_corners.expect("the corners were refined");
        assert!(corners.iter().zip(CORNERS).all(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]) < 3.0), "{corners:?}");
        for (a, b) in refined.photos[0].linear.iter().zip(&reference.photos[0].linear) {
            for c in 0..3 {
                assert!((a.mean[c] - b.mean[c]).abs() <= 0.01 * b.mean[c] + 1e-3, "{:?} vs {:?}", a.mean, b.mean);
            }
        }
    }

    /// A chart lit 10 % unevenly across (the `photograph` stage's `illumination_gradient`):
    /// the fitted gradient is the planted one and dividing it out gives the evenly lit
    /// chart's patch values.
    #[test]
    fn an_illumination_gradient_is_fitted_and_divided_out() {
        let dir = tempfile::tempdir().unwrap();
        let even = shoot(dir.path(), "even", "D65", 0.8, ResponseCurve::Srgb, Format::Png16);
        let cam = testdata::camera("rawtoaces_nikon_d5100.csv");
        let layout = Layout { width: 320, height: 220, corners: CORNERS };
        let sensor = Sensor { shot_noise: 0.01, read_noise: 0.002, response: ResponseCurve::Srgb, seed: 3 };
        let lit = synth::photograph_lit(&cam, &even.lamp, &chart(), even.exposure, &layout, &sensor, 0.1).unwrap();
        let path = dir.path().join("lit.png");
        lit.write(&path, Format::Png16).unwrap();
        let uneven = PhotoInput { path, ..even.clone() };
        let mut given = settings(ResponseMode::Given(ResponseCurve::Srgb));
        let reference = calibrate(&[even], &given).unwrap();
        let raw = calibrate(std::slice::from_ref(&uneven), &given).unwrap();
        given.illumination = Illumination::FittedGradient;
        let fitted = calibrate(&[uneven], &given).unwrap();
        let g = fitted.photos[0].illumination.unwrap();
        assert!((g.across + 0.1).abs() < 0.01 && g.down.abs() < 0.01, "{g:?}");
        let worst = |cal: &Calibration| {
            cal.photos[0].linear.iter().zip(&reference.photos[0].linear).flat_map(|(a, b)| (0..3).map(move |c| (a.mean[c] / b.mean[c] - 1.0).abs())).fold(0.0, f64::max)
        };
        assert!(worst(&raw) > 0.035 && worst(&fitted) < 0.01, "uneven {} → fitted {}", worst(&raw), worst(&fitted));
    }

    /// The same unevenly lit chart with a grey card photographed in its place under the same
    /// light (`illumination: flat_field`): dividing by it gives the evenly lit chart's patch
    /// values; a flat of another size is refused with both sizes named.
    #[test]
    fn a_flat_field_divides_out_the_light() {
        let dir = tempfile::tempdir().unwrap();
        let even = shoot(dir.path(), "even", "D65", 0.8, ResponseCurve::Srgb, Format::Png16);
        let cam = testdata::camera("rawtoaces_nikon_d5100.csv");
        let layout = Layout { width: 320, height: 220, corners: CORNERS };
        let sensor = |seed| Sensor { shot_noise: 0.01, read_noise: 0.002, response: ResponseCurve::Srgb, seed };
        let shot = |name: &str, chart: &[Spectrum], layout: &Layout, seed| {
            let path = dir.path().join(name);
            synth::photograph_lit(&cam, &even.lamp, chart, even.exposure, layout, &sensor(seed), 0.1).unwrap().write(&path, Format::Png16).unwrap();
            path
        };
        let grey = vec![Spectrum::new(vec![300.0, 900.0], vec![0.5, 0.5], crate::spectrum::Outside::Hold).unwrap(); chart::PATCHES];
        let uneven = PhotoInput { path: shot("lit.png", &chart(), &layout, 3), flat_field: Some(shot("card.png", &grey, &layout, 4)), ..even.clone() };
        let mut given = settings(ResponseMode::Given(ResponseCurve::Srgb));
        let reference = calibrate(std::slice::from_ref(&even), &given).unwrap();
        given.illumination = Illumination::FlatField;
        let flat = calibrate(std::slice::from_ref(&uneven), &given).unwrap();
        let worst = flat.photos[0].linear.iter().zip(&reference.photos[0].linear).flat_map(|(a, b)| (0..3).map(move |c| (a.mean[c] / b.mean[c] - 1.0).abs())).fold(0.0, f64::max);
        assert!(worst < 0.01, "flat-fielded patches off by {worst}");
        let wider = Layout { width: 330, height: 230, ..layout };
        let wrong = PhotoInput { flat_field: Some(shot("wider_card.png", &grey, &wider, 4)), ..uneven.clone() };
        let e = format!("{:#}", calibrate(&[wrong], &given).unwrap_err());
        assert!(e.contains("wider_card.png") && e.contains("330×230") && e.contains("320×220"), "{e}");
        let none = PhotoInput { flat_field: None, ..uneven };
        let e = format!("{:#}", calibrate(&[none], &given).unwrap_err());
        assert!(e.contains("needs a flat field"), "{e}");
    }

    #[test]
    fn clipped_patches_are_flagged_and_left_out() {
        let dir = tempfile::tempdir().unwrap();
        // Over-exposed: the brightest patch at 1.6× clipping.
        let photo = shoot(dir.path(), "hot", "A", 1.6, ResponseCurve::Gamma { gamma: 2.2 }, Format::Png8);
        let cal = calibrate(&[photo], &settings(ResponseMode::Given(ResponseCurve::Gamma { gamma: 2.2 }))).unwrap();
        let flags = &cal.photos[0].flags;
        assert_eq!(flags[18][0], Flag::Clipped, "white is clipped in red");
        assert!(flags.iter().flatten().filter(|f| **f == Flag::Clipped).count() >= 3);
        let used_red = cal.fit.channels[0].rows.len();
        assert_eq!(used_red, flags.iter().filter(|f| f[0] == Flag::Ok).count());
    }

    #[test]
    fn an_upside_down_chart_is_reported() {
        let dir = tempfile::tempdir().unwrap();
        let mut photo = shoot(dir.path(), "flip", "A", 0.85, ResponseCurve::Srgb, Format::Png8);
        photo.corners = [CORNERS[2], CORNERS[3], CORNERS[0], CORNERS[1]];
        let err = calibrate(&[photo], &settings(ResponseMode::Given(ResponseCurve::Srgb))).unwrap_err().to_string();
        assert!(err.contains("rotated by 180°"), "{err}");
    }

    #[test]
    fn a_lamp_that_does_not_cover_the_grid_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let mut photo = shoot(dir.path(), "narrow", "A", 0.85, ResponseCurve::Srgb, Format::Png8);
        photo.lamp = Spectrum::new(vec![450.0, 650.0], vec![1.0, 1.0], crate::spectrum::Outside::Zero).unwrap();
        let err = calibrate(&[photo], &settings(ResponseMode::Given(ResponseCurve::Srgb))).unwrap_err().to_string();
        assert!(err.contains("tabulated over 450–650 nm") && err.contains("400–720"), "{err}");
    }

    /// With `basis: auto` and the joint response, the curve is fitted with the basis the
    /// selection chose, not the first candidate: the result is the one that basis gives
    /// when it is asked for directly.
    #[test]
    fn the_joint_response_uses_the_basis_auto_chose() {
        use crate::calibrate::accuracy::{Trial, photographs_through};
        use crate::calibrate::model_selection::Candidate;
        let truth = testdata::camera("rawtoaces_nikon_d5100.csv");
        let lamps = [cie::illuminant("A").unwrap(), cie::illuminant("D65").unwrap()];
        let trial = Trial { truth: &truth, lamps: &lamps, reflectances: &chart(), noise: 0.005, seed: 5 };
        let (inputs, images) = photographs_through(&trial, &ResponseCurve::SCurve { gamma: 2.2, contrast: 0.4 }).unwrap();
        let fine = Candidate { basis: BasisKind::Fine { step_nm: 10.0 }, smoothness: Smoothness::CrossValidated };
        let boxes = Candidate { basis: BasisKind::Boxes { n: 4 }, smoothness: Smoothness::None };
        let joint = ResponseMode::Joint { intervals: 8 };
        let auto = Settings { basis: boxes.basis.clone(), candidates: vec![boxes, fine.clone()], ..settings(joint.clone()) };
        let chosen = calibrate_images(&inputs, images.clone(), &auto).unwrap();
        assert_eq!(chosen.basis, fine.basis, "the test needs the selection to choose another basis than the first");
        let direct = calibrate_images(&inputs, images, &Settings { basis: fine.basis, smoothness: fine.smoothness, ..settings(joint) }).unwrap();
        assert_eq!(chosen.response, direct.response);
        assert_eq!(chosen.fit.channels[1].curve, direct.fit.channels[1].curve);
    }
}
