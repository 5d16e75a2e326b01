//! The `report` section: what the per-experiment report shows besides what the stages
//! contribute.
//!
//! ```yaml
//! report:
//!   title: Cornell box, measured vs rendered
//!   include: [photos/reference.png, notes/setup.html]   # shown as figures, in this order
//! ```

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use serde_saphyr::Spanned;

use super::check::{Check, CheckCx};

/// The `report:` section.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ReportSection {
    /// The report's heading; the experiment's name when absent.
    #[serde(default)]
    pub title: Option<String>,
    /// Files (relative to the manifest) shown in the report: `.png`, `.svg`, `.html`
    /// fragments, `.json` tables.
    #[serde(default)]
    pub include: Vec<Spanned<PathBuf>>,
}

/// File types the report can embed.
pub const EMBEDDABLE: &[&str] = &["png", "svg", "html", "json"];

impl Check for ReportSection {
    fn check(&self, cx: &mut CheckCx) {
        for path in &self.include {
            let ext = path.value.extension().and_then(|e| e.to_str()).unwrap_or("");
            if !EMBEDDABLE.contains(&ext) {
                cx.error(path, format!("the report can embed {} files, not {:?}", EMBEDDABLE.join(", "), path.value));
            } else {
                cx.file(path);
            }
        }
    }
}
