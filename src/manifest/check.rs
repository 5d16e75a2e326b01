//! Checks after parsing: how each manifest section reports problems that serde cannot see
//! (a missing file, an unknown spectrum name, a value out of range) at the line they come
//! from.
//!
//! # How a section owner uses it
//!
//! Implement [`Check`] for the section type and add one line to [`check_sections`]. Point
//! at a value wrapped in [`serde_saphyr::Spanned`] with [`CheckCx::error`], or at any value
//! by its key path with [`CheckCx::error_path`] (found in the manifest's text, so the
//! schema need not wrap it):
//!
//! ```ignore
//! impl Check for RenderSection {
//!     fn check(&self, cx: &mut CheckCx) {
//!         cx.at_least("render.spp", self.spp, 1);               // else an error at it
//!         if let Some(path) = cx.file(&self.mesh) { /* exists; resolved and recorded */ }
//!         cx.spectrum_ref(&self.illuminant);                     // names a `spectra:` entry
//!         if self.width % 2 == 1 { cx.error_path("render.width", "width must be even"); }
//!     }
//! }
//! ```
//!
//! Checks never stop at the first problem: every call records its diagnostic in the
//! [`CheckCx`] and returns, so one `photomatch validate` lists all of them. Nothing runs and
//! nothing is written to the cache while any diagnostic exists.
//!
//! A check may rely on everything the checks before it established: the stage planners
//! run only on a manifest whose checks all passed, and must not fail on anything a user
//! wrote (`src/stages/mod.rs`).
//!
//! # Reads
//!
//! A check reads files only through [`CheckCx::reads`] ([`CheckCx::file`] and the spectrum
//! loader use it): it resolves a manifest-relative path and records it, so that the
//! experiment's [`reads`](super::Experiment::reads) list everything validation depended on.
//! The manifest's directory is not exposed (see [`super::reads`]).
//!
//! # Entries left out
//!
//! An entry with a schema error is left out of the manifest the checks see (see
//! [`super::parse`]); what follows from its absence is not news. [`CheckCx::spectrum_ref`]
//! accepts the name of a spectrum that was left out, and a check that needs another section
//! asks [`CheckCx::left_out`] before saying it is missing.

use std::collections::BTreeMap;
use std::fmt::Display;
use std::path::{Path, PathBuf};

use serde_saphyr::{Location, Spanned};

use super::Manifest;
use super::diagnostics::{Diagnostic, Source, did_you_mean};
use super::reads::Reads;
use super::tree::{Kind, LazyTree, is_within};
use crate::spectrum::{Sensitivities, Spectrum};

/// A manifest section (or any part of one) that can check itself.
pub trait Check {
    /// Records every problem found through `cx`.
    fn check(&self, cx: &mut CheckCx);
}

/// Largest side of an image (rendered or synthetic), in pixels.
pub const MAX_IMAGE_SIDE: u64 = 16_384;

/// Most pixels of an image (rendered or synthetic): 16.8 million, e.g. 4096 × 4096. A
/// render keeps about 250 bytes per pixel at once (the film's six channel means and the
/// variance, the per-tile sums, the EXR layers, the previews), so this bounds a render's
/// buffers near 4 GB; a synthetic photograph keeps less.
pub const MAX_IMAGE_PIXELS: u64 = 1 << 24;

/// The magnitudes an emission, intensity or exposure factor may have. A pixel is the factor
/// times sums of order 1e5 at most (luminance is K_m ∫L ȳ dλ, about 683 × 100 nm per unit
/// radiance, and camera raw is of the same order) and down to 1e-3 or so (a dim corner of a
/// dark material), and σ is of the pixel's order (the film stores σ, not σ²): factors within
/// 1e±30 keep both inside f32's 1.2e-38 … 3.4e38 with about 1e3 to spare above and 1e5
/// below, where 1e300 (all +Inf in f32) or 1e-300 (all 0) would write an image that no
/// longer holds what the f64 film held.
pub const REPRESENTABLE_SCALE: std::ops::RangeInclusive<f64> = 1e-30..=1e30;

