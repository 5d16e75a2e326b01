//! The basis chosen by the data (issue 14, item 1): every candidate basis is fitted and
//! scored by how well it predicts chart values it was not fitted to, and the best predictor
//! wins. The project's own leave-one-camera-out ranked the prior first while new cameras
//! reversed the ranking, so the choice is made on the photographs at hand, not on the
//! training set.
//!
//! Two held-out scores (cross-validation, Hastie, Tibshirani & Friedman, *The Elements of
//! Statistical Learning*, §7.10):
//!
//! * **patches**: the chart's six columns in turn (four patches each, one of them grey) are
//!   left out of every photograph, the rest fitted, and the left-out values predicted with
//!   the photographs' known exposures;
//! * **lamps** (when the photographs show two lamps or more): each lamp's photographs in
//!   turn are left out and predicted, with one least-squares scale per lamp (lamp power is
//!   relative).
//!
//! Both are relative RMS errors over every left-out value, √(Σ (ρ̂ − ρ)² / Σ ρ²): the
//! noise of a photograph is about the same on every patch (a fraction of the brightest), so
//! a per-patch relative error would be ruled by the noise on the dark patches, not by the
//! basis.
//!
//! The score is their mean (the patch score alone with one lamp). A candidate that cannot be
//! fitted (too few values, no training cameras) is listed with the reason and not chosen.

use serde::{Deserialize, Serialize};

use super::basis::{Basis, BasisKind};
use super::grid::Grid;
use super::sensitivity_fit::{self, Observation, Smoothness, predict};
use crate::spectrum::Sensitivities;

/// Number of patch folds: the chart's columns.
pub const FOLDS: usize = super::chart::COLUMNS;

/// A basis with its regularisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// The basis.
    pub basis: BasisKind,
    /// Its smoothness.
    pub smoothness: Smoothness,
}

/// One candidate's held-out errors.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Score {
    /// The candidate, as [`label`] names it.
    pub label: String,
    /// The candidate.
    pub candidate: Candidate,
    /// Relative RMS error of left-out patches; `None` when it could not be fitted.
    pub patches: Option<f64>,
    /// Relative RMS error of left-out lamps (one scale each); `None` with one lamp.
    pub lamps: Option<f64>,
    /// What the choice compares (the mean of the two, or the patch score); infinite when
    /// the candidate could not be fitted.
    pub score: f64,
    /// Why it could not be fitted.
    pub failure: Option<String>,
}

/// The scores and the winner.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Selection {
    /// Every candidate, in the order given.
    pub scores: Vec<Score>,
    /// Index of the winner in `scores`.
    pub chosen: usize,
    /// Why it won, in a sentence.
    pub why: String,
}

/// A candidate's name in tables: "9 boxes", "8 gaussians", "fine 10 nm + CV", "prior mean+2".
pub fn label(kind: &BasisKind, smoothness: &Smoothness) -> String {
    let basis = match kind {
        BasisKind::Boxes { n } => format!("{n} boxes"),
        BasisKind::Gaussian { n } => format!("{n} gaussians"),
        BasisKind::Fine { step_nm } => format!("fine {step_nm} nm"),
        BasisKind::Prior { components } => format!("prior mean+{components}"),
    };
    match smoothness {
        Smoothness::None => basis,
        Smoothness::Fixed { tau } => format!("{basis} + τ {tau:e}"),
        Smoothness::CrossValidated => format!("{basis} + CV"),
    }
}

/// The candidates of `basis: auto`: the notes' nine boxes, eight Gaussians, the fine 10 nm
/// basis with cross-validated smoothness, and, with training cameras, the prior with 2 and
/// with 5 components (5 only with six cameras or more).
pub fn default_candidates(training: usize) -> Vec<Candidate> {
    let plain = |basis| Candidate { basis, smoothness: Smoothness::None };
    let mut out = vec![
        plain(BasisKind::Boxes { n: 9 }),
        plain(BasisKind::Gaussian { n: 8 }),
        Candidate { basis: BasisKind::Fine { step_nm: 10.0 }, smoothness: Smoothness::CrossValidated },
    ];
    for components in [2, 5] {
        if training > components {
            out.push(plain(BasisKind::Prior { components }));
        }
    }
    out
}

