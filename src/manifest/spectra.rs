//! The `spectra` section of a manifest (schema being built; see the owning issue).

use serde::{Deserialize, Serialize};

/// Placeholder until the section is built.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SpectrumSpec {}

impl SpectrumSpec {
    /// Loads the spectrum this entry describes (paths relative to `dir`).
    pub fn resolve(&self, _dir: &std::path::Path) -> anyhow::Result<crate::spectrum::Spectrum> {
        anyhow::bail!("spectrum entries are not built yet (issue 3)")
    }
}
