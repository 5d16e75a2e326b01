//! The wavelength grid on which the calibration is solved: uniform samples with trapezoid
//! quadrature weights, so that Σ_i w_i f(λ_i) ≈ ∫ f(λ) dλ (physics notes §5.1, the Δλ of
//! G = R_p(λ)·E(λ)·Δλ).

use crate::spectrum::{Nm, Spectrum};

/// Uniformly spaced wavelengths `first, first + step, …, last` (nm).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Grid {
    wavelengths: Vec<Nm>,
    step: Nm,
}

impl Grid {
    /// The grid from `first` to `last` inclusive every `step` nm. `last − first` must be a
    /// whole number of steps (within 1e-9 nm).
    pub fn new(first: Nm, last: Nm, step: Nm) -> anyhow::Result<Self> {
        anyhow::ensure!(step > 0.0 && last > first, "wavelength grid {first}–{last} nm every {step} nm is empty: need first < last and step > 0");
        let n = (last - first) / step;
        anyhow::ensure!((n - n.round()).abs() < 1e-9, "wavelength grid {first}–{last} nm is not a whole number of {step} nm steps");
        let wavelengths = (0..=n.round() as usize).map(|i| first + i as f64 * step).collect();
        Ok(Grid { wavelengths, step })
    }

    /// The sample wavelengths (nm).
    pub fn wavelengths(&self) -> &[Nm] {
        &self.wavelengths
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.wavelengths.len()
    }

    /// Always false: a grid has two samples at least.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The spacing (nm).
    pub fn step(&self) -> Nm {
        self.step
    }

    /// First and last wavelength (nm).
    pub fn range(&self) -> (Nm, Nm) {
        (self.wavelengths[0], self.wavelengths[self.len() - 1])
    }

    /// Trapezoid weight of sample `i` (nm): `step`, halved at both ends.
    pub fn weight(&self, i: usize) -> f64 {
        if i == 0 || i + 1 == self.len() { 0.5 * self.step } else { self.step }
    }

    /// `spectrum` evaluated at every sample.
    pub fn sample(&self, spectrum: &Spectrum) -> Vec<f64> {
        self.wavelengths.iter().map(|&l| spectrum.eval(l)).collect()
    }

    /// Values on this grid as a [`Spectrum`] that is zero outside it.
    pub fn to_spectrum(&self, values: Vec<f64>) -> anyhow::Result<Spectrum> {
        Ok(Spectrum::new(self.wavelengths.clone(), values, crate::spectrum::Outside::Zero)?)
    }

    /// Checks that `spectrum`'s table covers the whole grid, so that nothing is extended by
    /// an `Outside` rule; `what` names it in the error ("the lamp `A`").
    pub fn check_covered(&self, spectrum: &Spectrum, what: &str) -> anyhow::Result<()> {
        let (lo, hi) = spectrum.range();
        let (g0, g1) = self.range();
        anyhow::ensure!(
            lo <= g0 + 1e-9 && hi >= g1 - 1e-9,
            "{what} is tabulated over {lo}–{hi} nm but the calibration needs {g0}–{g1} nm: \
             give a spectrum that covers the range, or narrow the calibration's `wavelengths:`"
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_weights_integrate_linear_functions_exactly() {
        let g = Grid::new(400.0, 700.0, 10.0).unwrap();
        assert_eq!(g.len(), 31);
        let integral: f64 = (0..g.len()).map(|i| g.weight(i) * (2.0 * g.wavelengths()[i] + 1.0)).sum();
        // ∫_400^700 (2λ + 1) dλ = 700² − 400² + 300
        assert!((integral - (700.0f64.powi(2) - 400.0f64.powi(2) + 300.0)).abs() < 1e-6);
    }

    #[test]
    fn rejects_uneven_and_empty_grids() {
        assert!(Grid::new(400.0, 705.0, 10.0).is_err());
        assert!(Grid::new(700.0, 400.0, 10.0).is_err());
        assert!(Grid::new(400.0, 700.0, 0.0).is_err());
    }

    #[test]
    fn coverage_check_names_the_spectrum() {
        let g = Grid::new(380.0, 780.0, 5.0).unwrap();
        let short = Spectrum::new(vec![400.0, 700.0], vec![1.0, 1.0], crate::spectrum::Outside::Hold).unwrap();
        let err = g.check_covered(&short, "the lamp `A`").unwrap_err().to_string();
        assert!(err.contains("the lamp `A`") && err.contains("380"), "{err}");
    }
}
