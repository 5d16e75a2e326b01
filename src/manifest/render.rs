//! The `render` section: sampling, transport and the spectral representation.
//!
//! ```yaml
//! render:
//!   resolution: [256, 256]     # at most 16384 a side and 16777216 pixels in all
//!   spp: 256                   # ≥ 1
//!   max_depth: 8               # path segments, as Mitsuba counts them; ≥ 1
//!   spectral: {bins: {count: 16, lo_nm: 380, hi_nm: 780}}    # or {hero: visible}, or
//!             # {auto: {delta_e: 0.5, lo_nm: 400, hi_nm: 700, bounces: 3}}: the fewest bins
//!             # within ΔE00 0.5 on the scene's own light (crate::spectrum::bin_choice)
//!   sampler: sobol             # Owen-scrambled Sobol points (default), or independent
//!   exposure: {scale: 1.0}     # or {camera_equation: {f_number: 8, exposure_time_s: 0.01, transmittance: 1}}
//!   target: {rel_error: 0.01, confidence: 0.95, max_spp: 4096, max_seconds: 600}   # optional
//! ```
//!
//! With a `target` the render is adaptive (`crate::render::adaptive`): `spp` is then the
//! pilot round's samples per pixel (≥ 2, for a variance), and samples go in rounds to the
//! tiles whose relative RMS error's upper confidence bound is above `rel_error` (> 0), at
//! `confidence` (in (0, 1), default 0.95), until every tile meets it or has `max_spp`
//! samples per pixel (≥ `spp`, default 4096: the deterministic cap) or `max_seconds` (> 0,
//! optional) have passed; a render stopped by the clock says so and is not reproducible.
//! Without a target the render is uniform, as before.
//!
//! `bins.count` is one of the path lengths the renderer is compiled for
//! ([`SUPPORTED_LENGTHS`]), over `0 < lo_nm < hi_nm`; a uniform hero sampler needs
//! `0 < lo < hi`; an exposure scale, f-number and time are positive and the transmittance
//! in (0, 1].

use serde::{Deserialize, Serialize};

use super::check::{Check, CheckCx};
use crate::render::adaptive::AccuracyTarget;
use crate::render::image::SUPPORTED_LENGTHS;
use crate::render::integrator::Strategy;
use crate::render::sampler::SamplerKind;
use crate::render::sensor::Exposure;
use crate::spectrum::bin_choice::MAX_BOUNCES;
use crate::spectrum::{BoxBins, Observer, WavelengthSampler};

/// Render settings.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RenderSection {
    /// Width and height in pixels (see [`super::check::MAX_IMAGE_PIXELS`]).
    pub resolution: [u32; 2],
    /// Samples per pixel (≥ 1).
    pub spp: u32,
    /// Maximum path segments (≥ 1).
    #[serde(default = "default_max_depth")]
    pub max_depth: u32,
    /// Russian roulette starts after this many segments.
    #[serde(default = "default_rr_depth")]
    pub rr_depth: u32,
    /// Seed of the sample streams.
    #[serde(default)]
    pub seed: u32,
    /// Sobol points or independent uniforms (`crate::render::sampler`).
    #[serde(default, skip_serializing_if = "SamplerKind::is_sobol")]
    pub sampler: SamplerKind,
    /// What a path carries.
    pub spectral: SpectralSpec,
    /// Direct-light estimators.
    #[serde(default = "default_strategy")]
    pub strategy: Strategy,
    /// Camera raw scale; 1 when absent.
    #[serde(default)]
    pub exposure: Option<Exposure>,
    /// Observer of the XYZ and luminance layers.
    #[serde(default = "default_observer")]
    pub observer: Observer,
    /// Render adaptively to this accuracy (`spp` the pilot); uniformly when absent (and
    /// then left out of the serialised form, so render keys stay what they were).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<AccuracyTarget>,
}

fn default_max_depth() -> u32 {
    8
}
fn default_rr_depth() -> u32 {
    5
}
fn default_strategy() -> Strategy {
    Strategy::Mis
}
fn default_observer() -> Observer {
    Observer::Cie1931TwoDegree
}

/// The spectral representation.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum SpectralSpec {
    /// N box bins over [lo, hi] nm, carried together.
    Bins {
        /// Number of bins.
        count: usize,
        /// Lower end (nm).
        lo_nm: f64,
        /// Upper end (nm).
        hi_nm: f64,
    },
    /// 4 hero wavelengths per path.
    Hero(crate::spectrum::WavelengthSampler),
    /// The fewest bins whose colour error on the scene's own spectra is within a tolerance
    /// (`crate::spectrum::bin_choice`), chosen when the render runs.
    Auto(AutoBins),
}

/// `spectral: {auto: {delta_e: 0.5}}`: the bin count is chosen from the scene's spectra.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AutoBins {
    /// The largest CIEDE2000 allowed on any light the scene can produce.
    pub delta_e: f64,
    /// Lower end of the bins (nm).
    #[serde(default = "default_lo_nm")]
    pub lo_nm: f64,
    /// Upper end of the bins (nm).
    #[serde(default = "default_hi_nm")]
    pub hi_nm: f64,
    /// Products of up to this many reflectances are compared (interreflection).
    #[serde(default = "default_bounces")]
    pub bounces: usize,
}

fn default_lo_nm() -> f64 {
    400.0
}

fn default_hi_nm() -> f64 {
    700.0
}

fn default_bounces() -> usize {
    3
}

