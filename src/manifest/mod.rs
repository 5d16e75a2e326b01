//! Experiment manifests (`experiments/*.yaml`): the typed schema, loading with
//! serde-saphyr, checks that point at `FILE:LINE:COL`, and sweep expansion.
//!
//! Each section of the schema lives in its own file; this file holds the top level and
//! [`load`], which parses a manifest, checks it (see [`check`] for how sections report
//! problems) and expands its sweep into variants. Every problem is a [`Diagnostic`] printed
//! as `FILE:LINE:COL: error: message` with the offending line; `load` returns all of them,
//! from one pass: the schema errors ([`parse`] goes on past them), then the checks of
//! everything the schema errors left intact (missing files, unknown names, ranges, sweep
//! paths), on the manifest and on each sweep variant.
//!
//! # Limits
//!
//! Every number must be finite: no field accepts `.nan` or `.inf`. Images (a render's
//! `resolution`, a synthetic photograph's `size`) have at most
//! [`MAX_IMAGE_SIDE`](check::MAX_IMAGE_SIDE) pixels a side and
//! [`MAX_IMAGE_PIXELS`](check::MAX_IMAGE_PIXELS) in all, so that their buffers fit in memory.
//! Each section's documentation states its own ranges.

pub mod calibrate;
pub mod camera;
pub mod chart;
pub mod check;
pub mod compare;
pub mod convergence;
pub mod diagnostics;
pub mod fit;
pub mod floats;
pub mod material;
pub mod parse;
pub mod reads;
pub mod render;
pub mod report;
pub mod scene;
pub mod scene_photo;
pub mod spectra;
pub mod study;
pub mod sweep;
pub mod tree;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_saphyr::Spanned;

pub use check::{Check, CheckCx};
pub use diagnostics::{Diagnostic, Diagnostics, Source};
pub use parse::{Parsed, parse};
pub use reads::Reads;

/// One experiment, as written in `experiments/NAME.yaml`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Schema version; only `1` exists.
    pub version: Spanned<u32>,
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
    /// How well calibration recovers known cameras (leave-one-camera-out study).
    #[serde(default)]
    pub calibration_accuracy: Option<calibrate::AccuracySection>,
    /// Geometry, materials and lights.
    #[serde(default)]
    pub scene: Option<scene::SceneSection>,
    /// Render settings.
    #[serde(default)]
    pub render: Option<render::RenderSection>,
    /// The render compared with a photograph.
    #[serde(default)]
    pub compare: Option<compare::CompareSection>,
    /// A study of the spectral representation's colour error and cost.
    #[serde(default)]
    pub spectral_resolution: Option<study::SpectralResolutionSection>,
    /// A study of the render's error against samples and time, configuration by configuration.
    #[serde(default)]
    pub convergence: Option<convergence::ConvergenceSection>,
    /// Parameters to sweep over. Not serialised: a variant is the manifest with the sweep
    /// applied, and the sweep itself is no parameter of any stage.
    #[serde(default, skip_serializing)]
    pub sweep: Option<sweep::SweepSection>,
    /// What the report shows.
    #[serde(default)]
    pub report: Option<report::ReportSection>,
    /// Which swept parameters the report fits, by which metric. Not serialised, like the
    /// sweep: it is no parameter of a variant's stages (the report's parameters hold it).
    #[serde(default, skip_serializing)]
    pub fit: Option<fit::FitSection>,
}

/// Largest manifest accepted; a manifest is a few kilobytes, so anything bigger is a mistake.
pub const MAX_MANIFEST_BYTES: u64 = 4 << 20;

/// A loaded, checked manifest and its sweep variants.
#[derive(Debug, Clone)]
pub struct Experiment {
    /// The experiment's name: the manifest's file stem.
    pub name: String,
    /// The file and its text.
    pub source: Source,
    /// The manifest as written.
    pub manifest: Manifest,
    /// One manifest per sweep point (just the manifest when there is no sweep).
    pub variants: Vec<Variant>,
    /// Every file and directory loading and checking read or looked at (the manifest
    /// included), sorted, each once: nothing else can change what `load` returns.
    pub reads: Vec<PathBuf>,
    /// Where the manifest's relative paths point, with nothing recorded.
    dir: Reads,
}

impl Experiment {
    /// A fresh [`Reads`] for the manifest's relative paths, for a later phase (planning)
    /// that reports its own reads.
    pub fn resolver(&self) -> Reads {
        self.dir.fresh()
    }