/// Scores every candidate on the observations and chooses the lowest score.
pub fn select(
    grid: &Grid,
    reflectances: &[Vec<f64>],
    observations: &[Observation],
    training: &[Sensitivities],
    candidates: &[Candidate],
) -> anyhow::Result<Selection> {
    anyhow::ensure!(!candidates.is_empty(), "the basis selection needs one candidate at least");
    let scores: Vec<Score> = candidates
        .iter()
        .map(|cand| {
            let label = label(&cand.basis, &cand.smoothness);
            let held = Basis::new(&cand.basis, grid, training).and_then(|basis| held_out(grid, reflectances, observations, &basis, &cand.smoothness));
            match held {
                Ok((patches, lamps)) => {
                    let score = lamps.map_or(patches, |l| 0.5 * (patches + l));
                    Score { label, candidate: cand.clone(), patches: Some(patches), lamps, score, failure: None }
                }
                Err(e) => Score { label, candidate: cand.clone(), patches: None, lamps: None, score: f64::INFINITY, failure: Some(format!("{e:#}")) },
            }
        })
        .collect();
    let chosen = (0..scores.len()).min_by(|&a, &b| scores[a].score.total_cmp(&scores[b].score)).expect("non-empty");
    anyhow::ensure!(
        scores[chosen].score.is_finite(),
        "no candidate basis could be fitted: {}",
        scores.iter().map(|s| format!("{}: {}", s.label, s.failure.as_deref().unwrap_or("?"))).collect::<Vec<_>>().join("; ")
    );
    let what = if scores[chosen].lamps.is_some() { "mean of the left-out-patch and left-out-lamp errors" } else { "left-out-patch error" };
    let runner_up = (0..scores.len()).filter(|&i| i != chosen && scores[i].score.is_finite()).min_by(|&a, &b| scores[a].score.total_cmp(&scores[b].score));
    let why = match runner_up {
        Some(r) => format!(
            "{} predicts held-out chart values best ({what} {:.2} %; next {} at {:.2} %)",
            scores[chosen].label,
            100.0 * scores[chosen].score,
            scores[r].label,
            100.0 * scores[r].score
        ),
        None => format!("{} is the only candidate that could be fitted ({what} {:.2} %)", scores[chosen].label, 100.0 * scores[chosen].score),
    };
    Ok(Selection { scores, chosen, why })
}

/// The patch and lamp held-out errors of one basis.
fn held_out(
    grid: &Grid,
    reflectances: &[Vec<f64>],
    observations: &[Observation],
    basis: &Basis,
    smoothness: &Smoothness,
) -> anyhow::Result<(f64, Option<f64>)> {
    let curves = |obs: &[Observation]| -> anyhow::Result<[Vec<f64>; 3]> {
        let fit = sensitivity_fit::fit(grid, reflectances, obs, basis, smoothness)?;
        Ok(fit.channels.map(|c| c.curve))
    };
    let predicted = |curves: &[Vec<f64>; 3], obs: &Observation| -> Vec<[f64; 3]> {
        predict(grid, curves, &obs.lamp, reflectances).into_iter().map(|v| v.map(|x| x * obs.exposure)).collect()
    };
    // Patches: one chart column at a time out of every photograph.
    let (mut patch_err, mut patch_norm) = (0.0, 0.0);
    for fold in 0..FOLDS {
        let out = |p: usize| p % FOLDS == fold;
        let kept: Vec<Observation> = observations
            .iter()
            .map(|o| Observation { valid: o.valid.iter().enumerate().map(|(p, v)| if out(p) { [false; 3] } else { *v }).collect(), ..o.clone() })
            .collect();
        let c = curves(&kept)?;
        for obs in observations {
            let (e, n) = squares(obs, &predicted(&c, obs), 1.0, &out);
            patch_err += e;
            patch_norm += n;
        }
    }
    anyhow::ensure!(patch_norm > 0.0, "no usable patch value to hold out");
    // Lamps: the photographs under each distinct lamp in turn, one least-squares scale each.
    let mut lamps: Vec<&Vec<f64>> = Vec::new();
    for o in observations {
        if !lamps.contains(&&o.lamp) {
            lamps.push(&o.lamp);
        }
    }
    let (mut lamp_err, mut lamp_norm) = (0.0, 0.0);
    if lamps.len() >= 2 {
        for lamp in &lamps {
            let kept: Vec<Observation> = observations.iter().filter(|o| o.lamp != **lamp).cloned().collect();
            let c = curves(&kept)?;
            let held: Vec<(&Observation, Vec<[f64; 3]>)> = observations.iter().filter(|o| o.lamp == **lamp).map(|o| (o, predicted(&c, o))).collect();
            let (mut wg, mut gg) = (0.0, 0.0);
            for (obs, pred) in &held {
                for (p, v) in obs.valid.iter().enumerate() {
                    for ch in (0..3).filter(|&ch| v[ch]) {
                        wg += obs.rgb[p][ch] * pred[p][ch];
                        gg += pred[p][ch] * pred[p][ch];
                    }
                }
            }
            let k = if gg > 0.0 { wg / gg } else { 0.0 };
            for (obs, pred) in &held {
                let (e, n) = squares(obs, pred, k, &|_| true);
                lamp_err += e;
                lamp_norm += n;
            }
        }
    }
    Ok(((patch_err / patch_norm).sqrt(), (lamp_norm > 0.0).then(|| (lamp_err / lamp_norm).sqrt())))
}

