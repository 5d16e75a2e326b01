//! The `calibration_accuracy` stage: every camera of a directory recovered in turn, left out
//! of the prior it is tested against, × noise × basis × lamp set (physics notes §5.3
//! protocol, [`crate::calibrate::accuracy`]). Writes `report/calibration_accuracy.{json,html,svg}`
//! and every trial in `trials.json`.

use std::fmt::Write as _;

use anyhow::Context as _;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{Planner, error_at, located};
use crate::calibrate::accuracy::{self, Errors, Trial, default_smoothness};
use crate::calibrate::basis::{Basis, BasisKind};
use crate::calibrate::calibration::{ResponseMode, Settings};
use crate::calibrate::grid::Grid;
use crate::calibrate::response::ResponseCurve;
use crate::calibrate::{families, model_selection, synthetic_cameras};
use crate::manifest::calibrate::solve_grid;
use crate::plot::{Axis, Colour, Mark, Plot, Series};
use crate::progress::Progress;
use crate::spectrum::{Sensitivities, Spectrum};
use crate::stage::{Stage, StageContext};

/// Everything the study depends on, resolved at plan time.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AccuracyParams {
    /// `(file name, camera)`.
    pub cameras: Vec<(String, Sensitivities)>,
    /// The chart.
    pub reflectances: Vec<Spectrum>,
    /// Noise levels.
    pub noise: Vec<f64>,
    /// Bases.
    pub bases: Vec<BasisKind>,
    /// Lamp sets `(names joined by +, spectra)`.
    pub lamp_sets: Vec<(String, Vec<Spectrum>)>,
    /// `(name, spectrum)` of the evaluation lamp.
    pub evaluate: (String, Spectrum),
    /// The solve grid.
    pub grid: Grid,
    /// The photographed evaluations, if asked for.
    pub photographed: Option<PhotographedParams>,
}

/// The photographed evaluations' noise, lamps, extra solve grids, exposures and response mode.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PhotographedParams {
    /// Shot noise σ at full scale.
    pub noise: f64,
    /// `(names joined by +, spectra)`.
    pub lamps: (String, Vec<Spectrum>),
    /// Solve grids fitted beside the study's own, each containing its range (over which
    /// the curve errors are measured; [`accuracy::errors`]).
    #[serde(default)]
    pub wider_grids: Vec<Grid>,
    /// Exposures per lamp, in stops.
    pub bracket_ev: Vec<f64>,
    /// How the calibrations find the response curve.
    pub response: ResponseMode,
}

/// The two photographed evaluations' trials (every camera × basis).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Photographed {
    /// Each camera of the directory with its family left out of the prior.
    pub family_left_out: Vec<TrialRow>,
    /// The synthetic out-of-family cameras, the prior trained on every camera.
    pub out_of_family: Vec<TrialRow>,
}

/// One trial.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrialRow {
    /// Camera file.
    pub camera: String,
    /// Basis.
    pub basis: String,
    /// Lamp set.
    pub lamps: String,
    /// Noise σ.
    pub noise: f64,
    /// The errors.
    pub errors: Errors,
}

/// One table row: the mean over cameras of one configuration.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SummaryRow {
    /// Basis.
    pub basis: String,
    /// Lamp set.
    pub lamps: String,
    /// Noise σ (%).
    pub noise_percent: f64,
    /// Mean curve relRMSE (%), red.
    pub curve_r: f64,
    /// Green.
    pub curve_g: f64,
    /// Blue.
    pub curve_b: f64,
    /// Mean prediction error (%) under the evaluation lamp.
    pub prediction: f64,
    /// Mean ΔE00 after colour correction.
    pub delta_e00: f64,
    /// Cameras meeting both targets (≤ 10% per channel, ≤ 1.5% prediction).
    pub meeting_targets: String,
    /// Mean over cameras and channels of the fraction of wavelengths (%) at which the true
    /// curve lies inside the fit's 95 % band (target ≥ 90 %).
    pub band_coverage: f64,
    /// Cameras whose residuals exceed what the noise explains, of those with known noise
    /// (`k/n`; `–` without noise).
    pub flagged: String,
    /// Mean relative error (%) of the fitted response curve over codes 0.05–0.95 (target
    /// ≤ 1 %); `None` when the curve was given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub response: Option<f64>,
}

/// The stage.
pub struct CalibrationAccuracy {
    /// Its parameters.
    pub params: AccuracyParams,
}

fn basis_label(b: &BasisKind) -> String {
    model_selection::label(b, &default_smoothness(b))
}

