//! The render stage: the `scene`, `camera` and `render` sections → a multi-layer EXR
//! (camera RGB, XYZ, luminance, the standard error σ of camera RGB and luminance, samples,
//! object IDs), `objects.json` naming the object IDs (`{"objects": [{"id": 1, "name":
//! "floor"}, …]}`, IDs in the order of the planned objects), a JSON record of counts and
//! exposures, the report's figures: `report/render.png` (the sRGB preview) and `report/luminance.svg`
//! (false-colour luminance with a colour bar), and, when the scene has ColorChecker charts,
//! `chart.json`: each chart part's corners and centre in the image ([`chart_pixels`]). Names,
//! files and settings are checked with the manifest (`manifest::scene`, `manifest::render`)
//! and spectra resolved at plan time, so the key covers every spectrum's content; mesh and IES
//! files are hashed as the stage's files. A chart expands at plan time into one object per
//! part. The record's metadata and the log name the material and light models in use. A render
//! with a `render.target` is adaptive (`crate::render::adaptive`) and also writes
//! `adaptive.json` (the achieved error, the samples per pixel, the tiles that fell short and
//! why, whether the output is reproducible), the same in the metadata and the log, and the
//! EXR's `samples` layer is then the map of samples per pixel.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use glam::{DMat4, DVec3};
use serde::{Deserialize, Serialize};

use super::{Planner, error_at, located};
use crate::manifest::camera::CameraSection;
use crate::manifest::render::{RenderSection, SpectralSpec};
use crate::manifest::scene::{LampSpec, LightSpec, Quantity, SceneSection, ShapeSpec, TransformSpec, ViewSpec};
use crate::photometric::Lm63;
use crate::render::adaptive::{Adaptive, Stop};
use crate::render::camera::Camera;
use crate::render::chart::{PATCHES, board_name, patch_name};
use crate::render::false_colour::luminance_svg;
use crate::render::film::Sampling;
use crate::render::health::Health;
use crate::render::image::{SUPPORTED_LENGTHS, render_image, render_image_adaptive};
use crate::render::integrator::Transport;
use crate::render::lights::area::{EmitterStrength, radiance_factor};
use crate::render::lights::ies::{IesLight, Mounting};
use crate::render::lights::spot::SpotLight;
use crate::render::materials::Material;
use crate::render::mesh::load_obj;
use crate::render::output::{auto_exposure, write_exr_file, write_png_preview};
use crate::render::scene::{Emitter, Scene, SceneBuilder};
use crate::render::sensor::{self, LUMINANCE};
use crate::render::shape::Shape;
use crate::render::spectral::Representation;
use crate::render::sphere::Sphere;
use crate::render::triangle::Triangle;
use crate::spectrum::Observer;
use crate::spectrum::bin_choice::{BinChoice, choose_bins};
use crate::spectrum::blackbody::{blackbody_spectrum, cie_a_spectrum};
use crate::spectrum::xyz::emissive_xyz;
use crate::spectrum::{BoxBins, Sensitivities, Spectrum};
use crate::stage::{Stage, StageContext};

/// An object with its spectra resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectParams {
    /// Name for messages.
    pub name: String,
    /// Geometry in scene units (mesh paths relative to the manifest).
    pub shape: ShapeSpec,
    /// Material name (checked to exist).
    pub material: String,
    /// Emission, if any.
    pub emission: Option<EmissionParams>,
    /// Object transform.
    pub transform: Option<TransformSpec>,
}

/// Emission with its spectrum resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EmissionParams {
    /// The spectrum.
    pub spectrum: Spectrum,
    /// What it gives.
    pub quantity: Quantity,
    /// Factor on it.
    pub scale: f64,
    /// Both sides emit.
    pub two_sided: bool,
}

/// A point light with its intensity resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointLightParams {
    /// Name for messages.
    pub name: String,
    /// Position in scene units.
    pub position: [f64; 3],
    /// Spectral intensity I(λ) (W sr⁻¹ nm⁻¹), the scale applied.
    pub intensity: Spectrum,
}

/// A spot light with its intensity resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpotLightParams {
    /// Name for messages.
    pub name: String,
    /// Position in scene units.
    pub position: [f64; 3],
    /// The cone's axis.
    pub aim: [f64; 3],
    /// The cone's half-angle (°).
    pub cone_deg: f64,
    /// Where the falloff starts (°).
    pub falloff_start_deg: f64,
    /// Spectral intensity I(λ) on the axis (W sr⁻¹ nm⁻¹), the scale applied.
    pub intensity: Spectrum,
}

/// An IES luminaire with its lamp spectrum resolved; the file's content enters the key as
/// one of the stage's files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IesLightParams {
    /// Name for messages.
    pub name: String,
    /// The IES file as the manifest writes it.
    pub file: String,
    /// Position in scene units.
    pub position: [f64; 3],
    /// The nadir direction.
    pub aim: [f64; 3],
    /// The 0° plane's turn about `aim` (°).
    pub rotate_deg: f64,
    /// The scene's up, for the tilt angle.
    pub up: [f64; 3],
    /// The lamp spectrum's shape.
    pub lamp: Spectrum,
    /// Factor on the intensity.
    pub scale: f64,
}

/// A light of `scene.lights`, resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LightParams {
    /// A point light.
    Point(PointLightParams),
    /// A spot light.
    Spot(SpotLightParams),
    /// An IES luminaire.
    Ies(IesLightParams),
}

/// Everything the render computes from; its JSON is the stage key's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RenderParams {
    /// Metres per scene unit.
    pub metres_per_unit: f64,
    /// The materials by name, spectra resolved.
    #[serde(with = "material_keys")]
    pub materials: BTreeMap<String, Material>,
    /// The objects.
    pub objects: Vec<ObjectParams>,
    /// Point lights (absent from the key when there are none, so older keys still hold).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub point_lights: Vec<PointLightParams>,
    /// The ColorChecker charts by name, their parts among `objects` (absent from the key
    /// when there are none, so older keys still hold).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub charts: Vec<String>,
    /// `scene.lights` (absent from the key when there are none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lights: Vec<LightParams>,
    /// Camera pose and optics.
    pub view: ViewSpec,
    /// The camera's sensitivities, or `None` to read them from the [`CAMERA_INPUT`] stage.
    pub sensitivities: Option<Sensitivities>,
    /// Sampling and transport.
    pub render: RenderSection,
}

/// How materials enter the stage key: a Lambertian material as its bare reflectance, the
/// form keys had before there were other materials (so Lambertian scenes keep their keys,
/// their cached renders and the benchmark's references), any other tagged by its kind.
mod material_keys {
    use std::collections::BTreeMap;

    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    use crate::render::materials::Material;
    use crate::spectrum::Spectrum;

    /// A material as the key writes it.
    #[derive(Serialize, Deserialize)]
    #[serde(untagged)]
    enum Keyed {
        Lambertian(Spectrum),
        Tagged(Material),
    }

    /// The materials in the key's form.
    pub fn serialize<S: Serializer>(materials: &BTreeMap<String, Material>, s: S) -> Result<S::Ok, S::Error> {
        let keyed: BTreeMap<&String, Keyed> = materials
            .iter()
            .map(|(name, m)| match m {
                Material::Lambertian { reflectance } => (name, Keyed::Lambertian(reflectance.clone())),
                other => (name, Keyed::Tagged(other.clone())),
            })
            .collect();
        keyed.serialize(s)
    }

    /// The materials from the key's form.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<BTreeMap<String, Material>, D::Error> {
        let keyed = BTreeMap::<String, Keyed>::deserialize(d)?;
        Ok(keyed
            .into_iter()
            .map(|(name, k)| match k {
                Keyed::Lambertian(reflectance) => (name, Material::Lambertian { reflectance }),
                Keyed::Tagged(m) => (name, m),
            })
            .collect())
    }
}

