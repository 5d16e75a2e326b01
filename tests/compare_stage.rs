//! End to end through the `photomatch` binary: the Cornell box rendered at 16×16 pixels and
//! 64 spp by `photomatch run`; its render EXR, taken from the cache, is then the "photo" of
//! a second manifest that renders the same box with other seeds (a sweep over
//! `render.seed`) and compares each render with it in a `compare:` section. Each sweep point
//! gets its compare stage, whose comparison.json says the render matches the photo within
//! noise at exposure ≈ 1, whose metrics are columns of the sweep table, and whose figures
//! and metrics table are in the report. A photo of the wrong size and an unknown object are
//! refused by `validate`, at their place in the manifest.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn photomatch(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_photomatch")).current_dir(dir).env_remove("RUST_LOG").env_remove("PHOTOMATCH_CACHE").args(args).output().unwrap()
}

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// experiments/cornell_box.yaml at 16×16, 64 spp, its data paths made absolute, with `more`
/// appended.
fn manifest(more: &str) -> String {
    let text = std::fs::read_to_string(format!("{ROOT}/experiments/cornell_box.yaml")).unwrap();
    let replaced = text.replace("../data/", &format!("{ROOT}/data/")).replace("resolution: [256, 256]", "resolution: [16, 16]").replace("spp: 256", "spp: 64");
    assert!(replaced.contains("resolution: [16, 16]") && replaced.contains("spp: 64"), "cornell_box.yaml changed its render section");
    format!("{replaced}{more}")
}

/// Every file of `cache/objects` that starts with `magic`.
fn objects(cache: &Path, magic: &[u8]) -> Vec<PathBuf> {
    walk(&cache.join("objects")).into_iter().filter(|p| std::fs::read(p).unwrap().starts_with(magic)).collect()
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() { files.extend(walk(&path)) } else { files.push(path) }
    }
    files
}

/// The outputs named `name` of the cache's records of stage kind `kind`, parsed.
fn outputs(cache: &Path, kind: &str, name: &str) -> Vec<serde_json::Value> {
    walk(&cache.join("records"))
        .into_iter()
        .map(|p| serde_json::from_slice::<serde_json::Value>(&std::fs::read(p).unwrap()).unwrap())
        .filter(|r| r["kind"] == kind)
        .map(|r| {
            let hash = r["outputs"][name].as_str().unwrap().to_string();
            serde_json::from_slice(&std::fs::read(cache.join("objects").join(&hash[..2]).join(&hash[2..])).unwrap()).unwrap()
        })
        .collect()
}

#[test]
fn a_sweep_compares_each_render_with_the_photo_and_reports_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("photo_source.yaml"), manifest("")).unwrap();
    let out = photomatch(d, &["run", "--cache", "cache_photo", "--reports", "reports", "photo_source.yaml"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let exrs = objects(&d.join("cache_photo"), &[0x76, 0x2f, 0x31, 0x01]);
    assert_eq!(exrs.len(), 1, "{exrs:?}");
    std::fs::copy(&exrs[0], d.join("photo.exr")).unwrap();

    let compare = "compare:\n  photo: photo.exr\n  regions:\n    - {name: left wall, rect: [2, 2, 10, 14]}\nsweep:\n  render.seed: [1, 2]\n";
    std::fs::write(d.join("matched.yaml"), manifest(compare)).unwrap();
    let out = photomatch(d, &["run", "--cache", "cache", "--reports", "reports", "matched.yaml"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let comparisons = outputs(&d.join("cache"), "compare", "comparison.json");
    assert_eq!(comparisons.len(), 2, "one compare stage per sweep point");
    for c in &comparisons {
        let scale = c["exposure"]["scale"].as_f64().unwrap();
        assert!((scale - 1.0).abs() < 0.05, "another seed of the same render needs no exposure: {scale}");
        let regions: Vec<&str> = c["camera"]["regions"].as_array().unwrap().iter().map(|r| r["region"].as_str().unwrap()).collect();
        assert_eq!(regions, ["image", "left wall"]);
        assert_eq!(c["camera"]["regions"][1]["pixels"], 96);
        // The luminance has both renders' variances: another seed is within noise.
        assert_eq!(c["beyond_noise"], false, "{}", c["luminance"]);
        assert!(c["definitions"]["relative_mse"]["window"].as_str().unwrap().contains("ε_c = 0.01"));
    }
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("reports/matched/summary.json")).unwrap()).unwrap();
    let text = summary.to_string();
    for column in ["compare.image.relative_mse", "compare.left wall.ssim", "compare.exposure"] {
        assert!(text.contains(column), "the sweep table has {column}: {text:.2000}");
    }
    let html = std::fs::read_to_string(d.join("reports/matched/report.html")).unwrap();
    for shown in ["Comparison with the photograph", "Side by side", "Relative difference", "Z map", "Crop left wall", "camera raw, as the render EXR"] {
        assert!(html.contains(shown), "the report shows {shown}");
    }
}

#[test]
fn a_photo_of_the_wrong_size_or_an_unknown_object_is_refused_by_validate() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    image::RgbImage::from_pixel(20, 16, image::Rgb([90, 90, 90])).save(d.join("photo.png")).unwrap();
    std::fs::write(d.join("bad.yaml"), manifest("compare:\n  photo: photo.png\n  regions:\n    - {object: blocs}\n")).unwrap();
    let out = photomatch(d, &["validate", "bad.yaml"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    let lines = manifest("").lines().count();
    assert!(err.contains(&format!("bad.yaml:{}:10: error: the photo is 20×16 pixels but render.resolution is [16, 16]", lines + 2)), "{err}");
    assert!(err.contains(&format!("bad.yaml:{}:16: error: no object \"blocs\" in `scene.objects` (did you mean `blocks`?)", lines + 4)), "{err}");
}
