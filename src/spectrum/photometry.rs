//! Photometry: luminous ↔ radiant quantities for a spectrum, and the Lambertian emitter
//! (physics notes §1.1, §1.2, §1.4). Uses the CIE 1931 ȳ = V(λ) and K_m = 683 lm/W.

use super::cie::Observer;
use super::integrate::{integrate, integrate_product};
use super::xyz::K_M;
use super::{Nm, Spectrum};

fn v_lambda() -> &'static Spectrum {
    &Observer::Cie1931TwoDegree.cmf().xyz[1]
}

/// Φ_v = K_m ∫ Φ_λ V(λ) dλ: luminous quantity of a spectral one (lm from W/nm, cd/m² from
/// W m⁻² sr⁻¹ nm⁻¹, ...).
pub fn luminous(spectral: &Spectrum) -> f64 {
    K_M * integrate_product(&[spectral, v_lambda()], 360.0, 830.0)
}

/// ∫_lo^hi Φ_λ dλ: the radiant quantity in a band (W from W/nm).
pub fn radiant(spectral: &Spectrum, lo: Nm, hi: Nm) -> f64 {
    integrate(spectral, lo, hi)
}

/// Luminous efficacy of the radiation in [lo, hi]: K_m ∫ S V / ∫_lo^hi S (lm per W in band).
/// `None` if the band has no power.
pub fn in_band_efficacy(shape: &Spectrum, lo: Nm, hi: Nm) -> Option<f64> {
    let p = radiant(shape, lo, hi);
    (p > 0.0).then(|| luminous(shape) / p)
}

/// The spectral quantity of shape `shape` with luminous value `luminous_value`:
/// Φ_λ = Φ_v S(λ) / (K_m ∫ S V). `None` if the shape is invisible (∫ S V ≤ 0).
pub fn scale_to_luminous(shape: &Spectrum, luminous_value: f64) -> Option<Spectrum> {
    let v = luminous(shape);
    (v > 0.0).then(|| shape.scaled(luminous_value / v))
}

/// Radiance of a Lambertian emitter from its exitance: L = M/π (per wavelength or photometric).
pub fn lambertian_radiance(exitance: f64) -> f64 {
    exitance / std::f64::consts::PI
}

/// Exitance of a Lambertian emitter from its radiance: M = ∫_H L cos θ dω = π L.
pub fn lambertian_exitance(radiance: f64) -> f64 {
    std::f64::consts::PI * radiance
}

/// Radiance of a Lambertian emitter of area `area` emitting flux `flux`: L = Φ/(π A) for one
/// face, Φ/(2π A) when both faces emit.
pub fn lambertian_radiance_from_flux(flux: f64, area: f64, two_sided: bool) -> f64 {
    lambertian_radiance(flux / area) / if two_sided { 2.0 } else { 1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::blackbody::{cie_a_spectrum, planck, stefan_boltzmann};
    use crate::spectrum::Outside;

    #[test]
    fn in_band_efficacy_of_a_and_equal_energy() {
        // Notes §1.4: 155.8 lm/W for A and 182.5 for equal energy, over 380–780 nm. Exact
        // integration gives 156.20 for A (closed form and table alike), 0.26 % above the notes'
        // figure, so A is held to 0.5 %; equal energy is 683 · 106.857 / 400 = 182.46.
        let a = in_band_efficacy(&cie_a_spectrum(), 380.0, 780.0).unwrap();
        assert!((a / 155.8 - 1.0).abs() < 5e-3, "{a}");
        let e = Spectrum::new(vec![300.0, 900.0], vec![1.0, 1.0], Outside::Zero).unwrap();
        let e = in_band_efficacy(&e, 380.0, 780.0).unwrap();
        assert!((e - 182.5).abs() < 0.05, "{e}");
    }

    #[test]
    fn blackbody_efficacy_at_2856_k() {
        // All-wavelength efficacy of blackbody radiation: 16.45 lm/W (notes §1.4).
        let t = 2856.0;
        let l = Spectrum::from_fn((360..=830).map(f64::from).collect(), Outside::Zero, |w| planck(w, t)).unwrap();
        let eff = luminous(&l) / (stefan_boltzmann() * t.powi(4) / std::f64::consts::PI);
        assert!((eff - 16.45).abs() < 0.01, "{eff}");
    }

    #[test]
    fn scaling_to_lumens_round_trips() {
        // 800 lm of an A-shaped lamp is 5.1 W in 380–780 nm (notes §1.4).
        let lamp = scale_to_luminous(&cie_a_spectrum(), 800.0).unwrap();
        assert!((luminous(&lamp) - 800.0).abs() < 1e-9);
        assert!((radiant(&lamp, 380.0, 780.0) - 5.13).abs() < 0.01, "{}", radiant(&lamp, 380.0, 780.0));
        let dark = Spectrum::new(vec![900.0, 1000.0], vec![1.0, 1.0], Outside::Zero).unwrap();
        assert!(scale_to_luminous(&dark, 800.0).is_none() && in_band_efficacy(&dark, 380.0, 780.0).is_none());
    }

    #[test]
    fn lambertian_emitter() {
        // Notes §1.2: Φ = 100 W over 0.25 m² gives L = 127.324 W m⁻² sr⁻¹.
        assert!((lambertian_radiance_from_flux(100.0, 0.25, false) - 127.324).abs() < 1e-3);
        assert!((lambertian_radiance_from_flux(100.0, 0.25, true) - 63.662).abs() < 1e-3);
        assert!((lambertian_exitance(lambertian_radiance(400.0)) - 400.0).abs() < 1e-12);
    }
}