/// The render stage's code version, raised whenever the same parameters would give other
/// pixels, so that renders cached by older code are not served (the render benchmark keys
/// its converged references by it too):
/// 2: writes the report figures under report/.
/// 3: one Sobol set per bounce and hashed roulette: other sample points, other pixels.
/// 4: the concentric map's own sin/cos polynomials: pixels differ in the last digits.
/// 5: the EXR's `sigma` layer (σ of R, G, B, Y) replaces `variance` (σ² of Y), and an
///    `object` layer and `objects.json` are written; degenerate mesh triangles are dropped.
/// 6: `health.json` (invalid samples, fireflies) and the scene's analysis in `render.json`;
///    materials no shape uses are dropped (same pixels).
pub const VERSION: u32 = 6;

/// The render stage.
pub struct RenderStage {
    /// Parameters (the key).
    pub params: RenderParams,
    /// Each mesh and IES file as the manifest writes it, and where it is.
    pub meshes: BTreeMap<String, PathBuf>,
}

/// What `render.json` records: only what follows from the key, so two renders under one key
/// write the same bytes. The render's time and speed (`seconds`, `paths_per_second`,
/// `rays_per_second`) are facts of one run and go to the record's metadata instead.
#[derive(Debug, Clone, Serialize)]
pub struct RenderRecord {
    /// Paths, rays and invalid samples.
    pub counters: crate::render::integrator::Counters,
    /// The factor applied to camera raw.
    pub exposure: f64,
    /// The preview's factor on XYZ (m²/cd): mean luminance → 0.18.
    pub preview_exposure: f64,
    /// Mean luminance of the image (cd/m²).
    pub mean_luminance: f64,
    /// Degenerate mesh triangles dropped (zero area or non-finite), per object that had any.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub degenerate_triangles: BTreeMap<String, usize>,
    /// What the scene uses, which the integrator was built for.
    pub analysis: crate::render::analysis::Analysis,
}

/// One entry of `objects.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectEntry {
    /// The ID the EXR's `object.id` channel holds for it.
    pub id: u32,
    /// The object's name (`scene.objects[].name`).
    pub name: String,
}

/// What `objects.json` holds: every object of the scene by ID.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectTable {
    /// IDs 1, 2, … in order; 0 (no object) is not listed.
    pub objects: Vec<ObjectEntry>,
}

impl ObjectTable {
    /// The objects of `scene` by ID.
    pub fn of(scene: &Scene) -> ObjectTable {
        ObjectTable { objects: scene.objects.iter().zip(1..).map(|(name, id)| ObjectEntry { id, name: name.clone() }).collect() }
    }
}

/// Where a chart's part is in the image, in pixel coordinates (x right, y down; pixel (i, j)
/// spans [i, i+1) × [j, j+1)), through the render's camera model ([`Camera::project`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartPixels {
    /// The quad's corners: top left, top right, bottom right, bottom left of the upright chart.
    pub corners: [[f64; 2]; 4],
    /// The image of the quad's centre (not the mean of the corners' images, under perspective).
    pub centre: [f64; 2],
}

/// What `chart.json` holds: for each chart, each part's object name (`chart.patch_01`,
/// `chart.board`) → where it is in the image. A part with a corner behind the camera is left
/// out.
pub type ChartPixels = BTreeMap<String, BTreeMap<String, PartPixels>>;

/// The image positions of every chart's parts, from their quads as the render draws them.
pub fn chart_pixels(p: &RenderParams, camera: &Camera) -> ChartPixels {
    let mut out = ChartPixels::new();
    for chart in &p.charts {
        let names = (1..=PATCHES).map(|i| patch_name(chart, i)).chain([board_name(chart)]);
        let mut pixels = BTreeMap::new();
        for name in names {
            let Some(ObjectParams { shape: ShapeSpec::Quad { vertices }, transform, .. }) = p.objects.iter().find(|o| o.name == name) else { continue };
            let mat = transform_matrix(transform, p.metres_per_unit);
            let world = vertices.map(|v| mat.transform_point3(DVec3::from(v)));
            let centre = world.iter().sum::<DVec3>() / 4.0;
            let corners: Option<Vec<[f64; 2]>> = world.iter().map(|&c| camera.project(c)).collect();
            if let (Some(c), Some(centre)) = (corners, camera.project(centre)) {
                pixels.insert(name, PartPixels { corners: [c[0], c[1], c[2], c[3]], centre });
            }
        }
        out.insert(chart.clone(), pixels);
    }
    out
}

/// The role under which the render reads a calibrated camera (`camera: {from: calibrate}`).
pub const CAMERA_INPUT: &str = "camera";

/// Plans the render stage when the manifest has `scene:` and `render:`. The manifest's
/// checks ensured that the names resolve, the files exist and the view and the spectral
/// representation are valid.
pub fn plan(p: &mut Planner) -> anyhow::Result<()> {
    let manifest = p.manifest;
    let (Some(scene), Some(render)) = (&manifest.scene, &manifest.render) else { return Ok(()) };
    let camera = manifest.camera.as_ref().context("`render:` needs a `camera:` section giving the sensitivities")?;
    let (sensitivities, deps) = match camera {
        CameraSection::Csv { file } => (Some(Sensitivities::read_csv(&p.resolve(&file.value)).map_err(located(file, "camera sensitivities"))?), Vec::new()),
        CameraSection::From(stage) => {
            let calibrate = *p.planned.get("calibrate").ok_or_else(|| error_at(stage.referenced, "`camera: {from: calibrate}` needs a `calibrate:` section in this manifest"))?;
            (None, vec![(CAMERA_INPUT, calibrate)])
        }
    };
    let stage = stage(p, scene, render, sensitivities)?;
    p.add("render", Box::new(stage), deps);
    Ok(())
}

