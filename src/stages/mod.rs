//! The stage kinds. Each module turns one manifest section into [`crate::stage::Stage`]s and
//! plans them into the DAG; adding a stage kind means one module here and one line in
//! [`PLANNERS`].
//!
//! [`plan_experiment`] plans one experiment: every sweep variant through every planner (the
//! plan deduplicates the stages variants share), then one [`report`] stage that depends on
//! everything planned for the experiment.

pub mod calibrate;
pub mod calibration_accuracy;
pub mod compare;
pub mod convergence;
pub mod photograph;
pub mod render;
pub mod report;
pub mod scene_photo;
pub mod spectral_resolution;

use std::collections::BTreeMap;
use std::path::PathBuf;

use crate::dag::{NodeId, PlanBuilder};
use crate::manifest::{Experiment, Manifest, Reads};
use crate::spectrum::Spectrum;

/// What a stage module sees while it plans: the manifest (one sweep variant of it), the
/// nodes planned before it, by role, so later stages can depend on them, and a way to
/// resolve the manifest's relative paths.
///
/// # Planning does not fail on user input
///
/// Planners run only on a manifest whose checks passed (`manifest::check`): a check for
/// everything a user can get wrong belongs in the section's `Check` impl, so that
/// `validate` reports it with every other problem. What error a planner still returns is
/// located: at a `Spanned` value ([`error_at`], [`located`]), or else at its section
/// ([`plan`] places it there).
///
/// # Reads
///
/// A planner does not see the manifest's directory. It turns a path written in the
/// manifest into one on disk with [`Planner::resolve`], or through a loader that takes
/// [`Planner::reads`] (spectra, camera directories), which records it; so
/// [`plan_experiment`] can list every file and directory planning looked at.
pub struct Planner<'a> {
    /// The manifest being planned (after sweep values were applied).
    pub manifest: &'a Manifest,
    /// The manifest as written, before any sweep value was applied (the scene photograph
    /// renders it: one photograph for every variant).
    pub written: &'a Manifest,
    /// The experiment's label: its name (the manifest's file stem), followed by the swept
    /// values for a sweep variant (`cornell[exponent=10]`). Stage labels start with it.
    pub experiment: &'a str,
    /// Where the stages go.
    pub builder: &'a mut PlanBuilder,
    /// Nodes planned so far by role (`"calibrate"`, `"render"`, ...).
    pub planned: BTreeMap<String, NodeId>,
    reads: &'a mut Reads,
}

impl Planner<'_> {
    /// A path written in the manifest, resolved against the manifest's directory and
    /// recorded as read.
    pub fn resolve(&mut self, path: impl AsRef<std::path::Path>) -> PathBuf {
        self.reads.resolve(path)
    }

    /// The reads of this plan, for loaders that resolve paths themselves.
    pub fn reads(&mut self) -> &mut Reads {
        self.reads
    }

    /// The named spectrum from the manifest's `spectra:` section, loaded and checked.
    pub fn spectrum(&mut self, name: &str) -> anyhow::Result<Spectrum> {
        let spec = self.manifest.spectra.get(name).ok_or_else(|| {
            let known: Vec<&str> = self.manifest.spectra.keys().map(String::as_str).collect();
            anyhow::anyhow!("no spectrum named {name:?} in `spectra:` (defined: {})", known.join(", "))
        })?;
        spec.resolve(self.reads)
    }

    /// Adds a stage under `role` (also its label's suffix) and remembers it for later stages.
    pub fn add(&mut self, role: &str, stage: Box<dyn crate::stage::Stage>, deps: Vec<(&str, NodeId)>) -> NodeId {
        let id = self.builder.add(format!("{}/{role}", self.experiment), stage, deps);
        self.planned.insert(role.to_string(), id);
        id
    }
}

/// A planning error at a place in the manifest; the CLI prints it as `FILE:LINE:COL` with
/// the offending line, like a schema error. Make one with [`error_at`] or [`located`].
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct LocatedError {
    /// Where in the manifest (1-based line and column).
    pub location: serde_saphyr::Location,
    /// What is wrong and what to do.
    pub message: String,
}

/// A planning error about a section as a whole, placed at the section by
/// [`plan_experiment`], which has the manifest's text.
#[derive(Debug, thiserror::Error)]
#[error("{section}: {message}")]
struct SectionError {
    section: &'static str,
    message: String,
}