/// Σ (k ρ̂ − ρ)² and Σ ρ² over the used values of the patches `which` selects.
fn squares(obs: &Observation, predicted: &[[f64; 3]], k: f64, which: &dyn Fn(usize) -> bool) -> (f64, f64) {
    let (mut e, mut n) = (0.0, 0.0);
    for (p, pred) in predicted.iter().enumerate().filter(|&(p, _)| which(p)) {
        for ch in (0..3).filter(|&ch| obs.valid[p][ch]) {
            e += (k * pred[ch] - obs.rgb[p][ch]).powi(2);
            n += obs.rgb[p][ch].powi(2);
        }
    }
    (e, n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::testdata::{self, measured};
    use nalgebra::DVector;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;


    /// Chart values of `truth` (curves on the grid) under A and D65 with Gaussian noise of σ
    /// `noise` × the largest value.
    fn observe(g: &Grid, truth: &[Vec<f64>; 3], noise: f64, seed: u64) -> Vec<Observation> {
        let chart = testdata::chart(g);
        let mut rng = Pcg64::seed_from_u64(seed);
        ["A", "D65"]
            .iter()
            .map(|name| {
                let lamp = testdata::lamp(name, g);
                let clean = predict(g, truth, &lamp, &chart);
                let top = clean.iter().flatten().copied().fold(0.0, f64::max);
                let rgb = clean.iter().map(|v| v.map(|x| x + noise * top * crate::calibrate::synth::normal(&mut rng))).collect();
                // The noise is not given: with it, fine + CV smooths to the noise's floor
                // (`smoothness_floor`) and ties the Gaussian camera (0.365 % against the
                // Gaussians' 0.372 %, within the noise), a tie the selection has no rule for.
                Observation { lamp, exposure: 1.0, valid: vec![[true; 3]; chart.len()], rgb, noise: None }
            })
            .collect()
    }

    /// A camera inside `kind`: the curves F b with positive coefficients (a box or Gaussian
    /// camera), or for the prior its mean plus one spread along each component.
    fn inside(kind: &BasisKind, g: &Grid, training: &[Sensitivities]) -> [Vec<f64>; 3] {
        let basis = Basis::new(kind, g, training).unwrap();
        std::array::from_fn(|c| {
            let b = match kind {
                BasisKind::Prior { .. } => {
                    let l = basis.penalty.as_ref().unwrap();
                    DVector::from_fn(basis.size(), |j, _| if j == 0 { 1.0 } else { 0.8 / l[c][(j, j)] * if (j + c) % 2 == 0 { 1.0 } else { -1.0 } })
                }
                _ => DVector::from_fn(basis.size(), |j, _| 0.2 + ((3 * j + 5 * c) % 7) as f64 / 7.0),
            };
            (&basis.matrices[c] * b).iter().map(|v| v.max(0.0)).collect()
        })
    }

    /// The test: on cameras synthesised inside each basis (0.1 % noise, A + D65,
    /// fixed seeds), the selection picks that basis.
    #[test]
    fn the_selection_picks_the_basis_a_camera_was_made_in() {
        let g = Grid::new(400.0, 720.0, 10.0).unwrap();
        let training = measured();
        let candidates = default_candidates(training.len());
        let chart = testdata::chart(&g);
        for (i, cand) in candidates.iter().enumerate().filter(|(_, c)| c.smoothness == Smoothness::None) {
            let truth = inside(&cand.basis, &g, &training);
            let obs = observe(&g, &truth, 0.001, 11 + i as u64);
            let sel = select(&g, &chart, &obs, &training, &candidates).unwrap();
            let table: Vec<(String, f64)> = sel.scores.iter().map(|s| (s.label.clone(), s.score)).collect();
            assert_eq!(
                sel.chosen,
                i,
                "camera inside {}: chose {} ({table:?}); {}",
                label(&cand.basis, &cand.smoothness),
                sel.scores[sel.chosen].label,
                sel.why
            );
        }
    }

    #[test]
    fn a_candidate_that_cannot_be_fitted_is_listed_not_chosen() {
        let g = Grid::new(400.0, 720.0, 10.0).unwrap();
        let chart = testdata::chart(&g);
        let truth = inside(&BasisKind::Gaussian { n: 8 }, &g, &[]);
        let obs = observe(&g, &truth, 0.003, 3);
        let candidates = [
            Candidate { basis: BasisKind::Prior { components: 2 }, smoothness: Smoothness::None },
            Candidate { basis: BasisKind::Gaussian { n: 8 }, smoothness: Smoothness::None },
        ];
        let sel = select(&g, &chart, &obs, &[], &candidates).unwrap();
        assert_eq!(sel.chosen, 1);
        assert!(sel.scores[0].failure.as_deref().is_some_and(|f| f.contains("training cameras")), "{:?}", sel.scores[0]);
        assert!(sel.why.contains("only candidate"), "{}", sel.why);
    }
}
