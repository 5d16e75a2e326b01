//! The `convergence:` section: relative MSE against a converged reference as a function of
//! samples per pixel and of wall time, for configurations that each change one factor of a
//! baseline (issue 16; the stage is `crate::stages::convergence`).
//!
//! ```yaml
//! convergence:
//!   scenes:                          # other manifests, whose `scene:` is studied
//!     - {manifest: cornell_box.yaml, resolution: [64, 64]}
//!     - {manifest: photo_match.yaml, resolution: [96, 64], camera: ../data/cameras/rawtoaces_nikon_d5100.csv}
//!   max_spp: 1024                    # a power of two: snapshots at 1, 2, 4, … 1024 spp
//!   seed: 0
//!   baseline: {spectral: {bins: {count: 16, lo_nm: 400, hi_nm: 700}}, sampler: sobol, strategy: mis, max_depth: 8, rr_depth: 5}
//!   reference: {spp: 16384, spectral: {hero: visible}, max_depth: 1000}
//!   vary:                            # one factor at a time, the rest as the baseline
//!     spectral: [{bins: {count: 9, lo_nm: 400, hi_nm: 700}}, {hero: visible}]
//!     sampler: [independent]
//!     strategy: [bsdf, light]
//!     max_depth: [1, 2, 4, 1000]
//! ```
//!
//! A scene manifest's camera is its `camera: {csv: …}`; one whose camera comes from a
//! calibration (`{from: calibrate}`) needs `camera:` here, a sensitivities CSV (the measured
//! camera instead of the calibrated one: the study measures noise, not colour). Its
//! `render:` section is not used: resolution, samples and transport come from this section.
//!
//! Limits: resolution sides 1 to [`MAX_SIDE`]; `max_spp` a power of two up to
//! [`MAX_SPP`]; the reference at least [`REFERENCE_FACTOR`] × `max_spp` samples (its own
//! variance, subtracted, is then at most 1/16 of the studied renders'); bin counts the
//! renderer carries, no `auto`; depths ≥ 1. "Unlimited" depth is a large cap (1000) with
//! Russian roulette ending the paths: no path of the shipped scenes gets near it.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_saphyr::Spanned;

use super::camera::CameraSection;
use super::check::{Check, CheckCx};
use super::render::SpectralSpec;
use super::{Manifest, Source};
use crate::render::image::SUPPORTED_LENGTHS;
use crate::render::integrator::Strategy;
use crate::render::sampler::SamplerKind;
use crate::spectrum::{BoxBins, WavelengthSampler};

/// Largest side of a studied image: a convergence study renders each configuration to
/// `max_spp`, so its images are small.
pub const MAX_SIDE: u32 = 1024;
/// Largest `max_spp`.
pub const MAX_SPP: u32 = 1 << 16;
/// The reference's samples per pixel are at least this many times `max_spp`.
pub const REFERENCE_FACTOR: u32 = 16;

/// The study.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ConvergenceSection {
    /// The scenes studied, each from another manifest.
    pub scenes: Vec<SceneEntry>,
    /// The last snapshot's samples per pixel (a power of two).
    pub max_spp: Spanned<u32>,
    /// Seed of the studied renders' sample streams (the reference's differs).
    #[serde(default)]
    pub seed: u32,
    /// The configuration every other one changes one factor of.
    pub baseline: Baseline,
    /// The converged reference.
    pub reference: Reference,
    /// The factors varied, one at a time.
    #[serde(default)]
    pub vary: Vary,
}

/// One studied scene.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SceneEntry {
    /// The manifest whose `scene:` (and camera) is studied, relative to this one.
    pub manifest: Spanned<String>,
    /// Width and height of the studied images.
    pub resolution: Spanned<[u32; 2]>,
    /// Camera sensitivities CSV, for a scene manifest whose camera is calibrated.
    #[serde(default)]
    pub camera: Option<Spanned<String>>,
}

/// The baseline configuration.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Baseline {
    /// What a path carries.
    pub spectral: Spanned<SpectralSpec>,
    /// Sobol points or independent uniforms.
    pub sampler: SamplerKind,
    /// Direct-light estimators.
    pub strategy: Strategy,
    /// Maximum path segments.
    pub max_depth: Spanned<u32>,
    /// Russian roulette starts after this many segments.
    pub rr_depth: u32,
}

/// The reference render: the baseline's sampler, strategy and roulette, with these.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    /// Samples per pixel (≥ [`REFERENCE_FACTOR`] × `max_spp`).
    pub spp: Spanned<u32>,
    /// What a path carries: hero wavelengths, or many bins, so that the reference has no
    /// spectral bias worth the name.
    pub spectral: Spanned<SpectralSpec>,
    /// Maximum path segments (large: the reference has no truncation bias).
    pub max_depth: Spanned<u32>,
}

/// The values each factor takes besides the baseline's.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Vary {
    /// Spectral representations.
    #[serde(default)]
    pub spectral: Vec<Spanned<SpectralSpec>>,
    /// Samplers.
    #[serde(default)]
    pub sampler: Vec<SamplerKind>,
    /// Strategies.
    #[serde(default)]
    pub strategy: Vec<Strategy>,
    /// Maximum depths.
    #[serde(default)]
    pub max_depth: Vec<Spanned<u32>>,
}