/// The render stage of `scene` and `render` through `sensitivities` (`None`: the
/// [`CAMERA_INPUT`] stage's), its names and spectra resolved; for [`plan`] and for the
/// scene photograph (`super::scene_photo`), which renders the manifest as written.
pub fn stage(p: &mut Planner, scene: &SceneSection, render: &RenderSection, sensitivities: Option<Sensitivities>) -> anyhow::Result<RenderStage> {
    let mut materials = BTreeMap::new();
    for (name, m) in &scene.materials {
        let material = m.resolve(&mut |s| p.spectrum(s)).map_err(|(at, message)| error_at(at, format!("material {name:?}: {message}")))?;
        materials.insert(name.clone(), material);
    }
    let mut objects = Vec::new();
    let mut meshes = BTreeMap::new();
    let mut charts = Vec::new();
    for (i, o) in scene.objects.iter().enumerate() {
        let name = o.name.clone().unwrap_or_else(|| format!("object {}", i + 1));
        if let Some(chart) = &o.chart {
            let csv = chart.csv.as_ref().map(|f| p.resolve(&f.value));
            let parts = chart.parts(&name, scene.units.metres(), csv.as_deref(), &mut |s| p.spectrum(s)).map_err(|(at, message)| error_at(at, message))?;
            for part in parts {
                materials.insert(part.name.clone(), part.material);
                let shape = ShapeSpec::Quad { vertices: part.corners };
                objects.push(ObjectParams { shape, material: part.name.clone(), name: part.name, emission: None, transform: o.transform.clone() });
            }
            charts.push(name);
            continue;
        }
        // The checks saw to it that an object without a chart has both.
        let (Some(shape), Some(material)) = (&o.shape, &o.material) else { anyhow::bail!("{name}: give `shape:` and `material:`, or `chart:`") };
        if !materials.contains_key(&material.value) {
            return Err(error_at(material.referenced, format!("{name}: no material {:?} in `scene.materials`", material.value)));
        }
        let emission = match &o.emission {
            None => None,
            Some(e) => Some(EmissionParams {
                spectrum: p.spectrum(&e.spectrum.value).map_err(located(&e.spectrum, format!("emission of {name}")))?,
                quantity: e.quantity,
                scale: e.scale,
                two_sided: e.two_sided,
            }),
        };
        if let ShapeSpec::Mesh { file, .. } = &shape.value {
            let path = p.resolve(file);
            meshes.insert(file.clone(), path);
        }
        objects.push(ObjectParams { name, shape: shape.value.clone(), material: material.value.clone(), emission, transform: o.transform.clone() });
    }
    let mut point_lights = Vec::new();
    for (i, l) in scene.point_lights.iter().enumerate() {
        let name = l.name.clone().unwrap_or_else(|| format!("point light {}", i + 1));
        let spectrum = p.spectrum(&l.intensity.spectrum.value).map_err(located(&l.intensity.spectrum, format!("intensity of {name}")))?;
        let scale = l.intensity.scale.as_ref().map_or(1.0, |s| s.value);
        point_lights.push(PointLightParams { name, position: l.position, intensity: spectrum.scaled(scale) });
    }
    let mut lights = Vec::new();
    for (i, l) in scene.lights.iter().enumerate() {
        let mut intensity = |name: &str, spec: &crate::manifest::scene::IntensitySpec| -> anyhow::Result<Spectrum> {
            let spectrum = p.spectrum(&spec.spectrum.value).map_err(located(&spec.spectrum, format!("intensity of {name}")))?;
            Ok(spectrum.scaled(spec.scale.as_ref().map_or(1.0, |s| s.value)))
        };
        let named = |n: &Option<String>| n.clone().unwrap_or_else(|| format!("light {}", i + 1));
        lights.push(match l {
            LightSpec::Point(l) => {
                let name = named(&l.name);
                LightParams::Point(PointLightParams { intensity: intensity(&name, &l.intensity)?, name, position: l.position })
            }
            LightSpec::Spot(l) => {
                let name = named(&l.name);
                let intensity = intensity(&name, &l.intensity)?;
                LightParams::Spot(SpotLightParams { name, position: l.position, aim: l.aim, cone_deg: l.cone_deg, falloff_start_deg: l.falloff_start_deg, intensity })
            }
            LightSpec::Ies(l) => {
                let name = named(&l.name);
                let lamp = match &l.lamp {
                    LampSpec::Blackbody(kelvin) => blackbody_spectrum(*kelvin),
                    LampSpec::CieA => cie_a_spectrum(),
                    LampSpec::Spectrum(s) => p.spectrum(&s.value).map_err(located(s, format!("lamp of {name}")))?,
                };
                let path = p.resolve(&l.file.value);
                meshes.insert(l.file.value.clone(), path);
                LightParams::Ies(IesLightParams { name, file: l.file.value.clone(), position: l.position, aim: l.aim, rotate_deg: l.rotate_deg, up: l.up, lamp, scale: l.scale })
            }
        });
    }
    let params = RenderParams {
        metres_per_unit: scene.units.metres(),
        materials,
        objects,
        point_lights,
        charts,
        lights,
        view: scene.view.clone(),
        sensitivities,
        render: render.clone(),
    };
    Ok(RenderStage { params, meshes })
}

/// The spectral representation a section asks for, for `scene`; with `auto`, the bin count
/// chosen from the scene's own spectra, and the choice.
pub fn representation(s: &SpectralSpec, scene: &Scene, observer: Observer) -> anyhow::Result<(Representation, Option<BinChoice>)> {
    Ok(match *s {
        SpectralSpec::Bins { count, lo_nm, hi_nm } => (Representation::Bins(BoxBins::new(lo_nm, hi_nm, count)?), None),
        SpectralSpec::Hero(sampler) => (Representation::Hero(sampler), None),
        SpectralSpec::Auto(a) => {
            let (reflectances, emitters) = scene.named_spectra();
            anyhow::ensure!(!emitters.is_empty(), "render.spectral.auto: the scene has no emitter or light to choose a bin count for");
            let candidates: Vec<usize> = SUPPORTED_LENGTHS.iter().copied().filter(|&n| n >= 3).collect();
            let choice = choose_bins(&reflectances, &emitters, observer, (a.lo_nm, a.hi_nm), a.bounces, a.delta_e, &candidates)?;
            tracing::info!("render.spectral.auto: {}", choice.summary());
            (Representation::Bins(BoxBins::new(a.lo_nm, a.hi_nm, choice.bins)?), Some(choice))
        }
    })
}

/// The camera in metres.
pub fn build_camera(p: &RenderParams) -> anyhow::Result<Camera> {
    let [w, h] = p.render.resolution;
    p.view.camera(p.metres_per_unit, w, h)
}

fn transform_matrix(t: &Option<TransformSpec>, metres: f64) -> DMat4 {
    let mut mat = DMat4::IDENTITY;
    if let Some(t) = t {
        if let Some(s) = t.scale {
            mat = DMat4::from_scale(DVec3::splat(s)) * mat;
        }
        if let Some(r) = &t.rotate {
            mat = DMat4::from_axis_angle(DVec3::from(r.axis).normalize(), r.degrees.to_radians()) * mat;
        }
        if let Some(tr) = t.translate {
            mat = DMat4::from_translation(DVec3::from(tr)) * mat;
        }
    }
    DMat4::from_scale(DVec3::splat(metres)) * mat
}

/// A built scene and what building it left out.
pub struct BuiltScene {
    /// The scene: one object per `scene.objects` entry, IDs in their order.
    pub scene: Scene,
    /// Degenerate mesh triangles dropped, per object that had any.
    pub degenerate_triangles: BTreeMap<String, usize>,
}

/// Builds the scene in metres, reading each mesh and IES file from `path_of(file)` (`file` as written in the
/// manifest).
pub fn build_scene(p: &RenderParams, path_of: &dyn Fn(&str) -> PathBuf) -> anyhow::Result<Scene> {
    Ok(build(p, path_of)?.scene)
}

