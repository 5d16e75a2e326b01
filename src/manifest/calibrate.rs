//! The `photograph:` and `calibrate:` sections.
//!
//! ```yaml
//! photograph:                      # a synthetic chart photograph through a known camera
//!   camera: ../data/cameras/rawtoaces_nikon_d5100.csv
//!   lamps: [A, D65]                # names in `spectra:`; one photograph each
//!   chart: ohta
//!   white_level: 0.85              # exposure: brightest patch value, fraction of clipping
//!   bracket_ev: [0]                # extra exposures per lamp, in stops
//!   noise: {shot: 0.005, read: 0.001}
//!   response: srgb                 # linear / srgb / {gamma: {gamma: 2.2}} / {s_curve: {gamma: 2.2, contrast: 0.4}}
//!   format: png16                  # png8 / png16 / tiff16 / exr
//!   size: [480, 330]
//!   seed: 1
//!   scene: {truth: {scene.materials.ball.phong.exponent: 180}, spp: 1024}   # also the scene: `super::scene_photo`
//!   illumination_gradient: 0.1     # light 10 % brighter at the chart's left edge than its right (even by default)
//! calibrate:
//!   photos: photograph             # or {files: [{file: a.png, lamp: A, exposure: 1.0, corners: [[x,y] ×4]}]}
//!                                  #   a raw mosaic saved as one channel: add mosaic: {pattern: RGGB} (BGGR, GRBG, GBRG)
//!                                  #   camera raw files (.dng, .cr2, .nef, ...) are read as they are: response: {given: linear}
//!   chart: ohta                    # or babelcolor, or {csv: my_chart.csv}: your chart's 24 measured spectra
//!   response: {greys: {order: 5}}  # {given: srgb} / {bracket: {smoothness: 20}}
//!                                  # or {joint: {intervals: 8}}: from every patch jointly with the sensitivities
//!                                  #   (a monotone spline, shared by the channels; with `basis: auto`, fitted with the basis chosen)
//!   basis: {prior: {components: 2, cameras: ../data/cameras}}   # {boxes: {n: 9}} / {gaussian: {n: 8}} / {fine: {step_nm: 10}}
//!                                  # / {prior_residual: {components: 2, step_nm: 10, cameras: ../data/cameras}}: the prior
//!                                  #   plus a smooth residual every step_nm (cross-validated weight, smoothness default
//!                                  #   cross_validated), for cameras unlike the training set / auto: chosen by the data
//!                                  # a prior leaves out the photographed camera's near-twins: exclude_within: 0.05 (default),
//!                                  # and files by name: exclude: [FILE] (a name not in the directory is an error)
//!   smoothness: none               # cross_validated / {fixed: {tau: 1e-4}}
//!   wavelengths: [400, 720, 10]
//!   reference_camera: ../data/cameras/rawtoaces_nikon_d5100.csv   # optional, report only
//!   illumination: fitted_gradient  # divide out a linear light gradient fitted from within-patch slopes (`even` by default),
//!                                  # or flat_field: divide by each photo's `flat_field: FILE` (a grey card in the chart's place)
//! calibration_accuracy:            # every camera of a directory recovered in turn (`stages::calibration_accuracy`)
//!   cameras: ../data/cameras
//!   chart: ohta
//!   noise: [0, 0.005, 0.02]        # σ, fraction of the largest patch value
//!   bases: [{boxes: {n: 9}}, {prior_residual: {components: 2, step_nm: 10}}]
//!   lamp_sets: [[A], [A, D65]]
//!   evaluate: D65
//!   wavelengths: [400, 720, 10]    # the solve grid, and the range curve errors are measured over
//!   photographed:                  # the evaluations that do not flatter: photographed, family left out / synthetic
//!     noise: 0.005
//!     lamps: [A, D65]
//!     wider_grids: [[380, 780, 10]]   # also fit on these grids (each containing `wavelengths`' range),
//!                                  #   curve errors still over `wavelengths`' range: a camera with light
//!                                  #   beyond 720 nm needs a grid that reaches it (`calibrate::accuracy`)
//!     bracket_ev: [0, -2]          # exposures per lamp in stops ([0] by default)
//!     response: {joint: {}}        # as calibrate.response; {given: srgb} (the photographs' curve) by default
//! ```
//!
//! Ranges: a photograph's `size` is at least 60 × 40 (a readable chart) and within the
//! image limits ([`super::check::MAX_IMAGE_PIXELS`]); `white_level` is positive, noise ≥ 0,
//! `lamps` and `bracket_ev` not empty (the photographed evaluations' `bracket_ev` within
//! −10 … 3 stops, two at least for `response: {bracket: …}`). A solve grid `[first, last, step]` has
//! `first < last`, `step > 0`, a whole number of steps and at most [`MAX_GRID_SAMPLES`]
//! samples; every lamp covers it. `greys: {order}` is 1–5, `joint: {intervals}` 2–16, a
//! bracket's smoothness ≥ 0, a
//! basis fits the grid (`boxes` fewer than its samples, `gaussian` 2 up to its samples, a
//! prior fewer components than training cameras, a `fine` or `prior_residual` step a
//! multiple of the grid step that divides its range), and the files and camera directories
//! exist and read.

