//! Recovering spectral sensitivities from linear patch values (physics notes §5.1–5.2).
//!
//! For patch p photographed under lamp E with relative exposure t, channel c measures
//!
//! ```text
//! ρ_pc = t Σ_λ w_λ R_p(λ) E(λ) r_c(λ) = (G r_c)_p,     r_c = F b_c,
//! ```
//!
//! with trapezoid weights w_λ. Per channel we solve the non-negative, Tikhonov-regularised
//! least-squares problem (Finlayson, Hordley & Hubel 1998, "Recovering device sensitivities
//! with quadratic programming")
//!
//! ```text
//! min_b ‖G F b − ρ‖² + μ ‖L b‖²   subject to  F b ≥ 0,
//! ```
//!
//! where L = D₂ F (D₂ the second difference on the grid; smoothness) or the basis's own
//! penalty (the prior's Gaussian weight prior), by quadratic programming (Clarabel). The
//! weight μ = τ · tr(AᵀA)/tr(LᵀL) (A = GF) is either given as τ or chosen by
//! leave-one-patch-out cross-validation over a fixed logarithmic grid of τ.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::band::Band;
use super::basis::{Basis, second_difference};
use super::grid::Grid;

/// The light the chart was photographed under, and the patch values measured.
#[derive(Clone, Debug)]
pub struct Observation {
    /// The lamp's spectral power on the grid (relative units shared by all observations).
    pub lamp: Vec<f64>,
    /// Relative exposure (exposure time × gain) of this photograph.
    pub exposure: f64,
    /// Linear patch values, one per reflectance, red/green/blue.
    pub rgb: Vec<[f64; 3]>,
    /// Whether patch p is usable (not clipped, not near black) in each channel.
    pub valid: Vec<[bool; 3]>,
    /// One standard deviation of each patch value's noise, when known (the misfit test of
    /// [`super::misfit`] needs it).
    pub noise: Option<Vec<[f64; 3]>>,
}

/// How much smoothness regularisation to use.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Smoothness {
    /// None: plain non-negative least squares.
    None,
    /// This relative weight τ.
    Fixed {
        /// τ ≥ 0.
        tau: f64,
    },
    /// τ chosen by leave-one-patch-out cross-validation: the best of 10⁻⁸ … 10⁻² in
    /// decades, refined to the better half decade beside it; never below the floor the
    /// noise model sets ([`super::smoothness_floor`]) when the noise is known.
    CrossValidated,
}

/// One channel's fit and its diagnostics.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ChannelFit {
    /// The basis coefficients b_c.
    pub coefficients: Vec<f64>,
    /// The recovered curve F b_c on the grid.
    pub curve: Vec<f64>,
    /// One standard deviation of the curve on the grid under the posterior of the
    /// linear-Gaussian model the fit is the mode of ([`super::band`]), with the residual
    /// variance as noise level.
    pub uncertainty: Vec<f64>,
    /// The 95 % band, F b̂ ± 1.96 `uncertainty`, clipped at zero.
    pub band: Band,
    /// The effective number of parameters tr H (H the hat matrix A M⁻¹ Aᵀ).
    pub effective_parameters: f64,
    /// Σ residual² / variance over the rows used, the variance the noise plus the model
    /// floor ([`super::misfit::variance`]), when every observation's noise is known.
    pub chi_square: Option<f64>,
    /// The relative regularisation weight used.
    pub tau: f64,
    /// Root-mean-square leave-one-patch-out prediction error relative to the largest
    /// value, for the τ cross-validation chose (absent unless cross-validated).
    pub cv_rms: Option<f64>,
    /// The τ cross-validation chose, before the floor (absent unless cross-validated).
    pub tau_cross_validated: Option<f64>,
    /// The least τ the noise model allows ([`super::smoothness_floor`]); τ is the larger of
    /// it and the cross-validated one. Absent unless cross-validated with known noise.
    pub tau_floor: Option<f64>,
    /// Singular values of A = G F, normalised by the largest, in decreasing order.
    pub singular_values: Vec<f64>,
    /// σ_max/σ_min of A; absent when A is singular.
    pub condition_number: Option<f64>,
    /// Number of normalised singular values of A above 10⁻² (physics notes §5.1: what a
    /// ColorChecker pins down at ~1% noise).
    pub effective_rank: usize,
    /// Measured minus predicted value of each row used, relative to the largest value.
    pub residuals: Vec<f64>,
    /// Which (observation, patch) each residual belongs to.
    pub rows: Vec<(usize, usize)>,
}

