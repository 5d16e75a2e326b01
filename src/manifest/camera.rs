//! The `camera` section: the spectral sensitivities that turn radiance into raw RGB.
//!
//! ```yaml
//! camera: {csv: {file: ../data/cameras/rawtoaces_nikon_d810.csv}}   # columns r, g, b
//! ```
//!
//! The calibrate stage adds a second variant (`camera: {from: calibrate}`), read from its
//! artifact's `sensitivities.json`; the enum is externally tagged so that stays additive.

use serde::{Deserialize, Serialize};
use serde_saphyr::Spanned;

/// Where the camera's sensitivities come from.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum CameraSection {
    /// A `wavelength_nm,r,g,b` table.
    Csv {
        /// Path relative to the manifest.
        file: Spanned<String>,
    },
}
