//! Per-pixel sample streams: Owen-scrambled Sobol points (Burley 2020, "Practical
//! hash-based Owen scrambling", via `sobol_burley`), one independent scrambled sequence per
//! pixel, so a pixel's samples never depend on which thread renders it.
//!
//! Dimensions are drawn four at a time. Set 0 is the camera (pixel x, y; lens x, y), set 1
//! the wavelengths, and each bounce one set (light choice and point on the light u, v, the
//! choice's uniform remapped, see `LightChooser::choose`; BSDF u, v). `sobol_burley` serves
//! 2¹⁶ samples per sequence: sample indices beyond 2¹⁶ move to a fresh scramble seed. Only
//! the first [`SOBOL_SETS`] sets (the camera, the wavelengths and the first six bounces)
//! are Sobol points; deeper bounces, and the Russian-roulette decisions, draw hashed
//! independent uniforms, which cost a quarter as much: by then a path has been scattered
//! through two dozen dimensions, and stratifying one more 4D projection barely lowers the
//! pixel's variance.
//!
//! [`SamplerKind::Independent`] draws every dimension as hashed independent uniforms
//! instead: plain Monte Carlo, whose error the per-pixel sample variance estimates without
//! bias (the Sobol points' error is smaller than that estimate says, so a z-score against
//! it is conservative), and the baseline the convergence of the Sobol points is judged by.

use serde::{Deserialize, Serialize};
use sobol_burley::parts::{self, Int4};

/// Which points a pixel's samples are.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SamplerKind {
    /// Owen-scrambled Sobol points for the first [`SOBOL_SETS`] dimension sets.
    #[default]
    Sobol,
    /// Independent uniforms in every dimension.
    Independent,
}

impl SamplerKind {
    /// Whether it is the default, Sobol (left out of a manifest's serialised form, so
    /// render keys stay what they were before the choice existed).
    pub fn is_sobol(&self) -> bool {
        *self == SamplerKind::Sobol
    }
}

/// The dimension set of the camera sample.
pub const SET_CAMERA: u32 = 0;
/// The dimension set of the wavelength sample.
pub const SET_WAVELENGTH: u32 = 1;

/// How many dimension sets are Owen-scrambled Sobol points (at most
/// `sobol_burley::NUM_DIMENSION_SETS_4D`); the rest are hashed uniforms.
pub const SOBOL_SETS: u32 = 8;

/// The dimension set of bounce `bounce` (0 = the first surface hit).
pub const fn set_bounce(bounce: u32) -> u32 {
    2 + bounce
}

/// Where the hashed streams of the roulette decisions start: beyond every bounce's set.
const ROULETTE_SETS: u32 = 1 << 16;

/// The sample stream of one pixel sample.
#[derive(Clone, Copy, Debug)]
pub struct PixelSampler {
    seed: u32,
    index: u32,
    sobol: bool,
    /// The bit-reversed, Owen-shuffled sample index: the same for every dimension set, so
    /// computed once here rather than in each `sample_4d` call.
    shuffled_rev: u32,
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
    /// Sample `sample` of pixel (x, y) in a render seeded with `seed`, of Sobol points.
    pub fn new(x: u32, y: u32, sample: u32, seed: u32) -> PixelSampler {
        PixelSampler::of_kind(SamplerKind::Sobol, x, y, sample, seed)
    }

    /// Sample `sample` of pixel (x, y) in a render seeded with `seed`, of `kind`.
    pub fn of_kind(kind: SamplerKind, x: u32, y: u32, sample: u32, seed: u32) -> PixelSampler {
        let pattern = sample >> 16;
        let s = hash32(seed ^ hash32(x ^ hash32(y ^ hash32(pattern))));
        let index = sample & 0xffff;
        // As `sobol_burley::sample_4d` shuffles the index.
        let shuffled_rev = parts::owen_scramble_rev(index.reverse_bits(), parts::hash(s ^ 0x79c68e4a));
        PixelSampler { seed: s, index, sobol: kind == SamplerKind::Sobol, shuffled_rev }
    }

    /// Four uniforms in [0, 1) from dimension set `set`.
    pub fn get4(&self, set: u32) -> [f64; 4] {
        if self.sobol && set < SOBOL_SETS {
            // `sobol_burley::sample_4d` with the shuffled index precomputed.
            let sobol = parts::sobol_int4_rev(self.shuffled_rev, set);
            let scramble = Int4::from([self.seed.wrapping_mul(0x9c8f2d3b); 4]) ^ Int4::from([set; 4]) ^ Int4::from([0x912f69ba, 0x174f18ab, 0x691e72ca, 0xb40cc1b8]);
            parts::owen_scramble_int4_rev(sobol, parts::hash_int4(scramble)).reverse_bits().to_f32_norm().map(f64::from)
        } else {
            self.hashed4(set)
        }
    }

    /// The uniform that decides Russian roulette after bounce `bounce`.
    pub fn roulette(&self, bounce: u32) -> f64 {
        self.hashed4(ROULETTE_SETS + bounce)[0]
    }

    /// The uniform that picks the one bin a path keeps at a wavelength-dependent vertex
    /// after bounce `bounce` (another of the roulette stream's independent uniforms).
    pub fn wavelength_choice(&self, bounce: u32) -> f64 {
        self.hashed4(ROULETTE_SETS + bounce)[1]
    }

    /// Four independent hashed uniforms in [0, 1) for stream `set`.
    fn hashed4(&self, set: u32) -> [f64; 4] {
        let base = hash32(self.seed ^ hash32(self.index ^ hash32(set)));
        std::array::from_fn(|i| {
            let h = hash32(base.wrapping_add(i as u32).wrapping_mul(0x9e3779b9));
            h as f64 / 4294967296.0
        })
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

    /// The precomputed shuffle gives exactly `sobol_burley::sample_4d`'s points.
    /// The independent sampler is not the Sobol points, and its camera sample is the
    /// hashed stream the Sobol sampler uses past its sets.
    #[test]
    fn independent_samples_are_the_hashed_stream() {
        let (sobol, independent) = (PixelSampler::new(3, 4, 17, 1), PixelSampler::of_kind(SamplerKind::Independent, 3, 4, 17, 1));
        assert_ne!(sobol.get4(SET_CAMERA), independent.get4(SET_CAMERA));
        assert_eq!(independent.get4(SET_CAMERA), sobol.hashed4(SET_CAMERA));
        assert_eq!(independent.get4(set_bounce(9)), sobol.get4(set_bounce(9)));
    }

    #[test]
    fn matches_sobol_burley() {
        for (i, set) in [(0, 0), (5, 1), (1000, 7), (65535, SOBOL_SETS - 1)] {
            let s = PixelSampler::new(11, 13, i, 9);
            assert_eq!(s.get4(set), sobol_burley::sample_4d(s.index, set, s.seed).map(f64::from));
        }
    }

    /// Every dimension, including the hashed fallback and the independent sampler, is
    /// uniform: each decile of 4096 samples holds 409.6 ± 5σ (σ = 19.2).
    #[test]
    fn every_dimension_is_uniform() {
        let sets = [SET_CAMERA, set_bounce(5), set_bounce(9), ROULETTE_SETS + 3].map(|s| (SamplerKind::Sobol, s));
        for (kind, set) in sets.into_iter().chain([(SamplerKind::Independent, SET_CAMERA), (SamplerKind::Independent, SET_WAVELENGTH)]) {
            let mut hist = [[0u32; 10]; 4];
            for i in 0..4096 {
                let u = PixelSampler::of_kind(kind, 7, 9, i, 42).get4(set);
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