/// The three channels' fits.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SensitivityFit {
    /// Red, green, blue.
    pub channels: [ChannelFit; 3],
}

/// Decimal exponents of the τ values cross-validation starts from.
pub const TAU_DECADES: [i32; 7] = [-8, -7, -6, -5, -4, -3, -2];

/// Fits the three channels. `reflectances` are the chart's patches on `grid`; every
/// observation lists the same patches in the same order.
pub fn fit(grid: &Grid, reflectances: &[Vec<f64>], observations: &[Observation], basis: &Basis, smoothness: &Smoothness) -> anyhow::Result<SensitivityFit> {
    anyhow::ensure!(!observations.is_empty(), "the sensitivity fit needs at least one photograph");
    for (o, obs) in observations.iter().enumerate() {
        anyhow::ensure!(
            obs.rgb.len() == reflectances.len() && obs.valid.len() == reflectances.len(),
            "photograph {o} has {} patch values but the chart has {} reflectances",
            obs.rgb.len(),
            reflectances.len()
        );
        anyhow::ensure!(obs.lamp.len() == grid.len(), "photograph {o}: lamp not sampled on the calibration grid");
        anyhow::ensure!(obs.exposure > 0.0 && obs.exposure.is_finite(), "photograph {o}: exposure must be positive, got {}", obs.exposure);
    }
    let channel = |c: usize| fit_channel(grid, reflectances, observations, basis, c, smoothness);
    Ok(SensitivityFit { channels: [channel(0)?, channel(1)?, channel(2)?] })
}

/// The regularisation operator L of channel `c`: the basis's own penalty, else D₂ F.
pub(super) fn penalty(grid: &Grid, basis: &Basis, c: usize) -> DMatrix<f64> {
    match &basis.penalty {
        Some(l) => l[c].clone(),
        None => second_difference(grid.len()) * &basis.matrices[c],
    }
}

/// The rows (observation, patch) usable in channel `c`, G restricted to them, and the
/// measured values of those rows.
pub(super) fn design(grid: &Grid, reflectances: &[Vec<f64>], observations: &[Observation], c: usize) -> (Vec<(usize, usize)>, DMatrix<f64>, DVector<f64>) {
    let rows: Vec<(usize, usize)> = observations
        .iter()
        .enumerate()
        .flat_map(|(o, obs)| (0..reflectances.len()).filter(move |&p| obs.valid[p][c]).map(move |p| (o, p)))
        .collect();
    let g = DMatrix::from_fn(rows.len(), grid.len(), |r, i| {
        let (o, p) = rows[r];
        let obs = &observations[o];
        obs.exposure * grid.weight(i) * reflectances[p][i] * obs.lamp[i]
    });
    let rho = DVector::from_fn(rows.len(), |r, _| observations[rows[r].0].rgb[rows[r].1][c]);
    (rows, g, rho)
}

const CHANNEL: [&str; 3] = ["red", "green", "blue"];

