//! End to end through the `photomatch` binary: CIEDE2000 per chart patch through the
//! calibration's camera-to-XYZ matrix. A chart scene rendered through the true camera (the
//! Nikon D5100) is the "photo"; a second manifest calibrates the camera from synthetic chart
//! photographs of that camera (the prior without it), renders the same scene through the
//! calibrated curves and compares. Its 24 patches get a ΔE00 each, well within the study's
//! target (mean ≤ 2); a photo of the scene under another lamp (D65 for A) is told apart.
//! Files are found through `run --json`, which names each stage's outputs.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn photomatch(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_photomatch")).current_dir(dir).env_remove("RUST_LOG").env_remove("PHOTOMATCH_CACHE").args(args).output().unwrap()
}

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data");
const TRUE_CAMERA: &str = "rawtoaces_nikon_d5100.csv";

/// The chart head-on under a large area lamp of spectrum `lamp`, through `camera`, with `more`.
fn manifest(lamp: &str, camera: &str, more: &str) -> String {
    format!(
        "version: 1
spectra:
  A: {{cie: A}}
  D65: {{cie: D65}}
camera: {camera}
scene:
  units: millimetres
  materials:
    white: {{lambertian: {{reflectance: 0.8}}}}
  objects:
    - name: lamp
      shape: {{quad: {{corners: [[-2000, -2000, -1000], [2000, -2000, -1000], [2000, 2000, -1000], [-2000, 2000, -1000]]}}}}
      material: white
      emission: {{spectrum: {lamp}, quantity: radiance, scale: 0.01}}
    - name: chart
      chart: {{set: ohta, position: [0, 0, 0], normal: [0, 0, -1], up: [0, 1, 0]}}
  view: {{position: [0, 0, -600], look_at: [0, 0, 0], up: [0, 1, 0], fov_deg: 30}}
render:
  resolution: [96, 72]
  spp: 16
  max_depth: 2
  seed: 0
  spectral: {{bins: {{count: 16, lo_nm: 400, hi_nm: 700}}}}
{more}"
    )
}

const CALIBRATION: &str = "photograph:
  camera: CAMERA
  lamps: [A]
  chart: ohta
  white_level: 0.85
  noise: {shot: 0.002, read: 0.0005}
  response: srgb
  format: png16
  size: [240, 165]
  seed: 3
calibrate:
  photos: photograph
  chart: ohta
  response: {given: srgb}
  basis: {prior: {components: 3, cameras: CAMERAS, exclude: [TRUE]}}
  wavelengths: [400, 720, 10]
";

/// The output `name` of the stage of kind `kind` in `run --json`'s report, at its absolute
/// path, for each such stage.
fn outputs(run: &Output, kind: &str, name: &str) -> Vec<PathBuf> {
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let stages = json["stages"].as_array().unwrap();
    stages
        .iter()
        .filter(|s| s["kind"] == kind)
        .map(|s| PathBuf::from(s["outputs"][name].as_str().unwrap_or_else(|| panic!("{kind}: no {name} in {s}"))))
        .collect()
}

/// Renders the chart under `lamp` through the true camera and leaves the EXR at `photo`.
fn photograph(d: &Path, lamp: &str, photo: &str) {
    std::fs::write(d.join("source.yaml"), manifest(lamp, &format!("{{csv: {{file: {DATA}/cameras/{TRUE_CAMERA}}}}}"), "")).unwrap();
    let run = photomatch(d, &["run", "--json", "--cache", "cache", "--reports", "reports", "source.yaml"]);
    let exr = outputs(&run, "render", "render.exr");
    assert_eq!(exr.len(), 1, "{exr:?}");
    std::fs::copy(&exr[0], d.join(photo)).unwrap();
}

/// The `chart` record of the study's comparison with `photo`.
fn chart_colour(d: &Path, photo: &str) -> serde_json::Value {
    let calibration =
        CALIBRATION.replace("CAMERAS", &format!("{DATA}/cameras")).replace("CAMERA", &format!("{DATA}/cameras/{TRUE_CAMERA}")).replace("TRUE", TRUE_CAMERA);
    let compare = format!("{calibration}compare:\n  photo: {photo}\n  metrics: [delta_e2000, relative_mse]\n  lamp: A\n");
    std::fs::write(d.join("study.yaml"), manifest("A", "{from: calibrate}", &compare)).unwrap();
    let run = photomatch(d, &["run", "--json", "--cache", "cache", "--reports", "reports", "study.yaml"]);
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("reports/study/summary.json")).unwrap()).unwrap();
    assert!(summary.to_string().contains("chart.delta_e2000_mean"), "the chart's mean ΔE00 is a metric of the report: {summary:.2000}");
    let comparisons = outputs(&run, "compare", "comparison.json");
    assert_eq!(comparisons.len(), 1);
    let c: serde_json::Value = serde_json::from_slice(&std::fs::read(&comparisons[0]).unwrap()).unwrap();
    assert_eq!(c["photo"], photo);
    c["chart"].clone()
}

#[test]
fn each_chart_patch_gets_a_delta_e_through_the_calibrated_camera() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    photograph(d, "A", "photo_a.exr");
    let chart = chart_colour(d, "photo_a.exr");
    let patches = chart["patches"].as_array().unwrap();
    assert_eq!(patches.len(), 24, "{chart}");
    assert_eq!(patches[12]["patch"], "chart.patch_13");
    let (mean, max) = (chart["mean"].as_f64().unwrap(), chart["max"].as_f64().unwrap());
    // The calibrated camera predicts the true one's colours within the study's target.
    assert!(mean < 2.0 && max < 6.0, "mean {mean}, max {max}: {chart}");
    assert!(mean > 0.0, "a calibrated camera is not the true one");
    assert_eq!(chart["lamp"], "A");
    assert!(chart["matrix"]["chart_delta_e_mean"].as_f64().unwrap() < 3.0);

    // The same chart photographed under D65 while the study renders it under A: the
    // exposure fit cannot hide a colour cast.
    photograph(d, "D65", "photo_d65.exr");
    let cast = chart_colour(d, "photo_d65.exr");
    let cast_mean = cast["mean"].as_f64().unwrap();
    eprintln!("chart ΔE00 through the calibrated camera: mean {mean:.3}, max {max:.3}; photo under D65: mean {cast_mean:.3}");
    assert!(cast_mean > 5.0 * mean.max(1.0), "a D65 photo of an A scene: mean ΔE00 {cast_mean} against {mean}");
}