use serde::{Deserialize, Serialize};
use serde_saphyr::{Location, Spanned};

use super::chart::ChartSource;
use super::check::{Check, CheckCx};
use super::reads::Reads;
use crate::calibrate::basis::{Basis, BasisKind};
use crate::calibrate::calibration::Illumination;
use crate::calibrate::cameras::{LeftOut, distance};
use crate::calibrate::grid::Grid;
use crate::calibrate::model_selection::{Candidate, default_candidates};
use crate::calibrate::photo::Format;
use crate::calibrate::response::ResponseCurve;
use crate::spectrum::{ChartSet, Sensitivities};

/// A known response curve, as written in a manifest.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ResponseSpec {
    /// Linear with black level 0 and saturation at the largest code.
    Linear,
    /// Linear with a black level and a saturation code value.
    LinearRaw {
        /// Code value of no light.
        black: f64,
        /// Code value at which the sensor clips.
        saturation: f64,
    },
    /// The sRGB curve.
    Srgb,
    /// A pure power law.
    Gamma {
        /// γ.
        gamma: f64,
    },
    /// A filmic S-curve (synthetic photographs).
    SCurve {
        /// γ of the power law.
        gamma: f64,
        /// Contrast α, 0 ≤ α < 1.
        contrast: f64,
    },
}

/// Sensor noise of a synthetic photograph (fractions of the clipping signal).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// Shot noise σ at full scale (σ² = shot² · x).
    #[serde(default)]
    pub shot: f64,
    /// Read noise σ.
    #[serde(default)]
    pub read: f64,
}

/// The `photograph:` section: a synthetic photograph of the chart.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PhotographSection {
    /// The true camera: a `wavelength_nm,r,g,b` CSV (relative to the manifest).
    pub camera: Spanned<String>,
    /// Lamps (names in `spectra:`), one photograph (or bracket) each.
    pub lamps: Vec<Spanned<String>>,
    /// Which chart reflectances to photograph.
    #[serde(default = "default_chart_source")]
    pub chart: ChartSource,
    /// The brightest patch value as a fraction of clipping, at 0 EV.
    #[serde(default = "default_white_level")]
    pub white_level: f64,
    /// Exposure offsets in stops (a bracket); `[0]` by default.
    #[serde(default = "default_bracket")]
    pub bracket_ev: Vec<f64>,
    /// Sensor noise.
    #[serde(default = "default_noise")]
    pub noise: NoiseSpec,
    /// The response curve.
    pub response: ResponseSpec,
    /// The file format.
    #[serde(default = "default_format")]
    pub format: Format,
    /// Image width and height (pixels).
    #[serde(default = "default_size")]
    pub size: [usize; 2],
    /// Seed of the noise.
    #[serde(default)]
    pub seed: u64,
    /// A photograph of the scene as well (`super::scene_photo`).
    #[serde(default)]
    pub scene: Option<super::scene_photo::ScenePhotoSection>,
    /// Light falling across the chart's width by this fraction (0.1: 10 % brighter at the
    /// left edge than at the right), 0 ≤ g < 1; even by default.
    #[serde(default)]
    pub illumination_gradient: f64,
}

/// One real photograph given to the calibration.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PhotoFile {
    /// The image (relative to the manifest).
    pub file: Spanned<String>,
    /// The lamp (a name in `spectra:`).
    pub lamp: Spanned<String>,
    /// Relative exposure (time × gain); photos under different lamps must share a scale.
    #[serde(default = "default_exposure")]
    pub exposure: f64,
    /// The patch grid's outer corners (pixels): by dark skin, bluish green, black, white.
    pub corners: Spanned<[[f64; 2]; 4]>,
    /// The file is a raw Bayer mosaic saved as one channel: demosaic it (bilinear).
    #[serde(default)]
    pub mosaic: Option<MosaicSpec>,
    /// A grey card photographed in the chart's place (relative to the manifest), with
    /// `illumination: flat_field`.
    #[serde(default)]
    pub flat_field: Option<Spanned<String>>,
}

/// The `mosaic:` entry of a photo file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MosaicSpec {
    /// The colours of the top-left 2 × 2 cell, left to right, top to bottom.
    pub pattern: crate::calibrate::mosaic::Pattern,
}

