//! What an archive entry holds: one experiment's results as one commit produced them. The
//! commit (hash, date, subject) and whether the tree was dirty; the manifest as run; the
//! tool, its own commit and toolchain; the machine; the content hash of every input file;
//! every stage's label, kind, key, wall time and output objects; the report's files; the
//! headline metrics with their Monte Carlo uncertainty ([`super::metrics`]); and the sweep
//! table, a row per sweep point.
//!
//! An entry is itself stored as an object ([`super::store`]), named by the hash of its
//! JSON, and is listed once its line is in the index ([`super::index`]). It holds no time of
//! archiving and no path outside the repository's own, so archiving an unchanged commit
//! again gives the same bytes, hence the same object.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::git::{Commit, Dirty};
use super::metrics::Metric;
use crate::cache::Hash;
use crate::report::provenance::Machine;

/// The version of the entry format.
pub const SCHEME: u32 = 1;

/// One experiment at one commit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// [`SCHEME`] when written.
    pub scheme: u32,
    /// The experiment's name (its manifest's file stem).
    pub experiment: String,
    /// The commit of the repository holding the manifest.
    pub commit: Commit,
    /// How the work tree differed from the commit (`--allow-dirty`); `None`: it did not.
    pub dirty: Option<Dirty>,
    /// The manifest.
    pub manifest: Manifest,
    /// The photomatch that ran it.
    pub tool: Tool,
    /// The machine it ran on.
    pub machine: Machine,
    /// Each file the experiment reads, by its path relative to the repository's top level
    /// (absolute when outside it), and its content hash.
    pub inputs: BTreeMap<String, Hash>,
    /// Every stage, in plan order.
    pub stages: Vec<Stage>,
    /// The report's files (`report.html`, `summary.json`, a sweep's `sweep.csv`) by name.
    pub report: BTreeMap<String, Hash>,
    /// The headline metrics.
    pub metrics: Vec<Metric>,
    /// The report's sweep table (`{columns, swept, rows}`: a row per sweep point), `null`
    /// without a sweep.
    pub sweep: serde_json::Value,
}

/// The manifest of an entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Its path relative to the repository's top level.
    pub path: String,
    /// The object holding its text as run.
    pub object: Hash,
    /// The report's manifest hash (of the manifest as parsed).
    pub parsed: String,
}

/// The photomatch binary that ran an experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tool {
    /// `photomatch 0.1.0`.
    pub version: String,
    /// The commit it was built from (`-dirty` appended when built with changes), if known.
    pub commit: Option<String>,
    /// The compiler that built it (`rustc 1.89.0 (…)`), if known.
    pub toolchain: Option<String>,
}

impl Tool {
    /// This binary.
    pub fn this() -> Tool {
        Tool {
            version: format!("photomatch {}", env!("CARGO_PKG_VERSION")),
            commit: option_env!("PHOTOMATCH_GIT_COMMIT").map(str::to_string),
            toolchain: option_env!("PHOTOMATCH_RUSTC").map(str::to_string),
        }
    }
}

/// A stage of an entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stage {
    /// `experiment/role`, `experiment[point]/role`.
    pub label: String,
    /// Its kind.
    pub kind: String,
    /// Its key.
    pub key: Hash,
    /// Wall time of the run that made its result, seconds.
    pub seconds: f64,
    /// Whether its outputs are a function of its key (see `Stage::reproducible`); a stage
    /// whose product is a measured time is not, and a rerun does not compare its bytes.
    pub reproducible: bool,
    /// Its output objects by name.
    pub outputs: BTreeMap<String, Hash>,
}

impl Entry {
    /// The sum of the stages' wall times, seconds.
    pub fn wall_seconds(&self) -> f64 {
        self.stages.iter().map(|s| s.seconds).sum()
    }

    /// The stage labelled `label`.
    pub fn stage(&self, label: &str) -> Option<&Stage> {
        self.stages.iter().find(|s| s.label == label)
    }
}
