//! The `compare:` section: the render compared with a photograph, per sweep point (the
//! stage is `crate::stages::compare`; the metrics are `crate::compare`'s).
//!
//! ```yaml
//! compare:
//!   photo: photos/scene.png        # PNG, TIFF, JPEG or EXR, relative to the manifest;
//!                                  # `photograph`: the `photograph.scene` stage's file
//!   response: calibrate            # the calibration's inverse response; or {given: srgb},
//!                                  # {given: linear}, {given: {gamma: {gamma: 2.2}}}, …
//!   exposure: fit                  # least squares over the whole image; {fit_over: ball}; {scale: 0.5}
//!   register: true                 # refine a sub-pixel shift by phase correlation (default false)
//!   regions:                       # besides the whole image, which is always region `image`
//!     - {object: ball}             # the render's pixels fully covered by object `ball`
//!     - {name: left, rect: [0, 0, 64, 128]}               # x0, y0, x1, y1 in pixels, ends excluded
//!     - {name: sign, polygon: [[10, 10], [50, 12], [30, 40]]}   # pixel centres inside
//!   metrics: [relative_mse, smape, rmse, mean_ratio, delta_e2000, ssim, flip]   # default: all
//!   lamp: A                        # the lamp of the camera-to-XYZ matrix (default: the
//!                                  # calibration's first lamp)
//! ```
//!
//! `delta_e2000` goes through the calibration's camera-to-XYZ matrix, fitted under `lamp`
//! on the calibration chart (`crate::calibrate::colour_matrix`), with the white taken from
//! the photo's white patch of the scene's chart: so it needs a `calibrate:` section and a
//! `chart:` object. With both, every patch of the chart gets its ΔE00, and their mean and
//! largest are the metrics `chart.delta_e2000_mean` and `chart.delta_e2000_max`.
//!
//! `photo: photograph` takes the scene photograph of `photograph.scene`
//! (`super::scene_photo`), which has the render's size; it needs that sub-section. Without
//! `response`, an EXR photo is linear as stored and a PNG, TIFF or JPEG is taken as
//! sRGB-encoded; a photomatch render EXR is always taken as it is. The photo's header is
//! read here, so a photo of another size than `render.resolution`, or with an alpha
//! channel, is refused by `validate`; so are regions that leave the image or cover no
//! pixel, repeated region names, an `object` that names no object of `scene.objects` (or
//! a part of one, `chart.patch_13` of an object `chart`), an unknown metric and a
//! `fit_over` that names no region. Whether the render has that object is known only
//! once it ran: a name missing from its `objects.json` fails the stage, naming the objects
//! it has.

use serde::{Deserialize, Serialize};
use serde_saphyr::Spanned;

use super::Manifest;
use super::calibrate::ResponseSpec;
use super::check::CheckCx;
use super::diagnostics::did_you_mean;
use crate::compare::photo;
use crate::compare::region::Region;

/// The name of the region of the whole image.
pub const WHOLE: &str = "image";

/// The `photo` that names the scene photograph instead of a file.
pub const PHOTOGRAPH: &str = "photograph";

/// The metrics a `metrics:` list may name (`mean_ratio` stands for one per channel).
pub const METRICS: &[&str] = &["relative_mse", "smape", "rmse", "mean_ratio", "delta_e2000", "ssim", "flip"];

/// The `compare:` section.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CompareSection {
    /// The photograph (relative to the manifest), or [`PHOTOGRAPH`].
    pub photo: Spanned<String>,
    /// How its code values become linear; see the module doc for the default.
    #[serde(default)]
    pub response: Option<PhotoResponse>,
    /// The factor on the photo.
    #[serde(default = "default_exposure")]
    pub exposure: ExposureChoice,
    /// Refine a sub-pixel shift of the photo by phase correlation.
    #[serde(default)]
    pub register: bool,
    /// Regions besides the whole image.
    #[serde(default)]
    pub regions: Vec<RegionSpec>,
    /// The metrics reported; all when absent.
    #[serde(default)]
    pub metrics: Option<Vec<Spanned<String>>>,
    /// The lamp (a name in `spectra:`) under which the camera-to-XYZ matrix of ΔE00 is
    /// fitted; the calibration's first lamp when absent.
    #[serde(default)]
    pub lamp: Option<Spanned<String>>,
}

fn default_exposure() -> ExposureChoice {
    ExposureChoice::Fit
}

