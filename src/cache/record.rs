//! The record of a finished stage.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::Hash;

/// What the cache remembers about one finished stage key. Written last, after every output
/// object is in place; its existence means the stage finished.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// The stage key (hex).
    pub key: Hash,
    /// The stage kind.
    pub kind: String,
    /// The stage's implementation version.
    pub version: u32,
    /// The label of the stage that produced it (`experiment/role`).
    pub label: String,
    /// The stage's parameters, as hashed into the key.
    pub params: serde_json::Value,
    /// Files the stage read, with their content hashes.
    pub files: Vec<FileHash>,
    /// `(role, key)` of each input stage.
    pub inputs: Vec<(String, Hash)>,
    /// Output name → object hash.
    pub outputs: BTreeMap<String, Hash>,
    /// Metadata the stage recorded.
    pub meta: serde_json::Map<String, serde_json::Value>,
    /// Wall time of the run, seconds.
    pub seconds: f64,
}

/// A file a stage read and its content hash.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileHash {
    /// The path as the stage named it.
    pub path: String,
    /// blake3 of its content (hex).
    pub hash: Hash,
}
