//! Bradford chromatic adaptation and linear / encoded sRGB (IEC 61966-2-1) for previews.

use nalgebra::{Matrix3, Vector3};

use super::Xyz;

/// The Bradford cone-response matrix (Lam 1985; as in CIECAM97s), XYZ → ρ γ β.
const BRADFORD: [[f64; 3]; 3] = [[0.8951, 0.2664, -0.1614], [-0.7502, 1.7135, 0.0367], [0.0389, -0.0685, 1.0296]];

fn matrix(rows: [[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_row_slice(&rows.concat())
}

fn apply(m: &Matrix3<f64>, xyz: Xyz) -> Xyz {
    let v = m * Vector3::from(xyz.to_array());
    Xyz { x: v[0], y: v[1], z: v[2] }
}

/// The Bradford adaptation matrix M⁻¹ diag(ρ_d/ρ_s) M from white `src` to white `dst`.
pub fn bradford_matrix(src: Xyz, dst: Xyz) -> Matrix3<f64> {
    let m = matrix(BRADFORD);
    let (s, d) = (m * Vector3::from(src.to_array()), m * Vector3::from(dst.to_array()));
    let gain = Matrix3::from_diagonal(&d.component_div(&s));
    m.try_inverse().expect("the Bradford matrix is invertible") * gain * m
}

/// `xyz` seen under white `src`, adapted to how it would look under white `dst` (Bradford).
pub fn bradford(xyz: Xyz, src: Xyz, dst: Xyz) -> Xyz {
    apply(&bradford_matrix(src, dst), xyz)
}

/// The D65 white of sRGB, xy = (0.3127, 0.3290), at Y = 1.
pub fn srgb_white() -> Xyz {
    Xyz::from_xy_y(0.3127, 0.3290, 1.0)
}

/// XYZ → linear sRGB, derived from the sRGB primaries R (0.64, 0.33), G (0.30, 0.60),
/// B (0.15, 0.06) and the D65 white: columns of the inverse are the primaries scaled so that
/// R = G = B = 1 is the white.
pub fn xyz_to_linear_srgb_matrix() -> Matrix3<f64> {
    let prim = |x: f64, y: f64| Vector3::new(x / y, 1.0, (1.0 - x - y) / y);
    let p = Matrix3::from_columns(&[prim(0.64, 0.33), prim(0.30, 0.60), prim(0.15, 0.06)]);
    let p_inv = p.try_inverse().expect("sRGB primaries are independent");
    let s = p_inv * Vector3::from(srgb_white().to_array());
    (p * Matrix3::from_diagonal(&s)).try_inverse().expect("sRGB primaries are independent")
}

/// Linear sRGB of `xyz` (D65-relative, white at Y = 1). Values outside [0, 1] are out of gamut
/// and kept.
pub fn xyz_to_linear_srgb(xyz: Xyz) -> [f64; 3] {
    apply(&xyz_to_linear_srgb_matrix(), xyz).to_array()
}

/// XYZ of linear sRGB values (white at Y = 1).
pub fn linear_srgb_to_xyz(rgb: [f64; 3]) -> Xyz {
    apply(&xyz_to_linear_srgb_matrix().try_inverse().expect("invertible"), Xyz::from_array(rgb))
}

/// The sRGB transfer curve (encoding): 12.92 v below 0.0031308, else 1.055 v^(1/2.4) − 0.055.
/// Input is clamped to [0, 1] first (NaN gives 0): this is for previews.
pub fn srgb_encode(v: f64) -> f64 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    if v <= 0.003_130_8 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 }
}

/// The inverse of [`srgb_encode`] on [0, 1]: e/12.92 below 0.04045, else ((e + 0.055)/1.055)^2.4.
pub fn srgb_decode(e: f64) -> f64 {
    let e = if e.is_nan() { 0.0 } else { e.clamp(0.0, 1.0) };
    if e <= 0.040_45 { e / 12.92 } else { ((e + 0.055) / 1.055).powf(2.4) }
}

/// 8-bit sRGB of a relative colour `xyz` (white `white` at any scale, e.g. Y = 100): Bradford
/// to D65, scale the white to Y = 1, linear sRGB, transfer curve, round.
pub fn xyz_to_srgb8(xyz: Xyz, white: Xyz) -> [u8; 3] {
    let d65 = srgb_white();
    let adapted = bradford(xyz, white, d65 * white.y) * (1.0 / white.y);
    xyz_to_linear_srgb(adapted).map(|v| (srgb_encode(v) * 255.0).round() as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_matrix_matches_the_standard() {
        // IEC 61966-2-1 publishes the matrix to 4 decimals.
        let iec = [[3.2406, -1.5372, -0.4986], [-0.9689, 1.8758, 0.0415], [0.0557, -0.2040, 1.0570]];
        let m = xyz_to_linear_srgb_matrix();
        for (r, row) in iec.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                assert!((m[(r, c)] - v).abs() < 1e-3, "({r},{c}) {} vs {v}", m[(r, c)]);
            }
        }
        let w = xyz_to_linear_srgb(srgb_white());
        assert!(w.iter().all(|v| (v - 1.0).abs() < 1e-12), "{w:?}");
        let back = linear_srgb_to_xyz([0.2, 0.5, 0.9]);
        let rgb = xyz_to_linear_srgb(back);
        assert!(rgb.iter().zip([0.2, 0.5, 0.9]).all(|(a, b)| (a - b).abs() < 1e-12));
    }

    #[test]
    fn transfer_curve_round_trips_and_is_continuous() {
        for i in 0..=1000 {
            let v = f64::from(i) / 1000.0;
            assert!((srgb_decode(srgb_encode(v)) - v).abs() < 1e-12);
        }
        // The two pieces meet at 0.0031308 (to the standard's rounding).
        let knee: f64 = 0.003_130_8;
        assert!((12.92 * knee - (1.055 * knee.powf(1.0 / 2.4) - 0.055)).abs() < 1e-7);
        assert_eq!((srgb_encode(-1.0), srgb_encode(f64::NAN)), (0.0, 0.0));
        assert!((srgb_encode(2.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn bradford_maps_white_to_white_and_is_identity_for_equal_whites() {
        let a = Xyz { x: 109.850, y: 100.0, z: 35.585 };
        let d65 = srgb_white() * 100.0;
        let w = bradford(a, a, d65);
        assert!((w - d65).to_array().iter().all(|v| v.abs() < 1e-9), "{w:?}");
        let x = Xyz { x: 20.0, y: 30.0, z: 40.0 };
        assert!((bradford(x, a, a) - x).to_array().iter().all(|v| v.abs() < 1e-12));
        // Lindbloom's Bradford A → D65 matrix, first row: 0.8446965 −0.1179225 0.3948108.
        let m = bradford_matrix(Xyz { x: 1.09850, y: 1.0, z: 0.35585 }, Xyz { x: 0.95047, y: 1.0, z: 1.08883 });
        for (c, v) in [0.8446965, -0.1179225, 0.3948108].iter().enumerate() {
            assert!((m[(0, c)] - v).abs() < 1e-6, "{} vs {v}", m[(0, c)]);
        }
        assert_eq!(xyz_to_srgb8(a, a), [255, 255, 255]);
    }
}