fn fit_channel(grid: &Grid, reflectances: &[Vec<f64>], observations: &[Observation], basis: &Basis, c: usize, smoothness: &Smoothness) -> anyhow::Result<ChannelFit> {
    let (f, l, spread) = (&basis.matrices[c], &penalty(grid, basis, c), basis.spread.as_ref().map(|s| &s[c]));
    let (rows, g, rho) = design(grid, reflectances, observations, c);
    let k = f.ncols();
    let regularised = !matches!(smoothness, Smoothness::None | Smoothness::Fixed { tau: 0.0 });
    // Unregularised, every coefficient needs an equation; regularised, the null space of D₂
    // (straight lines) needs two, and cross-validation needs some to leave out.
    let needed = if regularised { 4 } else { k };
    anyhow::ensure!(
        rows.len() >= needed,
        "only {} valid patch values in the {} channel but the {} fit needs at least {needed}: \
         fix the clipped or near-black patches (exposure), add a photograph, or use a smaller or regularised basis",
        rows.len(),
        CHANNEL[c],
        if regularised { "regularised" } else { "unregularised" }
    );
    // Scale rows so the largest value is 1; the coefficients keep the data's units.
    let scale = rho.amax();
    anyhow::ensure!(scale > 0.0, "every valid patch value in the {} channel is zero: the photograph is black", CHANNEL[c]);
    let a = (&g * f) / scale;
    let y = &rho / scale;
    let ata = a.transpose() * &a;
    let ltl = l.transpose() * l;
    let mu_per_tau = if ltl.trace() > 0.0 { ata.trace() / ltl.trace() } else { 0.0 };

    let solve = |mu: f64, keep: &dyn Fn(usize) -> bool| -> anyhow::Result<DVector<f64>> {
        let idx: Vec<usize> = (0..rows.len()).filter(|&r| keep(r)).collect();
        let a_k = a.select_rows(&idx);
        let y_k = y.select_rows(&idx);
        let p = 2.0 * (a_k.transpose() * &a_k + mu * &ltl);
        let q = -2.0 * a_k.transpose() * y_k;
        super::qp::solve(&p, &q, f, None)
    };

    // Residuals are relative to `scale`, so is each value's noise.
    let noise: Option<Vec<f64>> = rows.iter().map(|&(o, p)| observations[o].noise.as_ref().map(|n| n[p][c] / scale).filter(|s| *s > 0.0)).collect();

    let (tau, cv_rms) = match smoothness {
        Smoothness::None => (0.0, None),
        Smoothness::Fixed { tau } => {
            anyhow::ensure!(*tau >= 0.0 && tau.is_finite(), "smoothness tau must be ≥ 0, got {tau}");
            (*tau, None)
        }
        Smoothness::CrossValidated => {
            // Leave out one patch at a time from every photograph (the same surface under
            // another lamp is not an independent test); RMS over all left-out values.
            let cv = |tau: f64| -> anyhow::Result<f64> {
                let mut sse = 0.0;
                for patch in 0..reflectances.len() {
                    let held: Vec<usize> = (0..rows.len()).filter(|&r| rows[r].1 == patch).collect();
                    if held.is_empty() {
                        continue;
                    }
                    let b = solve(tau * mu_per_tau, &|i| rows[i].1 != patch)?;
                    sse += held.iter().map(|&r| ((a.row(r) * &b)[0] - y[r]).powi(2)).sum::<f64>();
                }
                Ok((sse / rows.len() as f64).sqrt())
            };
            // Whole decades first, then the half decades either side of the best.
            let mut tried: Vec<(f64, f64)> = Vec::new();
            for tau in TAU_DECADES.map(|e| 10f64.powi(e)) {
                tried.push((tau, cv(tau)?));
            }
            let best = tried.iter().copied().min_by(|x, y| x.1.total_cmp(&y.1)).expect("non-empty");
            for tau in [best.0 / 10f64.sqrt(), best.0 * 10f64.sqrt()] {
                tried.push((tau, cv(tau)?));
            }
            let best = tried.into_iter().min_by(|x, y| x.1.total_cmp(&y.1)).expect("non-empty");
            (best.0, Some(best.1))
        }
    };
    let mut b = solve(tau * mu_per_tau, &|_| true)?;
    let tau_cross_validated = cv_rms.map(|_| tau);
    let tau_floor = match (&noise, tau_cross_validated) {
        (Some(sd), Some(_)) => {
            let variance = sd.iter().map(|s| s * s).sum::<f64>() / sd.len() as f64;
            let peak = (f * &b).max();
            Some(super::smoothness_floor::tau_floor(variance, peak, grid.step(), mu_per_tau))
        }
        _ => None,
    };
    let tau = match tau_floor {
        Some(floor) if floor > tau => {
            b = solve(floor * mu_per_tau, &|_| true)?;
            floor
        }
        _ => tau,
    };
    let mu = tau * mu_per_tau;
    let residuals: Vec<f64> = (&y - &a * &b).iter().copied().collect();

    let svd = a.clone().svd(false, false);
    let mut sv: Vec<f64> = svd.singular_values.iter().copied().collect();
    sv.sort_by(|x, y| y.total_cmp(x));
    let smax = sv.first().copied().unwrap_or(0.0);
    let smin = if sv.len() == k { sv.last().copied().unwrap_or(0.0) } else { 0.0 };
    let normalised: Vec<f64> = sv.iter().map(|s| if smax > 0.0 { s / smax } else { 0.0 }).collect();
    let condition_number = (smin > smax * 1e-15).then(|| smax / smin);
    let effective_rank = normalised.iter().filter(|&&s| s > 1e-2).count();

    // The posterior (band.rs): Cov b = σ² M⁺, M = AᵀA + μ LᵀL, σ² = RSS/(n − tr H).
    let m_inv = (&ata + mu * &ltl).pseudo_inverse(1e-12 * smax * smax).map_err(|e| anyhow::anyhow!("{e}"))?;
    let hat_trace = (&a * &m_inv * a.transpose()).trace();
    let rss: f64 = residuals.iter().map(|r| r * r).sum();
    let sigma2 = rss / (rows.len() as f64 - hat_trace).max(1.0);
    let curve_cov = match spread {
        None => f * (m_inv * sigma2) * f.transpose(),
        Some(t) => {
            // The prior's components past those fitted, T z with z ~ N(0, I) and T = |b₀| S
            // (S the unit-norm spread, b₀ the mean's weight: the curve's scale), join b in
            // the posterior (band.rs): precision [M, AᵀA_T; A_Tᵀ A, A_TᵀA_T + σ² I] / σ².
            let t = t * b[0].abs();
            let a_t = (&g * &t) / scale;
            let (q, r) = (k, t.ncols());
            let mut precision = DMatrix::zeros(q + r, q + r);
            precision.view_mut((0, 0), (q, q)).copy_from(&(&ata + mu * &ltl));
            precision.view_mut((0, q), (q, r)).copy_from(&(a.transpose() * &a_t));
            precision.view_mut((q, 0), (r, q)).copy_from(&(a_t.transpose() * &a));
            precision.view_mut((q, q), (r, r)).copy_from(&(a_t.transpose() * &a_t + DMatrix::identity(r, r) * sigma2));
            let cov = precision.pseudo_inverse(1e-12 * smax * smax).map_err(|e| anyhow::anyhow!("{e}"))? * sigma2;
            let mut curves = DMatrix::zeros(f.nrows(), q + r);
            curves.view_mut((0, 0), (f.nrows(), q)).copy_from(f);
            curves.view_mut((0, q), (f.nrows(), r)).copy_from(&t);
            &curves * cov * curves.transpose()
        }
    };
    let uncertainty: Vec<f64> = (0..f.nrows()).map(|i| curve_cov[(i, i)].max(0.0).sqrt()).collect();
    let mean: Vec<f64> = (f * &b).iter().copied().collect();
    let band = Band::new(&mean, &uncertainty);
    let curve: Vec<f64> = mean.iter().map(|v| v.max(0.0)).collect();
    let chi_square = noise.map(|sd| (0..rows.len()).map(|r| residuals[r].powi(2) / super::misfit::variance(sd[r], y[r])).sum());
    Ok(ChannelFit {
        coefficients: b.iter().copied().collect(),
        curve,
        uncertainty,
        band,
        effective_parameters: hat_trace,
        chi_square,
        tau,
        cv_rms,
        tau_cross_validated,
        tau_floor,
        singular_values: normalised,
        condition_number,
        effective_rank,
        residuals,
        rows,
    })
}

