//! The least smoothing the noise model allows (issue 14, item 1): cross-validation over τ
//! is indifferent between curves that predict the chart equally well, and on photographed
//! charts it chose τ ≈ 10⁻⁸ and spiky curves. The floor comes from reading the penalty as
//! the prior it is (see [`super::band`]):
//!
//! ```text
//! ‖A b − y‖² + μ ‖D₂ r‖²   is the posterior mode for   y = A b + ε, ε ~ N(0, σ² I),
//!                                                     (D₂ r)_i ~ N(0, s²) independently,
//! with μ = σ² / s².
//! ```
//!
//! s is the spread of a sensitivity curve's second differences on the grid. No camera's
//! curve is rougher than the roughest measured one, so s has an upper bound, and with it μ a
//! lower one:
//!
//! ```text
//! s ≤ κ · peak · (h / 10 nm)²,     μ ≥ σ̄² / (κ · peak · (h / 10 nm)²)²,
//! ```
//!
//! with σ̄² the mean noise variance of the values fitted (the noise model: the patch means'
//! noise and the model floor of [`super::misfit`]), h the grid step (a second difference
//! scales as h²), `peak` the largest value of the curve cross-validation chose, and
//! κ = [`ROUGHNESS`], twice the largest RMS second difference relative to the peak of any
//! camera in `data/cameras/` on a 10 nm grid (0.125, the Nikon D3300; a test checks the
//! bound against the measured and the synthetic cameras). In the units of τ (μ = τ ·
//! tr(AᵀA)/tr(LᵀL)) the floor is [`tau_floor`]; τ = max(cross-validated, floor).

/// κ: the largest RMS second difference of a camera curve on a 10 nm grid, relative to its
/// peak, that the floor allows (twice the roughest measured camera's).
pub const ROUGHNESS: f64 = 0.25;

/// The lower bound on τ for values of mean noise variance `noise_variance` (in the fit's
/// units), a curve of largest value `peak` on a grid of step `step_nm`, and μ = τ ·
/// `mu_per_tau`; zero when the noise or the peak is zero.
pub fn tau_floor(noise_variance: f64, peak: f64, step_nm: f64, mu_per_tau: f64) -> f64 {
    let s = ROUGHNESS * peak * (step_nm / 10.0).powi(2);
    if s > 0.0 && mu_per_tau > 0.0 { noise_variance / (s * s) / mu_per_tau } else { 0.0 }
}

/// RMS of the second differences of `curve` relative to its largest value.
pub fn roughness(curve: &[f64]) -> f64 {
    let peak = curve.iter().copied().fold(0.0, f64::max);
    let n = curve.len().saturating_sub(2).max(1) as f64;
    let sum: f64 = curve.windows(3).map(|w| (w[0] - 2.0 * w[1] + w[2]).powi(2)).sum();
    (sum / n).sqrt() / peak.max(f64::MIN_POSITIVE)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::accuracy::scaled_rel_error;
    use crate::calibrate::basis::BasisKind;
    use crate::calibrate::grid::Grid;
    use crate::calibrate::sensitivity_fit::Smoothness;
    use crate::calibrate::synthetic_cameras;
    use crate::calibrate::testdata::{camera, measured, photographed};

    /// κ is twice the roughest measured camera's RMS second difference (0.1252, so the
    /// bound holds with a factor two to spare), and the synthetic out-of-family cameras are
    /// smoother still: the floor never rules out a real camera's shape.
    #[test]
    fn no_measured_or_synthetic_camera_is_rougher_than_the_floor_allows() {
        let grid = Grid::new(400.0, 720.0, 10.0).unwrap();
        let worst = |cams: &mut dyn Iterator<Item = crate::spectrum::Sensitivities>| {
            cams.flat_map(|c| c.channels.map(|s| roughness(&grid.sample(&s)))).fold(0.0, f64::max)
        };
        let m = worst(&mut measured().into_iter());
        let s = worst(&mut synthetic_cameras::cameras().into_iter().map(|c| c.1));
        assert!((m - 0.125).abs() < 0.001 && (2.0 * m - ROUGHNESS).abs() < 0.001, "measured {m}");
        assert!(s < ROUGHNESS, "synthetic {s}");
    }

    /// The issue's test: the Canon 5D Mark II photographed (8-bit sRGB, 0.5 % noise, seed 7)
    /// and fitted with the fine basis. Cross-validation chose τ ≈ 3·10⁻⁹ for blue (spiky,
    /// 38 % curve error at that τ); the floor lifts it above 10⁻⁶ and the error to ≈ 11 %.
    #[test]
    fn tau_does_not_collapse_on_a_noisy_photographed_chart() {
        let truth = camera("rawtoaces_canon_eos_5d_mark_ii.csv");
        let fine = || BasisKind::Fine { step_nm: 10.0 };
        let cal = photographed(&truth, &[], 7, fine(), Smoothness::CrossValidated);
        let blue = &cal.fit.channels[2];
        let (cv, floor) = (blue.tau_cross_validated.unwrap(), blue.tau_floor.unwrap());
        assert!(cv < 1e-8 && floor > 1e-6 && blue.tau == floor, "τ by CV {cv:e}, floor {floor:e}, used {:e}", blue.tau);
        let t = Grid::new(400.0, 720.0, 10.0).unwrap().sample(&truth.channels[2]);
        let collapsed = photographed(&truth, &[], 7, fine(), Smoothness::Fixed { tau: cv });
        let (after, before) = (scaled_rel_error(&blue.curve, &t), scaled_rel_error(&collapsed.fit.channels[2].curve, &t));
        assert!(after < 0.15 && before > 0.3, "curve error {before} at τ by CV, {after} at the floor");
    }

    #[test]
    fn the_floor_scales_with_the_noise_and_the_grid() {
        let f = tau_floor(1e-6, 2.0, 10.0, 3.0);
        assert!((f - 1e-6 / 0.25 / 3.0).abs() < 1e-18);
        assert!((tau_floor(4e-6, 2.0, 10.0, 3.0) / f - 4.0).abs() < 1e-12);
        assert!((tau_floor(1e-6, 2.0, 5.0, 3.0) / f - 16.0).abs() < 1e-9);
        assert_eq!(tau_floor(0.0, 2.0, 10.0, 3.0), 0.0);
    }
}