/// Where the calibration's photographs come from.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum PhotoSource {
    /// The `photograph:` stage's files (their lamps, exposures and corners are what the
    /// photographer would know; the camera is not passed on).
    Photograph,
    /// Files on disk.
    Files(Vec<PhotoFile>),
}

/// The `basis:` entry.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum BasisSpec {
    /// N boxes.
    Boxes {
        /// N.
        n: usize,
    },
    /// N Gaussians.
    Gaussian {
        /// N.
        n: usize,
    },
    /// Piecewise linear every `step_nm`.
    Fine {
        /// Knot spacing (nm).
        step_nm: f64,
    },
    /// PCA of measured cameras.
    Prior {
        /// Components beside the mean.
        components: usize,
        /// A directory of camera CSVs (relative to the manifest).
        cameras: Spanned<String>,
        /// File names in it to leave out by hand.
        #[serde(default)]
        exclude: Vec<Spanned<String>>,
        /// Leave out every camera within this [distance](crate::calibrate::cameras::distance)
        /// of the photographed camera, when it is known (`photos: photograph`'s camera, or
        /// `reference_camera`).
        #[serde(default = "default_twin_distance")]
        exclude_within: f64,
    },
    /// The prior plus a smooth residual every `step_nm` (`calibrate::basis`): a camera the
    /// training set cannot represent gets a smooth correction instead of training shapes.
    PriorResidual {
        /// Components beside the mean.
        components: usize,
        /// Knot spacing of the residual (nm).
        step_nm: f64,
        /// A directory of camera CSVs (relative to the manifest).
        cameras: Spanned<String>,
        /// File names in it to leave out by hand.
        #[serde(default)]
        exclude: Vec<Spanned<String>>,
        /// Leave out every camera within this distance of the photographed camera, as for
        /// the prior.
        #[serde(default = "default_twin_distance")]
        exclude_within: f64,
    },
    /// The basis chosen by the data (`calibrate::model_selection`): nine boxes, eight
    /// Gaussians, fine 10 nm with cross-validated smoothness and, with `cameras`, the prior
    /// with 2 and 5 components and the prior (2) plus a 10 nm residual, each fitted and
    /// scored by held-out prediction.
    Auto {
        /// A directory of camera CSVs for the prior candidates (none: no prior candidates).
        #[serde(default)]
        cameras: Option<Spanned<String>>,
        /// File names in it to leave out by hand.
        #[serde(default)]
        exclude: Vec<Spanned<String>>,
        /// Leave out every camera within this distance of the photographed camera, as for
        /// the prior.
        #[serde(default = "default_twin_distance")]
        exclude_within: f64,
    },
}

/// A prior's camera directory, the file names it leaves out by hand, and the distance
/// within which it leaves out the photographed camera's twins ([`BasisSpec::cameras`]).
pub type PriorCameras<'a> = (&'a Spanned<String>, &'a [Spanned<String>], f64);

/// The `response:` entry of `calibrate:`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ResponseModeSpec {
    /// Known.
    Given(ResponseSpec),
    /// From the six greys of the first photograph.
    Greys {
        /// Polynomial degree (1–5).
        #[serde(default = "default_order")]
        order: usize,
        /// A curve per channel instead of one shared.
        #[serde(default)]
        per_channel: bool,
    },
    /// Debevec–Malik from a bracket.
    Bracket {
        /// Smoothness weight.
        #[serde(default = "default_dm_smoothness")]
        smoothness: f64,
    },
    /// From every patch, jointly with the sensitivities.
    Joint {
        /// Spline intervals (2–16).
        #[serde(default = "default_intervals")]
        intervals: usize,
    },
}

impl ResponseModeSpec {
    /// The calibration's response mode this entry asks for.
    pub fn mode(&self) -> crate::calibrate::calibration::ResponseMode {
        use crate::calibrate::calibration::ResponseMode;
        match self {
            ResponseModeSpec::Given(r) => ResponseMode::Given(r.curve()),
            ResponseModeSpec::Greys { order, per_channel } => ResponseMode::Greys { order: *order, per_channel: *per_channel },
            ResponseModeSpec::Bracket { smoothness } => ResponseMode::Bracket { smoothness: *smoothness },
            ResponseModeSpec::Joint { intervals } => ResponseMode::Joint { intervals: *intervals },
        }
    }
}

