//! A trichromatic camera's effective spectral sensitivities r_c(λ): CFA × IR-cut × lens ×
//! sensor QE, the r(λ) of the study's notes (physics notes §1.6).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::csv::CsvTable;
use super::{Outside, Spectrum};

/// The three channels' sensitivities, in the order red, green, blue. Values are relative
/// (raw signal per unit spectral irradiance and exposure, up to one overall scale); a
/// channel is zero outside its table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sensitivities {
    /// r_R(λ), r_G(λ), r_B(λ).
    pub channels: [Spectrum; 3],
}

impl Sensitivities {
    /// Reads a `wavelength_nm,r,g,b` table (the format of `data/cameras/`), zero outside it.
    pub fn read_csv(path: &Path) -> anyhow::Result<Self> {
        let table = CsvTable::read(path)?;
        let channel = |name: &str| table.spectrum(name, Outside::Zero);
        Ok(Sensitivities { channels: [channel("r")?, channel("g")?, channel("b")?] })
    }
}
