//! End to end through the `photomatch` binary: when a stage fails, the report is still
//! written, names the failed stage with its error and the stage skipped because of it, shows
//! the stage that finished, and the command exits non-zero and says where the report is.

use std::path::Path;
use std::process::{Command, Output};

fn photomatch(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_photomatch")).current_dir(dir).env_remove("RUST_LOG").env_remove("PHOTOMATCH_CACHE").args(args).output().unwrap()
}

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data");

/// A small photograph (finishes), a calibration from `broken.png` (fails when it reads the
/// file: the file exists, so the manifest is valid) and a render through the calibrated
/// camera (skipped).
fn manifest() -> String {
    format!(
        "version: 1
spectra:
  A: {{cie: A}}
  white: {{csv: {{file: {DATA}/cornell_box/reflectance_4nm.csv, column: white, outside: hold, reflectance: true}}}}
  lamp: {{csv: {{file: {DATA}/cornell_box/light_emission.csv, column: emission, outside: zero}}}}
photograph:
  camera: {DATA}/cameras/rawtoaces_nikon_d5100.csv
  lamps: [A]
  response: srgb
  format: png8
  size: [120, 83]
calibrate:
  photos: {{files: [{{file: broken.png, lamp: A, corners: [[10, 10], [110, 10], [110, 73], [10, 73]]}}]}}
  response: {{given: srgb}}
  basis: {{boxes: {{n: 9}}}}
camera: {{from: calibrate}}
scene:
  units: millimetres
  materials:
    white: {{lambertian: {{reflectance: white}}}}
  objects:
    - {{shape: {{mesh: {{file: {DATA}/cornell_box/cornell_box.obj, objects: [floor]}}}}, material: white}}
    - shape: {{mesh: {{file: {DATA}/cornell_box/cornell_box.obj, objects: [light]}}}}
      material: white
      emission: {{spectrum: lamp, quantity: radiance, scale: 1.0, two_sided: false}}
  view: {{position: [278, 273, -800], direction: [0, 0, 1], up: [0, 1, 0], focal_length_mm: 35, film_mm: 25}}
render:
  resolution: [4, 4]
  spp: 1
  spectral: {{bins: {{count: 4, lo_nm: 400, hi_nm: 700}}}}
"
    )
}

#[test]
fn a_failed_stage_still_gets_a_report_that_says_what_failed_and_why() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("p.yaml"), manifest()).unwrap();
    std::fs::write(dir.path().join("broken.png"), "not a PNG").unwrap();
    let out = photomatch(dir.path(), &["--cache", "cache", "run", "--json", "p.yaml"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("FAILED  p/calibrate: ") && stderr.contains("report: reports/p/report.html (partial: 1 of 3 stages failed, 1 skipped)\n"), "{stderr}");
    let run: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((&run["ran"], &run["failed"], &run["skipped"]), (&2.into(), &1.into(), &1.into()), "{run}");
    assert_eq!(run["reports"][0]["incomplete"], "1 of 3 stages failed, 1 skipped");

    let html = std::fs::read_to_string(dir.path().join("reports/p/report.html")).unwrap();
    let headline = html.find("<h2>1 of 3 stages failed, 1 skipped</h2>").expect("the headline");
    assert!(headline < html.find("<h2>Verdict</h2>").unwrap(), "the failures are at the top");
    for expected in [
        "<strong>p&#x2f;calibrate</strong> (calibrate) failed:",
        "broken.png is not a readable PNG",
        "Log: <code>logs&#x2f;",
        "<strong>p&#x2f;render</strong> (render) was skipped because <strong>p&#x2f;calibrate</strong> failed.",
    ] {
        assert!(html.contains(expected), "{expected} missing from the report:\n{html}");
    }
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("reports/p/summary.json")).unwrap()).unwrap();
    let stages = summary["stages"].as_array().unwrap();
    let photograph = stages.iter().find(|s| s["kind"] == "photograph").unwrap();
    assert!(photograph.get("failure").is_none() && photograph["key"].as_str().unwrap().len() == 64, "the stage that finished is shown as usual: {photograph}");
    let log = stages.iter().find(|s| s["kind"] == "calibrate").unwrap()["failure"]["failed"]["log"].as_str().unwrap().to_string();
    assert!(std::fs::read_to_string(dir.path().join("cache").join(&log)).unwrap().contains("broken.png"), "the log is where the report says, in the cache");

    // The same failure again: the calibration reruns (a failure is not cached) and fails
    // the same way, so the partial report is reused.
    let again = photomatch(dir.path(), &["--cache", "cache", "run", "--json", "p.yaml"]);
    assert_eq!(again.status.code(), Some(1));
    let again: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!((&again["cached"], &again["failed"]), (&2.into(), &1.into()), "{again}");
}
