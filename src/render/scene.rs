//! A renderable scene: shapes with a material each ([`super::materials`]), some of them
//! diffuse emitters, delta lights (point, spot, IES: [`super::lights`]), the BVH over the
//! shapes and the light chooser over all lights.
//! Shapes are grouped into named objects, whose IDs (1, 2, … in the order added; 0 for no
//! object) the film records per pixel ([`super::object_id`]).
//! Built with [`SceneBuilder`], which checks its input; prepared for a spectral
//! representation with [`Scene::prepare`].

use glam::DVec3;

use crate::spectrum::{Nm, Spectrum};

use super::analysis::Analysis;
use super::bvh::Bvh;
use super::lights::area::AreaLight;
use super::lights::chooser::LightChooser;
use super::lights::ies::IesLight;
use super::lights::point::PointLight;
use super::lights::spot::SpotLight;
use super::lights::{Emission, Light, LightSample};
use super::materials::{Material, MaterialError, PreparedMaterial};
use super::shape::Shape;
use super::spectral::{Lookup, SpectralSetup};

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
    /// A material that would create energy or has numbers out of range.
    #[error("material {name:?}: {source}")]
    Material {
        /// Material name.
        name: String,
        /// What is wrong with it.
        source: MaterialError,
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
    /// A delta light's intensity must be finite and non-negative.
    #[error("light {what:?}: intensity {value} W/sr/nm at {nm} nm is negative or not finite")]
    PointIntensity {
        /// Which light.
        what: String,
        /// The offending wavelength.
        nm: Nm,
        /// The offending value.
        value: f64,
    },
    /// A delta light needs finite coordinates.
    #[error("light {what:?}: position {position:?} is not finite")]
    PointPosition {
        /// Which light.
        what: String,
        /// The position given.
        position: DVec3,
    },
    /// A shape with no area, or with NaN/infinite coordinates.
    #[error("{what}: degenerate shape (zero area or non-finite coordinates): {shape:?}")]
    Degenerate {
        /// Which object.
        what: String,
        /// The shape (boxed: it is large, and errors are passed by value).
        shape: Box<Shape>,
    },
}

/// Collects materials and shapes, checking each.
#[derive(Default)]
pub struct SceneBuilder {
    shapes: Vec<Shape>,
    material_of: Vec<u32>,
    object_of: Vec<u32>,
    objects: Vec<String>,
    light_of: Vec<Option<u32>>,
    materials: Vec<(String, Material)>,
    emitters: Vec<Emitter>,
    lights: Vec<AreaLight>,
    delta_lights: Vec<Light>,
}

impl SceneBuilder {
    /// Adds a material (checked, and its choices logged under `name`) and returns its index.
    pub fn material(&mut self, name: &str, material: Material) -> Result<u32, SceneError> {
        material.check().map_err(|source| SceneError::Material { name: name.to_string(), source })?;
        material.log_choices(name);
        self.materials.push((name.to_string(), material));
        Ok(self.materials.len() as u32 - 1)
    }

    /// Starts the object `name` and returns its ID: the shapes added after it belong to it,
    /// until the next call. IDs are 1, 2, … in call order; shapes added before the first call
    /// belong to no object (ID 0, as for a ray that escapes).
    pub fn object(&mut self, name: &str) -> u32 {
        self.objects.push(name.to_string());
        self.objects.len() as u32
    }

