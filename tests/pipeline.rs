//! End-to-end tests of the executor and cache as processes: a SIGKILL mid-stage, and two
//! runs at once on one cache. They drive `examples/pipeline_harness.rs` (which `cargo test`
//! builds), a real executor on cheap synthetic stages.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use photomatch::cache::{Cache, Hash, Record, hash_file};

fn harness() -> PathBuf {
    // tests/… binaries live in target/<profile>/deps; examples in target/<profile>/examples.
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().unwrap().parent().unwrap();
    let path = profile_dir.join("examples").join(format!("pipeline_harness{}", std::env::consts::EXE_SUFFIX));
    assert!(path.is_file(), "{} is missing; `cargo test` builds examples (run the whole suite)", path.display());
    path
}

fn cmd(cache: &Path, work: &Path, stages: usize, sleep_ms: u64) -> Command {
    let mut c = Command::new(harness());
    c.args(["run", "--cache"]).arg(cache).arg("--work").arg(work).args(["--stages", &stages.to_string(), "--sleep-ms", &sleep_ms.to_string(), "--jobs", "1"]);
    c
}

/// `ran=…` etc. from the harness's output.
fn counts(stdout: &[u8]) -> [usize; 4] {
    let text = String::from_utf8_lossy(stdout);
    let mut out = [usize::MAX; 4];
    for (i, name) in ["ran", "cached", "failed", "skipped"].iter().enumerate() {
        out[i] = text.split_whitespace().find_map(|w| w.strip_prefix(&format!("{name}="))).and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("no {name}= in {text:?}"));
    }
    out
}

/// Every record parses and every object it names exists with exactly the content its name
/// says. Returns the records.
fn check_cache(root: &Path) -> Vec<Record> {
    let cache = Cache::open(root).unwrap();
    let mut records = Vec::new();
    for e in walkdir::WalkDir::new(root.join("records")).min_depth(2) {
        let e = e.unwrap();
        let r: Record = serde_json::from_slice(&std::fs::read(e.path()).unwrap()).unwrap_or_else(|err| panic!("corrupt record {}: {err}", e.path().display()));
        for h in r.outputs.values() {
            assert_eq!(hash_file(&cache.object_path(h)).unwrap(), *h, "object {h} does not hold what its name says");
        }
        records.push(r);
    }
    records
}

fn record_count(root: &Path) -> usize {
    walkdir::WalkDir::new(root.join("records")).min_depth(2).into_iter().filter(|e| e.as_ref().is_ok_and(|e| e.path().extension().is_some_and(|x| x == "json"))).count()
}

#[test]
fn sigkill_mid_stage_leaves_nothing_trusted_and_rerun_reuses_finished_stages() {
    let dir = tempfile::tempdir().unwrap();
    let (cache, work) = (dir.path().join("cache"), dir.path().join("work"));
    let mut child = cmd(&cache, &work, 6, 400).stdout(std::process::Stdio::null()).spawn().unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    while record_count(&cache) < 3 {
        assert!(Instant::now() < deadline, "the harness made no progress");
        std::thread::sleep(Duration::from_millis(10));
    }
    // Mid-stage: a stage takes 400 ms in ten writes; the fourth has just begun.
    std::thread::sleep(Duration::from_millis(150));
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    let finished = check_cache(&cache).len();
    assert!((3..7).contains(&finished), "{finished} stages finished before the kill");
    assert!(std::fs::read_dir(cache.join("tmp")).unwrap().count() >= 1, "the killed stage's work directory is left (and ignored)");

    let out = cmd(&cache, &work, 6, 0).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(counts(&out.stdout), [7 - finished, finished, 0, 0]);
    let after = check_cache(&cache);

    // The result equals a run that was never interrupted.
    let clean = dir.path().join("clean");
    assert!(cmd(&clean, &work, 6, 0).output().unwrap().status.success());
    let outputs = |rs: Vec<Record>| -> std::collections::BTreeMap<Hash, Vec<Hash>> { rs.into_iter().map(|r| (r.key, r.outputs.into_values().collect())).collect() };
    assert_eq!(outputs(after), outputs(check_cache(&clean)));
}

#[test]
fn two_concurrent_runs_share_work_and_do_not_corrupt_the_cache() {
    let dir = tempfile::tempdir().unwrap();
    let (cache, work) = (dir.path().join("cache"), dir.path().join("work"));
    // Create the inputs first so both runs see the same files.
    assert!(cmd(&dir.path().join("warm"), &work, 8, 0).output().unwrap().status.success());
    let a = cmd(&cache, &work, 8, 100).spawn_output();
    let b = cmd(&cache, &work, 8, 100).spawn_output();
    let (a, b) = (a.join(), b.join());
    for o in [&a, &b] {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (ca, cb) = (counts(&a.stdout), counts(&b.stdout));
    assert_eq!(ca[0] + cb[0], 9, "every stage ran exactly once between the two: {ca:?} {cb:?}");
    assert_eq!(ca[2] + cb[2], 0);
    assert_eq!(check_cache(&cache).len(), 9);
    assert_eq!(counts(&cmd(&cache, &work, 8, 0).output().unwrap().stdout), [0, 9, 0, 0]);
}

/// A running child whose output is collected on a thread.
struct Running(std::thread::JoinHandle<std::process::Output>);

impl Running {
    fn join(self) -> std::process::Output {
        self.0.join().unwrap()
    }
}

trait SpawnOutput {
    fn spawn_output(self) -> Running;
}

impl SpawnOutput for Command {
    fn spawn_output(mut self) -> Running {
        Running(std::thread::spawn(move || self.output().unwrap()))
    }
}
