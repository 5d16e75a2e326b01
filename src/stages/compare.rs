//! The `compare` stage: the render compared with a photograph (the `compare:` section,
//! `manifest::compare`), one per render stage, so a sweep gets one per point and its
//! metrics become columns of the sweep table (`compare.REGION.METRIC`).
//!
//! The photo is read and made linear (`compare::photo`: a known inverse response, or the
//! `calibrate` input's from its `fit.json`), optionally registered to the render by phase
//! correlation (`compare::register`), scaled by the exposure (known, or fitted by least
//! squares over a region) and compared over the whole image and every named region
//! (`compare::evaluate`; object regions from the render's object layer,
//! `compare::objects`). The noise verdict takes each camera channel's variance from the
//! render's `sigma` layer; a render EXR used as the photo is compared in luminance as well.
//! With `photo: photograph` the photo is the scene photograph stage's file, its `photo`
//! input, of which the stage reads that file only.
//!
//! Outputs: `comparison.json` (every metric per region with its unit and ε or window, the
//! exposure, the shift, the edge pixels each object region left out, the z summaries and
//! whether the difference is beyond Monte Carlo noise) and under `report/` the library's
//! figures (`compare::figures`), a side-by-side crop of each named region and
//! `comparison.html`, the metrics table with units.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context as _;
use serde::{Deserialize, Serialize};

use super::{Planner, located};
use crate::calibrate::chart::{NEUTRALS, PATCHES};
use crate::calibrate::colour_matrix::ColourMatrix;
use crate::calibrate::response::ResponseCurve;
use crate::compare::colour::CameraToXyz;
use crate::compare::display::{Display, IDENTITY};
use crate::compare::evaluate::{Comparison, Settings, beyond_noise, evaluate, unit, window};
use crate::compare::evaluate::RegionMetrics;
use crate::compare::exposure::{Exposure, ExposureSpec};
use crate::compare::figures;
use crate::compare::image::Image;
use crate::compare::noise::{EXPECTED_BEYOND, NoiseFloor, Z_THRESHOLD};
use crate::compare::objects::ObjectMap;
use crate::compare::pair::Pair;
use crate::compare::photo::{self, Response};
use crate::compare::pixelwise::channel_means;
use crate::compare::region::Region;
use crate::compare::register::{self, Shift};
use crate::manifest::calibrate::PhotoSource;
use crate::manifest::compare::{ExposureChoice, METRICS, PHOTOGRAPH, PhotoResponse, Shape, WHOLE, region};
use crate::spectrum::{Sensitivities, Spectrum};
use crate::stage::{Stage, StageContext};

/// How the photo is made linear, resolved at plan time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Linearise {
    /// An EXR as stored, an integer file as sRGB.
    Default,
    /// One known curve for every channel.
    Given(ResponseCurve),
    /// The `calibrate` input's inverse responses.
    Calibrate,
}

/// Everything the comparison depends on besides its inputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareParams {
    /// The photo as the manifest names it (its content is one of the stage's files).
    pub photo: String,
    /// How it is made linear.
    pub linearise: Linearise,
    /// The region the exposure is fitted over, or the known factor.
    pub exposure: ExposureParam,
    /// Whether a sub-pixel shift is estimated and applied.
    pub register: bool,
    /// The named regions, in order (the whole image comes first, always).
    pub regions: Vec<(String, Shape)>,
    /// The metrics kept ([`METRICS`] names).
    pub metrics: Vec<String>,
    /// The chart whose patches get a ΔE00 each, when `delta_e2000` is kept and the
    /// manifest has a calibration and a chart.
    pub colour: Option<ColourParams>,
}

/// What ΔE00 through the calibration's camera-to-XYZ matrix needs besides the calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ColourParams {
    /// The scene's chart object (its patches are `NAME.patch_01` … `NAME.patch_24`).
    pub chart: String,
    /// The lamp the matrix is fitted under: its name and spectrum.
    pub lamp: (String, Spectrum),
    /// The calibration chart's reflectances, which the matrix is fitted on.
    pub reflectances: Vec<Spectrum>,
}

/// Each patch's ΔE00 and their summary, in `comparison.json`.
#[derive(Serialize)]
struct ChartColour<'a> {
    /// The chart object.
    object: &'a str,
    /// The lamp of the matrix.
    lamp: &'a str,
    /// The matrix and its own error on the calibration chart.
    matrix: &'a ColourMatrix,
    /// The white point the patches' L*a*b* are taken against (from the photo's white patch).
    white: [f64; 3],
    /// Per patch, in chart order.
    patches: Vec<PatchColour<'a>>,
    /// Mean ΔE00 over the patches.
    mean: f64,
    /// The largest.
    max: f64,
    /// The mean of the patches' noise floors: the mean ΔE00 a perfect model would show.
    noise_floor_mean: Option<f64>,
}

