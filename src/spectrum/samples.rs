//! The colour of reflectance samples under an illuminant, as `photomatch color` reports it:
//! XYZ, xy, L*a*b*, an sRGB preview and, optionally, the N-bin representation's ΔE00 (from
//! the same code as the `spectral_resolution` stage).

use serde::{Deserialize, Serialize};

use super::bins::BoxBins;
use super::cie::Observer;
use super::lab::Lab;
use super::resolution::binned_error;
use super::rgb::xyz_to_srgb8;
use super::xyz::{reflective_xyz, white_point, ColorError};
use super::{Spectrum, Xyz};

/// One sample's colour.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampleColor {
    /// The sample's name (CSV column or patch name).
    pub name: String,
    /// Relative XYZ (the perfect white has Y = 100).
    pub xyz: Xyz,
    /// Chromaticity (x, y); `null` for black.
    pub xy: Option<(f64, f64)>,
    /// L*a*b* against the illuminant's white.
    pub lab: Lab,
    /// 8-bit sRGB preview (Bradford-adapted to D65, clipped to the gamut).
    pub srgb: [u8; 3],
    /// ΔE00 of the N-bin representation against exact integration, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bins_de00: Option<f64>,
}

/// The colours of `samples` under `illuminant`; with `bins`, each sample's N-bin ΔE00 too.
pub fn sample_colors(samples: &[(String, Spectrum)], illuminant: &Spectrum, observer: Observer, bins: Option<BoxBins>) -> Result<Vec<SampleColor>, ColorError> {
    let white = white_point(illuminant, observer)?;
    let refl: Vec<&Spectrum> = samples.iter().map(|(_, s)| s).collect();
    let errors = bins.map(|b| binned_error(&refl, illuminant, observer, b)).transpose()?;
    samples
        .iter()
        .enumerate()
        .map(|(i, (name, r))| {
            let xyz = reflective_xyz(r, illuminant, observer)?;
            Ok(SampleColor {
                name: name.clone(),
                xyz,
                xy: xyz.chromaticity(),
                lab: Lab::from_xyz(xyz, white),
                srgb: xyz_to_srgb8(xyz, white),
                bins_de00: errors.as_ref().map(|e| e.per_sample[i]),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::cie::{illuminant, ChartSet};

    #[test]
    fn chart_under_d65_has_the_expected_neutral_and_red_patches() {
        let samples: Vec<(String, Spectrum)> = ChartSet::Babelcolor.patches().iter().map(|p| (p.name.clone(), p.reflectance.clone())).collect();
        let d65 = illuminant("D65").unwrap();
        let rows = sample_colors(&samples, &d65, Observer::Cie1931TwoDegree, BoxBins::new(380.0, 780.0, 9).ok()).unwrap();
        assert_eq!(rows.len(), 24);
        // White 9.5 reflects ~91 % flat (L* ≈ 96.5) and is near neutral; red (patch 15) has a
        // large +a*, a smaller +b* and L* near 40.
        let white = &rows[18].lab;
        assert!((white.l - 96.5).abs() < 1.0 && white.a.hypot(white.b) < 3.0, "{white:?}");
        let red = &rows[14].lab;
        assert!((35.0..45.0).contains(&red.l) && red.a > 45.0 && (15.0..35.0).contains(&red.b), "{red:?}");
        // The neutral patches preview as grey.
        let [r, g, b] = rows[20].srgb;
        assert!(r.abs_diff(g) <= 3 && g.abs_diff(b) <= 3, "{:?}", rows[20].srgb);
        assert!(rows.iter().all(|r| r.bins_de00.is_some_and(|d| d.is_finite() && d >= 0.0)));
        let json = serde_json::to_value(&rows[0]).unwrap();
        assert!(json.get("bins_de00").is_some() && json["lab"]["l"].is_f64());
    }
}
