//! A `chart:` object of `scene.objects`: a ColorChecker Classic (geometry in
//! [`crate::render::chart`]) with its patches' reflectances, placed by its board's centre, the
//! direction its face looks towards and the direction of its top edge.
//!
//! ```yaml
//! objects:
//!   - name: chart                   # its parts are chart.patch_01 … chart.patch_24, chart.board
//!     chart:
//!       set: ohta                   # or babelcolor; or csv: FILE; or spectra: [24 names]
//!       position: [0, 0.25, 0]      # the board's centre, in the scene's units
//!       normal: [0, 0, -1]          # the face looks towards −z
//!       up: [0, 1, 0]               # dark skin … bluish green is the top edge
//!       board: 0.03                 # optional: a constant or a name from `spectra:`
//!     transform: {rotate: {axis: [0, 1, 0], degrees: 20}}   # optional, applied after placing
//! ```
//!
//! The reflectances come from one of: `set`, a set the binary carries (as the calibration's
//! `chart:`, [`ChartSet`]); `csv`, a file (relative to the manifest) with `wavelength_nm` and
//! 24 reflectance columns in patch order, dark skin first, whatever their names; or `spectra`,
//! 24 names from `spectra:` in that order. The board is Lambertian too; by default it is the
//! chart's own black patch (24, black 2, about 3 %) at half its reflectance: a near-black
//! neutral of the chart's own inks (we have no measurement of a board), darker than patch 24
//! so that the black patch stays distinct from the board in a render. Give `board:` when you
//! have its reflectance. Each part becomes an ordinary object with a Lambertian material of
//! the same name, at plan time ([`ChartSpec::parts`]).

use std::path::Path;

use glam::DVec3;
use serde::{Deserialize, Serialize};
use serde_saphyr::{Location, Spanned};

use super::check::{Check, CheckCx};
use super::material::{MaterialSpec, SpectrumValue};
use super::reads::Reads;
use crate::render::chart::{ChartPose, PATCHES, board_name, patch_name};
use crate::render::materials::Material;
use crate::spectrum::csv::CsvTable;
use crate::spectrum::{ChartSet, Spectrum};

/// The board's reflectance when `board:` is not given, as a factor on the black patch's.
pub const DEFAULT_BOARD_FACTOR: f64 = 0.5;

/// A ColorChecker Classic in the scene.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ChartSpec {
    /// A reflectance set the binary carries (or give `csv` or `spectra`).
    #[serde(default)]
    pub set: Option<ChartSet>,
    /// A CSV file of `wavelength_nm` and the 24 patches' reflectances in patch order.
    #[serde(default)]
    pub csv: Option<Spanned<String>>,
    /// The 24 patches' reflectances, names from `spectra:` in patch order.
    #[serde(default)]
    pub spectra: Option<Spanned<Vec<Spanned<String>>>>,
    /// The board's reflectance (default: half the black patch's).
    #[serde(default)]
    pub board: Option<Spanned<SpectrumValue>>,
    /// The board's centre, in the scene's units.
    pub position: [f64; 3],
    /// The direction the chart's face looks towards.
    pub normal: Spanned<[f64; 3]>,
    /// The direction of the chart's top edge (dark skin … bluish green); only its part
    /// perpendicular to `normal` counts.
    pub up: Spanned<[f64; 3]>,
}

/// One part of a chart: a patch or the board, as an object of its own.
#[derive(Debug, Clone, PartialEq)]
pub struct ChartPart {
    /// Its object name (`chart.patch_01`, `chart.board`), also its material's name.
    pub name: String,
    /// The quad's corners in scene units: top left, top right, bottom right, bottom left.
    pub corners: [[f64; 3]; 4],
    /// Its Lambertian material.
    pub material: Material,
}