/// The exposure, resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExposureParam {
    /// Fitted over the named region.
    FitOver(String),
    /// Known.
    Scale(f64),
}

/// Where the stage finds the photo.
#[derive(Debug, Clone, PartialEq)]
pub enum PhotoFile {
    /// A file on disk.
    Path(PathBuf),
    /// The output of this name of the `photo` input (the scene photograph of
    /// `super::scene_photo`, for `photo: photograph`).
    Input(String),
}

/// The stage.
pub struct CompareStage {
    /// Its parameters.
    pub params: CompareParams,
    /// Where the photo is.
    pub photo: PhotoFile,
}

/// What `comparison.json` holds.
#[derive(Serialize)]
struct Record<'a> {
    photo: &'a str,
    /// The photo's shift relative to the render, when registration ran.
    shift: Option<Shift>,
    /// Pixels the shift moved outside the photo (unusable, in no region).
    shifted_out: usize,
    exposure: Exposure,
    /// Per object region, its pixels of partial coverage that were left out.
    edge_pixels: BTreeMap<String, usize>,
    /// Camera R, G, B.
    camera: Comparison,
    /// Luminance Y, when the photo is a render EXR.
    luminance: Option<Comparison>,
    /// The chart's patches' ΔE00, when computed.
    chart: Option<ChartColour<'a>>,
    /// Whether any noise floor or z summary says the difference is beyond the render's
    /// noise; `null` when nothing has a variance to tell.
    beyond_noise: Option<bool>,
    /// Each metric's unit and ε or window.
    definitions: BTreeMap<String, Definition>,
}

#[derive(Serialize)]
struct Definition {
    unit: &'static str,
    window: &'static str,
}

/// One chart patch's colour difference.
#[derive(Serialize)]
struct PatchColour<'a> {
    /// The patch (`chart.patch_13`).
    patch: &'a str,
    /// ΔE00 of its means, render against photo.
    delta_e2000: f64,
    /// What a perfect model's render would show, from the render's noise.
    noise: Option<NoiseFloor>,
}

/// Names of the patch regions of chart `object`, in chart order.
fn patch_names(object: &str) -> Vec<String> {
    (1..=PATCHES).map(|k| format!("{object}.patch_{k:02}")).collect()
}

/// The `render` input's role; `calibrate` for the calibration's.
const RENDER: &str = "render";
const CALIBRATE: &str = "calibrate";
/// The scene photograph's role, for `photo: photograph`.
const PHOTO: &str = "photo";

/// The part of the calibration's `fit.json` the comparison reads.
#[derive(Deserialize)]
struct Fit {
    calibration: FitCalibration,
}

#[derive(Deserialize)]
struct FitCalibration {
    response: [ResponseCurve; 3],
}

/// Whether metric `name` (`mean_ratio_R`, `ssim`, …) is among `kept` (`mean_ratio` keeps
/// every channel's).
fn kept(name: &str, kept: &[String]) -> bool {
    kept.iter().any(|k| name == k || (k == "mean_ratio" && name.starts_with("mean_ratio")))
}

/// `comparison` with only the `metrics` kept, and the notes about the others left out.
fn only(mut comparison: Comparison, metrics: &[String]) -> Comparison {
    for r in &mut comparison.regions {
        r.metrics.retain(|m| kept(&m.name, metrics));
        r.notes.retain(|n| n.split_once(':').is_none_or(|(name, _)| !METRICS.contains(&name) || kept(name, metrics)));
    }
    comparison
}

impl CompareStage {
    /// The photo's linear images through the parameters' response.
    fn read_photo(&self, ctx: &StageContext) -> anyhow::Result<photo::LinearPhoto> {
        let response = match &self.params.linearise {
            Linearise::Default => Response::Default,
            Linearise::Given(curve) => Response::Curves([curve.clone(), curve.clone(), curve.clone()]),
            Linearise::Calibrate => Response::Curves(ctx.input(CALIBRATE)?.read_json::<Fit>("fit.json")?.calibration.response),
        };
        match &self.photo {
            PhotoFile::Path(path) => photo::read(path, &response),
            PhotoFile::Input(name) => photo::read(ctx.input(PHOTO)?.file(name)?, &response),
        }
    }

