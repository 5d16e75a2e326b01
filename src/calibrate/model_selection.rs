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
//!
//! **Ties: the one-standard-error rule** (ibid., §7.10.1). Six patch folds and two lamp
//! folds cannot tell apart candidates whose scores differ by less than the scores' own
//! spread over the folds, and the lowest score then wins by the noise's chance, not the
//! basis's merit (a Gaussian camera at 0.1 % noise: fine + CV 0.365 %, the true eight
//! Gaussians 0.372 %). So every candidate's difference from the best carries its standard
//! error, paired over the folds: the folds' relative RMS errors differ a lot between folds
//! (some chart columns are harder) but alike for every basis, so the spread of the
//! fold-by-fold *differences* d_f, sd(d)/√K, is what measures a tie (the unpaired error of
//! each score, tried first, was 0.11 % on a box camera at 0.1 % noise and made 9 boxes at
//! 0.45 % tie 8 Gaussians at 0.52 %); the patch and lamp parts are combined as independent.
//! The chosen candidate is the *simplest* one whose score is within that error of the best:
//! simplest meaning the fewest effective parameters, tr H summed over the channels of the
//! fit to every photograph (Hastie & Tibshirani's degrees of freedom of a linear smoother;
//! the number of coefficients for an unregularised basis, less for a regularised one).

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
    /// Relative RMS error of each patch fold (empty when it could not be fitted).
    pub patch_folds: Vec<f64>,
    /// Relative RMS error of each lamp fold (empty with one lamp).
    pub lamp_folds: Vec<f64>,
    /// The standard error of the score's difference from the best one's, paired over the
    /// folds (module header): 0 for the best, infinite when it could not be fitted.
    pub standard_error: f64,
    /// Effective parameters tr H of the fit to every photograph, summed over the channels:
    /// the complexity the one-standard-error rule prefers less of.
    pub effective_parameters: Option<f64>,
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
        BasisKind::PriorResidual { components, step_nm } => format!("prior mean+{components} + {step_nm} nm residual"),
    };
    match smoothness {
        Smoothness::None => basis,
        Smoothness::Fixed { tau } => format!("{basis} + τ {tau:e}"),
        Smoothness::CrossValidated => format!("{basis} + CV"),
    }
}

