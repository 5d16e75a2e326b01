//! A render's numerical health (issue 16, item 4): how many samples could not be evaluated,
//! and the fireflies, the samples that stand far out of their pixel.
//!
//! A firefly is a rare path of huge weight (a caustic found by BSDF sampling, a light seen
//! through a narrow lobe): the estimate stays unbiased, but one sample then carries most of
//! its pixel's value and the pixel's standard error says little. For a pixel of n samples
//! with mean m and largest sample x_max, the largest sample's **share** of the pixel is
//! x_max / (n m): 1/n when every sample is equal, → 1 when one sample is all there is. A
//! pixel is counted as a firefly pixel when its share exceeds [`FIREFLY_SHARE`]; the
//! largest samples are listed with their ratio to the image's mean, the figure a user
//! compares with the display range.

use serde::{Deserialize, Serialize};

use super::film::Film;
use super::integrator::Counters;

/// Share of its pixel's sum above which one sample makes the pixel a firefly pixel.
pub const FIREFLY_SHARE: f64 = 0.5;

/// How many of the largest samples [`Health::of`] lists.
pub const LISTED: usize = 5;

/// One of the largest samples of an image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// Pixel column.
    pub x: u32,
    /// Pixel row.
    pub y: u32,
    /// The sample's value in the channel.
    pub sample: f64,
    /// The sample over the image's mean in the channel.
    pub ratio_to_image_mean: f64,
    /// The sample's share of its pixel's sum, x_max / (n m).
    pub share_of_pixel: f64,
}

/// The numerical health of one channel of a render.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Health {
    /// Camera paths traced.
    pub paths: u64,
    /// Samples that were not finite and contributed zero.
    pub invalid_samples: u64,
    /// `invalid_samples / paths`.
    pub invalid_fraction: f64,
    /// Pixels whose largest sample is more than [`FIREFLY_SHARE`] of their sum (only pixels
    /// of at least 4 samples; with fewer every pixel would be one).
    pub firefly_pixels: usize,
    /// `firefly_pixels` over all pixels.
    pub firefly_fraction: f64,
    /// The [`LISTED`] largest samples, largest first (ties by pixel order).
    pub largest: Vec<Peak>,
}

impl Health {
    /// The health of `channel` of `film`, with the render's `counters`.
    pub fn of<const K: usize>(film: &Film<K>, counters: &Counters, channel: usize) -> Health {
        let image_mean = film.mean.iter().map(|m| m[channel]).sum::<f64>() / film.mean.len().max(1) as f64;
        let share = |i: usize| {
            let sum = film.mean[i][channel] * f64::from(film.samples[i]);
            if sum > 0.0 { film.peak[i][channel] / sum } else { 0.0 }
        };
        let firefly_pixels = (0..film.mean.len()).filter(|&i| film.samples[i] >= 4 && share(i) > FIREFLY_SHARE).count();
        let mut order: Vec<usize> = (0..film.peak.len()).collect();
        // Stable: equal samples stay in pixel order, so the list does not depend on threads.
        order.sort_by(|&a, &b| film.peak[b][channel].total_cmp(&film.peak[a][channel]));
        let largest = order
            .into_iter()
            .take(LISTED)
            .filter(|&i| film.peak[i][channel] > 0.0)
            .map(|i| Peak {
                x: (i % film.width as usize) as u32,
                y: (i / film.width as usize) as u32,
                sample: film.peak[i][channel],
                ratio_to_image_mean: if image_mean > 0.0 { film.peak[i][channel] / image_mean } else { 0.0 },
                share_of_pixel: share(i),
            })
            .collect();
        Health {
            paths: counters.paths,
            invalid_samples: counters.invalid,
            invalid_fraction: if counters.paths > 0 { counters.invalid as f64 / counters.paths as f64 } else { 0.0 },
            firefly_pixels,
            firefly_fraction: firefly_pixels as f64 / film.mean.len().max(1) as f64,
            largest,
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use glam::DVec3;

    use super::*;
    use crate::render::camera::Camera;
    use crate::render::integrator::tests::{flat, render_scene};
    use crate::render::integrator::{Strategy, Transport};
    use crate::render::materials::Material;
    use crate::render::scene::{Emitter, Scene, SceneBuilder};
    use crate::render::shape::Shape;
    use crate::render::spectral::Representation;
    use crate::render::sphere::Sphere;
    use crate::render::triangle::Triangle;
    use crate::spectrum::BoxBins;

    /// A diffuse floor under a small, very bright lamp (above and behind the camera, which
    /// looks straight down at the floor, 16 × 16 pixels): with the light strategy `Bsdf` (no
    /// NEE) it is the textbook firefly, a few floor samples hit the lamp and carry most of
    /// their pixel.
    pub(crate) fn firefly_scene() -> (Scene, Camera) {
        let floor = Shape::Triangle(Triangle::new([DVec3::new(-50.0, -1.0, -50.0), DVec3::new(50.0, -1.0, -50.0), DVec3::new(0.0, -1.0, 100.0)]));
        let mut b = SceneBuilder::default();
        let grey = b.material("grey", Material::lambertian(flat(0.5))).unwrap();
        b.shape("floor", floor, grey, None).unwrap();
        let lamp = Emitter { radiance: flat(1e6), two_sided: true };
        b.shape("lamp", Shape::Sphere(Sphere { center: DVec3::new(0.0, 1.0, 0.0), radius: 0.2 }), grey, Some(&lamp)).unwrap();
        (b.build(), Camera::look_at(DVec3::ZERO, DVec3::new(0.0, -1.0, 0.0), DVec3::Z, 40.0, 16, 16, None).unwrap())
    }

    /// The firefly scene under BSDF sampling has fireflies; under MIS the same floor, which
    /// fills the image, has none.
    #[test]
    fn finds_the_fireflies_of_bsdf_sampling_a_small_light() {
        let (scene, camera) = firefly_scene();
        let health = |strategy| {
            let t = Transport { max_depth: 2, rr_depth: 5, strategy };
            let (film, counters) = render_scene::<1>(&scene, &camera, Representation::Bins(BoxBins::new(400.0, 700.0, 1).unwrap()), t, 64);
            Health::of(&film, &counters, 0)
        };
        let bsdf = health(Strategy::Bsdf);
        assert!(bsdf.firefly_fraction > 0.1, "{bsdf:?}");
        let top = &bsdf.largest[0];
        assert!(top.ratio_to_image_mean > 10.0 && bsdf.largest.iter().any(|p| p.share_of_pixel > FIREFLY_SHARE), "{bsdf:?}");
        assert!(bsdf.largest.windows(2).all(|w| w[0].sample >= w[1].sample), "largest first: {bsdf:?}");
        let mis = health(Strategy::Mis);
        assert_eq!(mis.firefly_pixels, 0, "{mis:?}");
        assert!(mis.largest[0].ratio_to_image_mean < top.ratio_to_image_mean / 10.0, "{mis:?} vs {bsdf:?}");
        assert_eq!((mis.invalid_samples, mis.invalid_fraction), (0, 0.0));
    }
}