    /// The whole image, then each named region, then the chart's patches when ΔE00 is
    /// computed; the edge pixels of the named object regions.
    fn regions(&self, ctx: &StageContext, width: u32, height: u32) -> anyhow::Result<(Vec<Region>, BTreeMap<String, usize>)> {
        let mut regions = vec![Region::full(WHOLE, width, height)?];
        let mut edges = BTreeMap::new();
        let mut objects: Option<ObjectMap> = None;
        let mut object_region = |name: &str, object: &str| -> anyhow::Result<_> {
            if objects.is_none() {
                let input = ctx.input(RENDER)?;
                objects = Some(ObjectMap::read(input.file("render.exr")?, input.file("objects.json")?)?);
            }
            objects.as_ref().expect("just read").region(name, object)
        };
        for (name, shape) in &self.params.regions {
            let r = match shape {
                Shape::Object(object) => {
                    let o = object_region(name, object)?;
                    edges.insert(name.clone(), o.edge_pixels);
                    o.region
                }
                _ => region(name, shape, width, height)?,
            };
            regions.push(r);
        }
        for patch in self.params.colour.iter().flat_map(|c| patch_names(&c.chart)) {
            regions.push(object_region(&patch, &patch).context("the chart's patches are the regions of its ΔE00")?.region);
        }
        Ok((regions, edges))
    }

    /// Camera RGB → XYZ: the calibration's matrix under the lamp, with the white from the
    /// photo's white patch (`patch`, its region).
    fn colour_space(&self, ctx: &StageContext, c: &ColourParams, pair: &Pair, patch: &Region) -> anyhow::Result<(ColourMatrix, CameraToXyz)> {
        let camera: Sensitivities = ctx.input(CALIBRATE)?.read_json("sensitivities.json")?;
        let fit = ColourMatrix::fit(&camera, &c.lamp.1, &c.reflectances).with_context(|| format!("the calibrated camera under lamp {:?}", c.lamp.0))?;
        let mean = channel_means(&pair.reference, &pair.mask(patch)?);
        let white = fit.white_for([mean[0], mean[1], mean[2]]);
        anyhow::ensure!(white.y > 0.0 && white.y.is_finite(), "the photo's white patch {} is black (mean camera RGB {mean:?}): no white for ΔE00", patch.name);
        let space = CameraToXyz { matrix: fit.matrix, white };
        Ok((fit, space))
    }
}

/// `image` moved by `shift`, if any.
fn shifted(image: Image, shift: Option<&Shift>) -> Image {
    match shift {
        Some(s) => s.apply(&image),
        None => image,
    }
}

impl Stage for CompareStage {
    fn kind(&self) -> &'static str {
        "compare"
    }

    fn version(&self) -> u32 {
        // 2: ΔE00 per chart patch through the calibration's camera-to-XYZ matrix.
        2
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).expect("compare parameters serialise")
    }

    fn files(&self) -> Vec<PathBuf> {
        match &self.photo {
            PhotoFile::Path(path) => vec![path.clone()],
            PhotoFile::Input(_) => Vec::new(),
        }
    }

    fn run(&self, ctx: &mut StageContext) -> anyhow::Result<()> {
        let p = &self.params;
        let render = Image::read_render_exr(ctx.input(RENDER)?.file("render.exr")?)?;
        let photo = self.read_photo(ctx)?;
        let context = || format!("comparing the render with the photo {}", p.photo);
        let shift = if p.register { Some(register::estimate(&render.camera, &photo.camera).with_context(context)?) } else { None };
        let camera_photo = shifted(photo.camera, shift.as_ref());
        let shifted_out = (0..camera_photo.pixels()).filter(|&i| camera_photo.planes[0][i].is_nan()).count();
        let (regions, edge_pixels) = self.regions(ctx, render.camera.width, render.camera.height)?;
        let spec = match &p.exposure {
            ExposureParam::Scale(s) => ExposureSpec::Known(*s),
            ExposureParam::FitOver(_) => ExposureSpec::Fitted,
        };
        let fit_region = match &p.exposure {
            ExposureParam::FitOver(name) => regions.iter().find(|r| r.name == *name).with_context(|| format!("no region {name:?} to fit the exposure over"))?,
            ExposureParam::Scale(_) => &regions[0],
        };
        let camera_pair = Pair::new(render.camera, camera_photo, spec, fit_region).with_context(context)?;
        let luminance_pair = match photo.luminance {
            Some(y) => Some(
                Pair::new(render.luminance, shifted(y, shift.as_ref()), ExposureSpec::Known(camera_pair.exposure.scale), fit_region).with_context(context)?,
            ),
            None => None,
        };
        let whole = camera_pair.mask(&regions[0])?;
        let display = Display::for_reference(&camera_pair.reference, &whole, IDENTITY)?;
        let named = regions.len() - p.colour.as_ref().map_or(0, |_| PATCHES);
        let colour = match &p.colour {
            Some(c) => Some(self.colour_space(ctx, c, &camera_pair, &regions[named + NEUTRALS[0]])?),
            None => None,
        };
        let settings = Settings { display, colour: colour.as_ref().map(|(_, space)| *space) };
        let mut camera = only(evaluate(&camera_pair, &regions, &settings).with_context(context)?, &p.metrics);
        let patches: Vec<RegionMetrics> = camera.regions.split_off(named);
        let regions = &regions[..named];
        let luminance = match &luminance_pair {
            Some(pair) => {
                let display = Display::for_reference(&pair.reference, &whole, IDENTITY)?;
                Some(only(evaluate(pair, regions, &Settings { display, colour: None }).with_context(context)?, &p.metrics))
            }
            None => None,
        };
        let verdict = beyond_noise(std::iter::once(&camera).chain(luminance.as_ref()));
        let report = ctx.report_dir()?;
        figures::write_all(&report, &camera_pair, luminance_pair.as_ref(), &whole)?;
        for r in &regions[1..] {
            let b = r.bounds();
            let file = format!("crop_{}.png", file_name(&r.name));
            figures::side_by_side_png(&report.join(file), &display, &camera_pair.render.crop(b), &camera_pair.reference.crop(b))?;
        }
        let chart = match (&p.colour, &colour) {
            (Some(c), Some((fit, space))) => Some(chart_colour(c, fit, space, &patches)?),
            _ => None,
        };
        let mut html = table(&camera, luminance.as_ref(), shift.as_ref(), &edge_pixels, verdict);
        if let Some(chart) = &chart {
            html.push_str(&chart_table(chart));
        }
        std::fs::write(report.join("comparison.html"), html).context("writing report/comparison.html")?;
        for (c, scope) in [(Some(&camera), ""), (luminance.as_ref(), "luminance.")] {
            for r in c.iter().flat_map(|c| &c.regions) {
                for m in &r.metrics {
                    ctx.set_meta(&format!("{scope}{}.{}", r.region, m.name), m.value);
                }
            }
        }
        ctx.set_meta("exposure", camera.exposure.scale);
        if let Some(s) = &shift {
            ctx.set_meta("shift_x_px", s.dx);
            ctx.set_meta("shift_y_px", s.dy);
        }
        if let Some(v) = verdict {
            ctx.set_meta("beyond_noise", v);
        }
        if let Some(chart) = &chart {
            ctx.set_meta("chart.delta_e2000_mean", chart.mean);
            ctx.set_meta("chart.delta_e2000_max", chart.max);
        }
        let names = camera.regions.iter().chain(luminance.iter().flat_map(|l| &l.regions)).flat_map(|r| r.metrics.iter().map(|m| m.name.clone()));
        let definitions = names.map(|n| (n.clone(), Definition { unit: unit(&n), window: window(&n) })).collect();
        let exposure = camera.exposure;
        ctx.write_json(
            "comparison.json",
            &Record { photo: &p.photo, shift, shifted_out, exposure, edge_pixels, camera, luminance, chart, beyond_noise: verdict, definitions },
        )
    }
}

