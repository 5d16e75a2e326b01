//! End to end through the `photomatch` binary and the real `git`: results archived per
//! commit in a temporary repository holding a small experiment (a glossy ball on a floor
//! under a square lamp, 24 × 16 pixels: its photograph rendered with a true Phong exponent,
//! a three-point sweep of the exponent compared with it and fitted; under a second on 2
//! cores). Two commits are archived, listed, shown and diffed, a third archive of an
//! unchanged commit adds no object; a dirty tree is refused, then archived with its diff
//! recorded; a rerun in a temporary worktree of a shallow clone at a detached head
//! reproduces every stage bit for bit, and an archived output whose bytes the rerun does
//! not reproduce under the same key is reported as a reproducibility failure; killing an
//! archive mid-write leaves the index readable and the entry absent.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use photomatch::archive::{Archive, Entry};
use photomatch::cache::Hash;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const CAMERA: &str = "data/cameras/rawtoaces_nikon_d5100.csv";

/// The experiment; `EXPOSURE` is replaced by the comparison's exposure.
const MANIFEST: &str = "version: 1
description: A glossy ball on a floor under a square lamp, its Phong exponent found from a photograph.
spectra:
  lamp: {cie: D65}
photograph:
  camera: ../data/cameras/rawtoaces_nikon_d5100.csv
  lamps: [lamp]
  response: srgb
  format: png8
  size: [120, 83]
  scene:
    truth: {scene.materials.ball.phong.exponent: 50}
    spp: 64
    white_level: 0.9
    format: png8
    seed: 7
camera: {csv: {file: ../data/cameras/rawtoaces_nikon_d5100.csv}}
scene:
  units: millimetres
  materials:
    white: {lambertian: {reflectance: 0.8}}
    ball: {phong: {diffuse: 0.3, specular: 0.5, exponent: 10}}
  objects:
    - name: lamp
      shape: {quad: {corners: [[-500, 1000, -500], [500, 1000, -500], [500, 1000, 500], [-500, 1000, 500]]}}
      material: white
      emission: {spectrum: lamp, quantity: radiance, scale: 0.01}
    - name: floor
      shape: {quad: {corners: [[-2000, 0, -2000], [-2000, 0, 2000], [2000, 0, 2000], [2000, 0, -2000]]}}
      material: white
    - name: ball
      shape: {sphere: {center: [0, 100, 0], radius: 100}}
      material: ball
  view: {position: [0, 300, -600], look_at: [0, 100, 0], up: [0, 1, 0], fov_deg: 40}
render:
  resolution: [24, 16]
  spp: 16
  max_depth: 3
  seed: 0
  spectral: {bins: {count: 4, lo_nm: 400, hi_nm: 700}}
compare:
  photo: photograph
  response: {given: srgb}
  exposure: EXPOSURE
  regions: [{object: ball}]
  metrics: [relative_mse, rmse]
sweep:
  scene.materials.ball.phong.exponent: [10, 50, 200]
";

/// The binary, to run in `dir` with the environment's log filter and cache left out.
fn command(dir: &Path) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_photomatch"));
    cmd.current_dir(dir).env_remove("RUST_LOG").env_remove("PHOTOMATCH_CACHE");
    cmd
}

fn photomatch(dir: &Path, args: &[&str]) -> Output {
    command(dir).args(args).output().unwrap()
}