/// How a response mode is written in a manifest, for the report.
fn response_label(mode: &ResponseMode) -> String {
    match mode {
        ResponseMode::Given(curve) => format!("given {curve:?}"),
        ResponseMode::Greys { order, .. } => format!("greys, degree {order}"),
        ResponseMode::Bracket { smoothness } => format!("Debevec–Malik, smoothness {smoothness}"),
        ResponseMode::Joint { intervals } => format!("joint with the sensitivities, {intervals} spline intervals"),
    }
}

impl CalibrationAccuracy {
    /// Every trial, counted off on `progress` as fits.
    fn trials(&self, progress: &Progress) -> anyhow::Result<Vec<TrialRow>> {
        let p = &self.params;
        progress.set_length((p.cameras.len() * p.bases.len() * p.lamp_sets.len() * p.noise.len()) as u64, "fits");
        let per_camera: Vec<anyhow::Result<Vec<TrialRow>>> = (0..p.cameras.len())
            .into_par_iter()
            .map(|k| {
                let (name, truth) = &p.cameras[k];
                let training: Vec<Sensitivities> = p.cameras.iter().enumerate().filter(|&(i, _)| i != k).map(|(_, c)| c.1.clone()).collect();
                let mut rows = Vec::new();
                for kind in &p.bases {
                    let basis = Basis::new(kind, &p.grid, &training)?;
                    for (set, lamps) in &p.lamp_sets {
                        for (n, &noise) in p.noise.iter().enumerate() {
                            let trial = Trial { truth, lamps, reflectances: &p.reflectances, noise, seed: (k * 1000 + n) as u64 };
                            let errors = accuracy::run(&trial, &p.grid, &basis, &default_smoothness(kind), &p.evaluate.1).with_context(|| format!("{name}, {}, {set}, noise {noise}", basis_label(kind)))?;
                            rows.push(TrialRow { camera: name.clone(), basis: basis_label(kind), lamps: set.clone(), noise, errors });
                            progress.inc(1);
                        }
                    }
                }
                Ok(rows)
            })
            .collect();
        let mut all = Vec::new();
        for r in per_camera {
            all.extend(r?);
        }
        Ok(all)
    }

    /// The photographed evaluations, counted off on `progress` as cameras.
    fn photographed(&self, ph: &PhotographedParams, progress: &Progress) -> anyhow::Result<Photographed> {
        let p = &self.params;
        let synthetic = synthetic_cameras::cameras();
        progress.set_length((p.cameras.len() + synthetic.len()) as u64, "photographed cameras");
        let everyone: Vec<Sensitivities> = p.cameras.iter().map(|c| c.1.clone()).collect();
        // Every basis on the study's grid, then on each wider one (labelled with its range).
        let fits: Vec<(&BasisKind, &Grid, String)> = std::iter::once(&p.grid)
            .chain(&ph.wider_grids)
            .enumerate()
            .flat_map(|(g, grid)| {
                // Labelled by position, so a wider grid equal to the study's is still its own row.
                let (lo, hi) = grid.range();
                let fitted_on = if g == 0 { String::new() } else { format!(", fitted on {lo}–{hi} nm") };
                p.bases.iter().map(move |kind| (kind, grid, format!("{}{fitted_on}", basis_label(kind))))
            })
            .collect();
        // Camera k of the directory (k < n) trains on all but its family; a synthetic one on all.
        let n = p.cameras.len();
        let rows = |k: usize, name: &str, truth: &Sensitivities| -> anyhow::Result<Vec<TrialRow>> {
            let training: Vec<Sensitivities> = if k < n {
                let family = families::family(k, &p.cameras, &p.grid);
                everyone.iter().zip(&family).filter(|(_, f)| !**f).map(|(c, _)| c.clone()).collect()
            } else {
                everyone.clone()
            };
            let settings: Vec<Settings> = fits
                .iter()
                .map(|(kind, grid, _)| Settings {
                    grid: (*grid).clone(),
                    basis: (*kind).clone(),
                    smoothness: default_smoothness(kind),
                    response: ph.response.clone(),
                    reflectances: p.reflectances.clone(),
                    training: training.clone(),
                    candidates: Vec::new(),
                    illumination: Default::default(),
                })
                .collect();
            let trial = Trial { truth, lamps: &ph.lamps.1, reflectances: &p.reflectances, noise: ph.noise, seed: 1_000_000 + k as u64 };
            let errors = accuracy::run_photographed(&trial, &ph.bracket_ev, &settings, &p.evaluate.1, p.grid.range()).with_context(|| format!("{name}, photographed"))?;
            progress.inc(1);
            let row = |((_, _, label), errors): (&(&BasisKind, &Grid, String), Errors)| TrialRow { camera: name.to_string(), basis: label.clone(), lamps: ph.lamps.0.clone(), noise: ph.noise, errors };
            Ok(fits.iter().zip(errors).map(row).collect())
        };
        let all: Vec<(&String, &Sensitivities)> = p.cameras.iter().chain(&synthetic).map(|(n, c)| (n, c)).collect();
        let per_camera: Vec<anyhow::Result<Vec<TrialRow>>> = all.par_iter().enumerate().map(|(k, (name, truth))| rows(k, name, truth)).collect();
        let mut out = Photographed { family_left_out: Vec::new(), out_of_family: Vec::new() };
        for (k, r) in per_camera.into_iter().enumerate() {
            if k < n { &mut out.family_left_out } else { &mut out.out_of_family }.extend(r?);
        }
        Ok(out)
    }
}

