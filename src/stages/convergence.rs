//! The `convergence` stage: for one scene, each configuration (the baseline, and the
//! baseline with one factor changed) rendered progressively to `max_spp`, with a snapshot
//! at 1, 2, 4, … samples per pixel (the sample indices continuing, so a Sobol snapshot is
//! a Sobol prefix) and its cumulative wall time; the relative MSE of each snapshot's camera
//! RGB against a converged reference (`crate::compare::pixelwise::rel_mse`, the study's
//! metric), the reference's own noise subtracted.
//!
//! The reference is its own `render` stage (the `reference` role), at ≥ 16 × the samples,
//! hero wavelengths or many bins and a deep path, under another seed, so that it is
//! independent of the studied renders and changing the configurations does not re-render
//! it. For independent t and r, E[(t − r)²] = Var t + bias² + Var r: the term of Var r,
//! mean σ_r²/(r² + ε) over pixels and channels (σ_r the Film's standard error of the
//! reference), is subtracted from every measured relative MSE.
//!
//! Per configuration the stage fits relMSE(n) = B + V/n ([`fit_bias_variance`]): B is the
//! configuration's floor (spectral bias of box bins, truncation of a short path, a biased
//! strategy) against the reference, V/n its Monte Carlo variance; and the log–log slope of
//! relMSE against n over the snapshots where the variance term is at least
//! [`VARIANCE_DOMINATES`] × B ([`slope`]: −1 for plain Monte Carlo, steeper where the
//! Sobol points help). It writes `report/convergence.json` (every number), the two log–log
//! plots `report/convergence_spp.svg` and `report/convergence_seconds.svg`, and
//! `report/convergence.html`: the table of slopes, floors, efficiency 1/(relMSE × seconds)
//! at `max_spp` and the time to reach relative MSE 1e-2, 1e-3 and the 9-bin configuration's
//! floor (interpolated on the log–log curve), then B and V per spectral representation.
//! Times are measured, so the stage is not [reproducible](Stage::reproducible).

use std::fmt::Write as _;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use serde::{Deserialize, Serialize};

use super::render::{RenderStage, build, build_camera, representation};
use super::{Planner, error_at};
use crate::compare::image::Image;
use crate::compare::pixelwise::rel_mse;
use crate::manifest::camera::CameraSection;
use crate::manifest::convergence::{ConvergenceSection, read_scene_manifest};
use crate::manifest::render::{RenderSection, SpectralSpec};
use crate::manifest::Reads;
use crate::plot::{Axis, Colour, Mark, Plot, Series};
use crate::render::film::{Film, Sampling};
use crate::render::image::render_image_progressive;
use crate::render::integrator::{Strategy, Transport};
use crate::render::sampler::SamplerKind;
use crate::render::sensor::{self, CHANNELS};
use crate::spectrum::{Sensitivities, WavelengthSampler};
use crate::stage::{Stage, StageContext};

/// The role under which the stage reads its reference render.
pub const REFERENCE: &str = "reference";

/// The slope is fitted where the variance term V/n is at least this many times the floor B
/// (there, B moves relMSE by at most 1/(1 + 4) = 20 % and the log–log slope by less).
pub const VARIANCE_DOMINATES: f64 = 4.0;

/// The relative MSEs whose reaching time the table gives (besides the 9-bin floor).
const TARGETS: [f64; 2] = [1e-2, 1e-3];

/// Which factor a configuration changes from the baseline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Factor {
    /// None: the baseline itself.
    Baseline,
    /// The spectral representation.
    Spectral,
    /// The sampler.
    Sampler,
    /// The direct-light strategy.
    Strategy,
    /// The maximum path depth.
    MaxDepth,
}

/// What a configuration renders with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// What a path carries.
    pub spectral: SpectralSpec,
    /// Sobol or independent.
    pub sampler: SamplerKind,
    /// Direct-light strategy.
    pub strategy: Strategy,
    /// Maximum path segments.
    pub max_depth: u32,
    /// Russian roulette from this many segments.
    pub rr_depth: u32,
}

/// One studied configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Configuration {
    /// What it is called in tables and legends.
    pub label: String,
    /// The factor it changes.
    pub factor: Factor,
    /// What it renders with.
    pub settings: Settings,
}

/// The short name of a spectral representation (`16 bins`, `hero`).
fn spectral_label(s: &SpectralSpec) -> String {
    match s {
        SpectralSpec::Bins { count, .. } => format!("{count} bins"),
        SpectralSpec::Hero(WavelengthSampler::Visible) => "hero".into(),
        SpectralSpec::Hero(_) => "hero (uniform)".into(),
        SpectralSpec::Auto(_) => "auto".into(),
    }
}

fn depth_label(d: u32) -> String {
    if d >= 1000 { format!("depth {d} (unlimited, RR)") } else { format!("depth {d}") }
}

/// The name an enum has in a manifest (`sobol`, `mis`), for labels.
fn manifest_name<T: Serialize>(v: &T) -> String {
    serde_json::to_value(v).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default()
}