/// `photomatch ARGS` in `dir`, which must succeed; its standard output.
fn ok(dir: &Path, args: &[&str]) -> String {
    let out = photomatch(dir, args);
    assert!(
        out.status.success(),
        "photomatch {args:?}: {}\n{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// `git ARGS` in `dir` with a fixed identity, committer date `date` when given.
fn git(dir: &Path, args: &[&str]) -> String {
    let out = Command::new("git")
        .current_dir(dir)
        .args(["-c", "user.name=Test", "-c", "user.email=test@example.org", "-c", "commit.gpgsign=false"])
        .args(args)
        .output()
        .unwrap();
    assert!(out.status.success(), "git {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap().trim().to_string()
}

/// Writes the manifest with `exposure` and commits it (and anything else changed) as `subject`.
fn commit(repo: &Path, exposure: &str, subject: &str) -> String {
    std::fs::write(repo.join("experiments/ball.yaml"), MANIFEST.replace("EXPOSURE", exposure)).unwrap();
    git(repo, &["add", "-A"]);
    git(repo, &["commit", "--quiet", "-m", subject]);
    git(repo, &["rev-parse", "HEAD"])
}

/// A new repository with the camera file, `.gitignore` (cache, reports, archive) and the
/// experiment committed with a fitted exposure; its first commit's hash.
fn repository() -> (tempfile::TempDir, String) {
    let dir = tempfile::Builder::new().prefix("photomatch-archive-test").tempdir().unwrap();
    let repo = dir.path();
    std::fs::create_dir_all(repo.join("experiments")).unwrap();
    std::fs::create_dir_all(repo.join(CAMERA).parent().unwrap()).unwrap();
    std::fs::copy(Path::new(ROOT).join(CAMERA), repo.join(CAMERA)).unwrap();
    std::fs::write(repo.join(".gitignore"), "cache/\nreports/\narchive/\n").unwrap();
    git(repo, &["init", "--quiet"]);
    let first = commit(repo, "fit", "first: the ball");
    (dir, first)
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("{e}: {text}"))
}

/// The headline metric `name` of an index line or entry (`metrics` array).
fn metric<'a>(of: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    of["metrics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["name"] == name)
        .unwrap_or_else(|| panic!("no {name} in {of}"))
}

#[test]
fn two_commits_are_listed_shown_and_diffed_and_an_unchanged_one_adds_no_objects() {
    let (dir, first) = repository();
    let repo = dir.path();
    ok(repo, &["archive", "experiments/ball.yaml"]);
    // The second commit changes only the comparison: the renders keep their keys.
    let second = commit(repo, "{scale: 0.5}", "second: a wrong exposure");
    ok(repo, &["archive", "experiments/ball.yaml"]);

    let list = json(&ok(repo, &["archive", "list", "--json"]));
    let lines = list.as_array().unwrap();
    assert_eq!(
        lines.iter().map(|l| l["commit"]["hash"].as_str().unwrap()).collect::<Vec<_>>(),
        [first.as_str(), second.as_str()]
    );
    assert_eq!(lines[1]["commit"]["subject"], "second: a wrong exposure");
    assert!(
        lines
            .iter()
            .all(|l| l["experiment"] == "ball" && l["dirty"].is_null() && !l["commit"]["date"].as_str().unwrap().is_empty())
    );
    let text = ok(repo, &["archive", "list", "--experiment", "ball"]);
    assert!(
        text.contains(&first[..12]) && text.contains("second: a wrong exposure") && text.contains("relative_mse="),
        "{text}"
    );
    assert!(ok(repo, &["archive", "list", "--experiment", "other"]).is_empty());

    // show, by a short hash: every stage with its key, the inputs with their hashes, the tool.
    let shown = json(&ok(repo, &["archive", "show", &second[..8], "--json"]));
    let entry = &shown[0];
    assert_eq!(
        (entry["commit"]["hash"].as_str(), entry["manifest"]["path"].as_str()),
        (Some(second.as_str()), Some("experiments/ball.yaml"))
    );
    let stages = entry["stages"].as_array().unwrap();
    let kinds: Vec<&str> = stages.iter().map(|s| s["kind"].as_str().unwrap()).collect();
    assert_eq!(
        kinds.iter().filter(|k| **k == "render").count(),
        4,
        "the photograph's and three sweep points': {kinds:?}"
    );
    assert!(kinds.contains(&"compare") && kinds.contains(&"report") && stages.iter().all(|s| s["key"].as_str().unwrap().len() == 64));
    let camera = std::fs::read(repo.join(CAMERA)).unwrap();
    assert_eq!(entry["inputs"][CAMERA].as_str(), Some(blake3::hash(&camera).to_hex().as_str()));
    assert!(entry["tool"]["version"].as_str().unwrap().starts_with("photomatch ") && entry["machine"]["cores"].as_u64().unwrap() >= 1);
    assert_eq!(entry["sweep"]["rows"].as_array().unwrap().len(), 3, "a row per sweep point");
    for name in ["report.html", "summary.json", "sweep.csv"] {
        assert!(entry["report"][name].is_string(), "{name} in {}", entry["report"]);
    }
    let text = ok(repo, &["archive", "show", &second[..8]]);
    assert!(text.contains("ball/report") && text.contains("relative_mse = "), "{text}");

    // diff: the wrong exposure's relative MSE is far beyond its noise; wall time is never
    // flagged; only the compare stages and the report changed keys.
    let diff = json(&ok(repo, &["archive", "diff", &first, &second, "--json"]));
    let d = &diff[0];
    let mse = d["metrics"].as_array().unwrap().iter().find(|m| m["name"] == "relative_mse").unwrap();
    let (a, b, sigma) = (mse["a"].as_f64().unwrap(), mse["b"].as_f64().unwrap(), mse["sigma"].as_f64().unwrap());
    assert!(b > 10.0 * a && (b - a).abs() > 3.0 * sigma && mse["beyond_noise"] == true, "{mse}");
    assert!((mse["difference"].as_f64().unwrap() - (b - a)).abs() <= 1e-12 * b);
    assert!(metric(d, "wall_seconds")["beyond_noise"].is_null(), "{d}");
    let changed: Vec<&str> = d["stages"].as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(
        changed,
        [
            "ball[exponent=10]/compare",
            "ball[exponent=50]/compare",
            "ball[exponent=200]/compare",
            "ball/report"
        ]
    );
    assert_eq!(d["inputs"].as_array().unwrap().len(), 1, "the manifest: {}", d["inputs"]);
    let text = ok(repo, &["archive", "diff", &first[..7], "HEAD"]);
    assert!(
        text.contains("BEYOND NOISE")
            && text.contains("no uncertainty recorded")
            && text.contains("stages whose keys differ (their parameters, inputs or code changed): 4"),
        "{text}"
    );
    let same = json(&ok(repo, &["archive", "diff", &first, &first, "--json"]));
    assert!(same[0]["metrics"].as_array().unwrap().iter().all(|m| m["beyond_noise"] != true) && same[0]["stages"].as_array().unwrap().is_empty());

    // A third archive of the unchanged commit: no new object, no new line.
    let archive = Archive::open(&repo.join("archive"));
    let (objects, index) = (archive.store.count(), std::fs::read(repo.join("archive/index.jsonl")).unwrap());
    let out = photomatch(repo, &["archive", "experiments/ball.yaml"]);
    assert!(
        String::from_utf8_lossy(&out.stderr).contains(": 0 new objects (0 bytes)"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        (archive.store.count(), std::fs::read(repo.join("archive/index.jsonl")).unwrap()),
        (objects, index)
    );

    // The history page: both commits in order, a plot per headline metric.
    let page = PathBuf::from(ok(repo, &["archive", "history", "--experiment", "ball"]).trim());
    let html = std::fs::read_to_string(repo.join(page)).unwrap();
    assert!(html.find(&first[..12]).unwrap() < html.find(&second[..12]).unwrap(), "commit order");
    assert_eq!(html.matches("<svg").count(), lines[0]["metrics"].as_array().unwrap().len());
    assert!(html.contains("ball: relative_mse") && html.contains("ball: wall_seconds"));
}

#[test]
fn a_dirty_tree_is_refused_then_archived_with_its_diff_recorded() {
    let (dir, first) = repository();
    let repo = dir.path();
    std::fs::write(repo.join("experiments/ball.yaml"), MANIFEST.replace("EXPOSURE", "{scale: 0.5}")).unwrap();
    let out = photomatch(repo, &["archive", "experiments/ball.yaml"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("has changes that are not committed (experiments/ball.yaml)") && err.contains("--allow-dirty"),
        "{err}"
    );
    assert!(
        !repo.join("cache").exists() && !repo.join("archive").exists(),
        "nothing ran, nothing was archived"
    );
    let out = photomatch(repo, &["run", "--archive", "experiments/ball.yaml"]);
    assert_eq!(out.status.code(), Some(1), "run --archive refuses too");

    ok(repo, &["run", "--archive", "--allow-dirty", "experiments/ball.yaml"]);
    let entry = &json(&ok(repo, &["archive", "show", "HEAD", "--json"]))[0];
    assert_eq!(entry["commit"]["hash"].as_str(), Some(first.as_str()));
    assert_eq!(entry["dirty"]["files"], serde_json::json!(["experiments/ball.yaml"]));
    let diff = Command::new("git")
        .current_dir(repo)
        .args(["diff", "HEAD", "--binary"])
        .output()
        .unwrap()
        .stdout;
    assert_eq!(
        entry["dirty"]["diff"].as_str(),
        Some(blake3::hash(&diff).to_hex().as_str()),
        "the hash of the diff"
    );
    assert!(ok(repo, &["archive", "list"]).contains("ball (dirty)"));

    // The commit's own results do not replace the dirty tree's, nor the other way round.
    git(repo, &["checkout", "--quiet", "--", "experiments/ball.yaml"]);
    ok(repo, &["archive", "experiments/ball.yaml"]);
    let list = json(&ok(repo, &["archive", "list", "--json"]));
    assert_eq!(list.as_array().unwrap().len(), 2);
    assert!(
        json(&ok(repo, &["archive", "show", "HEAD", "--json"]))[0]["dirty"].is_null(),
        "show prefers the commit's own results"
    );

    // A manifest outside any repository is refused with a clear message.
    let outside = tempfile::tempdir().unwrap();
    std::fs::write(outside.path().join("m.yaml"), "version: 1\n").unwrap();
    let out = photomatch(outside.path(), &["archive", "m.yaml"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.code() == Some(1) && err.contains("is not inside a git repository"), "{err}");
}

#[test]
fn a_rerun_reproduces_bit_for_bit_and_reports_an_output_that_differs_under_the_same_key() {
    let (dir, first) = repository();
    // A shallow clone at a detached head: the rerun's worktree is a second checkout of it.
    let clones = tempfile::tempdir().unwrap();
    let clone = clones.path().join("shallow");
    git(
        clones.path(),
        &["clone", "--quiet", "--depth", "1", &format!("file://{}", dir.path().display()), "shallow"],
    );
    git(&clone, &["checkout", "--quiet", "--detach", &first]);
    assert_eq!(git(&clone, &["rev-parse", "--is-shallow-repository"]), "true");
    ok(&clone, &["archive", "experiments/ball.yaml"]);

    let rerun = json(&ok(&clone, &["archive", "rerun", &first[..10], "--json"]));
    assert_eq!(rerun["reproduced"], true, "{rerun}");
    let stages = rerun["reruns"][0]["stages"].as_array().unwrap();
    assert_eq!(stages.len(), 10);
    assert!(
        stages.iter().all(|s| s["archived"] == s["rerun"]),
        "every key matches in a checkout elsewhere: {rerun}"
    );
    assert_eq!(stages.iter().filter(|s| s["verdict"] == "reproduced").count(), 9, "{rerun}");
    assert_eq!(
        stages.iter().find(|s| s["label"] == "ball/report").unwrap()["verdict"],
        "key_reproduced",
        "the report holds measured times"
    );
    assert_eq!(
        git(&clone, &["worktree", "list", "--porcelain"]).matches("worktree ").count(),
        1,
        "the temporary worktree is removed"
    );

    // Planted: the archive says one render wrote other bytes than the rerun's with the
    // same key, as a nondeterministic stage would. The entry is rewritten with that render's
    // output hash changed and appended to the index as the commit's entry.
    let archive = Archive::open(&clone.join("archive"));
    let line = archive.index.current().unwrap().remove(0);
    let mut entry: Entry = archive.entry(&line).unwrap();
    let render = entry.stages.iter_mut().find(|s| s.label == "ball[exponent=50]/render").unwrap();
    let exr = render.outputs.get_mut("render.exr").unwrap();
    *exr = Hash::of(b"the bytes of another run");
    let mut stored = Default::default();
    let planted = photomatch::archive::Line {
        entry: archive.store.put(&serde_json::to_vec(&entry).unwrap(), &mut stored).unwrap(),
        ..line
    };
    assert!(archive.index.append(&planted).unwrap());

    let out = photomatch(&clone, &["archive", "rerun", &first, "--experiment", "ball"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(
        text.contains("ball[exponent=50]/render  REPRODUCIBILITY FAILURE: same key, different output (render.exr)"),
        "{text}"
    );
    assert!(
        text.contains("not reproduced: 1 reproducibility failures") && text.contains("ball[exponent=10]/render  reproduced"),
        "{text}"
    );
    assert!(
        text.contains("rerun with") && text.contains(env!("CARGO_BIN_EXE_photomatch")),
        "names the binary: {text}"
    );
}

#[test]
fn killing_an_archive_mid_write_leaves_the_index_readable_and_the_entry_absent() {
    let (dir, _) = repository();
    let repo = dir.path();
    ok(repo, &["run", "experiments/ball.yaml"]);
    let mut interrupted = 0;
    for attempt in 0..5 {
        let at = format!("crashed{attempt}");
        let mut child = command(repo).args(["-q", "archive", "--dir", &at, "experiments/ball.yaml"]).spawn().unwrap();
        // Killed (SIGKILL) as soon as the first object directory appears: mid-archive.
        let finished = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break Some(status);
            }
            if repo.join(&at).join("objects").exists() {
                child.kill().unwrap();
                break None;
            }
            std::thread::yield_now();
        };
        let status = child.wait().unwrap();
        let list = json(&ok(repo, &["archive", "list", "--json", "--dir", &at]));
        let entries = list.as_array().unwrap();
        if finished.is_none() && !status.success() && entries.is_empty() {
            interrupted += 1;
        }
        // Whatever the index lists is whole: its entry and every object it names read back.
        for e in entries {
            let shown = json(&ok(repo, &["archive", "show", e["commit"]["hash"].as_str().unwrap(), "--json", "--dir", &at]));
            let archive = Archive::open(&repo.join(&at));
            let entry: Entry = serde_json::from_value(shown[0].clone()).unwrap();
            for s in &entry.stages {
                for h in s.outputs.values() {
                    archive.store.get(h).unwrap();
                }
            }
        }
        // Archiving again completes it, reusing the objects the killed one wrote.
        ok(repo, &["archive", "--dir", &at, "experiments/ball.yaml"]);
        assert_eq!(json(&ok(repo, &["archive", "list", "--json", "--dir", &at])).as_array().unwrap().len(), 1);
    }
    assert!(interrupted >= 1, "no archive was killed before it finished");
}
