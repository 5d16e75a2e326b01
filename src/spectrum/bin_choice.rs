//! Choosing the number of spectral bins from the scene's own spectra (issue 16, item 2):
//! the smallest bin count whose colour error, on the light the scene can actually produce,
//! is within a tolerance.
//!
//! Light reaching the camera after k diffuse bounces has the spectrum S ρ_1 ρ_2 … ρ_k: the
//! emitter's times a product of reflectances. One bounce is the case the ColorChecker
//! tables study; interreflection multiplies spectra, which sharpens them (a red wall seen
//! in a red wall), and that is where few bins fail: the Cornell box's 16 bins reproduce
//! each wall under its light to ΔE00 < 1 and its interreflections by up to 10–35 % in the
//! small channels. So every product of up to `bounces` of the scene's reflectances (with
//! repetition), under every emitter, is compared:
//!
//! ```text
//!   exact:   XYZ = k ∫ S ρ_1 … ρ_k (x̄, ȳ, z̄) dλ           over the observer's 360–830 nm
//!   binned:  XYZ = k Σ_i S̄_i ρ̄_1,i … ρ̄_k,i ∫_bin_i (x̄, ȳ, z̄) dλ
//! ```
//!
//! with k = 100 / ∫ S ȳ and S̄, ρ̄ each spectrum's average over bin i, as the renderer
//! carries them (the light outside the bins' range is lost in the binned colour, so a range
//! too narrow shows too). Both are CIELAB against the exact white of S and compared by
//! CIEDE2000; the choice is the first candidate whose largest ΔE00 is within the tolerance.
//! The colour is the observer's (the renderer's XYZ layer), not the camera's RGB: ΔE00 is
//! defined on XYZ.

use serde::{Deserialize, Serialize};

use super::bins::{BoxBins, combine};
use super::cie::Observer;
use super::lab::Lab;
use super::xyz::{white_point, xyz_integrals};
use super::{Nm, Spectrum, Xyz};

/// Most bounces a product may have: the emitter, `MAX_BOUNCES` reflectances and a
/// colour-matching function are [`super::integrate::MAX_FACTORS`] factors.
pub const MAX_BOUNCES: usize = 5;

/// One candidate bin count and its largest error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// Bins over the range.
    pub bins: usize,
    /// Largest ΔE00 over every product and emitter.
    pub max_delta_e2000: f64,
    /// Which product under which emitter it was (`"red × red under light"`).
    pub worst: String,
}

/// The choice and every candidate tried, in order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BinChoice {
    /// The bin count chosen: the first within the tolerance, or the last tried when none is.
    pub bins: usize,
    /// The range the bins cover (nm).
    pub range: (Nm, Nm),
    /// The tolerance asked for (ΔE00).
    pub tolerance: f64,
    /// Whether the chosen count meets it.
    pub met: bool,
    /// Products of up to this many reflectances were compared.
    pub bounces: usize,
    /// Every candidate tried, up to the chosen one.
    pub trials: Vec<Trial>,
}

impl BinChoice {
    /// `16 bins over 400–700 nm: largest ΔE00 0.31 ≤ 0.5 (red × red under light), after 9
    /// bins gave 1.72`.
    pub fn summary(&self) -> String {
        let chosen = self.trials.last().expect("a choice has a trial");
        let verdict = if self.met { "≤" } else { "> (no candidate met the tolerance; the largest was kept)" };
        let before = match &self.trials[..self.trials.len() - 1] {
            [] => String::new(),
            tried => format!(", after {}", tried.iter().map(|t| format!("{} bins gave {:.2}", t.bins, t.max_delta_e2000)).collect::<Vec<_>>().join(", ")),
        };
        format!(
            "{} bins over {}–{} nm: largest ΔE00 {:.2} {verdict} {} ({}){before}",
            self.bins, self.range.0, self.range.1, chosen.max_delta_e2000, self.tolerance, chosen.worst
        )
    }
}

