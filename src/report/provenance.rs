//! Where a report's numbers come from: the manifest (its content hash), the tool (version
//! and the git commit it was built from, embedded at build time by `build.rs`), the machine
//! that wrote the report (cores, CPU model), and each stage's full key and wall time (in the
//! stage rows, [`super::StageRow`]).

use serde::{Deserialize, Serialize};

/// The report's provenance section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The manifest's file name.
    pub manifest: String,
    /// BLAKE3 of the manifest as parsed (so comments and formatting do not change it), hex.
    pub manifest_hash: String,
    /// `photomatch 0.1.0`.
    pub tool: String,
    /// The git commit the binary was built from (`-dirty`: with uncommitted changes), or
    /// `None` when it was not built from a git checkout.
    pub commit: Option<String>,
    /// The machine that wrote the report.
    pub machine: Machine,
}

/// The machine a report was written on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Machine {
    /// Logical cores available to photomatch.
    pub cores: usize,
    /// The CPU model (`/proc/cpuinfo`'s `model name`), where the system says.
    pub cpu: Option<String>,
    /// The operating system and architecture (`linux x86_64`).
    pub os: String,
}

impl Provenance {
    /// The provenance of a report written now, by this binary on this machine, of manifest
    /// `manifest` whose parsed content hashes to `manifest_hash`.
    pub fn now(manifest: String, manifest_hash: String) -> Provenance {
        Provenance {
            manifest,
            manifest_hash,
            tool: format!("photomatch {}", env!("CARGO_PKG_VERSION")),
            commit: option_env!("PHOTOMATCH_GIT_COMMIT").map(str::to_string),
            machine: Machine::this(),
        }
    }
}

impl Machine {
    /// This machine.
    pub fn this() -> Machine {
        let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        Machine {
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            cpu: cpu_model(&cpuinfo),
            os: format!("{} {}", std::env::consts::OS, std::env::consts::ARCH),
        }
    }
}

/// The first `model name` of `/proc/cpuinfo`'s text (x86; ARM kernels may not give one).
fn cpu_model(cpuinfo: &str) -> Option<String> {
    cpuinfo
        .lines()
        .find_map(|l| l.split_once(':').filter(|(k, _)| k.trim() == "model name").map(|(_, v)| v.trim().to_string()))
        .filter(|m| !m.is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cpu_model_is_read_from_cpuinfo() {
        let text = "processor\t: 0\nvendor_id\t: GenuineIntel\nmodel name\t: Intel(R) Xeon(R) CPU @ 2.20GHz\n\nprocessor\t: 1\nmodel name\t: Intel(R) Xeon(R) CPU @ 2.20GHz\n";
        assert_eq!(cpu_model(text).as_deref(), Some("Intel(R) Xeon(R) CPU @ 2.20GHz"));
        assert_eq!(cpu_model("processor\t: 0\n"), None);
    }

    #[test]
    fn this_binary_knows_its_commit_when_built_from_a_checkout() {
        let p = Provenance::now("e.yaml".into(), "ab".into());
        assert!(p.tool.starts_with("photomatch "));
        assert!(p.machine.cores >= 1);
        // The crate is tested from its git checkout, so build.rs found the commit.
        if std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".git").exists() {
            let commit = p.commit.expect("build.rs embeds the commit");
            assert!(commit.len() >= 40 && commit[..40].chars().all(|c| c.is_ascii_hexdigit()), "{commit}");
        }
    }
}
