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
//! calibrate:
//!   photos: photograph             # or {files: [{file: a.png, lamp: A, exposure: 1.0, corners: [[x,y] ×4]}]}
//!   chart: ohta
//!   response: {greys: {order: 5}}  # {given: srgb} / {bracket: {smoothness: 20}}
//!   basis: {prior: {components: 2, cameras: ../data/cameras}}   # {boxes: {n: 9}} / {gaussian: {n: 8}} / {fine: {step_nm: 10}}
//!   smoothness: none               # cross_validated / {fixed: {tau: 1e-4}}
//!   wavelengths: [400, 720, 10]
//!   reference_camera: ../data/cameras/rawtoaces_nikon_d5100.csv   # optional, report only
//! ```

use serde::{Deserialize, Serialize};
use serde_saphyr::Spanned;

use crate::calibrate::photo::Format;
use crate::spectrum::ChartSet;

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
    #[serde(default = "default_chart")]
    pub chart: ChartSet,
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
        /// File names in it to leave out (the camera under test, when it is known).
        #[serde(default)]
        exclude: Vec<String>,
    },
}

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
}

/// The `calibrate:` section.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrateSection {
    /// The photographs.
    pub photos: PhotoSource,
    /// The chart's reflectance set.
    #[serde(default = "default_chart")]
    pub chart: ChartSet,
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
}