/// How the photo is made linear.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum PhotoResponse {
    /// The inverse response the `calibrate:` stage fitted (its `fit.json`).
    Calibrate,
    /// A known curve.
    Given(ResponseSpec),
}

/// The exposure: the factor on the photo's linear values.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ExposureChoice {
    /// One least-squares factor over the whole image.
    Fit,
    /// One least-squares factor over the named region.
    FitOver(Spanned<String>),
    /// A known factor.
    Scale(f64),
}

/// A region: exactly one of `rect`, `polygon` and `object`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    /// Its name in the report; an object's region is named after the object by default.
    #[serde(default)]
    pub name: Option<Spanned<String>>,
    /// `[x0, y0, x1, y1]`: x ∈ [x0, x1), y ∈ [y0, y1).
    #[serde(default)]
    pub rect: Option<Spanned<[u32; 4]>>,
    /// Vertices `[x, y]` in pixel coordinates (x right, y down).
    #[serde(default)]
    pub polygon: Option<Spanned<Vec<[f64; 2]>>>,
    /// An object of the scene, by name.
    #[serde(default)]
    pub object: Option<Spanned<String>>,
}

/// A region's shape, as the stage takes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// A rectangle.
    Rect([u32; 4]),
    /// A polygon.
    Polygon(Vec<[f64; 2]>),
    /// An object's fully covered pixels.
    Object(String),
}

impl RegionSpec {
    /// Its name (the object's when none is given), if it has one.
    pub fn name(&self) -> Option<&str> {
        self.name.as_ref().map(|n| n.value.as_str()).or(self.object.as_ref().map(|o| o.value.as_str()))
    }

    /// Its shape, when exactly one is given.
    pub fn shape(&self) -> Option<Shape> {
        match (&self.rect, &self.polygon, &self.object) {
            (Some(r), None, None) => Some(Shape::Rect(r.value)),
            (None, Some(p), None) => Some(Shape::Polygon(p.value.clone())),
            (None, None, Some(o)) => Some(Shape::Object(o.value.clone())),
            _ => None,
        }
    }
}

impl CompareSection {
    /// Records every problem of the section; `manifest` gives the render's resolution, the
    /// scene's objects and whether there is a calibration.
    pub fn check_with(&self, manifest: &Manifest, cx: &mut CheckCx) {
        let resolution = manifest.render.as_ref().map(|r| r.resolution);
        if manifest.render.is_none() && !cx.left_out("render") {
            cx.error_path("compare", "`compare:` needs a `render:` section: it compares the render with the photo");
        }
        if self.response == Some(PhotoResponse::Calibrate) && manifest.calibrate.is_none() && !cx.left_out("calibrate") {
            cx.error_path("compare.response", "`response: calibrate` needs a `calibrate:` section in this manifest, whose inverse response linearises the photo");
        }
        if self.photo.value != PHOTOGRAPH {
            self.check_photo(resolution, cx);
        } else if manifest.photograph.as_ref().is_none_or(|p| p.scene.is_none()) && !cx.left_out("photograph") {
            cx.error(&self.photo, "`photo: photograph` takes the scene photograph: it needs a `photograph:` section with a `scene:` sub-section (or give the photo's file)");
        }
        if let Some(lamp) = &self.lamp {
            cx.spectrum_ref(lamp);
        }
        let objects: Vec<String> =
            manifest.scene.iter().flat_map(|s| s.objects.iter().enumerate().map(|(i, o)| o.name.clone().unwrap_or_else(|| format!("object {}", i + 1)))).collect();
        let mut names = vec![WHOLE.to_string()];
        for (i, r) in self.regions.iter().enumerate() {
            let path = format!("compare.regions.{i}");
            let Some(shape) = r.shape() else {
                cx.error_path(&path, "a region needs exactly one of `rect`, `polygon` and `object`");
                continue;
            };
            let Some(name) = r.name() else {
                cx.error_path(&path, "a `rect` or `polygon` region needs a `name` for the report");
                continue;
            };
            if names.iter().any(|n| n == name) {
                let at = r.name.as_ref().map_or_else(|| cx.place(&path), |n| n.referenced);
                let why = if name == WHOLE { "is the whole image's" } else { "is taken by an earlier region" };
                cx.error_at(&at, format!("region name {name:?} {why}; give this region another `name`"));
                continue;
            }
            names.push(name.to_string());
            match (&shape, resolution) {
                (Shape::Object(o), _) if manifest.scene.is_some() && !objects.iter().any(|n| n == o || o.starts_with(&format!("{n}."))) => {
                    let at = r.object.as_ref().expect("an object region has an object");
                    let hint = did_you_mean(o, objects.iter().map(String::as_str));
                    cx.error(at, format!("no object {o:?} in `scene.objects`{hint} (objects: {})", objects.join(", ")));
                }
                (Shape::Rect(_) | Shape::Polygon(_), Some([w, h])) => {
                    if let Err(e) = region(name, &shape, w, h) {
                        let at = r.rect.as_ref().map(|s| s.referenced).or(r.polygon.as_ref().map(|s| s.referenced)).expect("a shape was given");
                        cx.error_at(&at, format!("{e} (render.resolution is [{w}, {h}])"));
                    }
                }
                _ => {}
            }
        }
        if let ExposureChoice::FitOver(over) = &self.exposure
            && !names.contains(&over.value)
        {
            let hint = did_you_mean(&over.value, names.iter().map(String::as_str));
            cx.error(over, format!("`fit_over` names no region {:?}{hint}; the regions are {}", over.value, names.join(", ")));
        }
        if let ExposureChoice::Scale(s) = self.exposure {
            cx.positive("compare.exposure.scale", s);
        }
        for m in self.metrics.iter().flatten() {
            if !METRICS.contains(&m.value.as_str()) {
                cx.error(m, format!("unknown metric `{}`{}; the metrics are {}", m.value, did_you_mean(&m.value, METRICS.iter().copied()), METRICS.join(", ")));
            }
        }
        if let Some(list) = &self.metrics {
            cx.not_empty("compare.metrics", list, "a metric (or leave it out for all)");
        }
    }

