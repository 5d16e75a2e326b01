//! Bases for the spectral sensitivities, r_c(λ) = Σ_i b_ci f_i(λ) (physics notes §5.1–5.2):
//! the study notes' N boxes, N Gaussian radial functions, a fine piecewise-linear basis
//! (every few nm, meant to be used with smoothness regularisation), and a prior learned from
//! measured cameras (their mean and principal components per channel, after Jiang et al.
//! 2013, WACV, "What is the space of spectral sensitivity functions for digital color
//! cameras?"), and that prior plus a smooth residual (issue 14, item 2).
//!
//! **The prior plus a smooth residual.** A camera the training set cannot represent pulls
//! the prior's fit towards training shapes (the issue: 15.7/17.0/17.1 % on cameras outside
//! `data/cameras/`). The expansion
//!
//! ```text
//! r(λ) = b₀ m(λ) + Σ_j w_j p_j(λ) + Σ_i e_i h_i(λ)
//! ```
//!
//! adds to the mean m and the principal components p_j the hat functions h_i of the fine
//! basis, and penalises only the residual e:
//!
//! ```text
//! ‖D₂ H e‖² + α ‖H e‖²,    α = (2π h / (λ₁ − λ₀))⁴,
//! ```
//!
//! a Gaussian prior on the residual curve H e (Wahba's smoothness prior, as the fine basis
//! has, plus an amplitude term). D₂ alone leaves straight lines free; a sinusoid of period P
//! sampled every h has ‖D₂ r‖² ≈ (2πh/P)⁴ ‖r‖², so α charges every residual at least what a
//! sinusoid of the grid's whole range costs: wiggles are held by the smoothness, offsets and
//! slopes by the amplitude, none is free. The curve's prior covariance is then the PCA part
//! (flat along the mean and the components, which the chart determines: the `prior` basis
//! is fitted without a penalty too) plus (σ²/μ) H (Hᵀ(D₂ᵀD₂ + αI)H)⁻¹ Hᵀ for the residual,
//! and, in the band only, the training cameras' spread along the components left out
//! ([`Basis::spread`], [`super::band`]).
//! The residual's weight μ is chosen like the fine basis's, by cross-validation with the
//! floor the noise sets ([`super::smoothness_floor`]; the floor bounds a curve's roughness,
//! and the residual is a camera minus a smooth mean, so no rougher). As μ → ∞ the residual
//! vanishes and the fit is the prior's; at the floor it can follow a camera outside the
//! training set with a correction no rougher than a real camera.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::grid::Grid;
use crate::spectrum::Sensitivities;

/// Which basis the sensitivities are expanded in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum BasisKind {
    /// `n` boxes of equal width tiling the grid's range (the notes use 9).
    Boxes {
        /// Number of boxes.
        n: usize,
    },
    /// `n` Gaussians with centres evenly spread over the range and σ = their spacing.
    Gaussian {
        /// Number of Gaussians.
        n: usize,
    },
    /// Linear interpolation between knots every `step_nm` (a multiple of the grid step).
    Fine {
        /// Knot spacing (nm).
        step_nm: f64,
    },
    /// The mean of measured cameras and their first `components` principal components,
    /// per channel (the curves are normalised to unit norm before averaging).
    Prior {
        /// Number of principal components beside the mean.
        components: usize,
    },
    /// The prior's mean and `components` principal components plus a residual of hat
    /// functions every `step_nm`, penalised by smoothness and amplitude (module header).
    PriorResidual {
        /// Number of principal components beside the mean.
        components: usize,
        /// Knot spacing of the residual (nm), as for [`BasisKind::Fine`].
        step_nm: f64,
    },
}

/// A basis sampled on a grid: one matrix F (n_λ × k) per channel, so that the curve on the
/// grid is F b. Only the prior differs between channels.
#[derive(Clone, Debug)]
pub struct Basis {
    /// What it is.
    pub kind: BasisKind,
    /// F for red, green, blue.
    pub matrices: [DMatrix<f64>; 3],
    /// The regulariser L (‖L b‖² is penalised) per channel when the basis brings its own:
    /// for the prior, b_j / σ_j with σ_j the training cameras' spread along component j
    /// (a Gaussian prior on the component weights; the mean's weight is free); for the
    /// prior plus a residual, the residual's smoothness and amplitude only (module header).
    /// `None`: the fit uses smoothness, ‖D₂ F b‖².
    pub penalty: Option<[DMatrix<f64>; 3]>,
    /// For the prior (with or without a residual), per channel, the training cameras'
    /// spread beyond the components kept: columns σ_j p_j (n_λ × t) for every principal
    /// component j past `components`, in units of a unit-norm curve. The fit leaves them
    /// out; the band counts them as the prior's variance ([`super::band`]).
    pub spread: Option<[DMatrix<f64>; 3]>,
}