/// [`build_scene`] with the count of degenerate mesh triangles it dropped.
pub fn build(p: &RenderParams, path_of: &dyn Fn(&str) -> PathBuf) -> anyhow::Result<BuiltScene> {
    let mut degenerate_triangles = BTreeMap::new();
    let mut b = SceneBuilder::default();
    let mut material_ids = BTreeMap::new();
    for (name, m) in &p.materials {
        material_ids.insert(name.as_str(), b.material(name, m.clone())?);
    }
    let mut meshes: BTreeMap<&str, Vec<crate::render::mesh::MeshObject>> = BTreeMap::new();
    for o in &p.objects {
        let mat = transform_matrix(&o.transform, p.metres_per_unit);
        let tri = |v: [[f64; 3]; 3]| Shape::Triangle(Triangle::new(v.map(|x| mat.transform_point3(DVec3::from(x)))));
        let shapes: Vec<Shape> = match &o.shape {
            ShapeSpec::Triangle { vertices } => vec![tri(*vertices)],
            ShapeSpec::Quad { vertices: [a, b2, c, d] } => vec![tri([*a, *b2, *c]), tri([*a, *c, *d])],
            ShapeSpec::Sphere { center, radius } => {
                let s = o.transform.as_ref().and_then(|t| t.scale).unwrap_or(1.0);
                vec![Shape::Sphere(Sphere { center: mat.transform_point3(DVec3::from(*center)), radius: radius * s * p.metres_per_unit })]
            }
            ShapeSpec::Mesh { file, objects } => {
                if !meshes.contains_key(file.as_str()) {
                    meshes.insert(file, load_obj(&path_of(file))?);
                }
                let all = &meshes[file.as_str()];
                if let Some(wanted) = objects
                    && let Some(missing) = wanted.iter().find(|w| !all.iter().any(|m| &m.name == *w))
                {
                    let have: Vec<&str> = all.iter().map(|m| m.name.as_str()).collect();
                    anyhow::bail!("{}: {file} has no object {missing:?} (it has: {})", o.name, have.join(", "));
                }
                let used: Vec<_> = all.iter().filter(|m| objects.as_ref().is_none_or(|w| w.contains(&m.name))).collect();
                let dropped: usize = used.iter().map(|m| m.dropped).sum();
                if dropped > 0 {
                    degenerate_triangles.insert(o.name.clone(), dropped);
                }
                anyhow::ensure!(
                    used.iter().any(|m| !m.triangles.is_empty()) || dropped == 0,
                    "{}: every one of its {dropped} triangles in {file} is degenerate (zero area or non-finite coordinates); check the mesh's export",
                    o.name
                );
                used.iter().flat_map(|m| m.triangles.iter().map(|t| tri(t.p.map(|v| v.to_array())))).collect()
            }
        };
        anyhow::ensure!(!shapes.is_empty(), "{}: the shape has no triangles", o.name);
        let emitter = match &o.emission {
            None => None,
            Some(e) => {
                let area: f64 = shapes.iter().map(Shape::area).sum();
                let sides = if e.two_sided { 2 } else { 1 };
                let factor = match e.quantity {
                    Quantity::Radiance => radiance_factor(EmitterStrength::Radiance, area, sides),
                    Quantity::Exitance => radiance_factor(EmitterStrength::Exitance, area, sides),
                    Quantity::Power => radiance_factor(EmitterStrength::Power, area, sides),
                    Quantity::LuminousPower => {
                        let y = emissive_xyz(&e.spectrum, p.render.observer).y;
                        anyhow::ensure!(y > 0.0, "{}: the emission spectrum has no luminance, so a luminous power cannot scale it", o.name);
                        1.0 / (y * std::f64::consts::PI * area * sides as f64)
                    }
                };
                Some(Emitter { radiance: e.spectrum.scaled(e.scale * factor), two_sided: e.two_sided })
            }
        };
        b.object(&o.name);
        for (i, s) in shapes.into_iter().enumerate() {
            b.shape(&format!("{} (triangle {})", o.name, i + 1), s, material_ids[o.material.as_str()], emitter.as_ref())?;
        }
    }
    let metres = |v: [f64; 3]| DVec3::from(v) * p.metres_per_unit;
    for l in &p.point_lights {
        b.point_light(&l.name, metres(l.position), l.intensity.clone())?;
    }
    for l in &p.lights {
        match l {
            LightParams::Point(l) => b.point_light(&l.name, metres(l.position), l.intensity.clone())?,
            LightParams::Spot(l) => {
                let spot = SpotLight::new(metres(l.position), DVec3::from(l.aim), l.cone_deg, l.falloff_start_deg, l.intensity.clone()).map_err(|e| anyhow::anyhow!("{}: {e}", l.name))?;
                b.spot_light(&l.name, spot)?
            }
            LightParams::Ies(l) => {
                let file = Lm63::read(&path_of(&l.file))?;
                let mounting = Mounting { position: metres(l.position), aim: DVec3::from(l.aim), rotate_deg: l.rotate_deg, up: DVec3::from(l.up) };
                let ies = IesLight::new(&file, &mounting, &l.lamp, l.scale).map_err(|e| anyhow::anyhow!("{}: {e}", l.name))?;
                b.ies_light(&l.name, ies)?
            }
        }
    }
    Ok(BuiltScene { scene: b.build(), degenerate_triangles })
}

impl Stage for RenderStage {
    fn kind(&self) -> &'static str {
        "render"
    }

    fn version(&self) -> u32 {
        VERSION
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).expect("render params serialise")
    }

    fn files(&self) -> Vec<PathBuf> {
        let mut files: Vec<PathBuf> = self.meshes.values().cloned().collect();
        files.sort();
        files.dedup();
        files
    }

    fn run(&self, ctx: &mut StageContext) -> anyhow::Result<()> {
        let p = &self.params;
        let BuiltScene { scene, degenerate_triangles } = build(p, &|file| self.meshes.get(file).cloned().unwrap_or_else(|| PathBuf::from(file)))?;
        let camera = build_camera(p)?;
        let (repr, bin_choice) = representation(&p.render.spectral, &scene, p.render.observer)?;
        let sensitivities = match &p.sensitivities {
            Some(s) => s.clone(),
            None => ctx.input(CAMERA_INPUT)?.read_json::<Sensitivities>("sensitivities.json")?,
        };
        let [w, h] = p.render.resolution;
        let spp = p.render.spp;
        let progress = ctx.progress().clone();
        let transport = Transport { max_depth: p.render.max_depth, rr_depth: p.render.rr_depth, strategy: p.render.strategy };
        let sampling = Sampling { spp, seed: p.render.seed, kind: p.render.sampler };
        let responses = sensor::responses(&sensitivities, p.render.observer);
        let start = Instant::now();
        let (film, counters, adaptive) = match &p.render.target {
            None => {
                progress.set_length(u64::from(w) * u64::from(h) * u64::from(spp), "samples");
                let (film, counters) = render_image(&scene, &camera, repr, responses, sampling, transport, &|pixels| progress.inc(pixels * u64::from(spp)))?;
                (film, counters, None)
            }
            Some(target) => {
                let on_round = |planned| progress.set_length(planned, "samples");
                let (film, counters, a) = render_image_adaptive(&scene, &camera, repr, responses, sampling, transport, target, &on_round, &|n| progress.inc(n))?;
                (film, counters, Some(a))
            }
        };
        let seconds = start.elapsed().as_secs_f64();
        let exposure = p.render.exposure.map_or(1.0, |e| e.factor());
        write_exr_file(&ctx.out_dir().join("render.exr"), w, h, sensor::exr_layers(&film, exposure))?;
        let xyz: Vec<[f64; 3]> = film.mean.iter().map(|m| [m[3], m[4], m[5]]).collect();
        let preview_exposure = auto_exposure(&xyz);
        let report = ctx.report_dir()?;
        write_png_preview(&report.join("render.png"), w, h, &xyz, preview_exposure)?;
        let luminance: Vec<f64> = film.mean.iter().map(|m| m[LUMINANCE]).collect();
        let (svg, scale) = luminance_svg(w, h, &luminance)?;
        let svg_path = report.join("luminance.svg");
        std::fs::write(&svg_path, svg).with_context(|| format!("writing {}", svg_path.display()))?;
        let mean_luminance = luminance.iter().sum::<f64>() / luminance.len() as f64;
        // What each figure shows, for the report's captions (see `crate::stages::report`).
        let number = crate::report::format::number;
        for (name, caption) in [
            (
                "render",
                format!(
                    "The render, {w}×{h} px at {}: its XYZ as sRGB at exposure {} (the mean luminance to mid-grey)",
                    adaptive.as_ref().map_or(format!("{spp} samples per pixel"), |a| format!("{} samples per pixel on average (adaptive, relative error ≤ {})", number(a.spp_mean), a.target.rel_error)),
                    number(preview_exposure)
                ),
            ),
            (
                "luminance",
                format!("Luminance in cd/m², colour on a log scale from 1e{} to 1e{}", scale.lo, scale.hi),
            ),
        ] {
            std::fs::write(report.join(format!("{name}.caption")), caption).with_context(|| format!("writing report/{name}.caption"))?;
        }
        ctx.write_json("objects.json", &ObjectTable::of(&scene))?;
        let dropped: usize = degenerate_triangles.values().sum();
        let health = Health::of(&film, &counters, LUMINANCE);
        ctx.write_json("health.json", &health)?;
        ctx.set_meta("invalid_sample_fraction", health.invalid_fraction);
        ctx.set_meta("firefly_pixel_fraction", health.firefly_fraction);
        ctx.set_meta("largest_sample_ratio", health.largest.first().map_or(0.0, |p| p.ratio_to_image_mean));
        ctx.set_meta("scene_analysis", scene.analysis.summary());
        if let Some(choice) = &bin_choice {
            ctx.set_meta("spectral_bins", choice.bins);
            ctx.set_meta("spectral_choice", choice.summary());
            ctx.write_json("report/spectral_choice.json", &choice.trials)?;
            std::fs::write(report.join("spectral_choice.caption"), format!("Bin counts tried by render.spectral.auto (ΔE00 ≤ {} over products of up to {} reflectances)", choice.tolerance, choice.bounces))?;
        }
        let analysis = scene.analysis.clone();
        ctx.write_json("render.json", &RenderRecord { counters, exposure, preview_exposure, mean_luminance, degenerate_triangles, analysis })?;
        ctx.set_meta("degenerate_triangles_dropped", dropped);
        if !p.charts.is_empty() {
            ctx.write_json("chart.json", &chart_pixels(p, &camera))?;
        }
        if let Some(a) = &adaptive {
            record_adaptive(ctx, a)?;
        }
        ctx.set_meta("seconds", seconds);
        ctx.set_meta("paths", counters.paths);
        ctx.set_meta("rays", counters.rays);
        ctx.set_meta("invalid_samples", counters.invalid);
        ctx.set_meta("material_models", scene.material_models());
        ctx.set_meta("light_models", scene.light_models());
        ctx.set_meta("mean_luminance_cd_m2", mean_luminance);
        ctx.set_meta("paths_per_second", counters.paths as f64 / seconds);
        ctx.set_meta("rays_per_second", counters.rays as f64 / seconds);
        ctx.set_meta("preview_exposure", preview_exposure);
        ctx.set_meta("luminance_scale_cd_m2", format!("1e{} to 1e{} (log)", scale.lo, scale.hi));
        // The image's mean raw camera signal per channel (before exposure): the numbers a
        // calibrated camera must reproduce, up to one overall scale.
        for (c, name) in ["mean_camera_r", "mean_camera_g", "mean_camera_b"].into_iter().enumerate() {
            ctx.set_meta(name, film.mean.iter().map(|m| m[c]).sum::<f64>() / film.mean.len() as f64);
        }
        Ok(())
    }
}

