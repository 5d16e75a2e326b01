//! The scene photograph (`photograph.scene`, `manifest::scene_photo`): the manifest's scene
//! as written, with the truth set, rendered through the `photograph:` section's true camera
//! at the photograph's own spp and seed (a `render` stage, role [`RENDER_ROLE`], planned by
//! [`super::render::stage`]), then turned into the file a camera would write by the
//! `photograph_scene` stage (role [`ROLE`]): exposure by the white level, Poisson–Gaussian
//! sensor noise and clipping (`calibrate::synth::noisy`), the tone curve, and quantisation
//! to the format's codes (physics notes §1.6, as for the chart photographs).
//!
//! Outputs: the photograph `scene.png` (or `.tiff`, `.exr`: [`file_name`]) and `truth.json`
//! (`{"parameters": {"scene.materials.ball.phong.exponent": 180}, "camera": "<file stem>",
//! "exposure": t}`), the values the report and the fit compare their results with. The
//! compare stage reads the photograph file only.

use std::collections::BTreeMap;

use anyhow::Context as _;
use rand::SeedableRng as _;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use super::{Planner, error_at, located};
use crate::calibrate::photo::{Format, Photo};
use crate::calibrate::synth::{Sensor, noisy};
use crate::compare::image::Image;
use crate::manifest::render::RenderSection;
use crate::manifest::scene_photo::photographed;
use crate::spectrum::Sensitivities;
use crate::stage::{Stage, StageContext};

/// The role (and label suffix) of the photograph's render.
pub const RENDER_ROLE: &str = "photograph_render";
/// The role (and label suffix) of the stage that writes the photograph.
pub const ROLE: &str = "photograph_scene";
/// The role under which this stage reads its render.
const RENDER: &str = "render";

/// The photograph's file name in the stage's outputs.
pub fn file_name(format: Format) -> String {
    format!("scene.{}", format.extension())
}

/// Everything the photograph depends on besides its render.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScenePhotoParams {
    /// The truth: dotted path → value, as `truth.json` records it.
    pub truth: BTreeMap<String, serde_json::Value>,
    /// The true camera's file stem.
    pub camera: String,
    /// The `white_quantile` of the pixels' largest channel becomes this fraction of clipping.
    pub white_level: f64,
    /// Which quantile the white level fixes.
    pub white_quantile: f64,
    /// Noise and tone curve.
    pub sensor: Sensor,
    /// The file format.
    pub format: Format,
}

/// What `truth.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// The values set in the scene for the photograph.
    pub parameters: BTreeMap<String, serde_json::Value>,
    /// The true camera's file stem.
    pub camera: String,
    /// The factor from the render's camera raw to the sensor signal (1 = clipping).
    pub exposure: f64,
}

/// The stage that turns the render into the photograph.
pub struct ScenePhoto {
    /// Its parameters.
    pub params: ScenePhotoParams,
}

/// The exposure t at which the `quantile` of the pixels' largest channel of `camera` is
/// `level` of clipping.
pub fn exposure_for(camera: &Image, quantile: f64, level: f64) -> anyhow::Result<f64> {
    let mut top: Vec<f64> = (0..camera.pixels()).map(|i| camera.planes.iter().map(|p| p[i]).fold(0.0, f64::max)).collect();
    anyhow::ensure!(!top.is_empty(), "the render has no pixels");
    top.sort_by(f64::total_cmp);
    let k = ((quantile * top.len() as f64).ceil() as usize).clamp(1, top.len()) - 1;
    anyhow::ensure!(
        top[k] > 0.0,
        "the render is black at its {quantile} quantile: the photograph has no exposure to set; light the scene or raise `white_quantile`"
    );
    Ok(level / top[k])
}

/// The photograph of the camera-raw image `camera` at exposure `t`: each value x becomes
/// f(clamp(t·x + n, 0, 1)) with n ~ N(0, shot² t·x + read²), pixels in order, R, G, B.
pub fn photograph(camera: &Image, t: f64, sensor: &Sensor, bits: u32) -> Photo {
    let mut rng = Pcg64::seed_from_u64(sensor.seed);
    let mut photo = Photo::new(camera.width as usize, camera.height as usize, bits);
    for (i, px) in photo.pixels.iter_mut().enumerate() {
        *px = std::array::from_fn(|c| sensor.response.from_linear(noisy(sensor, t * camera.planes[c][i], &mut rng)) as f32);
    }
    photo
}

/// Bits per channel of `format`'s files.
fn bits(format: Format) -> u32 {
    match format {
        Format::Png8 => 8,
        Format::Png16 | Format::Tiff16 => 16,
        Format::Exr => 32,
    }
}

