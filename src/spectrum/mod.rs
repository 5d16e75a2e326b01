//! Spectra, CIE colorimetry and photometry, and the spectral representations that light
//! transport carries (box bins, hero wavelengths).
//!
//! # Pieces
//! - [`Spectrum`]: a tabulated, piecewise-linear spectrum with an explicit rule outside its
//!   table ([`Outside`]). Wavelengths are always nm ([`Nm`]).
//! - [`csv`]: loading `wavelength_nm,...` tables; errors name file and line.
//! - [`cie`]: the embedded CIE observers ([`Observer`]), illuminants ([`cie::illuminant`])
//!   and ColorChecker sets ([`ChartSet`]).
//! - [`blackbody`]: Planck's law (SI-2019) and CIE A's closed form.
//! - [`integrate`]: exact ∫ of products of piecewise-linear spectra on their union grid.
//! - [`xyz`]: spectrum → XYZ, reflective (Y = 100 for white) or emissive (Y in cd/m²).
//! - [`lab`]: CIELAB, ΔE76, CIEDE2000; [`rgb`]: Bradford, linear and encoded sRGB.
//! - [`photometry`]: luminous ↔ radiant, in-band efficacy, Lambertian emitters.
//!
//! # For a renderer: the two transport representations
//! Both turn "the spectra met along a path" into K sensor values (XYZ with x̄ȳz̄, or raw
//! camera RGB with [`Sensitivities::channels`]), by the same two steps: evaluate every scene
//! spectrum in the representation, multiply along the path, then convert once per path.
//!
//! **N box bins** ([`BoxBins`]; the study's notes use 9 over 380–780 nm). At scene load:
//! `bins.averages(&s)` for every emission/reflectance spectrum (N exact bin means), and
//! `let w = bins.weights([&r_R, &r_G, &r_B])` once (N × K matrix of ∫_bin r_k dλ). Per path:
//! carry `[f64; N]`, multiply component-wise, and at the end `bins::combine(&carried, &w)`
//! gives Σ_i L_i ∫_bin_i r_k. Deterministic, biased by "product of averages ≠ average of
//! products" (ΔE00 figures in physics notes §7.2).
//!
//! **Hero wavelengths** ([`HeroSample`], 4 per path, [`WavelengthSampler::Visible`] pdf).
//! Per path: `let h = HeroSample::new(WavelengthSampler::Visible, u)` with one random u; carry
//! `[f64; 4]`, multiply component-wise with `h.eval(&s)` of each spectrum met; at the end
//! `let (rgb, dropped) = h.estimate(carried, [&r_R, &r_G, &r_B])` is the unbiased estimate
//! (1/4) Σ_j L(λ_j) r_k(λ_j)/p(λ_j); average it over paths like any path-tracing estimate.
//! `dropped` counts wavelengths that could not be evaluated (they contribute zero).
//!
//! In both, radiance in W m⁻² sr⁻¹ nm⁻¹ against x̄ȳz̄ gives ∫ L x̄ dλ; multiply by
//! [`xyz::K_M`] for cd/m², or by [`xyz::reflective_k`] of the light for relative XYZ.

pub mod bin_choice;
pub mod bins;
pub mod blackbody;
pub mod cie;
pub mod csv;
pub mod hero;
mod indexed;
pub mod integrate;
pub mod lab;
pub mod photometry;
pub mod resolution;
pub mod rgb;
pub mod samples;
mod sensitivity;
mod tabulated;
pub mod xyz;

pub use bins::BoxBins;
pub use cie::{ChartSet, Observer};
pub use hero::{HeroSample, WavelengthSampler};
pub use indexed::{IndexedSpectrum, SpectralValue};
pub use lab::Lab;
pub use sensitivity::Sensitivities;
pub use tabulated::{Nm, Outside, Spectrum, SpectrumError};
pub use xyz::Xyz;