impl Check for RenderSection {
    fn check(&self, cx: &mut CheckCx) {
        let [w, h] = self.resolution;
        cx.image_size("render.resolution", [u64::from(w), u64::from(h)], [1, 1]);
        cx.at_least("render.spp", self.spp, 1);
        cx.at_least("render.max_depth", self.max_depth, 1);
        match self.spectral {
            SpectralSpec::Bins { count, lo_nm, hi_nm } => {
                if let Err(e) = BoxBins::new(lo_nm, hi_nm, count) {
                    cx.error_path("render.spectral.bins", format!("render.spectral.bins: {} (got {count} bins over {lo_nm}–{hi_nm} nm)", e.reason()));
                } else if !SUPPORTED_LENGTHS.contains(&count) {
                    cx.error_path("render.spectral.bins.count", format!("render.spectral.bins.count = {count}: the renderer carries {SUPPORTED_LENGTHS:?} bins (or use `hero`)"));
                }
            }
            SpectralSpec::Hero(WavelengthSampler::Uniform { lo, hi }) if !(lo > 0.0 && lo < hi) => {
                cx.error_path("render.spectral.hero.uniform", format!("render.spectral.hero.uniform needs 0 < lo < hi nm, got {lo}–{hi}"));
            }
            SpectralSpec::Hero(_) => {}
            SpectralSpec::Auto(a) => {
                cx.positive("render.spectral.auto.delta_e", a.delta_e);
                if !(a.lo_nm > 0.0 && a.lo_nm < a.hi_nm && a.hi_nm.is_finite()) {
                    cx.error_path("render.spectral.auto", format!("render.spectral.auto needs 0 < lo_nm < hi_nm, got {}–{} nm", a.lo_nm, a.hi_nm));
                }
                if !(1..=MAX_BOUNCES).contains(&a.bounces) {
                    cx.error_path("render.spectral.auto.bounces", format!("render.spectral.auto.bounces = {}: use 1 to {MAX_BOUNCES}", a.bounces));
                }
            }
        }
        if let Some(t) = &self.target {
            check_target(t, self.spp, cx);
        }
        match self.exposure {
            Some(Exposure::Scale(k)) => {
                cx.positive("render.exposure.scale", k);
                cx.representable_scale("render.exposure.scale", k);
            }
            Some(Exposure::CameraEquation { f_number, exposure_time_s, transmittance }) => {
                cx.positive("render.exposure.camera_equation.f_number", f_number);
                cx.positive("render.exposure.camera_equation.exposure_time_s", exposure_time_s);
                if !(transmittance > 0.0 && transmittance <= 1.0) {
                    cx.error_path("render.exposure.camera_equation.transmittance", format!("render.exposure.camera_equation.transmittance = {transmittance}; it must be in (0, 1]"));
                }
            }
            None => {}
        }
    }
}

fn check_target(t: &AccuracyTarget, spp: u32, cx: &mut CheckCx) {
    cx.positive("render.target.rel_error", t.rel_error);
    if !(t.confidence > 0.0 && t.confidence < 1.0) {
        cx.error_path("render.target.confidence", format!("render.target.confidence = {}; it must be in (0, 1), e.g. 0.95", t.confidence));
    }
    if spp == 1 {
        cx.error_path("render.spp", "render.spp = 1: with a `target` it is the pilot round's samples per pixel, and a variance needs 2 or more");
    }
    cx.at_least("render.target.max_spp", t.max_spp, spp);
    if let Some(s) = t.max_seconds {
        cx.positive("render.target.max_seconds", s);
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    /// A target's bad values are refused at the line they are written on, each with what to
    /// use instead; a good target is accepted.
    #[test]
    fn bad_targets_are_refused_where_written() {
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments"));
        let text = std::fs::read_to_string(dir.join("cornell_box.yaml")).unwrap();
        let line = text.lines().position(|l| l == "  spp: 256").unwrap() as u64 + 2;
        let with = |target: &str, spp: &str| {
            let source = crate::manifest::Source { file: "cornell_box.yaml".into(), text: text.replacen("  spp: 256\n", &format!("  spp: {spp}\n  target: {target}\n"), 1) };
            crate::manifest::from_source(source, dir.to_path_buf()).err().map_or(Vec::new(), |d| d.0.into_iter().map(|d| (d.line, d.message)).collect())
        };
        assert_eq!(with("{rel_error: 0.01, confidence: 0.9, max_spp: 1024, max_seconds: 60}", "256"), []);
        for (target, spp, want) in [
            ("{rel_error: 0}", "256", "render.target.rel_error = 0; it must be positive"),
            ("{rel_error: -0.5}", "256", "render.target.rel_error = -0.5; it must be positive"),
            ("{rel_error: 0.01, confidence: 1}", "256", "render.target.confidence = 1; it must be in (0, 1)"),
            ("{rel_error: 0.01, confidence: 0}", "256", "render.target.confidence = 0; it must be in (0, 1)"),
            ("{rel_error: 0.01, max_spp: 100}", "256", "render.target.max_spp = 100; it must be 256 or more"),
            ("{rel_error: 0.01, max_seconds: 0}", "256", "render.target.max_seconds = 0; it must be positive"),
        ] {
            let d = with(target, spp);
            assert!(d.len() == 1 && d[0].1.contains(want) && d[0].0 == line, "{target}: {d:?}");
        }
        let d = with("{rel_error: 0.01}", "1");
        assert!(d.len() == 1 && d[0].1.contains("a variance needs 2 or more") && d[0].0 == line - 1, "{d:?}");
    }
}