    /// Adds a shape (named `what` in errors) with material `material` and an optional emitter,
    /// to the object started last.
    pub fn shape(&mut self, what: &str, shape: Shape, material: u32, emitter: Option<&Emitter>) -> Result<(), SceneError> {
        if shape.is_degenerate() {
            return Err(SceneError::Degenerate { what: what.to_string(), shape: Box::new(shape) });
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
                self.lights.push(AreaLight::new(self.shapes.len() as u32, &shape, radiance, e.two_sided));
                Some(self.lights.len() as u32 - 1)
            }
        };
        self.shapes.push(shape);
        self.material_of.push(material);
        self.object_of.push(self.objects.len() as u32);
        self.light_of.push(light);
        Ok(())
    }

    /// Adds an isotropic point light (named `what` in errors) at `position` with spectral
    /// intensity I(λ) ≥ 0 in W sr⁻¹ nm⁻¹.
    pub fn point_light(&mut self, what: &str, position: DVec3, intensity: Spectrum) -> Result<(), SceneError> {
        self.delta_light(what, position, &intensity)?;
        self.delta_lights.push(Light::Point(PointLight { position, intensity }));
        Ok(())
    }

    /// Adds a spot light (named `what` in errors).
    pub fn spot_light(&mut self, what: &str, light: SpotLight) -> Result<(), SceneError> {
        self.delta_light(what, light.position, &light.intensity)?;
        self.delta_lights.push(Light::Spot(light));
        Ok(())
    }

    /// Adds an IES luminaire (named `what` in errors).
    pub fn ies_light(&mut self, what: &str, light: IesLight) -> Result<(), SceneError> {
        self.delta_light(what, light.position, &light.intensity)?;
        self.delta_lights.push(Light::Ies(light));
        Ok(())
    }

    /// Checks a delta light's position (finite) and spectrum (finite and non-negative).
    fn delta_light(&self, what: &str, position: DVec3, intensity: &Spectrum) -> Result<(), SceneError> {
        if !position.is_finite() {
            return Err(SceneError::PointPosition { what: what.to_string(), position });
        }
        if let Some((&nm, &value)) = intensity.wavelengths().iter().zip(intensity.values()).find(|(_, v)| !(**v >= 0.0 && v.is_finite())) {
            return Err(SceneError::PointIntensity { what: what.to_string(), nm, value });
        }
        Ok(())
    }

    /// Builds the BVH and the light chooser over the area lights, then the delta lights in
    /// the order added, by emitted power ([`Light::power`]: Φ = π A ∫L dλ × sides for an
    /// area light, Φ = 4π ∫I dλ for a point light, pbrt-v4's closed form for a spot, the
    /// file's flux in watts for an IES luminaire). Drops the materials no shape uses, and
    /// logs the [`Analysis`] of what the scene uses.
    pub fn build(self) -> Scene {
        let radiances: Vec<Spectrum> = self.emitters.iter().map(|e| e.radiance.clone()).collect();
        let first_delta = self.lights.len();
        let lights: Vec<Light> = self.lights.into_iter().map(Light::Area).chain(self.delta_lights).collect();
        let weights: Vec<f64> = lights.iter().map(|l| l.power(&radiances)).collect();
        let mut used = vec![false; self.materials.len()];
        for &m in &self.material_of {
            used[m as usize] = true;
        }
        // The used materials keep their order; `renumber[old]` is a used one's new index.
        let (mut materials, mut material_names, mut unused, mut renumber) = (Vec::new(), Vec::new(), Vec::new(), vec![0; used.len()]);
        for (old, ((name, material), used)) in self.materials.into_iter().zip(used).enumerate() {
            if used {
                renumber[old] = materials.len() as u32;
                materials.push(material);
                material_names.push(name);
            } else {
                unused.push(name);
            }
        }
        let analysis = Analysis::of(&materials, unused, &lights);
        let scene = Scene {
            bvh: Bvh::new(&self.shapes),
            chooser: LightChooser::new(&weights),
            shapes: self.shapes,
            material_of: self.material_of.iter().map(|&m| renumber[m as usize]).collect(),
            object_of: self.object_of,
            objects: self.objects,
            light_of: self.light_of,
            materials,
            material_names,
            emitters: self.emitters,
            lights,
            first_delta,
            analysis,
        };
        tracing::info!("scene analysis: {}", scene.analysis.summary());
        scene
    }
}

/// A spectrum with the name a report gives it.
pub type Named = (String, Spectrum);

/// A built scene.
pub struct Scene {
    /// Every shape, in the order added.
    pub shapes: Vec<Shape>,
    /// Material index of each shape.
    pub material_of: Vec<u32>,
    /// Object ID of each shape (0: none).
    pub object_of: Vec<u32>,
    /// Object names: ID i is `objects[i - 1]`.
    pub objects: Vec<String>,
    /// Light index of each emitting shape.
    pub light_of: Vec<Option<u32>>,
    /// The materials some shape uses.
    pub materials: Vec<Material>,
    /// Their names, as declared.
    pub material_names: Vec<String>,
    /// Distinct emitters.
    pub emitters: Vec<Emitter>,
    /// Every light: one area light per emitting shape (the indices in `light_of`), then the
    /// delta lights (point, spot, IES; found by next-event estimation only) from
    /// `first_delta` on.
    pub lights: Vec<Light>,
    /// The index of the first delta light in `lights`.
    pub first_delta: usize,
    /// Ray queries.
    pub bvh: Bvh,
    /// Picks a light for next-event estimation, by its index in `lights`.
    pub chooser: LightChooser,
    /// What the scene uses: the integrator is built for it.
    pub analysis: Analysis,
}

