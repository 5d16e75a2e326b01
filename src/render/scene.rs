//! A renderable scene: shapes with a Lambertian material each, some of them diffuse
//! emitters, the BVH over them and the light chooser. Built with [`SceneBuilder`], which
//! checks its input; prepared for a spectral representation with [`Scene::prepare`].

use crate::spectrum::{Nm, Spectrum, integrate::integrate};

use super::bvh::Bvh;
use super::light::{AreaLight, LightChooser};
use super::shape::Shape;
use super::spectral::{Lookup, SpectralSetup};

/// The wavelength range over which emitted power is counted to choose lights.
const POWER_RANGE: (Nm, Nm) = (360.0, 830.0);

/// A diffuse emitter on a shape.
#[derive(Clone, Debug, PartialEq)]
pub struct Emitter {
    /// Spectral radiance L_λ (W m⁻² sr⁻¹ nm⁻¹).
    pub radiance: Spectrum,
    /// Whether the back side emits too.
    pub two_sided: bool,
}

/// Why a scene cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// A reflectance outside [0, 1] would create energy.
    #[error("material {name:?}: reflectance {value} at {nm} nm is outside [0, 1]; reflectances are fractions, not percent")]
    Reflectance {
        /// Material name.
        name: String,
        /// The offending wavelength.
        nm: Nm,
        /// The offending value.
        value: f64,
    },
    /// Radiance cannot be negative.
    #[error("{what}: emitted radiance {value} at {nm} nm is negative")]
    NegativeEmission {
        /// Which object.
        what: String,
        /// The offending wavelength.
        nm: Nm,
        /// The offending value.
        value: f64,
    },
    /// A shape with no area, or with NaN/infinite coordinates.
    #[error("{what}: degenerate shape (zero area or non-finite coordinates): {shape:?}")]
    Degenerate {
        /// Which object.
        what: String,
        /// The shape.
        shape: Shape,
    },
}

/// Collects materials and shapes, checking each.
#[derive(Default)]
pub struct SceneBuilder {
    shapes: Vec<Shape>,
    material_of: Vec<u32>,
    light_of: Vec<Option<u32>>,
    materials: Vec<Spectrum>,
    emitters: Vec<Emitter>,
    lights: Vec<AreaLight>,
}

impl SceneBuilder {
    /// Adds a Lambertian material of reflectance R(λ) ∈ [0, 1] and returns its index.
    pub fn material(&mut self, name: &str, reflectance: Spectrum) -> Result<u32, SceneError> {
        if let Some((&nm, &value)) = reflectance.wavelengths().iter().zip(reflectance.values()).find(|(_, v)| !(0.0..=1.0).contains(*v)) {
            return Err(SceneError::Reflectance { name: name.to_string(), nm, value });
        }
        self.materials.push(reflectance);
        Ok(self.materials.len() as u32 - 1)
    }

    /// Adds a shape (named `what` in errors) with material `material` and an optional emitter.
    pub fn shape(&mut self, what: &str, shape: Shape, material: u32, emitter: Option<&Emitter>) -> Result<(), SceneError> {
        let (lo, hi) = shape.bounds();
        if !(shape.area() > 0.0 && lo.is_finite() && hi.is_finite()) {
            return Err(SceneError::Degenerate { what: what.to_string(), shape });
        }
        let light = match emitter {
            None => None,
            Some(e) => {
                let r = &e.radiance;
                if let Some((&nm, &value)) = r.wavelengths().iter().zip(r.values()).find(|(_, v)| **v < 0.0) {
                    return Err(SceneError::NegativeEmission { what: what.to_string(), nm, value });
                }
                let radiance = match self.emitters.iter().position(|x| x == e) {
                    Some(i) => i,
                    None => {
                        self.emitters.push(e.clone());
                        self.emitters.len() - 1
                    }
                } as u32;
                self.lights.push(AreaLight { shape: self.shapes.len() as u32, radiance, two_sided: e.two_sided });
                Some(self.lights.len() as u32 - 1)
            }
        };
        self.shapes.push(shape);
        self.material_of.push(material);
        self.light_of.push(light);
        Ok(())
    }

