//! The `spectral_resolution:` section: a study of the N-bin representation's colour error and
//! cost (physics notes §7).
//!
//! ```yaml
//! spectral_resolution:
//!   chart: ohta                 # or babelcolor: the embedded ColorChecker Classic set
//!   observer: cie1931_2deg      # or cie1964_10deg (default cie1931_2deg)
//!   illuminants: [a, d65]       # names in `spectra:`
//!   bins: [3, 6, 9, 16, 32, 81]
//!   ranges: [[380, 780], [400, 700]]
//!   hero: {spp: [1, 4, 16, 64, 256], trials: 200}   # optional: hero-wavelength noise
//! ```

use serde::{Deserialize, Serialize};
use serde_saphyr::Spanned;

use crate::spectrum::{ChartSet, Observer};

fn default_observer() -> Observer {
    Observer::Cie1931TwoDegree
}

/// What to study: every illuminant × range × bin count.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SpectralResolutionSection {
    /// The reflectance set (24 patches).
    pub chart: ChartSet,
    /// The standard observer.
    #[serde(default = "default_observer")]
    pub observer: Observer,
    /// Illuminants, by their names in the manifest's `spectra:` section.
    pub illuminants: Vec<Spanned<String>>,
    /// Bin counts N to try (each ≥ 1).
    pub bins: Vec<Spanned<usize>>,
    /// Wavelength ranges `[lo, hi]` nm the bins cover.
    pub ranges: Vec<Spanned<[f64; 2]>>,
    /// Also measure the noise of 4 hero wavelengths with the visible pdf.
    #[serde(default)]
    pub hero: Option<HeroStudy>,
}

/// `hero:` — the per-pixel RMS ΔE00 of hero-wavelength sampling at several sample counts.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HeroStudy {
    /// Paths (hero samples) per pixel to try, each ≥ 1.
    pub spp: Vec<Spanned<usize>>,
    /// Pixels rendered per patch and sample count (≥ 1).
    pub trials: Spanned<usize>,
}
