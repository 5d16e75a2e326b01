//! Per-pixel sample streams: Owen-scrambled Sobol points (Burley 2020, "Practical
//! hash-based Owen scrambling", via `sobol_burley`), one independent scrambled sequence per
//! pixel, so a pixel's samples never depend on which thread renders it.
//!
//! Dimensions are drawn four at a time. Set 0 is the camera (pixel x, y; lens x, y), set 1
//! the wavelengths, and each bounce uses two sets (light choice, light u, v; BSDF u, v,
//! roulette). `sobol_burley` serves 2¹⁶ samples per sequence and 64 sets: sample indices
//! beyond 2¹⁶ move to a fresh scramble seed, and sets beyond 64 (bounces past 31) fall back
//! to hashed independent uniforms.

/// The dimension set of the camera sample.
pub const SET_CAMERA: u32 = 0;
/// The dimension set of the wavelength sample.
pub const SET_WAVELENGTH: u32 = 1;

/// The first of the two dimension sets of bounce `bounce` (0 = the first surface hit).
pub const fn set_bounce(bounce: u32) -> u32 {
    2 + 2 * bounce
}

/// The sample stream of one pixel sample.
#[derive(Clone, Copy, Debug)]
pub struct PixelSampler {
    seed: u32,
    index: u32,
}

/// A 32-bit integer hash with good avalanche (the "lowbias32" finaliser, C. Wellons 2020).
pub fn hash32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846ca68b);
    x ^= x >> 16;
    x
}

impl PixelSampler {
    /// Sample `sample` of pixel (x, y) in a render seeded with `seed`.
    pub fn new(x: u32, y: u32, sample: u32, seed: u32) -> PixelSampler {
        let pattern = sample >> 16;
        let s = hash32(seed ^ hash32(x ^ hash32(y ^ hash32(pattern))));
        PixelSampler { seed: s, index: sample & 0xffff }
    }

    /// Four uniforms in [0, 1) from dimension set `set`.
    pub fn get4(&self, set: u32) -> [f64; 4] {
        if set < sobol_burley::NUM_DIMENSION_SETS_4D {
            sobol_burley::sample_4d(self.index, set, self.seed).map(f64::from)
        } else {
            let base = hash32(self.seed ^ hash32(self.index ^ hash32(set)));
            std::array::from_fn(|i| {
                let h = hash32(base.wrapping_add(i as u32).wrapping_mul(0x9e3779b9));
                h as f64 / 4294967296.0
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_deterministic_and_differ_by_pixel() {
        let a = PixelSampler::new(3, 4, 17, 1).get4(SET_CAMERA);
        assert_eq!(a, PixelSampler::new(3, 4, 17, 1).get4(SET_CAMERA));
        assert_ne!(a, PixelSampler::new(4, 3, 17, 1).get4(SET_CAMERA));
        assert_ne!(a, PixelSampler::new(3, 4, 17, 2).get4(SET_CAMERA));
        assert_ne!(a, PixelSampler::new(3, 4, 17 + (1 << 16), 1).get4(SET_CAMERA));
    }

    /// Every dimension, including the hashed fallback, is uniform: each decile of 4096
    /// samples holds 409.6 ± 5σ (σ = 19.2).
    #[test]
    fn every_dimension_is_uniform() {
        for set in [SET_CAMERA, set_bounce(5), 100] {
            let mut hist = [[0u32; 10]; 4];
            for i in 0..4096 {
                let u = PixelSampler::new(7, 9, i, 42).get4(set);
                for (d, &v) in u.iter().enumerate() {
                    assert!((0.0..1.0).contains(&v));
                    hist[d][(v * 10.0) as usize] += 1;
                }
            }
            for h in hist.iter().flatten() {
                assert!((*h as f64 - 409.6).abs() < 5.0 * 19.2, "set {set}: {hist:?}");
            }
        }
    }
}
