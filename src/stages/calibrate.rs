//! The `calibrate` stage: the camera from chart photographs. Outputs `sensitivities.json`
//! (a [`Sensitivities`], what `camera: {from: calibrate}` reads), `curves.csv`, `fit.json`
//! (basis, coefficients, response curve, statistics, per-patch values and flags, the input
//! files' BLAKE3 hashes) and report material under `report/`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use serde::{Deserialize, Serialize};

use super::photograph::PhotoRecord;
use super::{Planner, located};
use crate::calibrate::accuracy::{default_smoothness, scaled_rel_error};
use crate::calibrate::basis::BasisKind;
use crate::calibrate::calibration::{self, Calibration, Flag, PhotoInput, ResponseMode, Settings};
use crate::calibrate::chart::NEUTRALS;
use crate::calibrate::model_selection::Selection;
use crate::calibrate::sensitivity_fit::predict;
use crate::manifest::calibrate::{PhotoSource, ResponseModeSpec, solve_grid};
use crate::plot::{Axis, Colour, Mark, Plot, Series};
use crate::spectrum::{Sensitivities, Spectrum};
use crate::stage::{Stage, StageContext};

/// Everything the calibration depends on, resolved at plan time.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CalibrateParams {
    /// Photographs on disk, each `path` as the manifest writes it (relative to the
    /// manifest's directory), so the key is the same wherever the checkout is; their content
    /// enters the key as the stage's [files](Stage::files). Empty when they come from the
    /// `photograph` stage.
    pub files: Vec<PhotoInput>,
    /// Lamps by name, for photographs from the `photograph` stage.
    pub lamps: Vec<(String, Spectrum)>,
    /// The calibration settings.
    pub settings: Settings,
    /// A camera to compare against in the report (never used by the fit).
    pub reference: Option<Sensitivities>,
}

/// The stage.
pub struct Calibrate {
    /// Its parameters.
    pub params: CalibrateParams,
    /// Where each of `params.files` is on disk (resolved against the manifest's directory).
    pub on_disk: Vec<PathBuf>,
}

/// What `fit.json` holds.
#[derive(Serialize)]
struct FitRecord<'a> {
    basis: &'a BasisKind,
    calibration: &'a Calibration,
    input_hashes: Vec<(String, String)>,
    reference_curve_rel_rmse: Option<[f64; 3]>,
}

const CHANNELS: [&str; 3] = ["red", "green", "blue"];

impl Calibrate {
    /// The photographs, each with the name its outputs call it by (the path the manifest
    /// gives, or the `photograph` stage's file name) and where it is read: the given files,
    /// or the `photograph` input's records with their lamps.
    fn photos(&self, ctx: &StageContext) -> anyhow::Result<Vec<(String, PhotoInput)>> {
        if !self.params.files.is_empty() {
            return Ok(self.params.files.iter().zip(&self.on_disk).map(|(f, path)| (f.path.display().to_string(), PhotoInput { path: path.clone(), ..f.clone() })).collect());
        }
        let input = ctx.input("photograph")?;
        let records: Vec<PhotoRecord> = input.read_json("photos.json")?;
        records
            .into_iter()
            .map(|r| {
                let lamp = self.params.lamps.iter().find(|(n, _)| *n == r.lamp).map(|(_, s)| s.clone());
                let lamp = lamp.with_context(|| format!("photograph {} was taken under lamp {:?}, which the calibration was not given", r.file, r.lamp))?;
                let photo = PhotoInput { path: input.file(&r.file)?.to_path_buf(), lamp, exposure: r.exposure, corners: r.corners };
                Ok((r.file, photo))
            })
            .collect()
    }
}

