//! Cornell box benchmark (issue 4): 256×256, max depth 8, the scene of
//! `experiments/cornell_box.yaml`, for box bins and hero wavelengths. Prints rays/s,
//! paths/s and relMSE × seconds against a converged reference of the same representation.
//!
//! relMSE = mean over pixels and camera channels of (x − r)² / (r² + ε), ε = 1e-4, with the
//! image scaled so that the reference's mean camera value is 1 (Mitsuba's definition with a
//! stated scale). Since relMSE ∝ 1/spp and time ∝ spp, relMSE × seconds does not depend on
//! the sample count; the reference's own noise (spp_ref/spp_test times smaller) is
//! subtracted from the measured relMSE.
//!
//! Environment: `BENCH_SPP` (default 16), `BENCH_REF_SPP` (default 256), `BENCH_RES` (256).

use std::path::Path;
use std::time::Instant;

use photomatch::manifest::Manifest;
use photomatch::manifest::render::SpectralSpec;
use photomatch::render::film::{Film, Sampling};
use photomatch::render::image::render_image;
use photomatch::render::integrator::{Counters, Transport};
use photomatch::render::sensor::{self, CHANNELS};
use photomatch::spectrum::WavelengthSampler;
use photomatch::stages::render::{RenderParams, build_camera, build_scene, representation};

fn env(name: &str, default: u32) -> u32 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn params(res: u32) -> RenderParams {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments"));
    let text = std::fs::read_to_string(dir.join("cornell_box.yaml")).expect("experiments/cornell_box.yaml");
    let mut manifest: Manifest = serde_saphyr::from_str(&text).expect("the experiment parses");
    manifest.render.as_mut().expect("has render:").resolution = [res, res];
    let mut builder = photomatch::dag::PlanBuilder::default();
    photomatch::stages::plan(&manifest, dir, "cornell_box", &mut builder).expect("the experiment plans");
    let node = builder.nodes().iter().find(|n| n.stage.kind() == "render").expect("a render stage");
    serde_json::from_value(node.stage.params()).expect("render params")
}

fn render(p: &RenderParams, spectral: &SpectralSpec, spp: u32, seed: u32) -> (Film<CHANNELS>, Counters, f64) {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments"));
    let scene = build_scene(p, dir).expect("scene");
    let camera = build_camera(p).expect("camera");
    let t = Transport { max_depth: p.render.max_depth, rr_depth: p.render.rr_depth, strategy: p.render.strategy };
    let start = Instant::now();
    let (film, c) = render_image(&scene, &camera, representation(spectral).expect("repr"), sensor::responses(p.sensitivities.as_ref().expect("the Cornell camera is a CSV"), p.render.observer), Sampling { spp, seed }, t, &|_| {})
        .expect("render");
    (film, c, start.elapsed().as_secs_f64())
}

fn rel_mse(x: &Film<CHANNELS>, r: &Film<CHANNELS>) -> f64 {
    let scale = r.mean.iter().map(|m| m[0] + m[1] + m[2]).sum::<f64>() / (3 * r.mean.len()) as f64;
    let mut sum = 0.0;
    for (a, b) in x.mean.iter().zip(&r.mean) {
        for k in 0..3 {
            let (a, b) = (a[k] / scale, b[k] / scale);
            sum += (a - b) * (a - b) / (b * b + 1e-4);
        }
    }
    sum / (3 * x.mean.len()) as f64
}

fn main() {
    let (spp, ref_spp, res) = (env("BENCH_SPP", 16), env("BENCH_REF_SPP", 256), env("BENCH_RES", 256));
    let p = params(res);
    println!("Cornell box {res}×{res}, max depth {}, RR from {}, {} threads; test {spp} spp, reference {ref_spp} spp", p.render.max_depth, p.render.rr_depth, rayon::current_num_threads());
    println!("| representation | spp | seconds | Mpaths/s | Mrays/s | rays/path | relMSE | relMSE × s | invalid |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (name, spectral) in [("16 bins 400–700 nm", SpectralSpec::Bins { count: 16, lo_nm: 400.0, hi_nm: 700.0 }), ("hero ×4, visible pdf", SpectralSpec::Hero(WavelengthSampler::Visible))] {
        let (reference, _, _) = render(&p, &spectral, ref_spp, 1_000_003);
        let (film, c, s) = render(&p, &spectral, spp, 1);
        let measured = rel_mse(&film, &reference);
        let corrected = measured / (1.0 + spp as f64 / ref_spp as f64);
        println!(
            "| {name} | {spp} | {s:.2} | {:.2} | {:.2} | {:.2} | {corrected:.3e} | {:.4} | {} |",
            c.paths as f64 / s / 1e6,
            c.rays as f64 / s / 1e6,
            c.rays as f64 / c.paths as f64,
            corrected * s,
            c.invalid
        );
    }
}
