//! End to end through the `photomatch` binary: a synthetic chart photograph, the camera
//! calibrated from it, and the Cornell box rendered through the calibrated camera
//! (`camera: {from: calibrate}`) agrees in colour with the same render through the true
//! camera.

use std::path::Path;
use std::process::{Command, Output};

fn photomatch(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_photomatch")).current_dir(dir).env_remove("RUST_LOG").env_remove("PHOTOMATCH_CACHE").args(args).output().unwrap()
}

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data");
const TRUE_CAMERA: &str = "rawtoaces_nikon_d5100.csv";

/// The Cornell box at 24×24 pixels, 16 spp, with the given `camera:` section, plus the
/// photograph/calibrate sections when `calibrated`.
fn manifest(camera: &str, calibrated: bool) -> String {
    let calibration = if calibrated {
        format!(
            "photograph:
  camera: {DATA}/cameras/{TRUE_CAMERA}
  lamps: [A, D65]
  chart: ohta
  white_level: 0.85
  noise: {{shot: 0.002, read: 0.0005}}
  response: srgb
  format: png16
  size: [240, 165]
  seed: 3
calibrate:
  photos: photograph
  chart: ohta
  response: {{greys: {{order: 5}}}}
  basis: {{prior: {{components: 2, cameras: {DATA}/cameras, exclude: [{TRUE_CAMERA}]}}}}
  wavelengths: [400, 720, 10]
"
        )
    } else {
        String::new()
    };
    format!(
        "version: 1
spectra:
  A: {{cie: A}}
  D65: {{cie: D65}}
  white: {{csv: {{file: {DATA}/cornell_box/reflectance_4nm.csv, column: white, outside: hold, reflectance: true}}}}
  red: {{csv: {{file: {DATA}/cornell_box/reflectance_4nm.csv, column: red, outside: hold, reflectance: true}}}}
  green: {{csv: {{file: {DATA}/cornell_box/reflectance_4nm.csv, column: green, outside: hold, reflectance: true}}}}
  lamp: {{csv: {{file: {DATA}/cornell_box/light_emission.csv, column: emission, outside: zero}}}}
camera: {camera}
{calibration}scene:
  units: millimetres
  materials:
    white: {{lambertian: {{reflectance: white}}}}
    red: {{lambertian: {{reflectance: red}}}}
    green: {{lambertian: {{reflectance: green}}}}
  objects:
    - {{shape: {{mesh: {{file: {DATA}/cornell_box/cornell_box.obj, objects: [floor, ceiling, back_wall, short_block, tall_block]}}}}, material: white}}
    - {{shape: {{mesh: {{file: {DATA}/cornell_box/cornell_box.obj, objects: [right_wall]}}}}, material: green}}
    - {{shape: {{mesh: {{file: {DATA}/cornell_box/cornell_box.obj, objects: [left_wall]}}}}, material: red}}
    - shape: {{mesh: {{file: {DATA}/cornell_box/cornell_box.obj, objects: [light]}}}}
      material: white
      emission: {{spectrum: lamp, quantity: radiance, scale: 1.0, two_sided: false}}
      transform: {{translate: [0, -0.1, 0]}}
  view: {{position: [278, 273, -800], direction: [0, 0, 1], up: [0, 1, 0], focal_length_mm: 35, film_mm: 25}}
render:
  resolution: [24, 24]
  spp: 16
  max_depth: 8
  seed: 0
  spectral: {{bins: {{count: 16, lo_nm: 400, hi_nm: 700}}}}
"
    )
}

/// The render stage's mean camera R, G, B from an experiment's `summary.json`.
fn mean_rgb(dir: &Path, experiment: &str) -> [f64; 3] {
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join(format!("reports/{experiment}/summary.json"))).unwrap()).unwrap();
    let render = summary["stages"].as_array().unwrap().iter().find(|s| s["kind"] == "render").expect("a render stage");
    let metric = |name: &str| -> f64 {
        let pair = render["metrics"].as_array().unwrap().iter().find(|m| m[0] == name).unwrap_or_else(|| panic!("no {name} in {render}"));
        pair[1].as_str().unwrap().parse().unwrap()
    };
    [metric("mean_camera_r"), metric("mean_camera_g"), metric("mean_camera_b")]
}

#[test]
fn the_calibrated_camera_renders_the_colours_of_the_true_one() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("truth.yaml"), manifest(&format!("{{csv: {{file: {DATA}/cameras/{TRUE_CAMERA}}}}}"), false)).unwrap();
    std::fs::write(dir.path().join("calibrated.yaml"), manifest("{from: calibrate}", true)).unwrap();
    let out = photomatch(dir.path(), &["--cache", "cache", "run", "--json", "truth.yaml", "calibrated.yaml"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (truth, fitted) = (mean_rgb(dir.path(), "truth"), mean_rgb(dir.path(), "calibrated"));
    // The fitted curves carry an unknown overall scale, so compare chromaticity: R/G and B/G.
    // Same seed and scene, so sampling noise is common to both and cancels; what is left is
    // the calibration's colour-prediction error, 1-2% for this camera and noise (issue 5).
    for (c, name) in [(0, "R/G"), (2, "B/G")] {
        let (t, f) = (truth[c] / truth[1], fitted[c] / fitted[1]);
        eprintln!("{name}: calibrated {f:.4}, true {t:.4}");
        assert!((f / t - 1.0).abs() < 0.02, "{name}: calibrated {f:.4} vs true {t:.4} ({truth:?} vs {fitted:?})");
    }
}

#[test]
fn from_calibrate_without_a_calibrate_section_is_a_located_error() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.yaml"), manifest("{from: calibrate}", false)).unwrap();
    let out = photomatch(dir.path(), &["validate", "m.yaml"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("m.yaml:") && err.contains("needs a `calibrate:` section"), "{err}");
}
