//! Accuracy targets (`render.target`): samples go, in rounds, to the film's tiles whose
//! estimated error is not yet within the target, until every tile's is or a cap stops it.
//!
//! # The error
//! For a tile t of pixels p, channels c (all K sensor channels), pixel means μ_pc and
//! standard errors of the mean σ_pc ([`Film::sigma`], from the pixel's own samples), the
//! tile's relative RMS error is
//!
//! ```text
//!   E_t = √( (1/(P K)) Σ_p Σ_c σ_pc² / (μ_pc² + ε_c) ),   ε_c = REL_MSE_EPSILON · m_c²
//! ```
//!
//! with m_c the image's mean of channel c: the expected relative MSE of
//! [`crate::compare::pixelwise`] against the converged image, with its ε (the estimated μ
//! stands in for the reference). E_t² is a weighted sum of sample variances; with a_p the
//! pixel's share and n_p its samples, its effective degrees of freedom are Satterthwaite's
//! (1946) ν = (Σ a_p)² / Σ a_p²/(n_p − 1), a pixel's channels counted once since they come
//! from the same paths. The upper confidence bound at confidence γ is
//! U_t = E_t √(ν / χ²_ν(1 − γ)), χ²_ν(q) the chi-square quantile: were the samples Gaussian,
//! the true E_t would exceed U_t with probability 1 − γ. The target is met when every tile's
//! U_t ≤ `rel_error`.
//!
//! Two honest caveats. Path samples are not Gaussian but skewed (rare bright paths), so the
//! variance estimate itself scatters more than the chi-square says, and a tile whose
//! fireflies have not yet shown looks better than it is: the bound is a rule, not a
//! guarantee, and the tests check it against the true error of a converged reference. And
//! the Owen-scrambled Sobol points are not independent: the mean of n of them errs less than
//! σ/√n (the sample variance treats them as independent), so with the Sobol sampler E_t
//! overestimates the error, which is conservative; with the independent sampler it is
//! unbiased.
//!
//! # The rounds
//! The first round gives every pixel `render.spp` samples (the pilot, ≥ 2 so that there is
//! a variance). After each round a tile with U_t above the target is brought to
//! n' = ⌈n (U_t/rel_error)²⌉ samples per pixel (what 1/√n convergence says it needs), at
//! least n + n/8 + 1 and at most 4n (a pilot's estimate can be far off, so the next round
//! checks it), and never beyond `max_spp`. Each round continues every pixel's sample
//! indices where the last stopped, so the Sobol sequence continues and the result is bit for
//! bit the uniform render of the same counts. `max_spp` is the deterministic cap: a render
//! that ends there is reproducible. `max_seconds` is checked before each tile of a round
//! after the pilot: a render stopped by it depends on the machine, and says so
//! ([`Adaptive::reproducible`]).

use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use statrs::distribution::{ChiSquared, ContinuousCDF};

use super::camera::Camera;
use super::film::{Accumulation, Film, Sampling, Tile};
use super::integrator::{Counters, PathTracer};
use crate::compare::pixelwise::REL_MSE_EPSILON;

/// A round brings a tile to at most this many times the samples it had.
const GROWTH: u64 = 4;

/// `render.target`: the accuracy asked for, and the caps.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccuracyTarget {
    /// The largest upper confidence bound of a tile's relative RMS error (module doc), > 0.
    pub rel_error: f64,
    /// The confidence of that bound, in (0, 1); 0.95 when absent.
    #[serde(default = "default_confidence")]
    pub confidence: f64,
    /// No pixel gets more samples than this (≥ `render.spp`); 4096 when absent.
    #[serde(default = "default_max_spp")]
    pub max_spp: u32,
    /// Wall-clock budget in seconds (> 0), if any; stopping on it makes the output
    /// machine-dependent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_seconds: Option<f64>,
}

fn default_confidence() -> f64 {
    0.95
}

fn default_max_spp() -> u32 {
    4096
}

/// Why the rounds ended, or why a tile fell short.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// Every tile met the target.
    Met,
    /// The tiles short of it are at `max_spp`.
    MaxSpp,
    /// The time budget ran out.
    MaxSeconds,
}