impl Basis {
    /// Samples `kind` on `grid`. `training` is used by the prior only and must then hold at
    /// least `components + 1` cameras (the camera being calibrated must not be among them).
    pub fn new(kind: &BasisKind, grid: &Grid, training: &[Sensitivities]) -> anyhow::Result<Basis> {
        let l = grid.wavelengths();
        let (l0, l1) = grid.range();
        let one = |f: DMatrix<f64>| [f.clone(), f.clone(), f];
        if let BasisKind::Prior { components } = *kind {
            let (matrices, penalty, spread) = prior(grid, training, components)?;
            return Ok(Basis { kind: kind.clone(), matrices, penalty: Some(penalty), spread: Some(spread) });
        }
        if let BasisKind::PriorResidual { components, step_nm } = *kind {
            let (matrices, penalty, spread) = prior_residual(grid, training, components, step_nm)?;
            return Ok(Basis { kind: kind.clone(), matrices, penalty: Some(penalty), spread: Some(spread) });
        }
        let matrices = match *kind {
            BasisKind::Boxes { n } => {
                anyhow::ensure!(n >= 1 && n < grid.len(), "`boxes: {{n: {n}}}` needs 1 ≤ n < {} (the grid's sample count)", grid.len());
                let width = (l1 - l0) / n as f64;
                // A sample exactly on an inner edge belongs half to each neighbour, so the
                // boxes stay a partition of unity under the trapezoid rule.
                one(DMatrix::from_fn(grid.len(), n, |i, j| {
                    let (a, b) = (l0 + j as f64 * width, l0 + (j + 1) as f64 * width);
                    let x = l[i];
                    let on_edge = |e: f64| (x - e).abs() < 1e-9 && e > l0 + 1e-9 && e < l1 - 1e-9;
                    if on_edge(a) || on_edge(b) {
                        0.5
                    } else if x > a && x < b || (j == 0 && x <= b) || (j + 1 == n && x >= a) {
                        1.0
                    } else {
                        0.0
                    }
                }))
            }
            BasisKind::Gaussian { n } => {
                anyhow::ensure!(n >= 2, "`gaussian: {{n: {n}}}` needs n ≥ 2");
                let spacing = (l1 - l0) / (n - 1) as f64;
                one(DMatrix::from_fn(grid.len(), n, |i, j| {
                    let centre = l0 + j as f64 * spacing;
                    (-0.5 * ((l[i] - centre) / spacing).powi(2)).exp()
                }))
            }
            BasisKind::Fine { step_nm } => one(hats(grid, step_nm, "fine")?),
            BasisKind::Prior { .. } | BasisKind::PriorResidual { .. } => unreachable!("returned above"),
        };
        Ok(Basis { kind: kind.clone(), matrices, penalty: None, spread: None })
    }

    /// Number of coefficients per channel.
    pub fn size(&self) -> usize {
        self.matrices[0].ncols()
    }

    /// Whether `Basis::new` needs training cameras for this kind.
    pub fn needs_training(kind: &BasisKind) -> bool {
        matches!(kind, BasisKind::Prior { .. } | BasisKind::PriorResidual { .. })
    }
}

/// The hat functions every `step_nm` on `grid` (n_λ × knots); `what` names the basis in the
/// error when the step does not fit the grid.
fn hats(grid: &Grid, step_nm: f64, what: &str) -> anyhow::Result<DMatrix<f64>> {
    let l = grid.wavelengths();
    let (l0, l1) = grid.range();
    let ratio = step_nm / grid.step();
    anyhow::ensure!(
        ratio >= 1.0 - 1e-9 && (ratio - ratio.round()).abs() < 1e-9 && ((l1 - l0) / step_nm).fract().abs() < 1e-9,
        "`{what}: {{step_nm: {step_nm}}}` must be a multiple of the grid step {} nm that divides the range {l0}–{l1} nm",
        grid.step()
    );
    let knots = ((l1 - l0) / step_nm).round() as usize + 1;
    // Hat function of knot j: 1 at its knot, falling linearly to 0 at its neighbours.
    Ok(DMatrix::from_fn(grid.len(), knots, |i, j| {
        let t = (l[i] - (l0 + j as f64 * step_nm)).abs() / step_nm;
        (1.0 - t).max(0.0)
    }))
}

