//! The projective map between chart coordinates (u, v) ∈ [0, 1]² and image pixels (x, y):
//! the direct linear transform from four point correspondences (Hartley & Zisserman,
//! "Multiple View Geometry", 2nd ed., §4.1), solved exactly with h₃₃ = 1.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// A 3 × 3 homography H with (x, y, 1)ᵀ ∝ H (u, v, 1)ᵀ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Homography {
    forward: Matrix3<f64>,
    inverse: Matrix3<f64>,
}

impl Homography {
    /// The homography taking the unit square's corners (0,0), (1,0), (1,1), (0,1) to
    /// `corners` (pixels, in that order). Fails when three corners are collinear.
    pub fn from_unit_square(corners: [[f64; 2]; 4]) -> anyhow::Result<Homography> {
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        // Each pair gives  x (h₃₁u + h₃₂v + 1) = h₁₁u + h₁₂v + h₁₃  and the same for y.
        let mut a = SMatrix::<f64, 8, 8>::zeros();
        let mut b = SVector::<f64, 8>::zeros();
        for (k, ([u, v], [x, y])) in square.iter().zip(corners).enumerate() {
            a.set_row(2 * k, &SMatrix::<f64, 1, 8>::from_row_slice(&[*u, *v, 1.0, 0.0, 0.0, 0.0, -u * x, -v * x]));
            a.set_row(2 * k + 1, &SMatrix::<f64, 1, 8>::from_row_slice(&[0.0, 0.0, 0.0, *u, *v, 1.0, -u * y, -v * y]));
            b[2 * k] = x;
            b[2 * k + 1] = y;
        }
        let h = a.lu().solve(&b).ok_or_else(|| anyhow::anyhow!("the chart corners {corners:?} are degenerate (three on a line): check their order and values"))?;
        let forward = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0);
        let inverse = forward.try_inverse().ok_or_else(|| anyhow::anyhow!("the chart corners {corners:?} give a singular projection"))?;
        Ok(Homography { forward, inverse })
    }

    /// Pixel position of chart point (u, v).
    pub fn to_image(&self, u: f64, v: f64) -> [f64; 2] {
        project(&self.forward, u, v)
    }

    /// Chart coordinates of pixel position (x, y).
    pub fn to_chart(&self, x: f64, y: f64) -> [f64; 2] {
        project(&self.inverse, x, y)
    }
}

fn project(m: &Matrix3<f64>, a: f64, b: f64) -> [f64; 2] {
    let p = m * Vector3::new(a, b, 1.0);
    [p.x / p.z, p.y / p.z]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_corners_exactly_and_inverts() {
        let corners = [[12.0, 30.0], [410.0, 10.0], [430.0, 300.0], [5.0, 280.0]];
        let h = Homography::from_unit_square(corners).unwrap();
        for (uv, c) in [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]].iter().zip(corners) {
            let p = h.to_image(uv[0], uv[1]);
            assert!((p[0] - c[0]).abs() < 1e-9 && (p[1] - c[1]).abs() < 1e-9);
        }
        let p = h.to_image(0.3, 0.7);
        let back = h.to_chart(p[0], p[1]);
        assert!((back[0] - 0.3).abs() < 1e-12 && (back[1] - 0.7).abs() < 1e-12);
    }

    #[test]
    fn perspective_keeps_straight_lines_straight() {
        let h = Homography::from_unit_square([[0.0, 0.0], [100.0, 10.0], [90.0, 80.0], [5.0, 95.0]]).unwrap();
        let (a, b, m) = (h.to_image(0.0, 0.5), h.to_image(1.0, 0.5), h.to_image(0.4, 0.5));
        let cross = (b[0] - a[0]) * (m[1] - a[1]) - (b[1] - a[1]) * (m[0] - a[0]);
        assert!(cross.abs() < 1e-9);
    }

    #[test]
    fn collinear_corners_are_rejected() {
        assert!(Homography::from_unit_square([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]).is_err());
    }
}
