//! The film: per-pixel sums of K sensor channels and of their squares over the pixel's
//! samples, in f64, each pixel accumulated by one thread in sample order, its largest single
//! sample, and the object its primary rays hit most often ([`super::object_id`]). Tiles run in parallel (rayon) and are
//! written back in a fixed order, so any thread count gives the same bits.

use rayon::prelude::*;

use super::camera::Camera;
use super::integrator::{Counters, PathTracer};
use super::object_id::{FirstHits, PixelObject};
use super::sampler::{PixelSampler, SET_CAMERA, SET_WAVELENGTH, SamplerKind};

/// Tile side in pixels.
const TILE: u32 = 16;

/// Sample count and seed of a render.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sampling {
    /// Samples per pixel (≥ 1).
    pub spp: u32,
    /// Seed of every pixel's sample stream.
    pub seed: u32,
    /// Sobol points or independent uniforms.
    pub kind: SamplerKind,
}

/// A rendered image of K channels: per-pixel means, the standard error of each mean,
/// estimated from the samples, and the object each pixel shows.
#[derive(Clone, Debug, PartialEq)]
pub struct Film<const K: usize> {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// Row-major per-pixel channel means.
    pub mean: Vec<[f64; K]>,
    /// Row-major per-pixel standard error of each channel's mean, σ = √(s²/spp) with s² the
    /// unbiased sample variance of the pixel's samples (0 when spp = 1, where there is no
    /// estimate, so no Inf escapes). Stored as σ, not σ², so that it has the image's range:
    /// σ² of an image near 1e30 or 1e-30 leaves the range of f32.
    pub sigma: Vec<[f64; K]>,
    /// Row-major per-pixel object (the most frequent first hit) and its coverage.
    pub object: Vec<PixelObject>,
    /// Row-major per-pixel largest single sample of each channel: how far one sample
    /// stands out of its pixel ([`super::health`]: fireflies).
    pub peak: Vec<[f64; K]>,
}

/// What one pixel accumulates.
#[derive(Clone, Copy)]
struct PixelSum<const K: usize> {
    sum: [f64; K],
    sum_sq: [f64; K],
    peak: [f64; K],
    hits: FirstHits,
}

/// Renders every pixel of `camera` with `spp` samples: sensor values from
/// `tracer.setup.respond`. `on_tile(pixels)` is called as each tile finishes (for a
/// progress bar).
pub fn render<const N: usize, const K: usize>(
    tracer: &PathTracer<N, K>,
    camera: &Camera,
    sampling: Sampling,
    on_tile: &(dyn Fn(u64) + Sync),
) -> (Film<K>, Counters) {
    let (w, h) = camera.resolution();
    let tiles: Vec<(u32, u32)> = (0..h.div_ceil(TILE)).flat_map(|ty| (0..w.div_ceil(TILE)).map(move |tx| (tx * TILE, ty * TILE))).collect();
    let done: Vec<(Vec<PixelSum<K>>, Counters)> = tiles
        .par_iter()
        .map(|&(x0, y0)| {
            let mut counters = Counters::default();
            let mut pixels = Vec::new();
            for y in y0..(y0 + TILE).min(h) {
                for x in x0..(x0 + TILE).min(w) {
                    pixels.push(render_pixel(tracer, camera, sampling, x, y, &mut counters));
                }
            }
            on_tile(pixels.len() as u64);
            (pixels, counters)
        })
        .collect();
    let n = sampling.spp as f64;
    // usize arithmetic: w × h may exceed u32 (the manifest's checks bound it far lower).
    let pixels = w as usize * h as usize;
    let mut mean = vec![[0.0; K]; pixels];
    let mut sigma = vec![[0.0; K]; pixels];
    let mut object = vec![PixelObject { id: 0, coverage: 0.0 }; pixels];
    let mut peak = vec![[0.0; K]; pixels];
    let mut counters = Counters::default();
    for (&(x0, y0), (pixels, c)) in tiles.iter().zip(&done) {
        counters.add(c);
        let mut it = pixels.iter();
        for y in y0..(y0 + TILE).min(h) {
            for x in x0..(x0 + TILE).min(w) {
                let p = it.next().expect("a tile holds one sum per pixel");
                let i = y as usize * w as usize + x as usize;
                mean[i] = p.sum.map(|s| s / n);
                // σ² of the mean = s²/n, s² = (Σv²/n − m²) n/(n − 1) the unbiased sample variance.
                sigma[i] =
                    std::array::from_fn(|k| if sampling.spp > 1 { ((p.sum_sq[k] / n - mean[i][k] * mean[i][k]) / (n - 1.0)).max(0.0).sqrt() } else { 0.0 });
                object[i] = p.hits.mode();
                peak[i] = p.peak;
            }
        }
    }
    (Film { width: w, height: h, spp: sampling.spp, mean, sigma, object, peak }, counters)
}

fn render_pixel<const N: usize, const K: usize>(
    tracer: &PathTracer<N, K>,
    camera: &Camera,
    sampling: Sampling,
    x: u32,
    y: u32,
    counters: &mut Counters,
) -> PixelSum<K> {
    let mut acc = PixelSum { sum: [0.0; K], sum_sq: [0.0; K], peak: [0.0; K], hits: FirstHits::default() };
    for s in 0..sampling.spp {
        let sampler = PixelSampler::of_kind(sampling.kind, x, y, s, sampling.seed);
        let [px, py, lx, ly] = sampler.get4(SET_CAMERA);
        let lambdas = tracer.setup.sample(|| sampler.get4(SET_WAVELENGTH)[0]);
        let ray = camera.ray(x, y, [px, py], [lx, ly]);
        counters.paths += 1;
        let (l, first_hit) = tracer.radiance(ray, &lambdas, &sampler, counters);
        acc.hits.add(tracer.scene.object_id(first_hit));
        let (v, dropped) = tracer.setup.respond(&l, &lambdas);
        counters.invalid += dropped as u64;
        if v.iter().all(|c| c.is_finite()) {
            for (((a, a_sq), peak), x) in acc.sum.iter_mut().zip(&mut acc.sum_sq).zip(&mut acc.peak).zip(v) {
                *a += x;
                *a_sq += x * x;
                *peak = peak.max(x);
            }
        } else {
            counters.invalid += 1;
        }
    }
    acc
}