/// An error pointing at `location` in the manifest.
pub fn error_at(location: serde_saphyr::Location, message: impl Into<String>) -> anyhow::Error {
    LocatedError { location, message: message.into() }.into()
}

/// For `map_err`: the error, prefixed with `what`, pointing at the manifest value `at`
/// (`p.spectrum(&name.value).map_err(located(&name, "lamp"))?`).
pub fn located<T>(at: &serde_saphyr::Spanned<T>, what: impl std::fmt::Display) -> impl FnOnce(anyhow::Error) -> anyhow::Error {
    let location = at.referenced;
    move |e| error_at(location, format!("{what}: {e:#}"))
}

/// One stage module's planning step: looks at its section, adds its stages (if any).
pub type PlanFn = fn(&mut Planner) -> anyhow::Result<()>;

/// Every stage module's planner with the section it plans, in dependency order (a planner
/// may use what earlier ones added to `Planner::planned`).
pub const PLANNERS: &[(&str, PlanFn)] = &[
    ("spectral_resolution", spectral_resolution::plan),
    ("photograph", photograph::plan),
    ("photograph", scene_photo::plan),
    ("calibrate", calibrate::plan),
    ("calibration_accuracy", calibration_accuracy::plan),
    ("render", render::plan),
    ("compare", compare::plan),
    ("convergence", convergence::plan),
];

/// Plans every stage a manifest without a sweep asks for: [`plan_variant`] of the manifest
/// as its own variant.
pub fn plan(manifest: &Manifest, reads: &mut Reads, experiment: &str, builder: &mut PlanBuilder) -> anyhow::Result<BTreeMap<String, NodeId>> {
    plan_variant(manifest, manifest, reads, experiment, builder)
}

/// Plans every stage one variant `manifest` of the manifest `written` asks for, resolving
/// its paths through `reads`. An error that a planner did not locate is placed at the
/// planner's section.
pub fn plan_variant(written: &Manifest, manifest: &Manifest, reads: &mut Reads, experiment: &str, builder: &mut PlanBuilder) -> anyhow::Result<BTreeMap<String, NodeId>> {
    let mut planner = Planner { manifest, written, experiment, builder, planned: BTreeMap::new(), reads };
    for &(section, step) in PLANNERS {
        step(&mut planner).map_err(|e| if e.is::<LocatedError>() { e } else { SectionError { section, message: format!("{e:#}") }.into() })?;
    }
    Ok(planner.planned)
}

/// What was planned for one sweep variant.
#[derive(Debug, Clone)]
pub struct PlannedVariant {
    /// The swept values.
    pub point: crate::manifest::sweep::Point,
    /// Nodes by role.
    pub nodes: BTreeMap<String, NodeId>,
}

/// What [`plan_experiment`] planned.
#[derive(Debug, Clone)]
pub struct PlannedExperiment {
    /// The report's node.
    pub report: NodeId,
    /// Every file and directory planning read or looked at, sorted, each once (loading and
    /// checking have theirs in [`Experiment::reads`]).
    pub reads: Vec<PathBuf>,
}