impl Stage for Calibrate {
    fn kind(&self) -> &'static str {
        "calibrate"
    }

    fn version(&self) -> u32 {
        // 2: figures drawn by `crate::plot` (other SVGs; the same numbers).
        // 3: `fit.json` names photographs as given, not by where they were read.
        // 4: the patch plot names its points by lamp and marks each photo by its own shape;
        // no table of headers only when no patch value was left out.
        // 5: `basis: auto` and its table of candidates.
        5
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).expect("calibration parameters serialise")
    }

    fn files(&self) -> Vec<PathBuf> {
        self.on_disk.clone()
    }

    fn run(&self, ctx: &mut StageContext) -> anyhow::Result<()> {
        let (names, photos): (Vec<String>, Vec<PhotoInput>) = self.photos(ctx)?.into_iter().unzip();
        let mut cal = calibration::calibrate(&photos, &self.params.settings)?;
        // Outputs name a photograph as given: where it was read (the checkout, the cache)
        // would make them differ from place to place.
        for (patches, name) in cal.photos.iter_mut().zip(&names) {
            patches.file = name.clone();
        }
        let grid = &self.params.settings.grid;
        let input_hashes = names
            .iter()
            .zip(&photos)
            .map(|(name, p)| Ok((name.clone(), blake3::hash(&crate::userfile::read(&p.path, crate::calibrate::photo::MAX_PHOTO_BYTES)?).to_hex().to_string())))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let reference = self.params.reference.as_ref().map(|r| std::array::from_fn(|c| scaled_rel_error(&cal.fit.channels[c].curve, &grid.sample(&r.channels[c]))));
        ctx.write_json("sensitivities.json", &cal.sensitivities)?;
        ctx.write_json("fit.json", &FitRecord { basis: &cal.basis, calibration: &cal, input_hashes, reference_curve_rel_rmse: reference })?;
        let mut csv = String::from("wavelength_nm,r,g,b,r_sigma,g_sigma,b_sigma\n");
        for (i, l) in grid.wavelengths().iter().enumerate() {
            let ch = &cal.fit.channels;
            let _ = writeln!(csv, "{l},{},{},{},{},{},{}", ch[0].curve[i], ch[1].curve[i], ch[2].curve[i], ch[0].uncertainty[i], ch[1].uncertainty[i], ch[2].uncertainty[i]);
        }
        std::fs::write(ctx.out_dir().join("curves.csv"), csv).context("writing curves.csv")?;
        let report = ctx.report_dir()?;
        self.figures(&report, &cal, &photos)?;
        std::fs::write(report.join("calibration.html"), html(&cal, reference)).context("writing report/calibration.html")?;
        for (c, name) in CHANNELS.iter().enumerate() {
            ctx.set_meta(&format!("effective_rank_{name}"), cal.fit.channels[c].effective_rank);
            if let Some(e) = reference {
                ctx.set_meta(&format!("curve_rel_rmse_{name}"), e[c]);
            }
        }
        Ok(())
    }
}

