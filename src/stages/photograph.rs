//! The `photograph` stage: synthetic photographs of the chart through a known camera, one
//! per lamp and bracket stop, written as ordinary image files with `photos.json` listing
//! what a photographer would know (file, lamp name, relative exposure, chart corners) and
//! nothing of the camera.

use anyhow::Context as _;
use serde::{Deserialize, Serialize};

use super::{Planner, located};
use crate::calibrate::photo::Format;
use crate::calibrate::synth::{self, Layout, Sensor};
use crate::spectrum::{Sensitivities, Spectrum};
use crate::stage::{Stage, StageContext};

/// Everything the photographs depend on, resolved at plan time.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PhotographParams {
    /// The true camera.
    pub camera: Sensitivities,
    /// `(name, spectrum)` of each lamp.
    pub lamps: Vec<(String, Spectrum)>,
    /// The chart's reflectances.
    pub reflectances: Vec<Spectrum>,
    /// Brightest patch value at 0 EV, fraction of clipping.
    pub white_level: f64,
    /// Exposure offsets (stops).
    pub bracket_ev: Vec<f64>,
    /// Noise and response.
    pub sensor: Sensor,
    /// File format.
    pub format: Format,
    /// Image size and chart corners.
    pub layout: Layout,
    /// The light's fall across the chart ([`synth::photograph_lit`]); absent from the key
    /// when even.
    #[serde(default, skip_serializing_if = "is_even")]
    pub illumination_gradient: f64,
}

fn is_even(gradient: &f64) -> bool {
    *gradient == 0.0
}

/// One photograph as the calibration sees it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhotoRecord {
    /// Output file name.
    pub file: String,
    /// The lamp's name.
    pub lamp: String,
    /// Relative exposure.
    pub exposure: f64,
    /// The patch grid's corners (pixels).
    pub corners: [[f64; 2]; 4],
}

/// The stage.
pub struct Photograph {
    /// Its parameters.
    pub params: PhotographParams,
}

/// The default placement: the patch grid over most of the image, slightly in perspective.
pub fn default_corners(width: usize, height: usize) -> [[f64; 2]; 4] {
    let (w, h) = (width as f64, height as f64);
    [[0.08 * w, 0.10 * h], [0.93 * w, 0.07 * h], [0.92 * w, 0.92 * h], [0.07 * w, 0.90 * h]]
}

impl Stage for Photograph {
    fn kind(&self) -> &'static str {
        "photograph"
    }

    fn version(&self) -> u32 {
        1
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).expect("photograph parameters serialise")
    }

    fn run(&self, ctx: &mut StageContext) -> anyhow::Result<()> {
        let p = &self.params;
        let mut records = Vec::new();
        for (name, lamp) in &p.lamps {
            let t0 = synth::exposure_for(&p.camera, lamp, &p.reflectances, p.white_level).with_context(|| format!("lamp {name}"))?;
            for &ev in &p.bracket_ev {
                let t = t0 * 2f64.powf(ev);
                let sensor = Sensor { seed: p.sensor.seed.wrapping_add(records.len() as u64), ..p.sensor.clone() };
                let photo = synth::photograph_lit(&p.camera, lamp, &p.reflectances, t, &p.layout, &sensor, p.illumination_gradient)?;
                let file = format!("photo_{name}_{ev:+}ev.{}", p.format.extension());
                photo.write(&ctx.out_dir().join(&file), p.format)?;
                records.push(PhotoRecord { file, lamp: name.clone(), exposure: t, corners: p.layout.corners });
            }
        }
        ctx.set_meta("photos", records.len());
        ctx.write_json("photos.json", &records)
    }
}

/// Plans the stage if the manifest has a `photograph:` section (whose values its checks
/// bounded: `manifest::calibrate`).
pub fn plan(p: &mut Planner) -> anyhow::Result<()> {
    let Some(s) = &p.manifest.photograph else { return Ok(()) };
    let camera_path = p.resolve(&s.camera.value);
    let camera = crate::spectrum::Sensitivities::read_csv(&camera_path).map_err(located(&s.camera, "photograph: camera"))?;
    let mut lamps = Vec::new();
    for name in &s.lamps {
        let spectrum = p.spectrum(&name.value).map_err(located(name, "photograph: lamp"))?;
        lamps.push((name.value.clone(), spectrum));
    }
    let [width, height] = s.size;
    let params = PhotographParams {
        camera,
        lamps,
        reflectances: s.chart.reflectances(p.reads()).map_err(anyhow::Error::msg)?,
        white_level: s.white_level,
        bracket_ev: s.bracket_ev.clone(),
        sensor: Sensor { shot_noise: s.noise.shot, read_noise: s.noise.read, response: s.response.curve(), seed: s.seed },
        format: s.format,
        layout: Layout { width, height, corners: default_corners(width, height) },
        illumination_gradient: s.illumination_gradient,
    };
    p.add("photograph", Box::new(Photograph { params }), vec![]);
    Ok(())
}
