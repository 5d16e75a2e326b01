//! Bases for the spectral sensitivities, r_c(λ) = Σ_i b_ci f_i(λ) (physics notes §5.1–5.2):
//! the study notes' N boxes, N Gaussian radial functions, a fine piecewise-linear basis
//! (every few nm, meant to be used with smoothness regularisation), and a prior learned from
//! measured cameras (their mean and principal components per channel, after Jiang et al.
//! 2013, WACV, "What is the space of spectral sensitivity functions for digital color
//! cameras?").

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
    /// (a Gaussian prior on the component weights; the mean's weight is free). `None`:
    /// the fit uses smoothness, ‖D₂ F b‖².
    pub penalty: Option<[DMatrix<f64>; 3]>,
}

impl Basis {
    /// Samples `kind` on `grid`. `training` is used by the prior only and must then hold at
    /// least `components + 1` cameras (the camera being calibrated must not be among them).
    pub fn new(kind: &BasisKind, grid: &Grid, training: &[Sensitivities]) -> anyhow::Result<Basis> {
        let l = grid.wavelengths();
        let (l0, l1) = grid.range();
        let one = |f: DMatrix<f64>| [f.clone(), f.clone(), f];
        if let BasisKind::Prior { components } = *kind {
            let (matrices, penalty) = prior(grid, training, components)?;
            return Ok(Basis { kind: kind.clone(), matrices, penalty: Some(penalty) });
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
            BasisKind::Fine { step_nm } => {
                let ratio = step_nm / grid.step();
                anyhow::ensure!(
                    ratio >= 1.0 - 1e-9 && (ratio - ratio.round()).abs() < 1e-9 && ((l1 - l0) / step_nm).fract().abs() < 1e-9,
                    "`fine: {{step_nm: {step_nm}}}` must be a multiple of the grid step {} nm that divides the range {l0}–{l1} nm",
                    grid.step()
                );
                let knots = ((l1 - l0) / step_nm).round() as usize + 1;
                // Hat function of knot j: 1 at its knot, falling linearly to 0 at its neighbours.
                one(DMatrix::from_fn(grid.len(), knots, |i, j| {
                    let t = (l[i] - (l0 + j as f64 * step_nm)).abs() / step_nm;
                    (1.0 - t).max(0.0)
                }))
            }
            BasisKind::Prior { .. } => unreachable!("returned above"),
        };
        Ok(Basis { kind: kind.clone(), matrices, penalty: None })
    }

    /// Number of coefficients per channel.
    pub fn size(&self) -> usize {
        self.matrices[0].ncols()
    }

    /// Whether `Basis::new` needs training cameras for this kind.
    pub fn needs_training(kind: &BasisKind) -> bool {
        matches!(kind, BasisKind::Prior { .. })
    }
}

/// Mean and principal components of the training cameras, per channel, as columns
/// `[mean, pc_1, …, pc_k]`, and the penalty diag(0, 1/σ_1, …, 1/σ_k). The mean column
/// carries the overall scale, so the expansion stays linear in its coefficients.
type Prior = ([DMatrix<f64>; 3], [DMatrix<f64>; 3]);
fn prior(grid: &Grid, training: &[Sensitivities], components: usize) -> anyhow::Result<Prior> {
    anyhow::ensure!(
        training.len() > components,
        "`prior: {{components: {components}}}` needs more than {components} training cameras, got {}",
        training.len()
    );
    let channel = |c: usize| -> anyhow::Result<(DMatrix<f64>, DMatrix<f64>)> {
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
        for (j, &k) in order.iter().take(components).enumerate() {
            f.set_column(j + 1, &u.column(k));
            // σ_j = s_j / √(n − 1); a zero spread (fewer distinct cameras) pins the weight.
            let sigma = svd.singular_values[k] / dof.sqrt();
            penalty[(j + 1, j + 1)] = 1.0 / sigma.max(1e-12);
        }
        Ok((f, penalty))
    };
    let (r, g, b) = (channel(0)?, channel(1)?, channel(2)?);
    Ok(([r.0, g.0, b.0], [r.1, g.1, b.1]))
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn bad_sizes_are_errors() {
        let g = grid();
        assert!(Basis::new(&BasisKind::Boxes { n: 0 }, &g, &[]).is_err());
        assert!(Basis::new(&BasisKind::Gaussian { n: 1 }, &g, &[]).is_err());
        let err = Basis::new(&BasisKind::Prior { components: 2 }, &g, &[]).unwrap_err().to_string();
        assert!(err.contains("training cameras"), "{err}");
    }
}