/// The `calibrate:` section.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrateSection {
    /// The photographs.
    pub photos: PhotoSource,
    /// The chart's reflectances: a set, or the user's measured chart.
    #[serde(default = "default_chart_source")]
    pub chart: ChartSource,
    /// How to find the response curve.
    pub response: ResponseModeSpec,
    /// The sensitivity basis.
    pub basis: BasisSpec,
    /// Smoothness regularisation (default: cross-validated for `fine`, none otherwise).
    #[serde(default)]
    pub smoothness: Option<crate::calibrate::sensitivity_fit::Smoothness>,
    /// A camera CSV to compare the result with in the report (never used by the fit).
    #[serde(default)]
    pub reference_camera: Option<Spanned<String>>,
    /// First, last and step wavelength of the solve grid (nm); 400, 720, 10 by default.
    #[serde(default)]
    pub wavelengths: Option<Spanned<[f64; 3]>>,
    /// `fitted_gradient`: fit the light's gradient across the chart and divide it out;
    /// `even` by default.
    #[serde(default)]
    pub illumination: crate::calibrate::calibration::Illumination,
}

fn default_twin_distance() -> f64 {
    crate::calibrate::cameras::TWIN_DISTANCE
}
fn default_chart_source() -> ChartSource {
    ChartSource::Ohta
}
fn default_chart() -> ChartSet {
    ChartSet::Ohta
}
fn default_white_level() -> f64 {
    0.85
}
fn default_bracket() -> Vec<f64> {
    vec![0.0]
}
fn default_noise() -> NoiseSpec {
    NoiseSpec { shot: 0.0, read: 0.0 }
}
fn default_format() -> Format {
    Format::Png16
}
fn default_size() -> [usize; 2] {
    [480, 330]
}
fn default_exposure() -> f64 {
    1.0
}
fn default_order() -> usize {
    5
}
fn default_intervals() -> usize {
    8
}
fn default_dm_smoothness() -> f64 {
    20.0
}

/// The `calibration_accuracy:` section: leave-one-camera-out recovery of every camera in a
/// directory, for each noise level, basis and set of lamps.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AccuracySection {
    /// A directory of camera CSVs (relative to the manifest): each is the truth in turn, and
    /// the others are the prior's training set.
    pub cameras: Spanned<String>,
    /// The chart.
    #[serde(default = "default_chart")]
    pub chart: ChartSet,
    /// Noise σ as fractions of the largest patch value.
    pub noise: Vec<f64>,
    /// Bases to compare (the prior's training cameras are the other cameras).
    pub bases: Vec<crate::calibrate::basis::BasisKind>,
    /// Sets of lamps (names in `spectra:`), one photograph per lamp.
    pub lamp_sets: Vec<Vec<Spanned<String>>>,
    /// The lamp under which predictions are evaluated (a name in `spectra:`).
    pub evaluate: Spanned<String>,
    /// Solve grid, as in `calibrate:`.
    #[serde(default)]
    pub wavelengths: Option<Spanned<[f64; 3]>>,
    /// The evaluations that do not flatter (issue 14): photographed cameras with their
    /// family left out of the prior, and synthetic cameras unlike any measured one.
    #[serde(default)]
    pub photographed: Option<PhotographedSpec>,
}

/// `calibration_accuracy.photographed:`: every camera photographed as the `photograph` stage
/// does (8-bit sRGB, perspective) and calibrated with the section's bases, for two sets:
/// each camera of `cameras` with its family (same maker, or curves within 5 %) left out of
/// the prior, and the synthetic out-of-family cameras of `calibrate::synthetic_cameras`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PhotographedSpec {
    /// Shot noise σ at full scale (read noise is a tenth of it); 0.005 by default.
    #[serde(default = "default_photographed_noise")]
    pub noise: f64,
    /// Lamps (names in `spectra:`), one photograph per lamp and exposure.
    pub lamps: Vec<Spanned<String>>,
    /// More solve grids `[first, last, step]` to fit the same photographs on, each
    /// containing the section's `wavelengths` range, over which the curve errors are still
    /// measured (a camera with signal beyond that range needs a grid that reaches it; see
    /// `calibrate::accuracy`). None by default.
    #[serde(default)]
    pub wider_grids: Vec<Spanned<[f64; 3]>>,
    /// Exposures per lamp in stops (0: the brightest patch at the `photograph` stage's white
    /// level); `[0]` by default. A bracket such as `[0, -2]` puts the dark patches at the low
    /// codes a response fit needs.
    #[serde(default = "single_exposure")]
    pub bracket_ev: Vec<f64>,
    /// How the calibrations find the response curve, as `calibrate.response`; the sRGB
    /// curve (the photographs' own) given by default.
    #[serde(default = "given_srgb")]
    pub response: ResponseModeSpec,
}

fn single_exposure() -> Vec<f64> {
    vec![0.0]
}

fn given_srgb() -> ResponseModeSpec {
    ResponseModeSpec::Given(ResponseSpec::Srgb)
}

fn default_photographed_noise() -> f64 {
    0.005
}