/// Reads and parses (without checking) the manifest of a studied scene; what is wrong
/// otherwise, as a message. Only parsed: its own checks are its own experiment's, and
/// checking here could recurse through manifests that study each other.
pub fn read_scene_manifest(path: &Path) -> Result<Manifest, String> {
    let bytes = crate::userfile::read(path, super::MAX_MANIFEST_BYTES).map_err(|e| e.problem.to_string())?;
    let text = String::from_utf8(bytes).map_err(|_| "the manifest is not UTF-8 text".to_string())?;
    let parsed = super::parse(&Source { file: path.to_path_buf(), text });
    match (parsed.manifest, parsed.diagnostics.first()) {
        (Some(m), None) => Ok(m),
        (_, Some(d)) => Err(format!("it does not parse ({}:{}: {}); `photomatch validate` it", d.line, d.column, d.message)),
        (None, None) => Err("it does not parse; `photomatch validate` it".into()),
    }
}

/// A spectral representation the study can render: fixed (no `auto`), bins the renderer
/// carries over a valid range, a valid hero range.
fn check_spectral(cx: &mut CheckCx, s: &Spanned<SpectralSpec>) {
    let problem = match s.value {
        SpectralSpec::Bins { count, lo_nm, hi_nm } => match BoxBins::new(lo_nm, hi_nm, count) {
            Err(e) => Some(format!("{} (got {count} bins over {lo_nm}–{hi_nm} nm)", e.reason())),
            Ok(_) if !SUPPORTED_LENGTHS.contains(&count) => Some(format!("{count} bins: the renderer carries {SUPPORTED_LENGTHS:?} bins (or use `hero`)")),
            Ok(_) => None,
        },
        SpectralSpec::Hero(WavelengthSampler::Uniform { lo, hi }) if !(lo > 0.0 && lo < hi) => Some(format!("hero uniform needs 0 < lo < hi nm, got {lo}–{hi}")),
        SpectralSpec::Hero(_) => None,
        SpectralSpec::Auto(_) => Some("`auto` picks its bins per scene; a convergence study compares fixed representations: give `bins` or `hero`".into()),
    };
    if let Some(p) = problem {
        cx.error(s, format!("convergence: {p}"));
    }
}

fn check_depth(cx: &mut CheckCx, d: &Spanned<u32>) {
    if d.value == 0 {
        cx.error(d, "convergence: max_depth 0; a path has 1 segment at least");
    }
}

impl Check for ConvergenceSection {
    /// Scene manifests that exist, parse and have a scene and a camera; resolutions;
    /// `max_spp` a power of two; the reference's samples; spectral representations; depths.
    fn check(&self, cx: &mut CheckCx) {
        cx.not_empty("convergence.scenes", &self.scenes, "one scene at least");
        for s in &self.scenes {
            let [w, h] = s.resolution.value;
            if !(1..=MAX_SIDE).contains(&w) || !(1..=MAX_SIDE).contains(&h) {
                cx.error(&s.resolution, format!("convergence: resolution {w} × {h}; each side 1 to {MAX_SIDE}"));
            }
            if let Some(c) = &s.camera {
                cx.file(c);
            }
            let Some(path) = cx.file(&s.manifest) else { continue };
            match read_scene_manifest(&path) {
                Err(e) => cx.error(&s.manifest, format!("convergence: scene manifest {}: {e}", s.manifest.value)),
                Ok(m) if m.scene.is_none() => cx.error(&s.manifest, format!("convergence: {} has no `scene:` to study", s.manifest.value)),
                Ok(m) if s.camera.is_none() && !matches!(m.camera, Some(CameraSection::Csv { .. })) => cx.error(
                    &s.manifest,
                    format!("convergence: {} has no camera file (its camera is calibrated, or absent); give `camera:` a sensitivities CSV", s.manifest.value),
                ),
                Ok(_) => {}
            }
        }
        let max = self.max_spp.value;
        if !max.is_power_of_two() || max > MAX_SPP {
            cx.error(&self.max_spp, format!("convergence: max_spp {max}; use a power of two from 1 to {MAX_SPP} (snapshots are at 1, 2, 4, …)"));
        }
        if u64::from(self.reference.spp.value) < u64::from(REFERENCE_FACTOR) * u64::from(max) {
            cx.error(
                &self.reference.spp,
                format!("convergence: reference spp {} < {REFERENCE_FACTOR} × max_spp {max}; a reference needs {REFERENCE_FACTOR} × the studied samples or more", self.reference.spp.value),
            );
        }
        for s in [&self.baseline.spectral, &self.reference.spectral].into_iter().chain(&self.vary.spectral) {
            check_spectral(cx, s);
        }
        for d in [&self.baseline.max_depth, &self.reference.max_depth].into_iter().chain(&self.vary.max_depth) {
            check_depth(cx, d);
        }
    }
}
