//! Spectrum → CIE XYZ by exact integration (physics notes §1.1).
//!
//! Reflective samples: X = k ∫ S R x̄ dλ with k = 100/∫ S ȳ dλ, so a perfect white has Y = 100.
//! Emitters: X = K_m ∫ L_λ x̄ dλ with K_m = 683 lm/W, so spectral radiance in
//! W m⁻² sr⁻¹ nm⁻¹ gives Y in cd/m². Integrals run over the observer's table (360–830 nm)
//! on the union of the sample grids, each spectrum with its own outside rule.

use std::ops::{Add, Mul, Sub};

use serde::{Deserialize, Serialize};

use super::cie::Observer;
use super::integrate::integrate_product;
use super::Spectrum;

/// The maximum luminous efficacy of photopic vision, K_m = 683 lm/W.
pub const K_M: f64 = 683.0;

/// CIE XYZ tristimulus values (relative, Y = 100 for white, or absolute, Y in cd/m²; the
/// function that made them says which).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Xyz {
    /// X.
    pub x: f64,
    /// Y (luminance, or luminance factor × 100).
    pub y: f64,
    /// Z.
    pub z: f64,
}

impl Xyz {
    /// XYZ from an array `[X, Y, Z]`.
    pub fn from_array([x, y, z]: [f64; 3]) -> Self {
        Xyz { x, y, z }
    }

    /// `[X, Y, Z]`.
    pub fn to_array(self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }

    /// Chromaticity (x, y) = (X, Y)/(X + Y + Z); `None` for black (X + Y + Z = 0).
    pub fn chromaticity(self) -> Option<(f64, f64)> {
        let sum = self.x + self.y + self.z;
        (sum != 0.0 && sum.is_finite()).then(|| (self.x / sum, self.y / sum))
    }

    /// The XYZ of chromaticity (x, y) at luminance Y.
    pub fn from_xy_y(x: f64, y: f64, big_y: f64) -> Self {
        Xyz { x: x * big_y / y, y: big_y, z: (1.0 - x - y) * big_y / y }
    }
}

