//! The spectral Monte Carlo path tracer: scenes, acceleration, cameras, materials, lights,
//! sampling, transport and film. It knows nothing of manifests or the cache.

pub mod bvh;
pub mod camera;
pub mod film;
pub mod image;
pub mod integrator;
pub mod lambertian;
pub mod light;
pub mod mesh;
pub mod output;
#[cfg(test)]
pub(crate) mod chi2;
pub mod ray;
pub mod sampler;
pub mod sampling;
pub mod scene;
pub mod sensor;
pub mod shape;
pub mod spectral;
pub mod sphere;
pub mod triangle;