/// A scene's spectra in one representation.
pub struct Prepared<const N: usize> {
    /// Each material, its spectra prepared.
    pub materials: Vec<PreparedMaterial<N>>,
    /// Radiance per emitter.
    pub radiance: Vec<Lookup<N>>,
    /// Intensity per delta light.
    pub intensity: Vec<Lookup<N>>,
}

impl<const N: usize> Prepared<N> {
    /// The prepared spectrum a light sample carries.
    pub fn emission(&self, e: Emission) -> &Lookup<N> {
        match e {
            Emission::Radiance(i) => &self.radiance[i as usize],
            Emission::Intensity(i) => &self.intensity[i as usize],
        }
    }
}

impl Scene {
    /// The object ID of a first hit: the object of shape `shape`, or 0 for none (escaped).
    pub fn object_id(&self, shape: Option<u32>) -> u32 {
        shape.map_or(0, |s| self.object_of[s as usize])
    }

    /// Every material, emitter and delta-light spectrum prepared for `setup`.
    pub fn prepare<const N: usize, const K: usize>(&self, setup: &SpectralSetup<N, K>) -> Prepared<N> {
        Prepared {
            materials: self.materials.iter().map(|m| m.prepare(setup)).collect(),
            radiance: self.emitters.iter().map(|e| setup.lookup(&e.radiance)).collect(),
            intensity: self.lights.iter().filter_map(Light::intensity).map(|s| setup.lookup(s)).collect(),
        }
    }

    /// The reflectances of the materials in use, named by material (`ball 2` for a
    /// material's second), and the spectra of the emitters and delta lights (`emitter 1`,
    /// `spot light 1`): the light this scene can produce is an emitter's times products of
    /// reflectances ([`crate::spectrum::bin_choice`]).
    pub fn named_spectra(&self) -> (Vec<Named>, Vec<Named>) {
        let mut reflectances = Vec::new();
        for (name, m) in self.material_names.iter().zip(&self.materials) {
            let r = m.reflectances();
            let many = r.len() > 1;
            reflectances.extend(r.into_iter().enumerate().map(|(i, s)| (if many { format!("{name} {}", i + 1) } else { name.clone() }, s.clone())));
        }
        let emitters = self.emitters.iter().enumerate().map(|(i, e)| (format!("emitter {}", i + 1), e.radiance.clone()));
        let delta = self.lights[self.first_delta..].iter().enumerate().filter_map(|(i, l)| Some((format!("{} light {}", l.model(), i + 1), l.intensity()?.clone())));
        (reflectances, emitters.chain(delta).collect())
    }

    /// The light models in use and how many of each (`"2 area, 1 spot"`; `"none"`).
    pub fn light_models(&self) -> &str {
        &self.analysis.lights
    }

    /// The material models some shape uses and how many materials of each
    /// (`"3 lambertian, 1 dispersive glass"`; `"none"`): what the renderer builds for this
    /// scene, since a model no shape uses is dropped.
    pub fn material_models(&self) -> &str {
        &self.analysis.materials
    }

    /// Chooses a light with `u[0]` (by power) and samples it from `p` with the remapped
    /// `u[0]` and `u[1]` for next-event estimation ([`Light::sample_li`]). `None` when there
    /// are no lights, the sample has zero density or contribution (edge-on, at `p`, outside
    /// a spot's cone), or an area light's point faces away from `p`.
    pub fn sample_light(&self, p: DVec3, u: [f64; 2]) -> Option<LightSample> {
        let (i, pmf, u0) = self.chooser.choose(u[0])?;
        let light = &self.lights[i];
        let s = light.sample_li(&self.shapes, p, [u0, u[1]])?;
        let emission = match light {
            Light::Area(a) => Emission::Radiance(a.radiance),
            _ => Emission::Intensity((i - self.first_delta) as u32),
        };
        Some(LightSample { point: s.point, n: s.n, wi: s.wi, pdf: pmf * s.pdf, delta: light.is_delta(), falloff: s.falloff, emission })
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use std::f64::consts::PI;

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
        let e = b.material("wall", Material::lambertian(flat(80.0))).unwrap_err();
        assert!(e.to_string().contains("wall") && e.to_string().contains("percent"));
        let m = b.material("white", Material::lambertian(flat(0.5))).unwrap();
        let line = Shape::Triangle(Triangle::new([DVec3::ZERO, DVec3::X, DVec3::X * 2.0]));
        assert!(matches!(b.shape("quad 3", line, m, None), Err(SceneError::Degenerate { .. })));
        let ball = Shape::Sphere(Sphere { center: DVec3::ZERO, radius: 1.0 });
        let bad = Emitter { radiance: flat(-1.0), two_sided: false };
        assert!(matches!(b.shape("lamp", ball, m, Some(&bad)), Err(SceneError::NegativeEmission { .. })));
    }

