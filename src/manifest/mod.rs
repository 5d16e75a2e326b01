//! Experiment manifests (`experiments/*.yaml`): the typed schema, loading with
//! serde-saphyr, checks that point at `FILE:LINE:COL`, and sweep expansion.
//!
//! Each section of the schema lives in its own file; this file holds the top level.

pub mod calibrate;
pub mod camera;
pub mod render;
pub mod report;
pub mod scene;
pub mod spectra;
pub mod study;
pub mod sweep;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// One experiment, as written in `experiments/NAME.yaml`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Schema version; only `1` exists.
    pub version: u32,
    /// What the experiment is for, shown at the top of its report.
    #[serde(default)]
    pub description: Option<String>,
    /// Named spectra that the other sections refer to by name.
    #[serde(default)]
    pub spectra: BTreeMap<String, spectra::SpectrumSpec>,
    /// The camera whose sensitivities turn spectral radiance into raw RGB.
    #[serde(default)]
    pub camera: Option<camera::CameraSection>,
    /// A synthetic photograph of a chart or scene through a known camera.
    #[serde(default)]
    pub photograph: Option<calibrate::PhotographSection>,
    /// Camera calibration from a chart photograph.
    #[serde(default)]
    pub calibrate: Option<calibrate::CalibrateSection>,
    /// Geometry, materials and lights.
    #[serde(default)]
    pub scene: Option<scene::SceneSection>,
    /// Render settings.
    #[serde(default)]
    pub render: Option<render::RenderSection>,
    /// A study of the spectral representation's colour error and cost.
    #[serde(default)]
    pub spectral_resolution: Option<study::SpectralResolutionSection>,
    /// Parameters to sweep over.
    #[serde(default)]
    pub sweep: Option<sweep::SweepSection>,
    /// What the report shows.
    #[serde(default)]
    pub report: Option<report::ReportSection>,
}