/// Most samples of a solve grid: the fit's matrices grow with their square, and 10,000
/// samples is 0.03 nm over the visible range, far finer than any camera data.
pub const MAX_GRID_SAMPLES: f64 = 10_000.0;

/// The solve grid `[first, last, step]` (400, 720, 10 by default), or why it is not one.
pub fn solve_grid(wavelengths: Option<&Spanned<[f64; 3]>>) -> Result<Grid, String> {
    let [first, last, step] = wavelengths.map_or([400.0, 720.0, 10.0], |w| w.value);
    // Bounded before the grid allocates its samples.
    if (last - first) / step > MAX_GRID_SAMPLES {
        return Err(format!("wavelength grid {first}–{last} nm every {step} nm has more than {MAX_GRID_SAMPLES} samples; use a coarser step"));
    }
    Grid::new(first, last, step).map_err(|e| format!("{e:#}"))
}

impl ResponseSpec {
    /// The response curve this entry describes.
    pub fn curve(&self) -> ResponseCurve {
        match *self {
            ResponseSpec::Linear => ResponseCurve::Linear { black: 0.0, saturation: 1.0 },
            ResponseSpec::LinearRaw { black, saturation } => ResponseCurve::Linear { black, saturation },
            ResponseSpec::Srgb => ResponseCurve::Srgb,
            ResponseSpec::Gamma { gamma } => ResponseCurve::Gamma { gamma },
            ResponseSpec::SCurve { gamma, contrast } => ResponseCurve::SCurve { gamma, contrast },
        }
    }
}

impl BasisSpec {
    /// The basis kind this entry asks for; `None` for `auto`, whose candidates are
    /// [`Self::candidates`].
    pub fn kind(&self) -> Option<BasisKind> {
        match self {
            BasisSpec::Boxes { n } => Some(BasisKind::Boxes { n: *n }),
            BasisSpec::Gaussian { n } => Some(BasisKind::Gaussian { n: *n }),
            BasisSpec::Fine { step_nm } => Some(BasisKind::Fine { step_nm: *step_nm }),
            BasisSpec::Prior { components, .. } => Some(BasisKind::Prior { components: *components }),
            BasisSpec::PriorResidual { components, step_nm, .. } => Some(BasisKind::PriorResidual { components: *components, step_nm: *step_nm }),
            BasisSpec::Auto { .. } => None,
        }
    }

    /// The candidates `auto` chooses among with `training` cameras; none for a fixed basis.
    pub fn candidates(&self, training: usize) -> Vec<Candidate> {
        match self {
            BasisSpec::Auto { .. } => default_candidates(training),
            _ => Vec::new(),
        }
    }

    /// The directory of training cameras this basis reads, its `exclude` names and
    /// `exclude_within`; `None` for the bases that need no cameras (and `auto` without them).
    pub fn cameras(&self) -> Option<PriorCameras<'_>> {
        match self {
            BasisSpec::Prior { cameras, exclude, exclude_within, .. }
            | BasisSpec::PriorResidual { cameras, exclude, exclude_within, .. }
            | BasisSpec::Auto { cameras: Some(cameras), exclude, exclude_within } => Some((cameras, exclude, *exclude_within)),
            _ => None,
        }
    }

    /// The prior's training cameras (none for the other kinds, and for `auto` without
    /// `cameras`): every camera CSV of its
    /// directory, read, but those `exclude` names and those within `exclude_within` of
    /// `truth` (the photographed camera, when known, with the grid the distance is measured
    /// on). A name in `exclude` that is not a file
    /// there is an error at the name, with the closest file name.
    pub fn training(&self, reads: &mut Reads, truth: Option<(&Sensitivities, &Grid)>) -> Result<Training, (Option<Location>, String)> {
        let Some((cameras, exclude, exclude_within)) = self.cameras() else {
            return Ok(Training::default());
        };
        let files = reads.camera_files(&cameras.value).map_err(|e| (Some(cameras.referenced), e))?;
        let names: Vec<String> = files.iter().map(|f| f.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned())).collect();
        if let Some(e) = exclude.iter().find(|e| !names.contains(&e.value)) {
            let closest = names.iter().max_by(|a, b| strsim::jaro_winkler(&e.value, a).total_cmp(&strsim::jaro_winkler(&e.value, b)));
            let hint = closest.map(|c| format!("; did you mean {c:?}?")).unwrap_or_default();
            return Err((Some(e.referenced), format!("`exclude` names {:?}, which is not a camera file of {}{hint}", e.value, cameras.value)));
        }
        let mut training = Training::default();
        for (file, name) in files.iter().zip(names) {
            if exclude.iter().any(|e| e.value == name) {
                training.left_out.push(LeftOut { file: name, distance: None });
                continue;
            }
            let camera = Sensitivities::read_csv(file).map_err(|e| (None, format!("{e:#}")))?;
            match truth.map(|(t, grid)| distance(t, &camera, grid)) {
                Some(d) if d <= exclude_within => training.left_out.push(LeftOut { file: name, distance: Some(d) }),
                _ => training.cameras.push(camera),
            }
        }
        Ok(training)
    }
}