/// What an adaptive render did, into `adaptive.json`, the metadata and the log: the error it
/// achieved, the samples it used, the tiles that fell short and why, and, when the clock
/// stopped it, that the output is not reproducible.
fn record_adaptive(ctx: &mut StageContext, a: &Adaptive) -> anyhow::Result<()> {
    ctx.write_json("adaptive.json", a)?;
    ctx.set_meta("target", a.summary());
    ctx.set_meta("target_stop", serde_json::to_value(a.stop)?);
    ctx.set_meta("target_max_error_bound", a.max_upper);
    ctx.set_meta("target_max_error_estimate", a.max_estimate);
    ctx.set_meta("target_mean_error_estimate", a.mean_estimate);
    ctx.set_meta("target_tiles_short", a.short.len());
    ctx.set_meta("spp_mean", a.spp_mean);
    ctx.set_meta("spp_min", a.spp_min);
    ctx.set_meta("spp_max", a.spp_max);
    ctx.set_meta("reproducible", a.reproducible);
    match a.stop {
        Stop::Met => tracing::info!("render.target: {}", a.summary()),
        Stop::MaxSpp | Stop::MaxSeconds => {
            let tiles: Vec<String> = a.short.iter().map(|s| format!("({}, {}) at {} spp: bound {:.4}", s.tile.x0, s.tile.y0, s.tile.spp, s.tile.upper)).collect();
            tracing::warn!("render.target: {}; short tiles (left, top): {}", a.summary(), tiles.join(", "));
        }
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::spectrum::Outside;
    use crate::spectrum::csv::CsvTable;
    use crate::manifest::render::SpectralSpec;
    use crate::manifest::scene::Units;
    use crate::render::film::Film;
    use crate::render::integrator::{Counters, Strategy};
    use crate::render::sensor::CHANNELS;
    use crate::spectrum::WavelengthSampler;
    use std::path::Path;

    const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data");

    /// The Cornell box as `experiments/cornell_box.yaml` declares it.
    pub(crate) fn cornell(resolution: u32, spp: u32, spectral: SpectralSpec) -> RenderParams {
        let refl = CsvTable::read(&Path::new(DATA).join("cornell_box/reflectance_4nm.csv")).unwrap();
        let lamp = CsvTable::read(&Path::new(DATA).join("cornell_box/light_emission.csv")).unwrap();
        let materials = ["white", "red", "green"].into_iter().map(|m| (m.to_string(), Material::lambertian(refl.reflectance(m).unwrap().spectrum))).collect();
        let mesh = |names: &[&str]| ShapeSpec::Mesh { file: "cornell_box/cornell_box.obj".into(), objects: Some(names.iter().map(|s| s.to_string()).collect()) };
        let object = |name: &str, names: &[&str], material: &str| ObjectParams { name: name.into(), shape: mesh(names), material: material.into(), emission: None, transform: None };
        let mut light = object("light", &["light"], "white");
        light.emission = Some(EmissionParams { spectrum: lamp.spectrum("emission", Outside::Zero).unwrap(), quantity: Quantity::Radiance, scale: 1.0, two_sided: false });
        light.transform = Some(TransformSpec { scale: None, rotate: None, translate: Some([0.0, -0.1, 0.0]) });
        RenderParams {
            metres_per_unit: Units::Millimetres.metres(),
            materials,
            point_lights: Vec::new(),
            charts: Vec::new(),
            lights: Vec::new(),
            objects: vec![
                object("white walls", &["floor", "ceiling", "back_wall"], "white"),
                object("green wall", &["right_wall"], "green"),
                object("red wall", &["left_wall"], "red"),
                light,
                object("blocks", &["short_block", "tall_block"], "white"),
            ],
            view: ViewSpec {
                position: [278.0, 273.0, -800.0],
                look_at: None,
                direction: Some([0.0, 0.0, 1.0]),
                up: [0.0, 1.0, 0.0],
                fov_deg: None,
                focal_length_mm: Some(35.0),
                film_mm: Some(25.0),
                lens: None,
            },
            sensitivities: Some(Sensitivities::read_csv(&Path::new(DATA).join("cameras/rawtoaces_nikon_d810.csv")).unwrap()),
            render: RenderSection {
                resolution: [resolution, resolution],
                spp,
                max_depth: 8,
                rr_depth: 5,
                seed: 0,
                sampler: Default::default(),
                spectral,
                strategy: Strategy::Mis,
                exposure: None,
                observer: crate::spectrum::Observer::Cie1931TwoDegree,
                target: None,
            },
        }
    }

    pub(crate) fn render_params(p: &RenderParams) -> (Film<CHANNELS>, Counters) {
        let scene = build_scene(p, &|f| Path::new(DATA).join(f)).unwrap();
        let camera = build_camera(p).unwrap();
        let t = Transport { max_depth: p.render.max_depth, rr_depth: p.render.rr_depth, strategy: p.render.strategy };
        let s = Sampling { spp: p.render.spp, seed: p.render.seed, kind: p.render.sampler };
        render_image(&scene, &camera, representation(&p.render.spectral, &scene, p.render.observer).unwrap().0, sensor::responses(p.sensitivities.as_ref().unwrap(), p.render.observer), s, t, &|_| {}).unwrap()
    }

    fn bins16() -> SpectralSpec {
        SpectralSpec::Bins { count: 16, lo_nm: 400.0, hi_nm: 700.0 }
    }

    /// `experiments/cornell_box.yaml` plans exactly the scene these tests render (so the
    /// tests cover the experiment), and its stage runs and writes readable outputs.
    #[test]
    fn the_cornell_experiment_plans_and_runs() {
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments"));
        let text = std::fs::read_to_string(dir.join("cornell_box.yaml")).unwrap();
        let mut manifest: crate::manifest::Manifest = serde_saphyr::from_str(&text).unwrap();
        let mut builder = crate::dag::PlanBuilder::default();
        crate::stages::plan(&manifest, &mut crate::manifest::Reads::new(dir.to_path_buf()), "cornell_box", &mut builder).unwrap();
        let stage = &builder.nodes().iter().find(|n| n.stage.kind() == "render").unwrap().stage;
        let planned: RenderParams = serde_json::from_value(stage.params()).unwrap();
        let auto = crate::manifest::render::AutoBins { delta_e: 0.5, lo_nm: 400.0, hi_nm: 700.0, bounces: 3 };
        let mut expected = cornell(256, 256, SpectralSpec::Auto(auto));
        // The YAML's paths are relative to experiments/.
        for o in &mut expected.objects {
            if let ShapeSpec::Mesh { file, .. } = &mut o.shape {
                *file = format!("../data/{file}");
            }
        }
        assert_eq!(planned, expected);

        // The same manifest at a tiny size, run through a stage context.
        let r = manifest.render.as_mut().unwrap();
        r.resolution = [8, 8];
        r.spp = 2;
        let mut builder = crate::dag::PlanBuilder::default();
        crate::stages::plan(&manifest, &mut crate::manifest::Reads::new(dir.to_path_buf()), "cornell_box", &mut builder).unwrap();
        let node = builder.nodes().iter().find(|n| n.stage.kind() == "render").unwrap();
        assert!(node.stage.files().iter().any(|f| f.ends_with("cornell_box.obj")));
        let out = tempfile::tempdir().unwrap();
        let mut ctx = StageContext::new(BTreeMap::new(), out.path().to_path_buf(), crate::progress::Progress::hidden());
        node.stage.run(&mut ctx).unwrap();
        assert_eq!(ctx.meta()["invalid_samples"], 0);
        let exr = exr::prelude::read_all_flat_layers_from_file(out.path().join("render.exr")).unwrap();
        assert_eq!(exr.layer_data.len(), 6);
        let table: ObjectTable = serde_json::from_slice(&std::fs::read(out.path().join("objects.json")).unwrap()).unwrap();
        let names: Vec<&str> = table.objects.iter().map(|o| o.name.as_str()).collect();
        assert_eq!(names, ["white walls", "green wall", "red wall", "light", "blocks"]);
        assert!(table.objects.iter().zip(1..).all(|(o, id)| o.id == id));
        assert!(image::open(out.path().join("report/render.png")).is_ok());
        let svg = std::fs::read_to_string(out.path().join("report/luminance.svg")).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("cd/m²"));
        let record: serde_json::Value = serde_json::from_slice(&std::fs::read(out.path().join("render.json")).unwrap()).unwrap();
        assert!(record["mean_luminance"].as_f64().unwrap() > 0.0);
    }

    /// `spectral: auto` on the Cornell box at ΔE00 0.5: the 16 bins the experiment shipped
    /// with miss it already for the red wall seen once (0.56), and interreflection (products
    /// of up to three reflectances: green × green × green) makes it worse (0.59), as the
    /// independent renderer showed (issue 16); 32 bins meet it. The choice names the worst.
    #[test]
    fn auto_bins_on_the_cornell_box_need_more_than_16() {
        let auto = |bounces| SpectralSpec::Auto(crate::manifest::render::AutoBins { delta_e: 0.5, lo_nm: 400.0, hi_nm: 700.0, bounces });
        let choose = |bounces| {
            let p = cornell(8, 1, auto(bounces));
            let scene = build_scene(&p, &|f| Path::new(DATA).join(f)).unwrap();
            representation(&p.render.spectral, &scene, p.render.observer).unwrap().1.unwrap()
        };
        let (once, thrice) = (choose(1), choose(3));
        let at16 = |c: &BinChoice| c.trials.iter().find(|t| t.bins == 16).map(|t| t.max_delta_e2000).unwrap();
        assert!(once.met && thrice.met && thrice.bins > 16, "once: {}; three bounces: {}", once.summary(), thrice.summary());
        assert!(at16(&once) > 0.5 && at16(&thrice) > at16(&once), "once: {}; three bounces: {}", once.summary(), thrice.summary());
        assert!(thrice.trials.last().unwrap().worst.contains(" × "), "{}", thrice.summary());
    }

    /// The spectral line of `experiments/cornell_box.yaml`, which the tests below replace.
    const SHIPPED_SPECTRAL: &str = "spectral: {auto: {delta_e: 0.5, bounces: 3}}";

    /// What the render planner once refused is refused by the manifest's checks, at the
    /// line it was written on, so planning a checked manifest cannot fail; mesh contents are
    /// read when the stage runs.
    #[test]
    fn bad_scenes_are_refused_by_the_checks_where_written() {
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments"));
        let text = std::fs::read_to_string(dir.join("cornell_box.yaml")).unwrap();
        for (from, to, want, at) in [
            ("      material: green", "      material: greeen", "unknown material `greeen` (did you mean `green`?); add it to `scene.materials`", None),
            ("reflectance: red}", "reflectance: rose}", "unknown spectrum `rose`", None),
            (SHIPPED_SPECTRAL, "spectral: {bins: {count: 0, lo_nm: 400, hi_nm: 700}}", "there must be one bin at least", None),
            (SHIPPED_SPECTRAL, "spectral: {bins: {count: 17, lo_nm: 400, hi_nm: 700}}", "render.spectral.bins.count = 17: the renderer carries", None),
            (SHIPPED_SPECTRAL, "spectral: {auto: {delta_e: -1}}", "delta_e", None),
            ("direction: [0, 0, 1]", "direction: [0, 1, 0]", "`up` is parallel to the view direction", Some("  view:")),
            ("focal_length_mm: 35", "fov_deg: 35", "give `fov_deg`, or `focal_length_mm` with `film_mm`", Some("  view:")),
            ("spp: 256", "spp: 0", "render.spp = 0; it must be 1 or more", None),
            ("max_depth: 8", "max_depth: 0", "render.max_depth = 0; it must be 1 or more", None),
            ("cornell_box.obj, objects: [floor", "cornell_box.ob, objects: [floor", "(did you mean `cornell_box.obj`?", None),
        ] {
            let source = crate::manifest::Source { file: "cornell_box.yaml".into(), text: text.replacen(from, to, 1) };
            let d = crate::manifest::from_source(source, dir.to_path_buf()).unwrap_err().0;
            let line = text.lines().position(|l| l.contains(at.unwrap_or(from))).unwrap() as u64 + 1;
            assert!(d.len() == 1 && d[0].message.contains(want) && d[0].line == line, "{to}: {d:#?}");
        }
        let manifest: crate::manifest::Manifest = serde_saphyr::from_str(&text.replace("objects: [light]", "objects: [lamp]")).unwrap();
        let mut builder = crate::dag::PlanBuilder::default();
        crate::stages::plan(&manifest, &mut crate::manifest::Reads::new(dir.to_path_buf()), "cornell_box", &mut builder).unwrap();
        let node = builder.nodes().iter().find(|n| n.stage.kind() == "render").unwrap();
        let out = tempfile::tempdir().unwrap();
        let mut ctx = StageContext::new(BTreeMap::new(), out.path().to_path_buf(), crate::progress::Progress::hidden());
        let err = format!("{:#}", node.stage.run(&mut ctx).unwrap_err());
        assert!(err.contains("no object \"lamp\""), "{err}");
    }

    /// `scene.point_lights` plans with the intensity resolved and scaled, builds a point
    /// light at the position in metres, and a negative scale is refused where it is written.
    #[test]
    fn point_lights_plan_into_the_scene() {
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments"));
        let text = std::fs::read_to_string(dir.join("cornell_box.yaml")).unwrap();
        let with = |scale: &str| {
            let lights = format!("  point_lights:\n    - {{name: bulb, position: [278, 400, 279], intensity: {{spectrum: lamp, scale: {scale}}}}}\n  view:");
            let source = crate::manifest::Source { file: "cornell_box.yaml".into(), text: text.replacen("  view:", &lights, 1) };
            crate::manifest::from_source(source, dir.to_path_buf()).map(|e| {
                let mut builder = crate::dag::PlanBuilder::default();
                crate::stages::plan_experiment(&e, &mut builder).unwrap();
                let stage = &builder.nodes().iter().find(|n| n.stage.kind() == "render").unwrap().stage;
                serde_json::from_value::<RenderParams>(stage.params()).unwrap()
            })
        };
        let p = with("0.5").unwrap();
        let lamp = CsvTable::read(&Path::new(DATA).join("cornell_box/light_emission.csv")).unwrap().spectrum("emission", Outside::Zero).unwrap();
        assert_eq!(p.point_lights, vec![PointLightParams { name: "bulb".into(), position: [278.0, 400.0, 279.0], intensity: lamp.scaled(0.5) }]);
        let scene = build_scene(&p, &|f| dir.join(f)).unwrap();
        assert_eq!(scene.lights.len(), scene.first_delta + 1);
        let Some(crate::render::lights::Light::Point(bulb)) = scene.lights.last() else { panic!("no point light: {:?}", scene.lights.last()) };
        assert!((bulb.position - DVec3::new(0.278, 0.4, 0.279)).length() < 1e-12);
        assert!(scene.chooser.pmf(scene.first_delta) > 0.0, "the chooser can pick the point light");
        let d = with("-2").unwrap_err().0;
        assert_eq!(d[0].message, "scene.point_lights.0.intensity.scale = -2; it must be 0 or more");
        assert_eq!(d[0].line as usize, text.lines().position(|l| l == "  view:").unwrap() + 2);
        // Without point lights the key is what it was before they existed.
        assert!(!serde_json::to_value(cornell(8, 1, bins16())).unwrap().as_object().unwrap().contains_key("point_lights"));
    }

    /// The extremes of issue 12: with the lamp's emission scaled by 1e30 and 1e-30 every
    /// layer of the EXR, read back as the comparison reads it, is finite, is the scale times
    /// the image at scale 1 to f32 rounding (camera, luminance and their σ, which scale
    /// linearly: the paths are the same, only the emitted radiance differs), and is non-zero
    /// wherever that image is; 1e300 and 1e-300, whose images f32 cannot hold (all +Inf,
    /// all 0), are refused at validate time where they are written.
    #[test]
    fn extreme_emission_scales_write_what_the_film_holds_or_are_refused() {
        let read = |scale: f64| {
            let mut p = cornell(8, 4, bins16());
            p.objects[3].emission.as_mut().unwrap().scale = scale;
            let (film, counters) = render_params(&p);
            assert_eq!(counters.invalid, 0);
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("render.exr");
            crate::render::output::write_exr_file(&path, 8, 8, sensor::exr_layers(&film, 1.0)).unwrap();
            crate::compare::image::Image::read_render_exr(&path).unwrap()
        };
        let base = read(1.0);
        let planes = |e: &crate::compare::image::RenderExr| -> Vec<Vec<f64>> {
            let sigma = |i: &crate::compare::image::Image| i.variance.clone().unwrap().into_iter().map(|v| v.into_iter().map(f64::sqrt).collect::<Vec<_>>());
            e.camera.planes.iter().chain(&e.luminance.planes).cloned().chain(sigma(&e.camera)).chain(sigma(&e.luminance)).collect()
        };
        let base_planes = planes(&base);
        assert!(base_planes.iter().all(|p| p.iter().filter(|v| **v > 0.0).count() > 32), "the test scene lights most pixels");
        for scale in [1e30, 1e-30] {
            for (k, (plane, want)) in planes(&read(scale)).iter().zip(&base_planes).enumerate() {
                for (i, (v, b)) in plane.iter().zip(want).enumerate() {
                    assert!(v.is_finite() && (*b == 0.0 || *v > 0.0), "scale {scale:e}, plane {k}, pixel {i}: {v} (at scale 1: {b})");
                    assert!((v - b * scale).abs() <= 1e-6 * b * scale, "scale {scale:e}, plane {k}, pixel {i}: {v} vs {}", b * scale);
                }
            }
        }
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments"));
        let text = std::fs::read_to_string(dir.join("cornell_box.yaml")).unwrap();
        let written = "quantity: radiance, scale: 1.0";
        assert!(text.contains(written), "cornell_box.yaml no longer writes the lamp's scale as this test expects");
        let line = text.lines().position(|l| l.contains(written)).unwrap() as u64 + 1;
        for scale in ["1e300", "1e-300"] {
            let source = crate::manifest::Source { file: "cornell_box.yaml".into(), text: text.replace(written, &format!("quantity: radiance, scale: {scale}")) };
            let d = crate::manifest::from_source(source, dir.to_path_buf()).unwrap_err().0;
            assert!(d.len() == 1 && d[0].line == line && d[0].message.contains("would not fit the EXR's 32-bit floats"), "{scale}: {d:#?}");
        }
    }

    /// A mesh whose triangles are all degenerate is an error naming the object; one with
    /// some valid triangles renders them and counts the rest.
    #[test]
    fn a_mesh_of_degenerate_triangles_only_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("flat.obj"), "o flat\nv 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 3 2\n").unwrap();
        let mut p = cornell(8, 1, bins16());
        let flat = ObjectParams { name: "flat thing".into(), shape: ShapeSpec::Mesh { file: "flat.obj".into(), objects: None }, material: "white".into(), emission: None, transform: None };
        p.objects.push(flat);
        let mesh = |f: &str| if f == "flat.obj" { dir.path().join(f) } else { Path::new(DATA).join(f) };
        let err = format!("{:#}", build(&p, &mesh).err().unwrap());
        assert!(err.contains("flat thing: every one of its 2 triangles in flat.obj is degenerate"), "{err}");
        std::fs::write(dir.path().join("flat.obj"), "o flat\nv 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n").unwrap();
        let built = build(&p, &mesh).unwrap();
        assert_eq!(built.degenerate_triangles, BTreeMap::from([("flat thing".to_string(), 1)]));
        assert_eq!(built.scene.objects.last().map(String::as_str), Some("flat thing"));
    }

    /// `tests/manifests/chart.yaml`, planned: a D65 lamp and an Ohta chart head-on.
    fn chart_scene() -> RenderParams {
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/manifests"));
        let text = std::fs::read_to_string(dir.join("chart.yaml")).unwrap();
        let e = crate::manifest::from_source(crate::manifest::Source { file: "chart.yaml".into(), text }, dir.to_path_buf()).unwrap();
        let mut builder = crate::dag::PlanBuilder::default();
        crate::stages::plan_experiment(&e, &mut builder).unwrap();
        let stage = &builder.nodes().iter().find(|n| n.stage.kind() == "render").unwrap().stage;
        serde_json::from_value(stage.params()).unwrap()
    }

    /// A chart plans into one object per part, named as the ID layer and the comparison
    /// name them, each with its own material; the lamp's quad stays as written.
    #[test]
    fn a_chart_plans_into_25_named_objects() {
        let p = chart_scene();
        let names: Vec<&str> = p.objects.iter().map(|o| o.name.as_str()).collect();
        let mut want = vec!["lamp".to_string()];
        want.extend((1..=24).map(|i| format!("chart.patch_{i:02}")));
        want.push("chart.board".into());
        assert_eq!(names, want);
        assert!(p.objects[1..].iter().all(|o| o.material == o.name && matches!(o.shape, ShapeSpec::Quad { .. })));
        assert_eq!(p.charts, ["chart"]);
        // A scene without charts keeps its key.
        assert!(!serde_json::to_value(cornell(8, 1, bins16())).unwrap().as_object().unwrap().contains_key("charts"));
    }

    /// Rendered head-on, the pixel at each patch's projected centre has that patch's colour
    /// (the camera RGB ratios of lamp × reflectance: every path there carries that spectrum, so
    /// they agree to rounding), and each projected corner and edge midpoint lies on the
    /// visible edge: 0.3 px inside it the ray hits the patch, 0.3 px outside the board.
    #[test]
    fn projected_patches_have_their_colour_and_edges() {
        let p = chart_scene();
        let (film, counters) = render_params(&p);
        assert_eq!(counters.invalid, 0);
        let camera = build_camera(&p).unwrap();
        let pixels = chart_pixels(&p, &camera);
        assert_eq!(pixels["chart"].len(), 25);
        let bins = BoxBins::new(400.0, 700.0, 16).unwrap();
        let responses = sensor::responses(p.sensitivities.as_ref().unwrap(), p.render.observer);
        let weights = bins.weights([&responses[0], &responses[1], &responses[2]]);
        let lamp = bins.averages(p.objects[0].emission.as_ref().map(|e| &e.spectrum).unwrap());
        let scene = build_scene(&p, &|f| PathBuf::from(f)).unwrap();
        // Shapes are added object by object, two triangles per quad.
        let seen = |x: f64, y: f64| {
            let ray = camera.ray(x as u32, y as u32, [x.fract(), y.fract()], [0.5, 0.5]);
            scene.bvh.intersect(&ray).map(|h| p.objects[h.shape as usize / 2].name.as_str())
        };
        let w = p.render.resolution[0] as usize;
        for i in 1..=24 {
            let name = format!("chart.patch_{i:02}");
            let part = &pixels["chart"][&name];
            let Material::Lambertian { reflectance } = &p.materials[&name] else { panic!("{name} is not Lambertian") };
            let carried: Vec<f64> = bins.averages(reflectance).iter().zip(&lamp).map(|(r, l)| r * l).collect();
            let want = crate::spectrum::bins::combine(&carried, &weights);
            let got = film.mean[part.centre[1] as usize * w + part.centre[0] as usize];
            for c in [0, 2] {
                let (g, e) = (got[c] / got[1], want[c] / want[1]);
                assert!((g / e - 1.0).abs() < 1e-6, "{name} channel {c}: {g} vs {e}");
            }
            let [cx, cy] = part.centre;
            for k in 0..4 {
                let (a, b) = (part.corners[k], part.corners[(k + 1) % 4]);
                for [x, y] in [a, [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0]] {
                    let (dx, dy) = (x - cx, y - cy);
                    let len = dx.hypot(dy);
                    assert_eq!(seen(x - 0.3 * dx / len, y - 0.3 * dy / len), Some(name.as_str()), "inside {name} near ({x}, {y})");
                    assert_eq!(seen(x + 0.3 * dx / len, y + 0.3 * dy / len), Some("chart.board"), "outside {name} near ({x}, {y})");
                }
            }
        }
        // Upright and head-on: dark skin top left, black bottom right.
        let (first, last) = (&pixels["chart"]["chart.patch_01"], &pixels["chart"]["chart.patch_24"]);
        assert!(first.centre[0] < last.centre[0] && first.centre[1] < last.centre[1]);
    }

    /// Which object each pixel's centre sees (index into `cornell().objects`), by the
    /// scene's object IDs.
    fn object_masks(p: &RenderParams) -> Vec<Option<usize>> {
        let scene = build_scene(p, &|f| Path::new(DATA).join(f)).unwrap();
        let camera = build_camera(p).unwrap();
        let [w, h] = p.render.resolution;
        (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| (scene.object_id(scene.bvh.intersect(&camera.ray(x, y, [0.5, 0.5], [0.5, 0.5])).map(|hit| hit.shape)) as usize).checked_sub(1))
            .collect()
    }

    /// Low spp renders without NaN/Inf, and every wall's mean luminance agrees with a
    /// higher-spp render within 5 combined standard errors; for bins and hero.
    #[test]
    fn cornell_low_spp_matches_high_spp_per_wall() {
        for spectral in [bins16(), SpectralSpec::Hero(WavelengthSampler::Visible)] {
            let low = cornell(24, 8, spectral.clone());
            let high = cornell(24, 64, spectral.clone());
            let (fl, cl) = render_params(&low);
            let (fh, ch) = render_params(&high);
            assert_eq!((cl.invalid, ch.invalid), (0, 0));
            assert!(fl.mean.iter().flatten().all(|v| v.is_finite()));
            let masks = object_masks(&low);
            for (obj, name) in ["white walls", "green wall", "red wall", "light", "blocks"].iter().enumerate() {
                let px: Vec<usize> = (0..masks.len()).filter(|&i| masks[i] == Some(obj)).collect();
                assert!(px.len() >= 4, "{name} covers {} pixels", px.len());
                let n = px.len() as f64;
                let stat = |f: &Film<CHANNELS>| (px.iter().map(|&i| f.mean[i][LUMINANCE]).sum::<f64>() / n, px.iter().map(|&i| f.sigma[i][LUMINANCE].powi(2)).sum::<f64>().sqrt() / n);
                let ((ml, sl), (mh, sh)) = (stat(&fl), stat(&fh));
                assert!((ml - mh).abs() < 5.0 * (sl * sl + sh * sh).sqrt(), "{spectral:?} {name}: {ml} ± {sl} vs {mh} ± {sh}");
                assert!(ml > 0.0);
            }
        }
    }

    /// The Cornell experiment with a `render.target` runs adaptively through the stage and
    /// records it: `adaptive.json`, the metadata, and the samples-per-pixel map in the EXR.
    #[test]
    fn a_target_renders_adaptively_and_is_recorded() {
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments"));
        let text = std::fs::read_to_string(dir.join("cornell_box.yaml")).unwrap();
        let mut manifest: crate::manifest::Manifest = serde_saphyr::from_str(&text).unwrap();
        let r = manifest.render.as_mut().unwrap();
        (r.resolution, r.spp) = ([24, 20], 4);
        r.spectral = SpectralSpec::Bins { count: 4, lo_nm: 400.0, hi_nm: 700.0 };
        r.target = Some(crate::render::adaptive::AccuracyTarget { rel_error: 0.2, confidence: 0.95, max_spp: 64, max_seconds: None });
        let mut builder = crate::dag::PlanBuilder::default();
        crate::stages::plan(&manifest, &mut crate::manifest::Reads::new(dir.to_path_buf()), "cornell_box", &mut builder).unwrap();
        let node = builder.nodes().iter().find(|n| n.stage.kind() == "render").unwrap();
        let out = tempfile::tempdir().unwrap();
        let mut ctx = StageContext::new(BTreeMap::new(), out.path().to_path_buf(), crate::progress::Progress::hidden());
        node.stage.run(&mut ctx).unwrap();
        let a: serde_json::Value = serde_json::from_slice(&std::fs::read(out.path().join("adaptive.json")).unwrap()).unwrap();
        let meta = ctx.meta();
        assert_eq!(meta["reproducible"], true);
        assert_eq!(a["stop"], meta["target_stop"]);
        assert!(a["tiles"].as_array().unwrap().len() == 4 && a["rounds"].as_u64().unwrap() >= 1, "{a}");
        assert!(meta["target"].as_str().unwrap().starts_with("relative error ≤ 0.2 at confidence 0.95"), "{meta:?}");
        let exr = exr::prelude::read_all_flat_layers_from_file(out.path().join("render.exr")).unwrap();
        let samples = exr.layer_data.iter().find(|l| l.attributes.layer_name.as_ref().is_some_and(|n| n == "samples")).unwrap();
        let spp: Vec<f32> = samples.channel_data.list[0].sample_data.values_as_f32().collect();
        let (lo, hi) = spp.iter().fold((f32::MAX, 0f32), |(lo, hi), &n| (lo.min(n), hi.max(n)));
        assert_eq!((f64::from(lo), f64::from(hi)), (meta["spp_min"].as_f64().unwrap(), meta["spp_max"].as_f64().unwrap()));
        assert!(lo >= 4.0 && hi <= 64.0);
    }

    /// 1 thread and 2 threads write identical EXR bytes.
    #[test]
    fn one_and_two_threads_give_identical_exr_bytes() {
        let p = cornell(20, 4, SpectralSpec::Hero(WavelengthSampler::Visible));
        let bytes = |threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let (film, _) = pool.install(|| render_params(&p));
            let mut out = std::io::Cursor::new(Vec::new());
            crate::render::output::write_exr(&mut out, 20, 20, sensor::exr_layers(&film, 1.0)).unwrap();
            out.into_inner()
        };
        assert_eq!(bytes(1), bytes(2));
    }

    /// Red wall reflects red: the camera's R/G ratio there beats the white walls'.
    #[test]
    fn the_red_wall_is_red_in_camera_rgb() {
        let p = cornell(16, 8, bins16());
        let (film, _) = render_params(&p);
        let masks = object_masks(&p);
        let ratio = |obj| {
            let px: Vec<usize> = (0..masks.len()).filter(|&i| masks[i] == Some(obj)).collect();
            let r: f64 = px.iter().map(|&i| film.mean[i][0]).sum();
            let g: f64 = px.iter().map(|&i| film.mean[i][1]).sum();
            r / g
        };
        assert!(ratio(2) > 2.0 * ratio(0), "red {} white {}", ratio(2), ratio(0));
        assert!(ratio(1) < 0.7 * ratio(0), "green {} white {}", ratio(1), ratio(0));
    }
}
