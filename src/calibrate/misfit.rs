//! Whether a fit's residuals exceed what the noise explains (issue 14, item 4): the sign of
//! a camera the basis cannot represent, for the prior a camera *outside the prior*, which
//! before was visible only as a large residual in a plot.
//!
//! Under the fit's model (the camera inside the basis, independent Gaussian noise of known
//! σ_r on every value used)
//!
//! ```text
//! χ² = Σ_r (ρ_r − ρ̂_r)² / σ_r²  ~  χ²_ν,    ν = n − tr H,
//! ```
//!
//! with tr H, the trace of the hat matrix, the fit's effective number of parameters (exact
//! for an unregularised linear fit, the usual approximation for a regularised one: Hastie &
//! Tibshirani 1990, *Generalized Additive Models*, §3.5). The three channels are pooled (χ²
//! and ν add) into one test, and the camera is flagged when P(χ²_ν ≥ χ²) < [`SIGNIFICANCE`]:
//! a camera the basis does represent is flagged wrongly once in a thousand fits.
//!
//! σ_r² is the noise of a photograph's patch value ([`patch_noise`]: that of the trimmed mean
//! of its N pixels) plus ([`MODEL_FLOOR`] ρ_r)² for what no basis can follow on the solve
//! grid ([`variance`]).

use serde::{Deserialize, Serialize};
use statrs::distribution::{ChiSquared, ContinuousCDF};

use super::chart::PatchSample;
use super::sensitivity_fit::SensitivityFit;

/// The test's significance level.
pub const SIGNIFICANCE: f64 = 1e-3;

/// Relative error every patch value carries beside the pixel noise, as a fraction of the
/// value: the trapezoid rule on the solve grid against the exact integral of the tabulated
/// spectra, 8-bit codes and the response curve. Measured: a camera inside the prior,
/// photographed at 0.5 % noise and fitted with the prior, leaves residuals of 0.015–0.03 %
/// of the largest value (χ²/ν of 5–16 against the pixel noise alone), about 0.1 % of a
/// typical value; 0.3 % covers them with room, while a camera outside the prior leaves
/// χ²/ν of 10⁴–10⁶ against the pixel noise, still 10²–10³ with the floor.
pub const MODEL_FLOOR: f64 = 0.003;

/// The outcome of the test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Misfit {
    /// χ² of the residuals, all channels.
    pub chi_square: f64,
    /// Its degrees of freedom, n − tr H summed over channels.
    pub dof: f64,
    /// P(χ²_ν ≥ χ²) under the model.
    pub p_value: f64,
    /// `p_value` < [`SIGNIFICANCE`]: the residuals exceed what the noise explains.
    pub outside: bool,
}

/// The pooled test of `fit`; `None` when a channel's noise is unknown or no degree of
/// freedom is left.
pub fn test(fit: &SensitivityFit) -> Option<Misfit> {
    let chi_square: f64 = fit.channels.iter().map(|c| c.chi_square).sum::<Option<f64>>()?;
    let dof: f64 = fit.channels.iter().map(|c| c.residuals.len() as f64 - c.effective_parameters).sum();
    let p_value = ChiSquared::new(dof).ok()?.sf(chi_square);
    Some(Misfit { chi_square, dof, p_value, outside: p_value < SIGNIFICANCE })
}

/// σ of the 10 %-trimmed Gaussian sample's standard deviation relative to the Gaussian's:
/// the variance of N(0, 1) between its 10 % and 90 % points, 1 − 2 z φ(z)/0.8 at z = 1.2816.
const TRIMMED_SD: f64 = 0.6616;
/// Variance of the 10 %-trimmed mean of N Gaussian values in units of σ²/N: the Winsorised
/// variance over (1 − 2·0.1)² (Tukey & McLaughlin 1963, Sankhyā A 25:331).
const TRIMMED_MEAN_VARIANCE: f64 = 1.0604;

/// One standard deviation of each channel of a patch's trimmed mean (see the module docs):
/// the pixels' σ from their trimmed spread, over √N.
pub fn patch_noise(sample: &PatchSample) -> [f64; 3] {
    std::array::from_fn(|c| {
        let sigma = sample.spread[c] / TRIMMED_SD;
        (TRIMMED_MEAN_VARIANCE * sigma * sigma / sample.pixels.max(1) as f64).sqrt()
    })
}

/// The variance the test gives a value `value` of noise σ `noise`: σ² + ([`MODEL_FLOOR`] ·
/// value)².
pub fn variance(noise: f64, value: f64) -> f64 {
    noise * noise + (MODEL_FLOOR * value).powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::basis::{Basis, BasisKind};
    use crate::calibrate::grid::Grid;
    use crate::calibrate::sensitivity_fit::Smoothness;
    use crate::calibrate::synthetic_cameras;
    use crate::calibrate::testdata::{measured, photographed};
    use crate::spectrum::Sensitivities;
    use nalgebra::DVector;

    /// A camera inside the prior (mean + 2 components on the 10 nm grid, trained on
    /// `training`): its mean plus `w` spreads along each component, signs alternating by
    /// channel, tabulated on the grid.
    fn inside_the_prior(training: &[Sensitivities], w: f64) -> Sensitivities {
        let g = Grid::new(400.0, 720.0, 10.0).unwrap();
        let basis = Basis::new(&BasisKind::Prior { components: 2 }, &g, training).unwrap();
        let l = basis.penalty.as_ref().unwrap();
        let channel = |c: usize| {
            let b = DVector::from_fn(basis.size(), |j, _| if j == 0 { 1.0 } else { w / l[c][(j, j)] * if (j + c).is_multiple_of(2) { 1.0 } else { -1.0 } });
            g.to_spectrum((&basis.matrices[c] * b).iter().map(|v| v.max(0.0)).collect()).unwrap()
        };
        Sensitivities { channels: [channel(0), channel(1), channel(2)] }
    }

    /// The issue's test, at the flag's level α = 10⁻³ (fixed seeds; a camera inside would be
    /// flagged by chance in one seed of a thousand): a camera inside the prior, photographed
    /// and fitted with the prior, is not flagged; two synthetic out-of-family cameras fitted
    /// with the same prior are, by far.
    #[test]
    fn the_flag_fires_on_a_camera_outside_the_prior_and_not_on_one_inside() {
        let training = measured();
        let prior = || BasisKind::Prior { components: 2 };
        let inside = photographed(&inside_the_prior(&training, 0.8), &training, 1, prior(), Smoothness::None).misfit.unwrap();
        assert!(!inside.outside && inside.p_value > SIGNIFICANCE, "{inside:?}");
        for (name, cam) in synthetic_cameras::cameras().into_iter().filter(|(n, _)| n == "layered sensor" || n == "machine vision, IR tail") {
            let m = photographed(&cam, &training, 1, prior(), Smoothness::None).misfit.unwrap();
            assert!(m.outside && m.chi_square > 10.0 * m.dof, "{name}: {m:?}");
        }
    }
}