    /// Builds the BVH and the light chooser (by emitted power Φ = π A ∫L dλ × sides).
    pub fn build(self) -> Scene {
        let weights: Vec<f64> = self
            .lights
            .iter()
            .map(|l| {
                let sides = if l.two_sided { 2.0 } else { 1.0 };
                let radiance = &self.emitters[l.radiance as usize].radiance;
                std::f64::consts::PI * self.shapes[l.shape as usize].area() * sides * integrate(radiance, POWER_RANGE.0, POWER_RANGE.1)
            })
            .collect();
        Scene {
            bvh: Bvh::new(&self.shapes),
            chooser: LightChooser::new(&weights),
            shapes: self.shapes,
            material_of: self.material_of,
            light_of: self.light_of,
            materials: self.materials,
            emitters: self.emitters,
            lights: self.lights,
        }
    }
}

/// A built scene.
pub struct Scene {
    /// Every shape, in the order added.
    pub shapes: Vec<Shape>,
    /// Material index of each shape.
    pub material_of: Vec<u32>,
    /// Light index of each emitting shape.
    pub light_of: Vec<Option<u32>>,
    /// Lambertian reflectances.
    pub materials: Vec<Spectrum>,
    /// Distinct emitters.
    pub emitters: Vec<Emitter>,
    /// One light per emitting shape.
    pub lights: Vec<AreaLight>,
    /// Ray queries.
    pub bvh: Bvh,
    /// Picks a light for next-event estimation.
    pub chooser: LightChooser,
}

/// A scene's spectra in one representation.
pub struct Prepared<const N: usize> {
    /// Reflectance per material.
    pub reflectance: Vec<Lookup<N>>,
    /// Radiance per emitter.
    pub radiance: Vec<Lookup<N>>,
}

impl Scene {
    /// Every material and emitter spectrum prepared for `setup`.
    pub fn prepare<const N: usize, const K: usize>(&self, setup: &SpectralSetup<N, K>) -> Prepared<N> {
        Prepared {
            reflectance: self.materials.iter().map(|s| setup.lookup(s)).collect(),
            radiance: self.emitters.iter().map(|e| setup.lookup(&e.radiance)).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::render::sphere::Sphere;
    use crate::render::triangle::Triangle;
    use crate::spectrum::Outside;

    fn flat(v: f64) -> Spectrum {
        Spectrum::new(vec![400.0, 700.0], vec![v, v], Outside::Hold).unwrap()
    }

    #[test]
    fn rejects_bad_input_with_names() {
        let mut b = SceneBuilder::default();
        let e = b.material("wall", flat(80.0)).unwrap_err();
        assert!(e.to_string().contains("wall") && e.to_string().contains("percent"));
        let m = b.material("white", flat(0.5)).unwrap();
        let line = Shape::Triangle(Triangle { p: [DVec3::ZERO, DVec3::X, DVec3::X * 2.0] });
        assert!(matches!(b.shape("quad 3", line, m, None), Err(SceneError::Degenerate { .. })));
        let ball = Shape::Sphere(Sphere { center: DVec3::ZERO, radius: 1.0 });
        let bad = Emitter { radiance: flat(-1.0), two_sided: false };
        assert!(matches!(b.shape("lamp", ball, m, Some(&bad)), Err(SceneError::NegativeEmission { .. })));
    }

    #[test]
    fn lights_are_chosen_by_power() {
        let mut b = SceneBuilder::default();
        let m = b.material("white", flat(0.5)).unwrap();
        let small = Shape::Sphere(Sphere { center: DVec3::ZERO, radius: 1.0 });
        let big = Shape::Sphere(Sphere { center: DVec3::X * 5.0, radius: 2.0 });
        let e = Emitter { radiance: flat(1.0), two_sided: false };
        b.shape("small", small, m, Some(&e)).unwrap();
        b.shape("big", big, m, Some(&e)).unwrap();
        let s = b.build();
        assert_eq!(s.emitters.len(), 1);
        assert!((s.chooser.pmf(1) - 0.8).abs() < 1e-12);
    }
}