/// What a check sees: the manifest's text (to quote lines and find key paths), the reads
/// so far, the spectra defined (and loaded, when they load), and the diagnostics so far.
pub struct CheckCx<'a> {
    source: &'a Source,
    tree: &'a LazyTree<'a>,
    reads: &'a mut Reads,
    spectra: Vec<&'a str>,
    loaded: BTreeMap<String, Spectrum>,
    left_out: &'a [String],
    swept: Vec<String>,
    diagnostics: Vec<Diagnostic>,
}

impl<'a> CheckCx<'a> {
    /// A context for the manifest `source` (its key paths found in `tree`, its text's),
    /// reading through `reads`, that defines `spectra`.
    pub fn new(source: &'a Source, tree: &'a LazyTree<'a>, reads: &'a mut Reads, spectra: Vec<&'a str>) -> Self {
        CheckCx { source, tree, reads, spectra, loaded: BTreeMap::new(), left_out: &[], swept: Vec::new(), diagnostics: Vec::new() }
    }

    /// The same context for a manifest from which the entries at `paths` were left out
    /// after schema errors.
    pub fn leaving_out(mut self, paths: &'a [String]) -> Self {
        self.left_out = paths;
        self
    }

    /// The same context for a sweep variant: values at or under `paths` were set by the
    /// sweep, so they are not where the manifest's text has them. An error about one is
    /// left without a place (the caller points it at the sweep).
    pub fn sweeping(mut self, paths: Vec<String>) -> Self {
        self.swept = paths;
        self
    }

    /// Records an error at the place `at` was written.
    pub fn error<T>(&mut self, at: &Spanned<T>, message: impl Into<String>) {
        self.error_at(&at.referenced, message);
    }

    /// Records an error at a location.
    pub fn error_at(&mut self, at: &Location, message: impl Into<String>) {
        self.diagnostics.push(self.source.at_location(at, message));
    }

    /// Records an error at the value written at key path `path` (`render.resolution`), or
    /// at the nearest enclosing entry that was written (a default value has no place). A
    /// mapping is pointed at by its key.
    pub fn error_path(&mut self, path: &str, message: impl Into<String>) {
        let at = self.place(path);
        self.error_at(&at, message);
    }

    /// Where `path` was written, as [`CheckCx::error_path`] points at it.
    pub fn place(&self, path: &str) -> Location {
        if self.swept.iter().any(|s| is_within(path, s) || is_within(s, path)) {
            return Location::UNKNOWN;
        }
        match self.tree.get().and_then(|t| t.nearest(path)) {
            Some(e) if e.kind == Kind::Mapping => e.key.unwrap_or(e.value),
            Some(e) => e.value,
            None => Location::UNKNOWN,
        }
    }

    /// The reads of this check, for loaders that take them.
    pub fn reads(&mut self) -> &mut Reads {
        self.reads
    }

    /// Resolves a path written in the manifest (relative to the manifest's directory),
    /// records it and checks that it is a file; records an error at it and returns `None`
    /// if it is not.
    pub fn file<P: AsRef<Path>>(&mut self, path: &Spanned<P>) -> Option<PathBuf> {
        self.file_at(&path.value, &path.referenced)
    }

    /// [`CheckCx::file`] for a path with its place given apart.
    pub fn file_at(&mut self, path: impl AsRef<Path>, at: &Location) -> Option<PathBuf> {
        match self.reads.file(path) {
            Ok(full) => Some(full),
            Err(e) => {
                self.error_at(at, e);
                None
            }
        }
    }

    /// Reads the camera sensitivities CSV at `file` (`path` names the entry in messages);
    /// records an error at it if it is missing or unreadable.
    pub fn sensitivities(&mut self, file: &Spanned<String>, path: &str) -> Option<Sensitivities> {
        let full = self.file(file)?;
        match Sensitivities::read_csv(&full) {
            Ok(s) => Some(s),
            Err(e) => {
                self.error(file, format!("{path}: {e:#}"));
                None
            }
        }
    }