/// Means over cameras, in the order bases × lamp sets × noise.
fn summarise(trials: &[TrialRow]) -> Vec<SummaryRow> {
    let mut keys: Vec<(String, String, f64)> = Vec::new();
    for t in trials {
        if !keys.iter().any(|k| k.0 == t.basis && k.1 == t.lamps && k.2 == t.noise) {
            keys.push((t.basis.clone(), t.lamps.clone(), t.noise));
        }
    }
    keys.into_iter()
        .map(|(basis, lamps, noise)| {
            let rows: Vec<&TrialRow> = trials.iter().filter(|t| t.basis == basis && t.lamps == lamps && t.noise == noise).collect();
            let n = rows.len() as f64;
            let mean = |f: &dyn Fn(&Errors) -> f64| 100.0 * rows.iter().map(|r| f(&r.errors)).sum::<f64>() / n;
            let ok = rows.iter().filter(|r| r.errors.curve_rel_rmse.iter().all(|&e| e <= 0.10) && r.errors.prediction_rel <= 0.015).count();
            let tested: Vec<bool> = rows.iter().filter_map(|r| r.errors.outside).collect();
            let flagged = if tested.is_empty() { "–".to_string() } else { format!("{}/{}", tested.iter().filter(|&&o| o).count(), tested.len()) };
            let responses: Vec<f64> = rows.iter().filter_map(|r| r.errors.response_rel).collect();
            let response = (!responses.is_empty()).then(|| 100.0 * responses.iter().sum::<f64>() / responses.len() as f64);
            SummaryRow {
                curve_r: mean(&|e| e.curve_rel_rmse[0]),
                curve_g: mean(&|e| e.curve_rel_rmse[1]),
                curve_b: mean(&|e| e.curve_rel_rmse[2]),
                prediction: mean(&|e| e.prediction_rel),
                delta_e00: mean(&|e| e.delta_e00) / 100.0,
                meeting_targets: format!("{ok}/{}", rows.len()),
                band_coverage: mean(&|e| e.band_coverage.iter().sum::<f64>() / 3.0),
                flagged,
                response,
                basis,
                lamps,
                noise_percent: 100.0 * noise,
            }
        })
        .collect()
}

/// A table of summary rows under `caption`, each mean marked ✓ (meets its target: curve
/// ≤ 10 % per channel, prediction ≤ 1.5 %, band coverage ≥ 90 %, a fitted response ≤ 1 %)
/// or ✗; the response column only when some row fitted one.
fn html_table(caption: &str, rows: &[SummaryRow]) -> String {
    let fitted = rows.iter().any(|r| r.response.is_some());
    let mut h = format!(
        "<table class=\"calibration-accuracy\">\n<caption>{caption}</caption>\n<tr><th>basis</th><th>lamps</th><th>noise %</th><th>curve R %</th><th>curve G %</th><th>curve B %</th><th>prediction %</th><th>ΔE00</th><th>meeting targets</th><th>95 % band coverage %</th><th>flagged outside</th>{}</tr>\n",
        if fitted { "<th>response % (codes 0.05–0.95)</th>" } else { "" }
    );
    let marked_if = |meets: bool, value: f64, digits: usize| {
        let (class, mark) = if meets { ("meets", "✓") } else { ("misses", "✗") };
        format!("<td class=\"{class}\">{value:.digits$} {mark}</td>")
    };
    let marked = |value: f64, target: f64, digits: usize| marked_if(value <= target, value, digits);
    for r in rows {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td>{}{}{}{}<td>{:.2}</td><td>{}</td>{}<td>{}</td>{}</tr>",
            r.basis,
            r.lamps,
            r.noise_percent,
            marked(r.curve_r, 10.0, 1),
            marked(r.curve_g, 10.0, 1),
            marked(r.curve_b, 10.0, 1),
            marked(r.prediction, 1.5, 2),
            r.delta_e00,
            r.meeting_targets,
            marked_if(r.band_coverage >= 90.0, r.band_coverage, 1),
            r.flagged,
            match (fitted, r.response) {
                (false, _) => String::new(),
                (true, Some(e)) => marked(e, 1.0, 2),
                (true, None) => "<td>given</td>".into(),
            }
        );
    }
    h.push_str("</table>\n");
    h
}