/// The `chart:` of `photograph:` and `calibrate:`: a reflectance set the binary carries, or
/// the user's own chart measured (`{csv: FILE}`, relative to the manifest, columns as a
/// scene chart's `csv`, checked like every reflectance table: FILE:LINE errors for one row,
/// wavelengths out of order, negative values; a warning for values above 1).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ChartSource {
    /// [`ChartSet::Ohta`].
    Ohta,
    /// [`ChartSet::Babelcolor`].
    Babelcolor,
    /// A CSV of `wavelength_nm` and the 24 patches' measured reflectances in patch order.
    Csv(Spanned<String>),
}

impl ChartSource {
    /// The 24 reflectances in patch order; a CSV is resolved and recorded through `reads`.
    pub fn reflectances(&self, reads: &mut Reads) -> Result<Vec<Spectrum>, String> {
        let set = match self {
            ChartSource::Ohta => ChartSet::Ohta,
            ChartSource::Babelcolor => ChartSet::Babelcolor,
            ChartSource::Csv(file) => return csv_reflectances(&reads.file(&file.value)?),
        };
        Ok(set.patches().iter().map(|p| p.reflectance.clone()).collect())
    }

    /// Checks a CSV chart where it is written (`what` names the section).
    pub fn check(&self, what: &str, cx: &mut CheckCx) {
        if let ChartSource::Csv(file) = self
            && let Some(path) = cx.file(file)
            && let Err(e) = csv_reflectances(&path)
        {
            cx.error(file, format!("{what}.chart: {e}"));
        }
    }
}

/// The reflectance columns of a chart CSV, in file order; an error says what is wrong with
/// the file.
fn csv_reflectances(path: &Path) -> Result<Vec<Spectrum>, String> {
    let table = CsvTable::read(path).map_err(|e| e.to_string())?;
    let columns: Vec<&str> = table.column_names().collect();
    if columns.len() != PATCHES {
        return Err(format!(
            "{} has {} reflectance columns; a ColorChecker Classic needs {PATCHES}, one per patch in order (dark skin … black) after `wavelength_nm`",
            path.display(),
            columns.len()
        ));
    }
    columns.iter().map(|c| table.reflectance(c).map(|r| r.spectrum).map_err(|e| e.to_string())).collect()
}

/// A Lambertian material spec for a reflectance written at `at`, so that a chart's values are
/// checked and resolved exactly as a material's.
fn lambertian(reflectance: Spanned<SpectrumValue>) -> MaterialSpec {
    MaterialSpec::Lambertian { reflectance }
}

/// A patch named by a `spectra:` entry.
fn named(name: &Spanned<String>) -> MaterialSpec {
    lambertian(Spanned { value: SpectrumValue::Named(name.value.clone()), referenced: name.referenced, defined: name.defined })
}

impl ChartSpec {
    /// Checks the chart written at key path `at` (`scene.objects.3.chart`) of the object
    /// `name`: one source of reflectances, 24 of them, each a reflectance; the board's; and a
    /// pose (a normal, an `up` off it). Non-finite numbers are reported for every field.
    pub fn check(&self, at: &str, name: &str, cx: &mut CheckCx) {
        let given = [self.set.is_some(), self.csv.is_some(), self.spectra.is_some()].iter().filter(|g| **g).count();
        let left_out = ["set", "csv", "spectra"].iter().any(|k| cx.left_out(&format!("{at}.{k}")));
        if given != 1 && !left_out {
            let what = if given == 0 { "gives no reflectances" } else { "gives more than one of `set`, `csv` and `spectra`" };
            cx.error_path(at, format!("{name}: the chart {what}; give one: `set: ohta` (or babelcolor), `csv: FILE` or `spectra: [24 names]`"));
        }
        if let Some(csv) = &self.csv
            && let Some(path) = cx.file(csv)
            && let Err(e) = csv_reflectances(&path)
        {
            cx.error(csv, format!("{name}: {e}"));
        }
        if let Some(spectra) = &self.spectra {
            if spectra.value.len() != PATCHES {
                let n = spectra.value.len();
                cx.error(
                    spectra,
                    format!("{name}: {n} spectra; a ColorChecker Classic has {PATCHES} patches: name one reflectance per patch, dark skin … black, in order"),
                );
            }
            for s in &spectra.value {
                named(s).check(cx);
            }
        }
        if let Some(board) = &self.board {
            lambertian(board.clone()).check(cx);
        }
        let finite = |v: &[f64; 3]| v.iter().all(|x| x.is_finite());
        if finite(&self.position)
            && finite(&self.normal.value)
            && finite(&self.up.value)
            && let Err(e) = self.pose(1.0)
        {
            let at = if self.normal.value == [0.0; 3] { &self.normal } else { &self.up };
            cx.error(at, format!("{name}: {e}"));
        }
    }