    /// Checks that `name` is defined in the manifest's `spectra:` section; records an error
    /// with the closest defined name otherwise. Returns whether it is defined. A spectrum
    /// left out after a schema error counts as defined (its error is already reported).
    pub fn spectrum_ref(&mut self, name: &Spanned<String>) -> bool {
        if self.spectra.contains(&name.value.as_str()) {
            return true;
        }
        if self.left_out(&format!("spectra.{}", name.value)) {
            return false;
        }
        let hint = did_you_mean(&name.value, self.spectra.iter().copied());
        let defined = if self.spectra.is_empty() { "none are defined".to_string() } else { format!("defined: {}", self.spectra.join(", ")) };
        self.error(name, format!("unknown spectrum `{}`{hint}; add it to `spectra:` ({defined})", name.value));
        false
    }

    /// Keeps a spectrum that loaded, for later checks ([`CheckCx::spectrum`]).
    pub fn keep_spectrum(&mut self, name: &str, spectrum: Spectrum) {
        self.loaded.insert(name.to_string(), spectrum);
    }

    /// The named spectrum, if it is defined and loaded (else its error is reported already).
    pub fn spectrum(&self, name: &str) -> Option<&Spectrum> {
        self.loaded.get(name)
    }

    /// Whether the entry at `path`, or one enclosing it, was left out after a schema error:
    /// a check that finds it missing says nothing.
    pub fn left_out(&self, path: &str) -> bool {
        self.left_out.iter().any(|l| is_within(path, l))
    }

    /// Checks that the value at `path` is at least `min`; records an error otherwise.
    pub fn at_least<T: PartialOrd + Display>(&mut self, path: &str, value: T, min: T) -> bool {
        if value >= min {
            return true;
        }
        self.error_path(path, format!("{path} = {value}; it must be {min} or more"));
        false
    }

    /// Checks that the float at `path` is positive and finite (NaN and infinities are
    /// reported once, for every field, by [`check_sections`]).
    pub fn positive(&mut self, path: &str, value: f64) -> bool {
        if value > 0.0 && value.is_finite() {
            return true;
        }
        if value.is_finite() {
            self.error_path(path, format!("{path} = {value}; it must be positive"));
        }
        false
    }

    /// Checks that the float at `path` is ≥ 0 and finite (as [`CheckCx::positive`]).
    pub fn non_negative(&mut self, path: &str, value: f64) -> bool {
        if value >= 0.0 && value.is_finite() {
            return true;
        }
        if value.is_finite() {
            self.error_path(path, format!("{path} = {value}; it must be 0 or more"));
        }
        false
    }

    /// Checks that a non-zero factor at `path` on a render's light or exposure lies within
    /// [`REPRESENTABLE_SCALE`] in magnitude, so that the image it gives fits the EXR's f32
    /// pixels (0 and non-finite values are the other checks' to report).
    pub fn representable_scale(&mut self, path: &str, value: f64) -> bool {
        if value == 0.0 || !value.is_finite() || REPRESENTABLE_SCALE.contains(&value.abs()) {
            return true;
        }
        let (lo, hi) = (REPRESENTABLE_SCALE.start(), REPRESENTABLE_SCALE.end());
        self.error_path(
            path,
            format!("{path} = {value:e}; the image it gives would not fit the EXR's 32-bit floats (about 1.2e-38 to 3.4e38): give a factor between {lo:e} and {hi:e}"),
        );
        false
    }

    /// Checks that the list at `path` has an entry.
    pub fn not_empty<T>(&mut self, path: &str, list: &[T], what: &str) -> bool {
        if !list.is_empty() {
            return true;
        }
        self.error_path(path, format!("{path} is empty; it needs {what}"));
        false
    }

    /// Checks an image size `[width, height]` at `path` against [`MAX_IMAGE_SIDE`] and
    /// [`MAX_IMAGE_PIXELS`], and that it has pixels; `min` is the smallest usable size.
    pub fn image_size(&mut self, path: &str, [w, h]: [u64; 2], min: [u64; 2]) -> bool {
        // Checked arithmetic: the sides may be anything up to u64::MAX.
        let pixels = w.checked_mul(h);
        let why = if w < min[0] || h < min[1] {
            format!("is too small; it must be {} × {} or more", min[0], min[1])
        } else if w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE || pixels.is_none_or(|p| p > MAX_IMAGE_PIXELS) {
            format!(
                "is too large: an image may have {MAX_IMAGE_SIDE} pixels a side and {MAX_IMAGE_PIXELS} pixels (4096 × 4096) in all, so that its buffers (about 250 bytes a pixel for a render) fit in memory"
            )
        } else {
            return true;
        };
        self.error_path(path, format!("{path} {w} × {h} {why}"));
        false
    }

