//! End to end through the `photomatch` binary: a tiny convergence study of the Cornell box
//! runs, its tables, plots and JSON reach the report, and a rerun is fully cached.

use std::path::Path;
use std::process::{Command, Output};

fn photomatch(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_photomatch")).current_dir(dir).env_remove("RUST_LOG").env_remove("PHOTOMATCH_CACHE").args(args).output().unwrap()
}

fn study() -> String {
    format!(
        "version: 1
convergence:
  scenes: [{{manifest: {}/experiments/cornell_box.yaml, resolution: [8, 8]}}]
  max_spp: 8
  baseline: {{spectral: {{bins: {{count: 9, lo_nm: 400, hi_nm: 700}}}}, sampler: sobol, strategy: mis, max_depth: 4, rr_depth: 3}}
  reference: {{spp: 128, spectral: {{hero: visible}}, max_depth: 16}}
  vary: {{sampler: [independent], max_depth: [1]}}
",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn a_tiny_study_reaches_the_report_and_reruns_from_the_cache() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("c.yaml"), study()).unwrap();
    let out = photomatch(dir.path(), &["--cache", "cache", "run", "--json", "c.yaml"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let run: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(run["ran"], 3, "reference, study and report: {run}");
    let html = std::fs::read_to_string(dir.path().join("reports/c/report.html")).unwrap();
    assert!(html.contains("<table class=\"convergence\">") && html.contains("<table class=\"convergence-spectral\">"), "the report lacks the study's tables");
    assert!(html.contains("relative MSE against samples per pixel") && html.contains("relative MSE against wall time"), "the report lacks the plots");
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("reports/c/summary.json")).unwrap()).unwrap();
    let stage = summary["stages"].as_array().unwrap().iter().find(|s| s["kind"] == "convergence").unwrap();
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("cache").join(stage["outputs"]["report/convergence.json"].as_str().unwrap())).unwrap()).unwrap();
    let configurations = json["configurations"].as_array().unwrap();
    assert_eq!(configurations.len(), 3, "{json}");
    assert_eq!(configurations[0]["snapshots"].as_array().unwrap().iter().map(|s| s["spp"].as_u64().unwrap()).collect::<Vec<_>>(), [1, 2, 4, 8]);
    // Depth 1 sees only the lamp: its floor is most of the image's energy.
    assert!(configurations[2]["fit"]["bias"].as_f64().unwrap() > 0.1, "{}", configurations[2]);
    let again = photomatch(dir.path(), &["--cache", "cache", "run", "--json", "c.yaml"]);
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    let rerun: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!((rerun["ran"].as_u64(), rerun["cached"].as_u64()), (Some(0), Some(3)), "{rerun}");
}

#[test]
fn changing_a_configuration_does_not_rerender_the_reference() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("c.yaml"), study()).unwrap();
    assert!(photomatch(dir.path(), &["--cache", "cache", "run", "c.yaml"]).status.success());
    std::fs::write(dir.path().join("c.yaml"), study().replace("max_depth: [1]", "max_depth: [2]")).unwrap();
    let out = photomatch(dir.path(), &["--cache", "cache", "run", "--json", "c.yaml"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let run: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((run["ran"].as_u64(), run["cached"].as_u64()), (Some(2), Some(1)), "the study and the report rerun, the reference is cached: {run}");
}

#[test]
fn validate_points_at_the_section_s_problems() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.yaml"), study().replace("max_spp: 8", "max_spp: 6")).unwrap();
    let out = photomatch(dir.path(), &["validate", "bad.yaml"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.yaml:4:12: error: convergence: max_spp 6; use a power of two"), "{err}");
}
