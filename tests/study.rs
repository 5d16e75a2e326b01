//! End to end through the `photomatch` binary: the shipped study `experiments/photo_match.yaml`
//! at reduced size (a 96 × 64 image, few samples, three exponents around the truth), run by
//! `photomatch run`. The scene photograph is an 8-bit PNG of the render's size; the truth is
//! an output of the photograph stage only; the ball's relative MSE is lowest at the
//! exponent nearest the truth; a second run finds everything cached.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn photomatch(dir: &Path, args: &[&str]) -> Output {
    let out =
        Command::new(env!("CARGO_BIN_EXE_photomatch")).current_dir(dir).env_remove("RUST_LOG").env_remove("PHOTOMATCH_CACHE").args(args).output().unwrap();
    assert!(out.status.success(), "photomatch {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    out
}

/// The shipped study with each `(from, to)` replaced (each must be found) and its data
/// paths made absolute.
fn reduced() -> String {
    let mut text = std::fs::read_to_string(format!("{ROOT}/experiments/photo_match.yaml")).unwrap().replace("../data/", &format!("{ROOT}/data/"));
    for (from, to) in [
        ("resolution: [240, 160]", "resolution: [96, 64]"),
        ("  spp: 64\n", "  spp: 8\n"),
        ("    spp: 512\n", "    spp: 64\n"),
        ("size: [480, 330]", "size: [240, 165]"),
        ("scene.materials.ball.phong.exponent: {from: 30, to: 1000, steps: 9, scale: log}", "scene.materials.ball.phong.exponent: [40, 200, 1000]"),
    ] {
        assert!(text.contains(from), "photo_match.yaml no longer has `{from}`");
        text = text.replacen(from, to, 1);
    }
    text
}

/// Every cache record, parsed.
fn records(cache: &Path) -> Vec<serde_json::Value> {
    let mut files = vec![cache.join("records")];
    let mut out = Vec::new();
    while let Some(path) = files.pop() {
        if path.is_dir() {
            files.extend(std::fs::read_dir(&path).unwrap().map(|e| e.unwrap().path()));
        } else {
            out.push(serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap());
        }
    }
    out
}

/// Where the cache keeps the object of `hash`.
fn object(cache: &Path, hash: &serde_json::Value) -> PathBuf {
    let hash = hash.as_str().unwrap();
    cache.join("objects").join(&hash[..2]).join(&hash[2..])
}

#[test]
fn the_reduced_study_recovers_the_neighbourhood_of_the_true_exponent() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("study.yaml"), reduced()).unwrap();
    let first: serde_json::Value =
        serde_json::from_slice(&photomatch(d, &["run", "--json", "--cache", "cache", "--reports", "reports", "study.yaml"]).stdout).unwrap();
    assert_eq!(first["failed"], 0, "{first}");

    let records = records(&d.join("cache"));
    let with_truth: Vec<&str> = records.iter().filter(|r| r["outputs"].get("truth.json").is_some()).map(|r| r["kind"].as_str().unwrap()).collect();
    assert_eq!(with_truth, ["photograph_scene"], "only the photograph stage writes the truth");
    let photo = records.iter().find(|r| r["kind"] == "photograph_scene").unwrap();
    let truth: serde_json::Value = serde_json::from_slice(&std::fs::read(object(&d.join("cache"), &photo["outputs"]["truth.json"])).unwrap()).unwrap();
    assert_eq!(truth["parameters"]["scene.materials.ball.phong.exponent"], 180);
    assert_eq!(truth["camera"], "rawtoaces_nikon_d5100");
    // The cache keeps objects without extensions: the format is the content's.
    let png = image::ImageReader::open(object(&d.join("cache"), &photo["outputs"]["scene.png"])).unwrap().with_guessed_format().unwrap();
    assert_eq!(png.format(), Some(image::ImageFormat::Png));
    let png = png.decode().unwrap();
    assert_eq!((png.color(), png.width(), png.height()), (image::ColorType::Rgb8, 96, 64));

    let csv = std::fs::read_to_string(d.join("reports/study/sweep.csv")).unwrap();
    let mut rows = csv.lines().map(|l| l.split(',').map(str::to_string).collect::<Vec<_>>());
    let header = rows.next().unwrap();
    let column = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    let (exponent, ball) = (column("scene.materials.ball.phong.exponent"), column("compare.ball.relative_mse"));
    let table: Vec<(f64, f64)> = rows.map(|r| (r[exponent].parse().unwrap(), r[ball].parse().unwrap())).collect();
    let best = table.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    // Every point compares the chart's 24 patches in colour through the calibrated camera.
    let chart = column("compare.chart.delta_e2000_mean");
    let csv_rows: Vec<Vec<String>> = csv.lines().skip(1).map(|l| l.split(',').map(str::to_string).collect()).collect();
    for r in &csv_rows {
        let de: f64 = r[chart].parse().unwrap();
        assert!(de > 0.0 && de < 3.0, "mean ΔE00 of the chart {de} at the reduced size");
    }
    assert_eq!(best.0, 200.0, "the ball's relative MSE is lowest at the exponent nearest the truth 180: {table:?}");

    let second: serde_json::Value =
        serde_json::from_slice(&photomatch(d, &["run", "--json", "--cache", "cache", "--reports", "reports", "study.yaml"]).stdout).unwrap();
    assert_eq!((second["ran"].as_u64(), second["cached"].as_u64(), second["failed"].as_u64()), (Some(0), first["ran"].as_u64(), Some(0)), "{second}");
}