impl Calibrate {
    /// The four figures: curves, measured vs predicted, residuals, response with greys.
    fn figures(&self, report: &std::path::Path, cal: &Calibration, photos: &[PhotoInput]) -> anyhow::Result<()> {
        let grid = &self.params.settings.grid;
        let wl = grid.wavelengths();
        let peak = cal.fit.channels.iter().flat_map(|c| c.curve.iter()).copied().fold(f64::MIN_POSITIVE, f64::max);
        let mut curves: Vec<Series> = (0..3)
            .map(|c| Series { name: format!("fitted {}", CHANNELS[c]), colour: Colour::nth(c), mark: Mark::Line, points: wl.iter().zip(&cal.fit.channels[c].curve).map(|(&l, &v)| (l, v / peak)).collect() })
            .collect();
        if let Some(r) = &self.params.reference {
            // The reference scaled per channel onto the fit, as the curve error is measured.
            for c in 0..3 {
                let t = grid.sample(&r.channels[c]);
                let f = &cal.fit.channels[c].curve;
                let k = f.iter().zip(&t).map(|(a, b)| a * b).sum::<f64>() / t.iter().map(|b| b * b).sum::<f64>().max(f64::MIN_POSITIVE);
                curves.push(Series { name: format!("reference {}", CHANNELS[c]), colour: Colour::nth(c), mark: Mark::Dashed, points: wl.iter().zip(&t).map(|(&l, &v)| (l, k * v / peak)).collect() });
            }
        }
        Plot { title: "Recovered spectral sensitivities".into(), x: Axis::linear("wavelength", Some("nm")), y: Axis::linear("relative sensitivity", None), series: curves }.write_svg(&report.join("curves.svg"))?;

        let refl: Vec<Vec<f64>> = self.params.settings.reflectances.iter().map(|r| grid.sample(r)).collect();
        let mut scatter = Vec::new();
        for (o, (photo, p)) in cal.photos.iter().zip(photos).enumerate() {
            let predicted = predict(grid, &std::array::from_fn(|c| cal.fit.channels[c].curve.clone()), &grid.sample(&p.lamp), &refl);
            for c in 0..3 {
                let points = (0..photo.linear.len()).filter(|&k| photo.flags[k][c] == Flag::Ok).map(|k| (photo.linear[k].mean[c], p.exposure * predicted[k][c])).collect();
                // Colour by channel, shape by photograph, named by lamp: two photos' points
                // of one channel differ without colour.
                let name = format!("{} {}", lamp_label(&photo.file, &self.params.lamps), CHANNELS[c]);
                scatter.push(Series { name, colour: Colour::nth(c), mark: Mark::POINTS[o % Mark::POINTS.len()], points });
            }
        }
        let (measured, predicted) = (Axis::linear("measured linear signal", Some("1 = clipping")), Axis::linear("predicted linear signal", Some("1 = clipping")));
        Plot { title: "Measured vs predicted patch values (used patches)".into(), x: measured, y: predicted, series: scatter }.write_svg(&report.join("patches.svg"))?;
        caption(report, "patches", "Each chart patch's measured linear signal against the fitted camera's prediction, per channel (colour) and photograph (shape); on the diagonal when the fit is exact")?;

        let residuals: Vec<Series> = (0..3)
            .map(|c| {
                let ch = &cal.fit.channels[c];
                let points = ch.rows.iter().zip(&ch.residuals).map(|(&(o, p), &r)| ((p + 1) as f64 + 0.2 * (c as f64 - 1.0) + 0.05 * o as f64, 100.0 * r)).collect();
                Series { name: CHANNELS[c].to_string(), colour: Colour::nth(c), mark: Mark::Dots, points }
            })
            .collect();
        let (patch, residual) = (Axis::linear("patch (1 = dark skin … 24 = black)", None), Axis::linear("residual", Some("% of the largest value")));
        let reference = if self.params.reference.is_some() { ", dashed: the reference camera's, scaled per channel onto the fit" } else { "" };
        caption(report, "curves", &format!("The fitted camera sensitivities per channel, normalised to the largest{reference}"))?;
        Plot { title: "Residual per patch (measured − predicted)".into(), x: patch, y: residual, series: residuals }.write_svg(&report.join("residuals.svg"))?;
        caption(report, "residuals", "Each patch's residual of the sensitivity fit (measured − predicted, all photographs), per channel, in % of the largest value")?;

        let first = &cal.photos[0];
        let mut response: Vec<Series> = (0..3)
            .map(|c| Series { name: format!("inverse response {}", CHANNELS[c]), colour: Colour::nth(c), mark: Mark::Line, points: (0..=100).map(|i| i as f64 / 100.0).map(|v| (v, cal.response[c].to_linear(v))).collect() })
            .collect();
        for c in 0..3 {
            let points = NEUTRALS.iter().filter(|&&p| first.flags[p][c] == Flag::Ok).map(|&p| (first.codes[p][c], first.linear[p].mean[c])).collect();
            response.push(Series { name: format!("greys {}", CHANNELS[c]), colour: Colour::nth(c), mark: Mark::Dots, points });
        }
        let (code, linear) = (Axis::linear("code value", None), Axis::linear("linear signal", Some("1 = clipping")));
        Plot { title: "Response curve (code → linear) with the grey patches".into(), x: code, y: linear, series: response }.write_svg(&report.join("response.svg"))?;
        let first_lamp = lamp_label(&first.file, &self.params.lamps);
        caption(report, "response", &format!("The fitted inverse response per channel (code value → linear signal), and the grey patches of the first photograph ({first_lamp})"))
    }
}

