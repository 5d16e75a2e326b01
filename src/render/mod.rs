//! The spectral Monte Carlo path tracer: scenes, acceleration, cameras, materials, lights,
//! sampling, transport and film. It knows nothing of manifests or the cache.

pub mod bvh;
pub mod ray;
pub mod shape;
pub mod sphere;
pub mod triangle;