/// Plans an experiment: each sweep variant (labelled `name[exponent=10]`, or just `name`
/// without a sweep), then its report. Every error is located in the manifest.
pub fn plan_experiment(exp: &Experiment, builder: &mut PlanBuilder) -> anyhow::Result<PlannedExperiment> {
    let mut reads = exp.resolver();
    let mut variants = Vec::with_capacity(exp.variants.len());
    for v in &exp.variants {
        let label = if v.point.values.is_empty() { exp.name.clone() } else { format!("{}[{}]", exp.name, v.point.label()) };
        let nodes = plan_variant(&exp.manifest, &v.manifest, &mut reads, &label, builder).map_err(|e| match e.downcast::<SectionError>() {
            Ok(s) => error_at(exp.locate(s.section), s.to_string()),
            Err(e) => e,
        })?;
        variants.push(PlannedVariant { point: v.point.clone(), nodes });
    }
    let report = report::plan(exp, &variants, &mut reads, builder)?;
    Ok(PlannedExperiment { report, reads: reads.paths() })
}

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    use super::*;
    use crate::manifest::tree::{Kind, Tree};

    fn shipped() -> Vec<PathBuf> {
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments"));
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|e| e == "yaml")).collect();
        files.sort();
        assert!(files.len() >= 4);
        files
    }

    /// Every file a planned stage hashes, and every file or directory a shipped manifest
    /// names, is among the reads that loading, checking and planning recorded.
    #[test]
    fn every_file_a_shipped_experiment_depends_on_is_a_recorded_read() {
        for file in shipped() {
            let exp = crate::manifest::load(&file).unwrap();
            let mut builder = PlanBuilder::default();
            let planned = plan_experiment(&exp, &mut builder).unwrap();
            let reads: Vec<&PathBuf> = exp.reads.iter().chain(&planned.reads).collect();
            assert!(reads.contains(&&file), "the manifest itself");
            for node in builder.nodes() {
                for f in node.stage.files() {
                    assert!(reads.contains(&&f), "{}: {} hashes {}, which no read records", file.display(), node.label, f.display());
                }
            }
            let dir = file.parent().unwrap();
            let tree = Tree::parse(&exp.source.text).unwrap();
            let named: Vec<PathBuf> = tree
                .entries()
                .iter()
                .filter_map(|e| match &e.kind {
                    Kind::Scalar(s) if s.contains('/') || s.ends_with(".csv") => Some(dir.join(s)),
                    _ => None,
                })
                .filter(|p| p.exists())
                .collect();
            for path in &named {
                assert!(reads.contains(&path), "{} names {}, which no read records", file.display(), path.display());
            }
            // A prior reads a directory of cameras; a fine basis reads none.
            let cameras = exp.manifest.calibrate.as_ref().is_some_and(|c| c.basis.cameras().is_some()) || exp.manifest.calibration_accuracy.is_some();
            assert!(!named.is_empty() || exp.manifest.spectral_resolution.is_some(), "{}: the manifest names data files", file.display());
            if cameras {
                assert!(reads.iter().filter(|r| r.starts_with(dir.join("../data/cameras"))).count() > 40, "a listed directory's files are recorded");
            }
        }
    }

    /// Every float a shipped manifest writes, set to NaN or ±∞, is refused where it is
    /// written: no non-finite float (which JSON keys would see as `null`) reaches a stage's
    /// parameters. And the parameters planned from the shipped manifests are all finite.
    #[test]
    fn no_non_finite_float_reaches_a_stage() {
        for file in shipped() {
            let exp = crate::manifest::load(&file).unwrap();
            let mut builder = PlanBuilder::default();
            plan_experiment(&exp, &mut builder).unwrap();
            for node in builder.nodes() {
                assert!(crate::manifest::floats::non_finite(&node.stage.params()).is_empty(), "{}", node.label);
            }
            let tree = Tree::parse(&exp.source.text).unwrap();
            let written: Vec<_> = crate::manifest::floats::floats(&exp.manifest).into_iter().filter_map(|(path, _)| tree.get(&path).cloned()).collect();
            assert!(!written.is_empty(), "{} writes floats", file.display());
            for (entry, bad) in written.iter().flat_map(|e| [(e, ".nan"), (e, ".inf"), (e, "-.inf")]) {
                let Kind::Scalar(old) = &entry.kind else { panic!("{} is a scalar", entry.path) };
                let (line, column) = (entry.value.line() as usize, entry.value.column() as usize);
                let mut lines: Vec<String> = exp.source.text.lines().map(str::to_string).collect();
                let start: usize = lines[line - 1].chars().take(column - 1).map(char::len_utf8).sum();
                lines[line - 1].replace_range(start..start + old.len(), bad);
                let source = crate::manifest::Source { file: file.clone(), text: lines.join("\n") };
                let d = crate::manifest::from_source(source, file.parent().unwrap().to_path_buf()).err().unwrap_or_else(|| panic!("{} = {bad} passed validation", entry.path)).0;
                // A number where a spectrum name could stand (a material's `diffuse: 0.3`)
                // is refused by the parser, in its words.
                let refused = |m: &str| m.ends_with("every number in a manifest must be finite") || m.ends_with("is not a finite number");
                assert!(
                    d.iter().any(|d| (d.line, d.column) == (line as u64, column as u64) && refused(&d.message)),
                    "{} = {bad}: {d:#?}",
                    entry.path
                );
            }
        }
    }
}