    /// The photo exists, is an RGB image its header says, and has the render's size.
    fn check_photo(&self, resolution: Option<[u32; 2]>, cx: &mut CheckCx) {
        let Some(path) = cx.file(&self.photo) else { return };
        match photo::header(&path) {
            Err(e) => cx.error(&self.photo, format!("{e:#}")),
            Ok(h) if h.channels != 3 => cx.error(&self.photo, format!("the photo has {} channels; it must be RGB (3 channels, no alpha)", h.channels)),
            Ok(h) => {
                if let Some([w, h_]) = resolution
                    && (h.width, h.height) != (w, h_)
                {
                    cx.error(
                        &self.photo,
                        format!("the photo is {}×{} pixels but render.resolution is [{w}, {h_}]: render at the photo's size, or crop the photo to the rendered view", h.width, h.height),
                    );
                }
            }
        }
    }
}

/// The region `name` of `shape` over a `width × height` image (an object's needs the
/// render's object layer: `crate::compare::objects`).
pub fn region(name: &str, shape: &Shape, width: u32, height: u32) -> anyhow::Result<Region> {
    match shape {
        Shape::Rect(r) => Region::rectangle(name, width, height, *r),
        Shape::Polygon(v) => Region::polygon(name, width, height, v),
        Shape::Object(o) => anyhow::bail!("region {name:?} of object {o:?} is made from the render's object layer"),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use crate::stages::calibrate::tests::check_yaml;

    /// A manifest in `experiments/` rendering 16 × 12 pixels, with `compare` appended.
    pub(crate) fn manifest(compare: &str) -> String {
        format!(
            "version: 1
camera: {{csv: {{file: ../data/cameras/rawtoaces_nikon_d810.csv}}}}
scene:
  units: metres
  materials:
    white: {{lambertian: {{reflectance: 0.5}}}}
  objects:
    - name: ball
      shape: {{sphere: {{center: [0, 0, 0], radius: 1}}}}
      material: white
    - name: chart
      shape: {{sphere: {{center: [0, 0, 3], radius: 1}}}}
      material: white
  view: {{position: [0, 0, -5], direction: [0, 0, 1], up: [0, 1, 0], focal_length_mm: 35, film_mm: 25}}
render:
  resolution: [16, 12]
  spp: 1
  spectral: {{bins: {{count: 16, lo_nm: 400, hi_nm: 700}}}}
compare:
{compare}"
        )
    }

    /// A grey PNG `name` of `w × h` pixels in `dir`; its path.
    pub(crate) fn photo(dir: &std::path::Path, name: &str, w: u32, h: u32) -> String {
        let path = dir.join(name);
        image::RgbImage::from_pixel(w, h, image::Rgb([100, 100, 100])).save(&path).unwrap();
        path.display().to_string()
    }

    #[test]
    fn a_good_section_validates() {
        let dir = tempfile::tempdir().unwrap();
        let p = photo(dir.path(), "good.png", 16, 12);
        let text = manifest(&format!(
            "  photo: {p}\n  response: {{given: srgb}}\n  exposure: {{fit_over: ball}}\n  register: true\n  regions:\n    - {{object: ball}}\n    - {{object: chart.patch_13}}\n    - {{name: left, rect: [0, 0, 8, 12]}}\n    - {{name: tri, polygon: [[0, 0], [16, 0], [0, 12]]}}\n  metrics: [rmse, mean_ratio]\n"
        ));
        let d = check_yaml(&text);
        assert!(d.is_empty(), "{d:#?}");
    }

    /// Every mistake at its place, all at once: the photo's size from its header, a
    /// missing object (with a suggestion), a region off the image, a repeated name, a
    /// region with two shapes, a fit over no region, an unknown metric, and a calibrated
    /// response without a calibration.
    #[test]
    fn mistakes_are_refused_where_written() {
        let dir = tempfile::tempdir().unwrap();
        let p = photo(dir.path(), "big.png", 32, 12);
        let text = manifest(&format!(
            "  photo: {p}\n  response: calibrate\n  exposure: {{fit_over: wall}}\n  regions:\n    - {{object: bal}}\n    - {{name: left, rect: [0, 0, 20, 12]}}\n    - {{name: image, rect: [0, 0, 2, 2]}}\n    - {{name: two, rect: [0, 0, 2, 2], object: ball}}\n  metrics: [rmse, ssmi]\n"
        ));
        let d = check_yaml(&text);
        let at: Vec<(u64, &str)> = d.iter().map(|d| (d.line, d.message.as_str())).collect();
        assert_eq!(d.len(), 8, "{at:#?}");
        let has = |line: u64, text: &str| at.iter().any(|(l, m)| *l == line && m.contains(text));
        assert!(has(20, "the photo is 32×12 pixels but render.resolution is [16, 12]"), "{at:#?}");
        assert!(has(21, "`response: calibrate` needs a `calibrate:` section"), "{at:#?}");
        assert!(has(22, "`fit_over` names no region \"wall\""), "{at:#?}");
        assert!(has(24, "no object \"bal\" in `scene.objects` (did you mean `ball`?) (objects: ball, chart)"), "{at:#?}");
        assert!(has(25, "region \"left\": the rectangle x 0..20, y 0..12 is empty or leaves the 16×12 image"), "{at:#?}");
        assert!(has(26, "region name \"image\" is the whole image's"), "{at:#?}");
        assert!(has(27, "exactly one of `rect`, `polygon` and `object`"), "{at:#?}");
        assert!(d.iter().any(|d| d.message.contains("unknown metric `ssmi`")), "{at:#?}");
        let alpha = dir.path().join("alpha.png");
        image::RgbaImage::from_pixel(16, 12, image::Rgba([1, 2, 3, 4])).save(&alpha).unwrap();
        let d = check_yaml(&manifest(&format!("  photo: {}\n", alpha.display())));
        assert!(d.len() == 1 && d[0].message.contains("the photo has 4 channels"), "{d:#?}");
        let d = check_yaml(&manifest("  photo: missing.png\n"));
        assert!(d.len() == 1 && d[0].message.contains("missing.png"), "{d:#?}");
    }

    /// `photo: photograph` without a `photograph.scene` is refused where it is written.
    #[test]
    fn photo_photograph_needs_the_scene_photograph() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/photo_match.yaml")).unwrap();
        assert!(check_yaml(&text).is_empty());
        let (start, end) = (text.find("  scene:\n    truth").unwrap(), text.find("calibrate:").unwrap());
        let cut = format!("{}{}", &text[..start], &text[end..]);
        let d = check_yaml(&cut);
        let line = cut.lines().position(|l| l == "  photo: photograph").unwrap() as u64 + 1;
        assert!(d.len() == 1 && d[0].line == line && d[0].message.contains("needs a `photograph:` section with a `scene:` sub-section"), "{d:#?}");
    }
}
