//! Unidirectional path tracing (Kajiya 1986) with next-event estimation on area and delta
//! (point, spot, IES) lights, multiple importance sampling by the power heuristic (Veach & Guibas 1995), and
//! Russian roulette. Depth counts path segments, as Mitsuba does: depth 1 sees emitters
//! directly, depth 2 adds direct lighting.
//!
//! Per bounce, with throughput β (N spectral values) and ω_o = −ray direction:
//!
//! ```text
//!   L += β · L_e(x, ω_o) · w_bsdf            (emitter hit by a BSDF-sampled ray)
//!   L += β · f · |cosθ_i| · L_e(y) · w_light / (P(light) p_ω(y))     (NEE, area light)
//!   L += β · f · |cosθ_i| · g(ω) I / d² / P(light)        (NEE, delta light of intensity g(ω) I(λ))
//!   β *= f |cosθ_i| / p                      (the BSDF sample's weight)
//! ```
//!
//! with w the power heuristic between p_ω,light = P(light) p_A d²/|cosθ_y| and the BSDF
//! sampler's density p_ω,bsdf. Materials are reached only through the [`BxDF`] interface.
//! A vertex whose BSDF is all delta lobes (a mirror) does no NEE, and an emitter hit by a
//! delta sample counts fully (weight 1, under every strategy): no other estimator can find
//! it. A sample whose value is not finite contributes zero and is counted.
//!
//! A transmitted direction leaves on the far side of the surface (`spawn_ray` offsets the
//! origin to the side the direction points to), and a dielectric hit from inside the object
//! (ω_o against the geometric normal) inverts its relative index. At the first vertex whose
//! sampled direction depends on wavelength (dispersive glass) the path keeps one carried
//! value from then on ([`PathLambdas::keep_one`]: the hero, or one bin drawn uniformly,
//! weighted by the count). Scenes without such materials get a
//! tracer compiled without that test ([`crate::render::analysis`]).

use glam::DVec3;

use super::materials::{BxDF, Flags};
use super::ray::{Frame, Ray, spawn_ray, spawn_ray_to};
use super::sampler::{PixelSampler, set_bounce};
use super::sampling::power_heuristic;
use super::scene::{Prepared, Scene};
use super::spectral::{PathLambdas, SpectralSetup};

/// Which estimators of direct light from area lights are combined. Delta (point) lights
/// are always found by next-event estimation with weight 1, under every strategy (pbrt-v4's
/// convention): a BSDF-sampled ray cannot hit them, so `Bsdf` still samples them by NEE and
/// `Mis` never puts them in the heuristic.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// BSDF sampling and light sampling, weighted by the power heuristic.
    Mis,
    /// BSDF sampling only (area emitters are found by chance; point lights still by NEE).
    Bsdf,
    /// Light sampling only (emitters hit by BSDF rays after the first segment count zero).
    Light,
}

/// Transport settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transport {
    /// Maximum number of path segments (≥ 1).
    pub max_depth: u32,
    /// Russian roulette starts after this many segments.
    pub rr_depth: u32,
    /// Estimator combination.
    pub strategy: Strategy,
}

/// Event counts of a render; integer sums, so independent of thread scheduling.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Counters {
    /// Camera paths traced.
    pub paths: u64,
    /// Rays cast (closest-hit and shadow).
    pub rays: u64,
    /// Samples whose value was not finite and which contributed zero.
    pub invalid: u64,
}

impl Counters {
    /// Component-wise sum.
    pub fn add(&mut self, o: &Counters) {
        self.paths += o.paths;
        self.rays += o.rays;
        self.invalid += o.invalid;
    }
}

/// Everything one path needs, borrowed.
pub struct PathTracer<'a, const N: usize, const K: usize> {
    /// The scene.
    pub scene: &'a Scene,
    /// Its spectra in the setup's representation.
    pub prepared: &'a Prepared<N>,
    /// Representation and sensor.
    pub setup: &'a SpectralSetup<N, K>,
    /// Depths and strategy.
    pub transport: Transport,
}