/// The second-difference operator D₂ ((n−2) × n).
pub fn second_difference(n: usize) -> DMatrix<f64> {
    DMatrix::from_fn(n - 2, n, |i, j| match j as isize - i as isize {
        0 | 2 => 1.0,
        1 => -2.0,
        _ => 0.0,
    })
}

/// The prior's columns followed by the residual's hat functions, per channel, and the
/// penalty [0 | D₂ H ; 0 | √α H] (module header): the mean and components free, the
/// residual held by smoothness and amplitude.
fn prior_residual(grid: &Grid, training: &[Sensitivities], components: usize, step_nm: f64) -> anyhow::Result<Prior> {
    let (means, _, spread) = prior(grid, training, components)?;
    let h = hats(grid, step_nm, "prior_residual")?;
    let (l0, l1) = grid.range();
    let alpha = (std::f64::consts::TAU * grid.step() / (l1 - l0)).powi(4);
    let (n, k, m) = (grid.len(), components + 1, h.ncols());
    let d2h = second_difference(n) * &h;
    let mut penalty = DMatrix::zeros(n - 2 + n, k + m);
    penalty.view_mut((0, k), (n - 2, m)).copy_from(&d2h);
    penalty.view_mut((n - 2, k), (n, m)).copy_from(&(&h * alpha.sqrt()));
    let channel = |f: &DMatrix<f64>| {
        let mut full = DMatrix::zeros(n, k + m);
        full.view_mut((0, 0), (n, k)).copy_from(f);
        full.view_mut((0, k), (n, m)).copy_from(&h);
        full
    };
    Ok((means.each_ref().map(channel), [penalty.clone(), penalty.clone(), penalty], spread))
}

