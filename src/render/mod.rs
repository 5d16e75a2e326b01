//! The spectral Monte Carlo path tracer: scenes, acceleration, cameras, materials, lights,
//! sampling, transport and film. It knows nothing of manifests or the cache.
