//! `photograph.scene`: a synthetic photograph of the manifest's scene through the
//! `photograph:` section's true camera, made with values only that stage knows.
//!
//! ```yaml
//! photograph:
//!   camera: ../data/cameras/rawtoaces_nikon_d5100.csv   # the true camera
//!   ...                                                # the chart photographs' fields
//!   scene:
//!     truth: {scene.materials.ball.phong.exponent: 180}      # set as a sweep sets a value
//!     spp: 1024                    # the photo's render samples
//!     white_level: 0.9             # exposure: the white_quantile of pixel values ↦ this fraction of clipping
//!     white_quantile: 0.99         # of every pixel's largest channel (default 0.99)
//!     response: srgb               # the tone curve; the section's `response` by default
//!     format: png8                 # png8 (default) / png16 / tiff16 / exr
//!     seed: 7                      # of the render's samples and of the sensor noise
//! ```
//!
//! The photograph renders the scene *as written*, not a sweep variant, with each `truth`
//! path set the way `sweep:` sets one ([`super::sweep::set_path`]), so one photograph serves
//! the whole sweep. A truth path sets a value under `scene.`; one that does not exist, or a
//! value that does not fit its field, is refused at validate time where it is written.
//! `spp` is at least 1, `white_level` positive and `white_quantile` in (0, 1]; the section
//! needs `scene:` and `render:`.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_saphyr::{Location, Spanned};

use super::Manifest;
use super::calibrate::ResponseSpec;
use super::check::CheckCx;
use crate::calibrate::photo::Format;

/// The `photograph.scene` sub-section.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScenePhotoSection {
    /// Values set in the scene for the photograph only: dotted path → value.
    #[serde(default)]
    pub truth: BTreeMap<String, Spanned<serde_json::Value>>,
    /// Samples per pixel of the photograph's render.
    pub spp: u32,
    /// The exposure: the [`ScenePhotoSection::white_quantile`] of the pixels' largest
    /// channel becomes this fraction of clipping.
    #[serde(default = "default_white_level")]
    pub white_level: f64,
    /// Which quantile of the pixels' largest channel the white level fixes.
    #[serde(default = "default_white_quantile")]
    pub white_quantile: f64,
    /// The tone curve; the `photograph:` section's `response` when absent.
    #[serde(default)]
    pub response: Option<ResponseSpec>,
    /// The file format.
    #[serde(default = "default_format")]
    pub format: Format,
    /// Seed of the render's samples and of the sensor noise.
    #[serde(default)]
    pub seed: u32,
}

fn default_white_level() -> f64 {
    0.9
}
fn default_white_quantile() -> f64 {
    0.99
}
fn default_format() -> Format {
    Format::Png8
}

/// The manifest the scene photograph renders: `written` (as written, not a sweep variant)
/// with every `truth` value set; or where a truth is written and why it cannot be set.
pub fn photographed(written: &Manifest, truth: &BTreeMap<String, Spanned<serde_json::Value>>) -> Result<Manifest, (Location, String)> {
    let mut doc = serde_json::to_value(written).expect("a manifest always serialises to JSON");
    for (path, value) in truth {
        let fail = |why: String| (value.referenced, format!("photograph.scene.truth: cannot set `{path}`: {why}"));
        if path.split('.').next() != Some("scene") {
            return Err(fail("a truth is a value of the scene; its path starts with `scene.`".into()));
        }
        super::sweep::set_path(&mut doc, path, value.value.clone()).map_err(fail)?;
        // One value at a time, so a value of the wrong type is reported where it is written.
        serde_json::from_value::<Manifest>(doc.clone()).map_err(|e| fail(format!("the value {} does not fit: {e}", value.value)))?;
    }
    let mut manifest: Manifest = serde_json::from_value(doc).expect("checked after each value");
    manifest.sweep = None;
    Ok(manifest)
}

impl ScenePhotoSection {
    /// Records every problem of the sub-section; `manifest` is the one it photographs.
    pub fn check_with(&self, manifest: &Manifest, cx: &mut CheckCx) {
        if (manifest.scene.is_none() && !cx.left_out("scene")) || (manifest.render.is_none() && !cx.left_out("render")) {
            cx.error_path("photograph.scene", "`photograph.scene` photographs the scene: it needs a `scene:` and a `render:` section");
        }
        cx.at_least("photograph.scene.spp", self.spp, 1);
        cx.positive("photograph.scene.white_level", self.white_level);
        if cx.positive("photograph.scene.white_quantile", self.white_quantile) && self.white_quantile > 1.0 {
            cx.error_path("photograph.scene.white_quantile", format!("photograph.scene.white_quantile = {}; a quantile is at most 1", self.white_quantile));
        }
        if let Some(r) = &self.response
            && let Err(e) = r.curve().validate()
        {
            cx.error_path("photograph.scene.response", format!("photograph.scene.response: {e:#}"));
        }
        if manifest.scene.is_some()
            && let Err((at, message)) = photographed(manifest, &self.truth)
        {
            cx.error_at(&at, message);
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::stages::calibrate::tests::check_yaml;

    /// `photo_match.yaml` with its truth written as `truth`.
    fn with_truth(truth: &str) -> String {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/photo_match.yaml")).unwrap();
        let written = "truth: {scene.materials.ball.phong.exponent: 180}";
        assert!(text.contains(written), "photo_match.yaml no longer writes the truth as this test expects");
        text.replace(written, &format!("truth: {truth}"))
    }

    /// A truth path that does not exist, one outside `scene.`, and a value of the wrong
    /// type are refused where they are written, naming what is wrong; the shipped truth
    /// passes.
    #[test]
    fn a_truth_that_cannot_be_set_is_refused_where_it_is_written() {
        assert!(check_yaml(&with_truth("{scene.materials.ball.phong.exponent: 180}")).is_empty());
        let d = check_yaml(&with_truth("{scene.materials.bal.exponent: 180}"));
        assert!(
            d.len() == 1 && d[0].message.contains("cannot set `scene.materials.bal.exponent`: `scene.materials` has no field `bal` (did you mean `ball`?)"),
            "{d:#?}"
        );
        let line = with_truth("").lines().position(|l| l.contains("truth: ")).unwrap() as u64 + 1;
        assert_eq!(d[0].line, line);
        let d = check_yaml(&with_truth("{render.spp: 4}"));
        assert!(d.len() == 1 && d[0].message.contains("its path starts with `scene.`"), "{d:#?}");
        let d = check_yaml(&with_truth("{scene.materials.ball.phong.exponent: lots}"));
        assert!(d.len() == 1 && d[0].message.contains("the value \"lots\" does not fit"), "{d:#?}");
    }
}