/// The baseline, then each varied value (one factor at a time) that differs from it.
pub fn configurations(s: &ConvergenceSection) -> Vec<Configuration> {
    let b = &s.baseline;
    let base = Settings { spectral: b.spectral.value.clone(), sampler: b.sampler, strategy: b.strategy, max_depth: b.max_depth.value, rr_depth: b.rr_depth };
    let label = format!("baseline: {}, {}, {}, {}", spectral_label(&base.spectral), manifest_name(&base.sampler), manifest_name(&base.strategy), depth_label(base.max_depth));
    let mut out = vec![Configuration { label, factor: Factor::Baseline, settings: base.clone() }];
    let mut push = |label: String, factor: Factor, settings: Settings| {
        if !out.iter().any(|o| o.settings == settings) {
            out.push(Configuration { label, factor, settings });
        }
    };
    for v in &s.vary.spectral {
        push(spectral_label(&v.value), Factor::Spectral, Settings { spectral: v.value.clone(), ..base.clone() });
    }
    for &v in &s.vary.sampler {
        push(manifest_name(&v), Factor::Sampler, Settings { sampler: v, ..base.clone() });
    }
    for &v in &s.vary.strategy {
        let label = if v == Strategy::Bsdf { "bsdf (no NEE)".to_string() } else { manifest_name(&v) };
        push(label, Factor::Strategy, Settings { strategy: v, ..base.clone() });
    }
    for v in &s.vary.max_depth {
        push(depth_label(v.value), Factor::MaxDepth, Settings { max_depth: v.value, ..base.clone() });
    }
    out
}

/// Everything the stage computes from (its key): the scene, the camera and the baseline
/// render (resolution, `max_spp`, seed) as the `render` stage has them, and the studied
/// configurations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceParams {
    /// The scene's name (its manifest's file stem).
    pub scene: String,
    /// The reference's samples per pixel.
    pub reference_spp: u32,
    /// Snapshot sample counts, 1, 2, 4, … `max_spp`.
    pub snapshots: Vec<u32>,
    /// The configurations, the baseline first.
    pub configurations: Vec<Configuration>,
}

/// One snapshot of one configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Samples per pixel so far.
    pub spp: u32,
    /// Wall time of rendering so far (s; the metric's own time left out).
    pub seconds: f64,
    /// Relative MSE against the reference, the reference's own noise subtracted (may be
    /// below 0 where the error is smaller than the reference's noise).
    pub rel_mse: f64,
}

/// The fit relMSE(n) = B + V/n of one configuration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BiasVariance {
    /// The floor B (bias² relative to the reference), ≥ 0.
    pub bias: f64,
    /// The variance V: relMSE × n of the noise part, ≥ 0.
    pub variance: f64,
}

/// The results of one configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConfigResult {
    /// The configuration.
    pub configuration: Configuration,
    /// Its snapshots in spp order.
    pub snapshots: Vec<Snapshot>,
    /// B + V/n.
    pub fit: BiasVariance,
    /// Log–log slope of relMSE against spp where variance dominates (`None`: fewer than 3
    /// such snapshots).
    pub slope: Option<f64>,
    /// 1 / (relMSE × seconds) at `max_spp` (`None` where relMSE ≤ 0).
    pub efficiency: Option<f64>,
    /// Seconds to reach relative MSE 1e-2 and 1e-3 (`None`: not reached).
    pub seconds_to: [Option<f64>; 2],
    /// Seconds to reach the 9-bin configuration's floor (`None`: not reached, or no 9-bin
    /// configuration with a positive floor).
    pub seconds_to_nine_bin_floor: Option<f64>,
    /// Samples that could not be evaluated (they contribute zero).
    pub invalid_samples: u64,
}

/// What `report/convergence.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceReport {
    /// The scene.
    pub scene: String,
    /// Image size.
    pub resolution: [u32; 2],
    /// The reference's samples per pixel.
    pub reference_spp: u32,
    /// The reference's own noise term, mean σ_r²/(r² + ε), subtracted from each relMSE.
    pub reference_noise: f64,
    /// The 9-bin configuration's floor, if there is one.
    pub nine_bin_floor: Option<f64>,
    /// Every configuration.
    pub configurations: Vec<ConfigResult>,
    /// `debug` or `release`: times mean little in a debug build.
    pub build: String,
}

/// Fits relMSE(n) = B + V/n to `(n, relMSE)` points by least squares on the relative
/// residual (m − B − V/n)/m, so that every decade of the curve counts alike; B and V are
/// kept ≥ 0 (a negative one is set to 0 and the other refitted). Points with m ≤ 0 are left
/// out; with none left, B = V = 0.
pub fn fit_bias_variance(points: &[(f64, f64)]) -> BiasVariance {
    // Rows (1/m, 1/(n m)) · (B, V) ≈ 1; the normal equations of that 2 × 2 system.
    let rows: Vec<(f64, f64)> = points.iter().filter(|p| p.1 > 0.0).map(|&(n, m)| (1.0 / m, 1.0 / (n * m))).collect();
    let (aa, ab, bb) = rows.iter().fold((0.0, 0.0, 0.0), |s, &(a, b)| (s.0 + a * a, s.1 + a * b, s.2 + b * b));
    let (a1, b1) = rows.iter().fold((0.0, 0.0), |s, &(a, b)| (s.0 + a, s.1 + b));
    if rows.is_empty() {
        return BiasVariance { bias: 0.0, variance: 0.0 };
    }
    let det = aa * bb - ab * ab;
    let (bias, variance) = if det > 1e-12 * aa * bb { ((a1 * bb - b1 * ab) / det, (aa * b1 - ab * a1) / det) } else { (-1.0, -1.0) };
    match (bias >= 0.0, variance >= 0.0) {
        (true, true) => BiasVariance { bias, variance },
        _ if b1 / bb * b1 >= a1 / aa * a1 => BiasVariance { bias: 0.0, variance: b1 / bb },
        _ => BiasVariance { bias: a1 / aa, variance: 0.0 },
    }
}