/// The chart's ΔE00 summary from its patches' comparisons (each has `delta_e2000`, or the
/// note of why not, which fails the summary: a chart with a black patch is not a chart).
fn chart_colour<'a>(c: &'a ColourParams, fit: &'a ColourMatrix, space: &CameraToXyz, patches: &'a [RegionMetrics]) -> anyhow::Result<ChartColour<'a>> {
    let values: Vec<PatchColour> = patches
        .iter()
        .map(|r| {
            let m = r.metrics.iter().find(|m| m.name == "delta_e2000").with_context(|| format!("patch {}: no ΔE00 ({})", r.region, r.notes.join("; ")))?;
            Ok(PatchColour { patch: &r.region, delta_e2000: m.value, noise: m.noise })
        })
        .collect::<anyhow::Result<_>>()?;
    let mean = values.iter().map(|m| m.delta_e2000).sum::<f64>() / values.len() as f64;
    let max = values.iter().map(|m| m.delta_e2000).fold(0.0, f64::max);
    let floors: Option<Vec<f64>> = values.iter().map(|m| m.noise.map(|n| n.mean)).collect();
    let noise_floor_mean = floors.map(|f| f.iter().sum::<f64>() / f.len() as f64);
    Ok(ChartColour { object: &c.chart, lamp: &c.lamp.0, matrix: fit, white: space.white.to_array(), patches: values, mean, max, noise_floor_mean })
}

