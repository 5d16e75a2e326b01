//! The 95 % band of a fitted sensitivity curve (issue 14, item 4), and how much of a known
//! curve it covers.
//!
//! The regularised fit of [`super::sensitivity_fit`] is the posterior mode of a
//! linear-Gaussian model: patch values ρ = A b + ε with ε ~ N(0, σ² I), and the penalty
//! μ ‖L b‖² a Gaussian prior b ~ N(0, (σ²/μ) (LᵀL)⁺) (flat along the null space of L). The
//! posterior is Gaussian,
//!
//! ```text
//! b | ρ ~ N(b̂, σ² (AᵀA + μ LᵀL)⁻¹),      curve band  F b̂ ± 1.96 √diag(F Cov Fᵀ),
//! ```
//!
//! the Bayesian band of smoothing splines (Wahba 1983, "Bayesian 'confidence intervals' for
//! the cross-validated smoothing spline", J. R. Stat. Soc. B 45:133–150). Nychka (1988,
//! "Bayesian confidence intervals for smoothing splines", JASA 83:1134–1143) showed that its
//! coverage *averaged over the curve* is close to nominal even though it can miss at some
//! points, which is what the evaluation measures ([`Band::coverage`]). Unlike the sampling
//! covariance σ² M⁻¹AᵀAM⁻¹ of the estimator it includes the prior's spread, so the band is
//! wide where the chart does not pin the curve down instead of pretending the regulariser's
//! guess is measured.
//!
//! **The prior's components past those fitted.** A PCA prior (and the prior plus a
//! residual) fits the mean and k components, but the training cameras also spread along the
//! components it leaves out: their sample covariance is Σ_j σ_j² p_j p_jᵀ over every j
//! (Jiang et al. 2013's prior is that Gaussian; keeping k components sets the rest to their
//! mean, zero). The band's model puts them back as T z, z ~ N(0, I), T the columns
//! |b₀| σ_j p_j for j > k (b₀ the mean's weight, the curve's scale, since the training curves
//! are unit-norm; [`super::basis::Basis::spread`]), so the posterior covariance of (b, z) is
//!
//! ```text
//! σ² [ M        Aᵀ A_T          ]⁺          A_T = G T,   curve covariance
//!    [ A_TᵀA    A_TᵀA_T + σ² I  ]      ,    [F T] Cov [F T]ᵀ.
//! ```
//!
//! The chart's smooth reflectances barely see those components (fine structure at 10–20
//! nm), so their posterior is close to their prior and the band keeps the width the training
//! set says a camera has there; the curve stays the fit's (z's posterior mean is the part of
//! the fit's residual along A_T, within the noise on these photographs). Without them, on
//! the photographed evaluation with each camera's family left out, the band of the prior
//! plus a residual was 0.3–1 % of the peak wide where the fit missed by 2–4 %, and the truth
//! left it by up to 20 posterior sd with alternating signs every 10–40 nm (measured:
//! coverage 84.2 %; with them 90.4 %).
//!
//! Why not a bootstrap over patches and noise: the posterior costs one k × k inverse per
//! channel, a bootstrap B refits (each a quadratic program, with cross-validation inside
//! for the fine basis) in the evaluation that is already the longest stage; and a bootstrap
//! of a regularised fit resamples around the biased estimate, so it misses the bias that
//! the band must cover. σ² is the residual variance RSS/(n − tr H), so a basis that cannot
//! follow the camera gets a wider band; the non-negativity bound is not part of the
//! posterior, except that the lower edge is clipped at zero.

use serde::{Deserialize, Serialize};

/// The two-sided 95 % point of the standard normal.
pub const Z_95: f64 = 1.959_963_984_540_054;

/// A pointwise 95 % band on the grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Band {
    /// Lower edge (≥ 0).
    pub lower: Vec<f64>,
    /// Upper edge.
    pub upper: Vec<f64>,
}

impl Band {
    /// The band mean ± [`Z_95`] sd, clipped at zero.
    pub fn new(mean: &[f64], sd: &[f64]) -> Band {
        let edge = |sign: f64| mean.iter().zip(sd).map(|(m, s)| (m + sign * Z_95 * s).max(0.0)).collect();
        Band { lower: edge(-1.0), upper: edge(1.0) }
    }

