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
use crate::calibrate::accuracy::{default_smoothness, scaled_onto, scaled_rel_error};
use crate::calibrate::basis::BasisKind;
use crate::calibrate::cameras::LeftOut;
use crate::calibrate::calibration::{self, Calibration, Flag, PhotoInput, Settings};
use crate::calibrate::chart::NEUTRALS;
use crate::calibrate::misfit;
use crate::calibrate::model_selection::Selection;
use crate::calibrate::sensitivity_fit::Smoothness;
use crate::calibrate::sensitivity_fit::predict;
use crate::manifest::calibrate::{PhotoSource, solve_grid};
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
    /// Camera files left out of the prior, by name or as near-twins of the photographed
    /// camera (`settings.training` is what is left). Absent from the key when none was.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub prior_left_out: Vec<LeftOut>,
}

/// The stage.
pub struct Calibrate {
    /// Its parameters.
    pub params: CalibrateParams,
    /// Where each of `params.files` is on disk (resolved against the manifest's directory).
    pub on_disk: Vec<PathBuf>,
    /// Where each photograph's flat field is on disk, if it has one.
    pub flats_on_disk: Vec<Option<PathBuf>>,
}

/// What `fit.json` holds.
#[derive(Serialize)]
struct FitRecord<'a> {
    basis: &'a BasisKind,
    calibration: &'a Calibration,
    input_hashes: Vec<(String, String)>,
    reference_curve_rel_rmse: Option<[f64; 3]>,
    prior_left_out: &'a [LeftOut],
}

const CHANNELS: [&str; 3] = ["red", "green", "blue"];