fn html(rows: &[SummaryRow], evaluate: &str, cameras: usize) -> String {
    let caption = format!(
        "Leave-one-camera-out over {cameras} cameras: mean curve relRMSE (per-channel scale), prediction error and ΔE00 under {evaluate}; targets ≤ 10% per channel, ≤ 1.5% and band coverage ≥ 90% (✓ met, ✗ missed); flagged: residuals beyond the noise (χ² at p < 10⁻³)"
    );
    html_table(&caption, rows)
}

/// The photographed evaluations' tables: family left out, then synthetic out-of-family.
fn html_photographed(family: &[SummaryRow], synthetic: &[SummaryRow], evaluate: &str, ph: &PhotographedParams, (lo, hi): (f64, f64)) -> String {
    let percent = 100.0 * ph.noise;
    let stops: Vec<String> = ph.bracket_ev.iter().map(|ev| format!("{ev:+}")).collect();
    let response = match &ph.response {
        ResponseMode::Given(ResponseCurve::Srgb) => "the sRGB curve given".to_string(),
        ResponseMode::Given(_) => format!("the response {} (the photographs' is sRGB)", response_label(&ph.response)),
        mode => format!("the response fitted ({}; target ≤ 1% over codes 0.05–0.95)", response_label(mode)),
    };
    let how = format!(
        "photographed as the photograph stage does (8-bit sRGB, perspective, {percent}% shot noise, {} EV per lamp), calibrated with {response}; curve errors over {lo}–{hi} nm whatever grid was fitted on, errors under {evaluate}, targets ≤ 10% per channel, ≤ 1.5% and 95% band coverage ≥ 90%; flagged: residuals beyond the patches' noise (χ² at p < 10⁻³)",
        stops.join(", ")
    );
    let cameras = |rows: &[SummaryRow]| rows.first().map_or("0".into(), |r| r.meeting_targets.rsplit('/').next().unwrap_or("0").to_string());
    let kinds = "layered sensor, phone, machine vision with IR tail, peaks ±20 nm, secondary lobes";
    html_table(&format!("Family left out of the prior (same maker, or curves within 5%) over {} cameras, {how}", cameras(family)), family)
        + &html_table(&format!("Synthetic out-of-family cameras ({}: {kinds}), prior on every camera, {how}", cameras(synthetic)), synthetic)
}

