//! The `camera` section of a manifest (schema being built; see the owning issue).

use serde::{Deserialize, Serialize};

/// Placeholder until the section is built.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSection {}
