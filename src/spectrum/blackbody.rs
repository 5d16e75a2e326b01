//! Planck's law and CIE illuminant A by its closed-form definition (physics notes §1.4).

use super::{Nm, Outside, Spectrum};

/// A temperature in kelvin.
pub type Kelvin = f64;

/// Planck constant h (J s), exact in SI-2019.
pub const PLANCK_H: f64 = 6.626_070_15e-34;
/// Speed of light c (m/s), exact.
pub const LIGHT_C: f64 = 299_792_458.0;
/// Boltzmann constant k_B (J/K), exact in SI-2019.
pub const BOLTZMANN_K: f64 = 1.380_649e-23;
/// Second radiation constant of CIE illuminant A's definition, c₂ = 1.435e7 nm K (the old value).
pub const CIE_A_C2_NM_K: f64 = 1.435e7;
/// CIE illuminant A's defining temperature with the old c₂ (2856 K with today's c₂ is not A).
pub const CIE_A_T: Kelvin = 2848.0;

/// Spectral radiance of a blackbody, L_λ(λ, T) = 2hc²/λ⁵ · 1/(exp(hc/(λ k_B T)) − 1), in
/// W m⁻² sr⁻¹ nm⁻¹ (λ in nm). Zero for T ≤ 0 or λ ≤ 0; finite for every finite input
/// (`exp_m1` keeps precision when hc/λkT is small, and a huge exponent gives 0, not NaN).
pub fn planck(lambda: Nm, t: Kelvin) -> f64 {
    if !(t > 0.0 && lambda > 0.0) {
        return 0.0;
    }
    let l = lambda * 1e-9; // m
    let x = PLANCK_H * LIGHT_C / (l * BOLTZMANN_K * t);
    let per_m = 2.0 * PLANCK_H * LIGHT_C * LIGHT_C / l.powi(5) / x.exp_m1();
    per_m * 1e-9
}

/// The Stefan–Boltzmann constant σ = 2π⁵k⁴/(15 h³ c²) (W m⁻² K⁻⁴): a blackbody's
/// radiance integrated over all wavelengths is σT⁴/π.
pub fn stefan_boltzmann() -> f64 {
    2.0 * std::f64::consts::PI.powi(5) * BOLTZMANN_K.powi(4) / (15.0 * PLANCK_H.powi(3) * LIGHT_C.powi(2))
}

/// Wien's displacement law: the wavelength (nm) where Planck's L_λ peaks, b/T with
/// b = 2.897771955e-3 m K (CODATA 2018).
pub fn wien_peak(t: Kelvin) -> Nm {
    2.897_771_955e6 / t
}

/// CIE illuminant A (relative, 100 at 560 nm) by its CIE 015 definition:
/// S_A(λ) = 100 (560/λ)⁵ (e^{c₂/(2848·560)} − 1)/(e^{c₂/(2848 λ)} − 1), c₂ = 1.435e7 nm K.
pub fn cie_a(lambda: Nm) -> f64 {
    let e = |l: Nm| (CIE_A_C2_NM_K / (CIE_A_T * l)).exp_m1();
    100.0 * (560.0 / lambda).powi(5) * e(560.0) / e(lambda)
}

/// A 1 nm table of `f` over [lo, hi] (integers), zero outside. Linear interpolation of Planck
/// on a 1 nm grid differs from the function by under 1e-6 relative in the visible.
fn tabulate(lo: u32, hi: u32, f: impl Fn(Nm) -> f64) -> Spectrum {
    Spectrum::from_fn((lo..=hi).map(f64::from).collect(), Outside::Zero, f).expect("a 1 nm grid of a finite function is a valid table")
}

/// Planck's law at `t` tabulated every 1 nm over 300–830 nm (W m⁻² sr⁻¹ nm⁻¹), zero outside.
/// `t` must be positive and finite (the manifest checks it).
pub fn blackbody_spectrum(t: Kelvin) -> Spectrum {
    tabulate(300, 830, |l| planck(l, t))
}

/// CIE A's closed form tabulated every 1 nm over 300–830 nm, zero outside.
pub fn cie_a_spectrum() -> Spectrum {
    tabulate(300, 830, cie_a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::integrate::integrate;

    #[test]
    fn planck_matches_pbrt_reference_values() {
        // pbrt-v4 spectrum_test.cpp (spectralcalc.com), W m⁻² sr⁻¹ m⁻¹; relative 1e-3.
        for (l, t, per_m) in [(483.0, 6000.0, 3.1849e13), (600.0, 6000.0, 2.86772e13), (500.0, 3700.0, 1.59845e12), (600.0, 4500.0, 7.46497e12)] {
            let got = planck(l, t) * 1e9;
            assert!((got / per_m - 1.0).abs() < 1e-3, "{l} nm {t} K: {got} vs {per_m}");
        }
    }

    #[test]
    fn planck_peaks_at_wien() {
        for t in [2856.0, 6500.0] {
            let p = wien_peak(t);
            assert!(planck(0.999 * p, t) < planck(p, t) && planck(1.001 * p, t) < planck(p, t));
        }
        assert!((wien_peak(2856.0) - 1014.6).abs() < 0.1);
    }

    #[test]
    fn planck_integrates_to_stefan_boltzmann() {
        // ∫ L_λ dλ = σT⁴/π.
        let t = 3000.0;
        // A geometric grid (step 0.05 %) from 10 nm to 1 cm: the tails beyond are < 1e-9.
        let grid = (0..27_650).map(|i| 10.0 * 1.0005f64.powi(i)).collect();
        let s = Spectrum::from_fn(grid, Outside::Zero, |l| planck(l, t)).unwrap();
        let total = integrate(&s, 0.0, 1e8);
        let expect = stefan_boltzmann() * t.powi(4) / std::f64::consts::PI;
        assert!((total / expect - 1.0).abs() < 1e-5, "{total} vs {expect}");
    }

    #[test]
    fn extremes_are_finite() {
        for (l, t) in [(1e-3, 1e5), (1e6, 1.0), (380.0, 1e-3), (380.0, 0.0), (0.0, 3000.0), (380.0, f64::NAN), (1e-30, 1e30)] {
            assert!(planck(l, t).is_finite() && planck(l, t) >= 0.0, "{l} {t}");
        }
    }

    #[test]
    fn cie_a_closed_form_matches_the_table() {
        let table = crate::spectrum::cie::illuminant("A").unwrap();
        for (&l, &v) in table.wavelengths().iter().zip(table.values()) {
            assert!((cie_a(l) - v).abs() < 1e-5 * v.max(1.0), "{l} nm: {} vs {v}", cie_a(l));
        }
        assert!((cie_a(560.0) - 100.0).abs() < 1e-12);
        // Not Planck at 2856 K with today's c₂: that differs by more (notes: 6.8e-4).
        let p = |l| planck(l, 2856.0) / planck(560.0, 2856.0) * 100.0;
        let worst = table.wavelengths().iter().map(|&l| (p(l) / cie_a(l) - 1.0).abs()).fold(0.0, f64::max);
        assert!(worst > 5e-4, "{worst}");
    }
}
