//! The stage kinds. Each module turns one manifest section into [`crate::stage::Stage`]s and
//! plans them into the DAG; adding a stage kind means one module here and one line in
//! [`PLANNERS`].

pub mod render;
pub mod spectral_resolution;

use std::collections::BTreeMap;
use std::path::Path;

use crate::dag::{NodeId, PlanBuilder};
use crate::manifest::Manifest;
use crate::spectrum::Spectrum;

/// What a stage module sees while it plans: the manifest (one sweep variant of it), where it
/// lives, and the nodes planned before it, by role, so later stages can depend on them.
pub struct Planner<'a> {
    /// The manifest being planned (after sweep values were applied).
    pub manifest: &'a Manifest,
    /// The manifest's directory: relative paths in it are relative to this.
    pub dir: &'a Path,
    /// The experiment's name (the manifest's file stem).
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

/// One stage module's planning step: looks at its section, adds its stages (if any).
pub type PlanFn = fn(&mut Planner) -> anyhow::Result<()>;

/// Every stage module's planner, in dependency order (a planner may use what earlier ones
/// added to `Planner::planned`).
pub const PLANNERS: &[PlanFn] = &[spectral_resolution::plan, render::plan];

/// Plans every stage one manifest (variant) asks for.
pub fn plan(manifest: &Manifest, dir: &Path, experiment: &str, builder: &mut PlanBuilder) -> anyhow::Result<BTreeMap<String, NodeId>> {
    let mut planner = Planner { manifest, dir, experiment, builder, planned: BTreeMap::new() };
    for step in PLANNERS {
        step(&mut planner)?;
    }
    Ok(planner.planned)
}
