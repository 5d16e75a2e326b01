//! One call from a built scene to a sensor image: binds the spectral representation to the
//! six sensor channels and dispatches on the number of values a path carries, for a
//! uniform render ([`render_image`]), an adaptive one ([`render_image_adaptive`]) or a
//! progressive one (snapshots at increasing sample counts, [`render_image_progressive`]).

use super::adaptive::{AccuracyTarget, Adaptive, render_adaptive};
use super::camera::Camera;
use super::film::{Film, Sampling, render, render_progressive};
use super::integrator::{Counters, PathTracer, Transport};
use super::scene::Scene;
use super::sensor::CHANNELS;
use super::spectral::{Representation, SpectralSetup};
use crate::spectrum::Spectrum;

/// What is done with the path tracer once it is built for a path length N.
trait Job {
    /// What it gives.
    type Output;
    /// Does it.
    fn run<const N: usize>(self, tracer: &PathTracer<N, CHANNELS>) -> Self::Output;
}

/// Expands to the list of compiled-in path lengths and the dispatch over them.
macro_rules! lengths {
    ($($n:literal),*) => {
        /// Path lengths (values per path) compiled in: the bin counts the physics notes
        /// study, and 4 for hero wavelengths.
        pub const SUPPORTED_LENGTHS: &[usize] = &[$($n),*];

        /// Builds the tracer of `scene` for the representation's length and runs `job` on
        /// it. Errors when the length is not in [`SUPPORTED_LENGTHS`].
        fn dispatch<J: Job>(scene: &Scene, repr: Representation, responses: [Spectrum; CHANNELS], transport: Transport, job: J) -> anyhow::Result<J::Output> {
            Ok(match repr.len() {
                $($n => run_n::<$n, J>(scene, repr, responses, transport, job),)*
                n => anyhow::bail!("{n} spectral bins are not supported; use one of {SUPPORTED_LENGTHS:?} (or hero wavelengths)"),
            })
        }
    };
}

lengths!(1, 3, 4, 8, 9, 16, 32, 64, 81);

fn run_n<const N: usize, J: Job>(scene: &Scene, repr: Representation, responses: [Spectrum; CHANNELS], transport: Transport, job: J) -> J::Output {
    let setup = SpectralSetup::<N, CHANNELS>::new(repr, responses);
    let prepared = scene.prepare(&setup);
    job.run(&PathTracer { scene, prepared: &prepared, setup: &setup, transport })
}

/// Renders `scene` through `camera` into the six sensor channels; `on_tile(pixels)`
/// reports progress. Errors when the representation's length is not in
/// [`SUPPORTED_LENGTHS`].
pub fn render_image(
    scene: &Scene,
    camera: &Camera,
    repr: Representation,
    responses: [Spectrum; CHANNELS],
    sampling: Sampling,
    transport: Transport,
    on_tile: &(dyn Fn(u64) + Sync),
) -> anyhow::Result<(Film<CHANNELS>, Counters)> {
    struct Uniform<'a> {
        camera: &'a Camera,
        sampling: Sampling,
        on_tile: &'a (dyn Fn(u64) + Sync),
    }
    impl Job for Uniform<'_> {
        type Output = (Film<CHANNELS>, Counters);
        fn run<const N: usize>(self, tracer: &PathTracer<N, CHANNELS>) -> Self::Output {
            render(tracer, self.camera, self.sampling, self.on_tile)
        }
    }
    dispatch(scene, repr, responses, transport, Uniform { camera, sampling, on_tile })
}

/// [`render_image`] to an accuracy target ([`super::adaptive`]), the pilot round with
/// `sampling.spp` samples; `on_round` and `on_samples` report progress as
/// [`render_adaptive`] says.
#[allow(clippy::too_many_arguments)] // render_image's arguments, the target and a second progress callback
pub fn render_image_adaptive(
    scene: &Scene,
    camera: &Camera,
    repr: Representation,
    responses: [Spectrum; CHANNELS],
    sampling: Sampling,
    transport: Transport,
    target: &AccuracyTarget,
    on_round: &dyn Fn(u64),
    on_samples: &(dyn Fn(u64) + Sync),
) -> anyhow::Result<(Film<CHANNELS>, Counters, Adaptive)> {
    struct Targeted<'a> {
        camera: &'a Camera,
        sampling: Sampling,
        target: &'a AccuracyTarget,
        on_round: &'a dyn Fn(u64),
        on_samples: &'a (dyn Fn(u64) + Sync),
    }
    impl Job for Targeted<'_> {
        type Output = (Film<CHANNELS>, Counters, Adaptive);
        fn run<const N: usize>(self, tracer: &PathTracer<N, CHANNELS>) -> Self::Output {
            render_adaptive(tracer, self.camera, self.sampling, self.target, self.on_round, self.on_samples)
        }
    }
    dispatch(scene, repr, responses, transport, Targeted { camera, sampling, target, on_round, on_samples })
}

/// [`render_image`] progressively ([`render_progressive`]): `on_snapshot(film, counters)`
/// after each of the sample counts `snapshots`.
#[allow(clippy::too_many_arguments)] // render_image's arguments, the snapshots and their callback
pub fn render_image_progressive(
    scene: &Scene,
    camera: &Camera,
    repr: Representation,
    responses: [Spectrum; CHANNELS],
    sampling: Sampling,
    transport: Transport,
    snapshots: &[u32],
    on_tile: &(dyn Fn(u64) + Sync),
    on_snapshot: &mut dyn FnMut(&Film<CHANNELS>, &Counters),
) -> anyhow::Result<()> {
    struct Progressive<'a, 'b> {
        camera: &'a Camera,
        sampling: Sampling,
        snapshots: &'a [u32],
        on_tile: &'a (dyn Fn(u64) + Sync),
        on_snapshot: &'a mut (dyn FnMut(&Film<CHANNELS>, &Counters) + 'b),
    }
    impl Job for Progressive<'_, '_> {
        type Output = ();
        fn run<const N: usize>(self, tracer: &PathTracer<N, CHANNELS>) {
            render_progressive(tracer, self.camera, self.sampling, self.snapshots, self.on_tile, self.on_snapshot)
        }
    }
    dispatch(scene, repr, responses, transport, Progressive { camera, sampling, snapshots, on_tile, on_snapshot })
}