/// Writes `report/NAME.caption`: what figure `NAME` shows, for the report.
fn caption(report: &Path, name: &str, text: &str) -> anyhow::Result<()> {
    std::fs::write(report.join(format!("{name}.caption")), text).with_context(|| format!("writing report/{name}.caption"))
}

/// The HTML tables: fit statistics per channel, and the flagged patches.
fn html(cal: &Calibration, reference: Option<[f64; 3]>) -> String {
    let mut h = String::from("<table class=\"calibration\">\n<caption>Sensitivity fit per channel</caption>\n<tr><th>channel</th><th>τ</th><th>CV RMS %</th><th>condition number</th><th>effective rank</th><th>residual RMS %</th><th>curve relRMSE vs reference %</th></tr>\n");
    for (c, ch) in cal.fit.channels.iter().enumerate() {
        let rms = (ch.residuals.iter().map(|r| r * r).sum::<f64>() / ch.residuals.len().max(1) as f64).sqrt();
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{:.1e}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.2}</td><td>{}</td></tr>",
            CHANNELS[c],
            ch.tau,
            ch.cv_rms.map_or("–".into(), |v| format!("{:.2}", 100.0 * v)),
            ch.condition_number.map_or("singular".into(), |v| format!("{v:.3e}")),
            ch.effective_rank,
            100.0 * rms,
            reference.map_or("–".into(), |e| format!("{:.1}", 100.0 * e[c]))
        );
    }
    h.push_str("</table>\n");
    let left_out: Vec<String> = cal
        .photos
        .iter()
        .flat_map(|photo| {
            photo
                .flags
                .iter()
                .enumerate()
                .flat_map(move |(p, flags)| flags.iter().enumerate().filter(|(_, f)| **f != Flag::Ok).map(move |(c, f)| (photo, p, c, *f)))
        })
        .map(|(photo, p, c, f)| format!("<tr><td>{}</td><td>{}</td><td>{}</td><td>{f:?}</td></tr>\n", photo.file, p + 1, CHANNELS[c]))
        .collect();
    // A table of headers only says nothing; a sentence says every patch value was used.
    if left_out.is_empty() {
        h.push_str("<p>Every patch value of every photograph was used in the fit (none clipped or near black).</p>\n");
    } else {
        h.push_str("<table class=\"calibration-flags\">\n<caption>Patch values left out of the fit</caption>\n<tr><th>photo</th><th>patch</th><th>channel</th><th>why</th></tr>\n");
        h.extend(left_out);
        h.push_str("</table>\n");
    }
    if let Some(sel) = &cal.selection {
        h.push_str(&selection_html(sel));
    }
    h
}

/// `basis: auto`'s table: every candidate's held-out errors, the winner marked, and why.
fn selection_html(sel: &Selection) -> String {
    let percent = |v: Option<f64>| v.map_or("–".into(), |v| format!("{:.2}", 100.0 * v));
    let mut h = format!(
        "<table class=\"calibration-selection\">\n<caption>Basis chosen by the data: {}</caption>\n<tr><th>candidate</th><th>left-out patches %</th><th>left-out lamp %</th><th>score %</th><th></th></tr>\n",
        sel.why
    );
    for (i, s) in sel.scores.iter().enumerate() {
        let note = if i == sel.chosen { "chosen".to_string() } else { s.failure.clone().unwrap_or_default() };
        let _ = writeln!(h, "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{note}</td></tr>", s.label, percent(s.patches), percent(s.lamps), percent(s.score.is_finite().then_some(s.score)));
    }
    h.push_str("</table>\n");
    h
}