/// One tile's error after the last round.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TileError {
    /// Left column.
    pub x0: u32,
    /// Top row.
    pub y0: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// The estimate E_t.
    pub estimate: f64,
    /// Its upper confidence bound U_t.
    pub upper: f64,
}

/// A tile that did not meet the target, and what stopped it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Shortfall {
    /// The tile.
    pub tile: TileError,
    /// `max_spp` (it has them all) or `max_seconds`.
    pub reason: Stop,
}

/// What an adaptive render did and achieved.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Adaptive {
    /// What was asked.
    pub target: AccuracyTarget,
    /// Why it ended.
    pub stop: Stop,
    /// False when the time budget stopped it: another machine gives another image.
    pub reproducible: bool,
    /// Rounds rendered, the pilot included.
    pub rounds: u32,
    /// The largest U_t over tiles.
    pub max_upper: f64,
    /// The largest E_t over tiles.
    pub max_estimate: f64,
    /// The mean E_t over tiles.
    pub mean_estimate: f64,
    /// Samples per pixel: mean over pixels, least and most.
    pub spp_mean: f64,
    /// The fewest samples of a pixel.
    pub spp_min: u32,
    /// The most samples of a pixel.
    pub spp_max: u32,
    /// Samples in all.
    pub samples: u64,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// The tiles that fell short.
    pub short: Vec<Shortfall>,
    /// Every tile, in the film's tile order.
    pub tiles: Vec<TileError>,
}

impl Adaptive {
    /// One line for the log and the record's metadata.
    pub fn summary(&self) -> String {
        let why = match self.stop {
            Stop::Met => "target met in every tile".to_string(),
            Stop::MaxSpp => format!("{} tiles short of it at max_spp {}", self.short.len(), self.target.max_spp),
            Stop::MaxSeconds => {
                format!("{} tiles short of it when max_seconds {} ran out: not reproducible", self.short.len(), self.target.max_seconds.unwrap_or(0.0))
            }
        };
        format!(
            "relative error ≤ {} at confidence {}: {why}; worst tile's bound {:.4} (estimate {:.4}, mean {:.4}), {} rounds, {:.1} samples per pixel ({}–{}), {:.2} s",
            self.target.rel_error,
            self.target.confidence,
            self.max_upper,
            self.max_estimate,
            self.mean_estimate,
            self.rounds,
            self.spp_mean,
            self.spp_min,
            self.spp_max,
            self.seconds
        )
    }
}

/// Each tile's E_t and U_t at `confidence` (module doc), with the film's per-pixel samples.
pub fn tile_errors<const K: usize>(film: &Film<K>, tiles: &[Tile], confidence: f64) -> Vec<TileError> {
    let pixels = film.mean.len().max(1) as f64;
    let eps: [f64; K] = std::array::from_fn(|c| {
        let m = film.mean.iter().map(|v| v[c]).sum::<f64>() / pixels;
        REL_MSE_EPSILON * m * m
    });
    tiles
        .iter()
        .map(|tile| {
            let (mut sum, mut dof_denominator, mut n_min) = (0.0, 0.0, u32::MAX);
            for i in tile.indices(film.width) {
                let a: f64 = (0..K)
                    .map(|c| {
                        let d = film.mean[i][c].powi(2) + eps[c];
                        if d > 0.0 { film.sigma[i][c].powi(2) / d } else { 0.0 }
                    })
                    .sum();
                let n = film.samples[i];
                n_min = n_min.min(n);
                sum += a;
                if n > 1 {
                    dof_denominator += a * a / f64::from(n - 1);
                }
            }
            let estimate = (sum / (tile.pixels() as f64 * K as f64)).sqrt();
            let upper = if n_min < 2 {
                f64::INFINITY
            } else if sum == 0.0 {
                0.0
            } else {
                let dof = sum * sum / dof_denominator;
                let chi2 = ChiSquared::new(dof).expect("a positive number of degrees of freedom");
                estimate * (dof / chi2.inverse_cdf(1.0 - confidence)).sqrt()
            };
            TileError { x0: tile.x0, y0: tile.y0, spp: n_min, estimate, upper }
        })
        .collect()
}