    #[test]
    fn rejects_bad_point_lights_with_names() {
        let mut b = SceneBuilder::default();
        let e = b.point_light("bulb", DVec3::new(0.0, f64::NAN, 0.0), flat(1.0)).unwrap_err();
        assert!(matches!(e, SceneError::PointPosition { .. }) && e.to_string().contains("bulb"));
        let e = b.point_light("bulb", DVec3::ZERO, flat(-1.0)).unwrap_err();
        assert!(matches!(e, SceneError::PointIntensity { .. }) && e.to_string().contains("negative"));
        b.point_light("bulb", DVec3::ZERO, flat(0.0)).unwrap();
    }

    /// Area and point lights share one chooser by power: area Φ = π A ∫L dλ (one side),
    /// point Φ = 4π ∫I dλ; every sample reports its choice probability and a delta flag.
    #[test]
    fn mixed_lights_are_chosen_by_power() {
        let mut b = SceneBuilder::default();
        let m = b.material("white", Material::lambertian(flat(0.5))).unwrap();
        // A unit sphere of L = 1, two-sided: Φ = π · 4π · 2 · 300 nm.
        let ball = Shape::Sphere(Sphere { center: DVec3::new(0.0, 0.0, 5.0), radius: 1.0 });
        b.shape("lamp", ball, m, Some(&Emitter { radiance: flat(1.0), two_sided: true })).unwrap();
        // Point lights of I = π and 2π: Φ = 4π² · 300 nm and 8π² · 300 nm.
        b.point_light("a", DVec3::new(0.0, 2.0, 0.0), flat(PI)).unwrap();
        b.point_light("b", DVec3::new(0.0, 0.0, -3.0), flat(2.0 * PI)).unwrap();
        let s = b.build();
        let expected = [8.0 / 20.0, 4.0 / 20.0, 8.0 / 20.0];
        for (i, e) in expected.iter().enumerate() {
            assert!((s.chooser.pmf(i) - e).abs() < 1e-12, "light {i}: {} vs {e}", s.chooser.pmf(i));
        }
        // u in [0.6, 1) picks light b (pmf 2/5), a delta sample with 1/d² = 1/9.
        let ls = s.sample_light(DVec3::ZERO, [0.75, 0.6]).unwrap();
        assert!(ls.delta && ls.emission == Emission::Intensity(1));
        assert!((ls.pdf - 0.4).abs() < 1e-12 && (ls.falloff - 1.0 / 9.0).abs() < 1e-15);
        assert!((ls.wi + DVec3::Z).length() < 1e-15);
        let ls = s.sample_light(DVec3::ZERO, [0.5, 0.6]).unwrap();
        assert!(ls.delta && ls.emission == Emission::Intensity(0) && (ls.pdf - 0.2).abs() < 1e-12);
        // u < 2/5 picks the sphere: a finite solid-angle density times 2/5, not delta.
        let ls = s.sample_light(DVec3::ZERO, [0.1, 0.6]).unwrap();
        assert!(!ls.delta && ls.emission == Emission::Radiance(0) && ls.falloff == 1.0);
        assert!(ls.pdf > 0.0 && ls.pdf.is_finite());
    }