/// The least-squares slope of ln m against ln n over the points where the fitted variance
/// term V/n is at least [`VARIANCE_DOMINATES`] × B and m > 0; `None` with fewer than 3.
pub fn slope(points: &[(f64, f64)], fit: BiasVariance) -> Option<f64> {
    let used: Vec<(f64, f64)> = points.iter().filter(|&&(n, m)| m > 0.0 && fit.variance / n >= VARIANCE_DOMINATES * fit.bias).map(|&(n, m)| (n.ln(), m.ln())).collect();
    if used.len() < 3 {
        return None;
    }
    let k = used.len() as f64;
    let (mx, my) = (used.iter().map(|p| p.0).sum::<f64>() / k, used.iter().map(|p| p.1).sum::<f64>() / k);
    let sxy: f64 = used.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = used.iter().map(|p| (p.0 - mx).powi(2)).sum();
    Some(sxy / sxx)
}

/// The seconds at which the curve first reaches `target`, interpolated linearly in
/// (ln seconds, ln relMSE) between the snapshots either side; the first snapshot's time
/// when it is already there; `None` when no snapshot reaches it.
pub fn seconds_to(snapshots: &[Snapshot], target: f64) -> Option<f64> {
    let i = snapshots.iter().position(|s| s.rel_mse <= target)?;
    let s1 = &snapshots[i];
    if i == 0 || s1.rel_mse <= 0.0 || snapshots[i - 1].seconds <= 0.0 {
        return Some(s1.seconds);
    }
    let s0 = &snapshots[i - 1];
    let f = (target.ln() - s0.rel_mse.ln()) / (s1.rel_mse.ln() - s0.rel_mse.ln());
    Some((s0.seconds.ln() + f * (s1.seconds.ln() - s0.seconds.ln())).exp())
}

/// The convergence stage of one scene.
pub struct Convergence {
    /// The studied configurations and snapshots.
    pub params: ConvergenceParams,
    /// The scene as the `render` stage would render the baseline (its params are the
    /// scene's key; its meshes the stage's files).
    pub base: RenderStage,
}

/// The camera RGB planes of a film.
fn camera_rgb(film: &Film<CHANNELS>) -> anyhow::Result<Image> {
    let plane = |c: usize| film.mean.iter().map(|m| m[c]).collect();
    Image::new(film.width, film.height, vec![("R", plane(0)), ("G", plane(1)), ("B", plane(2))])
}

/// The reference's own noise term: mean σ²/(r² + ε) over pixels and channels, which is the
/// relative MSE of r + σ against r (the same ε as every other relMSE).
fn reference_noise(reference: &Image) -> anyhow::Result<f64> {
    let variance = reference.variance.as_ref().context("the reference render has no σ layer")?;
    let mut shifted = reference.clone();
    shifted.variance = None;
    shifted.planes.iter_mut().zip(variance).for_each(|(p, v)| p.iter_mut().zip(v).for_each(|(x, v)| *x += v.sqrt()));
    rel_mse(&shifted, reference, &vec![true; reference.pixels()], "image")
}