/// The samples per pixel tile i needs next (module doc): unchanged where it meets the target
/// or has `max_spp`.
fn next_counts(errors: &[TileError], target: &AccuracyTarget) -> Vec<u32> {
    errors
        .iter()
        .map(|e| {
            if e.upper <= target.rel_error || e.spp >= target.max_spp {
                return e.spp;
            }
            let n = u64::from(e.spp);
            let wanted = (n as f64 * (e.upper / target.rel_error).powi(2)).ceil();
            // `as` saturates: an infinite bound asks for the most a round may add.
            let wanted = (wanted as u64).clamp(n + n / 8 + 1, GROWTH * n);
            wanted.min(u64::from(target.max_spp)) as u32
        })
        .collect()
}

/// Renders `camera` adaptively to `target` (module doc), the first round with `sampling.spp`
/// samples per pixel. `on_round(samples)` is told, before each round, how many samples the
/// render will have taken when it ends; `on_samples(n)` as each tile finishes its n samples.
pub fn render_adaptive<const N: usize, const K: usize>(
    tracer: &PathTracer<N, K>,
    camera: &Camera,
    sampling: Sampling,
    target: &AccuracyTarget,
    on_round: &dyn Fn(u64),
    on_samples: &(dyn Fn(u64) + Sync),
) -> (Film<K>, Counters, Adaptive) {
    let start = Instant::now();
    let deadline = target.max_seconds.map(|s| start + Duration::from_secs_f64(s));
    let out_of_time = || deadline.is_some_and(|d| Instant::now() >= d);
    let mut acc = Accumulation::<K>::new(camera);
    let mut spp = vec![sampling.spp.min(target.max_spp); acc.tiles().len()];
    let mut planned = 0;
    let mut rounds = 0;
    let (film, errors, stop) = loop {
        planned += acc.tiles().iter().zip(acc.samples()).zip(&spp).map(|((t, &done), &to)| t.pixels() * u64::from(to - done)).sum::<u64>();
        on_round(planned);
        let pilot = rounds == 0;
        acc.add(tracer, camera, sampling, &spp, &|_, n| on_samples(n), &|| !pilot && out_of_time());
        rounds += 1;
        let film = acc.film();
        let errors = tile_errors(&film, acc.tiles(), target.confidence);
        let next = next_counts(&errors, target);
        if errors.iter().all(|e| e.upper <= target.rel_error) {
            break (film, errors, Stop::Met);
        }
        if out_of_time() {
            break (film, errors, Stop::MaxSeconds);
        }
        if next == acc.samples() {
            break (film, errors, Stop::MaxSpp);
        }
        spp = next;
    };
    let short = errors
        .iter()
        .filter(|e| e.upper > target.rel_error)
        .map(|&tile| Shortfall { tile, reason: if tile.spp >= target.max_spp { Stop::MaxSpp } else { Stop::MaxSeconds } })
        .collect();
    let samples: u64 = film.samples.iter().map(|&n| u64::from(n)).sum();
    let adaptive = Adaptive {
        target: *target,
        stop,
        reproducible: stop != Stop::MaxSeconds,
        rounds,
        max_upper: errors.iter().map(|e| e.upper).fold(0.0, f64::max),
        max_estimate: errors.iter().map(|e| e.estimate).fold(0.0, f64::max),
        mean_estimate: errors.iter().map(|e| e.estimate).sum::<f64>() / errors.len() as f64,
        spp_mean: samples as f64 / film.samples.len() as f64,
        spp_min: film.samples.iter().copied().min().unwrap_or(0),
        spp_max: film.spp,
        samples,
        seconds: start.elapsed().as_secs_f64(),
        short,
        tiles: errors,
    };
    (film, acc.counters, adaptive)
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::manifest::render::SpectralSpec;
    use crate::render::film::render;
    use crate::render::image::{render_image, render_image_adaptive};
    use crate::render::integrator::tests::{FURNACE, flat, furnace_camera, mean_response};
    use crate::render::integrator::{Strategy, Transport};
    use crate::render::materials::Material;
    use crate::render::scene::{Emitter, Scene, SceneBuilder};
    use crate::render::sensor::{self, CHANNELS};
    use crate::render::shape::Shape;
    use crate::render::spectral::{Representation, SpectralSetup};
    use crate::render::sphere::Sphere;
    use crate::spectrum::BoxBins;
    use crate::stages::render::tests::cornell;
    use crate::stages::render::{build_camera, build_scene, representation};

    fn target(rel_error: f64) -> AccuracyTarget {
        AccuracyTarget { rel_error, confidence: 0.95, max_spp: 1 << 14, max_seconds: None }
    }

    /// A closed sphere of albedo 0.5 with a small bright lamp inside: noisy in some tiles
    /// more than others.
    fn lamp_in_a_sphere() -> Scene {
        let mut b = SceneBuilder::default();
        let m = b.material("wall", Material::lambertian(flat(0.5))).unwrap();
        b.shape("sphere", Shape::Sphere(FURNACE), m, None).unwrap();
        b.shape(
            "lamp",
            Shape::Sphere(Sphere { center: FURNACE.center + glam::DVec3::new(0.2, 0.5, 0.5), radius: 0.1 }),
            m,
            Some(&Emitter { radiance: flat(50.0), two_sided: true }),
        )
        .unwrap();
        b.build()
    }

    /// Rounds continue each pixel's sample indices: 3 then 8 samples are bit for bit one
    /// render of 8, and an adaptive render's film is the uniform render of the counts it
    /// chose (here 16 × 16 tiles of the 8 × 8 image: one tile).
    #[test]
    fn rounds_continue_the_sample_sequence() {
        let scene = lamp_in_a_sphere();
        let camera = furnace_camera();
        let setup = SpectralSetup::<1, 1>::new(Representation::Bins(BoxBins::new(400.0, 700.0, 1).unwrap()), [mean_response()]);
        let prepared = scene.prepare(&setup);
        let tracer =
            PathTracer { scene: &scene, prepared: &prepared, setup: &setup, transport: Transport { max_depth: 6, rr_depth: 3, strategy: Strategy::Mis } };
        let sampling = Sampling { spp: 8, seed: 3, kind: Default::default() };
        let (uniform, counters) = render(&tracer, &camera, sampling, &|_| {});
        let mut acc = Accumulation::<1>::new(&camera);
        acc.add(&tracer, &camera, sampling, &[3], &|_, _| {}, &|| false);
        acc.add(&tracer, &camera, sampling, &[8], &|_, _| {}, &|| false);
        assert_eq!((acc.film(), acc.counters), (uniform, counters));
        let (film, _, adaptive) = render_adaptive(&tracer, &camera, Sampling { spp: 4, ..sampling }, &target(0.05), &|_| {}, &|_| {});
        assert!(adaptive.rounds > 1 && adaptive.stop == Stop::Met, "{adaptive:?}");
        assert_eq!(film, render(&tracer, &camera, Sampling { spp: film.spp, ..sampling }, &|_| {}).0);
    }

    /// The Cornell box at 48 × 48 (nine tiles), 4 bins, and its reference.
    fn cornell_setup() -> (Scene, Camera, Representation, [crate::spectrum::Spectrum; CHANNELS], Transport) {
        let p = cornell(48, 8, SpectralSpec::Bins { count: 4, lo_nm: 400.0, hi_nm: 700.0 });
        let data = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data"));
        let scene = build_scene(&p, &|f| data.join(f)).unwrap();
        let repr = representation(&p.render.spectral, &scene, p.render.observer).unwrap().0;
        let responses = sensor::responses(p.sensitivities.as_ref().unwrap(), p.render.observer);
        let t = Transport { max_depth: p.render.max_depth, rr_depth: p.render.rr_depth, strategy: p.render.strategy };
        (scene, build_camera(&p).unwrap(), repr, responses, t)
    }

    /// Each tile's true relative RMS error of `film` against `reference` (the module doc's
    /// E_t with the reference's μ and ε, and its own variance taken off the squared
    /// differences, so that a finite reference does not inflate it).
    fn true_errors(film: &Film<CHANNELS>, reference: &Film<CHANNELS>, tiles: &[Tile]) -> Vec<f64> {
        let pixels = reference.mean.len() as f64;
        let eps: [f64; CHANNELS] = std::array::from_fn(|c| REL_MSE_EPSILON * (reference.mean.iter().map(|v| v[c]).sum::<f64>() / pixels).powi(2));
        tiles
            .iter()
            .map(|t| {
                let sum: f64 = t
                    .indices(film.width)
                    .flat_map(|i| (0..CHANNELS).map(move |c| (i, c)))
                    .map(|(i, c)| ((film.mean[i][c] - reference.mean[i][c]).powi(2) - reference.sigma[i][c].powi(2)) / (reference.mean[i][c].powi(2) + eps[c]))
                    .sum();
                (sum / (t.pixels() as f64 * CHANNELS as f64)).max(0.0).sqrt()
            })
            .collect()
    }

    /// The accuracy target on the Cornell box (issue 16's test), at 0.05 and 0.02 with
    /// confidence 0.95, against a uniform reference of another seed:
    /// - it is met: were each of the nine tiles independently short of the target with
    ///   probability 0.05, four or more of nine short would happen with probability
    ///   6e-4 and five or more 3e-5, so at most four may be (significance 1e-4);
    /// - the estimate is honest: each tile's true error is within [1/4, 1.5] of its
    ///   estimate (Sobol points err less than the sample variance says, hence the wide lower
    ///   side; at 0.02 only the upper side, the 4096-spp reference having fewer samples than
    ///   the film's worst tiles), and over the tiles of a uniform 64-spp film true and estimated error
    ///   correlate (Pearson r > 0.5);
    /// - it takes fewer samples than uniform sampling needs for the same worst tile's
    ///   estimate, uniform's need read off the reference's own per-tile estimate by 1/√n.
    #[test]
    fn meets_the_target_on_the_cornell_box_with_fewer_samples_than_uniform() {
        let (scene, camera, repr, responses, t) = cornell_setup();
        let reference_spp = 4096;
        let (reference, c) =
            render_image(&scene, &camera, repr, responses.clone(), Sampling { spp: reference_spp, seed: 1, kind: Default::default() }, t, &|_| {}).unwrap();
        assert_eq!(c.invalid, 0);
        let tiles = Accumulation::<CHANNELS>::new(&camera).tiles().to_vec();
        let reference_errors = tile_errors(&reference, &tiles, 0.95);
        for rel_error in [0.05, 0.02] {
            let sampling = Sampling { spp: 8, seed: 0, kind: Default::default() };
            let (film, c, a) = render_image_adaptive(&scene, &camera, repr, responses.clone(), sampling, t, &target(rel_error), &|_| {}, &|_| {}).unwrap();
            assert_eq!(c.invalid, 0);
            eprintln!("{rel_error}: {}", a.summary());
            assert!(a.stop == Stop::Met && a.short.is_empty() && a.max_upper <= rel_error, "{}", a.summary());
            assert!(film.mean.iter().flatten().all(|v| v.is_finite()));
            let truth = true_errors(&film, &reference, &tiles);
            let short = truth.iter().filter(|&&e| e > rel_error).count();
            assert!(short <= 4, "{rel_error}: {short} of 9 tiles short, true {truth:?}, {}", a.summary());
            let estimates: Vec<f64> = a.tiles.iter().map(|e| e.estimate).collect();
            // At 0.02 the film's worst tiles have more samples than the reference, whose
            // noise then hides how small their true error is: only the upper side there.
            within_factor(&estimates, &truth, rel_error == 0.05, &format!("target {rel_error}"));
            let uniform_spp = reference_errors.iter().map(|e| f64::from(reference_spp) * (e.estimate / a.max_estimate).powi(2)).fold(0.0, f64::max);
            let uniform_samples = uniform_spp * film.mean.len() as f64;
            eprintln!("{rel_error}: true {truth:.4?}; uniform needs {uniform_spp:.0} spp");
            assert!((a.samples as f64) < uniform_samples, "{rel_error}: {} samples vs uniform's {uniform_samples:.0} ({uniform_spp:.0} per pixel)", a.samples);
        }
        // The adaptive films' tile estimates all sit just under the target, so the
        // correlation is over a uniform film's, whose tiles differ.
        let (film, _) = render_image(&scene, &camera, repr, responses, Sampling { spp: 64, seed: 0, kind: Default::default() }, t, &|_| {}).unwrap();
        let estimates: Vec<f64> = tile_errors(&film, &tiles, 0.95).iter().map(|e| e.estimate).collect();
        let truth = true_errors(&film, &reference, &tiles);
        within_factor(&estimates, &truth, true, "uniform 64 spp");
        let r = pearson(&estimates, &truth);
        assert!(r > 0.5, "uniform 64 spp: r = {r}, true {truth:?} vs estimated {estimates:?}");
    }

    /// Each tile's true error is at most 1.5 times its estimate and, if `lower`, at least a
    /// quarter of it.
    fn within_factor(estimates: &[f64], truth: &[f64], lower: bool, what: &str) {
        for (e, t) in estimates.iter().zip(truth) {
            assert!(*t <= 1.5 * e && (!lower || *t >= e / 4.0), "{what}: true {truth:?} vs estimated {estimates:?}");
        }
    }

    fn pearson(a: &[f64], b: &[f64]) -> f64 {
        let n = a.len() as f64;
        let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
        let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
        let (va, vb): (f64, f64) = (a.iter().map(|x| (x - ma).powi(2)).sum(), b.iter().map(|y| (y - mb).powi(2)).sum());
        cov / (va * vb).sqrt()
    }

    /// The firefly scene (a small, very bright lamp found by BSDF sampling alone) rendered
    /// to `target` from a pilot of 4 samples per pixel, one bin, BSDF sampling only.
    fn firefly_render(target: &AccuracyTarget) -> (Film<1>, Counters, Adaptive) {
        let (scene, camera) = crate::render::health::tests::firefly_scene();
        let setup = SpectralSetup::<1, 1>::new(Representation::Bins(BoxBins::new(400.0, 700.0, 1).unwrap()), [mean_response()]);
        let prepared = scene.prepare(&setup);
        let tracer =
            PathTracer { scene: &scene, prepared: &prepared, setup: &setup, transport: Transport { max_depth: 2, rr_depth: 5, strategy: Strategy::Bsdf } };
        render_adaptive(&tracer, &camera, Sampling { spp: 4, seed: 0, kind: Default::default() }, target, &|_| {}, &|_| {})
    }

    /// The firefly scene (a small, very bright lamp found by BSDF sampling alone) cannot
    /// meet a tight target: the clock stops it, it says so and that it is not reproducible,
    /// and no pixel is NaN or Inf.
    #[test]
    fn a_firefly_scene_is_stopped_by_the_clock_and_says_so() {
        let tight = AccuracyTarget { rel_error: 1e-4, confidence: 0.95, max_spp: u32::MAX, max_seconds: Some(0.5) };
        let (film, counters, a) = firefly_render(&tight);
        assert!(a.stop == Stop::MaxSeconds && !a.reproducible, "{}", a.summary());
        assert!(a.summary().contains("not reproducible"));
        assert!(!a.short.is_empty() && a.short.iter().all(|s| s.reason == Stop::MaxSeconds), "{a:?}");
        assert!(film.mean.iter().chain(&film.sigma).flatten().all(|v| v.is_finite()));
        assert_eq!(counters.invalid, 0);
    }

    /// A render that ends at `max_spp` is deterministic and says which tiles fell short.
    #[test]
    fn the_sample_cap_stops_it_reproducibly() {
        let capped = AccuracyTarget { rel_error: 1e-4, confidence: 0.95, max_spp: 32, max_seconds: Some(600.0) };
        let run = || firefly_render(&capped);
        let (film, _, a) = run();
        assert!(a.stop == Stop::MaxSpp && a.reproducible && a.spp_max == 32, "{}", a.summary());
        assert!(!a.short.is_empty() && a.short.iter().all(|s| s.reason == Stop::MaxSpp && s.tile.spp == 32));
        assert_eq!(run().0, film);
    }
}