impl Stage for ScenePhoto {
    fn kind(&self) -> &'static str {
        "photograph_scene"
    }

    fn version(&self) -> u32 {
        1
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).expect("scene photograph parameters serialise")
    }

    fn run(&self, ctx: &mut StageContext) -> anyhow::Result<()> {
        let p = &self.params;
        let camera = Image::read_render_exr(ctx.input(RENDER)?.file("render.exr")?)?.camera;
        let t = exposure_for(&camera, p.white_quantile, p.white_level)?;
        let photo = photograph(&camera, t, &p.sensor, bits(p.format));
        let clipped = photo.pixels.iter().filter(|px| px.iter().any(|&v| v >= p.sensor.response.from_linear(1.0) as f32)).count();
        photo.write(&ctx.out_dir().join(file_name(p.format)), p.format)?;
        ctx.set_meta("clipped_pixels", clipped);
        ctx.write_json("truth.json", &Truth { parameters: p.truth.clone(), camera: p.camera.clone(), exposure: t })
    }
}

/// Plans the photograph's render and the photograph when the manifest has
/// `photograph.scene`: from the manifest as written (`Planner::written`), so every sweep
/// variant plans the same two stages, which the plan keeps once.
pub fn plan(p: &mut Planner) -> anyhow::Result<()> {
    let written = p.written;
    let Some(section) = &written.photograph else { return Ok(()) };
    let Some(s) = &section.scene else { return Ok(()) };
    let manifest = photographed(written, &s.truth).map_err(|(at, message)| error_at(at, message))?;
    let (Some(scene), Some(render)) = (&manifest.scene, &manifest.render) else { anyhow::bail!("`photograph.scene` needs a `scene:` and a `render:` section") };
    let camera_path = p.resolve(&section.camera.value);
    let camera = Sensitivities::read_csv(&camera_path).map_err(located(&section.camera, "photograph: camera"))?;
    let render = RenderSection { spp: s.spp, seed: s.seed, ..render.clone() };
    let stage = super::render::stage(p, scene, &render, Some(camera)).context("the scene photograph's render")?;
    let render_node = p.add(RENDER_ROLE, Box::new(stage), vec![]);
    let response = s.response.as_ref().unwrap_or(&section.response).curve();
    let params = ScenePhotoParams {
        truth: s.truth.iter().map(|(path, v)| (path.clone(), v.value.clone())).collect(),
        camera: camera_path.file_stem().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
        white_level: s.white_level,
        white_quantile: s.white_quantile,
        sensor: Sensor { shot_noise: section.noise.shot, read_noise: section.noise.read, response, seed: u64::from(s.seed) },
        format: s.format,
    };
    p.add(ROLE, Box::new(ScenePhoto { params }), vec![(RENDER, render_node)]);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::response::ResponseCurve;

    /// A 4 × 4 camera image: pixel i has value i/15 in R, half that in G and B.
    fn ramp() -> Image {
        let r: Vec<f64> = (0..16).map(|i| f64::from(i) / 15.0).collect();
        let half: Vec<f64> = r.iter().map(|v| v / 2.0).collect();
        Image::new(4, 4, vec![("R", r), ("G", half.clone()), ("B", half)]).unwrap()
    }

    /// The white level puts the quantile's pixel at that fraction of clipping; without
    /// noise and with a linear curve the photograph is t·x, clipped at 1.
    #[test]
    fn the_white_level_sets_the_exposure_and_brighter_pixels_clip() {
        let image = ramp();
        // The 0.75 quantile of 16 values is the 12th: 11/15.
        let t = exposure_for(&image, 0.75, 0.9).unwrap();
        assert!((t * 11.0 / 15.0 - 0.9).abs() < 1e-12, "{t}");
        let sensor = Sensor { shot_noise: 0.0, read_noise: 0.0, response: ResponseCurve::Linear { black: 0.0, saturation: 1.0 }, seed: 1 };
        let photo = photograph(&image, t, &sensor, 8);
        for (i, px) in photo.pixels.iter().enumerate() {
            let want = [15.0, 30.0, 30.0].map(|d| (t * i as f64 / d).min(1.0));
            assert!(px.iter().zip(want).all(|(v, w)| (f64::from(*v) - w).abs() < 1e-6), "pixel {i}: {px:?} vs {want:?}");
        }
        assert!(photo.pixels[15][0] == 1.0 && photo.pixels[12][0] < 1.0);
        let black = Image::new(1, 1, vec![("R", vec![0.0]), ("G", vec![0.0]), ("B", vec![0.0])]).unwrap();
        assert!(format!("{:#}", exposure_for(&black, 0.99, 0.9).unwrap_err()).contains("the render is black"));
    }

    /// The noise is the sensor's and its seed's: the same seed gives the same photograph,
    /// another seed another; written as png8 it reads back as an 8-bit RGB PNG.
    #[test]
    fn the_photograph_is_seeded_and_written_as_8_bit_png() {
        let image = ramp();
        let sensor = |seed| Sensor { shot_noise: 0.01, read_noise: 0.002, response: ResponseCurve::Srgb, seed };
        let (a, b, c) = (photograph(&image, 1.0, &sensor(1), 8), photograph(&image, 1.0, &sensor(1), 8), photograph(&image, 1.0, &sensor(2), 8));
        assert_eq!(a, b);
        assert_ne!(a, c);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(file_name(Format::Png8));
        a.write(&path, Format::Png8).unwrap();
        assert_eq!(image::open(&path).unwrap().color(), image::ColorType::Rgb8);
    }
}
