//! The `render` section: sampling, transport and the spectral representation.
//!
//! ```yaml
//! render:
//!   resolution: [256, 256]
//!   spp: 256
//!   max_depth: 8               # path segments, as Mitsuba counts them
//!   spectral: {bins: {count: 16, lo_nm: 380, hi_nm: 780}}    # or {hero: visible}
//!   exposure: {scale: 1.0}     # or {camera_equation: {f_number: 8, exposure_time_s: 0.01, transmittance: 1}}
//! ```

use serde::{Deserialize, Serialize};

use crate::render::integrator::Strategy;
use crate::render::sensor::Exposure;
use crate::spectrum::Observer;

/// Render settings.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RenderSection {
    /// Width and height in pixels.
    pub resolution: [u32; 2],
    /// Samples per pixel.
    pub spp: u32,
    /// Maximum path segments.
    #[serde(default = "default_max_depth")]
    pub max_depth: u32,
    /// Russian roulette starts after this many segments.
    #[serde(default = "default_rr_depth")]
    pub rr_depth: u32,
    /// Seed of the sample streams.
    #[serde(default)]
    pub seed: u32,
    /// What a path carries.
    pub spectral: SpectralSpec,
    /// Direct-light estimators.
    #[serde(default = "default_strategy")]
    pub strategy: Strategy,
    /// Camera raw scale; 1 when absent.
    #[serde(default)]
    pub exposure: Option<Exposure>,
    /// Observer of the XYZ and luminance layers.
    #[serde(default = "default_observer")]
    pub observer: Observer,
}

fn default_max_depth() -> u32 {
    8
}
fn default_rr_depth() -> u32 {
    5
}
fn default_strategy() -> Strategy {
    Strategy::Mis
}
fn default_observer() -> Observer {
    Observer::Cie1931TwoDegree
}

/// The spectral representation.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum SpectralSpec {
    /// N box bins over [lo, hi] nm, carried together.
    Bins {
        /// Number of bins.
        count: usize,
        /// Lower end (nm).
        lo_nm: f64,
        /// Upper end (nm).
        hi_nm: f64,
    },
    /// 4 hero wavelengths per path.
    Hero(crate::spectrum::WavelengthSampler),
}