    /// The fraction of grid samples at which `truth` (on the same grid and in the same
    /// units) lies inside the band.
    pub fn coverage(&self, truth: &[f64]) -> f64 {
        let inside = truth.iter().zip(self.lower.iter().zip(&self.upper)).filter(|(t, (lo, hi))| *lo <= *t && *t <= *hi).count();
        inside as f64 / truth.len().max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_band_is_symmetric_clipped_at_zero_and_counts_what_it_covers() {
        let band = Band::new(&[1.0, 0.5, 0.0], &[0.1, 0.5, 0.1]);
        assert!((band.upper[0] - (1.0 + Z_95 * 0.1)).abs() < 1e-12 && (band.lower[0] - (1.0 - Z_95 * 0.1)).abs() < 1e-12);
        assert_eq!((band.lower[1], band.lower[2]), (0.0, 0.0));
        assert!((band.coverage(&[1.0, 1.4, 0.3]) - 2.0 / 3.0).abs() < 1e-12);
    }

    /// The issue's test: the six synthetic out-of-family cameras photographed (8-bit sRGB,
    /// 0.5 % noise, seed 7) and fitted with the fine basis and cross-validated smoothness;
    /// the true curve (scaled onto the fit) lies inside the 95 % band at ≥ 90 % of the
    /// wavelengths on average (measured 96 %). The same fits with a band a quarter as wide
    /// (an under-stated σ, the planted bug) miss the target.
    #[test]
    fn the_band_covers_the_truth_on_the_synthetic_cameras() {
        use crate::calibrate::accuracy::scaled_onto;
        use crate::calibrate::basis::BasisKind;
        use crate::calibrate::grid::Grid;
        use crate::calibrate::sensitivity_fit::Smoothness;
        use crate::calibrate::{synthetic_cameras, testdata};
        let grid = Grid::new(400.0, 720.0, 10.0).unwrap();
        let (mut honest, mut narrow, mut n) = (0.0, 0.0, 0.0);
        for (_, cam) in synthetic_cameras::cameras() {
            let cal = testdata::photographed(&cam, &[], 7, BasisKind::Fine { step_nm: 10.0 }, Smoothness::CrossValidated);
            for (c, ch) in cal.fit.channels.iter().enumerate() {
                let truth = scaled_onto(&grid.sample(&cam.channels[c]), &ch.curve);
                let quarter: Vec<f64> = ch.uncertainty.iter().map(|s| s / 4.0).collect();
                honest += ch.band.coverage(&truth);
                narrow += Band::new(&ch.curve, &quarter).coverage(&truth);
                n += 1.0;
            }
        }
        let (honest, narrow) = (honest / n, narrow / n);
        assert!(honest >= 0.9 && narrow < 0.9, "coverage {honest}, with a quarter of the width {narrow}");
    }

    /// Issue 14, item 4 for the prior plus a 10 nm residual: the six synthetic out-of-family
    /// cameras photographed as `calibration_accuracy` does it (8-bit sRGB, 0.5 % noise, A +
    /// D65, the stage's seeds 1 000 040 …, the prior trained on every measured camera) and
    /// fitted with cross-validated residual weight. The true curve (scaled onto the fit) lies
    /// inside the 95 % band at ≥ 90 % of the wavelengths on average (measured 90.4 %; 87.4 %
    /// before the band counted the prior's components past the two fitted). A band with
    /// two thirds of the width (an under-stated σ, the planted bug) misses the target.
    #[test]
    fn the_prior_residual_band_covers_the_truth_on_the_synthetic_cameras() {
        use crate::calibrate::accuracy::scaled_onto;
        use crate::calibrate::basis::BasisKind;
        use crate::calibrate::grid::Grid;
        use crate::calibrate::sensitivity_fit::Smoothness;
        use crate::calibrate::{synthetic_cameras, testdata};
        let grid = Grid::new(400.0, 720.0, 10.0).unwrap();
        let training = testdata::measured();
        let (mut honest, mut narrow, mut n) = (0.0, 0.0, 0.0);
        // The stage's seed of synthetic camera j: 1 000 000 + (number of measured cameras) + j.
        for (j, (_, cam)) in synthetic_cameras::cameras().into_iter().enumerate() {
            let seed = 1_000_000 + (training.len() + j) as u64;
            let cal = testdata::photographed(&cam, &training, seed, BasisKind::PriorResidual { components: 2, step_nm: 10.0 }, Smoothness::CrossValidated);
            for (c, ch) in cal.fit.channels.iter().enumerate() {
                let truth = scaled_onto(&grid.sample(&cam.channels[c]), &ch.curve);
                let under: Vec<f64> = ch.uncertainty.iter().map(|s| s * 2.0 / 3.0).collect();
                honest += ch.band.coverage(&truth);
                narrow += Band::new(&ch.curve, &under).coverage(&truth);
                n += 1.0;
            }
        }
        let (honest, narrow) = (honest / n, narrow / n);
        eprintln!("prior + residual: band coverage {honest:.3}, with two thirds of the width {narrow:.3}");
        assert!(honest >= 0.9 && narrow < 0.9, "coverage {honest}, with two thirds of the width {narrow}");
    }
}