fn is_finite<const N: usize>(v: &[f64; N]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl<const N: usize, const K: usize> PathTracer<'_, N, K> {
    /// The radiance (N carried values) arriving along `ray`, estimated with the sampler's
    /// dimensions from set 2 on, and the shape `ray` hit first (`None`: it escaped), for the
    /// film's object IDs. The path is traced by the integrator built for what the scene
    /// uses ([`crate::render::analysis`]): only a scene with a dispersive material gets the
    /// one that tests for it.
    pub fn radiance(&self, ray: Ray, lambdas: &PathLambdas, sampler: &PixelSampler, counters: &mut Counters) -> ([f64; N], Option<u32>) {
        if self.scene.analysis.dispersive {
            self.trace::<true>(ray, lambdas, sampler, counters)
        } else {
            self.trace::<false>(ray, lambdas, sampler, counters)
        }
    }

    /// [`Self::radiance`], with or without the test for wavelength-dependent scattering.
    fn trace<const DISPERSIVE: bool>(&self, mut ray: Ray, lambdas: &PathLambdas, sampler: &PixelSampler, counters: &mut Counters) -> ([f64; N], Option<u32>) {
        let (scene, t) = (self.scene, self.transport);
        let mut first_hit = None;
        let mut l = [0.0; N];
        let mut beta = [1.0; N];
        // Solid-angle pdf of the BSDF sample that produced `ray` (none for the camera ray).
        let mut bsdf_pdf: Option<f64> = None;
        // The one carried value kept since a wavelength-dependent vertex, if any.
        let mut carried: Option<usize> = None;
        let mut depth = 0;
        loop {
            counters.rays += 1;
            let Some(hit) = scene.bvh.intersect(&ray) else { break };
            depth += 1;
            if depth == 1 {
                first_hit = Some(hit.shape);
            }
            // Not normalised: the emitters only ask which side of the surface ω_o lies on.
            let wo = -ray.d;
            let shape = hit.shape as usize;
            if let Some(li) = scene.light_of[shape] {
                let light = &scene.lights[li as usize];
                if let Some(radiance) = light.emitted(hit.point.n, wo) {
                    let w = match (bsdf_pdf, t.strategy) {
                        (None, _) | (Some(_), Strategy::Bsdf) => 1.0,
                        (Some(_), Strategy::Light) => 0.0,
                        (Some(p), Strategy::Mis) => {
                            let pl = scene.chooser.pmf(li as usize) * light.pdf_li(&ray, hit.t, hit.point.n);
                            power_heuristic(p, pl)
                        }
                    };
                    if w > 0.0 {
                        let le = self.setup.eval(&self.prepared.radiance[radiance as usize], lambdas);
                        for j in 0..N {
                            l[j] += beta[j] * le[j] * w;
                        }
                    }
                }
            }
            if depth >= t.max_depth {
                break;
            }
            // Shading frame on the side ω_o arrives from (the BSDFs are two-sided, but for a
            // dielectric's index, which is told the side).
            let inside = hit.point.n.dot(wo) < 0.0;
            let n = if inside { -hit.point.n } else { hit.point.n };
            let frame = Frame::from_z(n);
            let wo_local = frame.to_local(wo).normalize();
            let mut bsdf = self.prepared.materials[scene.material_of[shape] as usize].bsdf(self.setup, lambdas);
            let bounce = depth - 1;
            let [u_lx, u_ly, u_bx, u_by] = sampler.get4(set_bounce(bounce));
            let flags = bsdf.flags();
            if inside && flags.contains(Flags::TRANSMISSION) {
                bsdf.seen_from_inside();
            }
            if DISPERSIVE && flags.contains(Flags::WAVELENGTH_DEPENDENT) {
                let j = *carried.get_or_insert_with(|| lambdas.keep_one(&mut beta, || sampler.wavelength_choice(bounce)));
                bsdf.carry_only(j);
            }

            // NEE where a lobe can be evaluated; delta lights whatever the strategy, since
            // no BSDF ray can hit them.
            if flags.has_non_delta()
                && let Some(ls) = scene.sample_light(hit.point.p.p, [u_lx, u_ly])
                && (ls.delta || t.strategy != Strategy::Bsdf)
            {
                let wi_local = frame.to_local(ls.wi);
                let f = bsdf.f(wo_local, wi_local).map(|c| c * wi_local.z.abs());
                if f.is_positive() {
                    counters.rays += 1;
                    if !scene.bvh.occluded(&spawn_ray_to(&hit.point.p, n, &ls.point, ls.n)) {
                        // A delta light's pdf is a probability, not a density: MIS weight 1.
                        let mis = t.strategy == Strategy::Mis && !ls.delta;
                        let w = if mis { power_heuristic(ls.pdf, bsdf.pdf(wo_local, wi_local)) } else { 1.0 };
                        let le = self.setup.eval(self.prepared.emission(ls.emission), lambdas);
                        f.map(|c| c * w * ls.falloff / ls.pdf).add_product(&mut l, &beta, &le);
                    }
                }
            }

            let Some(s) = bsdf.sample_f(wo_local, [u_bx, u_by]) else { break };
            s.weight.mul_into(&mut beta);
            bsdf_pdf = (!s.delta).then_some(s.pdf);
            let wi_local = s.wi;
            if depth >= t.rr_depth {
                let q = beta.iter().copied().fold(0.0, f64::max).min(0.95);
                if sampler.roulette(bounce) >= q {
                    break;
                }
                for b in &mut beta {
                    *b /= q;
                }
            }
            if !is_finite(&beta) {
                counters.invalid += 1;
                break;
            }
            let wi: DVec3 = frame.to_world(wi_local);
            ray = spawn_ray(&hit.point.p, n, wi);
        }
        if is_finite(&l) {
            (l, first_hit)
        } else {
            counters.invalid += 1;
            ([0.0; N], first_hit)
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::render::camera::Camera;
    use crate::render::film::{Film, Sampling, render};
    use crate::render::materials::Material;
    use crate::render::scene::{Emitter, SceneBuilder};
    use crate::render::shape::Shape;
    use crate::render::spectral::Representation;
    use crate::render::sphere::Sphere;
    use crate::spectrum::{BoxBins, Outside, Spectrum, WavelengthSampler};

    pub(crate) fn flat(v: f64) -> Spectrum {
        Spectrum::new(vec![400.0, 700.0], vec![v, v], Outside::Zero).unwrap()
    }

    /// A response averaging radiance over 400–700 nm: the sensor value of flat L is L.
    pub(crate) fn mean_response() -> Spectrum {
        flat(1.0 / 300.0)
    }

    /// Image mean of channel 0 and its standard error (pixels are independent estimates).
    pub(crate) fn mean_and_error<const K: usize>(film: &Film<K>) -> (f64, f64) {
        let n = film.mean.len() as f64;
        let mean = film.mean.iter().map(|m| m[0]).sum::<f64>() / n;
        (mean, film.sigma.iter().map(|s| s[0] * s[0]).sum::<f64>().sqrt() / n)
    }

    /// Asserts that the image mean is within 5 standard errors of `expected` (two-sided
    /// p ≈ 6e-7), that the error is below `max_se` (so that the check tests something) and
    /// that no sample was invalid; gives back the mean.
    pub(crate) fn assert_mean(film: &Film<1>, c: &Counters, expected: f64, max_se: f64, what: &str) -> f64 {
        let (mean, se) = mean_and_error(film);
        assert!((mean - expected).abs() < 5.0 * se, "{what}: {mean} ± {se}, expected {expected}");
        assert!(se < max_se, "{what}: error {se} too large to test anything");
        assert_eq!(c.invalid, 0, "{what}");
        mean
    }

    /// The furnace sphere: radius 1 around this centre, enclosing the camera at the origin.
    pub(crate) const FURNACE: Sphere = Sphere { center: DVec3::new(0.3, -0.2, 0.1), radius: 1.0 };

    /// A closed sphere of albedo ρ, optionally emitting (both sides), for more lights to
    /// be added.
    pub(crate) fn furnace_builder(rho: f64, emitter: Option<&Emitter>) -> SceneBuilder {
        let mut b = SceneBuilder::default();
        let m = b.material("wall", Material::lambertian(flat(rho))).unwrap();
        b.shape("sphere", Shape::Sphere(FURNACE), m, emitter).unwrap();
        b
    }

    /// The mean of `f` over the footprint of pixel (x, y): 32×32 midpoint quadrature of the
    /// box filter the film applies to jittered samples.
    pub(crate) fn pixel_mean(camera: &Camera, x: u32, y: u32, f: impl Fn(&Ray) -> f64) -> f64 {
        const Q: u32 = 32;
        let sum: f64 = (0..Q * Q).map(|i| f(&camera.ray(x, y, [((i % Q) as f64 + 0.5) / Q as f64, ((i / Q) as f64 + 0.5) / Q as f64], [0.5; 2]))).sum();
        sum / (Q * Q) as f64
    }

    /// The 8×8 camera at the origin looking along +z, 90° field of view.
    pub(crate) fn furnace_camera() -> Camera {
        Camera::look_at(DVec3::ZERO, DVec3::Z, DVec3::Y, 90.0, 8, 8, None).unwrap()
    }

    /// `scene` seen by `camera` with the mean response, N carried values.
    pub(crate) fn render_scene<const N: usize>(scene: &Scene, camera: &Camera, repr: Representation, transport: Transport, spp: u32) -> (Film<1>, Counters) {
        let setup = SpectralSetup::<N, 1>::new(repr, [mean_response()]);
        let prepared = scene.prepare(&setup);
        let tracer = PathTracer { scene, prepared: &prepared, setup: &setup, transport };
        render(&tracer, camera, Sampling { spp, seed: 1, kind: Default::default() }, &|_| {})
    }

    /// The camera inside a closed sphere of albedo ρ emitting L_e from its inside.
    fn furnace<const N: usize>(rho: f64, le: f64, repr: Representation, transport: Transport, spp: u32) -> (Film<1>, Counters) {
        let scene = furnace_builder(rho, Some(&Emitter { radiance: flat(le), two_sided: true })).build();
        render_scene::<N>(&scene, &furnace_camera(), repr, transport, spp)
    }

    pub(crate) fn one_bin() -> Representation {
        Representation::Bins(BoxBins::new(400.0, 700.0, 1).unwrap())
    }

    /// Physics notes §4.3: inside a closed sphere every pixel converges to L_e Σ_{k<D} ρ^k
    /// (→ L_e/(1 − ρ)); checked within 5 standard errors (two-sided p ≈ 6e-7).
    #[test]
    fn furnace_converges_to_le_over_one_minus_rho() {
        for (rho, depth, spp) in [(0.5, 64, 32), (0.8, 100, 64), (0.95, 300, 256)] {
            let t = Transport { max_depth: depth, rr_depth: 5, strategy: Strategy::Mis };
            let (film, c) = furnace::<1>(rho, 1.0, one_bin(), t, spp);
            let expected = (1.0 - f64::powi(rho, depth as i32)) / (1.0 - rho);
            assert_mean(&film, &c, expected, 0.02 * expected, &format!("ρ = {rho}"));
        }
    }

    /// pbrt-v4's closed-sphere case: K_d = 0.5, L_e = 0.5, depth 8 → radiance 1 ± 0.025, for
    /// each strategy and for hero wavelengths.
    #[test]
    fn furnace_pbrt_case_for_every_strategy_and_representation() {
        for strategy in [Strategy::Mis, Strategy::Bsdf, Strategy::Light] {
            let t = Transport { max_depth: 8, rr_depth: 5, strategy };
            let (film, _) = furnace::<1>(0.5, 0.5, one_bin(), t, 16);
            let (mean, _) = mean_and_error(&film);
            assert!((mean - 1.0).abs() < 0.025, "{strategy:?}: {mean}");
        }
        let t = Transport { max_depth: 8, rr_depth: 5, strategy: Strategy::Mis };
        let (film, c) = furnace::<4>(0.5, 0.5, Representation::Hero(WavelengthSampler::Visible), t, 64);
        let (mean, _) = mean_and_error(&film);
        assert!((mean - 1.0).abs() < 0.025, "hero: {mean}");
        assert_eq!(c.invalid, 0);
    }
}

#[cfg(test)]
mod strategy_tests {
    use super::tests::{flat, mean_and_error, mean_response};
    use super::*;
    use crate::render::camera::Camera;
    use crate::render::film::{Film, Sampling, render};
    use crate::render::materials::Material;
    use crate::render::scene::{Emitter, SceneBuilder};
    use crate::render::shape::Shape;
    use crate::render::spectral::Representation;
    use crate::render::triangle::Triangle;
    use crate::spectrum::BoxBins;

    /// A closed unit box (albedo 0.6) lit by a small downward-facing quad under its ceiling,
    /// and with `bulb` by a point light of comparable power too.
    fn lit_box(strategy: Strategy, spp: u32, bulb: bool) -> Film<1> {
        let mut b = SceneBuilder::default();
        let m = b.material("wall", Material::lambertian(flat(0.6))).unwrap();
        let (walls, _) = crate::render::bvh::tests::box_shapes(1.0, DVec3::ZERO);
        for (i, s) in walls.into_iter().enumerate() {
            b.shape(&format!("wall {i}"), s, m, None).unwrap();
        }
        let q = |x: f64, z: f64| DVec3::new(x, 0.95, z);
        let lamp = Emitter { radiance: flat(10.0), two_sided: false };
        // Counter-clockwise seen from below, so the front faces −y.
        for p in [[q(0.35, 0.55), q(0.65, 0.55), q(0.65, 0.85)], [q(0.35, 0.55), q(0.65, 0.85), q(0.35, 0.85)]] {
            b.shape("lamp", Shape::Triangle(Triangle::new(p)), m, Some(&lamp)).unwrap();
        }
        if bulb {
            b.point_light("bulb", DVec3::new(0.3, 0.7, 0.4), flat(0.2)).unwrap();
        }
        let scene = b.build();
        let Shape::Triangle(lamp) = scene.shapes[12] else { unreachable!("shape 12 is the lamp") };
        assert!(lamp.normal().y < 0.0);
        let setup = SpectralSetup::<1, 1>::new(Representation::Bins(BoxBins::new(400.0, 700.0, 1).unwrap()), [mean_response()]);
        let prepared = scene.prepare(&setup);
        let tracer = PathTracer { scene: &scene, prepared: &prepared, setup: &setup, transport: Transport { max_depth: 5, rr_depth: 3, strategy } };
        let camera = Camera::look_at(DVec3::new(0.5, 0.4, 0.05), DVec3::new(0.5, 0.5, 1.0), DVec3::Y, 90.0, 8, 8, None).unwrap();
        render(&tracer, &camera, Sampling { spp, seed: 3, kind: Default::default() }, &|_| {}).0
    }

    /// BSDF sampling only, light sampling only and MIS estimate the same image: their means
    /// agree within 5 combined standard errors, with the area light alone and with a point
    /// light beside it (which every strategy reaches by NEE).
    #[test]
    fn bsdf_light_and_mis_agree() {
        for bulb in [false, true] {
            let (mis, se_mis) = mean_and_error(&lit_box(Strategy::Mis, 64, bulb));
            let (light, se_light) = mean_and_error(&lit_box(Strategy::Light, 64, bulb));
            let (bsdf, se_bsdf) = mean_and_error(&lit_box(Strategy::Bsdf, 512, bulb));
            assert!(mis > 0.1, "the box is lit: {mis}");
            for (name, v, se) in [("light", light, se_light), ("bsdf", bsdf, se_bsdf)] {
                let tol = 5.0 * (se * se + se_mis * se_mis).sqrt();
                assert!((v - mis).abs() < tol, "bulb {bulb}: {name} {v} vs MIS {mis} (tolerance {tol})");
            }
            // Per-sample variance: MIS must beat BSDF sampling on a small light.
            assert!(se_mis * se_mis * 64.0 < se_bsdf * se_bsdf * 512.0, "bulb {bulb}: MIS {se_mis} at 64 spp vs BSDF {se_bsdf} at 512 spp");
        }
    }
}

#[cfg(test)]
mod point_light_tests {
    use std::f64::consts::PI;

    use super::tests::{FURNACE, assert_mean, flat, furnace_builder, furnace_camera, one_bin, pixel_mean, render_scene};
    use super::*;
    use crate::render::camera::Camera;
    use crate::render::film::Film;
    use crate::render::materials::Material;
    use crate::render::scene::SceneBuilder;
    use crate::render::shape::Shape;
    use crate::render::spectral::Representation;
    use crate::render::triangle::Triangle;
    use crate::spectrum::WavelengthSampler;

    /// Reflected direct light of a point light of intensity `i` at `light` on a Lambertian
    /// surface of reflectance `r` at `p` with normal `n`: R I |cosθ| / (π d²).
    fn direct(r: f64, i: f64, light: DVec3, p: DVec3, n: DVec3) -> f64 {
        let d = light - p;
        r * i * n.dot(d).abs() / (d.length() * PI * d.length_squared())
    }

    /// A closed unit sphere of K_d = 0.5 with point lights `(position, intensity)`.
    fn sphere_with_lights(lights: &[(DVec3, f64)]) -> Scene {
        let mut b = furnace_builder(0.5, None);
        for (k, &(position, i)) in lights.iter().enumerate() {
            b.point_light(&format!("bulb {k}"), position, flat(i)).unwrap();
        }
        b.build()
    }

    /// pbrt-v4's closed-sphere cases with point lights (`src/pbrt/cpu/integrators_test.cpp`,
    /// earlier `render_test.cpp`; test `AnalyticTestScenes/RenderTest.RadianceMatches`): the
    /// scene "Sphere, 1 light, Kd = 0.5", one light of I = π at the centre of a unit sphere,
    /// and the scene after it (which pbrt-v4 labels the same), four lights of I = π/4 at the
    /// centre; here also four unequal ones (π/10 … 4π/10) summing to π, so that the chooser
    /// picks them with unequal probabilities. Direct irradiance on the wall E = Σ I/r² = π,
    /// so L_1 = K_d E/π = 1/2, and every further bounce multiplies by K_d (inside a sphere,
    /// the irradiance from a diffuse wall is uniform). Depth D (path segments) does NEE at
    /// the first D − 1 hits: L = Σ_{k=1}^{D−1} 2^{−k} = 1 − 2^{1−D}. pbrt-v4's max depth 8
    /// (bounces) is D = 9 here: L = 1 − 2^{−8} = 0.99609375. Checked within 1 ± 0.025 and
    /// within 5 standard errors of that sum (two-sided p ≈ 6e-7 per run), for MIS and light
    /// sampling, bins and hero. Lights chosen by power at one point add no variance (each
    /// NEE sample is I_k/P_k = π), so every light set gives the one light's image mean to
    /// rounding.
    #[test]
    fn point_light_furnace_pbrt_cases() {
        let depth = 9;
        let expected = 1.0 - f64::powi(0.5, depth as i32 - 1);
        let at_centre = |fractions: &[f64]| fractions.iter().map(|f| (FURNACE.center, f * PI)).collect::<Vec<_>>();
        let light_sets = [("1 light", at_centre(&[1.0])), ("4 lights", at_centre(&[0.25; 4])), ("4 unequal lights", at_centre(&[0.1, 0.2, 0.3, 0.4]))];
        let camera = furnace_camera();
        let hero = Representation::Hero(WavelengthSampler::Visible);
        for strategy in [Strategy::Mis, Strategy::Light] {
            let t = Transport { max_depth: depth, rr_depth: 5, strategy };
            let mut one_light = None;
            for (lights, set) in &light_sets {
                let scene = sphere_with_lights(set);
                let images = [("bins", render_scene::<1>(&scene, &camera, one_bin(), t, 32)), ("hero", render_scene::<4>(&scene, &camera, hero, t, 128))];
                let means = images.map(|(name, (film, c))| {
                    let mean = assert_mean(&film, &c, expected, 0.005, &format!("{lights}, {strategy:?} {name}"));
                    assert!((mean - 1.0).abs() < 0.025, "{lights}, {strategy:?} {name}: {mean}");
                    mean
                });
                let first = *one_light.get_or_insert(means);
                for (m, f) in means.iter().zip(first) {
                    assert!((m - f).abs() < 1e-12, "{lights}, {strategy:?}: {m} vs one light's {f}");
                }
            }
        }
    }

    /// Lights off-centre: the direct term varies over the wall as Σ K_d I cosθ/(π d²), but
    /// the wall's first reflection still irradiates the sphere uniformly (Φ = 4π ΣI reaches
    /// the wall; E_2 = K_d Φ/(4π r²)), so L = Σ K_d I cosθ/(π d²) + (ΣI/π) Σ_{k=2}^{D−1} K_d^k.
    /// The image mean matches the pixel-footprint quadrature of that within 5 standard
    /// errors, for one light and for four at the corners of a tetrahedron with intensities
    /// summing to π (unequal: the chooser's probabilities differ, and so does each light's
    /// share of every pixel).
    #[test]
    fn point_light_furnace_off_centre() {
        let depth = 9;
        let tetrahedron = [DVec3::new(1.0, 1.0, 1.0), DVec3::new(1.0, -1.0, -1.0), DVec3::new(-1.0, 1.0, -1.0), DVec3::new(-1.0, -1.0, 1.0)];
        let four = tetrahedron.iter().zip([0.4, 0.3, 0.2, 0.1]).map(|(&v, f)| (FURNACE.center + 0.3 * v, f * PI)).collect();
        let camera = furnace_camera();
        let wall = Shape::Sphere(FURNACE);
        let (w, h) = camera.resolution();
        let t = Transport { max_depth: depth, rr_depth: 5, strategy: Strategy::Mis };
        // Four lights at distinct points: the choice among them is noise too, hence more spp.
        for (what, lights, spp) in [("1 light", vec![(FURNACE.center + DVec3::new(0.2, 0.4, -0.3), PI)], 32), ("4 lights", four, 128)] {
            let total: f64 = lights.iter().map(|l| l.1).sum();
            let indirect = total / PI * (0.5 - f64::powi(0.5, depth as i32 - 1));
            let expected = (0..w * h)
                .map(|i| {
                    let value = |ray: &Ray| wall.intersect(ray).map_or(f64::NAN, |(_, sp)| lights.iter().map(|&(l, i)| direct(0.5, i, l, sp.p.p, sp.n)).sum());
                    pixel_mean(&camera, i % w, i / w, value) + indirect
                })
                .sum::<f64>()
                / (w * h) as f64;
            let (film, c) = render_scene::<1>(&sphere_with_lights(&lights), &camera, one_bin(), t, spp);
            assert_mean(&film, &c, expected, 0.01 * expected, what);
        }
    }

    /// The inverse-square law: a point light of I = 2 over a Lambertian plane of R = 0.5,
    /// one bounce (depth 2). Every pixel matches the footprint mean of R I cosθ/(π d²)
    /// within 5 of its standard errors (64 pixels: p ≈ 4e-5 for the test). BSDF-only
    /// sampling gives the same image bit for bit: point lights are NEE's under every strategy.
    #[test]
    fn point_light_follows_the_inverse_square_law() {
        let mut b = SceneBuilder::default();
        let m = b.material("floor", Material::lambertian(flat(0.5))).unwrap();
        let c = |x: f64, y: f64| DVec3::new(x, y, 0.0);
        for p in [[c(-10.0, -10.0), c(10.0, -10.0), c(10.0, 10.0)], [c(-10.0, -10.0), c(10.0, 10.0), c(-10.0, 10.0)]] {
            b.shape("floor", Shape::Triangle(Triangle::new(p)), m, None).unwrap();
        }
        let light = DVec3::new(0.4, -0.3, 1.0);
        b.point_light("bulb", light, flat(2.0)).unwrap();
        let scene = b.build();
        let camera = Camera::look_at(DVec3::new(0.0, 0.0, 4.0), DVec3::ZERO, DVec3::Y, 60.0, 8, 8, None).unwrap();
        let render = |strategy| render_scene::<1>(&scene, &camera, one_bin(), Transport { max_depth: 2, rr_depth: 5, strategy }, 16);
        let (film, counters): (Film<1>, Counters) = render(Strategy::Mis);
        assert_eq!(counters.invalid, 0);
        let (w, _) = camera.resolution();
        for (i, (m, sigma)) in film.mean.iter().zip(&film.sigma).enumerate() {
            let on_floor = |ray: &Ray| direct(0.5, 2.0, light, ray.at(-ray.o.z / ray.d.z), DVec3::Z);
            let expected = pixel_mean(&camera, i as u32 % w, i as u32 / w, on_floor);
            assert!((m[0] - expected).abs() < 5.0 * sigma[0], "pixel {i}: {} ± {}, expected {expected}", m[0], sigma[0]);
        }
        assert_eq!(render(Strategy::Bsdf).0, film);
    }
}

#[cfg(test)]
mod material_tests {
    use super::tests::{assert_mean, flat, furnace_camera, mean_and_error, one_bin, pixel_mean, render_scene};
    use super::*;
    use crate::render::camera::Camera;
    use crate::render::materials::inspect::at_degrees;
    use crate::render::materials::mirror::MirrorParams;
    use crate::render::materials::phong::PhongParams;
    use crate::render::materials::{Bsdf, Material};
    use crate::render::scene::{Emitter, SceneBuilder};
    use crate::render::shape::Shape;
    use crate::render::spectral::Representation;
    use crate::render::sphere::Sphere;
    use crate::spectrum::{BoxBins, WavelengthSampler};

    /// A mirror furnace: the camera inside a closed sphere of mirror R = 0.8 that emits
    /// L_e = 1 inside. Every path is deterministic (each bounce reflects at the same angle)
    /// and no NEE happens at a delta vertex, so the emitter hit after each bounce must count
    /// fully under every strategy, light sampling alone included: L = Σ_{k<D} R^k exactly
    /// without Russian roulette, and within 5 standard errors with it (bins and hero).
    #[test]
    fn mirror_furnace_counts_every_emitter_hit_after_a_delta_bounce() {
        let (r, depth) = (0.8, 12);
        let mut b = SceneBuilder::default();
        let m = b.material("mirror", Material::Mirror(MirrorParams::Reflectance(flat(r)))).unwrap();
        b.shape("sphere", Shape::Sphere(super::tests::FURNACE), m, Some(&Emitter { radiance: flat(1.0), two_sided: true })).unwrap();
        let scene = b.build();
        let expected = (1.0 - f64::powi(r, depth as i32)) / (1.0 - r);
        for strategy in [Strategy::Mis, Strategy::Bsdf, Strategy::Light] {
            let exact = Transport { max_depth: depth, rr_depth: depth, strategy };
            let (film, c) = render_scene::<1>(&scene, &furnace_camera(), one_bin(), exact, 4);
            assert_eq!(c.invalid, 0);
            assert!(film.mean.iter().all(|m| (m[0] - expected).abs() < 1e-9 * expected), "{strategy:?}: {:?} vs {expected}", film.mean[0]);
            let roulette = Transport { max_depth: depth, rr_depth: 2, strategy };
            let (film, c) = render_scene::<1>(&scene, &furnace_camera(), one_bin(), roulette, 64);
            assert_mean(&film, &c, expected, 0.02 * expected, &format!("{strategy:?} with roulette"));
            let (film, c) = render_scene::<4>(&scene, &furnace_camera(), Representation::Hero(WavelengthSampler::Visible), roulette, 64);
            assert_mean(&film, &c, expected, 0.02 * expected, &format!("{strategy:?} hero"));
        }
    }

    /// ρ(θ_o) of `m` at 0°, 1°, …, 90° by its own sampler (2¹⁶ Sobol points each).
    fn albedo_table(m: &Material) -> Vec<f64> {
        let setup = SpectralSetup::<1, 1>::new(one_bin(), [super::tests::mean_response()]);
        let bsdf: Bsdf<1> = m.prepare(&setup).bsdf(&setup, &PathLambdas::Bins);
        (0..=90)
            .map(|deg| {
                let wo = at_degrees((deg as f64).min(89.999));
                (0..1u32 << 16).filter_map(|i| bsdf.sample_f(wo, { let u = PixelSampler::new(0, 0, i, 4).get4(2); [u[0], u[1]] })).map(|s| s.weight.at(0)).sum::<f64>() / f64::from(1u32 << 16)
            })
            .collect()
    }

    /// The open furnace of physics notes §4.3 for each new material: a ball of it inside
    /// a black enclosure that emits L = 1 everywhere, one bounce (depth 2). A pixel then
    /// shows the ball's directional albedo ρ(θ_o) at the angle its rays meet the ball (and
    /// 1 where they miss it): the image mean matches the footprint quadrature of the albedo
    /// table within 5 standard errors plus the table's 2e-3, for glossy, narrow, mixed and
    /// capped (delta) lobes, under MIS and under light or BSDF sampling alone.
    #[test]
    fn open_furnace_shows_each_materials_albedo() {
        let phong = |d: f64, s: f64, exponent: f64| PhongParams { diffuse: flat(d), specular: flat(s), exponent };
        // Light sampling alone draws sky points without regard to the lobe, so those cases
        // need more samples for the same error.
        let cases = [
            ("phong N = 10", Material::Phong(phong(0.0, 1.0, 10.0)), Strategy::Mis, 256),
            ("phong N = 10, light sampling", Material::Phong(phong(0.0, 1.0, 10.0)), Strategy::Light, 2048),
            ("phong N = 1e4 mixed", Material::Phong(phong(0.3, 0.7, 1e4)), Strategy::Mis, 256),
            ("phong above the cap, light sampling", Material::Phong(phong(0.3, 0.7, 2e7)), Strategy::Light, 1024),
            ("phong_notes N = 10", Material::PhongNotes(phong(0.0, 1.0, 10.0)), Strategy::Mis, 256),
            ("phong_notes N = 1", Material::PhongNotes(phong(0.2, 0.8, 1.0)), Strategy::Bsdf, 256),
            ("mirror", Material::Mirror(MirrorParams::Conductor { n: flat(0.2), k: flat(3.0) }), Strategy::Mis, 256),
        ];
        let ball = Sphere { center: DVec3::new(0.0, 0.0, 3.0), radius: 1.0 };
        let camera = Camera::look_at(DVec3::ZERO, DVec3::Z, DVec3::Y, 38.0, 8, 8, None).unwrap();
        let (w, h) = camera.resolution();
        for (what, material, strategy, spp) in cases {
            let mut b = SceneBuilder::default();
            let black = b.material("black", Material::lambertian(flat(0.0))).unwrap();
            let m = b.material(what, material.clone()).unwrap();
            b.shape("sky", Shape::Sphere(Sphere { center: DVec3::ZERO, radius: 20.0 }), black, Some(&Emitter { radiance: flat(1.0), two_sided: true })).unwrap();
            b.shape("ball", Shape::Sphere(ball), m, None).unwrap();
            let scene = b.build();
            let table = albedo_table(&material);
            let albedo = |ray: &Ray| match Shape::Sphere(ball).intersect(ray) {
                None => 1.0,
                Some((_, p)) => {
                    let deg = p.n.dot(-ray.d.normalize()).clamp(-1.0, 1.0).acos().to_degrees();
                    let (i, f) = (deg.floor() as usize, deg.fract());
                    table[i] * (1.0 - f) + table[(i + 1).min(90)] * f
                }
            };
            let expected = (0..w * h).map(|i| pixel_mean(&camera, i % w, i / w, albedo)).sum::<f64>() / (w * h) as f64;
            let t = Transport { max_depth: 2, rr_depth: 5, strategy };
            let (film, c) = render_scene::<1>(&scene, &camera, Representation::Bins(BoxBins::new(400.0, 700.0, 1).unwrap()), t, spp);
            let (mean, se) = mean_and_error(&film);
            assert_eq!(c.invalid, 0, "{what}");
            assert!((mean - expected).abs() < 5.0 * se + 2e-3, "{what}: image mean {mean} ± {se}, albedo quadrature {expected}");
            assert!(se < 0.01, "{what}: error {se} too large to test anything");
        }
    }
}

#[cfg(test)]
mod glass_tests {
    use super::tests::{flat, mean_and_error, render_scene};
    use super::*;
    use crate::render::camera::Camera;
    use crate::render::materials::Material;
    use crate::render::materials::ior::{Dispersion, Ior, Preset, SellmeierSpec};
    use crate::render::scene::{Emitter, SceneBuilder};
    use crate::render::shape::Shape;
    use crate::render::spectral::Representation;
    use crate::render::sphere::Sphere;
    use crate::render::triangle::Triangle;
    use crate::spectrum::{BoxBins, WavelengthSampler};

    fn bk7() -> Ior {
        Ior::Dispersive(Dispersion::Sellmeier(SellmeierSpec::Preset(Preset::Bk7)))
    }

    /// A glass ball of index `ior` inside a black enclosure that emits L = 1 everywhere, seen
    /// filling most of an 8 × 8 image.
    fn glass_furnace(ior: Ior) -> (Scene, Camera) {
        let mut b = SceneBuilder::default();
        let black = b.material("black", Material::lambertian(flat(0.0))).unwrap();
        let glass = b.material("glass", Material::Glass { ior }).unwrap();
        b.shape("sky", Shape::Sphere(Sphere { center: DVec3::ZERO, radius: 20.0 }), black, Some(&Emitter { radiance: flat(1.0), two_sided: true })).unwrap();
        b.shape("ball", Shape::Sphere(Sphere { center: DVec3::new(0.0, 0.0, 3.0), radius: 1.0 }), glass, None).unwrap();
        (b.build(), Camera::look_at(DVec3::ZERO, DVec3::Z, DVec3::Y, 38.0, 8, 8, None).unwrap())
    }

    /// The glass furnace (issue 12): a lossless ball under uniform radiance L = 1 neither
    /// adds nor removes light, so every pixel converges to 1. Each path's weight is a
    /// product of 1s (reflection chosen with probability F), 1/η² entering and η² leaving:
    /// with one bin and a constant index the image is 1 to rounding; with a dispersive BK7
    /// ball a bin path keeps one of 4 bins (weight 4, each bin's response 1/4) and a hero
    /// path the hero (weight 4, then r/p of the hero's wavelength), so those images are 1
    /// on average: within 5 standard errors (two-sided p ≈ 6e-7) plus 1e-3 for the paths
    /// still trapped inside the ball at depth 32. Dropping a secondary wavelength without
    /// weighting the hero gives 1/4; spawning a refracted ray on the wrong side, or not
    /// inverting the index inside, loses light.
    #[test]
    fn glass_furnace_converges_to_the_environment_radiance() {
        let t = Transport { max_depth: 32, rr_depth: 32, strategy: Strategy::Mis };
        let hero = Representation::Hero(WavelengthSampler::Visible);
        let bins = |n| Representation::Bins(BoxBins::new(400.0, 700.0, n).unwrap());
        for (what, ior) in [("n = 1.5", Ior::Constant(1.5)), ("BK7", bk7())] {
            let (scene, camera) = glass_furnace(ior);
            let images = [
                ("1 bin", render_scene::<1>(&scene, &camera, bins(1), t, 64)),
                ("4 bins", render_scene::<4>(&scene, &camera, bins(4), t, 64)),
                ("hero", render_scene::<4>(&scene, &camera, hero, t, 512)),
            ];
            for (repr, (film, c)) in images {
                let (mean, se) = mean_and_error(&film);
                assert_eq!(c.invalid, 0, "{what}, {repr}");
                assert!((mean - 1.0).abs() < 5.0 * se + 1e-3, "{what}, {repr}: {mean} ± {se}");
                assert!(se < 0.01, "{what}, {repr}: error {se} too large to test anything");
            }
        }
    }

    /// A closed BK7 prism, extruded along y: the equilateral cross-section (circumradius 2,
    /// centred at z = 4) with outward face normals at −40°, 80° and 200° from +x in the x–z
    /// plane, each triangle wound so its normal points outward.
    fn prism(b: &mut SceneBuilder, material: u32) {
        let at = |deg: f64, y: f64| DVec3::new(2.0 * deg.to_radians().cos(), y, 4.0 + 2.0 * deg.to_radians().sin());
        let centre = DVec3::new(0.0, 0.0, 4.0);
        let mut add = |p: [DVec3; 3]| {
            let outward = (p[1] - p[0]).cross(p[2] - p[0]).dot((p[0] + p[1] + p[2]) / 3.0 - centre) > 0.0;
            b.shape("prism", Shape::Triangle(Triangle::new(if outward { p } else { [p[0], p[2], p[1]] })), material, None).unwrap();
        };
        let corners = [20.0, 140.0, 260.0];
        for (i, &a) in corners.iter().enumerate() {
            let c = corners[(i + 1) % 3];
            add([at(a, -5.0), at(c, -5.0), at(c, 5.0)]);
            add([at(a, -5.0), at(c, 5.0), at(a, 5.0)]);
        }
        add([at(20.0, 5.0), at(140.0, 5.0), at(260.0, 5.0)]);
        add([at(20.0, -5.0), at(140.0, -5.0), at(260.0, -5.0)]);
    }

    /// The prism splits white light in the render: the camera looks along +z through the
    /// prism above, whose first face it meets at 50° incidence; its view rays leave the
    /// second face deviated by 39.7° at 420 nm and 38.5° at 650 nm (BK7; traced in 2-D for
    /// the layout). An emitter far away covers exit directions deviated more than 39.06°, so
    /// it fills about 0.62 of the 6° view at 410–430 nm and 0.41 at 640–660 nm: the blue
    /// image is brighter by more than 1.2× (and by more than 5 standard errors), because blue
    /// is deviated more than red. A non-dispersive prism (n = 1.52 in both) shows no such
    /// difference beyond noise.
    #[test]
    fn a_prism_render_deviates_blue_more_than_red() {
        let render = |ior: Ior, lo: f64| {
            let mut b = SceneBuilder::default();
            let black = b.material("black", Material::lambertian(flat(0.0))).unwrap();
            let glass = b.material("prism", Material::Glass { ior }).unwrap();
            prism(&mut b, glass);
            // The half-plane of directions beyond the edge at −39.06°, 1000 units away.
            let theta = (-39.06f64).to_radians();
            let (edge, beyond) = (DVec3::new(theta.sin(), 0.0, theta.cos()), DVec3::new(-theta.cos(), 0.0, theta.sin()));
            let o = DVec3::new(-0.99, 0.0, 5.19) + 1000.0 * edge;
            let q = |s: f64, t: f64| o + s * beyond + t * DVec3::Y;
            let lamp = Emitter { radiance: flat(1.0), two_sided: true };
            for p in [[q(0.0, -1e3), q(2e3, -1e3), q(2e3, 1e3)], [q(0.0, -1e3), q(2e3, 1e3), q(0.0, 1e3)]] {
                b.shape("lamp", Shape::Triangle(Triangle::new(p)), black, Some(&lamp)).unwrap();
            }
            let camera = Camera::look_at(DVec3::ZERO, DVec3::Z, DVec3::Y, 6.0, 16, 16, None).unwrap();
            let t = Transport { max_depth: 16, rr_depth: 16, strategy: Strategy::Mis };
            let (film, c) = render_scene::<1>(&b.build(), &camera, Representation::Bins(BoxBins::new(lo, lo + 20.0, 1).unwrap()), t, 16);
            assert_eq!(c.invalid, 0);
            mean_and_error(&film)
        };
        let ((blue, se_b), (red, se_r)) = (render(bk7(), 410.0), render(bk7(), 640.0));
        assert!(blue > 1.2 * red && blue - red > 5.0 * se_b.hypot(se_r), "blue {blue} ± {se_b}, red {red} ± {se_r}");
        let ((b, se_b), (r, se_r)) = (render(Ior::Constant(1.52), 410.0), render(Ior::Constant(1.52), 640.0));
        assert!((b - r).abs() < 5.0 * se_b.hypot(se_r) + 1e-9, "n = 1.52: {b} ± {se_b} vs {r} ± {se_r}");
    }
}
