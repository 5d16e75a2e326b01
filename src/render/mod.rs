//! The spectral Monte Carlo path tracer: scenes, acceleration, cameras, materials, lights,
//! sampling, transport and film. It knows nothing of manifests or the cache.
//!
//! # Pieces
//! - Geometry in f64: [`ray`] (error bounds, robust spawning, frames), [`triangle`]
//!   (watertight test), [`plane_cull`] (its cheap conservative pre-test), [`sphere`], [`shape`], [`mesh`] (OBJ), [`bvh`] (obvhs CWBVH),
//!   [`quad`] (four corners as two triangles, checked), [`chart`] (the ColorChecker Classic as quads).
//! - Sampling: [`sampler`] (per-pixel Owen-scrambled Sobol), [`sampling`] (warps, MIS).
//! - Optics and transport: [`camera`], [`materials`] (the BSDF interface and one file per
//!   material), [`lights`] (the light interface and one file per light), [`scene`], [`spectral`] (bins or hero
//!   wavelengths), [`integrator`] (path tracing, NEE, MIS, RR).
//! - Checking samplers: [`chi2`] (χ² goodness of fit, used by tests and `photomatch brdf`).
//! - Recording: [`film`] (deterministic tiled accumulation), [`adaptive`] (rounds of samples to an accuracy target), [`object_id`] (which object each pixel shows), [`sensor`] (camera RGB, XYZ,
//!   luminance, exposure), [`image`] (one call from scene to film), [`output`] (EXR, PNG),
//!   [`false_colour`] (the luminance figure with its colour bar).

pub mod adaptive;
pub mod analysis;
pub mod bvh;
pub mod camera;
pub mod chart;
pub mod chi2;
pub mod false_colour;
pub mod film;
pub mod health;
pub mod image;
pub mod integrator;
pub mod lights;
pub mod materials;
pub mod mesh;
pub mod object_id;
pub mod output;
pub mod plane_cull;
pub mod quad;
pub mod ray;
pub mod sampler;
pub mod sampling;
pub mod scene;
pub mod sensor;
pub mod shape;
pub mod spectral;
pub mod sphere;
pub mod triangle;
