//! Warps from the unit square to disks and hemispheres, and the MIS power heuristic.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use glam::DVec3;

/// Shirley & Chiu's concentric map of u ∈ [0,1)² to the unit disk (pbrt-v4
/// `SampleUniformDiskConcentric`): uniform, area-preserving, low distortion; pdf 1/π.
pub fn concentric_disk(u: [f64; 2]) -> [f64; 2] {
    let (ox, oy) = (2.0 * u[0] - 1.0, 2.0 * u[1] - 1.0);
    if ox == 0.0 && oy == 0.0 {
        return [0.0, 0.0];
    }
    let (r, theta) = if ox.abs() > oy.abs() { (ox, FRAC_PI_4 * (oy / ox)) } else { (oy, FRAC_PI_2 - FRAC_PI_4 * (ox / oy)) };
    [r * theta.cos(), r * theta.sin()]
}

/// A cosine-distributed direction about +z (Malley's method): pdf cosθ/π.
pub fn cosine_hemisphere(u: [f64; 2]) -> DVec3 {
    let [x, y] = concentric_disk(u);
    DVec3::new(x, y, (1.0 - x * x - y * y).max(0.0).sqrt())
}

/// The density of [`cosine_hemisphere`] for a unit direction `w` (0 below the horizon).
pub fn cosine_hemisphere_pdf(w: DVec3) -> f64 {
    w.z.max(0.0) / PI
}

/// Veach's power heuristic (β = 2) weight of strategy f with pdf `f_pdf`, against g with
/// `g_pdf` (one sample each): f²/(f² + g²). Infinite f_pdf gives 1.
pub fn power_heuristic(f_pdf: f64, g_pdf: f64) -> f64 {
    if f_pdf.is_infinite() {
        return 1.0;
    }
    let (f, g) = (f_pdf * f_pdf, g_pdf * g_pdf);
    if f + g == 0.0 { 0.0 } else { f / (f + g) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::chi2::{Chi2, sphere_test};

    #[test]
    fn concentric_disk_stays_in_the_disk_and_hits_the_centre() {
        assert_eq!(concentric_disk([0.5, 0.5]), [0.0, 0.0]);
        for i in 0..1000 {
            let [x, y] = concentric_disk([(i as f64 * 0.618034) % 1.0, (i as f64 * 0.7548777) % 1.0]);
            assert!(x * x + y * y <= 1.0 + 1e-15);
        }
    }

    #[test]
    fn cosine_sampling_passes_chi_square() {
        let p = sphere_test(Chi2::default(), |u| Some(cosine_hemisphere(u)), cosine_hemisphere_pdf);
        assert!(p > Chi2::ALPHA, "p = {p}");
    }

    #[test]
    fn chi_square_rejects_a_wrong_cosine_sampler() {
        // Uniform hemisphere directions tested against the cosine pdf.
        let uniform = |u: [f64; 2]| {
            let z = u[0];
            let r = (1.0 - z * z).sqrt();
            Some(DVec3::new(r * (2.0 * PI * u[1]).cos(), r * (2.0 * PI * u[1]).sin(), z))
        };
        let p = sphere_test(Chi2::default(), uniform, cosine_hemisphere_pdf);
        assert!(p < Chi2::ALPHA, "p = {p}");
    }

    #[test]
    fn power_heuristic_extremes() {
        assert_eq!(power_heuristic(1.0, 0.0), 1.0);
        assert_eq!(power_heuristic(0.0, 0.0), 0.0);
        assert_eq!(power_heuristic(f64::INFINITY, 1.0), 1.0);
        assert!((power_heuristic(1.0, 1.0) - 0.5).abs() < 1e-15);
    }
}