    /// The diagnostics recorded so far.
    pub fn into_diagnostics(self) -> Vec<Diagnostic> {
        self.diagnostics
    }
}

/// Checks every section of a parsed manifest, and what sections need of each other. The one
/// place that knows which sections have checks: a section owner adds a line here when their
/// section implements [`Check`].
pub fn check_sections(manifest: &Manifest, cx: &mut CheckCx) {
    if manifest.version.value != 1 {
        cx.error(&manifest.version, format!("unsupported manifest version {}; this photomatch reads `version: 1`", manifest.version.value));
    }
    // Every number must be finite: no field allows NaN or an infinity (and both would reach
    // a stage's key as JSON `null`).
    for (path, value) in super::floats::non_finite(manifest) {
        cx.error_path(&path, format!("{path} = {value}; every number in a manifest must be finite"));
    }
    for (name, spectrum) in &manifest.spectra {
        spectrum.check_named(name, cx);
    }
    if let Some(study) = &manifest.spectral_resolution {
        study.check(cx);
    }
    if let Some(study) = &manifest.convergence {
        study.check(cx);
    }
    if let Some(camera) = &manifest.camera {
        camera.check(cx);
        if let super::camera::CameraSection::From(stage) = camera
            && stage.value == "calibrate"
            && manifest.calibrate.is_none()
            && !cx.left_out("calibrate")
        {
            cx.error(stage, "`camera: {from: calibrate}` needs a `calibrate:` section in this manifest");
        }
    }
    if let Some(photograph) = &manifest.photograph {
        photograph.check(cx);
        if let Some(scene) = &photograph.scene {
            scene.check_with(manifest, cx);
        }
    }
    if let Some(calibrate) = &manifest.calibrate {
        calibrate.check_with(manifest.photograph.as_ref(), cx);
        if matches!(calibrate.photos, super::calibrate::PhotoSource::Photograph) && manifest.photograph.is_none() && !cx.left_out("photograph") {
            cx.error_path("calibrate.photos", "`photos: photograph` needs a `photograph:` section in this manifest");
        }
    }
    if let Some(accuracy) = &manifest.calibration_accuracy {
        accuracy.check(cx);
    }
    if let Some(scene) = &manifest.scene {
        scene.check(cx);
    }
    if let Some(render) = &manifest.render {
        render.check(cx);
        if manifest.scene.is_none() && !cx.left_out("scene") {
            cx.error_path("render", "`render:` needs a `scene:` section to render");
        }
        if manifest.camera.is_none() && !cx.left_out("camera") {
            cx.error_path("render", "`render:` needs a `camera:` section giving the sensitivities (e.g. `camera: {csv: {file: ../data/cameras/NAME.csv}}`)");
        }
    }
    if let Some(compare) = &manifest.compare {
        compare.check_with(manifest, cx);
    }
    if let Some(sweep) = &manifest.sweep {
        sweep.check(cx);
    }
    if let Some(fit) = &manifest.fit {
        fit.check_with(manifest, cx);
    }
    if let Some(report) = &manifest.report {
        report.check(cx);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize)]
    struct Section {
        illuminant: Spanned<String>,
        spp: Spanned<u32>,
        mesh: Spanned<PathBuf>,
    }

    #[test]
    fn each_helper_records_a_located_error_and_all_are_kept() {
        let text = "illuminant: D6500\nspp: 0\nmesh: no/such.obj\nsize: [100000, 100000]\nwide: [4294967295, 1]\n";
        let s: Section = serde_saphyr::from_str(&text.lines().take(3).collect::<Vec<_>>().join("\n")).unwrap();
        let source = Source { file: "e.yaml".into(), text: text.into() };
        let tree = LazyTree::new(text);
        let mut reads = Reads::new(".".into());
        let mut cx = CheckCx::new(&source, &tree, &mut reads, vec!["D65", "A"]);
        assert!(!cx.spectrum_ref(&s.illuminant));
        assert!(!cx.at_least("spp", s.spp.value, 1));
        assert_eq!(cx.file(&s.mesh), None);
        assert!(!cx.image_size("size", [100_000, 100_000], [1, 1]));
        assert!(!cx.image_size("wide", [4_294_967_295, 1], [1, 1]));
        assert!(!cx.image_size("size", [0, 16], [1, 1]));
        assert!(cx.image_size("size", [4096, 4096], [1, 1]));
        let d = cx.into_diagnostics();
        let at: Vec<(u64, u64)> = d.iter().map(|d| (d.line, d.column)).collect();
        assert_eq!(at, [(1, 13), (2, 6), (3, 7), (4, 7), (5, 7), (4, 7)]);
        assert_eq!(d[0].message, "unknown spectrum `D6500` (did you mean `D65`?); add it to `spectra:` (defined: D65, A)");
        assert_eq!(d[1].message, "spp = 0; it must be 1 or more");
        assert!(d[3].message.starts_with("size 100000 × 100000 is too large: an image may have 16384 pixels a side and 16777216 pixels"), "{}", d[3].message);
        assert!(d[4].message.starts_with("wide 4294967295 × 1 is too large"), "{}", d[4].message);
        assert_eq!(d[5].message, "size 0 × 16 is too small; it must be 1 × 1 or more");
        assert_eq!(reads.paths(), [PathBuf::from("./no"), PathBuf::from("./no/such.obj")], "the missing file and the directory listed for a hint");
    }

    #[test]
    fn too_many_pixels_is_too_large_even_within_the_side_limit() {
        let source = Source { file: "e.yaml".into(), text: "size: [16384, 16384]\n".into() };
        let tree = LazyTree::new(&source.text);
        let mut reads = Reads::new(".".into());
        let mut cx = CheckCx::new(&source, &tree, &mut reads, vec![]);
        assert!(!cx.image_size("size", [16_384, 16_384], [1, 1]));
        assert!(cx.image_size("size", [16_384, 1024], [1, 1]));
        assert!(cx.into_diagnostics()[0].message.contains("is too large"));
    }

    #[test]
    fn non_finite_values_fail_every_range_and_are_the_finite_checks_to_report() {
        let source = Source { file: "e.yaml".into(), text: "gain: -1\n".into() };
        let tree = LazyTree::new(&source.text);
        let mut reads = Reads::new(".".into());
        let mut cx = CheckCx::new(&source, &tree, &mut reads, vec![]);
        assert!(!cx.positive("gain", f64::NAN) && !cx.non_negative("gain", f64::NEG_INFINITY) && !cx.positive("gain", f64::INFINITY));
        assert!(!cx.non_negative("gain", -1.0));
        let d = cx.into_diagnostics();
        assert_eq!((d.len(), d[0].message.as_str()), (1, "gain = -1; it must be 0 or more"));
    }

    #[test]
    fn left_out_spectra_and_swept_values_say_nothing_wrong() {
        let text = "a: {b: 1}\nname: lamp\n";
        let source = Source { file: "e.yaml".into(), text: text.into() };
        let tree = LazyTree::new(text);
        let name: Spanned<String> = Spanned::new("lamp".into(), Location::UNKNOWN, Location::UNKNOWN);
        let mut reads = Reads::new(".".into());
        let left_out = vec!["spectra.lamp".to_string()];
        let cx = CheckCx::new(&source, &tree, &mut reads, vec![]).leaving_out(&left_out).sweeping(vec!["a.b".into()]);
        assert_eq!(cx.place("a.b"), Location::UNKNOWN);
        assert_eq!(cx.place("a"), Location::UNKNOWN, "a value holding a swept one");
        assert_eq!(cx.place("name").line(), 2);
        let mut cx = cx;
        assert!(!cx.spectrum_ref(&name));
        assert!(cx.into_diagnostics().is_empty());
    }
}