    /// The chart's pose in a scene of `metres_per_unit`.
    fn pose(&self, metres_per_unit: f64) -> Result<ChartPose, crate::render::chart::PoseError> {
        ChartPose::new(DVec3::from(self.position), DVec3::from(self.normal.value), DVec3::from(self.up.value), metres_per_unit)
    }

    /// The chart `chart`'s 25 parts (patches 1 … 24, then the board) in a scene of
    /// `metres_per_unit`, named spectra looked up with `named_spectrum` and the CSV, if the
    /// chart has one, read from `csv` (resolved against the manifest's directory). Errors
    /// come with the place of the value they are about; a checked manifest gives none.
    pub fn parts(
        &self,
        chart: &str,
        metres_per_unit: f64,
        csv: Option<&Path>,
        named_spectrum: &mut dyn FnMut(&str) -> anyhow::Result<Spectrum>,
    ) -> Result<Vec<ChartPart>, (Location, String)> {
        let here = |s: &Spanned<[f64; 3]>| s.referenced;
        let pose = self.pose(metres_per_unit).map_err(|e| (here(&self.normal), format!("{chart}: {e}")))?;
        let reflectances: Vec<Spectrum> = match (&self.set, &self.spectra, csv) {
            (Some(set), _, _) => set.patches().iter().map(|p| p.reflectance.clone()).collect(),
            (None, Some(spectra), _) if spectra.value.len() == PATCHES => {
                spectra.value.iter().map(|s| named_spectrum(&s.value).map_err(|e| (s.referenced, format!("{chart}: {e:#}")))).collect::<Result<_, _>>()?
            }
            (None, None, Some(path)) => {
                let at = self.csv.as_ref().map_or(Location::UNKNOWN, |c| c.referenced);
                csv_reflectances(path).map_err(|e| (at, format!("{chart}: {e}")))?
            }
            _ => {
                return Err((here(&self.normal), format!("{chart}: give one of `set`, `csv` and `spectra:` with {PATCHES} names")));
            }
        };
        let board = match &self.board {
            Some(b) => lambertian(b.clone()).resolve(named_spectrum)?,
            None => Material::lambertian(reflectances[PATCHES - 1].scaled(DEFAULT_BOARD_FACTOR)),
        };
        let corners = |c: [DVec3; 4]| c.map(|p| p.to_array());
        let mut parts: Vec<ChartPart> = reflectances
            .into_iter()
            .enumerate()
            .map(|(i, r)| ChartPart { name: patch_name(chart, i + 1), corners: corners(pose.patch_corners(i + 1)), material: Material::lambertian(r) })
            .collect();
        parts.push(ChartPart { name: board_name(chart), corners: corners(pose.board_corners()), material: board });
        Ok(parts)
    }
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;
    use crate::manifest::{Source, from_source};
    use crate::render::chart::{BOARD_MM, PATCH_MM};

    fn fixtures() -> PathBuf {
        PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/manifests"))
    }