/// A prior's training set and the camera files left out of it.
#[derive(Debug, Default)]
pub struct Training {
    /// The cameras kept.
    pub cameras: Vec<Sensitivities>,
    /// The files left out, by name or by their distance from the photographed camera.
    pub left_out: Vec<LeftOut>,
}

impl CalibrateSection {
    /// The photographed camera's true sensitivities, when the manifest knows them: the
    /// `photograph` stage's camera with `photos: photograph`, else `reference_camera`. Read
    /// quietly: the sections' own checks report a file that does not read.
    pub fn truth(&self, photograph: Option<&PhotographSection>, reads: &mut Reads) -> Option<Sensitivities> {
        let file = match (&self.photos, photograph) {
            (PhotoSource::Photograph, Some(p)) => &p.camera,
            _ => self.reference_camera.as_ref()?,
        };
        Sensitivities::read_csv(&reads.file(&file.value).ok()?).ok()
    }
}

/// Checks that a basis of `kind` (with `training` cameras) fits `grid`; an error at `path`
/// otherwise.
fn check_basis(cx: &mut CheckCx, path: &str, kind: &BasisKind, grid: &Grid, training: &[Sensitivities]) {
    // More Gaussians than samples cannot be told apart (and would allocate without bound).
    if let BasisKind::Gaussian { n } = kind
        && *n > grid.len()
    {
        cx.error_path(path, format!("{path}: `gaussian: {{n: {n}}}` needs n ≤ {} (the grid's sample count)", grid.len()));
    } else if let Err(e) = Basis::new(kind, grid, training) {
        cx.error_path(path, format!("{path}: {e:#}"));
    }
}

/// Checks that the lamp `name` (when loaded) covers `grid`.
/// Checks a `response:` entry at `path`.
fn check_response(cx: &mut CheckCx, path: &str, response: &ResponseModeSpec) {
    match response {
        ResponseModeSpec::Given(r) => {
            if let Err(e) = r.curve().validate() {
                cx.error_path(path, format!("{path}: {e:#}"));
            }
        }
        ResponseModeSpec::Greys { order, .. } => {
            if !(1..=5).contains(order) {
                cx.error_path(&format!("{path}.greys.order"), format!("{path}: `greys: {{order: {order}}}` must be 1 … 5 (six grey patches)"));
            }
        }
        ResponseModeSpec::Bracket { smoothness } => {
            cx.non_negative(&format!("{path}.bracket.smoothness"), *smoothness);
        }
        ResponseModeSpec::Joint { intervals } => {
            let allowed = crate::calibrate::joint_response::INTERVALS;
            if !allowed.contains(intervals) {
                cx.error_path(
                    &format!("{path}.joint.intervals"),
                    format!("{path}: `joint: {{intervals: {intervals}}}` must be {} … {} (spline intervals over the code range)", allowed.start(), allowed.end()),
                );
            }
        }
    }
}

fn check_covered(cx: &mut CheckCx, name: &Spanned<String>, grid: &Grid, what: &str) {
    if let Some(lamp) = cx.spectrum(&name.value)
        && let Err(e) = grid.check_covered(lamp, &format!("{what} {:?}", name.value))
    {
        cx.error(name, format!("{e:#}"));
    }
}

impl Check for PhotographSection {
    fn check(&self, cx: &mut CheckCx) {
        cx.sensitivities(&self.camera, "photograph.camera");
        self.chart.check("photograph", cx);
        if cx.not_empty("photograph.lamps", &self.lamps, "one lamp at least") {
            for lamp in &self.lamps {
                cx.spectrum_ref(lamp);
            }
        }
        cx.positive("photograph.white_level", self.white_level);
        if !(0.0..1.0).contains(&self.illumination_gradient) {
            cx.error_path("photograph.illumination_gradient", format!("photograph.illumination_gradient: {} must be ≥ 0 and < 1 (0.1 is 10 % across the chart)", self.illumination_gradient));
        }
        cx.not_empty("photograph.bracket_ev", &self.bracket_ev, "one value at least (0 for a single photograph)");
        cx.non_negative("photograph.noise.shot", self.noise.shot);
        cx.non_negative("photograph.noise.read", self.noise.read);
        if let Err(e) = self.response.curve().validate() {
            cx.error_path("photograph.response", format!("photograph.response: {e:#}"));
        }
        let [w, h] = self.size.map(|s| s as u64);
        cx.image_size("photograph.size", [w, h], [60, 40]);
    }
}

