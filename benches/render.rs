//! Cornell box benchmark (issue 4): 256×256, max depth 8, the scene of
//! `experiments/cornell_box.yaml`, for box bins and hero wavelengths. Prints rays/s,
//! paths/s and relMSE × seconds against a converged reference of the same representation.
//!
//! relMSE = mean over pixels and camera channels of (x − r)² / (r² + ε), ε = 1e-4, with the
//! image scaled so that the reference's mean camera value is m. The reference's own noise,
//! spp_test/spp_ref of the test's, is subtracted: E[(x − r)²] = Var x + Var r for
//! independent x and r. Two scales are printed, since ε makes the figure depend on it:
//! m = 1, and m = 0.123, the mean of Mitsuba 3's image of this scene in its own units, in
//! which the issue quotes Mitsuba's relMSE (1.3e-3 at 1,024 spp; `bench/mitsuba_cornell.py`
//! reproduces 1.23e-3). At m = 0.123, ε hides the errors of the darkest pixels.
//!
//! relMSE × seconds only stops depending on the sample count once the reference term in
//! the denominator is sharp and outliers are averaged out, so it is measured at the issue's
//! operating point (1,024 spp against a 4,096-spp reference, whose noise is subtracted as
//! above and whose per-pixel relative error, about 1.5%, barely disturbs the denominator)
//! by default. The reference takes
//! minutes and is kept in `target/bench-reference/`, named by a hash of the scene, the
//! representation, the resolution, its sample count and the render stage's code version
//! (`stages::render::VERSION`, raised whenever the code gives other pixels).
//!
//! Then the cost of what a scene does not use (issue 16, item 3): the same box with a
//! dispersive BK7 glass declared but on no shape, rendered alternately with the plain box,
//! [`FEATURE_RUNS`] times each at `BENCH_FEATURE_SPP` (default 64) with 16 bins; the scene
//! analysis drops the unused material, so the ratio of the medians should be 1 within the
//! runs' spread.
//!
//! Environment: `BENCH_SPP` (default 1024), `BENCH_REF_SPP` (4096), `BENCH_RES` (256),
//! `BENCH_REPR` (`bins`, `hero` or `all`, the default).

use std::path::{Path, PathBuf};
use std::time::Instant;

use photomatch::manifest::Manifest;
use photomatch::manifest::render::SpectralSpec;
use photomatch::render::film::Sampling;
use photomatch::render::image::render_image;
use photomatch::render::integrator::{Counters, Transport};
use photomatch::render::materials::Material;
use photomatch::render::materials::ior::{Dispersion, Ior, Preset, SellmeierSpec};
use photomatch::render::sensor;
use photomatch::spectrum::WavelengthSampler;
use photomatch::stages::render::{RenderParams, build_camera, build_scene, representation};

/// Per-pixel camera RGB.
type Image = Vec<[f64; 3]>;

fn env(name: &str, default: u32) -> u32 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn experiments() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments"))
}

fn params(res: u32) -> RenderParams {
    let text = std::fs::read_to_string(experiments().join("cornell_box.yaml")).expect("experiments/cornell_box.yaml");
    let mut manifest: Manifest = serde_saphyr::from_str(&text).expect("the experiment parses");
    manifest.render.as_mut().expect("has render:").resolution = [res, res];
    let mut builder = photomatch::dag::PlanBuilder::default();
    photomatch::stages::plan(&manifest, &mut photomatch::manifest::Reads::new(experiments().to_path_buf()), "cornell_box", &mut builder).expect("the experiment plans");
    let node = builder.nodes().iter().find(|n| n.stage.kind() == "render").expect("a render stage");
    serde_json::from_value(node.stage.params()).expect("render params")
}

/// The camera-RGB image, the counts and the wall-clock seconds of one render.
fn render(p: &RenderParams, spectral: &SpectralSpec, spp: u32, seed: u32) -> (Image, Counters, f64) {
    let scene = build_scene(p, &|f| experiments().join(f)).expect("scene");
    let camera = build_camera(p).expect("camera");
    let t = Transport { max_depth: p.render.max_depth, rr_depth: p.render.rr_depth, strategy: p.render.strategy };
    let responses = sensor::responses(p.sensitivities.as_ref().expect("the Cornell camera is a CSV"), p.render.observer);
    let start = Instant::now();
    let (film, c) = render_image(&scene, &camera, representation(spectral, &scene, p.render.observer).expect("repr").0, responses, Sampling { spp, seed, kind: Default::default() }, t, &|_| {}).expect("render");
    let seconds = start.elapsed().as_secs_f64();
    (film.mean.iter().map(|m| [m[0], m[1], m[2]]).collect(), c, seconds)
}

