//! The pipeline benchmark (`make bench`): whole-process times of the executor and cache on
//! 500 and 5,000 cheap stages, and blake3 throughput on a 1 GiB file. Prints a table.
//!
//! Each stage count gets a fresh cache; "first run" is per stage (all stages run);
//! "no-op rerun" and "status" are whole processes on the finished cache (median of 5);
//! "one input changed" edits one stage's input file and reruns (one stage runs).
//! The stages come from `examples/pipeline_harness.rs`: each hashes one small input file.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn harness() -> PathBuf {
    let exe = std::env::current_exe().expect("the bench knows its path");
    let dir = exe.parent().and_then(Path::parent).expect("target/<profile>/deps/…");
    let path = dir.join("examples").join(format!("pipeline_harness{}", std::env::consts::EXE_SUFFIX));
    assert!(path.is_file(), "{} is missing: build it with `cargo build --release --examples` (make bench does)", path.display());
    path
}

/// Wall time of one harness process.
fn time(cmd: &str, cache: &Path, work: &Path, stages: usize, expect: &str) -> Duration {
    let started = Instant::now();
    let out = Command::new(harness())
        .args([cmd, "--cache"])
        .arg(cache)
        .arg("--work")
        .arg(work)
        .args(["--stages", &stages.to_string(), "--jobs", "2"])
        .output()
        .expect("the harness runs");
    let took = started.elapsed();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && stdout.starts_with(expect), "expected {expect:?}, got {stdout:?} {}", String::from_utf8_lossy(&out.stderr));
    took
}

fn median(mut f: impl FnMut() -> Duration) -> Duration {
    let mut t: Vec<Duration> = (0..5).map(|_| f()).collect();
    t.sort();
    t[2]
}

fn ms(d: Duration) -> String {
    format!("{:.1} ms", d.as_secs_f64() * 1e3)
}

fn main() {
    // `cargo bench` passes `--bench`; this benchmark has no options.
    println!("| stages | first run, per stage | no-op rerun | status | one input changed |");
    println!("|---:|---:|---:|---:|---:|");
    for n in [500, 5000] {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let (cache, work) = (dir.path().join("cache"), dir.path().join("work"));
        // Inputs are created on the first run; let their mtimes settle so the stat cache
        // keeps them (it skips files modified in the last 2 s), as it would for real data.
        time("status", &cache, &work, n, "stale=");
        std::thread::sleep(Duration::from_millis(2100));
        let first = time("run", &cache, &work, n, &format!("ran={}", n + 1));
        let noop = median(|| time("run", &cache, &work, n, "ran=0"));
        let status = median(|| time("status", &cache, &work, n, "stale=0"));
        std::fs::write(work.join("input-0.txt"), "changed\n").expect("writing an input");
        let changed = time("run", &cache, &work, n, "ran=1 ");
        println!("| {n} | {:.2} ms | {} | {} | {} |", first.as_secs_f64() * 1e3 / (n + 1) as f64, ms(noop), ms(status), ms(changed));
    }

    let dir = tempfile::tempdir().expect("a temporary directory");
    let big = dir.path().join("1GiB.bin");
    {
        use std::io::Write as _;
        let mut f = std::io::BufWriter::new(std::fs::File::create(&big).expect("creating the 1 GiB file"));
        let block: Vec<u8> = (0..1u32 << 20).map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as u8).collect();
        for _ in 0..1024 {
            f.write_all(&block).expect("writing the 1 GiB file");
        }
    }
    let best = (0..3)
        .map(|_| {
            let t = Instant::now();
            photomatch::cache::hash_file(&big).expect("hashing");
            t.elapsed()
        })
        .min()
        .expect("three runs");
    println!();
    println!("blake3 of a 1 GiB file (memory-mapped, one thread, file in page cache): {:.2} GiB/s", 1.0 / best.as_secs_f64());
}