impl CalibrateSection {
    /// Checks this section; `photograph` is the manifest's, whose lamps the calibration
    /// takes with `photos: photograph`.
    pub fn check_with(&self, photograph: Option<&PhotographSection>, cx: &mut CheckCx) {
        let grid = match solve_grid(self.wavelengths.as_ref()) {
            Ok(grid) => Some(grid),
            Err(e) => {
                cx.error_path("calibrate.wavelengths", format!("calibrate.wavelengths: {e}"));
                None
            }
        };
        let truth = self.truth(photograph, cx.reads());
        match self.basis.training(cx.reads(), truth.as_ref().zip(grid.as_ref())) {
            Ok(training) => {
                if let Some(grid) = &grid {
                    let kinds = match self.basis.kind() {
                        Some(kind) => vec![kind],
                        None => self.basis.candidates(training.cameras.len()).into_iter().map(|c| c.basis).collect(),
                    };
                    for kind in &kinds {
                        check_basis(cx, "calibrate.basis", kind, grid, &training.cameras);
                    }
                }
            }
            Err((Some(at), e)) => cx.error_at(&at, format!("calibrate.basis: {e}")),
            Err((None, e)) => cx.error_path("calibrate.basis", format!("calibrate.basis: {e}")),
        }
        check_response(cx, "calibrate.response", &self.response);
        if let Some(crate::calibrate::sensitivity_fit::Smoothness::Fixed { tau }) = &self.smoothness {
            cx.non_negative("calibrate.smoothness.fixed.tau", *tau);
        }
        if let Some(f) = &self.reference_camera {
            cx.sensitivities(f, "calibrate.reference_camera");
        }
        self.chart.check("calibrate", cx);
        match &self.photos {
            PhotoSource::Files(list) => {
                cx.not_empty("calibrate.photos.files", list, "one photograph at least");
                for (i, f) in list.iter().enumerate() {
                    cx.file(&f.file);
                    cx.positive(&format!("calibrate.photos.files.{i}.exposure"), f.exposure);
                    self.check_raw(i, f, cx);
                    match (&f.flat_field, self.illumination) {
                        (Some(flat), Illumination::FlatField) => {
                            cx.file(flat);
                        }
                        (Some(flat), _) => cx.error(flat, format!("calibrate.photos.files.{i}.flat_field: a flat field is used with `illumination: flat_field`; set it or remove this")),
                        (None, Illumination::FlatField) => cx.error(&f.file, format!("calibrate.photos.files.{i}: `illumination: flat_field` needs `flat_field: FILE` for every photograph (a grey card in the chart's place)")),
                        (None, _) => {}
                    }
                    if cx.spectrum_ref(&f.lamp)
                        && let Some(grid) = &grid
                    {
                        check_covered(cx, &f.lamp, grid, "calibrate: the lamp");
                    }
                }
            }
            PhotoSource::Photograph => {
                if self.illumination == Illumination::FlatField {
                    cx.error_path("calibrate.illumination", "calibrate.illumination: `flat_field` needs photographs with their flat fields (`photos: {files: [{file, flat_field, ...}]}`); the `photograph` stage does not shoot grey cards, use `fitted_gradient`");
                }
                if let (Some(grid), Some(p)) = (&grid, photograph) {
                    for lamp in &p.lamps {
                        check_covered(cx, lamp, grid, "calibrate: the lamp");
                    }
                }
            }
        }
    }
}

impl CalibrateSection {
    /// A camera raw file is linear once its levels are applied and carries its own CFA
    /// pattern ([`crate::calibrate::raw`]), so a fitted response or a declared mosaic
    /// would contradict it.
    fn check_raw(&self, i: usize, f: &PhotoFile, cx: &mut CheckCx) {
        if !crate::calibrate::raw::is_raw(std::path::Path::new(&f.file.value)) {
            return;
        }
        if !matches!(&self.response, ResponseModeSpec::Given(ResponseSpec::Linear)) {
            cx.error_path(
                "calibrate.response",
                format!("calibrate.response: {} is a camera raw file, linear once its black and white levels are applied; write `response: {{given: linear}}`", f.file.value),
            );
        }
        if f.mosaic.is_some() {
            cx.error_path(
                &format!("calibrate.photos.files.{i}.mosaic"),
                format!("calibrate.photos.files.{i}.mosaic: {} is a camera raw file, which carries its own CFA pattern; remove `mosaic:`", f.file.value),
            );
        }
    }
}