impl Calibrate {
    /// The photographs, each with the name its outputs call it by (the path the manifest
    /// gives, or the `photograph` stage's file name) and where it is read: the given files,
    /// or the `photograph` input's records with their lamps.
    fn photos(&self, ctx: &StageContext) -> anyhow::Result<Vec<(String, PhotoInput)>> {
        if !self.params.files.is_empty() {
            let on_disk = self.on_disk.iter().zip(&self.flats_on_disk);
            return Ok(self.params.files.iter().zip(on_disk).map(|(f, (path, flat))| (f.path.display().to_string(), PhotoInput { path: path.clone(), flat_field: flat.clone(), ..f.clone() })).collect());
        }
        let input = ctx.input("photograph")?;
        let records: Vec<PhotoRecord> = input.read_json("photos.json")?;
        records
            .into_iter()
            .map(|r| {
                let lamp = self.params.lamps.iter().find(|(n, _)| *n == r.lamp).map(|(_, s)| s.clone());
                let lamp = lamp.with_context(|| format!("photograph {} was taken under lamp {:?}, which the calibration was not given", r.file, r.lamp))?;
                let photo = PhotoInput { path: input.file(&r.file)?.to_path_buf(), lamp, exposure: r.exposure, corners: r.corners, mosaic: None, flat_field: None };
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
        // 6: the 95 % band (curve plot, `fit.json`), the misfit test and its flag.
        // 7: `auto` has the prior plus a residual among its candidates and settles ties by
        // the one-standard-error rule (its table shows the errors and complexities).
        // 8: a prior's band counts the training spread past the components fitted.
        8
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(&self.params).expect("calibration parameters serialise")
    }

    fn files(&self) -> Vec<PathBuf> {
        self.on_disk.iter().chain(self.flats_on_disk.iter().flatten()).cloned().collect()
    }

    fn run(&self, ctx: &mut StageContext) -> anyhow::Result<()> {
        let (names, photos): (Vec<String>, Vec<PhotoInput>) = self.photos(ctx)?.into_iter().unzip();
        let mut cal = calibration::calibrate(&photos, &self.params.settings)?;
        // Outputs name a photograph as given: where it was read (the checkout, the cache)
        // would make them differ from place to place. `cal.photos` are those not dropped.
        let used: Vec<usize> = (0..photos.len()).filter(|k| !cal.dropped.iter().any(|d| d.index == *k)).collect();
        for (patches, &k) in cal.photos.iter_mut().zip(&used) {
            patches.file = names[k].clone();
        }
        for d in &mut cal.dropped {
            d.file = names[d.index].clone();
        }
        let grid = &self.params.settings.grid;
        let input_hashes = names
            .iter()
            .zip(&photos)
            .map(|(name, p)| Ok((name.clone(), blake3::hash(&crate::userfile::read(&p.path, crate::calibrate::photo::MAX_PHOTO_BYTES)?).to_hex().to_string())))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let reference = self.params.reference.as_ref().map(|r| std::array::from_fn(|c| scaled_rel_error(&cal.fit.channels[c].curve, &grid.sample(&r.channels[c]))));
        ctx.write_json("sensitivities.json", &cal.sensitivities)?;
        ctx.write_json("fit.json", &FitRecord { basis: &cal.basis, calibration: &cal, input_hashes, reference_curve_rel_rmse: reference, prior_left_out: &self.params.prior_left_out })?;
        let mut csv = String::from("wavelength_nm,r,g,b,r_sigma,g_sigma,b_sigma\n");
        for (i, l) in grid.wavelengths().iter().enumerate() {
            let ch = &cal.fit.channels;
            let _ = writeln!(csv, "{l},{},{},{},{},{},{}", ch[0].curve[i], ch[1].curve[i], ch[2].curve[i], ch[0].uncertainty[i], ch[1].uncertainty[i], ch[2].uncertainty[i]);
        }
        std::fs::write(ctx.out_dir().join("curves.csv"), csv).context("writing curves.csv")?;
        let report = ctx.report_dir()?;
        self.figures(&report, &cal, &used.iter().map(|&k| photos[k].clone()).collect::<Vec<_>>())?;
        std::fs::write(report.join("calibration.html"), html(&cal, reference, &self.params.prior_left_out)).context("writing report/calibration.html")?;
        if let Some(m) = &cal.misfit {
            ctx.set_meta("misfit_p_value", m.p_value);
            ctx.set_meta("outside_prior", m.outside);
        }
        if let Some(sentence) = outside_sentence(&cal) {
            tracing::warn!("calibrate: {sentence}");
        }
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
        // Each channel's 95 % band (its lower edge out, its upper edge back) under its curve.
        let mut curves: Vec<Series> = (0..3)
            .map(|c| {
                let band = &cal.fit.channels[c].band;
                let points = wl.iter().zip(&band.lower).chain(wl.iter().zip(&band.upper).rev()).map(|(&l, &v)| (l, v / peak)).collect();
                Series { name: format!("95 % band {}", CHANNELS[c]), colour: Colour::nth(c), mark: Mark::Band, points }
            })
            .collect();
        curves.extend((0..3).map(|c| Series { name: format!("fitted {}", CHANNELS[c]), colour: Colour::nth(c), mark: Mark::Line, points: wl.iter().zip(&cal.fit.channels[c].curve).map(|(&l, &v)| (l, v / peak)).collect() }));
        if let Some(r) = &self.params.reference {
            // The reference scaled per channel onto the fit, as the curve error is measured.
            for (c, name) in CHANNELS.iter().enumerate() {
                let t = scaled_onto(&grid.sample(&r.channels[c]), &cal.fit.channels[c].curve);
                curves.push(Series { name: format!("reference {name}"), colour: Colour::nth(c), mark: Mark::Dashed, points: wl.iter().zip(&t).map(|(&l, &v)| (l, v / peak)).collect() });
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
        let what = format!("The fitted camera sensitivities per channel with their 95 % bands (the posterior of the regularised fit), normalised to the largest{reference}");
        caption(report, "curves", &what)?;
        Plot { title: "Residual per patch (measured − predicted)".into(), x: patch, y: residual, series: residuals }.write_svg(&report.join("residuals.svg"))?;
        caption(report, "residuals", "Each patch's residual of the sensitivity fit (measured − predicted, all photographs), per channel, in % of the largest value")?;

        let first = &cal.photos[0];
        let mut response: Vec<Series> = (0..3)
            .map(|c| Series { name: format!("inverse response {}", CHANNELS[c]), colour: Colour::nth(c), mark: Mark::Line, points: (0..=100).map(|i| i as f64 / 100.0).map(|v| (v, cal.response[c].to_linear(v))).collect() })
            .collect();
        for (c, name) in CHANNELS.iter().enumerate() {
            let points = NEUTRALS.iter().filter(|&&p| first.flags[p][c] == Flag::Ok).map(|&p| (first.codes[p][c], first.linear[p].mean[c])).collect();
            response.push(Series { name: format!("greys {name}"), colour: Colour::nth(c), mark: Mark::Dots, points });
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

/// The HTML tables: fit statistics per channel, the flagged patches, the photographs
/// dropped, and the cameras left out of the prior.
fn html(cal: &Calibration, reference: Option<[f64; 3]>, prior_left_out: &[LeftOut]) -> String {
    let mut h = String::from("<table class=\"calibration\">\n<caption>Sensitivity fit per channel</caption>\n<tr><th>channel</th><th>τ</th><th>τ by CV</th><th>τ floor (noise)</th><th>CV RMS %</th><th>condition number</th><th>effective rank</th><th>residual RMS %</th><th>curve relRMSE vs reference %</th></tr>\n");
    for (c, ch) in cal.fit.channels.iter().enumerate() {
        let rms = (ch.residuals.iter().map(|r| r * r).sum::<f64>() / ch.residuals.len().max(1) as f64).sqrt();
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{:.1e}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.2}</td><td>{}</td></tr>",
            CHANNELS[c],
            ch.tau,
            ch.tau_cross_validated.map_or("–".into(), |v| format!("{v:.1e}")),
            ch.tau_floor.map_or("–".into(), |v| format!("{v:.1e}")),
            ch.cv_rms.map_or("–".into(), |v| format!("{:.2}", 100.0 * v)),
            ch.condition_number.map_or("singular".into(), |v| format!("{v:.3e}")),
            ch.effective_rank,
            100.0 * rms,
            reference.map_or("–".into(), |e| format!("{:.1}", 100.0 * e[c]))
        );
    }
    h.push_str("</table>\n");
    if let Some(m) = &cal.misfit {
        match outside_sentence(cal) {
            Some(sentence) => {
                let _ = writeln!(h, "<p class=\"calibration-flag\">⚠ {sentence}</p>");
            }
            None => {
                let (chi, dof, p, alpha) = (m.chi_square, m.dof, m.p_value, misfit::SIGNIFICANCE);
                let _ = writeln!(h, "<p>The residuals are what the patches' noise explains (χ² {chi:.1} on {dof:.1} degrees of freedom, p = {p:.3}; flagged below p = {alpha}).</p>");
            }
        }
    }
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
    if !cal.dropped.is_empty() {
        h.push_str("<table class=\"calibration-dropped\">\n<caption>Photographs dropped</caption>\n<tr><th>photo</th><th>why</th></tr>\n");
        for d in &cal.dropped {
            let why = match d.why {
                crate::calibrate::bracket::Unusable::TooDark => "too dark",
                crate::calibrate::bracket::Unusable::Clipped => "clipped",
            };
            let _ = writeln!(h, "<tr><td>{}</td><td>{why}: {}</td></tr>", d.file, d.detail);
        }
        h.push_str("</table>\n");
    }
    if !prior_left_out.is_empty() {
        h.push_str("<table class=\"calibration-prior\">\n<caption>Cameras left out of the prior</caption>\n<tr><th>file</th><th>why</th></tr>\n");
        for l in prior_left_out {
            let why = l.distance.map_or_else(|| "named in `exclude`".to_string(), |d| format!("{:.1} % from the photographed camera", 100.0 * d));
            let _ = writeln!(h, "<tr><td>{}</td><td>{why}</td></tr>", l.file);
        }
        h.push_str("</table>\n");
    }
    if let Some(sel) = &cal.selection {
        h.push_str(&selection_html(sel));
    }
    h
}

/// What the report and the log say when the residuals exceed what the noise explains
/// ([`misfit`]); `None` when they do not or the noise is unknown.
fn outside_sentence(cal: &Calibration) -> Option<String> {
    let m = cal.misfit.filter(|m| m.outside)?;
    let what = match cal.basis {
        BasisKind::Prior { .. } | BasisKind::PriorResidual { .. } => "the camera is outside the prior".to_string(),
        _ => format!("the camera is outside what the {} basis can represent", crate::calibrate::model_selection::label(&cal.basis, &Smoothness::None)),
    };
    // The greys' polynomial can be off by several per cent (issue 14), which the basis then
    // cannot absorb: the residuals exceed the noise whatever the basis.
    let greys = matches!(cal.response[0], crate::calibrate::response::ResponseCurve::Polynomial { .. });
    let response = if greys { "; or the response fitted to the six greys is wrong: try `response: {joint: {}}`, which fits it to every patch" } else { "" };
    Some(format!(
        "{what}: the fit's residuals exceed what the patches' noise explains (χ² {:.0} on {:.0} degrees of freedom, p = {:.1e} < {}); its curves follow the basis, not the camera: try `basis: auto` or a finer basis{response}",
        m.chi_square,
        m.dof,
        m.p_value,
        misfit::SIGNIFICANCE
    ))
}

/// `basis: auto`'s table: every candidate's held-out errors, the winner marked, and why.
fn selection_html(sel: &Selection) -> String {
    let percent = |v: Option<f64>| v.map_or("–".into(), |v| format!("{:.2}", 100.0 * v));
    let mut h = format!(
        "<table class=\"calibration-selection\">\n<caption>Basis chosen by the data: {}</caption>\n<tr><th>candidate</th><th>left-out patches %</th><th>left-out lamp %</th><th>score %</th><th>± standard error of the difference from the best %</th><th>effective parameters</th><th></th></tr>\n",
        sel.why
    );
    for (i, s) in sel.scores.iter().enumerate() {
        let note = if i == sel.chosen { "chosen".to_string() } else { s.failure.clone().unwrap_or_default() };
        let effective = s.effective_parameters.map_or("–".into(), |e| format!("{e:.1}"));
        let se = percent(s.standard_error.is_finite().then_some(s.standard_error));
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{se}</td><td>{effective}</td><td>{note}</td></tr>",
            s.label,
            percent(s.patches),
            percent(s.lamps),
            percent(s.score.is_finite().then_some(s.score))
        );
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
    let truth = s.truth(manifest.photograph.as_ref(), p.reads());
    let training = s.basis.training(p.reads(), truth.as_ref().map(|t| (t, &grid))).map_err(|(_, e)| anyhow::anyhow!("calibrate.basis: {e}"))?;
    for l in &training.left_out {
        match l.distance {
            Some(d) => tracing::info!("calibrate: {} left out of the prior: {:.1} % from the photographed camera", l.file, 100.0 * d),
            None => tracing::info!("calibrate: {} left out of the prior by `exclude`", l.file),
        }
    }
    let candidates = s.basis.candidates(training.cameras.len());
    // With `auto` the fit's basis is chosen among the candidates; the first stands here.
    let kind = s.basis.kind().unwrap_or_else(|| candidates[0].basis.clone());
    let response = s.response.mode();
    let smoothness = s.smoothness.clone().unwrap_or_else(|| default_smoothness(&kind));
    let settings = Settings {
        grid,
        basis: kind,
        smoothness,
        response,
        reflectances: s.chart.reflectances(p.reads()).map_err(anyhow::Error::msg)?,
        training: training.cameras,
        candidates,
        illumination: s.illumination,
    };
    let reference = match &s.reference_camera {
        Some(f) => Some(Sensitivities::read_csv(&p.resolve(&f.value)).map_err(located(f, "calibrate: reference_camera"))?),
        None => None,
    };
    let (mut on_disk, mut flats_on_disk) = (Vec::new(), Vec::new());
    let (files, lamps, deps) = match &s.photos {
        PhotoSource::Files(list) => {
            let mut files = Vec::new();
            for f in list {
                let lamp = p.spectrum(&f.lamp.value).map_err(located(&f.lamp, "calibrate: lamp"))?;
                on_disk.push(p.resolve(&f.file.value));
                flats_on_disk.push(f.flat_field.as_ref().map(|flat| p.resolve(&flat.value)));
                files.push(PhotoInput {
                    path: PathBuf::from(&f.file.value),
                    lamp,
                    exposure: f.exposure,
                    corners: f.corners.value,
                    mosaic: f.mosaic.as_ref().map(|m| m.pattern),
                    flat_field: f.flat_field.as_ref().map(|flat| PathBuf::from(&flat.value)),
                });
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
    p.add("calibrate", Box::new(Calibrate { params: CalibrateParams { files, lamps, settings, reference, prior_left_out: training.left_out }, on_disk, flats_on_disk }), deps);
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use std::collections::BTreeMap;

    use crate::calibrate::cameras::LeftOut;
    use crate::calibrate::response::ResponseCurve;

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

    /// The shipped calibration fits within the patches' noise; with the response fitted to
    /// the six greys instead (a polynomial off by several per cent) its residuals exceed the
    /// noise, and the flag in the report says which response to try.
    #[test]
    fn the_flag_names_the_greys_response_when_it_fires_with_one() {
        let shipped = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/calibration.yaml")).unwrap();
        let greys = shipped.replace("response: {joint: {}}", "response: {greys: {order: 5}}");
        assert_ne!(greys, shipped);
        for (yaml, flagged) in [(&shipped, false), (&greys, true)] {
            let (out, ctx) = photograph_and_calibrate(yaml);
            assert_eq!(ctx.meta()["outside_prior"], flagged, "{:?}", ctx.meta());
            let html = std::fs::read_to_string(out.path().join("report/calibration.html")).unwrap();
            assert_eq!(html.contains("calibration-flag"), flagged);
            assert_eq!(html.contains("try `response: {joint: {}}`"), flagged);
        }
    }

    /// `basis: auto` fits every candidate, records their held-out errors in `fit.json` and
    /// the table in the report, and fits the winner.
    #[test]
    fn basis_auto_chooses_among_the_candidates_and_says_why() {
        let yaml = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/calibration.yaml")).unwrap();
        let auto = yaml.replace("basis: {prior_residual: {components: 2, step_nm: 10,", "basis: {auto: {");
        assert_ne!(auto, yaml);
        let (out, _) = photograph_and_calibrate(&auto);
        let fit: serde_json::Value = serde_json::from_slice(&std::fs::read(out.path().join("fit.json")).unwrap()).unwrap();
        let selection = &fit["calibration"]["selection"];
        let scores = selection["scores"].as_array().unwrap();
        assert_eq!(scores.len(), 6, "{selection}");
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

    /// A near-twin of the photographed camera (its copy scaled by 1.02) in the prior's
    /// directory is left out by its sensitivities, not by its name: before, only `exclude`
    /// left anything out and the twin leaked the truth into the prior.
    #[test]
    fn a_near_twin_of_the_photographed_camera_is_left_out_of_the_prior() {
        let data = concat!(env!("CARGO_MANIFEST_DIR"), "/data/cameras");
        let dir = tempfile::tempdir().unwrap();
        for f in ["rawtoaces_canon_eos_5d_mark_ii.csv", "rawtoaces_nikon_d70.csv", "rawtoaces_sony_ilce_9.csv", "rawtoaces_fujifilm_x_t3.csv"] {
            std::fs::copy(format!("{data}/{f}"), dir.path().join(f)).unwrap();
        }
        let truth = std::fs::read_to_string(format!("{data}/rawtoaces_nikon_d5100.csv")).unwrap();
        let mut lines = truth.lines();
        let mut twin = format!("{}\n", lines.next().unwrap());
        for line in lines {
            let v: Vec<f64> = line.split(',').map(|x| x.trim().parse().unwrap()).collect();
            twin += &format!("{},{},{},{}\n", v[0], 1.02 * v[1], 1.02 * v[2], 1.02 * v[3]);
        }
        std::fs::write(dir.path().join("twin.csv"), twin).unwrap();
        let yaml = format!(
            "version: 1\nspectra:\n  A: {{cie: A}}\nphotograph:\n  camera: {data}/rawtoaces_nikon_d5100.csv\n  lamps: [A]\n  response: srgb\n\
             calibrate:\n  photos: photograph\n  response: {{given: srgb}}\n  basis: {{prior: {{components: 2, cameras: {}}}}}\n",
            dir.path().display()
        );
        assert!(check_yaml(&yaml).is_empty(), "{:#?}", check_yaml(&yaml));
        let builder = plan_yaml(&yaml).unwrap();
        let params = builder.nodes()[1].stage.params();
        let left_out: Vec<LeftOut> = serde_json::from_value(params["prior_left_out"].clone()).unwrap();
        assert_eq!(left_out.len(), 1, "{left_out:?}");
        assert!(left_out[0].file == "twin.csv" && left_out[0].distance.unwrap() < 1e-9, "{left_out:?}");
        assert_eq!(params["settings"]["training"].as_array().unwrap().len(), 4);
        // A stated distance of 0 keeps the twin: the distance is the rule, not the name.
        let builder = plan_yaml(&yaml.replace("components: 2,", "components: 2, exclude_within: 0,")).unwrap();
        assert_eq!(builder.nodes()[1].stage.params()["settings"]["training"].as_array().unwrap().len(), 5);
    }

    /// A mistyped `exclude` is refused at the name, with the file it is closest to.
    #[test]
    fn a_misspelled_exclude_is_refused_with_the_closest_file() {
        let yaml = "version: 1\nspectra:\n  A: {cie: A}\ncalibrate:\n  response: {given: srgb}\n  basis: {prior: {components: 2, cameras: ../data/cameras, exclude: [rawtoaces_nikon_d5010.csv]}}\n  photos: {files: [{file: calibration.yaml, lamp: A, corners: [[0, 0], [10, 0], [10, 10], [0, 10]]}]}\n";
        let d = check_yaml(yaml);
        assert_eq!(d.len(), 1, "{d:#?}");
        assert!(d[0].message.contains("did you mean \"rawtoaces_nikon_d5100.csv\"") && d[0].line == 6, "{d:#?}");
    }

    /// `prior_residual` is strict and checked where written: a step that does not fit the
    /// grid, and an unknown key.
    #[test]
    fn a_prior_residual_that_does_not_fit_is_refused_where_written() {
        let yaml = |basis: &str| format!("version: 1\nspectra:\n  A: {{cie: A}}\ncalibrate:\n  response: {{given: srgb}}\n  basis: {basis}\n  photos: {{files: [{{file: calibration.yaml, lamp: A, corners: [[0, 0], [10, 0], [10, 10], [0, 10]]}}]}}\n");
        assert!(check_yaml(&yaml("{prior_residual: {components: 2, step_nm: 20, cameras: ../data/cameras}}")).is_empty());
        let d = check_yaml(&yaml("{prior_residual: {components: 2, step_nm: 7, cameras: ../data/cameras}}"));
        assert!(d.len() == 1 && d[0].message.contains("`prior_residual: {step_nm: 7}` must be a multiple of the grid step"), "{d:#?}");
        let d = check_yaml(&yaml("{prior_residual: {components: 2, step: 10, cameras: ../data/cameras}}"));
        assert!(d.len() == 1 && d[0].line == 6 && d[0].message.contains("step"), "{d:#?}");
    }

    /// The user's own chart, `chart: {csv: FILE}`, photographed and calibrated with; a bad
    /// table is refused at FILE:LINE where the manifest names it.
    #[test]
    fn the_users_own_chart_is_read_from_a_csv_and_checked() {
        let ohta = concat!(env!("CARGO_MANIFEST_DIR"), "/data/colorchecker/colorchecker_classic_ohta_5nm.csv");
        let yaml = |csv: &str| {
            format!(
                "version: 1\nspectra:\n  A: {{cie: A}}\nphotograph:\n  camera: ../data/cameras/rawtoaces_nikon_d5100.csv\n  lamps: [A]\n  response: srgb\n  chart: {{csv: {ohta}}}\n\
                 calibrate:\n  photos: photograph\n  chart: {{csv: {csv}}}\n  response: {{given: srgb}}\n  basis: {{boxes: {{n: 9}}}}\n"
            )
        };
        assert!(check_yaml(&yaml(ohta)).is_empty(), "{:#?}", check_yaml(&yaml(ohta)));
        let builder = plan_yaml(&yaml(ohta)).unwrap();
        let (shot, cal) = (builder.nodes()[0].stage.params(), builder.nodes()[1].stage.params());
        let want = serde_json::to_value(crate::spectrum::ChartSet::Ohta.patches().iter().map(|p| p.reflectance.clone()).collect::<Vec<_>>()).unwrap();
        assert!(shot["reflectances"] == want && cal["settings"]["reflectances"] == want);
        let dir = tempfile::tempdir().unwrap();
        let header = std::fs::read_to_string(ohta).unwrap().lines().next().unwrap().to_string();
        let row = |nm: f64, v: f64| format!("{nm},{}\n", vec![v.to_string(); 24].join(","));
        for (name, body, want) in [
            ("one_row.csv", row(400.0, 0.5), "one_row.csv:2: 1 data row(s)"),
            ("negative.csv", row(400.0, 0.5) + &row(500.0, -0.1), "negative.csv:3: column `dark_skin`: reflectance -0.1 at 500 nm is negative"),
            ("unordered.csv", row(500.0, 0.5) + &row(400.0, 0.5), "unordered.csv:3:"),
        ] {
            let path = dir.path().join(name);
            std::fs::write(&path, format!("{header}\n{body}")).unwrap();
            let d = check_yaml(&yaml(&path.display().to_string()));
            assert!(d.len() == 1 && d[0].message.contains(want) && d[0].line == 11, "{name}: {d:#?}");
        }
    }

    /// A chart lit 10 % unevenly by the `photograph` stage, calibrated with
    /// `illumination: fitted_gradient`: `fit.json` records the planted gradient.
    #[test]
    fn an_unevenly_lit_chart_is_photographed_and_its_gradient_fitted() {
        let yaml = "version: 1\nspectra:\n  D65: {cie: D65}\nphotograph:\n  camera: ../data/cameras/rawtoaces_nikon_d5100.csv\n  lamps: [D65]\n  response: srgb\n  \
                    noise: {shot: 0.005, read: 0.001}\n  illumination_gradient: 0.1\ncalibrate:\n  photos: photograph\n  response: {given: srgb}\n  basis: {boxes: {n: 9}}\n  \
                    illumination: fitted_gradient\n";
        assert!(check_yaml(yaml).is_empty(), "{:#?}", check_yaml(yaml));
        let d = check_yaml(&yaml.replace("illumination_gradient: 0.1", "illumination_gradient: 1.5"));
        assert!(d.len() == 1 && d[0].message.contains("must be ≥ 0 and < 1"), "{d:#?}");
        let builder = plan_yaml(yaml).unwrap();
        let nodes = builder.nodes();
        let shot = tempfile::tempdir().unwrap();
        let mut ctx = StageContext::new(BTreeMap::new(), shot.path().to_path_buf(), crate::progress::Progress::hidden());
        nodes[0].stage.run(&mut ctx).unwrap();
        let files = std::fs::read_dir(shot.path()).unwrap().map(|e| e.unwrap()).map(|e| (e.file_name().into_string().unwrap(), e.path())).collect();
        let out = tempfile::tempdir().unwrap();
        let inputs = BTreeMap::from([("photograph".to_string(), Artifact { files, meta: Default::default() })]);
        let mut ctx = StageContext::new(inputs, out.path().to_path_buf(), crate::progress::Progress::hidden());
        nodes[1].stage.run(&mut ctx).unwrap();
        let fit: serde_json::Value = serde_json::from_slice(&std::fs::read(out.path().join("fit.json")).unwrap()).unwrap();
        let g = &fit["calibration"]["photos"][0]["illumination"];
        assert!((g["across"].as_f64().unwrap() + 0.1).abs() < 0.01 && g["down"].as_f64().unwrap().abs() < 0.01, "{g}");
    }

    /// `response: {joint: {}}` on 8-bit photographs through an S-curve under A and D65:
    /// `fit.json` records the spline and what the joint fit did, and the curve is the
    /// S-curve to 1.25 % over the patches' codes (the measurement of
    /// `calibrate::joint_response`).
    #[test]
    fn the_joint_response_is_fitted_and_recorded_end_to_end() {
        let yaml = "version: 1\nspectra:\n  A: {cie: A}\n  D65: {cie: D65}\nphotograph:\n  camera: ../data/cameras/rawtoaces_nikon_d5100.csv\n  lamps: [A, D65]\n  \
                    response: {s_curve: {gamma: 2.2, contrast: 0.4}}\n  format: png8\n  noise: {shot: 0.005, read: 0.0005}\n  seed: 5\ncalibrate:\n  photos: photograph\n  \
                    response: {joint: {}}\n  basis: {boxes: {n: 9}}\n";
        assert!(check_yaml(yaml).is_empty(), "{:#?}", check_yaml(yaml));
        let (out, _) = photograph_and_calibrate(yaml);
        let fit: serde_json::Value = serde_json::from_slice(&std::fs::read(out.path().join("fit.json")).unwrap()).unwrap();
        let report = &fit["calibration"]["joint_response"];
        assert_eq!(report["intervals"], 8, "{report}");
        let curve: ResponseCurve = serde_json::from_value(fit["calibration"]["response"][1].clone()).unwrap();
        assert!(matches!(curve, ResponseCurve::Spline { .. }), "{curve:?}");
        let lo = report["codes"][0].as_f64().unwrap().max(0.05);
        let error = curve.relative_difference_over(&ResponseCurve::SCurve { gamma: 2.2, contrast: 0.4 }, lo, 0.95);
        assert!(error < 0.0125, "joint curve off by {error} over codes {lo}–0.95");
    }

    /// The diagnostics of `yaml` loaded as a manifest in `experiments/`.
    pub(crate) fn check_yaml(yaml: &str) -> Vec<crate::manifest::Diagnostic> {
        let source = crate::manifest::Source { file: "e.yaml".into(), text: yaml.into() };
        crate::manifest::from_source(source, std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments")).err().map_or_else(Vec::new, |d| d.0)
    }

    /// A raw file is linear and carries its CFA pattern, so a fitted response or a declared
    /// mosaic is refused where written (the file's own existence is checked as for any photo).
    #[test]
    fn a_raw_file_needs_a_linear_response_and_no_mosaic() {
        let yaml = "version: 1\nspectra:\n  A: {cie: A}\ncalibrate:\n  chart: ohta\n  response: {greys: {order: 5}}\n  basis: {boxes: {n: 9}}\n  photos: {files: [{file: chart.DNG, lamp: A, corners: [[0, 0], [10, 0], [10, 10], [0, 10]], mosaic: {pattern: RGGB}}]}\n";
        let d = check_yaml(yaml);
        let raw: Vec<(u64, &str)> = d.iter().filter(|d| d.message.contains("camera raw file")).map(|d| (d.line, d.message.as_str())).collect();
        assert!(raw.len() == 2 && raw[0].0 == 6 && raw[0].1.contains("response: {given: linear}") && raw[1].0 == 8 && raw[1].1.contains("remove `mosaic:`"), "{d:#?}");
        let fixed = yaml.replace("{greys: {order: 5}}", "{given: linear}").replace(", mosaic: {pattern: RGGB}", "");
        assert!(check_yaml(&fixed).iter().all(|d| !d.message.contains("camera raw file")), "{:#?}", check_yaml(&fixed));
    }

    /// A flat field goes with `illumination: flat_field`, and that needs one for every file
    /// and cannot take the `photograph` stage's photos, which have none.
    #[test]
    fn flat_fields_and_their_illumination_go_together() {
        let base = "version: 1\nspectra:\n  A: {cie: A}\ncalibrate:\n  response: {given: srgb}\n  basis: {boxes: {n: 9}}\n";
        let files = "  photos: {files: [{file: calibration.yaml, lamp: A, corners: [[0, 0], [10, 0], [10, 10], [0, 10]], flat_field: cornell_box.yaml}, {file: calibration.yaml, lamp: A, corners: [[0, 0], [10, 0], [10, 10], [0, 10]]}]}\n";
        let messages = |yaml: String| check_yaml(&yaml).into_iter().map(|d| (d.line, d.message)).collect::<Vec<_>>();
        let d = messages(format!("{base}{files}"));
        assert!(d.len() == 1 && d[0].0 == 7 && d[0].1.contains("files.0.flat_field: a flat field is used with `illumination: flat_field`"), "{d:#?}");
        let d = messages(format!("{base}  illumination: flat_field\n{files}"));
        assert!(d.len() == 1 && d[0].0 == 8 && d[0].1.contains("files.1: `illumination: flat_field` needs `flat_field: FILE`"), "{d:#?}");
        let shipped = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/calibration.yaml")).unwrap();
        let d = messages(shipped.replace("calibrate:\n", "calibrate:\n  illumination: flat_field\n"));
        assert!(d.len() == 1 && d[0].1.contains("the `photograph` stage does not shoot grey cards"), "{d:#?}");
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
        let joint = |r: &str| check_yaml(&format!("{}{}", base.replace("{given: srgb}", r), photo("calibration.yaml", "A")));
        assert!(joint("{joint: {intervals: 8}}").is_empty() && joint("{joint: {}}").is_empty(), "{:#?}", joint("{joint: {}}"));
        let d = joint("{joint: {intervals: 40}}");
        assert!(d.len() == 1 && d[0].line == 6 && d[0].message.contains("`joint: {intervals: 40}` must be 2 … 16"), "{d:#?}");
        let d = joint("{joint: {order: 5}}");
        assert!(d.len() == 1 && d[0].line == 6 && d[0].message.contains("order"), "{d:#?}");
        let d = check_yaml(&(base.replace("basis: {boxes: {n: 9}}", "basis: {prior: {components: 2, cameras: ../data/cameras, exclude: [nikon.csv]}}\n  wavelengths: [400, 720, 0.001]") + &photo("calibration.yaml", "A")));
        let messages: Vec<&str> = d.iter().map(|d| d.message.as_str()).collect();
        assert!(messages.len() == 2 && messages[0].contains("`exclude` names \"nikon.csv\"") && messages[1].contains("more than 10000 samples"), "{messages:?}");
    }
}