/// The chart's ΔE00 laid out as the chart is (six columns, four rows), with the summary.
fn chart_table(c: &ChartColour) -> String {
    let mut h = format!(
        "<h4>ColorChecker, CIEDE2000 per patch</h4>\n<p>Through the calibration's camera-to-XYZ matrix under lamp {}: mean {:.2}, largest {:.2}{}. The matrix's own error on the calibration chart: mean {:.2}, largest {:.2}.</p>\n<table>\n",
        escape(c.lamp),
        c.mean,
        c.max,
        c.noise_floor_mean.map_or_else(String::new, |n| format!(" (a perfect model would show {n:.2} from the render's noise)")),
        c.matrix.chart_delta_e_mean,
        c.matrix.chart_delta_e_max
    );
    for row in c.patches.chunks(6) {
        h.push_str("<tr>");
        for p in row {
            let number = p.patch.rsplit('_').next().unwrap_or(p.patch);
            let _ = write!(h, "<td title=\"{}\">{number}: <b>{:.2}</b></td>", escape(p.patch), p.delta_e2000);
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
    h
}

/// A region's name as a file name: letters, digits, `-` and `.` kept, the rest `_`.
fn file_name(region: &str) -> String {
    region.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '.' { c } else { '_' }).collect()
}

/// Escapes `&`, `<` and `>` for HTML text.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// The metrics table: a row per region and metric, with value, unit, noise floor and ε.
fn table(camera: &Comparison, luminance: Option<&Comparison>, shift: Option<&Shift>, edges: &BTreeMap<String, usize>, verdict: Option<bool>) -> String {
    let mut h = String::from("<h3>Comparison with the photograph</h3>\n<p>");
    let e = &camera.exposure;
    let how = if e.fitted { format!("fitted by least squares over {} pixels", e.pixels) } else { "given".to_string() };
    let _ = write!(h, "Exposure: photo × {:.4e} ({how}). ", e.scale);
    if let Some(s) = shift {
        let _ = write!(
            h,
            "Registration: the photo is shifted by ({:+.2}, {:+.2}) px relative to the render (correlation {:.3} after the shift). ",
            s.dx, s.dy, s.correlation
        );
    }
    if camera.unusable.count > 0 {
        let _ = write!(h, "{} photo pixels unusable (NaN, or shifted out of the photo), left out. ", camera.unusable.count);
    }
    for (name, n) in edges {
        let _ = write!(h, "Region {}: {n} edge pixels (partly covered) left out. ", escape(name));
    }
    let _ = writeln!(
        h,
        "Verdict: {}.</p>",
        match verdict {
            Some(true) => "the difference is <b>beyond</b> the render's Monte Carlo noise",
            Some(false) => "the difference is within the render's Monte Carlo noise",
            None => "none (no variance to judge noise by)",
        }
    );
    h.push_str(
        "<table>\n<tr><th>channels</th><th>region</th><th>pixels</th><th>metric</th><th>value</th><th>unit</th><th>noise floor</th><th>ε or window</th></tr>\n",
    );
    for (channels, c) in [("camera RGB", Some(camera)), ("luminance Y", luminance)] {
        for r in c.iter().flat_map(|c| &c.regions) {
            for m in &r.metrics {
                let noise = m.noise.map_or_else(String::new, |n| format!("{:.3e} ± {:.1e}{}", n.mean, n.std_dev, if n.beyond { " (beyond)" } else { "" }));
                let _ = writeln!(
                    h,
                    "<tr><td>{channels}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.4e}</td><td>{}</td><td>{noise}</td><td>{}</td></tr>",
                    escape(&r.region),
                    r.pixels,
                    m.name,
                    m.value,
                    unit(&m.name),
                    escape(window(&m.name))
                );
            }
            if let Some(z) = &r.z {
                for s in &z.channels {
                    let _ = writeln!(
                        h,
                        "<tr><td>{channels}</td><td>{}</td><td>{}</td><td>|z| &gt; {Z_THRESHOLD}, {}</td><td>{:.2} %</td><td>% of pixels</td><td>{:.2} % (noise alone)</td><td>z = (render − photo) / σ</td></tr>",
                        escape(&r.region),
                        s.pixels,
                        s.channel,
                        100.0 * s.beyond_threshold,
                        100.0 * EXPECTED_BEYOND
                    );
                }
            }
        }
    }
    h.push_str("</table>\n");
    for (channels, c) in [("camera RGB", Some(camera)), ("luminance Y", luminance)] {
        for r in c.iter().flat_map(|c| &c.regions) {
            for note in &r.notes {
                let _ = writeln!(h, "<p>{channels}, {}: {}</p>", escape(&r.region), escape(note));
            }
        }
    }
    h
}

/// Plans a compare stage when the manifest has a `compare:` section, after the render (and
/// the calibration, for `response: calibrate`). The section's checks ensured the photo, the
/// regions and the render exist.
pub fn plan(p: &mut Planner) -> anyhow::Result<()> {
    let manifest = p.manifest;
    let Some(c) = &manifest.compare else { return Ok(()) };
    let render = *p.planned.get(RENDER).context("`compare:` needs a `render:` section")?;
    let mut deps = vec![(RENDER, render)];
    let linearise = match &c.response {
        None => Linearise::Default,
        Some(PhotoResponse::Given(r)) => Linearise::Given(r.curve()),
        Some(PhotoResponse::Calibrate) => {
            deps.push((CALIBRATE, *p.planned.get(CALIBRATE).context("`response: calibrate` needs a `calibrate:` section")?));
            Linearise::Calibrate
        }
    };
    let exposure = match &c.exposure {
        ExposureChoice::Fit => ExposureParam::FitOver(WHOLE.to_string()),
        ExposureChoice::FitOver(name) => ExposureParam::FitOver(name.value.clone()),
        ExposureChoice::Scale(s) => ExposureParam::Scale(*s),
    };
    let regions = c.regions.iter().filter_map(|r| Some((r.name()?.to_string(), r.shape()?))).collect();
    let metrics: Vec<String> = match &c.metrics {
        Some(list) => list.iter().map(|m| m.value.clone()).collect(),
        None => METRICS.iter().map(|m| m.to_string()).collect(),
    };
    let colour = colour_params(p, &metrics)?;
    if colour.is_some() && !deps.iter().any(|(role, _)| *role == CALIBRATE) {
        deps.push((CALIBRATE, p.planned[CALIBRATE]));
    }
    let photo = match (c.photo.value.as_str(), &manifest.photograph) {
        (PHOTOGRAPH, Some(photograph)) => {
            let format = photograph.scene.as_ref().context("`photo: photograph` needs a `photograph.scene` sub-section")?.format;
            deps.push((PHOTO, *p.planned.get(super::scene_photo::ROLE).context("`photo: photograph` needs the scene photograph planned")?));
            PhotoFile::Input(super::scene_photo::file_name(format))
        }
        _ => PhotoFile::Path(p.resolve(&c.photo.value)),
    };
    let params = CompareParams { photo: c.photo.value.clone(), linearise, exposure, register: c.register, regions, metrics, colour };
    p.add("compare", Box::new(CompareStage { params, photo }), deps);
    Ok(())
}

/// The chart, lamp and calibration chart of ΔE00, when `delta_e2000` is kept, the scene has
/// a chart object and the manifest a planned calibration; else `None` (the metric's note
/// then says why it is missing). The lamp is `compare.lamp`, or the calibration's first.
fn colour_params(p: &mut Planner, metrics: &[String]) -> anyhow::Result<Option<ColourParams>> {
    let manifest = p.manifest;
    let (Some(c), Some(scene), Some(cal)) = (&manifest.compare, &manifest.scene, &manifest.calibrate) else {
        return Ok(None);
    };
    let chart = scene.objects.iter().enumerate().find(|(_, o)| o.chart.is_some()).map(|(i, o)| o.name.clone().unwrap_or_else(|| format!("object {}", i + 1)));
    let Some(chart) = chart.filter(|_| kept("delta_e2000", metrics) && p.planned.contains_key(CALIBRATE)) else {
        return Ok(None);
    };
    let lamp = match (&c.lamp, &cal.photos, &manifest.photograph) {
        (Some(l), _, _) => l,
        (None, PhotoSource::Files(files), _) => &files.first().context("the calibration has no photographs")?.lamp,
        (None, PhotoSource::Photograph, Some(ph)) => ph.lamps.first().context("the photograph section has no lamps")?,
        (None, PhotoSource::Photograph, None) => anyhow::bail!("`photos: photograph` needs a `photograph:` section"),
    };
    let spectrum = p.spectrum(&lamp.value).map_err(located(lamp, "compare: lamp"))?;
    let reflectances = cal.chart.reflectances(p.reads()).map_err(anyhow::Error::msg)?;
    Ok(Some(ColourParams { chart, lamp: (lamp.value.clone(), spectrum), reflectances }))
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::render::output::{ExrLayer, write_exr_file};
    use crate::stage::Artifact;

    const W: u32 = 32;
    const H: u32 = 24;

    /// A smooth scene of two blobs on a ramp, moved by (dx, dy), in camera R, G, B.
    fn scene(x: f64, y: f64, dx: f64, dy: f64) -> [f64; 3] {
        let (x, y) = (x - dx, y - dy);
        let blob = |cx: f64, cy: f64, s: f64| (-((x - cx).powi(2) + (y - cy).powi(2)) / (2.0 * s * s)).exp();
        let v = 0.2 + 0.01 * x + blob(10.0, 9.0, 2.5) + 0.6 * blob(21.0, 14.0, 3.5);
        [v, 0.8 * v, 0.5 * v]
    }

    fn layer(name: &str, channels: Vec<(&str, Vec<f32>)>) -> ExrLayer {
        ExrLayer { name: name.into(), channels: channels.into_iter().map(|(n, v)| (n.to_string(), v)).collect() }
    }

    /// Writes `path`: the camera layer of `scene` moved by (dx, dy) × `scale`, as a render
    /// EXR (luminance and the σ of every channel) or as a plain RGB EXR.
    fn write(path: &Path, (dx, dy): (f64, f64), scale: f64, render: bool) {
        let px: Vec<[f64; 3]> = (0..W * H).map(|i| scene((i % W) as f64, (i / W) as f64, dx, dy).map(|v| v * scale)).collect();
        let plane = |c: usize| px.iter().map(|p| p[c] as f32).collect::<Vec<f32>>();
        let rgb = vec![("R", plane(0)), ("G", plane(1)), ("B", plane(2))];
        let layers = if render {
            let sigma = vec![1e-2f32; (W * H) as usize];
            let ids: Vec<f32> = (0..W * H).map(|i| if i % W >= 16 { 2.0 } else { 1.0 }).collect();
            let coverage: Vec<f32> = (0..W * H).map(|i| if i % W == 16 { 0.5 } else { 1.0 }).collect();
            vec![
                layer("camera", rgb),
                layer("luminance", vec![("Y", plane(1))]),
                layer("sigma", vec![("R", sigma.clone()), ("G", sigma.clone()), ("B", sigma.clone()), ("Y", sigma)]),
                layer("object", vec![("id", ids), ("coverage", coverage)]),
            ]
        } else {
            vec![layer("rgb", rgb)]
        };
        write_exr_file(path, W, H, layers).unwrap();
    }

    /// Runs a compare stage of `params` on the photo `photo` against the render in `dir`:
    /// its output directory and metadata.
    fn execute(dir: &Path, params: CompareParams, photo: &Path) -> anyhow::Result<(tempfile::TempDir, serde_json::Map<String, serde_json::Value>)> {
        let stage = CompareStage { params, photo: PhotoFile::Path(photo.to_path_buf()) };
        let objects = dir.join("objects.json");
        std::fs::write(&objects, r#"{"objects": [{"id": 1, "name": "floor"}, {"id": 2, "name": "ball"}]}"#)?;
        let files = BTreeMap::from([("render.exr".to_string(), dir.join("render.exr")), ("objects.json".to_string(), objects)]);
        let out = tempfile::tempdir()?;
        let inputs = BTreeMap::from([(RENDER.to_string(), Artifact { files, meta: Default::default() })]);
        let mut ctx = StageContext::new(inputs, out.path().to_path_buf(), crate::progress::Progress::hidden());
        stage.run(&mut ctx)?;
        Ok((out, ctx.meta().clone()))
    }

    /// Parameters with every metric, no regions and no registration.
    fn base(exposure: ExposureParam) -> CompareParams {
        CompareParams {
            photo: "photo.exr".into(),
            linearise: Linearise::Default,
            exposure,
            register: false,
            regions: Vec::new(),
            metrics: METRICS.iter().map(|m| m.to_string()).collect(),
            colour: None,
        }
    }

    /// [`execute`] with every metric; its comparison.json, having checked the figures.
    fn run(
        dir: &Path,
        photo: &Path,
        exposure: ExposureParam,
        register: bool,
        regions: Vec<(String, Shape)>,
    ) -> (serde_json::Value, serde_json::Map<String, serde_json::Value>) {
        let (out, meta) = execute(dir, CompareParams { register, regions, ..base(exposure) }, photo).unwrap();
        for f in ["side_by_side.png", "relative_difference.svg", "relative_difference_histogram.svg", "z_histogram.svg", "comparison.html"] {
            assert!(out.path().join("report").join(f).is_file(), "{f}");
        }
        (serde_json::from_slice(&std::fs::read(out.path().join("comparison.json")).unwrap()).unwrap(), meta)
    }

    fn metric(json: &serde_json::Value, region: usize, name: &str) -> f64 {
        let r = &json["camera"]["regions"][region];
        r["metrics"].as_array().unwrap().iter().find(|m| m["name"] == name).unwrap_or_else(|| panic!("no {name} in {r}"))["value"].as_f64().unwrap()
    }

    /// The render as its own photo: zero error, exposure 1, within noise.
    #[test]
    fn identical_render_and_photo_give_zero_error_and_exposure_one() {
        let dir = tempfile::tempdir().unwrap();
        write(&dir.path().join("render.exr"), (0.0, 0.0), 1.0, true);
        let (json, meta) = run(dir.path(), &dir.path().join("render.exr"), ExposureParam::FitOver(WHOLE.into()), false, Vec::new());
        assert!((json["exposure"]["scale"].as_f64().unwrap() - 1.0).abs() < 1e-12, "{}", json["exposure"]);
        for m in ["relative_mse", "smape", "rmse", "flip"] {
            assert_eq!(metric(&json, 0, m), 0.0, "{m}");
        }
        assert!((metric(&json, 0, "ssim") - 1.0).abs() < 1e-12);
        assert_eq!(json["beyond_noise"], false);
        assert_eq!(json["camera"]["regions"][0]["z"]["channels"][0]["beyond_threshold"], 0.0);
        assert_eq!(json["definitions"]["rmse"]["unit"], "camera raw, as the render EXR");
        assert_eq!((meta["image.rmse"].as_f64(), meta["exposure"].as_f64()), (Some(0.0), Some(1.0)));
    }

    /// A photo 2.5 times darker is scaled back by 2.5, and then matches; a known factor is
    /// used as given.
    #[test]
    fn a_known_scale_is_recovered() {
        let dir = tempfile::tempdir().unwrap();
        write(&dir.path().join("render.exr"), (0.0, 0.0), 1.0, true);
        write(&dir.path().join("photo.exr"), (0.0, 0.0), 0.4, false);
        let (json, _) = run(dir.path(), &dir.path().join("photo.exr"), ExposureParam::FitOver(WHOLE.into()), false, Vec::new());
        let s = json["exposure"]["scale"].as_f64().unwrap();
        assert!((s - 2.5).abs() < 1e-6 && json["exposure"]["fitted"] == true, "{s}");
        assert!(metric(&json, 0, "relative_mse") < 1e-12);
        let (json, _) = run(dir.path(), &dir.path().join("photo.exr"), ExposureParam::Scale(2.0), false, Vec::new());
        assert_eq!(json["exposure"]["scale"], 2.0);
        assert!((metric(&json, 0, "mean_ratio_G") - 1.25).abs() < 1e-6);
    }

    /// A photo moved by (2.3, −1.4) px: the shift is found to 0.1 px, the photo moved back,
    /// and the pixels it moved out of the photo are counted and left out.
    #[test]
    fn a_known_shift_is_recovered_to_a_tenth_of_a_pixel() {
        let dir = tempfile::tempdir().unwrap();
        write(&dir.path().join("render.exr"), (0.0, 0.0), 1.0, true);
        write(&dir.path().join("photo.exr"), (2.3, -1.4), 1.0, false);
        let (json, meta) = run(dir.path(), &dir.path().join("photo.exr"), ExposureParam::FitOver(WHOLE.into()), true, Vec::new());
        let (dx, dy) = (json["shift"]["dx"].as_f64().unwrap(), json["shift"]["dy"].as_f64().unwrap());
        assert!((dx - 2.3).abs() < 0.1 && (dy + 1.4).abs() < 0.1, "({dx}, {dy})");
        assert_eq!(meta["shift_x_px"].as_f64(), Some(dx));
        // 3 columns and 2 rows fall outside: 3·24 + 2·32 − 6.
        assert_eq!(json["shifted_out"], 130);
        assert_eq!(json["camera"]["regions"][0]["pixels"], 32 * 24 - 130);
        assert!(metric(&json, 0, "relative_mse") < 1e-4, "{}", metric(&json, 0, "relative_mse"));
        let (unregistered, _) = run(dir.path(), &dir.path().join("photo.exr"), ExposureParam::FitOver(WHOLE.into()), false, Vec::new());
        assert!(metric(&unregistered, 0, "relative_mse") > 100.0 * metric(&json, 0, "relative_mse"));
    }

    /// `object: ball` is the right half less its partly covered left column, counted; rect
    /// and polygon regions are theirs; each gets a crop.
    #[test]
    fn an_object_region_selects_the_right_pixels() {
        let dir = tempfile::tempdir().unwrap();
        write(&dir.path().join("render.exr"), (0.0, 0.0), 1.0, true);
        let regions = vec![
            ("ball".to_string(), Shape::Object("ball".into())),
            ("top left".to_string(), Shape::Rect([0, 0, 12, 12])),
            ("triangle".to_string(), Shape::Polygon(vec![[0.0, 0.0], [32.0, 0.0], [0.0, 24.0]])),
        ];
        let (json, meta) = run(dir.path(), &dir.path().join("render.exr"), ExposureParam::FitOver("ball".into()), false, regions);
        let pixels: Vec<u64> = json["camera"]["regions"].as_array().unwrap().iter().map(|r| r["pixels"].as_u64().unwrap()).collect();
        assert_eq!(pixels[..3], [32 * 24, 15 * 24, 144]);
        assert_eq!(json["edge_pixels"]["ball"], 24);
        assert_eq!(json["exposure"]["pixels"], 15 * 24);
        assert!(meta.contains_key("ball.relative_mse") && meta.contains_key("luminance.ball.rmse"));
        let params =
            CompareParams { regions: vec![("b".into(), Shape::Object("bal".into()))], metrics: vec!["rmse".into()], ..base(ExposureParam::Scale(1.0)) };
        let e = format!("{:#}", execute(dir.path(), params, &dir.path().join("render.exr")).unwrap_err());
        assert!(e.contains("no object \"bal\" (did you mean `ball`?) (its objects: floor, ball)"), "{e}");
    }
}