/// Mean and principal components of the training cameras, per channel, as columns
/// `[mean, pc_1, …, pc_k]`, the penalty diag(0, 1/σ_1, …, 1/σ_k), and the spread beyond
/// them, columns σ_j p_j for j > k ([`Basis::spread`]). The mean column carries the overall
/// scale, so the expansion stays linear in its coefficients.
type Prior = ([DMatrix<f64>; 3], [DMatrix<f64>; 3], [DMatrix<f64>; 3]);
fn prior(grid: &Grid, training: &[Sensitivities], components: usize) -> anyhow::Result<Prior> {
    anyhow::ensure!(
        training.len() > components,
        "`prior: {{components: {components}}}` needs more than {components} training cameras, got {}",
        training.len()
    );
    let channel = |c: usize| -> anyhow::Result<(DMatrix<f64>, DMatrix<f64>, DMatrix<f64>)> {
        // Columns: one unit-norm curve per camera.
        let mut curves = DMatrix::zeros(grid.len(), training.len());
        for (k, cam) in training.iter().enumerate() {
            let v = nalgebra::DVector::from_vec(grid.sample(&cam.channels[c]));
            let norm = v.norm();
            anyhow::ensure!(norm > 0.0, "training camera {k} has an all-zero channel {c} on the calibration grid");
            curves.set_column(k, &(v / norm));
        }
        let mean = curves.column_mean();
        let centred = DMatrix::from_fn(grid.len(), training.len(), |i, k| curves[(i, k)] - mean[i]);
        let svd = centred.svd(true, false);
        let u = svd.u.expect("requested U");
        // nalgebra does not sort singular values; order them.
        let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
        order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
        let mut f = DMatrix::zeros(grid.len(), components + 1);
        let mut penalty = DMatrix::zeros(components + 1, components + 1);
        f.set_column(0, &mean);
        let dof = (training.len() - 1).max(1) as f64;
        // σ_j = s_j / √(n − 1), the training cameras' spread along component j.
        let sigma = |k: usize| svd.singular_values[k] / dof.sqrt();
        for (j, &k) in order.iter().take(components).enumerate() {
            f.set_column(j + 1, &u.column(k));
            // A zero spread (fewer distinct cameras) pins the weight.
            penalty[(j + 1, j + 1)] = 1.0 / sigma(k).max(1e-12);
        }
        let rest = &order[components.min(order.len())..];
        let spread = DMatrix::from_fn(grid.len(), rest.len(), |i, j| sigma(rest[j]) * u[(i, rest[j])]);
        Ok((f, penalty, spread))
    };
    let (r, g, b) = (channel(0)?, channel(1)?, channel(2)?);
    Ok(([r.0, g.0, b.0], [r.1, g.1, b.1], [r.2, g.2, b.2]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::accuracy::{scaled_onto, scaled_rel_error};
    use crate::calibrate::sensitivity_fit::{SensitivityFit, Smoothness, fit};
    use crate::calibrate::{synthetic_cameras, testdata};

    fn grid() -> Grid {
        Grid::new(400.0, 720.0, 5.0).unwrap()
    }

    #[test]
    fn boxes_partition_unity_and_have_the_right_width() {
        let g = grid();
        let b = Basis::new(&BasisKind::Boxes { n: 8 }, &g, &[]).unwrap();
        for i in 0..g.len() {
            assert!((b.matrices[0].row(i).sum() - 1.0).abs() < 1e-12, "row {i}");
        }
        // Each box is 40 nm wide: its trapezoid integral is 40 nm.
        for j in 0..8 {
            let w: f64 = (0..g.len()).map(|i| g.weight(i) * b.matrices[0][(i, j)]).sum();
            assert!((w - 40.0).abs() < 1e-9, "box {j}: {w}");
        }
    }

    #[test]
    fn fine_basis_reproduces_curves_linear_between_knots() {
        let g = grid();
        let b = Basis::new(&BasisKind::Fine { step_nm: 10.0 }, &g, &[]).unwrap();
        assert_eq!(b.size(), 33);
        // Knot values of a line give back the line at every grid sample.
        let coeffs = nalgebra::DVector::from_fn(33, |j, _| 1.0 + j as f64);
        let curve = &b.matrices[1] * coeffs;
        for (i, &l) in g.wavelengths().iter().enumerate() {
            assert!((curve[i] - (1.0 + (l - 400.0) / 10.0)).abs() < 1e-12);
        }
        assert!(Basis::new(&BasisKind::Fine { step_nm: 7.0 }, &g, &[]).is_err());
    }

    /// The fits of `truth` (curves on `g`) from chart values under A and D65 (0.5 % noise,
    /// known; seed 5) with the prior (mean + 2, no penalty) and with the prior plus a 10 nm
    /// residual at `smoothness`.
    fn prior_and_residual_fits(g: &Grid, truth: &[Vec<f64>; 3], smoothness: &Smoothness) -> (SensitivityFit, SensitivityFit) {
        let training = testdata::measured();
        let obs = testdata::chart_values(g, truth, 0.005, 5);
        let chart = testdata::chart(g);
        let fit_with = |kind: BasisKind, s: &Smoothness| fit(g, &chart, &obs, &Basis::new(&kind, g, &training).unwrap(), s).unwrap();
        (fit_with(BasisKind::Prior { components: 2 }, &Smoothness::None), fit_with(BasisKind::PriorResidual { components: 2, step_nm: 10.0 }, smoothness))
    }

    /// A residual weight far above any cross-validation would choose pins the residual to
    /// zero: the curves are the prior's to 0.1 %.
    #[test]
    fn prior_residual_reduces_to_the_prior_when_the_residual_weight_is_huge() {
        let g = Grid::new(400.0, 720.0, 10.0).unwrap();
        let cam = &synthetic_cameras::cameras()[1].1;
        let truth: [Vec<f64>; 3] = std::array::from_fn(|c| g.sample(&cam.channels[c]));
        let (prior, residual) = prior_and_residual_fits(&g, &truth, &Smoothness::Fixed { tau: 1e10 });
        for c in 0..3 {
            let e = scaled_rel_error(&residual.channels[c].curve, &prior.channels[c].curve);
            assert!(e < 1e-3, "channel {c}: {e}");
        }
    }

    /// The synthetic out-of-family cameras (`synthetic_cameras`, the prior trained on every
    /// measured camera) from chart values under A and D65 at 0.5 % noise: the prior's
    /// curves follow training shapes (mean curve error over cameras and channels 0.383),
    /// the residual corrects them (0.148; the test asks ≤ 0.20 and under half the prior's);
    /// the 95 % band of the residual's fit covers the truth at ≥ 90 % of wavelengths on
    /// average (measured 1.000) while staying informative: its mean half-width is under a
    /// quarter of the curve's peak (measured 0.226: wide, as a 15 % curve error needs).
    #[test]
    fn prior_residual_recovers_out_of_family_cameras_better_than_the_prior() {
        let g = Grid::new(400.0, 720.0, 10.0).unwrap();
        let (mut prior_error, mut residual_error, mut coverage, mut width, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (name, cam) in synthetic_cameras::cameras() {
            let truth: [Vec<f64>; 3] = std::array::from_fn(|c| g.sample(&cam.channels[c]));
            let (prior, residual) = prior_and_residual_fits(&g, &truth, &Smoothness::CrossValidated);
            for (c, ((t, ch), pr)) in truth.iter().zip(&residual.channels).zip(&prior.channels).enumerate() {
                let (p, r) = (scaled_rel_error(&pr.curve, t), scaled_rel_error(&ch.curve, t));
                let cover = ch.band.coverage(&scaled_onto(t, &ch.curve));
                eprintln!("{name} channel {c}: prior {p:.4}, prior + residual {r:.4} (τ {:e}), coverage {cover:.3}", ch.tau);
                let peak = ch.curve.iter().copied().fold(0.0, f64::max);
                prior_error += p;
                residual_error += r;
                coverage += cover;
                width += ch.band.upper.iter().zip(&ch.band.lower).map(|(u, l)| 0.5 * (u - l)).sum::<f64>() / ch.curve.len() as f64 / peak;
                n += 1.0;
            }
        }
        let (prior_error, residual_error, coverage, width) = (prior_error / n, residual_error / n, coverage / n, width / n);
        eprintln!("mean: prior {prior_error:.4}, prior + residual {residual_error:.4}, coverage {coverage:.3}, band half-width {width:.3} of the peak");
        assert!(
            residual_error <= 0.20 && residual_error < 0.5 * prior_error && coverage >= 0.9 && width < 0.25,
            "prior {prior_error}, prior + residual {residual_error}, coverage {coverage}, half-width {width}"
        );
    }

    /// The components kept (scaled by their spread σ_j) and the spread past them together
    /// give back the training cameras' sample covariance of unit-norm curves, so the band's
    /// prior is the training set's, with nothing dropped and nothing counted twice.
    #[test]
    fn the_components_and_the_spread_past_them_make_the_training_covariance() {
        let g = Grid::new(400.0, 720.0, 10.0).unwrap();
        let training = testdata::measured();
        let basis = Basis::new(&BasisKind::PriorResidual { components: 2, step_nm: 10.0 }, &g, &training).unwrap();
        let penalty = prior(&g, &training, 2).unwrap().1;
        for (c, penalty) in penalty.iter().enumerate() {
            let curves = DMatrix::from_fn(g.len(), training.len(), |i, k| {
                let v = g.sample(&training[k].channels[c]);
                v[i] / v.iter().map(|x| x * x).sum::<f64>().sqrt()
            });
            let mean = curves.column_mean();
            let centred = DMatrix::from_fn(g.len(), training.len(), |i, k| curves[(i, k)] - mean[i]);
            let covariance = &centred * centred.transpose() / (training.len() - 1) as f64;
            let kept = DMatrix::from_fn(g.len(), 2, |i, j| basis.matrices[c][(i, j + 1)] / penalty[(j + 1, j + 1)]);
            let spread = &basis.spread.as_ref().unwrap()[c];
            let rebuilt = &kept * kept.transpose() + spread * spread.transpose();
            assert_eq!(spread.ncols() + 2, training.len().min(g.len()));
            let error = (&rebuilt - &covariance).norm() / covariance.norm();
            assert!(error < 1e-9, "channel {c}: relative difference {error}");
        }
    }

    #[test]
    fn bad_sizes_are_errors() {
        let g = grid();
        assert!(Basis::new(&BasisKind::Boxes { n: 0 }, &g, &[]).is_err());
        assert!(Basis::new(&BasisKind::Gaussian { n: 1 }, &g, &[]).is_err());
        let err = Basis::new(&BasisKind::Prior { components: 2 }, &g, &[]).unwrap_err().to_string();
        assert!(err.contains("training cameras"), "{err}");
        let cameras = testdata::measured();
        let err = Basis::new(&BasisKind::PriorResidual { components: 2, step_nm: 7.0 }, &g, &cameras).unwrap_err().to_string();
        assert!(err.contains("`prior_residual: {step_nm: 7}` must be a multiple of the grid step"), "{err}");
    }
}
