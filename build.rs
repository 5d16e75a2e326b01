//! Embeds the git commit the binary is built from as `PHOTOMATCH_GIT_COMMIT` (the full hash,
//! `-dirty` appended when tracked files differ from it), for the report's provenance, and
//! the compiler's version as `PHOTOMATCH_RUSTC`, for an archive entry's toolchain. Built
//! from outside a git checkout (a source archive, crates.io), the variable is not set and the
//! report says the commit is unknown.

use std::path::Path;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    // The compiler, for an archive entry's toolchain.
    if let Some(version) = std::env::var_os("RUSTC").and_then(|rustc| Command::new(rustc).arg("--version").output().ok()).filter(|o| o.status.success()) {
        println!("cargo:rustc-env=PHOTOMATCH_RUSTC={}", String::from_utf8_lossy(&version.stdout).trim());
    }
    // Rerun when the sources change (the dirty flag) or HEAD moves (a commit, a checkout).
    for path in ["src", "Cargo.toml", "build.rs"] {
        println!("cargo:rerun-if-changed={path}");
    }
    let Some(commit) = git(&["rev-parse", "HEAD"]) else { return };
    if let (Some(git_dir), Some(common)) = (git(&["rev-parse", "--git-dir"]), git(&["rev-parse", "--git-common-dir"])) {
        println!("cargo:rerun-if-changed={}", Path::new(&git_dir).join("HEAD").display());
        println!("cargo:rerun-if-changed={}", Path::new(&git_dir).join("index").display());
        // A branch's ref is a file of its own until `git gc` packs it into `packed-refs`; a
        // path that does not exist would make every build rerun this script.
        let branch = git(&["symbolic-ref", "-q", "HEAD"]).map(|b| Path::new(&common).join(b)).filter(|p| p.exists());
        println!(
            "cargo:rerun-if-changed={}",
            branch.unwrap_or_else(|| Path::new(&common).join("packed-refs")).display()
        );
    }
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    println!("cargo:rustc-env=PHOTOMATCH_GIT_COMMIT={commit}{}", if dirty { "-dirty" } else { "" });
}