impl Convergence {
    /// Renders every configuration progressively and measures each snapshot against
    /// `reference` (noise term `noise` subtracted). `on_samples(n)` reports progress.
    pub fn measure(&self, reference: &Image, noise: f64, on_samples: &(dyn Fn(u64) + Sync)) -> anyhow::Result<Vec<ConfigResult>> {
        let p = &self.base.params;
        let scene = build(p, &|file| self.base.meshes.get(file).cloned().unwrap_or_else(|| file.into()))?.scene;
        let camera = build_camera(p)?;
        let sensitivities = p.sensitivities.clone().context("the convergence stage's camera is a sensitivities file")?;
        let mask = vec![true; reference.pixels()];
        let mut results = Vec::new();
        for c in &self.params.configurations {
            let t = &c.settings;
            let (repr, _) = representation(&t.spectral, &scene, p.render.observer)?;
            let transport = Transport { max_depth: t.max_depth, rr_depth: t.rr_depth, strategy: t.strategy };
            let sampling = Sampling { spp: *self.params.snapshots.last().context("no snapshots")?, seed: p.render.seed, kind: t.sampler };
            let mut snapshots = Vec::new();
            let mut invalid = 0;
            let mut error = None;
            let start = Instant::now();
            let mut paused = Duration::ZERO;
            let mut on_snapshot = |film: &Film<CHANNELS>, counters: &crate::render::integrator::Counters| {
                let at = start.elapsed();
                let seconds = (at - paused).as_secs_f64();
                match camera_rgb(film).and_then(|t| rel_mse(&t, reference, &mask, "image")) {
                    Ok(m) => snapshots.push(Snapshot { spp: film.spp, seconds, rel_mse: m - noise }),
                    Err(e) => error = Some(e),
                }
                invalid = counters.invalid;
                paused += start.elapsed() - at;
            };
            render_image_progressive(&scene, &camera, repr, sensor::responses(&sensitivities, p.render.observer), sampling, transport, &self.params.snapshots, on_samples, &mut on_snapshot)?;
            if let Some(e) = error {
                return Err(e.context(format!("configuration {}", c.label)));
            }
            let points: Vec<(f64, f64)> = snapshots.iter().map(|s| (f64::from(s.spp), s.rel_mse)).collect();
            let fit = fit_bias_variance(&points);
            let last = snapshots.last().context("no snapshots")?;
            let efficiency = (last.rel_mse > 0.0).then(|| 1.0 / (last.rel_mse * last.seconds));
            let seconds_to = TARGETS.map(|t| seconds_to(&snapshots, t));
            results.push(ConfigResult {
                configuration: c.clone(),
                slope: slope(&points, fit),
                fit,
                efficiency,
                seconds_to,
                seconds_to_nine_bin_floor: None,
                snapshots,
                invalid_samples: invalid,
            });
        }
        let floor = nine_bin_floor(&results);
        if let Some(f) = floor {
            results.iter_mut().for_each(|r| r.seconds_to_nine_bin_floor = seconds_to(&r.snapshots, f));
        }
        Ok(results)
    }
}

/// The floor B of the first 9-bin configuration, if it is positive.
fn nine_bin_floor(results: &[ConfigResult]) -> Option<f64> {
    results.iter().find(|r| matches!(r.configuration.settings.spectral, SpectralSpec::Bins { count: 9, .. })).map(|r| r.fit.bias).filter(|&b| b > 0.0)
}

/// A number in three significant digits, or `text` for none.
fn or(v: Option<f64>, text: &str) -> String {
    v.map_or_else(|| text.to_string(), crate::report::format::number)
}

/// The HTML fragment: the configurations' table, then bias and variance per spectral
/// representation.
fn html(r: &ConvergenceReport) -> String {
    let number = crate::report::format::number;
    let mut h = format!(
        "<table class=\"convergence\">\n<caption>{}: relative MSE against the reference ({} spp, its noise {} subtracted) at {} × {} px; slope where V/n ≥ {VARIANCE_DOMINATES} B; times in seconds ({} build, one run, on a shared machine)</caption>\n<tr><th>configuration</th><th>slope</th><th>floor B</th><th>V</th><th>relMSE at {} spp</th><th>s</th><th>efficiency 1/(relMSE·s)</th><th>s to 1e-2</th><th>s to 1e-3</th><th>s to 9-bin floor{}</th><th>invalid samples</th></tr>\n",
        r.scene,
        r.reference_spp,
        number(r.reference_noise),
        r.resolution[0],
        r.resolution[1],
        r.build,
        r.configurations.first().and_then(|c| c.snapshots.last()).map_or(0, |s| s.spp),
        r.nine_bin_floor.map_or_else(String::new, |f| format!(" ({})", number(f))),
    );
    for c in &r.configurations {
        let last = c.snapshots.last();
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            c.configuration.label,
            c.slope.map_or_else(|| "—".into(), |s| format!("{s:.2}")),
            number(c.fit.bias),
            number(c.fit.variance),
            or(last.map(|s| s.rel_mse), "—"),
            or(last.map(|s| s.seconds), "—"),
            or(c.efficiency, "—"),
            or(c.seconds_to[0], "not reached"),
            or(c.seconds_to[1], "not reached"),
            or(c.seconds_to_nine_bin_floor, if r.nine_bin_floor.is_some() { "not reached" } else { "—" }),
            c.invalid_samples,
        );
    }
    h.push_str("</table>\n<table class=\"convergence-spectral\">\n<caption>Bias and variance of each spectral representation: relMSE(n) = B + V/n; below the crossover n = V/B more samples no longer help</caption>\n<tr><th>representation</th><th>bias floor B</th><th>variance V</th><th>crossover spp V/B</th></tr>\n");
    for c in r.configurations.iter().filter(|c| matches!(c.configuration.factor, Factor::Baseline | Factor::Spectral)) {
        let crossover = (c.fit.bias > 0.0).then(|| c.fit.variance / c.fit.bias);
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            spectral_label(&c.configuration.settings.spectral),
            number(c.fit.bias),
            number(c.fit.variance),
            or(crossover, "none (no floor)")
        );
    }
    h.push_str("</table>\n");
    h
}

