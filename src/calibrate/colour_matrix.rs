//! The camera-to-XYZ matrix of a calibrated camera: the 3 × 3 matrix M that takes the
//! camera's raw RGB of the chart's 24 patches under a lamp closest, in least squares, to
//! their CIE 1931 XYZ under that lamp (the colour-correction matrix of Finlayson & Drew's
//! and every raw converter's, fitted on the calibration's own chart and sensitivities).
//!
//! A camera whose sensitivities are not a linear transform of the colour-matching functions
//! (every real one: the Luther condition fails) maps some colours to the wrong XYZ through
//! any M, so [`ColourMatrix::fit`] also reports the chart's own mean and largest ΔE00 through
//! M: the floor under any ΔE00 measured through it.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::chart::NEUTRALS;
use super::synth::signals;
use crate::spectrum::lab::Lab;
use crate::spectrum::xyz::{self, Xyz};
use crate::spectrum::{Observer, Sensitivities, Spectrum};

/// The observer of every ΔE00 photomatch reports.
pub const OBSERVER: Observer = Observer::Cie1931TwoDegree;

/// M, with what a colour difference through it needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ColourMatrix {
    /// XYZ = matrix · (R, G, B)ᵀ, rows X, Y, Z.
    pub matrix: [[f64; 3]; 3],
    /// The lamp's white point scaled to Y = 1 (the chromaticity of the perfect diffuser).
    pub white: [f64; 3],
    /// The luminance factor Y / Y_white (0 to 1) of the chart's white patch (patch 19)
    /// under the lamp, to turn that patch's measured Y into the perfect diffuser's.
    pub white_patch_y: f64,
    /// Mean ΔE00 over the 24 patches of M · camera RGB against their true XYZ.
    pub chart_delta_e_mean: f64,
    /// The largest of them.
    pub chart_delta_e_max: f64,
}

/// The least-squares M with M · rgb_i ≈ xyz_i (solved by SVD, so a rank-deficient camera
/// is an error rather than a matrix of huge entries).
pub fn least_squares(rgb: &[[f64; 3]], xyz: &[[f64; 3]]) -> anyhow::Result<[[f64; 3]; 3]> {
    anyhow::ensure!(rgb.len() == xyz.len() && rgb.len() >= 3, "a camera-to-XYZ matrix needs 3 or more colours, one XYZ per RGB");
    let a = DMatrix::from_fn(rgb.len(), 3, |i, j| rgb[i][j]);
    let b = DMatrix::from_fn(xyz.len(), 3, |i, j| xyz[i][j]);
    let svd = a.svd(true, true);
    let top = svd.singular_values.max();
    anyhow::ensure!(
        svd.singular_values.min() > 1e-9 * top && top > 0.0,
        "the camera's channels are (nearly) linearly dependent on these colours: no camera-to-XYZ matrix"
    );
    // Solves A Mᵀ = B column by column of B.
    let mt = svd.solve(&b, 0.0).map_err(|e| anyhow::anyhow!("camera-to-XYZ matrix: {e}"))?;
    Ok(std::array::from_fn(|k| std::array::from_fn(|c| mt[(c, k)])))
}

/// M · v.
pub fn apply(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|k| m[k][0] * v[0] + m[k][1] * v[1] + m[k][2] * v[2])
}

impl ColourMatrix {
    /// Fits M for `camera` under `lamp` on the chart `reflectances` (24, chart order).
    pub fn fit(camera: &Sensitivities, lamp: &Spectrum, reflectances: &[Spectrum]) -> anyhow::Result<ColourMatrix> {
        anyhow::ensure!(
            reflectances.len() == super::chart::PATCHES,
            "a camera-to-XYZ matrix is fitted on the chart's {} patches, not {}",
            super::chart::PATCHES,
            reflectances.len()
        );
        let rgb = signals(camera, lamp, reflectances, 1.0);
        let targets: Vec<Xyz> = reflectances.iter().map(|r| xyz::reflective_xyz(r, lamp, OBSERVER)).collect::<Result<_, _>>()?;
        let matrix = least_squares(&rgb, &targets.iter().map(|t| t.to_array()).collect::<Vec<_>>())?;
        let white = xyz::white_point(lamp, OBSERVER)?;
        let errors: Vec<f64> =
            rgb.iter().zip(&targets).map(|(c, t)| Lab::from_xyz(Xyz::from_array(apply(&matrix, *c)), white).delta_e2000(Lab::from_xyz(*t, white))).collect();
        Ok(ColourMatrix {
            matrix,
            white: (white * (1.0 / white.y)).to_array(),
            white_patch_y: targets[NEUTRALS[0]].y / white.y,
            chart_delta_e_mean: errors.iter().sum::<f64>() / errors.len() as f64,
            chart_delta_e_max: errors.iter().copied().fold(0.0, f64::max),
        })
    }

