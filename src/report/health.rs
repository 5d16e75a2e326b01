//! The report's numerical health section (issue 16, item 4): for each render, the samples
//! that could not be evaluated and the fireflies (from its `health.json`, see
//! [`crate::render::health`]); for each comparison, the share of pixels whose z-score
//! against the photograph is extreme (|z| > 3, from the verdict's [`Match`]).
//!
//! A sweep has one render and one comparison per point, so past [`SHOWN`] rows the table
//! keeps the worst (by invalid samples, then fireflies, then extreme z) and says how many
//! it left out; the totals cover every row.

use serde::{Deserialize, Serialize};

use super::verdict::Match;
use crate::render::health::Health;
use crate::stage::Artifact;

/// Rows of each table the page shows at most.
pub const SHOWN: usize = 12;

/// One render's health.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RenderHealth {
    /// The render stage's label.
    pub stage: String,
    /// Camera paths traced.
    pub paths: u64,
    /// Samples that were not finite and contributed zero.
    pub invalid_samples: u64,
    /// Their share of the paths.
    pub invalid_fraction: f64,
    /// Share of pixels one of whose samples is more than half their value.
    pub firefly_fraction: f64,
    /// The largest luminance sample over the image's mean luminance (0: a black image).
    pub largest_sample_ratio: f64,
    /// That sample's pixel `[x, y]`.
    pub largest_at: Option<[u32; 2]>,
}

impl RenderHealth {
    /// The health a render stage recorded in its `health.json`; `None` for a render that
    /// has none (made before renders recorded it).
    pub fn of(stage: &str, a: &Artifact) -> anyhow::Result<Option<RenderHealth>> {
        let Some(path) = a.files.get("health.json") else { return Ok(None) };
        let text = crate::userfile::read_to_string(path, super::figure::MAX_FIGURE_BYTES)?;
        let h: serde_json::Value = serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{} is not JSON: {e}", path.display()))?;
        let h: Health = Health::deserialize(&h).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let top = h.largest.first();
        Ok(Some(RenderHealth {
            stage: stage.to_string(),
            paths: h.paths,
            invalid_samples: h.invalid_samples,
            invalid_fraction: h.invalid_fraction,
            firefly_fraction: h.firefly_fraction,
            largest_sample_ratio: top.map_or(0.0, |p| p.ratio_to_image_mean),
            largest_at: top.map(|p| [p.x, p.y]),
        }))
    }
}

/// One comparison's extreme z-scores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ZHealth {
    /// The compare stage's label.
    pub stage: String,
    /// The largest share, over the channels, of pixels with |z| > 3.
    pub beyond_fraction: f64,
    /// That share from Monte Carlo noise alone.
    pub expected_fraction: f64,
    /// The χ² p-value of the whole image.
    pub p_value: Option<f64>,
}

/// The section's content.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HealthSection {
    /// Renders read.
    pub renders: usize,
    /// Paths over every render.
    pub paths: u64,
    /// Invalid samples over every render.
    pub invalid_samples: u64,
    /// The renders shown: all, or the [`SHOWN`] worst.
    pub render_rows: Vec<RenderHealth>,
    /// Comparisons with a z summary.
    pub comparisons: usize,
    /// The comparisons shown: all, or the [`SHOWN`] with the most extreme z.
    pub z_rows: Vec<ZHealth>,
}

impl HealthSection {
    /// The section for `renders` and the comparisons `matches`; `None` when there is
    /// neither.
    pub fn new(mut renders: Vec<RenderHealth>, matches: &[Match]) -> Option<HealthSection> {
        let mut z: Vec<ZHealth> = matches
            .iter()
            .filter_map(|m| {
                Some(ZHealth { stage: m.stage.clone(), beyond_fraction: m.z_beyond_fraction?, expected_fraction: m.z_expected_fraction, p_value: m.z_p_value })
            })
            .collect();
        if renders.is_empty() && z.is_empty() {
            return None;
        }
        let (count, paths, invalid_samples) = (renders.len(), renders.iter().map(|r| r.paths).sum(), renders.iter().map(|r| r.invalid_samples).sum());
        let comparisons = z.len();
        if renders.len() > SHOWN {
            // Worst first; a stable sort keeps plan order among equals.
            renders.sort_by(|a, b| (b.invalid_fraction, b.firefly_fraction).partial_cmp(&(a.invalid_fraction, a.firefly_fraction)).unwrap_or(std::cmp::Ordering::Equal));
            renders.truncate(SHOWN);
        }
        if z.len() > SHOWN {
            z.sort_by(|a, b| b.beyond_fraction.total_cmp(&a.beyond_fraction));
            z.truncate(SHOWN);
        }
        Some(HealthSection { renders: count, paths, invalid_samples, render_rows: renders, comparisons, z_rows: z })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn render(stage: &str, invalid: u64, fireflies: f64) -> RenderHealth {
        RenderHealth {
            stage: stage.into(),
            paths: 1000,
            invalid_samples: invalid,
            invalid_fraction: invalid as f64 / 1000.0,
            firefly_fraction: fireflies,
            largest_sample_ratio: 3.0,
            largest_at: Some([1, 2]),
        }
    }

    /// Totals cover every render; past [`SHOWN`] rows the worst are kept, invalid samples
    /// first, then fireflies; nothing at all gives no section.
    #[test]
    fn keeps_the_worst_and_counts_all() {
        assert_eq!(HealthSection::new(vec![], &[]), None);
        let mut renders: Vec<RenderHealth> = (0..30).map(|i| render(&format!("e/p{i}"), 0, i as f64 / 100.0)).collect();
        renders[3].invalid_samples = 7;
        renders[3].invalid_fraction = 0.007;
        let s = HealthSection::new(renders, &[]).unwrap();
        assert_eq!((s.renders, s.paths, s.invalid_samples, s.render_rows.len()), (30, 30_000, 7, SHOWN));
        let shown: Vec<&str> = s.render_rows.iter().map(|r| r.stage.as_str()).take(3).collect();
        assert_eq!(shown, ["e/p3", "e/p29", "e/p28"]);
    }
}