/// A log–log plot of relMSE against `x(snapshot)`, one line per configuration, its slope in
/// the legend (dashed once the eight colours repeat).
fn plot(r: &ConvergenceReport, title: &str, x_label: &str, x: fn(&Snapshot) -> f64) -> Plot {
    let mut plot = Plot::new(title, Axis::log(x_label, None), Axis::log("relative MSE", None));
    for (i, c) in r.configurations.iter().enumerate() {
        let slope = c.slope.map_or_else(String::new, |s| format!(" (slope {s:.2})"));
        plot.series.push(Series {
            name: format!("{}{slope}", c.configuration.label),
            colour: Colour::nth(i),
            mark: if i < 8 { Mark::Line } else { Mark::Dashed },
            points: c.snapshots.iter().map(|s| (x(s), s.rel_mse)).collect(),
        });
    }
    plot
}

impl Stage for Convergence {
    fn kind(&self) -> &'static str {
        "convergence"
    }

    fn version(&self) -> u32 {
        1
    }

    fn params(&self) -> serde_json::Value {
        serde_json::json!({"study": self.params, "scene": self.base.params()})
    }

    fn files(&self) -> Vec<std::path::PathBuf> {
        self.base.files()
    }

    /// Wall times are measured on the machine that runs the study.
    fn reproducible(&self) -> bool {
        false
    }

    fn run(&self, ctx: &mut StageContext) -> anyhow::Result<()> {
        let reference = Image::read_render_exr(ctx.input(REFERENCE)?.file("render.exr")?)?.camera;
        let noise = reference_noise(&reference)?;
        let [w, h] = self.base.params.render.resolution;
        let max = u64::from(*self.params.snapshots.last().unwrap_or(&0));
        let progress = ctx.progress().clone();
        progress.set_length(self.params.configurations.len() as u64 * u64::from(w) * u64::from(h) * max, "samples");
        let configurations = self.measure(&reference, noise, &|n| progress.inc(n))?;
        let report = ConvergenceReport {
            scene: self.params.scene.clone(),
            resolution: [w, h],
            reference_spp: self.params.reference_spp,
            reference_noise: noise,
            nine_bin_floor: nine_bin_floor(&configurations),
            configurations,
            build: if cfg!(debug_assertions) { "debug" } else { "release" }.into(),
        };
        let dir = ctx.report_dir()?;
        ctx.write_json("report/convergence.json", &report)?;
        plot(&report, &format!("{}: relative MSE against samples per pixel", report.scene), "samples per pixel", |s| f64::from(s.spp)).write_svg(&dir.join("convergence_spp.svg"))?;
        plot(&report, &format!("{}: relative MSE against wall time", report.scene), "seconds", |s| s.seconds).write_svg(&dir.join("convergence_seconds.svg"))?;
        for (name, caption) in [
            ("convergence_spp", format!("{}: relative MSE against samples per pixel, log–log, one line per configuration (fitted slope in the legend)", report.scene)),
            ("convergence_seconds", format!("{}: relative MSE against cumulative wall time ({} build, shared machine)", report.scene, report.build)),
        ] {
            std::fs::write(dir.join(format!("{name}.caption")), caption).with_context(|| format!("writing report/{name}.caption"))?;
        }
        let html_path = dir.join("convergence.html");
        std::fs::write(&html_path, html(&report)).with_context(|| format!("writing {}", html_path.display()))?;
        let baseline = &report.configurations[0];
        ctx.set_meta("configurations", report.configurations.len());
        ctx.set_meta("reference_noise_rel_mse", noise);
        ctx.set_meta("baseline_rel_mse", baseline.snapshots.last().map_or(serde_json::Value::Null, |s| s.rel_mse.into()));
        ctx.set_meta("baseline_slope", baseline.slope.map_or(serde_json::Value::Null, Into::into));
        ctx.set_meta("build", report.build.clone());
        Ok(())
    }
}

/// The reference's seed: another stream than the studied renders' (the same seed would
/// make the reference's first samples the studied ones, correlating the two).
fn reference_seed(seed: u32) -> u32 {
    seed ^ 0x9e37_79b9
}