impl Add for Xyz {
    type Output = Xyz;
    fn add(self, o: Xyz) -> Xyz {
        Xyz { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
    }
}

impl Sub for Xyz {
    type Output = Xyz;
    fn sub(self, o: Xyz) -> Xyz {
        Xyz { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
    }
}

impl Mul<f64> for Xyz {
    type Output = Xyz;
    fn mul(self, k: f64) -> Xyz {
        Xyz { x: self.x * k, y: self.y * k, z: self.z * k }
    }
}

/// Why a colour cannot be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ColorError {
    /// The illuminant has no power where the eye sees (∫ S ȳ = 0), so k = 100/∫ S ȳ is undefined.
    #[error("the illuminant has no power in 360–830 nm weighted by ȳ (∫ S ȳ dλ = {0}); choose an illuminant that covers the visible range")]
    DarkIlluminant(f64),
}

/// ∫ Π factors · (x̄, ȳ, z̄) dλ over the observer's table, exactly.
pub fn xyz_integrals(factors: &[&Spectrum], observer: Observer) -> Xyz {
    let cmf = observer.cmf();
    let (lo, hi) = cmf.range();
    let mut all: Vec<&Spectrum> = factors.to_vec();
    all.push(&cmf.xyz[0]);
    Xyz::from_array(std::array::from_fn(|i| {
        *all.last_mut().expect("the cmf was pushed") = &cmf.xyz[i];
        integrate_product(&all, lo, hi)
    }))
}

/// The normalisation k = 100/∫ S ȳ dλ of relative colorimetry under `illuminant`.
pub fn reflective_k(illuminant: &Spectrum, observer: Observer) -> Result<f64, ColorError> {
    let cmf = observer.cmf();
    let (lo, hi) = cmf.range();
    let y = integrate_product(&[illuminant, &cmf.xyz[1]], lo, hi);
    if y > 0.0 && (100.0 / y).is_finite() { Ok(100.0 / y) } else { Err(ColorError::DarkIlluminant(y)) }
}

/// XYZ of a reflecting sample under `illuminant`, relative: Y = 100 for the perfect white.
pub fn reflective_xyz(reflectance: &Spectrum, illuminant: &Spectrum, observer: Observer) -> Result<Xyz, ColorError> {
    Ok(xyz_integrals(&[reflectance, illuminant], observer) * reflective_k(illuminant, observer)?)
}

/// XYZ of the perfect white under `illuminant` (the white point, Y = 100).
pub fn white_point(illuminant: &Spectrum, observer: Observer) -> Result<Xyz, ColorError> {
    Ok(xyz_integrals(&[illuminant], observer) * reflective_k(illuminant, observer)?)
}

/// Absolute XYZ of spectral radiance (W m⁻² sr⁻¹ nm⁻¹): Y is luminance in cd/m².
pub fn emissive_xyz(radiance: &Spectrum, observer: Observer) -> Xyz {
    xyz_integrals(&[radiance], observer) * K_M
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::cie::illuminant;
    use crate::spectrum::Outside;
    use proptest::prelude::*;

    fn xy(s: &Spectrum) -> (f64, f64) {
        white_point(s, Observer::Cie1931TwoDegree).unwrap().chromaticity().unwrap()
    }

    #[test]
    fn cie_chromaticities_of_a_and_d65() {
        for (name, (x0, y0)) in [("A", (0.44757, 0.40745)), ("D65", (0.31271, 0.32902))] {
            let (x, y) = xy(&illuminant(name).unwrap());
            assert!((x - x0).abs() < 1e-4 && (y - y0).abs() < 1e-4, "{name}: ({x:.5}, {y:.5})");
        }
        let (x, y) = xy(&crate::spectrum::blackbody::cie_a_spectrum());
        assert!((x - 0.44757).abs() < 1e-4 && (y - 0.40745).abs() < 1e-4, "A closed form: ({x:.5}, {y:.5})");
    }

    #[test]
    fn white_has_y_100_and_emitters_are_absolute() {
        let d65 = illuminant("D65").unwrap();
        let white = Spectrum::new(vec![300.0, 900.0], vec![1.0, 1.0], Outside::Hold).unwrap();
        let w = reflective_xyz(&white, &d65, Observer::Cie1931TwoDegree).unwrap();
        assert!((w.y - 100.0).abs() < 1e-9);
        assert_eq!(w, white_point(&d65, Observer::Cie1931TwoDegree).unwrap());
        // Equal-energy radiance of 1 W m⁻² sr⁻¹ nm⁻¹: Y = 683 · 106.857 cd/m².
        let e = emissive_xyz(&white, Observer::Cie1931TwoDegree);
        assert!((e.y / (K_M * 106.857) - 1.0).abs() < 5e-6, "{}", e.y);
    }

    #[test]
    fn a_dark_illuminant_is_an_error() {
        let uv = Spectrum::new(vec![200.0, 300.0], vec![1.0, 1.0], Outside::Zero).unwrap();
        let err = reflective_k(&uv, Observer::Cie1931TwoDegree).unwrap_err();
        assert!(err.to_string().contains("no power"), "{err}");
    }

    fn spectrum_strategy() -> impl Strategy<Value = Spectrum> {
        prop::collection::vec((0.5f64..60.0, -1e3f64..1e6), 2..30).prop_map(|steps| {
            let mut w = 300.0;
            let (ws, mut vs): (Vec<_>, Vec<_>) = steps.into_iter().map(|(dw, v)| { w += dw; (w, v) }).unzip();
            // Zero at both ends: continuous with the zero outside, so sums of two tables are
            // exactly representable on their union grid.
            let last = vs.len() - 1;
            (vs[0], vs[last]) = (0.0, 0.0);
            Spectrum::new(ws, vs, Outside::Zero).unwrap()
        })
    }

    proptest! {
        #[test]
        fn xyz_is_linear_in_the_spectrum(a in spectrum_strategy(), b in spectrum_strategy(), k in -10.0f64..10.0) {
            // a + k·b on the union grid is exactly the pointwise sum of the two piecewise-linear functions.
            let mut grid: Vec<f64> = a.wavelengths().iter().chain(b.wavelengths()).copied().collect();
            grid.sort_by(f64::total_cmp);
            grid.dedup();
            let sum = Spectrum::from_fn(grid, Outside::Zero, |w| a.eval(w) + k * b.eval(w)).unwrap();
            let obs = Observer::Cie1931TwoDegree;
            let (xa, xb, xs) = (emissive_xyz(&a, obs), emissive_xyz(&b, obs), emissive_xyz(&sum, obs));
            let expect = xa + xb * k;
            let scale = 1.0 + xa.to_array().iter().chain(&(xb * k).to_array()).map(|v| v.abs()).sum::<f64>();
            for (g, e) in xs.to_array().iter().zip(expect.to_array()) {
                prop_assert!((g - e).abs() <= 1e-9 * scale, "{g} vs {e}");
            }
        }

        #[test]
        fn any_valid_spectrum_gives_finite_xyz_or_an_error(r in spectrum_strategy(), s in spectrum_strategy()) {
            let r = r.with_outside(Outside::Hold);
            match reflective_xyz(&r, &s, Observer::Cie1964TenDegree) {
                Ok(v) => prop_assert!(v.to_array().iter().all(|c| c.is_finite())),
                Err(ColorError::DarkIlluminant(_)) => {}
            }
        }
    }
}