/// How the patch plot names photograph `file`: by its lamp when the `photograph` stage took
/// it (its files are `photo_LAMP_±Nev.EXT`, `lamps` the lamps it was given), else by its
/// file name.
fn lamp_label(file: &str, lamps: &[(String, Spectrum)]) -> String {
    let stem = Path::new(file).file_stem().map_or_else(|| file.into(), |s| s.to_string_lossy());
    let lamp = lamps.iter().map(|(n, _)| n.as_str()).filter_map(|n| Some((n, stem.strip_prefix(&format!("photo_{n}_"))?))).max_by_key(|(n, _)| n.len());
    lamp.map_or_else(|| file.to_string(), |(n, ev)| format!("lamp {n}, {}", ev.replace("ev", " EV")))
}

/// Plans the stage if the manifest has a `calibrate:` section; with `photos: photograph` it
/// depends on the `photograph` stage, whose lamps it takes by name. The section's checks
/// (`manifest::calibrate`) ensured the grid, basis, response and files are usable.
pub fn plan(p: &mut Planner) -> anyhow::Result<()> {
    let manifest = p.manifest;
    let Some(s) = &manifest.calibrate else { return Ok(()) };
    let grid = solve_grid(s.wavelengths.as_ref()).map_err(anyhow::Error::msg)?;
    let training = s.basis.training(p.reads()).map_err(anyhow::Error::msg)?;
    let candidates = s.basis.candidates(training.len());
    // With `auto` the fit's basis is chosen among the candidates; the first stands here.
    let kind = s.basis.kind().unwrap_or_else(|| candidates[0].basis.clone());
    let response = match &s.response {
        ResponseModeSpec::Given(r) => ResponseMode::Given(r.curve()),
        ResponseModeSpec::Greys { order, per_channel } => ResponseMode::Greys { order: *order, per_channel: *per_channel },
        ResponseModeSpec::Bracket { smoothness } => ResponseMode::Bracket { smoothness: *smoothness },
    };
    let smoothness = s.smoothness.clone().unwrap_or_else(|| default_smoothness(&kind));
    let reflectances = s.chart.patches().iter().map(|p| p.reflectance.clone()).collect();
    let settings = Settings { grid, basis: kind, smoothness, response, reflectances, training, candidates };
    let reference = match &s.reference_camera {
        Some(f) => Some(Sensitivities::read_csv(&p.resolve(&f.value)).map_err(located(f, "calibrate: reference_camera"))?),
        None => None,
    };
    let mut on_disk = Vec::new();
    let (files, lamps, deps) = match &s.photos {
        PhotoSource::Files(list) => {
            let mut files = Vec::new();
            for f in list {
                let lamp = p.spectrum(&f.lamp.value).map_err(located(&f.lamp, "calibrate: lamp"))?;
                on_disk.push(p.resolve(&f.file.value));
                files.push(PhotoInput { path: PathBuf::from(&f.file.value), lamp, exposure: f.exposure, corners: f.corners.value });
            }
            (files, Vec::new(), Vec::new())
        }
        PhotoSource::Photograph => {
            let node = *p.planned.get("photograph").context("`photos: photograph` needs a `photograph:` section in the same manifest")?;
            let section = manifest.photograph.as_ref().expect("planned photograph has a section");
            let mut lamps = Vec::new();
            for n in &section.lamps {
                lamps.push((n.value.clone(), p.spectrum(&n.value).map_err(located(n, "calibrate: lamp"))?));
            }
            (Vec::new(), lamps, vec![("photograph", node)])
        }
    };
    p.add("calibrate", Box::new(Calibrate { params: CalibrateParams { files, lamps, settings, reference }, on_disk }), deps);
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use std::collections::BTreeMap;

    use crate::stage::{Artifact, StageContext};

    /// Plans `yaml` as if it were a manifest in `experiments/`.
    pub(crate) fn plan_yaml(yaml: &str) -> anyhow::Result<crate::dag::PlanBuilder> {
        let manifest: crate::manifest::Manifest = serde_saphyr::from_str(yaml).map_err(|e| anyhow::anyhow!("{e}"))?;
        let mut builder = crate::dag::PlanBuilder::default();
        crate::stages::plan(&manifest, &mut crate::manifest::Reads::new(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments")), "cal", &mut builder)?;
        Ok(builder)
    }

    /// The experiment's two stages run in order, the second seeing only the first's files.
    #[test]
    fn the_calibration_experiment_photographs_and_calibrates() {
        let yaml = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/calibration.yaml")).unwrap();
        let (out, ctx) = photograph_and_calibrate(&yaml);
        for c in ["red", "green", "blue"] {
            let e = ctx.meta()[&format!("curve_rel_rmse_{c}")].as_f64().unwrap();
            assert!(e < 0.15, "{c}: curve relRMSE {e}");
        }
        let csv = std::fs::read_to_string(out.path().join("curves.csv")).unwrap();
        assert_eq!(csv.lines().count(), 1 + 33);
        let fit: serde_json::Value = serde_json::from_slice(&std::fs::read(out.path().join("fit.json")).unwrap()).unwrap();
        assert_eq!(fit["input_hashes"].as_array().unwrap().len(), 2);
        // Photographs are named as the photograph stage names them, not by where they were read.
        assert_eq!((&fit["calibration"]["photos"][0]["file"], &fit["input_hashes"][0][0]), (&"photo_A_+0ev.png".into(), &"photo_A_+0ev.png".into()), "{}", fit["input_hashes"]);
        for f in ["curves.svg", "patches.svg", "residuals.svg", "response.svg", "calibration.html"] {
            assert!(out.path().join("report").join(f).is_file(), "{f}");
        }
    }

    /// `basis: auto` fits every candidate, records their held-out errors in `fit.json` and
    /// the table in the report, and fits the winner.
    #[test]
    fn basis_auto_chooses_among_the_candidates_and_says_why() {
        let yaml = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/calibration.yaml")).unwrap();
        let auto = yaml.replace("basis: {prior: {components: 2,", "basis: {auto: {");
        assert_ne!(auto, yaml);
        let (out, _) = photograph_and_calibrate(&auto);
        let fit: serde_json::Value = serde_json::from_slice(&std::fs::read(out.path().join("fit.json")).unwrap()).unwrap();
        let selection = &fit["calibration"]["selection"];
        let scores = selection["scores"].as_array().unwrap();
        assert_eq!(scores.len(), 5, "{selection}");
        assert!(scores.iter().all(|s| s["lamps"].as_f64().is_some_and(|l| l > 0.0)), "{selection}");
        let chosen = &scores[selection["chosen"].as_u64().unwrap() as usize];
        assert_eq!(fit["basis"], chosen["candidate"]["basis"]);
        let html = std::fs::read_to_string(out.path().join("report/calibration.html")).unwrap();
        assert!(html.contains("Basis chosen by the data") && html.contains("chosen"), "{html}");
    }

    /// Plans `yaml`, runs its `photograph` and `calibrate` stages, and returns the
    /// calibration's output directory and context.
    fn photograph_and_calibrate(yaml: &str) -> (tempfile::TempDir, StageContext) {
        let builder = plan_yaml(yaml).unwrap();
        let nodes = builder.nodes();
        let kinds: Vec<&str> = nodes.iter().map(|n| n.stage.kind()).collect();
        assert_eq!(kinds, ["photograph", "calibrate"]);
        assert_eq!(nodes[1].deps, [("photograph".to_string(), crate::dag::NodeId(0))]);
        let shot = tempfile::tempdir().unwrap();
        let mut ctx = StageContext::new(BTreeMap::new(), shot.path().to_path_buf(), crate::progress::Progress::hidden());
        nodes[0].stage.run(&mut ctx).unwrap();
        let files: BTreeMap<String, std::path::PathBuf> = std::fs::read_dir(shot.path()).unwrap().map(|e| e.unwrap()).map(|e| (e.file_name().into_string().unwrap(), e.path())).collect();
        assert!(files.contains_key("photo_A_+0ev.png") && files.contains_key("photo_D65_+0ev.png") && files.contains_key("photos.json"), "{files:?}");
        let out = tempfile::tempdir().unwrap();
        let inputs = BTreeMap::from([("photograph".to_string(), Artifact { files, meta: Default::default() })]);
        let mut ctx = StageContext::new(inputs, out.path().to_path_buf(), crate::progress::Progress::hidden());
        nodes[1].stage.run(&mut ctx).unwrap();
        let cam: crate::spectrum::Sensitivities = serde_json::from_slice(&std::fs::read(out.path().join("sensitivities.json")).unwrap()).unwrap();
        assert_eq!(cam.channels[1].range(), (400.0, 720.0));
        (out, ctx)
    }

    /// The diagnostics of `yaml` loaded as a manifest in `experiments/`.
    pub(crate) fn check_yaml(yaml: &str) -> Vec<crate::manifest::Diagnostic> {
        let source = crate::manifest::Source { file: "e.yaml".into(), text: yaml.into() };
        crate::manifest::from_source(source, std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments")).err().map_or_else(Vec::new, |d| d.0)
    }

    /// What the planner once refused, the checks refuse where it is written, all at once.
    #[test]
    fn calibration_mistakes_are_refused_by_the_checks_where_written() {
        let base = "version: 1\nspectra:\n  A: {cie: A}\ncalibrate:\n  chart: ohta\n  response: {given: srgb}\n  basis: {boxes: {n: 9}}\n";
        let d = check_yaml(&format!("{base}  photos: photograph\n"));
        assert!(d.len() == 1 && d[0].message.contains("needs a `photograph:` section") && d[0].line == 8, "{d:#?}");
        let photo = |file: &str, lamp: &str| format!("  photos: {{files: [{{file: {file}, lamp: {lamp}, corners: [[0, 0], [10, 0], [10, 10], [0, 10]]}}]}}\n");
        let d = check_yaml(&format!("{base}{}", photo("missing.png", "B")));
        let messages: Vec<&str> = d.iter().map(|d| d.message.as_str()).collect();
        assert_eq!(d.len(), 2, "{d:#?}");
        assert!(messages[0].contains("missing.png: No such file") && messages[1].starts_with("unknown spectrum `B`"), "{messages:?}");
        let bad = base.replace("{given: srgb}", "{greys: {order: 9}}").replace("{boxes: {n: 9}}", "{boxes: {n: 90}}");
        let d = check_yaml(&format!("{bad}{}", photo("calibration.yaml", "A")));
        let at: Vec<(u64, &str)> = d.iter().map(|d| (d.line, d.message.as_str())).collect();
        assert!(at.len() == 2 && at[0].0 == 6 && at[0].1.contains("must be 1 … 5") && at[1].0 == 7 && at[1].1.contains("boxes: {n: 90}"), "{at:?}");
        let d = check_yaml(&(base.replace("basis: {boxes: {n: 9}}", "basis: {prior: {components: 2, cameras: ../data/cameras, exclude: [nikon.csv]}}\n  wavelengths: [400, 720, 0.001]") + &photo("calibration.yaml", "A")));
        let messages: Vec<&str> = d.iter().map(|d| d.message.as_str()).collect();
        assert!(messages.len() == 2 && messages[0].contains("`exclude` names \"nikon.csv\"") && messages[1].contains("more than 10000 samples"), "{messages:?}");
    }
}