    /// Where key path `path` (`calibrate.basis`) was written in the manifest, or the nearest
    /// enclosing entry that was; the top of the file if none was.
    pub fn locate(&self, path: &str) -> serde_saphyr::Location {
        tree::Tree::parse(&self.source.text).and_then(|t| t.nearest(path).map(|e| e.key.unwrap_or(e.value))).unwrap_or(serde_saphyr::Location::UNKNOWN)
    }
}

/// The manifest with one point of its sweep applied.
#[derive(Debug, Clone)]
pub struct Variant {
    /// The swept values (empty without a sweep).
    pub point: sweep::Point,
    /// The manifest with those values set.
    pub manifest: Manifest,
}

/// Reads, parses and checks the manifest at `path` and expands its sweep. Returns every
/// problem found; never panics, whatever the file holds.
pub fn load(path: &Path) -> Result<Experiment, Diagnostics> {
    let fail = |message: String| Diagnostics(vec![Source::whole(path, message)]);
    let bytes = crate::userfile::read(path, MAX_MANIFEST_BYTES).map_err(|e| fail(format!("cannot read the manifest: {}", e.problem)))?;
    let text = match String::from_utf8(bytes) {
        Ok(text) => text,
        Err(e) => {
            let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
            let line = valid.iter().filter(|&&b| b == b'\n').count() as u64 + 1;
            let column = valid.iter().rev().take_while(|&&b| b != b'\n').count() as u64 + 1;
            let source = Source { file: path.to_path_buf(), text: String::new() };
            return Err(Diagnostics(vec![source.at(line, column, "the manifest is not UTF-8 text (a binary file?)")]));
        }
    };
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let dir = if dir.as_os_str().is_empty() { PathBuf::from(".") } else { dir };
    from_source(Source { file: path.to_path_buf(), text }, dir)
}

/// Parses and checks manifest text as if it were the file `source.file` in `dir`, and
/// expands its sweep. (What [`load`] does after reading the file; the fuzz target's entry.)
pub fn from_source(source: Source, dir: PathBuf) -> Result<Experiment, Diagnostics> {
    let name = source.file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "experiment".into());
    let mut reads = Reads::new(dir);
    reads.record(source.file.clone());
    let dir = reads.fresh();
    let parsed = parse(&source);
    let mut found = parsed.diagnostics.clone();
    let mut variants = Vec::new();
    if let Some(manifest) = &parsed.manifest {
        let tree = tree::LazyTree::new(&source.text);
        let (v, checked) = check(&source, &tree, &mut reads, manifest, &parsed.left_out);
        found.extend(checked.into_iter().filter(|d| !parsed.is_consequence(d, tree.get())));
        variants = v;
    }
    match (parsed.manifest, found.is_empty()) {
        (Some(manifest), true) => Ok(Experiment { name, source, manifest, variants, reads: reads.paths(), dir }),
        _ => {
            // Whole-file problems first, then in the order of the file.
            found.sort_by_key(|d| (d.line, d.column));
            found.dedup();
            Err(Diagnostics(found))
        }
    }
}

/// Runs every section's checks on the manifest and on each sweep variant (the entries at
/// `left_out` were left out after schema errors); returns the variants and every problem.
fn check(source: &Source, tree: &tree::LazyTree, reads: &mut Reads, manifest: &Manifest, left_out: &[String]) -> (Vec<Variant>, Vec<Diagnostic>) {
    let spectra: Vec<&str> = manifest.spectra.keys().map(String::as_str).collect();
    let mut cx = CheckCx::new(source, tree, reads, spectra.clone()).leaving_out(left_out);
    check::check_sections(manifest, &mut cx);
    let mut found = cx.into_diagnostics();
    let mut variants = Vec::new();
    let sweep = manifest.sweep.clone().unwrap_or_default();
    // A sweep into an entry that was left out would only repeat that entry's error, and
    // one whose own check failed (reported above) has no variants to check.
    let into_left_out = sweep.params.iter().any(|p| left_out.iter().any(|l| tree::is_within(&p.path.value, l) || tree::is_within(l, &p.path.value)));
    let mut sweep_cx = CheckCx::new(source, tree, reads, Vec::new());
    sweep.check(&mut sweep_cx);
    if into_left_out || !sweep_cx.into_diagnostics().is_empty() {
        return (variants, found);
    }
    let points = if sweep.params.is_empty() { vec![sweep::Point { values: Vec::new() }] } else { sweep.points().unwrap_or_default() };
    let base = serde_json::to_value(manifest).expect("a manifest always serialises to JSON");
    let swept: Vec<String> = sweep.params.iter().map(|p| p.path.value.clone()).collect();
    let base_messages: Vec<String> = found.iter().map(|d| d.message.clone()).collect();
    for point in points {
        match apply(source, manifest, &sweep, &base, &point) {
            Ok(variant) if point.values.is_empty() => variants.push(variant),
            Ok(variant) => {
                let mut cx = CheckCx::new(source, tree, reads, spectra.clone()).leaving_out(left_out).sweeping(swept.clone());
                check::check_sections(&variant.manifest, &mut cx);
                for mut d in cx.into_diagnostics() {
                    // The same problem as in the manifest itself is reported once, there.
                    if base_messages.contains(&d.message) {
                        continue;
                    }
                    // A variant's own values carry no position: point at the sweep key.
                    if d.line == 0 {
                        let at = sweep.params[0].path.referenced;
                        d = source.at_location(&at, format!("with {}: {}", point.label(), d.message));
                    }
                    if !found.contains(&d) {
                        found.push(d);
                    }
                }
                variants.push(variant);
            }
            Err(d) => {
                if !found.contains(&d) {
                    found.push(d);
                }
            }
        }
    }
    (variants, found)
}

