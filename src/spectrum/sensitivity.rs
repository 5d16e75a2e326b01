//! A trichromatic camera's effective spectral sensitivities r_c(λ): CFA × IR-cut × lens ×
//! sensor QE, the r(λ) of the study's notes (physics notes §1.6).

use serde::{Deserialize, Serialize};

use super::Spectrum;

/// The three channels' sensitivities, in the order red, green, blue. Values are relative
/// (raw signal per unit spectral irradiance and exposure, up to one overall scale); a
/// channel is zero outside its table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sensitivities {
    /// r_R(λ), r_G(λ), r_B(λ).
    pub channels: [Spectrum; 3],
}
