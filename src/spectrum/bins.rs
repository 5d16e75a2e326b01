//! N box bins over a wavelength range: the spectral representation of the study's notes
//! (physics notes §7.1).
//!
//! A renderer that carries N values per path stores, for every spectrum in the scene, the
//! exact bin averages S̄_i = (1/Δ) ∫_bin_i S dλ ([`BoxBins::averages`]); products along a
//! path are products of these averages (that is the representation's approximation). A
//! carried radiance L_i becomes a sensor or XYZ value as Σ_i L_i ∫_bin_i r(λ) dλ, with the
//! per-bin weights from [`BoxBins::weights`] and the sum from [`combine`]. Outside the range
//! the representation has nothing: light there is dropped.

use serde::{Deserialize, Serialize};

use super::integrate::integrate;
use super::{Nm, Spectrum};

/// N equal-width bins covering [lo, hi] nm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxBins {
    lo: Nm,
    hi: Nm,
    n: usize,
}

/// Why a bin layout is invalid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("bins {n} over {lo}–{hi} nm: {why}")]
pub struct BinsError {
    lo: Nm,
    hi: Nm,
    n: usize,
    why: &'static str,
}

impl BinsError {
    /// What is wrong, without the layout (e.g. "the range must have lo < hi").
    pub fn reason(&self) -> &'static str {
        self.why
    }
}

impl BoxBins {
    /// `n` bins over [lo, hi]; needs 0 < lo < hi (finite) and n ≥ 1.
    pub fn new(lo: Nm, hi: Nm, n: usize) -> Result<Self, BinsError> {
        let why = if !(lo.is_finite() && hi.is_finite() && lo > 0.0) {
            "the range must be finite positive wavelengths"
        } else if lo >= hi {
            "the range must have lo < hi"
        } else if n == 0 {
            "there must be one bin at least"
        } else {
            return Ok(BoxBins { lo, hi, n });
        };
        Err(BinsError { lo, hi, n, why })
    }

    /// The number of bins N.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false: a layout has one bin at least (for clippy's `len` convention).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The covered range [lo, hi] (nm).
    pub fn range(&self) -> (Nm, Nm) {
        (self.lo, self.hi)
    }

    /// The bin width Δ = (hi − lo)/N (nm).
    pub fn width(&self) -> Nm {
        (self.hi - self.lo) / self.n as f64
    }

    /// Edges [a_i, b_i] of bin `i`.
    pub fn edges(&self, i: usize) -> (Nm, Nm) {
        let w = self.width();
        (self.lo + i as f64 * w, if i + 1 == self.n { self.hi } else { self.lo + (i + 1) as f64 * w })
    }

    /// The bin index holding `lambda` (the last bin includes hi), or `None` outside.
    pub fn bin_of(&self, lambda: Nm) -> Option<usize> {
        (lambda >= self.lo && lambda <= self.hi).then(|| (((lambda - self.lo) / self.width()) as usize).min(self.n - 1))
    }

    /// ∫_bin_i s dλ for every bin, exactly (unit of s × nm).
    pub fn integrals(&self, s: &Spectrum) -> Vec<f64> {
        (0..self.n).map(|i| { let (a, b) = self.edges(i); integrate(s, a, b) }).collect()
    }

    /// The exact bin averages (1/Δ) ∫_bin_i s dλ (unit of s): what a path carries.
    pub fn averages(&self, s: &Spectrum) -> Vec<f64> {
        let w = self.width();
        self.integrals(s).into_iter().map(|v| v / w).collect()
    }

    /// Per-bin weights ∫_bin_i r_k dλ of K response curves (x̄ȳz̄, or a camera's r_R r_G r_B):
    /// the matrix that turns carried bin values into K sensor values with [`combine`].
    pub fn weights<const K: usize>(&self, responses: [&Spectrum; K]) -> Vec<[f64; K]> {
        let per_curve: [Vec<f64>; K] = responses.map(|r| self.integrals(r));
        (0..self.n).map(|i| std::array::from_fn(|k| per_curve[k][i])).collect()
    }
}

/// Σ_i values_i · weights_i: carried bin values (e.g. radiance averages) to K sensor values.
/// Extra entries of the longer slice are ignored; callers pass N of each.
pub fn combine<const K: usize>(values: &[f64], weights: &[[f64; K]]) -> [f64; K] {
    let mut out = [0.0; K];
    for (v, w) in values.iter().zip(weights) {
        for k in 0..K {
            out[k] += v * w[k];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::cie::{illuminant, Observer};
    use crate::spectrum::Outside;
    use proptest::prelude::*;

    #[test]
    fn binned_total_equals_the_original_total() {
        let a = illuminant("A").unwrap();
        for n in [1, 3, 9, 16, 81] {
            let bins = BoxBins::new(380.0, 780.0, n).unwrap();
            let total: f64 = bins.averages(&a).iter().map(|v| v * bins.width()).sum();
            let exact = integrate(&a, 380.0, 780.0);
            assert!((total / exact - 1.0).abs() < 1e-12, "{n}: {total} vs {exact}");
        }
    }

    #[test]
    fn edges_tile_the_range_and_bin_of_inverts_them() {
        let b = BoxBins::new(380.0, 780.0, 9).unwrap();
        assert_eq!(b.edges(0).0, 380.0);
        assert_eq!(b.edges(8).1, 780.0);
        for i in 0..8 {
            assert_eq!(b.edges(i).1, b.edges(i + 1).0);
            let (lo, hi) = b.edges(i);
            assert_eq!(b.bin_of(0.5 * (lo + hi)), Some(i));
        }
        assert_eq!(b.bin_of(780.0), Some(8));
        assert_eq!(b.bin_of(379.9), None);
    }

    #[test]
    fn bad_layouts_are_errors() {
        assert!(BoxBins::new(700.0, 400.0, 3).unwrap_err().to_string().contains("lo < hi"));
        assert!(BoxBins::new(400.0, 700.0, 0).unwrap_err().to_string().contains("one bin"));
        assert!(BoxBins::new(f64::NAN, 700.0, 3).is_err());
    }

    #[test]
    fn fine_bins_reproduce_exact_xyz() {
        // With 1 nm bins on the 1 nm CMF grid the error is only the product-of-averages term.
        let obs = Observer::Cie1931TwoDegree;
        let cmf = obs.cmf();
        let d65 = illuminant("D65").unwrap();
        let bins = BoxBins::new(360.0, 830.0, 470).unwrap();
        let w = bins.weights([&cmf.xyz[0], &cmf.xyz[1], &cmf.xyz[2]]);
        let binned = combine(&bins.averages(&d65), &w);
        let exact = crate::spectrum::xyz::xyz_integrals(&[&d65], obs).to_array();
        for (b, e) in binned.iter().zip(exact) {
            assert!((b / e - 1.0).abs() < 1e-4, "{b} vs {e}");
        }
    }

    proptest! {
        #[test]
        fn averages_preserve_the_integral(vals in prop::collection::vec(0.0f64..5.0, 2..40), n in 1usize..50) {
            let s = Spectrum::new((0..vals.len()).map(|i| 390.0 + 10.0 * i as f64).collect(), vals, Outside::Zero).unwrap();
            let bins = BoxBins::new(380.0, 790.0, n).unwrap();
            let total: f64 = bins.integrals(&s).iter().sum();
            let exact = integrate(&s, 380.0, 790.0);
            prop_assert!((total - exact).abs() <= 1e-9 * (1.0 + exact));
        }
    }
}