    /// The white point for camera RGB on the scale of `white_patch_rgb`, the chart's white
    /// patch as measured: the lamp's chromaticity at the luminance the perfect diffuser has
    /// beside that patch.
    pub fn white_for(&self, white_patch_rgb: [f64; 3]) -> Xyz {
        let y = apply(&self.matrix, white_patch_rgb)[1] / self.white_patch_y;
        Xyz::from_array(self.white.map(|w| w * y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::ChartSet;

    fn chart() -> Vec<Spectrum> {
        ChartSet::Ohta.patches().iter().map(|p| p.reflectance.clone()).collect()
    }

    fn cie_a() -> Spectrum {
        crate::spectrum::cie::illuminant("A").unwrap()
    }

    /// A camera that *is* the colour-matching functions (Luther condition holds) maps
    /// exactly: M is the identity and the chart's ΔE00 through it is 0.
    #[test]
    fn the_observer_as_a_camera_gets_the_identity_and_no_error() {
        let camera = Sensitivities { channels: OBSERVER.cmf().xyz.clone() };
        let m = ColourMatrix::fit(&camera, &cie_a(), &chart()).unwrap();
        // reflective_xyz scales by k = 100 / ∫ E ȳ, so M = k · I.
        let k = m.matrix[1][1];
        for (i, row) in m.matrix.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let want = if i == j { k } else { 0.0 };
                assert!((v - want).abs() < 1e-9 * k, "M[{i}][{j}] = {v}");
            }
        }
        assert!(m.chart_delta_e_max < 1e-6, "{m:?}");
        assert!((m.white[1] - 1.0).abs() < 1e-12);
        // The ohta white patch reflects about 90 %.
        assert!((0.8..0.95).contains(&m.white_patch_y), "{}", m.white_patch_y);
    }

    /// A real camera (the Nikon D5100 of `data/cameras`) does not meet the Luther
    /// condition, so the chart has a small non-zero error through M; the white from its
    /// white patch has the lamp's chromaticity, at any exposure.
    #[test]
    fn a_real_camera_has_a_small_chart_error_and_an_exposure_free_white() {
        let camera = Sensitivities::read_csv(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/cameras/rawtoaces_nikon_d5100.csv"))).unwrap();
        let lamp = cie_a();
        let m = ColourMatrix::fit(&camera, &lamp, &chart()).unwrap();
        assert!(m.chart_delta_e_mean > 0.05 && m.chart_delta_e_mean < 3.0, "{m:?}");
        let rgb = signals(&camera, &lamp, &chart(), 1.0);
        let w1 = m.white_for(rgb[NEUTRALS[0]]);
        let w2 = m.white_for(rgb[NEUTRALS[0]].map(|v| v * 7.5));
        assert!((w2.y / w1.y - 7.5).abs() < 1e-9);
        let truth = xyz::white_point(&lamp, OBSERVER).unwrap();
        assert!((w1.x / w1.y - truth.x / truth.y).abs() < 1e-12 && (w1.z / w1.y - truth.z / truth.y).abs() < 1e-12);
        // The white patch's own Y through M is close to its true luminance factor × white.
        assert!((apply(&m.matrix, rgb[NEUTRALS[0]])[1] / w1.y - m.white_patch_y).abs() < 1e-12);
    }

    #[test]
    fn dependent_channels_are_refused() {
        let rgb: Vec<[f64; 3]> = (0..24).map(|i| [i as f64, 2.0 * i as f64, 3.0 * i as f64]).collect();
        let e = least_squares(&rgb, &rgb).unwrap_err().to_string();
        assert!(e.contains("linearly dependent"), "{e}");
    }
}
