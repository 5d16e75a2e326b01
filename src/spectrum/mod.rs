//! Spectra, CIE colorimetry and photometry, and the spectral representations that light
//! transport carries (box bins, hero wavelengths).

mod sensitivity;
mod tabulated;

pub use sensitivity::Sensitivities;
pub use tabulated::{Nm, Outside, Spectrum, SpectrumError};
