//! End-to-end tests of the `photomatch` binary: the bad-manifest corpus (snapshots of the
//! exact messages), validate/run/status/gc, and key stability across reformatting.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_photomatch");

fn photomatch(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN).current_dir(dir).env_remove("RUST_LOG").env_remove("PHOTOMATCH_CACHE").args(args).output().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn every_bad_manifest_fails_validation_with_a_located_message() {
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/manifests/bad"));
    let mut files: Vec<String> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).filter(|n| n.ends_with(".yaml")).collect();
    files.sort();
    assert!(files.len() >= 25, "the corpus has {} files", files.len());
    let cache = tempfile::tempdir().unwrap();
    for name in &files {
        let out = photomatch(&dir, &["--cache", cache.path().to_str().unwrap(), "validate", name]);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name} made photomatch panic: {stderr}");
        assert!(stderr.starts_with(&format!("{name}:")), "{name}: every message starts with FILE:LINE:COL: {stderr}");
        insta::assert_snapshot!(name.trim_end_matches(".yaml"), stderr);
    }
    assert_eq!(std::fs::read_dir(cache.path()).unwrap().count(), 0, "validation writes nothing to the cache");
}

#[test]
fn huge_and_missing_inputs_are_refused_without_panic() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("huge.yaml"), "#".repeat(5 << 20)).unwrap();
    for (file, expect) in [("huge.yaml", "the limit is"), ("absent.yaml", "cannot read the manifest")] {
        let out = photomatch(dir.path(), &["validate", file]);
        assert_eq!(out.status.code(), Some(1));
        assert!(text(&out.stderr).contains(expect), "{}", text(&out.stderr));
    }
}

/// A manifest and the same manifest reformatted: keys reordered, comments, other quoting.
const MANIFEST: &str = "version: 1\ndescription: key stability\nreport:\n  title: stable\nsweep:\n  description: [one, two]\n";
const REFORMATTED: &str = "# the same experiment\nsweep:\n  description: ['one', \"two\"]  # two variants\nreport: {title: stable}\ndescription: \"key stability\"\nversion: 1\n";

fn run_json(dir: &Path, cache: &Path, args: &[&str]) -> serde_json::Value {
    let mut all = vec!["--cache", cache.to_str().unwrap(), "run", "--json"];
    all.extend(args);
    let out = photomatch(dir, &all);
    assert!(out.status.success(), "{}", text(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn run_status_gc_and_keys_that_ignore_formatting() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    std::fs::write(dir.path().join("e.yaml"), MANIFEST).unwrap();
    let first = run_json(dir.path(), &cache, &["e.yaml"]);
    assert_eq!(first["ran"], 1);
    assert_eq!(first["stages"][0]["kind"], "report");
    let html = dir.path().join("reports/e/report.html");
    let report = std::fs::read_to_string(&html).unwrap();
    assert!(report.contains("<th>description</th>") && report.contains("<td>two</td>"), "the sweep table lists the points");
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("reports/e/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["title"], "stable");

    std::fs::write(dir.path().join("e.yaml"), REFORMATTED).unwrap();
    let second = run_json(dir.path(), &cache, &["e.yaml"]);
    assert_eq!(second["cached"], 1, "reformatting changes no key");
    assert_eq!(second["stages"][0]["key"], first["stages"][0]["key"]);

    let status = photomatch(dir.path(), &["--cache", cache.to_str().unwrap(), "status", "e.yaml"]);
    assert!(text(&status.stdout).contains("up to date"), "{}", text(&status.stdout));
    std::fs::write(dir.path().join("e.yaml"), MANIFEST.replace("title: stable", "title: changed")).unwrap();
    let status = photomatch(dir.path(), &["--cache", cache.to_str().unwrap(), "status", "e.yaml"]);
    assert!(text(&status.stdout).contains("stale: parameter `title` changed: \"stable\" → \"changed\""), "{}", text(&status.stdout));
    let dry = photomatch(dir.path(), &["--cache", cache.to_str().unwrap(), "run", "--dry-run", "e.yaml"]);
    assert!(text(&dry.stderr).contains("would run  e/report  (parameter `title` changed"), "{}", text(&dry.stderr));

    let gc = photomatch(dir.path(), &["--cache", cache.to_str().unwrap(), "gc", "--json"]);
    let gc: serde_json::Value = serde_json::from_slice(&gc.stdout).unwrap();
    assert_eq!(gc["objects"], 0, "both files of the only record are referenced");
}

#[test]
fn force_kind_must_name_a_planned_kind_and_the_env_names_the_cache() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("e.yaml"), MANIFEST).unwrap();
    let out = Command::new(BIN).current_dir(dir.path()).env("PHOTOMATCH_CACHE", dir.path().join("envcache")).args(["run", "--force=rendr", "e.yaml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("planned kinds: report"), "{}", text(&out.stderr));
    let out = Command::new(BIN).current_dir(dir.path()).env("PHOTOMATCH_CACHE", dir.path().join("envcache")).args(["run", "--force=report", "e.yaml"]).output().unwrap();
    assert!(out.status.success());
    assert!(dir.path().join("envcache/records").is_dir());
}