/// The candidates of `basis: auto`: the notes' nine boxes, eight Gaussians, the fine 10 nm
/// basis with cross-validated smoothness, and, with training cameras, the prior with 2 and
/// with 5 components (5 only with six cameras or more) and the prior with 2 plus a 10 nm
/// residual of cross-validated weight.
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
    if training > 2 {
        out.push(Candidate { basis: BasisKind::PriorResidual { components: 2, step_nm: 10.0 }, smoothness: Smoothness::CrossValidated });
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
                Ok(h) => {
                    let (patches, lamps) = (h.patches.rms(), h.lamps.as_ref().map(Folds::rms));
                    let score = lamps.map_or(patches, |l| 0.5 * (patches + l));
                    Score {
                        label,
                        candidate: cand.clone(),
                        patches: Some(patches),
                        lamps,
                        score,
                        patch_folds: h.patches.each(),
                        lamp_folds: h.lamps.as_ref().map(Folds::each).unwrap_or_default(),
                        standard_error: f64::INFINITY,
                        effective_parameters: Some(h.effective_parameters),
                        failure: None,
                    }
                }
                Err(e) => Score {
                    label,
                    candidate: cand.clone(),
                    patches: None,
                    lamps: None,
                    score: f64::INFINITY,
                    patch_folds: Vec::new(),
                    lamp_folds: Vec::new(),
                    standard_error: f64::INFINITY,
                    effective_parameters: None,
                    failure: Some(format!("{e:#}")),
                },
            }
        })
        .collect();
    let mut scores = scores;
    let best = (0..scores.len()).min_by(|&a, &b| scores[a].score.total_cmp(&scores[b].score)).expect("non-empty");
    anyhow::ensure!(
        scores[best].score.is_finite(),
        "no candidate basis could be fitted: {}",
        scores.iter().map(|s| format!("{}: {}", s.label, s.failure.as_deref().unwrap_or("?"))).collect::<Vec<_>>().join("; ")
    );
    for i in 0..scores.len() {
        if scores[i].score.is_finite() {
            scores[i].standard_error = paired_standard_error(&scores[i], &scores[best]);
        }
    }
    let chosen = one_standard_error(&scores, best);
    let what = if scores[chosen].lamps.is_some() { "mean of the left-out-patch and left-out-lamp errors" } else { "left-out-patch error" };
    let runner_up = (0..scores.len()).filter(|&i| i != chosen && scores[i].score.is_finite()).min_by(|&a, &b| scores[a].score.total_cmp(&scores[b].score));
    let why = match runner_up {
        Some(_) if chosen != best => format!(
            "{} is the simplest candidate ({:.1} effective parameters) within one standard error of the best, {} ({what} {:.2} % against {:.2} %, difference's standard error {:.2} %)",
            scores[chosen].label,
            scores[chosen].effective_parameters.unwrap_or(f64::NAN),
            scores[best].label,
            100.0 * scores[chosen].score,
            100.0 * scores[best].score,
            100.0 * scores[chosen].standard_error
        ),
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

/// The one-standard-error rule (module header): among the candidates whose score exceeds
/// `best`'s by at most their `standard_error`, the one with the fewest effective
/// parameters (the lower score on equal complexity).
fn one_standard_error(scores: &[Score], best: usize) -> usize {
    let complexity = |s: &Score| s.effective_parameters.unwrap_or(f64::INFINITY);
    (0..scores.len())
        .filter(|&i| scores[i].score - scores[best].score <= scores[i].standard_error)
        .min_by(|&a, &b| complexity(&scores[a]).total_cmp(&complexity(&scores[b])).then(scores[a].score.total_cmp(&scores[b].score)))
        .unwrap_or(best)
}

/// Squared errors and squared values, Σ (ρ̂ − ρ)² and Σ ρ², of each fold.
#[derive(Clone, Debug, Default)]
struct Folds(Vec<(f64, f64)>);

impl Folds {
    /// √(Σ errors / Σ values) over every fold.
    fn rms(&self) -> f64 {
        let (e, n) = self.0.iter().fold((0.0, 0.0), |(e, n), f| (e + f.0, n + f.1));
        (e / n).sqrt()
    }

    /// Each fold's relative RMS error (0 for a fold with nothing held out).
    fn each(&self) -> Vec<f64> {
        self.0.iter().map(|f| if f.1 > 0.0 { (f.0 / f.1).sqrt() } else { 0.0 }).collect()
    }
}

/// The standard error of the mean of the fold-by-fold differences a_f − b_f, sd/√K (0 with
/// fewer than two folds).
fn paired(a: &[f64], b: &[f64]) -> f64 {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let k = d.len() as f64;
    if k < 2.0 {
        return 0.0;
    }
    let mean = d.iter().sum::<f64>() / k;
    (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (k - 1.0) / k).sqrt()
}

/// The standard error of `a.score − b.score`, paired over the folds, the patch and lamp
/// parts (each half of the score with two lamps or more) combined as independent.
fn paired_standard_error(a: &Score, b: &Score) -> f64 {
    let patches = paired(&a.patch_folds, &b.patch_folds);
    if a.lamp_folds.is_empty() { patches } else { 0.5 * patches.hypot(paired(&a.lamp_folds, &b.lamp_folds)) }
}

/// One basis's held-out errors per fold and its complexity.
struct HeldOut {
    /// The patch folds.
    patches: Folds,
    /// The lamp folds, with two lamps or more.
    lamps: Option<Folds>,
    /// tr H summed over the channels of the fit to every observation.
    effective_parameters: f64,
}

/// The patch and lamp held-out errors of one basis.
fn held_out(grid: &Grid, reflectances: &[Vec<f64>], observations: &[Observation], basis: &Basis, smoothness: &Smoothness) -> anyhow::Result<HeldOut> {
    let curves = |obs: &[Observation]| -> anyhow::Result<[Vec<f64>; 3]> {
        let fit = sensitivity_fit::fit(grid, reflectances, obs, basis, smoothness)?;
        Ok(fit.channels.map(|c| c.curve))
    };
    let effective_parameters = sensitivity_fit::fit(grid, reflectances, observations, basis, smoothness)?.channels.iter().map(|c| c.effective_parameters).sum();
    let predicted = |curves: &[Vec<f64>; 3], obs: &Observation| -> Vec<[f64; 3]> {
        predict(grid, curves, &obs.lamp, reflectances).into_iter().map(|v| v.map(|x| x * obs.exposure)).collect()
    };
    // Patches: one chart column at a time out of every photograph.
    let mut patches = Folds::default();
    for fold in 0..FOLDS {
        let (mut patch_err, mut patch_norm) = (0.0, 0.0);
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
        patches.0.push((patch_err, patch_norm));
    }
    anyhow::ensure!(patches.0.iter().any(|f| f.1 > 0.0), "no usable patch value to hold out");
    // Lamps: the photographs under each distinct lamp in turn, one least-squares scale each.
    let mut lamps: Vec<&Vec<f64>> = Vec::new();
    for o in observations {
        if !lamps.contains(&&o.lamp) {
            lamps.push(&o.lamp);
        }
    }
    let mut lamp_folds = Folds::default();
    if lamps.len() >= 2 {
        for lamp in &lamps {
            let (mut lamp_err, mut lamp_norm) = (0.0, 0.0);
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
            lamp_folds.0.push((lamp_err, lamp_norm));
        }
    }
    let lamps = lamp_folds.0.iter().any(|f| f.1 > 0.0).then_some(lamp_folds);
    Ok(HeldOut { patches, lamps, effective_parameters })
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
    use crate::calibrate::testdata::{self, chart_values as observe, measured};
    use nalgebra::DVector;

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

    /// The test: on cameras synthesised inside each basis (0.1 % noise, known to the
    /// fit, A + D65, fixed seeds), the selection picks that basis. With the noise known,
    /// fine + CV smooths to the noise's floor and ties the Gaussian camera (0.365 % against
    /// the true Gaussians' 0.372 %, within the noise); the one-standard-error rule settles
    /// the tie for the simpler basis.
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
            // The Gaussian camera is the tie the rule settles: fine + CV scores lower.
            if cand.basis == (BasisKind::Gaussian { n: 8 }) {
                assert!(sel.why.contains("simplest candidate"), "{}", sel.why);
            }
        }
    }

    /// The rule on a planted table: the best score, one within its standard error with
    /// fewer effective parameters (chosen), and a simpler one outside it (not chosen).
    #[test]
    fn the_one_standard_error_rule_picks_the_simpler_of_tied_candidates() {
        let score = |score: f64, standard_error: f64, effective: f64| Score {
            label: format!("{effective}"),
            candidate: Candidate { basis: BasisKind::Gaussian { n: 8 }, smoothness: Smoothness::None },
            patches: Some(score),
            lamps: None,
            score,
            patch_folds: Vec::new(),
            lamp_folds: Vec::new(),
            standard_error,
            effective_parameters: Some(effective),
            failure: None,
        };
        let table = [score(0.0100, 0.0, 20.0), score(0.0108, 0.0010, 9.0), score(0.0120, 0.0010, 3.0)];
        assert_eq!(one_standard_error(&table, 0), 1);
        // Without the tie the best stays.
        let apart = [score(0.0100, 0.0, 20.0), score(0.0108, 0.0005, 9.0)];
        assert_eq!(one_standard_error(&apart, 0), 0);
        // Paired over folds: a constant difference has no spread whatever the folds' own
        // spread; differences 1 and 3 have sd √2, standard error 1.
        assert_eq!(paired(&[1.0, 5.0, 9.0], &[0.5, 4.5, 8.5]), 0.0);
        assert!((paired(&[2.0, 3.0], &[1.0, 0.0]) - 1.0).abs() < 1e-12);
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