/// The manifest with `point` applied, or a diagnostic at the sweep key that does not fit.
fn apply(source: &Source, manifest: &Manifest, sweep: &sweep::SweepSection, base: &serde_json::Value, point: &sweep::Point) -> Result<Variant, Diagnostic> {
    if point.values.is_empty() {
        return Ok(Variant { point: point.clone(), manifest: manifest.clone() });
    }
    let mut doc = base.clone();
    for ((path, value), param) in point.values.iter().zip(&sweep.params) {
        sweep::set_path(&mut doc, path, value.clone()).map_err(|e| source.at_location(&param.path.referenced, format!("cannot sweep `{path}`: {e}")))?;
    }
    let mut variant: Manifest = serde_json::from_value(doc).map_err(|e| {
        let at = sweep.params[0].path.referenced;
        source.at_location(&at, format!("with {}: the swept value does not fit: {e}", point.label()))
    })?;
    variant.sweep = None;
    Ok(Variant { point: point.clone(), manifest: variant })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load_text(text: &str) -> Result<Experiment, Diagnostics> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("e.yaml");
        std::fs::write(&path, text).unwrap();
        load(&path).map_err(|mut d| {
            d.0.iter_mut().for_each(|d| d.file = "e.yaml".into());
            d
        })
    }

    #[test]
    fn minimal_manifest_loads() {
        let e = load_text("version: 1\n").unwrap();
        assert_eq!(e.name, "e");
        assert_eq!(e.variants.len(), 1);
    }

    #[test]
    fn unknown_key_points_at_it_with_suggestion() {
        let d = load_text("version: 1\nreprot: {}\n").unwrap_err();
        assert_eq!(d.0.len(), 1);
        assert_eq!((d.0[0].line, d.0[0].column), (2, 1));
        assert!(d.0[0].message.contains("did you mean `report`"), "{}", d.0[0].message);
    }

    #[test]
    fn schema_errors_in_separate_entries_are_all_reported() {
        let d = load_text("version: x\nfoo: 1\nreport:\n  titel: t\n  include: 3\ndescription: ok\n").unwrap_err();
        let at: Vec<(u64, u64)> = d.0.iter().map(|d| (d.line, d.column)).collect();
        assert_eq!(at, [(1, 10), (2, 1), (4, 3), (5, 12)], "{d}");
        let d = load_text("version: 1\nreport: {\nfoo: 1\n").unwrap_err();
        assert_eq!(d.0.len(), 1, "a syntax error ends the list: {d}");
    }

    #[test]
    fn all_check_errors_are_reported() {
        let d = load_text("version: 2\nreport:\n  include: [missing.png, notes.txt]\n").unwrap_err();
        assert_eq!(d.0.len(), 3, "{d}");
    }

    #[test]
    fn sweep_expands_and_bad_path_points_at_key() {
        let e = load_text("version: 1\nsweep:\n  description: [a, b]\n").unwrap();
        assert_eq!(e.variants.len(), 2);
        assert_eq!(e.variants[1].manifest.description.as_deref(), Some("b"));
        let d = load_text("version: 1\nsweep:\n  descriptoin: [a, b]\n").unwrap_err();
        assert_eq!((d.0[0].line, d.0[0].column), (3, 3), "{d}");
        assert!(d.0[0].message.contains("did you mean `description`"), "{d}");
    }

    #[test]
    fn hostile_inputs_give_errors_not_panics() {
        for text in ["", "\u{0}\u{1}", "[[[[[[[[[[", &"[".repeat(100_000), &"a:\n ".repeat(5000), "version: 1\nversion: 1\n", "*x", "version: !!binary AAAA"] {
            assert!(load_text(text).is_err(), "{text:.20}");
        }
    }
}