/// Linear camera values the curves predict for `reflectances` under `lamp` (both on `grid`).
pub fn predict(grid: &Grid, curves: &[Vec<f64>; 3], lamp: &[f64], reflectances: &[Vec<f64>]) -> Vec<[f64; 3]> {
    reflectances
        .iter()
        .map(|r| std::array::from_fn(|c| (0..grid.len()).map(|i| grid.weight(i) * r[i] * lamp[i] * curves[c][i]).sum()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::basis::BasisKind;
    use crate::calibrate::testdata;

    fn grid() -> Grid {
        Grid::new(400.0, 720.0, 5.0).unwrap()
    }

    /// Noise-free patch values of `truth` (curves on the grid) under `lamp`.
    fn observe(g: &Grid, truth: &[Vec<f64>; 3], lamp: Vec<f64>, chart: &[Vec<f64>]) -> Observation {
        let rgb = predict(g, truth, &lamp, chart);
        Observation { lamp, exposure: 1.0, valid: vec![[true; 3]; rgb.len()], rgb, noise: None }
    }

    fn rel_err(fit: &[f64], truth: &[f64]) -> f64 {
        let num: f64 = fit.iter().zip(truth).map(|(a, b)| (a - b).powi(2)).sum();
        (num / truth.iter().map(|b| b * b).sum::<f64>()).sqrt()
    }

    #[test]
    fn every_basis_recovers_a_camera_it_can_represent_exactly() {
        let g = grid();
        let chart = testdata::chart(&g);
        let a = testdata::lamp("A", &g);
        let d65 = testdata::lamp("D65", &g);
        for kind in [BasisKind::Boxes { n: 9 }, BasisKind::Gaussian { n: 8 }] {
            let basis = Basis::new(&kind, &g, &[]).unwrap();
            // A camera inside the basis: positive coefficients 1, 2, 3, ...
            let truth: [Vec<f64>; 3] = std::array::from_fn(|c| {
                let b = DVector::from_fn(basis.size(), |j, _| 1.0 + ((j + c) % 4) as f64);
                (&basis.matrices[c] * b).iter().copied().collect()
            });
            let obs = [observe(&g, &truth, a.clone(), &chart), observe(&g, &truth, d65.clone(), &chart)];
            let fit = fit(&g, &chart, &obs, &basis, &Smoothness::None).unwrap();
            for (c, (channel, truth)) in fit.channels.iter().zip(&truth).enumerate() {
                let e = rel_err(&channel.curve, truth);
                assert!(e < 1e-3, "{kind:?} channel {c}: relative error {e}");
            }
        }
    }

    /// The fine basis with cross-validated smoothness, noise-free, under A and D65.
    fn fine_fit_error(truth: &[Vec<f64>; 3]) -> [f64; 3] {
        let g = grid();
        let chart = testdata::chart(&g);
        let a = testdata::lamp("A", &g);
        let d65 = testdata::lamp("D65", &g);
        let obs = [observe(&g, truth, a, &chart), observe(&g, truth, d65, &chart)];
        let basis = Basis::new(&BasisKind::Fine { step_nm: 5.0 }, &g, &[]).unwrap();
        let fit = fit(&g, &chart, &obs, &basis, &Smoothness::CrossValidated).unwrap();
        for ch in &fit.channels {
            assert!(ch.residuals.iter().all(|r| r.abs() < 1e-2), "{:?}", ch.residuals);
            assert!(ch.cv_rms.is_some() && ch.tau > 0.0);
        }
        std::array::from_fn(|c| rel_err(&fit.channels[c].curve, &truth[c]))
    }

    #[test]
    fn fine_basis_recovers_a_smooth_camera_to_two_percent_without_noise() {
        // Smooth single-peaked curves (Gaussians of 30–40 nm σ) at typical peak positions.
        let g = grid();
        let truth: [Vec<f64>; 3] = std::array::from_fn(|c| {
            let (centre, sigma, height) = [(600.0, 30.0, 0.6), (530.0, 40.0, 1.0), (460.0, 30.0, 0.8)][c];
            g.wavelengths().iter().map(|l| height * (-0.5 * ((l - centre) / sigma).powi(2)).exp()).collect()
        });
        let e = fine_fit_error(&truth);
        assert!(e.iter().all(|&e| e < 0.02), "relRMSE {e:?}");
    }

    #[test]
    fn fine_basis_on_a_real_camera_is_limited_by_the_chart_not_the_solver() {
        // The Nikon D5100 sampled at 5 nm is inside the basis, but 24 patches under two
        // lamps leave part of it undetermined; the oracle τ reaches 2.9 / 1.1 / 2.3 %
        // (measured with Smoothness::Fixed), cross-validation must stay within 4 %.
        let g = grid();
        let cam = testdata::camera("rawtoaces_nikon_d5100.csv");
        let truth: [Vec<f64>; 3] = std::array::from_fn(|c| g.sample(&cam.channels[c]));
        let e = fine_fit_error(&truth);
        assert!(e.iter().all(|&e| e < 0.04), "relRMSE {e:?}");
    }

    #[test]
    fn too_few_valid_patches_is_a_clear_error() {
        let g = grid();
        let chart = testdata::chart(&g);
        let basis = Basis::new(&BasisKind::Boxes { n: 9 }, &g, &[]).unwrap();
        let truth: [Vec<f64>; 3] = std::array::from_fn(|_| vec![1.0; g.len()]);
        let mut obs = observe(&g, &truth, vec![1.0; g.len()], &chart);
        for v in obs.valid.iter_mut().skip(8) {
            v[2] = false;
        }
        let err = fit(&g, &chart, &[obs], &basis, &Smoothness::None).unwrap_err().to_string();
        assert!(err.contains("only 8 valid patch values in the blue channel") && err.contains("at least 9"), "{err}");
    }
}