/// The smallest of `candidates` (increasing bin counts) whose largest ΔE00 over every
/// product of up to `bounces` of `reflectances` under every one of `emitters` is at most
/// `tolerance`, over [lo, hi] nm. Named spectra, for the report. Errors when an emitter is
/// dark or a candidate is not a valid bin layout.
pub fn choose_bins(
    reflectances: &[(String, Spectrum)],
    emitters: &[(String, Spectrum)],
    observer: Observer,
    (lo, hi): (Nm, Nm),
    bounces: usize,
    tolerance: f64,
    candidates: &[usize],
) -> anyhow::Result<BinChoice> {
    anyhow::ensure!((1..=MAX_BOUNCES).contains(&bounces), "bounces must be 1 to {MAX_BOUNCES}, got {bounces}");
    anyhow::ensure!(!candidates.is_empty() && !emitters.is_empty(), "choosing a bin count needs candidates and an emitter");
    let products = products(reflectances.len(), bounces);
    let cmf = observer.cmf();
    // Exact colours, once per emitter and product.
    let mut exact = Vec::new();
    for (_, s) in emitters {
        let white = white_point(s, observer)?;
        let k = 100.0 / xyz_integrals(&[s], observer).y;
        let labs = products
            .iter()
            .map(|p| {
                let factors: Vec<&Spectrum> = std::iter::once(s).chain(p.iter().map(|&i| &reflectances[i].1)).collect();
                Lab::from_xyz(xyz_integrals(&factors, observer) * k, white)
            })
            .collect::<Vec<_>>();
        exact.push((white, k, labs));
    }
    let mut trials = Vec::new();
    for &n in candidates {
        let bins = BoxBins::new(lo, hi, n)?;
        let weights = bins.weights([&cmf.xyz[0], &cmf.xyz[1], &cmf.xyz[2]]);
        let averages: Vec<Vec<f64>> = reflectances.iter().map(|(_, r)| bins.averages(r)).collect();
        let mut worst = (0.0, 0, 0);
        for (e, ((_, s), (white, k, labs))) in emitters.iter().zip(&exact).enumerate() {
            let light = bins.averages(s);
            for (p, (product, lab)) in products.iter().zip(labs).enumerate() {
                let radiance: Vec<f64> = (0..n).map(|i| light[i] * product.iter().map(|&r| averages[r][i]).product::<f64>()).collect();
                let binned = Lab::from_xyz(Xyz::from_array(combine(&radiance, &weights)) * *k, *white);
                let de = lab.delta_e2000(binned);
                if de > worst.0 {
                    worst = (de, e, p);
                }
            }
        }
        let (de, e, p) = worst;
        let names: Vec<&str> = products[p].iter().map(|&i| reflectances[i].0.as_str()).collect();
        let what = if names.is_empty() { "the emitter itself".to_string() } else { names.join(" × ") };
        trials.push(Trial { bins: n, max_delta_e2000: de, worst: format!("{what} under {}", emitters[e].0) });
        if de <= tolerance {
            return Ok(BinChoice { bins: n, range: (lo, hi), tolerance, met: true, bounces, trials });
        }
    }
    let bins = *candidates.last().expect("checked non-empty");
    Ok(BinChoice { bins, range: (lo, hi), tolerance, met: false, bounces, trials })
}