    /// Point, spot and IES lights share the chooser by power: Φ = 4π ∫I for the point,
    /// 2π ∫I ((1 − cos θ_s) + (cos θ_s − cos θ_e)/2) for the spot, the file's flux times
    /// ∫ of the per-candela spectrum for the luminaire; over 2¹⁶ stratified uniforms each
    /// is chosen with its share of the total (within 1e-4), each sample reports its light's
    /// probability and is a delta sample carrying its own intensity spectrum.
    #[test]
    fn point_spot_and_ies_lights_are_chosen_by_power() {
        use crate::photometric::test_files::real_file;
        use crate::render::lights::ies::{IesLight, Mounting};
        use crate::render::lights::spot::SpotLight;
        use crate::spectrum::blackbody::cie_a_spectrum;
        use crate::spectrum::integrate::integrate;
        let mut b = SceneBuilder::default();
        b.point_light("bulb", DVec3::new(0.0, 2.0, 0.0), flat(0.5)).unwrap();
        b.spot_light("key", SpotLight::new(DVec3::new(0.0, 2.0, 1.0), DVec3::NEG_Y, 40.0, 25.0, flat(20.0)).unwrap()).unwrap();
        let mounting = Mounting { position: DVec3::new(1.0, 2.0, 0.0), aim: DVec3::NEG_Y, rotate_deg: 0.0, up: DVec3::Y };
        let ies = IesLight::new(&real_file("rab_dled6r8y_recessed_downlight_axial.ies"), &mounting, &cie_a_spectrum(), 1.0).unwrap();
        let ies_watts = ies.distribution.flux() * integrate(&ies.intensity, 360.0, 830.0);
        b.ies_light("downlight", ies).unwrap();
        let s = b.build();
        assert_eq!(s.light_models(), "1 point, 1 spot, 1 ies");
        assert_eq!(s.material_models(), "none");
        let (c40, c25) = (40f64.to_radians().cos(), 25f64.to_radians().cos());
        // `flat` holds its value outside 400–700 nm: ∫ over the power range is 470 nm × v.
        let nm = integrate(&flat(1.0), 360.0, 830.0);
        let power = [4.0 * PI * 0.5 * nm, 2.0 * PI * 20.0 * nm * ((1.0 - c25) + (c25 - c40) / 2.0), ies_watts];
        let total: f64 = power.iter().sum();
        let n = 1 << 16;
        let mut chosen = [0usize; 3];
        for k in 0..n {
            let u = (k as f64 + 0.5) / n as f64;
            let (i, pmf, _) = s.chooser.choose(u).unwrap();
            assert!((pmf - power[i] / total).abs() < 1e-12, "light {i}: pmf {pmf} vs {}", power[i] / total);
            chosen[i] += 1;
            // From below every light (the spot's cone and the downlight's table reach it).
            let ls = s.sample_light(DVec3::new(0.3, 0.0, 0.4), [u, 0.5]).unwrap();
            assert!(ls.delta && ls.emission == Emission::Intensity(i as u32) && ls.pdf == pmf);
        }
        for i in 0..3 {
            assert!((chosen[i] as f64 / n as f64 - power[i] / total).abs() < 1e-4, "light {i} chosen {} of {n}", chosen[i]);
        }
    }

    #[test]
    fn lights_are_chosen_by_power() {
        let mut b = SceneBuilder::default();
        let m = b.material("white", Material::lambertian(flat(0.5))).unwrap();
        let small = Shape::Sphere(Sphere { center: DVec3::ZERO, radius: 1.0 });
        let big = Shape::Sphere(Sphere { center: DVec3::X * 5.0, radius: 2.0 });
        let e = Emitter { radiance: flat(1.0), two_sided: false };
        b.shape("small", small, m, Some(&e)).unwrap();
        b.shape("big", big, m, Some(&e)).unwrap();
        let s = b.build();
        assert_eq!(s.emitters.len(), 1);
        assert!((s.chooser.pmf(1) - 0.8).abs() < 1e-12);
    }

    /// Shapes take the ID of the object started last (1, 2, … in order; 0 before any).
    #[test]
    fn shapes_belong_to_the_object_started_last() {
        let mut b = SceneBuilder::default();
        let m = b.material("white", Material::lambertian(flat(0.5))).unwrap();
        let ball = |x: f64| Shape::Sphere(Sphere { center: DVec3::X * x, radius: 1.0 });
        b.shape("loose", ball(0.0), m, None).unwrap();
        assert_eq!(b.object("floor"), 1);
        b.shape("floor 1", ball(3.0), m, None).unwrap();
        b.shape("floor 2", ball(6.0), m, None).unwrap();
        assert_eq!(b.object("chart.patch_13"), 2);
        b.shape("patch", ball(9.0), m, None).unwrap();
        let s = b.build();
        assert_eq!(s.object_of, [0, 1, 1, 2]);
        assert_eq!(s.objects, ["floor", "chart.patch_13"]);
        assert_eq!((s.object_id(None), s.object_id(Some(2)), s.object_id(Some(3))), (0, 1, 2));
    }
}