    /// `tests/manifests/chart.yaml` with `from` replaced by `to` (which must be there).
    fn edited(from: &str, to: &str) -> String {
        let text = std::fs::read_to_string(fixtures().join("chart.yaml")).unwrap();
        assert!(text.contains(from), "the fixture no longer has {from:?}");
        text.replacen(from, to, 1)
    }

    /// The diagnostics of a manifest text, as (line, column, message).
    fn diagnostics(text: &str) -> Vec<(u64, u64, String)> {
        match from_source(Source { file: "chart.yaml".into(), text: text.into() }, fixtures()) {
            Ok(_) => Vec::new(),
            Err(d) => d.0.into_iter().map(|d| (d.line, d.column, d.message)).collect(),
        }
    }

    /// The 1-based line of the first line of `text` containing `what`.
    fn line_of(text: &str, what: &str) -> u64 {
        text.lines().position(|l| l.contains(what)).unwrap() as u64 + 1
    }

    /// One error, on the line that contains `at`, whose message contains `want`.
    fn refused(from: &str, to: &str, at: &str, want: &str) {
        let text = edited(from, to);
        let d = diagnostics(&text);
        assert!(d.len() == 1 && d[0].0 == line_of(&text, at) && d[0].2.contains(want), "{to}: {d:#?}");
    }

    #[test]
    fn the_fixture_validates() {
        assert_eq!(diagnostics(&edited("set: ohta", "set: ohta")), []);
        assert_eq!(diagnostics(&edited("set: ohta", "set: babelcolor\n        board: 0.02")), []);
    }

    /// Each mistake in a chart is an error at the line where it is written.
    #[test]
    fn bad_charts_are_refused_where_written() {
        refused("set: ohta", "set: ohtaa", "set: ohtaa", "ohta");
        refused("position: [0, 0, 0]", "position: [0, .nan, 0]", "position:", "must be finite");
        refused("normal: [0, 0, -1]", "normal: [0, 0, 0]", "normal:", "the normal is zero");
        refused("up: [0, 1, 0]\n  view", "up: [0, 0, 2]\n  view", "up: [0, 0, 2]", "parallel to the normal");
        let dark = "  dark: {csv: {file: ../../data/colorchecker/colorchecker_classic_ohta_5nm.csv, column: dark_skin, outside: hold, reflectance: true}}\n";
        let names = |n: usize| vec!["dark"; n].join(", ");
        let text = edited("set: ohta", &format!("spectra: [{}]", names(23))).replace("  lamp: {cie: D65}\n", &format!("  lamp: {{cie: D65}}\n{dark}"));
        let d = diagnostics(&text);
        assert!(d.len() == 1 && d[0].0 == line_of(&text, "spectra: [dark") && d[0].2.contains("23 spectra; a ColorChecker Classic has 24 patches"), "{d:#?}");
        let text = edited("set: ohta", &format!("spectra: [{}]", names(24))).replace("  lamp: {cie: D65}\n", &format!("  lamp: {{cie: D65}}\n{dark}"));
        assert_eq!(diagnostics(&text), []);
        // A light's spectrum is not a reflectance, where it is named.
        let d = diagnostics(
            &edited("set: ohta", &format!("spectra: [{}, lamp]", names(23))).replace("  lamp: {cie: D65}\n", &format!("  lamp: {{cie: D65}}\n{dark}")),
        );
        assert!(d.len() == 1 && d[0].2.contains("outside [0, 1]"), "{d:#?}");
        refused(
            "set: ohta",
            "set: ohta\n        csv: ../../data/colorchecker/colorchecker_classic_ohta_5nm.csv",
            "chart:",
            "more than one of `set`, `csv` and `spectra`",
        );
        refused(
            "set: ohta",
            "csv: ../../data/cornell_box/reflectance_4nm.csv",
            "csv: ../../data/cornell",
            "has 3 reflectance columns; a ColorChecker Classic needs 24",
        );
        refused("set: ohta", "board: 0.02", "chart:", "gives no reflectances");
        refused("set: ohta", "set: ohta\n        board: 1.5", "board:", "reflectance = 1.5 is out of range");
        refused("      chart:\n", "      emission: {spectrum: lamp}\n      chart:\n", "emission: {spectrum: lamp}", "a chart does not emit");
        refused(
            "    - name: chart\n      chart:",
            "    - name: chart\n      material: white\n      chart:",
            "- name: chart",
            "give `shape:` and `material:`, or `chart:`",
        );
    }