/// Every multiset of 0 to `bounces` indices below `n` (the light seen directly, then after
/// each number of bounces), as sorted index lists.
fn products(n: usize, bounces: usize) -> Vec<Vec<usize>> {
    let mut all = vec![vec![]];
    let mut last = vec![vec![]];
    for _ in 0..bounces {
        last = last.iter().flat_map(|p: &Vec<usize>| (p.last().copied().unwrap_or(0)..n).map(move |i| [p.as_slice(), &[i]].concat())).collect();
        all.extend(last.iter().cloned());
    }
    all
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::{ChartSet, Outside, cie};

    fn illuminant(name: &str) -> (String, Spectrum) {
        (name.to_string(), cie::illuminant(name).unwrap())
    }

    fn chart() -> Vec<(String, Spectrum)> {
        ChartSet::Ohta.patches().iter().map(|p| (p.name.clone(), p.reflectance.clone())).collect()
    }

    /// 2 reflectances, up to 2 bounces: 1 + 2 + 3 products.
    #[test]
    fn enumerates_products_with_repetition() {
        assert_eq!(products(2, 2), vec![vec![], vec![0], vec![1], vec![0, 0], vec![0, 1], vec![1, 1]]);
        assert_eq!(products(3, 3).len(), 1 + 3 + 6 + 10);
    }

    /// Smooth reflectances: ρ(λ) = 0.5 + 0.3 sin(2π (λ − 400 nm) / 600 nm + φ) for six phases.
    fn smooth() -> Vec<(String, Spectrum)> {
        (0..6)
            .map(|k| {
                let phase = k as f64 * std::f64::consts::PI / 3.0;
                let wl: Vec<f64> = (0..=100).map(|i| 350.0 + 5.0 * i as f64).collect();
                let s = Spectrum::from_fn(wl, Outside::Hold, |l| 0.5 + 0.3 * (2.0 * std::f64::consts::PI * (l - 400.0) / 600.0 + phase).sin()).unwrap();
                (format!("smooth {k}"), s)
            })
            .collect()
    }

    /// The issue's test: a scene of smooth spectra under D65 needs 9 or fewer bins at ΔE00
    /// 1.5; the ColorChecker under illuminant A and under the spiky FL2 at 0.5 needs more,
    /// and interreflection (two bounces) no fewer. (The chart under D65 at 1.5 needs 16 over
    /// 400–700 nm: 9 bins give 1.71 on the blue patch, as `photomatch color --bins 9` shows.)
    #[test]
    fn smooth_spectra_need_few_bins_spiky_light_and_interreflection_more() {
        let candidates = [3, 4, 8, 9, 16, 32, 64, 81];
        let choose = |r: &[(String, Spectrum)], light: &str, bounces, tolerance| {
            choose_bins(r, &[illuminant(light)], Observer::Cie1931TwoDegree, (400.0, 700.0), bounces, tolerance, &candidates).unwrap()
        };
        let d65 = choose(&smooth(), "D65", 1, 1.5);
        assert!(d65.met && d65.bins <= 9, "{}", d65.summary());
        let (a, fl2) = (choose(&chart(), "A", 1, 0.5), choose(&chart(), "FL2", 1, 0.5));
        assert!(a.bins > 9 && fl2.bins > 9, "A: {}; FL2: {}", a.summary(), fl2.summary());
        let twice = choose(&chart(), "A", 2, 0.5);
        assert!(twice.bins >= a.bins, "{} vs {}", twice.summary(), a.summary());
    }

    /// A flat grey under a flat light is exact at any bin count over the observer's whole
    /// range; a tolerance no candidate meets keeps the last and says so.
    #[test]
    fn flat_spectra_are_exact_and_an_unmet_tolerance_is_reported() {
        let flat = |v: f64| Spectrum::new(vec![300.0, 900.0], vec![v, v], Outside::Hold).unwrap();
        let grey = [("grey".to_string(), flat(0.5))];
        let e = [("flat".to_string(), flat(1.0))];
        let c = choose_bins(&grey, &e, Observer::Cie1931TwoDegree, (360.0, 830.0), 3, 1e-9, &[3, 9]).unwrap();
        assert!(c.met && c.bins == 3 && c.trials[0].max_delta_e2000 < 1e-6, "{c:?}");
        let narrow = choose_bins(&chart(), &[illuminant("FL2")], Observer::Cie1931TwoDegree, (400.0, 700.0), 3, 1e-6, &[3, 9]).unwrap();
        assert!(!narrow.met && narrow.bins == 9 && narrow.trials.len() == 2, "{narrow:?}");
        assert!(narrow.summary().contains("no candidate met"), "{}", narrow.summary());
    }
}
