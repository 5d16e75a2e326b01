//! The film: per-pixel sums of K sensor channels and of their squares over the pixel's
//! samples, in f64, each pixel accumulated by one thread in sample order, its largest single
//! sample, and the object its primary rays hit most often ([`super::object_id`]). Tiles run in parallel (rayon) and are
//! written back in a fixed order, so any thread count gives the same bits. Samples may be
//! added in rounds, tile by tile ([`Accumulation`], for [`super::adaptive`]); a uniform
//! render is one round of `spp` samples to every tile.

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
    /// Samples per pixel: of every pixel in a uniform render, the most any pixel had in an
    /// adaptive one ([`super::adaptive`]).
    pub spp: u32,
    /// Row-major per-pixel sample counts (all `spp` in a uniform render).
    pub samples: Vec<u32>,
    /// Row-major per-pixel channel means.
    pub mean: Vec<[f64; K]>,
    /// Row-major per-pixel standard error of each channel's mean, σ = √(s²/n) with s² the
    /// unbiased sample variance of the pixel's n samples (0 when n = 1, where there is no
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
    let mut acc = Accumulation::new(camera);
    let spp = vec![sampling.spp; acc.tiles().len()];
    acc.add(tracer, camera, sampling, &spp, &|t, _| on_tile(t.pixels()), &|| false);
    (acc.film(), acc.counters)
}

/// Renders every pixel of `camera` progressively: `snapshots[0]` samples, then on to
/// `snapshots[1]`, and so on, each pixel's sample indices continuing ([`Accumulation`]), so a
/// snapshot is bit for bit the image [`render`] gives at that `spp` (the Sobol prefix of that
/// length). `on_snapshot(film, counters)` is called after each; `snapshots` must increase and
/// `sampling.spp` is not used. `on_tile(samples)` is called as each tile finishes a
/// snapshot's samples.
pub fn render_progressive<const N: usize, const K: usize>(
    tracer: &PathTracer<N, K>,
    camera: &Camera,
    sampling: Sampling,
    snapshots: &[u32],
    on_tile: &(dyn Fn(u64) + Sync),
    on_snapshot: &mut dyn FnMut(&Film<K>, &Counters),
) {
    let mut acc = Accumulation::new(camera);
    for &spp in snapshots {
        let to = vec![spp; acc.tiles().len()];
        acc.add(tracer, camera, sampling, &to, &|_, samples| on_tile(samples), &|| false);
        on_snapshot(&acc.film(), &acc.counters);
    }
}

/// A square of at most [`TILE`] × [`TILE`] pixels, the unit the film renders in parallel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tile {
    /// Left column.
    pub x0: u32,
    /// Top row.
    pub y0: u32,
    /// One past the right column.
    pub x1: u32,
    /// One past the bottom row.
    pub y1: u32,
}

impl Tile {
    /// Its pixel count.
    pub fn pixels(&self) -> u64 {
        u64::from(self.x1 - self.x0) * u64::from(self.y1 - self.y0)
    }

    /// Its pixels' row-major indices in an image `width` wide, in row order.
    pub fn indices(&self, width: u32) -> impl Iterator<Item = usize> + '_ {
        (self.y0..self.y1).flat_map(move |y| (self.x0..self.x1).map(move |x| y as usize * width as usize + x as usize))
    }
}

/// A film being accumulated: every pixel's sums so far, and how many samples each tile's
/// pixels have had. Samples are added in rounds ([`Accumulation::add`]), each continuing a
/// pixel's sample indices where the last round stopped, so the sums after rounds of a, b, …
/// samples are bit for bit those of one render of a + b + … samples.
pub struct Accumulation<const K: usize> {
    width: u32,
    height: u32,
    tiles: Vec<Tile>,
    /// Per tile, its pixels' sums in row order.
    sums: Vec<Vec<PixelSum<K>>>,
    /// Per tile, the samples each of its pixels has had.
    samples: Vec<u32>,
    /// Events of every sample added so far.
    pub counters: Counters,
}

