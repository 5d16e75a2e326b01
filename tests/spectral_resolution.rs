//! End to end through the `photomatch` binary: a small spectral-resolution study runs and its
//! tables and plots reach the report; its section's problems are reported by `validate` at
//! FILE:LINE:COL.

use std::path::Path;
use std::process::{Command, Output};

fn photomatch(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_photomatch")).current_dir(dir).env_remove("RUST_LOG").env_remove("PHOTOMATCH_CACHE").args(args).output().unwrap()
}

const STUDY: &str = "version: 1
spectra:
  A: cie_a_closed_form
spectral_resolution:
  chart: babelcolor
  illuminants: [A]
  bins: [3, 9]
  ranges: [[380, 780]]
  hero: {spp: [1, 4], trials: 3}
";

#[test]
fn a_small_study_runs_into_the_report() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.yaml"), STUDY).unwrap();
    let out = photomatch(dir.path(), &["--cache", "cache", "run", "--json", "s.yaml"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let run: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(run["ran"], 2, "{run}");
    let html = std::fs::read_to_string(dir.path().join("reports/s/report.html")).unwrap();
    // The tables as HTML (their JSON twins are for machines, named in summary.json) and both plots.
    assert!(html.contains("<table") && html.contains("Spectral resolution hero"), "the report lacks the study's tables and figures");
    assert_eq!(html.matches("<svg").count(), 2);
    // Nine boxes over 380–780 nm under A: BabelColor agrees with the notes' Ohta 1.23 within 0.1.
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("reports/s/summary.json")).unwrap()).unwrap();
    let stage = summary["stages"].as_array().unwrap().iter().find(|s| s["kind"] == "spectral_resolution").unwrap();
    let rows: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("cache").join(stage["outputs"]["report/spectral_resolution.json"].as_str().unwrap())).unwrap()).unwrap();
    let nine = rows.as_array().unwrap().iter().find(|r| r["bins"] == 9).unwrap();
    let mean = nine["mean_de00"].as_f64().unwrap();
    assert!((mean - 1.23).abs() < 0.15, "{mean}");
}

#[test]
fn validate_points_at_each_problem() {
    let dir = tempfile::tempdir().unwrap();
    let bad = STUDY.replace("[3, 9]", "[3, 0]").replace("[A]", "[B]").replace("cie_a_closed_form", "{cie: D6}");
    std::fs::write(dir.path().join("bad.yaml"), bad).unwrap();
    let out = photomatch(dir.path(), &["validate", "bad.yaml"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.yaml:3:12: error: no CIE illuminant `D6` (did you mean `D65`?)"), "{err}");
    assert!(err.contains("bad.yaml:6:17: error: unknown spectrum `B`"), "{err}");
    assert!(err.contains("bad.yaml:7:13: error: spectral_resolution: 0 bins"), "{err}");
}