/// Plans, per scene of a `convergence:` section (checked with the manifest:
/// `manifest::convergence`), a reference `render` stage and the `convergence` stage that
/// reads it.
pub fn plan(p: &mut Planner) -> anyhow::Result<()> {
    let manifest = p.manifest;
    let Some(s) = &manifest.convergence else { return Ok(()) };
    let snapshots: Vec<u32> = std::iter::successors(Some(1u32), |&n| (n < s.max_spp.value).then_some(n * 2)).collect();
    let configurations = configurations(s);
    for entry in &s.scenes {
        let at = entry.manifest.referenced;
        let path = p.resolve(&entry.manifest.value);
        let name = path.file_stem().map_or_else(|| entry.manifest.value.clone(), |n| n.to_string_lossy().into_owned());
        let scene_manifest = read_scene_manifest(&path).map_err(|e| error_at(at, format!("convergence: scene manifest {}: {e}", entry.manifest.value)))?;
        let scene = scene_manifest.scene.as_ref().ok_or_else(|| error_at(at, format!("convergence: {} has no `scene:`", entry.manifest.value)))?;
        let mut reads = Reads::new(path.parent().map_or_else(|| ".".into(), std::path::Path::to_path_buf));
        let camera_file = match (&entry.camera, &scene_manifest.camera) {
            (Some(file), _) => p.resolve(&file.value),
            (None, Some(CameraSection::Csv { file })) => reads.resolve(&file.value),
            (None, _) => return Err(error_at(at, format!("convergence: {} has no camera file; give `camera:`", entry.manifest.value))),
        };
        let sensitivities = Sensitivities::read_csv(&camera_file).map_err(|e| error_at(at, format!("convergence: camera sensitivities: {e:#}")))?;
        let b = &s.baseline;
        let baseline = RenderSection {
            resolution: entry.resolution.value,
            spp: s.max_spp.value,
            max_depth: b.max_depth.value,
            rr_depth: b.rr_depth,
            seed: s.seed,
            sampler: b.sampler,
            spectral: b.spectral.value.clone(),
            strategy: b.strategy,
            exposure: None,
            observer: scene_manifest.render.as_ref().map_or(crate::spectrum::Observer::Cie1931TwoDegree, |r| r.observer),
            target: None,
        };
        let reference = RenderSection {
            spp: s.reference.spp.value,
            spectral: s.reference.spectral.value.clone(),
            max_depth: s.reference.max_depth.value,
            seed: reference_seed(s.seed),
            ..baseline.clone()
        };
        // The scene manifest's names and paths are its own: plan its stages through a
        // planner of it, then keep what it read.
        let mut sub = Planner { manifest: &scene_manifest, written: &scene_manifest, experiment: p.experiment, builder: &mut *p.builder, planned: Default::default(), reads: &mut reads };
        let in_scene = |e: anyhow::Error| error_at(at, format!("convergence: in {}: {e:#}", entry.manifest.value));
        let reference_stage = super::render::stage(&mut sub, scene, &reference, Some(sensitivities.clone())).map_err(in_scene)?;
        let base = super::render::stage(&mut sub, scene, &baseline, Some(sensitivities)).map_err(in_scene)?;
        p.reads().extend(reads);
        let reference_id = p.add(&format!("convergence {name} reference"), Box::new(reference_stage), vec![]);
        let params = ConvergenceParams { scene: name.clone(), reference_spp: s.reference.spp.value, snapshots: snapshots.clone(), configurations: configurations.clone() };
        p.add(&format!("convergence {name}"), Box::new(Convergence { params, base }), vec![(REFERENCE, reference_id)]);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use rand::{Rng as _, SeedableRng as _};

    use super::*;
    use crate::render::image::render_image;
    use crate::stage::Artifact;

    const EXPERIMENTS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/experiments");

    /// B and V planted in points with 5 % multiplicative noise (fixed seed) come back
    /// within 10 % and 3 %; with no bias planted, the floor found is below 10 % of the
    /// variance term at the last snapshot.
    #[test]
    fn the_fit_recovers_a_planted_bias_and_variance() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        for (b, v) in [(2e-3, 0.5), (0.0, 0.5), (0.05, 0.5)] {
            let points: Vec<(f64, f64)> = (0..11).map(|k| f64::from(1u32 << k)).map(|n| (n, (b + v / n) * (1.0 + 0.05 * (rng.random::<f64>() * 2.0 - 1.0)))).collect();
            let fit = fit_bias_variance(&points);
            if b > 0.0 {
                assert!((fit.bias / b - 1.0).abs() < 0.1 && (fit.variance / v - 1.0).abs() < 0.03, "planted ({b}, {v}): {fit:?}");
            } else {
                assert!(fit.bias < 0.1 * v / 1024.0 && (fit.variance / v - 1.0).abs() < 0.03, "planted ({b}, {v}): {fit:?}");
            }
        }
        // A curve that falls as 1/n² (no floor) is measured at −2: the slope is not forced to −1.
        let steeper: Vec<(f64, f64)> = (0..11).map(|k| f64::from(1u32 << k)).map(|n| (n, 1.0 / (n * n))).collect();
        assert!(slope(&steeper, fit_bias_variance(&steeper)).is_some_and(|s| (s + 2.0).abs() < 0.05));
    }

    #[test]
    fn the_slope_is_fitted_above_the_floor_only() {
        let points: Vec<(f64, f64)> = (0..11).map(|k| f64::from(1u32 << k)).map(|n| (n, 1e-3 + 1.0 / n)).collect();
        let fit = fit_bias_variance(&points);
        let s = slope(&points, fit).unwrap();
        // V/n ≥ 4 B up to n = 250: over 1..128 the curve is within 4 % of slope −1.
        assert!((s + 1.0).abs() < 0.05, "{s}");
        let floor_only: Vec<(f64, f64)> = (0..11).map(|k| (f64::from(1u32 << k), 0.1)).collect();
        assert_eq!(slope(&floor_only, fit_bias_variance(&floor_only)), None);
    }

    #[test]
    fn seconds_to_a_target_is_interpolated_on_the_log_log_curve() {
        let snapshots: Vec<Snapshot> = (0..11).map(|k| f64::from(1u32 << k)).map(|n| Snapshot { spp: n as u32, seconds: n / 100.0, rel_mse: 1.0 / n }).collect();
        let t = seconds_to(&snapshots, 1e-2).unwrap();
        assert!((t - 1.0).abs() < 1e-9, "{t}");
        assert_eq!(seconds_to(&snapshots, 1e-4), None);
        assert_eq!(seconds_to(&snapshots, 2.0), Some(0.01));
    }

    fn plan_text(text: &str) -> crate::dag::PlanBuilder {
        let manifest: crate::manifest::Manifest = serde_saphyr::from_str(text).unwrap();
        let mut builder = crate::dag::PlanBuilder::default();
        crate::stages::plan(&manifest, &mut Reads::new(EXPERIMENTS.into()), "c", &mut builder).unwrap();
        builder
    }

    /// Runs the planned reference (node 0); the artifact a convergence stage reads it as.
    fn run_reference(builder: &crate::dag::PlanBuilder, dir: &std::path::Path) -> Artifact {
        let node = &builder.nodes()[0];
        assert_eq!(node.stage.kind(), "render");
        let mut ctx = StageContext::new(BTreeMap::new(), dir.to_path_buf(), crate::progress::Progress::hidden());
        node.stage.run(&mut ctx).unwrap();
        Artifact { files: BTreeMap::from([("render.exr".to_string(), dir.join("render.exr"))]), meta: Default::default() }
    }

    /// Runs the planned convergence stage (node 1) against `reference`; the report's JSON.
    fn run_convergence(builder: &crate::dag::PlanBuilder, reference: Artifact) -> ConvergenceReport {
        let node = &builder.nodes()[1];
        assert_eq!(node.stage.kind(), "convergence");
        let out = tempfile::tempdir().unwrap();
        let inputs = BTreeMap::from([(REFERENCE.to_string(), reference)]);
        let mut ctx = StageContext::new(inputs, out.path().to_path_buf(), crate::progress::Progress::hidden());
        node.stage.run(&mut ctx).unwrap();
        for f in ["convergence.html", "convergence_spp.svg", "convergence_seconds.svg"] {
            assert!(out.path().join("report").join(f).is_file(), "{f}");
        }
        serde_json::from_slice(&std::fs::read(out.path().join("report/convergence.json")).unwrap()).unwrap()
    }

    /// Issue 16's test: independent sampling converges as 1/n. The reference is the same
    /// estimator (3 bins, depth 3) under another seed at 16 × the samples, so E[relMSE] =
    /// V/n exactly once the reference's noise is subtracted. One run's fitted slope is a
    /// noisy estimate of that: over 30 seeds (release build, 32 × 32 px, 256 spp) it was
    /// −1.011 with a standard deviation of 0.067 (at 16 × 16 px, 0.17: a few pixels' rare
    /// bright paths decide the curve), so a single seed would miss ±0.1 one time in seven.
    /// The slope is therefore fitted to the mean curve of [`SEEDS`] seeds against one
    /// reference: over subsets of those 30 seeds it was −1.02 with a standard deviation of
    /// 0.018 (finite-population corrected; least-squares slopes over all snapshots, which
    /// the fit's floor B ≈ 0 makes the same points [`slope`] uses), putting the nearer bound 4.3 σ away: a reseeded
    /// run fails with probability below 10⁻⁴ (normal tails).
    #[test]
    fn independent_sampling_converges_with_slope_minus_one() {
        const SEEDS: u32 = 16;
        let reference_dir = tempfile::tempdir().unwrap();
        let reference = run_reference(&plan_text(&independent_study(0)), reference_dir.path());
        let studies: Vec<ConvergenceReport> = (0..SEEDS).map(|seed| run_convergence(&plan_text(&independent_study(seed)), reference.clone())).collect();
        let curves: Vec<&Vec<Snapshot>> = studies.iter().map(|s| &s.configurations[0].snapshots).collect();
        let mean: Vec<(f64, f64)> = (0..curves[0].len()).map(|i| (f64::from(curves[0][i].spp), curves.iter().map(|c| c[i].rel_mse).sum::<f64>() / f64::from(SEEDS))).collect();
        let fit = fit_bias_variance(&mean);
        let s = slope(&mean, fit).expect("a slope over the whole curve");
        assert!((s + 1.0).abs() < 0.1, "slope {s} of the mean curve {mean:?}");
        // No floor of its own: below the variance at the largest sample count.
        assert!(fit.bias < fit.variance / 256.0, "floor above the variance at 256 spp: {fit:?}");
        let noise = studies[0].reference_noise;
        assert!(noise > 0.0 && noise < mean.last().unwrap().1 / 8.0, "{noise}");
    }

    fn independent_study(seed: u32) -> String {
        format!(
            "version: 1
convergence:
  scenes: [{{manifest: cornell_box.yaml, resolution: [32, 32]}}]
  max_spp: 256
  seed: {seed}
  baseline: {{spectral: {{bins: {{count: 3, lo_nm: 400, hi_nm: 700}}}}, sampler: independent, strategy: mis, max_depth: 3, rr_depth: 5}}
  reference: {{spp: 4096, spectral: {{bins: {{count: 3, lo_nm: 400, hi_nm: 700}}}}, max_depth: 3}}
"
        )
    }

    /// A snapshot is the render of that many samples: the same bits as rendering it at once
    /// (so the Sobol points of a snapshot are the Sobol prefix).
    #[test]
    fn a_snapshot_is_the_render_of_that_many_samples() {
        let builder = plan_text(&format!("{}  vary: {{sampler: [sobol]}}\n", independent_study(3).replace("independent", "sobol")));
        let node = &builder.nodes()[1];
        let params: serde_json::Value = node.stage.params();
        let base: super::super::render::RenderParams = serde_json::from_value(params["scene"].clone()).unwrap();
        let scene = build(&base, &|f| std::path::Path::new(EXPERIMENTS).join(f)).unwrap().scene;
        let camera = build_camera(&base).unwrap();
        let (repr, _) = representation(&base.render.spectral, &scene, base.render.observer).unwrap();
        let responses = || sensor::responses(base.sensitivities.as_ref().unwrap(), base.render.observer);
        let transport = Transport { max_depth: 3, rr_depth: 5, strategy: Strategy::Mis };
        let sampling = |spp| Sampling { spp, seed: 3, kind: SamplerKind::Sobol };
        let mut films = Vec::new();
        render_image_progressive(&scene, &camera, repr, responses(), sampling(8), transport, &[1, 2, 8], &|_| {}, &mut |f, _| films.push(f.clone())).unwrap();
        for (film, spp) in films.iter().zip([1, 2, 8]) {
            let (at_once, _) = render_image(&scene, &camera, repr, responses(), sampling(spp), transport, &|_| {}).unwrap();
            assert!(film == &at_once, "snapshot at {spp} spp differs from the render at {spp} spp");
        }
    }

    #[test]
    fn the_experiment_plans_a_reference_and_a_study_per_scene() {
        let text = std::fs::read_to_string(format!("{EXPERIMENTS}/convergence.yaml")).unwrap();
        let builder = plan_text(&text);
        let kinds: Vec<(&str, &str)> = builder.nodes().iter().map(|n| (n.label.as_str(), n.stage.kind())).collect();
        assert_eq!(
            kinds,
            [
                ("c/convergence cornell_box reference", "render"),
                ("c/convergence cornell_box", "convergence"),
                ("c/convergence photo_match reference", "render"),
                ("c/convergence photo_match", "convergence")
            ]
        );
        let study: ConvergenceParams = serde_json::from_value(builder.nodes()[1].stage.params()["study"].clone()).unwrap();
        assert_eq!(study.snapshots, (0..=8).map(|k| 1 << k).collect::<Vec<u32>>());
        let labels: Vec<&str> = study.configurations.iter().map(|c| c.label.as_str()).collect();
        assert_eq!(
            labels,
            [
                "baseline: 16 bins, sobol, mis, depth 8",
                "9 bins",
                "32 bins",
                "hero",
                "independent",
                "bsdf (no NEE)",
                "light",
                "depth 1",
                "depth 2",
                "depth 4",
                "depth 1000 (unlimited, RR)"
            ]
        );
    }

    #[test]
    fn bad_sections_are_refused_by_the_checks_where_written() {
        let check = |rest: &str| crate::stages::calibrate::tests::check_yaml(&format!("version: 1\nconvergence:\n{rest}"));
        let rest = "  scenes:
    - {manifest: missing.yaml, resolution: [0, 64]}
    - {manifest: photo_match.yaml, resolution: [8, 8]}
  max_spp: 1000
  baseline: {spectral: {bins: {count: 5, lo_nm: 400, hi_nm: 700}}, sampler: sobol, strategy: mis, max_depth: 0, rr_depth: 5}
  reference: {spp: 100, spectral: {auto: {delta_e: 1}}, max_depth: 8}
";
        let d = check(rest);
        // Where `token` starts on line `line` of the manifest (1-based, as diagnostics count).
        let place = |line: u64, token: &str| (line, rest.lines().nth(line as usize - 3).unwrap().find(token).unwrap() as u64 + 1);
        let expected = [
            (place(4, "missing.yaml"), "missing.yaml"),
            (place(4, "[0, 64]"), "resolution 0 × 64; each side 1 to 1024"),
            (place(5, "photo_match.yaml"), "photo_match.yaml has no camera file (its camera is calibrated, or absent); give `camera:`"),
            (place(6, "1000"), "max_spp 1000; use a power of two"),
            (place(7, "{bins"), "5 bins: the renderer carries"),
            (place(7, "0, rr"), "max_depth 0"),
            (place(8, "100"), "reference spp 100 < 16 × max_spp 1000"),
            (place(8, "{auto"), "`auto` picks its bins per scene"),
        ];
        assert_eq!(d.len(), expected.len(), "{d:#?}");
        for (d, ((line, column), message)) in d.iter().zip(expected) {
            assert!((d.line, d.column) == (line, column) && d.message.contains(message), "expected {message:?} at {line}:{column}, got {d:?}");
        }
    }
}
