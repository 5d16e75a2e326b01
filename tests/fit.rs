//! End to end through the `photomatch` binary: the Cornell box with glossy (Phong) blocks
//! of exponent 100, rendered at 16×16 pixels and 1024 spp by `photomatch run`, is the "photo" (its
//! render EXR, taken from the cache) of a second manifest that sweeps the blocks' exponent
//! over a log range around it, compares each render with the photo and fits the exponent
//! by the relative MSE over the blocks. The report's `summary.json` carries the fit: its best
//! grid point is the photo's exponent, the refined best and its interval lie between the
//! neighbouring grid points, and the report page shows the fit's plot.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn photomatch(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_photomatch")).current_dir(dir).env_remove("RUST_LOG").env_remove("PHOTOMATCH_CACHE").args(args).output().unwrap()
}

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// experiments/cornell_box.yaml at 16×16, 1024 spp (so that the model's error, not the
/// Monte Carlo noise, decides the metric), glossy blocks of `exponent`, its data
/// paths made absolute, with `more` appended.
fn manifest(exponent: u32, more: &str) -> String {
    let text = std::fs::read_to_string(format!("{ROOT}/experiments/cornell_box.yaml")).unwrap();
    let replaced = text
        .replace("../data/", &format!("{ROOT}/data/"))
        .replace("resolution: [256, 256]", "resolution: [16, 16]")
        .replace("spp: 256", "spp: 1024")
        .replace(
            "    green: {lambertian: {reflectance: green}}\n",
            &format!("    green: {{lambertian: {{reflectance: green}}}}\n    glossy: {{phong: {{diffuse: 0.3, specular: 0.6, exponent: {exponent}}}}}\n"),
        )
        .replace("objects: [short_block, tall_block]}}\n      material: white", "objects: [short_block, tall_block]}}\n      material: glossy");
    assert!(replaced.contains("resolution: [16, 16]") && replaced.contains("material: glossy") && replaced.contains("exponent:"), "cornell_box.yaml changed");
    format!("{replaced}{more}")
}

#[test]
fn a_sweep_compared_with_a_photo_of_one_of_its_points_fits_that_point() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("photo_source.yaml"), manifest(100, "")).unwrap();
    let out = photomatch(d, &["run", "--cache", "cache_photo", "--reports", "reports", "photo_source.yaml"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // The render EXR is the one cached object with OpenEXR's magic number.
    let files = walkdir::WalkDir::new(d.join("cache_photo/objects")).into_iter().map(|e| e.unwrap()).filter(|e| e.file_type().is_file());
    let exrs: Vec<PathBuf> = files.map(|e| e.into_path()).filter(|p| std::fs::read(p).unwrap().starts_with(&[0x76, 0x2f, 0x31, 0x01])).collect();
    assert_eq!(exrs.len(), 1, "{exrs:?}");
    std::fs::copy(&exrs[0], d.join("photo.exr")).unwrap();

    let sweep = "compare:\n  photo: photo.exr\n  regions: [{object: blocks}]\n  metrics: [relative_mse, rmse]\nsweep:\n  scene.materials.glossy.phong.exponent: {from: 10, to: 1000, steps: 5, scale: log}\n  render.seed: [1]\nfit:\n  parameter: scene.materials.glossy.phong.exponent\n  metric: compare.blocks.relative_mse\n";
    std::fs::write(d.join("swept.yaml"), manifest(30, sweep)).unwrap();
    let out = photomatch(d, &["run", "--cache", "cache", "--reports", "reports", "swept.yaml"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("reports/swept/summary.json")).unwrap()).unwrap();
    let fit = &summary["fit"];
    eprintln!("{}", serde_json::to_string_pretty(fit).unwrap());
    assert_eq!(
        (fit["parameter"].as_str(), fit["metric"].as_str(), fit["chosen_by"].as_str()),
        (Some("scene.materials.glossy.phong.exponent"), Some("compare.blocks.relative_mse"), Some("manifest"))
    );
    assert_eq!(fit["grid"].as_array().unwrap().len(), 5);
    assert_eq!(fit["fitted"]["curve"]["spacing"], "log");
    assert_eq!(fit["fitted"]["curve"]["grid_best"], 100.0, "the photo's exponent is the best grid point");
    let (best, low, high) = (fit["best"].as_f64().unwrap(), fit["uncertainty"]["low"].as_f64().unwrap(), fit["uncertainty"]["high"].as_f64().unwrap());
    let neighbours = 10f64.powf(1.5)..=10f64.powf(2.5);
    assert!(neighbours.contains(&best) && low <= best && best <= high && neighbours.contains(&low) && neighbours.contains(&high), "{low} ≤ {best} ≤ {high}");
    assert!(low < high, "the renders' noise gives the interval a width");
    assert!(fit["truth"].is_null(), "no stage knows the truth here");
    let html = std::fs::read_to_string(d.join("reports/swept/report.html")).unwrap();
    for text in [
        "<h3 id=\"fit\">Fit</h3>",
        "Fitted by compare.blocks.relative_mse: scene.materials.glossy.phong.exponent = ",
        "refined best",
        "68 % interval from Monte Carlo noise",
    ] {
        assert!(html.contains(text), "{text} missing from the report");
    }
}