impl Stage for CalibrationAccuracy {
    fn kind(&self) -> &'static str {
        "calibration_accuracy"
    }

    fn version(&self) -> u32 {
        // 2: figures drawn by `crate::plot` (other SVGs; the same numbers).
        // 3: targets marked in the tables; the photographed evaluations.
        // 4: the 95 % band's coverage and the misfit flag.
        // 5: a prior's band counts the training spread past the components fitted.
        // 6: photographed brackets and a fitted response; the photographed evaluations
        //    also on `wider_grids`.
        6
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).expect("study parameters serialise")
    }

    fn run(&self, ctx: &mut StageContext) -> anyhow::Result<()> {
        let trials = self.trials(ctx.progress())?;
        let rows = summarise(&trials);
        ctx.write_json("trials.json", &trials)?;
        let report = ctx.report_dir()?;
        ctx.write_json("report/calibration_accuracy.json", &rows)?;
        let mut page = html(&rows, &self.params.evaluate.0, self.params.cameras.len());
        if let Some(ph) = &self.params.photographed {
            let photographed = self.photographed(ph, ctx.progress())?;
            ctx.write_json("photographed_trials.json", &photographed)?;
            let (family, synthetic) = (summarise(&photographed.family_left_out), summarise(&photographed.out_of_family));
            ctx.write_json("report/calibration_accuracy_photographed.json", &serde_json::json!({"family_left_out": family, "out_of_family": synthetic}))?;
            page += &html_photographed(&family, &synthetic, &self.params.evaluate.0, ph, self.params.grid.range());
        }
        std::fs::write(report.join("calibration_accuracy.html"), page).context("writing report/calibration_accuracy.html")?;
        // Mean curve error (mean of channels) against noise: one line per basis and lamp set.
        let mut series: Vec<Series> = Vec::new();
        for r in &rows {
            let label = format!("{}, {}", r.basis, r.lamps);
            let i = series.iter().position(|s| s.name == label).unwrap_or_else(|| {
                let set = self.params.lamp_sets.iter().position(|l| l.0 == r.lamps).unwrap_or(0);
                let basis = self.params.bases.iter().position(|b| basis_label(b) == r.basis).unwrap_or(0);
                series.push(Series { name: label, colour: Colour::nth(basis), mark: if set == 0 { Mark::Dashed } else { Mark::Line }, points: Vec::new() });
                series.len() - 1
            });
            series[i].points.push((r.noise_percent, (r.curve_r + r.curve_g + r.curve_b) / 3.0));
        }
        let (noise, error) = (Axis::linear("noise σ", Some("% of the largest value")), Axis::linear("curve relRMSE", Some("%")));
        Plot { title: "Curve error against noise (mean over cameras and channels)".into(), x: noise, y: error, series }.write_svg(&report.join("calibration_accuracy.svg"))?;
        ctx.set_meta("trials", trials.len());
        Ok(())
    }
}

/// `(names joined by +, spectra)` of the lamps `set`.
fn lamp_set(p: &mut Planner, set: &[serde_saphyr::Spanned<String>]) -> anyhow::Result<(String, Vec<Spectrum>)> {
    let spectra = set.iter().map(|name| p.spectrum(&name.value).map_err(located(name, "calibration_accuracy: lamp"))).collect::<anyhow::Result<Vec<_>>>()?;
    Ok((set.iter().map(|n| n.value.as_str()).collect::<Vec<_>>().join("+"), spectra))
}