/// The converged reference, from `target/bench-reference/` or rendered and stored there.
fn reference(p: &RenderParams, spectral: &SpectralSpec, spp: u32) -> Image {
    let what = serde_json::json!({ "params": p, "spectral": format!("{spectral:?}"), "spp": spp, "render_version": photomatch::stages::render::VERSION });
    let name = blake3::hash(what.to_string().as_bytes()).to_hex()[..16].to_string();
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/target/bench-reference"));
    let path = dir.join(format!("cornell-{name}.json"));
    if let Ok(text) = std::fs::read_to_string(&path)
        && let Ok(image) = serde_json::from_str::<Image>(&text)
    {
        return image;
    }
    eprintln!("rendering the {spp}-spp reference for {spectral:?} into {} (once)", path.display());
    let (image, _, seconds) = render(p, spectral, spp, 1_000_003);
    eprintln!("reference took {seconds:.0} s");
    std::fs::create_dir_all(&dir).expect("target/bench-reference");
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, serde_json::to_string(&image).expect("json")).expect("write the reference");
    std::fs::rename(&tmp, &path).expect("store the reference");
    image
}

/// relMSE of `x` against `r`, both scaled so that `r`'s mean is `mean`.
fn rel_mse(x: &Image, r: &Image, mean: f64) -> f64 {
    let scale = r.iter().map(|m| m[0] + m[1] + m[2]).sum::<f64>() / (3 * r.len()) as f64 / mean;
    let mut sum = 0.0;
    for (a, b) in x.iter().zip(r) {
        for k in 0..3 {
            let (a, b) = (a[k] / scale, b[k] / scale);
            sum += (a - b) * (a - b) / (b * b + 1e-4);
        }
    }
    sum / (3 * x.len()) as f64
}

/// Renders of each scene in the unused-feature comparison.
const FEATURE_RUNS: usize = 5;

/// Median and spread (half the range) of the seconds of `FEATURE_RUNS` renders of each of
/// `scenes`, run alternately so that a slow spell of the machine hits both.
fn feature_costs(scenes: &[&RenderParams], spectral: &SpectralSpec, spp: u32) -> Vec<(f64, f64)> {
    let mut seconds = vec![Vec::new(); scenes.len()];
    for _ in 0..FEATURE_RUNS {
        for (p, s) in scenes.iter().zip(&mut seconds) {
            s.push(render(p, spectral, spp, 1).2);
        }
    }
    seconds
        .into_iter()
        .map(|mut s| {
            s.sort_by(f64::total_cmp);
            (s[s.len() / 2], (s[s.len() - 1] - s[0]) / 2.0)
        })
        .collect()
}

/// The mean of Mitsuba 3's image of the scene (its units), the scale of the issue's figures.
const MITSUBA_MEAN: f64 = 0.123;

fn main() {
    let (spp, ref_spp, res) = (env("BENCH_SPP", 1024), env("BENCH_REF_SPP", 4096), env("BENCH_RES", 256));
    let only = std::env::var("BENCH_REPR").unwrap_or_else(|_| "all".into());
    let p = params(res);
    println!("Cornell box {res}×{res}, max depth {}, RR from {}, {} threads; test {spp} spp, reference {ref_spp} spp", p.render.max_depth, p.render.rr_depth, rayon::current_num_threads());
    println!("| representation | spp | seconds | Mpaths/s | Mrays/s | rays/path | relMSE | relMSE × s | relMSE, m = 0.123 | × s | invalid |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let all = [("bins", "16 bins 400–700 nm", SpectralSpec::Bins { count: 16, lo_nm: 400.0, hi_nm: 700.0 }), ("hero", "hero ×4, visible pdf", SpectralSpec::Hero(WavelengthSampler::Visible))];
    for (_, name, spectral) in all.into_iter().filter(|(key, ..)| only == "all" || only == *key) {
        let reference = reference(&p, &spectral, ref_spp);
        let (image, c, s) = render(&p, &spectral, spp, 1);
        let [unit, issue] = [1.0, MITSUBA_MEAN].map(|m| rel_mse(&image, &reference, m) / (1.0 + spp as f64 / ref_spp as f64));
        println!(
            "| {name} | {spp} | {s:.2} | {:.2} | {:.2} | {:.2} | {unit:.3e} | {:.4} | {issue:.3e} | {:.4} | {} |",
            c.paths as f64 / s / 1e6,
            c.rays as f64 / s / 1e6,
            c.rays as f64 / c.paths as f64,
            unit * s,
            issue * s,
            c.invalid
        );
    }

    let feature_spp = env("BENCH_FEATURE_SPP", 64);
    let mut unused_glass = p.clone();
    let bk7 = Ior::Dispersive(Dispersion::Sellmeier(SellmeierSpec::Preset(Preset::Bk7)));
    unused_glass.materials.insert("unused_glass".into(), Material::Glass { ior: bk7 });
    let bins = SpectralSpec::Bins { count: 16, lo_nm: 400.0, hi_nm: 700.0 };
    let costs = feature_costs(&[&p, &unused_glass], &bins, feature_spp);
    println!();
    println!("Cost of what a scene does not use: {res}×{res}, {feature_spp} spp, 16 bins, median of {FEATURE_RUNS} alternating runs (± half the range)");
    println!("| scene | seconds | ratio to the plain box |");
    println!("|---|---|---|");
    let base = costs[0].0;
    for (what, (median, spread)) in ["Cornell box", "Cornell box + unused dispersive glass declared"].iter().zip(&costs) {
        println!("| {what} | {median:.3} ± {spread:.3} | {:.3} |", median / base);
    }
}