impl Check for AccuracySection {
    fn check(&self, cx: &mut CheckCx) {
        let cameras = match cx.reads().camera_files(&self.cameras.value) {
            Ok(files) => files.iter().map(|f| Sensitivities::read_csv(f).map_err(|e| format!("{e:#}"))).collect::<Result<Vec<_>, _>>(),
            Err(e) => Err(e),
        };
        let cameras = match cameras {
            Ok(c) if c.len() < 2 => {
                cx.error(&self.cameras, format!("calibration_accuracy: {} has {} camera file(s); leave-one-out needs two at least", self.cameras.value, c.len()));
                None
            }
            Ok(c) => Some(c),
            Err(e) => {
                cx.error(&self.cameras, format!("calibration_accuracy.cameras: {e}"));
                None
            }
        };
        cx.not_empty("calibration_accuracy.noise", &self.noise, "one noise level at least");
        for (i, n) in self.noise.iter().enumerate() {
            cx.non_negative(&format!("calibration_accuracy.noise.{i}"), *n);
        }
        let grid = match solve_grid(self.wavelengths.as_ref()) {
            Ok(grid) => Some(grid),
            Err(e) => {
                cx.error_path("calibration_accuracy.wavelengths", format!("calibration_accuracy.wavelengths: {e}"));
                None
            }
        };
        if cx.not_empty("calibration_accuracy.lamp_sets", &self.lamp_sets, "one set of lamps at least") {
            for (i, set) in self.lamp_sets.iter().enumerate() {
                cx.not_empty(&format!("calibration_accuracy.lamp_sets.{i}"), set, "one lamp at least");
                for name in set {
                    if cx.spectrum_ref(name)
                        && let Some(grid) = &grid
                    {
                        check_covered(cx, name, grid, "calibration_accuracy: the lamp");
                    }
                }
            }
        }
        cx.spectrum_ref(&self.evaluate);
        if let Some(ph) = &self.photographed {
            cx.non_negative("calibration_accuracy.photographed.noise", ph.noise);
            cx.not_empty("calibration_accuracy.photographed.lamps", &ph.lamps, "one lamp at least");
            if cx.not_empty("calibration_accuracy.photographed.bracket_ev", &ph.bracket_ev, "one value at least (0 for a single photograph per lamp)") {
                for (i, ev) in ph.bracket_ev.iter().enumerate() {
                    if !(-10.0..=3.0).contains(ev) {
                        cx.error_path(&format!("calibration_accuracy.photographed.bracket_ev.{i}"), format!("calibration_accuracy.photographed.bracket_ev.{i} = {ev}; it must be −10 … 3 stops from the exposure that puts the white patch at 85 % of clipping"));
                    }
                }
            }
            check_response(cx, "calibration_accuracy.photographed.response", &ph.response);
            if matches!(ph.response, ResponseModeSpec::Bracket { .. }) && ph.bracket_ev.len() < 2 {
                cx.error_path("calibration_accuracy.photographed.response", "calibration_accuracy.photographed.response: `bracket` needs two exposures per lamp at least; give them in `bracket_ev`");
            }
            for name in &ph.lamps {
                if cx.spectrum_ref(name)
                    && let Some(grid) = &grid
                {
                    check_covered(cx, name, grid, "calibration_accuracy.photographed: the lamp");
                }
            }
            for (i, w) in ph.wider_grids.iter().enumerate() {
                let path = format!("calibration_accuracy.photographed.wider_grids.{i}");
                let wide = match solve_grid(Some(w)) {
                    Ok(g) => g,
                    Err(e) => {
                        cx.error(w, format!("{path}: {e}"));
                        continue;
                    }
                };
                if let Some(grid) = &grid {
                    let ((a, b), (lo, hi)) = (wide.range(), grid.range());
                    if a > lo || b < hi {
                        cx.error(w, format!("{path}: {a}–{b} nm does not contain the section's wavelengths {lo}–{hi} nm, over which the curve errors are measured; widen it"));
                        continue;
                    }
                }
                for name in &ph.lamps {
                    check_covered(cx, name, &wide, &format!("{path}: the lamp"));
                }
                if let Some(cameras) = &cameras {
                    for (j, b) in self.bases.iter().enumerate() {
                        check_basis(cx, &format!("calibration_accuracy.bases.{j} on {path}"), b, &wide, &cameras[1..]);
                    }
                }
            }
        }
        cx.not_empty("calibration_accuracy.bases", &self.bases, "one basis at least");
        if let (Some(grid), Some(cameras)) = (&grid, &cameras) {
            // Each camera in turn is left out of the prior: any other set has as many.
            for (i, b) in self.bases.iter().enumerate() {
                check_basis(cx, &format!("calibration_accuracy.bases.{i}"), b, grid, &cameras[1..]);
            }
        }
    }
}
