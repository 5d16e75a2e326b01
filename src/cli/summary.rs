//! The end-of-run summary: one screen for people, JSON for machines.

use std::collections::BTreeMap;
use std::path::PathBuf;

use photomatch::dag::{Outcome, State};
use serde::Serialize;

/// Where an experiment's report is.
#[derive(Debug, Serialize)]
pub struct ReportPaths {
    /// The experiment.
    pub experiment: String,
    /// `report.html`.
    pub html: PathBuf,
    /// `summary.json`.
    pub summary: PathBuf,
    /// `"1 of 3 stages failed"` when the report is partial.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub incomplete: Option<String>,
}

/// A stage's outcome and, when it has a result, each output file by name at its absolute
/// path in the cache (`"render.exr": "/…/cache/objects/ab/…"`), so a script needs no
/// knowledge of the cache's layout.
#[derive(Debug, Serialize)]
pub struct StageLine<'a> {
    /// What happened.
    #[serde(flatten)]
    pub outcome: &'a Outcome,
    /// Output files by name.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub outputs: BTreeMap<String, PathBuf>,
}

/// Counts, timing, every stage's outcome, report paths.
#[derive(Debug, Serialize)]
pub struct Summary<'a> {
    /// Stages that ran.
    pub ran: usize,
    /// Stages reused from the cache.
    pub cached: usize,
    /// Stages that failed.
    pub failed: usize,
    /// Stages not run because an input failed.
    pub skipped: usize,
    /// Stages a dry run would run.
    pub would_run: usize,
    /// Wall time of the whole command, seconds.
    pub wall_seconds: f64,
    /// Every stage, with its output files.
    pub stages: Vec<StageLine<'a>>,
    /// The reports.
    pub reports: Vec<ReportPaths>,
}

impl<'a> Summary<'a> {
    /// Counts the outcomes; `outputs` gives a stage's output files by its label.
    pub fn new(stages: &'a [Outcome], outputs: &dyn Fn(&str) -> BTreeMap<String, PathBuf>, reports: Vec<ReportPaths>, wall_seconds: f64) -> Self {
        let count = |f: fn(&State) -> bool| stages.iter().filter(|o| f(&o.state)).count();
        Summary {
            ran: count(|s| matches!(s, State::Ran)),
            cached: count(|s| matches!(s, State::Cached)),
            failed: count(|s| matches!(s, State::Failed { .. })),
            skipped: count(|s| matches!(s, State::Skipped { .. })),
            would_run: count(|s| matches!(s, State::WouldRun(_))),
            wall_seconds,
            stages: stages
                .iter()
                .map(|outcome| StageLine {
                    outcome,
                    outputs: outputs(&outcome.label),
                })
                .collect(),
            reports,
        }
    }

    /// The one-screen text: what would run (dry run), failures with their logs, counts,
    /// report paths.
    pub fn screen(&self, outcomes: &[Outcome]) -> String {
        let mut s = String::new();
        for o in outcomes {
            match &o.state {
                State::WouldRun(why) => s += &format!("would run  {}  ({why})\n", o.label),
                State::Failed { error, log } => {
                    s += &format!("FAILED  {}: {error}\n", o.label);
                    if let Some(log) = log {
                        s += &format!("        log: {}\n", log.display());
                    }
                }
                _ => {}
            }
        }
        if self.skipped > 0 {
            s += &format!("{} stages skipped because an input failed\n", self.skipped);
        }
        s += &format!("{} stages: {} ran, {} cached, {} failed", outcomes.len(), self.ran, self.cached, self.failed);
        if self.would_run > 0 {
            s += &format!(", {} would run", self.would_run);
        }
        s += &format!(" in {:.2} s\n", self.wall_seconds);
        for r in &self.reports {
            match &r.incomplete {
                Some(what) => s += &format!("report: {} (partial: {what})\n", r.html.display()),
                None => s += &format!("report: {}\n", r.html.display()),
            }
        }
        s
    }
}
