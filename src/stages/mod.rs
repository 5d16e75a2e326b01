//! The stage kinds. Each module turns one manifest section into [`crate::stage::Stage`]s and
//! plans them into the DAG; adding a stage kind means one module here and one line in
//! [`PLANNERS`].
//!
//! [`plan_experiment`] plans one experiment: every sweep variant through every planner (the
//! plan deduplicates the stages variants share), then one [`report`] stage that depends on
//! everything planned for the experiment.

pub mod calibrate;
pub mod calibration_accuracy;
pub mod photograph;
pub mod render;
pub mod report;
pub mod spectral_resolution;

use std::collections::BTreeMap;
use std::path::Path;

use crate::dag::{NodeId, PlanBuilder};
use crate::manifest::{Experiment, Manifest};
use crate::spectrum::Spectrum;

/// What a stage module sees while it plans: the manifest (one sweep variant of it), where it
/// lives, and the nodes planned before it, by role, so later stages can depend on them.
pub struct Planner<'a> {
    /// The manifest being planned (after sweep values were applied).
    pub manifest: &'a Manifest,
    /// The manifest's directory: relative paths in it are relative to this.
    pub dir: &'a Path,
    /// The experiment's label: its name (the manifest's file stem), followed by the swept
    /// values for a sweep variant (`cornell[exponent=10]`). Stage labels start with it.
    pub experiment: &'a str,
    /// Where the stages go.
    pub builder: &'a mut PlanBuilder,
    /// Nodes planned so far by role (`"calibrate"`, `"render"`, ...).
    pub planned: BTreeMap<String, NodeId>,
}

impl Planner<'_> {
    /// The named spectrum from the manifest's `spectra:` section, loaded and checked.
    pub fn spectrum(&self, name: &str) -> anyhow::Result<Spectrum> {
        let spec = self.manifest.spectra.get(name).ok_or_else(|| {
            let known: Vec<&str> = self.manifest.spectra.keys().map(String::as_str).collect();
            anyhow::anyhow!("no spectrum named {name:?} in `spectra:` (defined: {})", known.join(", "))
        })?;
        spec.resolve(self.dir)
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

/// An error pointing at `location` in the manifest.
pub fn error_at(location: serde_saphyr::Location, message: impl Into<String>) -> anyhow::Error {
    LocatedError { location, message: message.into() }.into()
}

/// `(line, column, message)` of a planning error made by [`error_at`] or [`located`], for
/// tests that check where an error points.
#[cfg(test)]
pub(crate) fn place(e: &anyhow::Error) -> (u64, u64, String) {
    let at = e.downcast_ref::<LocatedError>().unwrap_or_else(|| panic!("not a located error: {e:#}"));
    (at.location.line(), at.location.column(), at.message.clone())
}

/// For `map_err`: the error, prefixed with `what`, pointing at the manifest value `at`
/// (`p.spectrum(&name.value).map_err(located(&name, "lamp"))?`).
pub fn located<T>(at: &serde_saphyr::Spanned<T>, what: impl std::fmt::Display) -> impl FnOnce(anyhow::Error) -> anyhow::Error {
    let location = at.referenced;
    move |e| error_at(location, format!("{what}: {e:#}"))
}

/// One stage module's planning step: looks at its section, adds its stages (if any).
pub type PlanFn = fn(&mut Planner) -> anyhow::Result<()>;

/// Every stage module's planner, in dependency order (a planner may use what earlier ones
/// added to `Planner::planned`).
pub const PLANNERS: &[PlanFn] = &[spectral_resolution::plan, photograph::plan, calibrate::plan, calibration_accuracy::plan, render::plan];

/// Plans every stage one manifest (variant) asks for.
pub fn plan(manifest: &Manifest, dir: &Path, experiment: &str, builder: &mut PlanBuilder) -> anyhow::Result<BTreeMap<String, NodeId>> {
    let mut planner = Planner { manifest, dir, experiment, builder, planned: BTreeMap::new() };
    for step in PLANNERS {
        step(&mut planner)?;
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

/// Plans an experiment: each sweep variant (labelled `name[exponent=10]`, or just `name`
/// without a sweep), then its report. Returns the report's node.
pub fn plan_experiment(exp: &Experiment, builder: &mut PlanBuilder) -> anyhow::Result<NodeId> {
    let mut variants = Vec::with_capacity(exp.variants.len());
    for v in &exp.variants {
        let label = if v.point.values.is_empty() { exp.name.clone() } else { format!("{}[{}]", exp.name, v.point.label()) };
        let nodes = plan(&v.manifest, &exp.dir, &label, builder)?;
        variants.push(PlannedVariant { point: v.point.clone(), nodes });
    }
    report::plan(exp, &variants, builder)
}