    /// Quads by four corners: a non-planar or crossed quad is refused at its corners.
    #[test]
    fn bad_quads_are_refused_where_written() {
        refused("[-2000, 2000, -1000]]", "[-2000, 2000, -900]]", "corners:", "not in one plane");
        refused("[2000, 2000, -1000], [-2000, 2000, -1000]]", "[-2000, 2000, -1000], [2000, 2000, -1000]]", "corners:", "do not go round the quad in order");
        assert_eq!(diagnostics(&edited("{quad: {corners:", "{quad: {vertices:")), [], "the old key still reads");
    }

    /// The parts in a metres scene have the chart's real size; a CSV's columns are the
    /// patches in order; the default board is half the black patch.
    #[test]
    fn parts_have_real_sizes_in_any_unit_and_their_reflectances() {
        let spec: ChartSpec = serde_saphyr::from_str("{set: ohta, position: [0, 1, 2], normal: [1, 0, 0], up: [0, 0, 1]}").unwrap();
        let no_spectra = &mut |name: &str| -> anyhow::Result<Spectrum> { anyhow::bail!("no spectrum {name}") };
        for (metres, mm) in [(1.0, 1e3), (1e-3, 1.0)] {
            let parts = spec.parts("cc", metres, None, no_spectra).unwrap();
            assert_eq!(parts.len(), 25);
            let side = |p: &ChartPart, k: usize| DVec3::from(p.corners[k]).distance(DVec3::from(p.corners[(k + 1) % 4])) * mm;
            assert!((side(&parts[24], 0) - BOARD_MM[0]).abs() < 1e-9 && (side(&parts[24], 1) - BOARD_MM[1]).abs() < 1e-9);
            assert!((side(&parts[0], 0) - PATCH_MM).abs() < 1e-9 && (side(&parts[0], 1) - PATCH_MM).abs() < 1e-9);
            // Facing +x with +z up: the chart's plane is x = 0 (the patches just in front).
            assert!(parts.iter().flat_map(|p| p.corners).all(|c| c[0] >= 0.0 && c[0] * mm <= 0.5 + 1e-9));
        }
        let parts = spec.parts("cc", 1.0, None, no_spectra).unwrap();
        assert_eq!((parts[0].name.as_str(), parts[23].name.as_str(), parts[24].name.as_str()), ("cc.patch_01", "cc.patch_24", "cc.board"));
        let reflectance = |p: &ChartPart| match &p.material {
            Material::Lambertian { reflectance } => reflectance.eval(550.0),
            other => panic!("not Lambertian: {other:?}"),
        };
        let ohta = ChartSet::Ohta.patches();
        assert_eq!(reflectance(&parts[13]), ohta[13].reflectance.eval(550.0));
        assert_eq!(reflectance(&parts[24]), 0.5 * ohta[23].reflectance.eval(550.0));
        // The Ohta table itself as a user's CSV: the same 24 reflectances.
        let csv = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/data/colorchecker/colorchecker_classic_ohta_5nm.csv"));
        let spec: ChartSpec = serde_saphyr::from_str("{csv: x.csv, position: [0, 1, 2], normal: [1, 0, 0], up: [0, 0, 1]}").unwrap();
        let from_csv = spec.parts("cc", 1.0, Some(&csv), no_spectra).unwrap();
        assert!(from_csv.iter().zip(&parts).all(|(a, b)| a.corners == b.corners && reflectance(a) == reflectance(b)));
    }
}