/// Plans the study if the manifest has a `calibration_accuracy:` section (whose checks,
/// `manifest::calibrate`, ensured the cameras, grid, lamps and bases are usable).
pub fn plan(p: &mut Planner) -> anyhow::Result<()> {
    let manifest = p.manifest;
    let Some(s) = &manifest.calibration_accuracy else { return Ok(()) };
    let files = p.reads().camera_files(&s.cameras.value).map_err(|e| error_at(s.cameras.referenced, format!("calibration_accuracy: cameras: {e}")))?;
    let cameras = files.iter().map(|f| Ok((f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(), Sensitivities::read_csv(f)?))).collect::<anyhow::Result<Vec<_>>>().map_err(located(&s.cameras, "calibration_accuracy: cameras"))?;
    let grid = solve_grid(s.wavelengths.as_ref()).map_err(anyhow::Error::msg)?;
    let lamp_sets = s.lamp_sets.iter().map(|set| lamp_set(p, set)).collect::<anyhow::Result<Vec<_>>>()?;
    let evaluate = (s.evaluate.value.clone(), p.spectrum(&s.evaluate.value).map_err(located(&s.evaluate, "calibration_accuracy: evaluate"))?);
    let photographed = match &s.photographed {
        Some(ph) => {
            let wider_grids = ph.wider_grids.iter().map(|w| solve_grid(Some(w)).map_err(|e| error_at(w.referenced, format!("calibration_accuracy.photographed.wider_grids: {e}")))).collect::<anyhow::Result<Vec<_>>>()?;
            Some(PhotographedParams { noise: ph.noise, lamps: lamp_set(p, &ph.lamps)?, wider_grids, bracket_ev: ph.bracket_ev.clone(), response: ph.response.mode() })
        }
        None => None,
    };
    let params = AccuracyParams {
        cameras,
        reflectances: s.chart.patches().iter().map(|p| p.reflectance.clone()).collect(),
        noise: s.noise.clone(),
        bases: s.bases.clone(),
        lamp_sets,
        evaluate,
        grid,
        photographed,
    };
    p.add("calibration_accuracy", Box::new(CalibrationAccuracy { params }), vec![]);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stages::calibrate::tests::plan_yaml;

    #[test]
    fn the_experiment_plans_and_a_small_study_runs() {
        let yaml = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/calibration_accuracy.yaml")).unwrap();
        let builder = plan_yaml(&yaml).unwrap();
        let node = builder.nodes().iter().find(|n| n.stage.kind() == "calibration_accuracy").unwrap();
        let mut params: AccuracyParams = serde_json::from_value(node.stage.params()).unwrap();
        assert_eq!((params.cameras.len(), params.noise.len(), params.bases.len(), params.lamp_sets.len()), (40, 3, 5, 2));
        // Run a small version: three cameras of three makers (so each family leaves two
        // cameras for the prior), two bases, one noise level.
        let keep = ["rawtoaces_canon_eos_5d.csv", "rawtoaces_nikon_d70.csv", "rawtoaces_sony_ilce_9.csv"];
        params.cameras.retain(|c| keep.contains(&c.0.as_str()));
        params.bases = vec![BasisKind::Boxes { n: 9 }, BasisKind::Prior { components: 1 }];
        params.noise = vec![0.005];
        assert_eq!(params.photographed.as_ref().map(|p| (p.noise, p.lamps.0.as_str(), p.wider_grids.len())), Some((0.005, "A+D65", 1)));
        // The photographed evaluations through the whole calibration: the response fitted
        // jointly from a 0/−2 EV bracket.
        let ph = params.photographed.as_mut().unwrap();
        (ph.bracket_ev, ph.response) = (vec![0.0, -2.0], ResponseMode::Joint { intervals: 8 });
        let dir = tempfile::tempdir().unwrap();
        let mut ctx = StageContext::new(Default::default(), dir.path().to_path_buf(), Progress::hidden());
        CalibrationAccuracy { params }.run(&mut ctx).unwrap();
        let rows: Vec<SummaryRow> = serde_json::from_slice(&std::fs::read(dir.path().join("report/calibration_accuracy.json")).unwrap()).unwrap();
        assert_eq!(rows.len(), 2 * 2);
        assert!(rows.iter().all(|r| r.curve_g > 0.0 && r.prediction > 0.0 && r.delta_e00 > 0.0 && r.meeting_targets.ends_with("/3")), "{rows:?}");
        let html = std::fs::read_to_string(dir.path().join("report/calibration_accuracy.html")).unwrap();
        assert!(std::fs::read_to_string(dir.path().join("report/calibration_accuracy.svg")).unwrap().contains("9 boxes, A+D65"));
        // Both photographed evaluations, one row per basis and grid each, targets marked.
        let photographed: Photographed = serde_json::from_slice(&std::fs::read(dir.path().join("photographed_trials.json")).unwrap()).unwrap();
        assert_eq!((photographed.family_left_out.len(), photographed.out_of_family.len()), (3 * 2 * 2, synthetic_cameras::cameras().len() * 2 * 2));
        assert!(html.contains("Family left out of the prior") && html.contains("Synthetic out-of-family cameras (6:"), "{html}");
        assert!(html.contains("9 boxes, fitted on 380–780 nm") && html.contains("curve errors over 400–720 nm"), "{html}");
        assert_eq!(html.matches("<tr>").count(), (1 + 4) + 2 * (1 + 2 * 2));
        assert!(html.contains('✓') || html.contains('✗'));
        // The band's coverage in every table, and the misfit flag where the noise is known.
        assert_eq!(html.matches("95 % band coverage").count(), 3, "{html}");
        assert!(rows.iter().all(|r| r.band_coverage > 0.0 && r.band_coverage <= 100.0 && r.flagged != "–"), "{rows:?}");
        assert!(photographed.out_of_family.iter().all(|t| t.errors.outside.is_some()));
        // Every photographed calibration scored its fitted response, and the tables show it.
        // The joint curve is as good as the basis's fit: where the camera is outside the
        // basis the warp absorbs the misfit (measured up to 68 % with a one-component prior,
        // 9 % for the IR-tail camera in nine boxes), and those fits are flagged; an
        // unflagged one is within 1.5 % (measured ≤ 0.86 %, 6 of 18).
        let all = || photographed.family_left_out.iter().chain(&photographed.out_of_family);
        let responses: Vec<(f64, Option<bool>, &str, &str)> = all().filter_map(|t| Some((t.errors.response_rel?, t.errors.outside, t.camera.as_str(), t.basis.as_str()))).collect();
        assert_eq!(responses.len(), all().count());
        assert!(responses.iter().filter(|r| r.1 == Some(false)).count() >= 3, "{responses:?}");
        assert!(responses.iter().all(|r| r.0 > 0.0 && (r.1 == Some(true) || r.0 < 0.015)), "{responses:?}");
        assert_eq!(html.matches("<th>response % (codes 0.05–0.95)</th>").count(), 2, "{html}");
        assert!(html.contains("+0, -2 EV per lamp") && html.contains("joint with the sensitivities, 8 spline intervals"), "{html}");
    }

    /// The measurement of issue 14, items 2–4 (about 140 s on two cores in the test
    /// profile, so not in the suite: `cargo test --lib -- --ignored prior_residual`): the
    /// experiment's photographed evaluations (family left out over the 40 cameras of
    /// `data/cameras/`, and the six synthetic out-of-family cameras; 8-bit sRGB, 0.5 %
    /// noise, A + D65, errors under D65) for the prior, the prior plus a 10 nm residual and
    /// the other bases. The tables are printed. Measured (mean curve error R/G/B, prediction,
    /// band coverage), on 400–720 nm: family left out, prior 19.3/11.2/8.6 %, 1.58 %, 55 %;
    /// prior + residual 5.6/2.7/5.8 %, 0.15 %, 90.4 %. Out of family, prior
    /// 42.4/35.5/37.4 %, 10.6 %, 54 %; prior + residual 19.6/16.8/25.8 %, 0.42 %, 90.4 % (84 %
    /// and 87 % before the band counted the prior's components past those fitted,
    /// [`crate::calibrate::band`]). The experiment's `wider_grids` fits every basis again on
    /// 380–780 nm (curves still compared over 400–720 nm): family left out, fine 10 nm + CV
    /// 7.0/3.5/5.8 %, 0.16 %, 94.1 %; prior + residual 5.4/2.5/5.3 %, 0.16 %, 91.9 %; out of
    /// family, fine 4.1/1.7/3.1 %, 0.17 %, 98.1 %, 6/6 meeting; prior + residual
    /// 4.4/3.0/5.7 %, 0.17 %, 96.1 %.
    /// The residual must keep beating the prior on both sets, with prediction ≤ 1.5 % and
    /// coverage ≥ 90 % (the target) on 400–720 nm, and fine and the residual must
    /// meet the curve and prediction targets on both sets on the wider grid.
    #[test]
    #[ignore = "a 140-second measurement; run with --ignored"]
    fn prior_residual_on_both_photographed_evaluations() {
        let yaml = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/calibration_accuracy.yaml")).unwrap();
        let builder = plan_yaml(&yaml).unwrap();
        let node = builder.nodes().iter().find(|n| n.stage.kind() == "calibration_accuracy").unwrap();
        let mut params: AccuracyParams = serde_json::from_value(node.stage.params()).unwrap();
        params.bases = vec![
            BasisKind::Gaussian { n: 8 },
            BasisKind::Fine { step_nm: 10.0 },
            BasisKind::Prior { components: 2 },
            BasisKind::Prior { components: 5 },
            BasisKind::PriorResidual { components: 2, step_nm: 10.0 },
        ];
        let ph = params.photographed.clone().unwrap();
        let study = CalibrationAccuracy { params };
        let photographed = study.photographed(&ph, &Progress::hidden()).unwrap();
        let (family, synthetic) = (summarise(&photographed.family_left_out), summarise(&photographed.out_of_family));
        for (what, rows) in [("family left out", &family), ("out of family", &synthetic)] {
            for r in rows.iter() {
                eprintln!(
                    "{what}: {}: curves {:.1}/{:.1}/{:.1} %, prediction {:.2} %, ΔE00 {:.2}, meeting {}, band coverage {:.1} %, flagged {}, response {:?} %",
                    r.basis, r.curve_r, r.curve_g, r.curve_b, r.prediction, r.delta_e00, r.meeting_targets, r.band_coverage, r.flagged, r.response
                );
            }
        }
        let mean = |r: &SummaryRow| (r.curve_r + r.curve_g + r.curve_b) / 3.0;
        let meets = |r: &SummaryRow| [r.curve_r, r.curve_g, r.curve_b].iter().all(|&e| e <= 10.0) && r.prediction <= 1.5;
        for rows in [&family, &synthetic] {
            let (prior, residual) = (&rows[2], &rows[4]);
            assert!(mean(residual) < mean(prior) && residual.prediction <= 1.5 && residual.band_coverage >= 90.0, "{prior:?} {residual:?}");
            // Rows 5–9: the same bases fitted on 380–780 nm.
            let (fine, residual) = (&rows[6], &rows[9]);
            assert!(fine.basis.ends_with("fitted on 380–780 nm") && meets(fine) && meets(residual), "{fine:?} {residual:?}");
        }
    }

    /// A wider grid must contain the section's range (the curve errors are measured over
    /// it), be a valid grid, and be covered by every photographed lamp; a misspelt key is
    /// refused like any other.
    #[test]
    fn wider_grids_are_checked_where_written() {
        let yaml = |grids: &str| format!("version: 1\nspectra:\n  short: {{inline: {{points: [[390, 1], [730, 1]], outside: zero}}}}\n  D65: {{cie: D65}}\ncalibration_accuracy:\n  cameras: ../data/cameras\n  noise: [0]\n  bases: [{{fine: {{step_nm: 10}}}}]\n  lamp_sets: [[D65]]\n  evaluate: D65\n  photographed:\n    lamps: [short]\n    {grids}\n");
        let d = crate::stages::calibrate::tests::check_yaml(&yaml("wider_grids: [[400, 700, 10], [380, 780, 7], [380, 780, 10]]"));
        let at: Vec<(u64, &str)> = d.iter().map(|d| (d.line, d.message.as_str())).collect();
        assert_eq!(at.len(), 3, "{at:?}");
        assert!(at.iter().any(|a| a.0 == 13 && a.1.contains("wider_grids.0: 400–700 nm does not contain the section's wavelengths 400–720 nm")), "{at:?}");
        assert!(at.iter().any(|a| a.0 == 13 && a.1.contains("wider_grids.1")), "{at:?}");
        assert!(at.iter().any(|a| a.0 == 12 && a.1.contains("wider_grids.2: the lamp \"short\"")), "{at:?}");
        let d = crate::stages::calibrate::tests::check_yaml(&yaml("wider_grid: [[380, 780, 10]]"));
        assert!(d.len() == 1 && d[0].line == 13 && d[0].message.contains("wider_grid"), "{d:?}");
        assert!(crate::stages::calibrate::tests::check_yaml(&yaml("wider_grids: [[390, 730, 10]]")).is_empty());
    }

    #[test]
    fn a_lamp_that_does_not_cover_the_grid_and_other_mistakes_are_refused_where_written() {
        let yaml = "version: 1\nspectra:\n  narrow: {inline: {points: [[450, 1], [650, 1]], outside: zero}}\n  D65: {cie: D65}\ncalibration_accuracy:\n  cameras: ../data/cameras\n  noise: [0, -1]\n  bases: [{boxes: {n: 9}}, {gaussian: {n: 1000000000}}]\n  lamp_sets: [[narrow], []]\n  evaluate: D65\n";
        let d = crate::stages::calibrate::tests::check_yaml(yaml);
        let at: Vec<(u64, &str)> = d.iter().map(|d| (d.line, d.message.as_str())).collect();
        assert_eq!(at.iter().map(|a| a.0).collect::<Vec<_>>(), [7, 8, 9, 9], "{at:?}");
        assert!(at[0].1.contains("noise.1 = -1") && at[1].1.contains("needs n ≤ 33"), "{at:?}");
        assert!(at.iter().any(|a| a.1.contains("tabulated over 450–650 nm")) && at.iter().any(|a| a.1.contains("lamp_sets.1 is empty")), "{at:?}");
        // The photographed evaluations' exposures and response, where written.
        let yaml = "version: 1\nspectra:\n  D65: {cie: D65}\ncalibration_accuracy:\n  cameras: ../data/cameras\n  noise: [0]\n  bases: [{boxes: {n: 9}}]\n  lamp_sets: [[D65]]\n  evaluate: D65\n  photographed:\n    lamps: [D65]\n    bracket_ev: [0, -40]\n    response: {joint: {intervals: 1}}\n";
        let d = crate::stages::calibrate::tests::check_yaml(yaml);
        let at: Vec<(u64, &str)> = d.iter().map(|d| (d.line, d.message.as_str())).collect();
        assert!(at.len() == 2 && at[0].0 == 12 && at[0].1.contains("bracket_ev.1 = -40") && at[1].0 == 13 && at[1].1.contains("must be 2 … 16"), "{at:?}");
        let d = crate::stages::calibrate::tests::check_yaml(&yaml.replace("bracket_ev: [0, -40]", "bracket_ev: [0]").replace("{joint: {intervals: 1}}", "{bracket: {}}"));
        assert!(d.len() == 1 && d[0].line == 13 && d[0].message.contains("two exposures per lamp at least"), "{d:?}");
    }
}