impl<const K: usize> Accumulation<K> {
    /// An empty film of `camera`'s resolution.
    pub fn new(camera: &Camera) -> Accumulation<K> {
        let (w, h) = camera.resolution();
        let tiles: Vec<Tile> = (0..h.div_ceil(TILE))
            .flat_map(|ty| (0..w.div_ceil(TILE)).map(move |tx| Tile { x0: tx * TILE, y0: ty * TILE, x1: ((tx + 1) * TILE).min(w), y1: ((ty + 1) * TILE).min(h) }))
            .collect();
        let empty = PixelSum { sum: [0.0; K], sum_sq: [0.0; K], peak: [0.0; K], hits: FirstHits::default() };
        let sums = tiles.iter().map(|t| vec![empty; t.pixels() as usize]).collect();
        Accumulation { width: w, height: h, samples: vec![0; tiles.len()], tiles, sums, counters: Counters::default() }
    }

    /// The tiles, in the order [`Accumulation::add`] and [`Accumulation::samples`] index them.
    pub fn tiles(&self) -> &[Tile] {
        &self.tiles
    }

    /// Samples per pixel of each tile so far.
    pub fn samples(&self) -> &[u32] {
        &self.samples
    }

    /// Brings tile i's pixels to `spp[i]` samples each (a tile already there gets none),
    /// tiles in parallel; `sampling.spp` is not used. A tile not yet started when `stop()`
    /// says so is left as it was. `on_tile(tile, samples)` is called as each tile finishes,
    /// with the samples it took.
    pub fn add<const N: usize>(
        &mut self,
        tracer: &PathTracer<N, K>,
        camera: &Camera,
        sampling: Sampling,
        spp: &[u32],
        on_tile: &(dyn Fn(&Tile, u64) + Sync),
        stop: &(dyn Fn() -> bool + Sync),
    ) {
        assert_eq!(spp.len(), self.tiles.len(), "one sample count per tile");
        let added: Vec<Counters> = (&self.tiles, &mut self.sums, &mut self.samples, spp)
            .into_par_iter()
            .map(|(tile, sums, done, &to)| {
                let mut counters = Counters::default();
                if to <= *done || stop() {
                    return counters;
                }
                let mut it = sums.iter_mut();
                for y in tile.y0..tile.y1 {
                    for x in tile.x0..tile.x1 {
                        let acc = it.next().expect("a tile holds one sum per pixel");
                        render_pixel(tracer, camera, sampling, [x, y], *done..to, acc, &mut counters);
                    }
                }
                on_tile(tile, tile.pixels() * u64::from(to - *done));
                *done = to;
                counters
            })
            .collect();
        // In tile order: integer sums, the same whatever the threads.
        for c in &added {
            self.counters.add(c);
        }
    }

    /// The film of the samples so far (a pixel without samples has mean and σ 0).
    pub fn film(&self) -> Film<K> {
        // usize arithmetic: w × h may exceed u32 (the manifest's checks bound it far lower).
        let pixels = self.width as usize * self.height as usize;
        let mut mean = vec![[0.0; K]; pixels];
        let mut sigma = vec![[0.0; K]; pixels];
        let mut object = vec![PixelObject { id: 0, coverage: 0.0 }; pixels];
        let mut peak = vec![[0.0; K]; pixels];
        let mut samples = vec![0; pixels];
        for ((tile, sums), &spp) in self.tiles.iter().zip(&self.sums).zip(&self.samples) {
            let n = spp as f64;
            for (i, p) in tile.indices(self.width).zip(sums) {
                mean[i] = if spp > 0 { p.sum.map(|s| s / n) } else { [0.0; K] };
                // σ² of the mean = s²/n, s² = (Σv²/n − m²) n/(n − 1) the unbiased sample variance.
                sigma[i] = std::array::from_fn(|k| if spp > 1 { ((p.sum_sq[k] / n - mean[i][k] * mean[i][k]) / (n - 1.0)).max(0.0).sqrt() } else { 0.0 });
                object[i] = p.hits.mode();
                peak[i] = p.peak;
                samples[i] = spp;
            }
        }
        let spp = self.samples.iter().copied().max().unwrap_or(0);
        Film { width: self.width, height: self.height, spp, samples, mean, sigma, object, peak }
    }
}

fn render_pixel<const N: usize, const K: usize>(
    tracer: &PathTracer<N, K>,
    camera: &Camera,
    sampling: Sampling,
    [x, y]: [u32; 2],
    indices: std::ops::Range<u32>,
    acc: &mut PixelSum<K>,
    counters: &mut Counters,
) {
    for s in indices {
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
}
