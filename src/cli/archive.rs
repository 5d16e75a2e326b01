//! `photomatch archive`: run manifests and archive each experiment's results against the
//! git commit that holds it (also `run --archive`), and `archive list | show | diff | rerun
//! | history` to read the archive (see [`photomatch::archive`]).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use clap::{Args, Subcommand};

use photomatch::archive::diff::{Diff, diff};
use photomatch::archive::entry::Stage;
use photomatch::archive::git::Repo;
use photomatch::archive::record::{Finished, Source, record};
use photomatch::archive::rerun::{Verdict, rerun};
use photomatch::archive::{Archive, DEFAULT_DIR, Entry, Line, history};
use photomatch::cache::{Cache, Hash};
use photomatch::dag::Outcome;

/// `photomatch archive`.
#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct ArchiveArgs {
    #[command(subcommand)]
    action: Option<Action>,
    /// Manifests to run (what is not up to date) and archive.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Stages at once, and threads inside them [default: all cores].
    #[arg(short, long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    jobs: Option<u16>,
    /// Where reports are written: DIR/<experiment>/report.html.
    #[arg(long, value_name = "DIR", default_value = "reports")]
    reports: PathBuf,
    /// Archive even though the work tree has uncommitted changes; the entry records the
    /// diff's hash and the changed files.
    #[arg(long)]
    allow_dirty: bool,
    /// The archive directory.
    #[arg(long, value_name = "DIR", default_value = DEFAULT_DIR, global = true)]
    dir: PathBuf,
}

#[derive(Subcommand, Debug)]
enum Action {
    /// Every archived entry: commit, date, subject, headline metrics.
    List {
        /// Only this experiment's entries.
        #[arg(long, value_name = "E")]
        experiment: Option<String>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// What the entries of a commit hold: manifest, tool, machine, inputs, stages, metrics.
    Show {
        /// A commit (a short hash is resolved by git).
        commit: String,
        /// Only this experiment's entry.
        #[arg(long, value_name = "E")]
        experiment: Option<String>,
        /// Print the entries as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Two commits' entries side by side: metrics, their differences flagged where beyond
    /// the Monte Carlo uncertainty, and the stages whose keys differ.
    Diff {
        /// The first commit.
        a: String,
        /// The second commit.
        b: String,
        /// Only this experiment.
        #[arg(long, value_name = "E")]
        experiment: Option<String>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Rerun a commit's experiments in a temporary worktree with this binary and check that
    /// every stage key and output hash matches the archived ones; exit 1 when not.
    Rerun {
        /// The commit.
        commit: String,
        /// Only this experiment.
        #[arg(long, value_name = "E")]
        experiment: Option<String>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Write an HTML page of the archived entries with a plot of each headline metric
    /// against commit order.
    History {
        /// Only this experiment.
        #[arg(long, value_name = "E")]
        experiment: Option<String>,
        /// Where to write it [default: DIR/history.html].
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
}

/// `photomatch archive …`.
pub fn run(cli: &super::Cli, args: &ArchiveArgs) -> anyhow::Result<ExitCode> {
    let archive = Archive::open(&args.dir);
    match &args.action {
        None => super::run(
            cli,
            &super::RunArgs {
                files: args.files.clone(),
                jobs: args.jobs,
                force: None,
                dry_run: false,
                json: false,
                reports: args.reports.clone(),
                archive: true,
                allow_dirty: args.allow_dirty,
                archive_dir: args.dir.clone(),
            },
        ),
        Some(Action::List { experiment, json }) => list(&archive, experiment.as_deref(), *json),
        Some(Action::Show { commit, experiment, json }) => show(&archive, commit, experiment.as_deref(), *json),
        Some(Action::Diff { a, b, experiment, json }) => diff_commits(&archive, a, b, experiment.as_deref(), *json),
        Some(Action::Rerun { commit, experiment, json }) => rerun_commit(&archive, commit, experiment.as_deref(), *json),
        Some(Action::History { experiment, out }) => {
            let lines: Vec<Line> = archive
                .index
                .current()?
                .into_iter()
                .filter(|l| experiment.as_ref().is_none_or(|e| &l.experiment == e))
                .collect();
            let out = out.clone().unwrap_or_else(|| args.dir.join("history.html"));
            photomatch::cache::atomic::write(&out, history::page(&lines)?.as_bytes())?;
            println!("{}", out.display());
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// The commit of each manifest, checked before a `run --archive` runs anything: outside a
/// repository, or in a dirty tree without `--allow-dirty`, nothing runs.
pub fn check(files: &[PathBuf], allow_dirty: bool) -> anyhow::Result<()> {
    for file in files {
        Source::of(file, &[], allow_dirty)?;
    }
    Ok(())
}

/// Archives every experiment of `files` after a successful run whose outcomes are
/// `outcomes`, from `cache` into the archive at `dir`.
pub fn archive_run(cli: &super::Cli, files: &[PathBuf], outcomes: &[Outcome], cache: &Cache, dir: &Path, allow_dirty: bool) -> anyhow::Result<()> {
    let archive = Archive::open(dir);
    let keys: HashMap<&str, Hash> = outcomes.iter().filter_map(|o| Some((o.label.as_str(), o.key?))).collect();
    for file in files {
        let planned = super::load_and_plan(std::slice::from_ref(file)).with_context(|| format!("planning {} again to archive it", file.display()))?;
        let experiment = &planned.experiments[0];
        let mut reads: Vec<PathBuf> = experiment.reads.clone();
        reads.extend(planned.nodes.iter().flat_map(|n| n.stage.files()));
        reads.sort();
        reads.dedup();
        let source = Source::of(file, &reads, allow_dirty)?;
        let mut stages = Vec::new();
        for node in &planned.nodes {
            let key = *keys
                .get(node.label.as_str())
                .with_context(|| format!("{}: the run has no key for it", node.label))?;
            let result = cache
                .record(&key)?
                .with_context(|| format!("{}: no result in {} to archive", node.label, cache.root().display()))?;
            stages.push(Stage {
                label: node.label.clone(),
                kind: node.stage.kind().to_string(),
                key,
                seconds: result.seconds,
                reproducible: node.stage.reproducible(),
                outputs: result.outputs,
            });
        }
        let finished = Finished {
            experiment: experiment.name.clone(),
            manifest: file.clone(),
            reads,
            stages,
            report: planned.nodes[planned.reports[0].0].label.clone(),
        };
        let (line, stored) = record(&archive, &source, &finished, cache)?;
        if !cli.quiet {
            eprintln!(
                "archived {} at {} ({}){} in {}: {} new objects ({} bytes), {} already held",
                line.experiment,
                short(&line.commit.hash),
                line.commit.subject,
                if line.dirty.is_some() { ", dirty" } else { "" },
                dir.display(),
                stored.new,
                stored.bytes,
                stored.held
            );
        }
    }
    Ok(())
}

/// The first 12 digits of a commit hash.
fn short(hash: &str) -> &str {
    &hash[..hash.len().min(12)]
}

/// `name=value±σ` for each metric.
fn metrics_text(line: &Line) -> String {
    line.metrics
        .iter()
        .map(|m| match m.uncertainty {
            Some(s) => format!(
                "{}={}±{}",
                m.name,
                photomatch::report::format::number(m.value),
                photomatch::report::format::number(s)
            ),
            None => format!("{}={}", m.name, photomatch::report::format::number(m.value)),
        })
        .collect::<Vec<_>>()
        .join("  ")
}

fn list(archive: &Archive, experiment: Option<&str>, json: bool) -> anyhow::Result<ExitCode> {
    let lines: Vec<Line> = archive
        .index
        .current()?
        .into_iter()
        .filter(|l| experiment.is_none_or(|e| l.experiment == e))
        .collect();
    if json {
        println!("{}", serde_json::to_string_pretty(&lines)?);
        return Ok(ExitCode::SUCCESS);
    }
    for l in &lines {
        println!(
            "{}  {}  {}{}  {}  {}",
            short(&l.commit.hash),
            l.commit.date,
            l.experiment,
            if l.dirty.is_some() { " (dirty)" } else { "" },
            l.commit.subject,
            metrics_text(l)
        );
    }
    if lines.is_empty() {
        eprintln!(
            "{} has no entries{}; `photomatch archive FILE` archives one",
            archive.dir().display(),
            experiment.map_or_else(String::new, |e| format!(" of {e}"))
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The entries of `commit` (of `experiment` when given).
fn entries(archive: &Archive, commit: &str, experiment: Option<&str>) -> anyhow::Result<Vec<Entry>> {
    let hash = archive.resolve(commit)?;
    archive.at(&hash, experiment)?.iter().map(|l| archive.entry(l)).collect()
}

fn show(archive: &Archive, commit: &str, experiment: Option<&str>, json: bool) -> anyhow::Result<ExitCode> {
    let entries = entries(archive, commit, experiment)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&entries)?);
        return Ok(ExitCode::SUCCESS);
    }
    let mut out = String::new();
    for e in &entries {
        out += &format!("{} at {} ({}, {})\n", e.experiment, e.commit.hash, e.commit.date, e.commit.subject);
        if let Some(d) = &e.dirty {
            out += &format!("  dirty: diff {} changes {}\n", d.diff.short(), d.files.join(", "));
        }
        out += &format!("  manifest: {} (object {})\n", e.manifest.path, e.manifest.object.short());
        out += &format!(
            "  tool: {} built from {}, {}\n",
            e.tool.version,
            e.tool.commit.as_deref().unwrap_or("an unknown commit"),
            e.tool.toolchain.as_deref().unwrap_or("unknown toolchain")
        );
        out += &format!(
            "  machine: {} cores, {}, {}\n",
            e.machine.cores,
            e.machine.cpu.as_deref().unwrap_or("unknown CPU"),
            e.machine.os
        );
        out += &format!("  inputs: {} files\n", e.inputs.len());
        for (path, h) in &e.inputs {
            out += &format!("    {}  {path}\n", h.short());
        }
        out += &format!(
            "  stages: {} ({} s of wall time)\n",
            e.stages.len(),
            photomatch::report::format::number(e.wall_seconds())
        );
        for s in &e.stages {
            out += &format!("    {}  {:<18} {:>8.3} s  {}\n", s.key.short(), s.kind, s.seconds, s.label);
        }
        out += "  metrics:\n";
        for m in &e.metrics {
            let sigma = m
                .uncertainty
                .map_or_else(String::new, |s| format!(" ± {}", photomatch::report::format::number(s)));
            out += &format!("    {} = {}{sigma}\n", m.name, photomatch::report::format::number(m.value));
        }
        for (name, h) in &e.report {
            out += &format!("  report {name}: {}\n", archive.store.path(h).display());
        }
    }
    print!("{out}");
    Ok(ExitCode::SUCCESS)
}

fn diff_commits(archive: &Archive, a: &str, b: &str, experiment: Option<&str>, json: bool) -> anyhow::Result<ExitCode> {
    let (ea, eb) = (entries(archive, a, experiment)?, entries(archive, b, experiment)?);
    let diffs: Vec<Diff> = ea
        .iter()
        .filter_map(|x| eb.iter().find(|y| y.experiment == x.experiment).map(|y| diff(x, y)))
        .collect();
    if diffs.is_empty() {
        anyhow::bail!("the two commits have no experiment archived at both; `photomatch archive list` shows what each has");
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&diffs)?);
        return Ok(ExitCode::SUCCESS);
    }
    let n = photomatch::report::format::number;
    let opt = |x: Option<f64>| x.map_or_else(|| "-".to_string(), n);
    let mut out = String::new();
    for d in &diffs {
        out += &format!(
            "{}: {} ({}) → {} ({})\n",
            d.experiment,
            short(&d.a.hash),
            d.a.subject,
            short(&d.b.hash),
            d.b.subject
        );
        out += &format!("  {:<20} {:>12} {:>12} {:>12} {:>10}\n", "metric", "a", "b", "b − a", "σ");
        for m in &d.metrics {
            let flag = match m.beyond_noise {
                Some(true) => format!("BEYOND NOISE (> {} σ)", photomatch::archive::metrics::FLAG_SIGMAS),
                Some(false) => "within noise".to_string(),
                None => "no uncertainty recorded".to_string(),
            };
            out += &format!(
                "  {:<20} {:>12} {:>12} {:>12} {:>10}  {flag}\n",
                m.name,
                opt(m.a),
                opt(m.b),
                opt(m.difference),
                opt(m.sigma)
            );
        }
        let hash = |h: Option<Hash>| h.map_or_else(|| "(none)".to_string(), |h| h.short());
        out += &format!("  stages whose keys differ (their parameters, inputs or code changed): {}\n", d.stages.len());
        for s in &d.stages {
            out += &format!("    {}  {} → {}\n", s.name, hash(s.a), hash(s.b));
        }
        out += &format!("  input files that differ: {}\n", d.inputs.len());
        for f in &d.inputs {
            out += &format!("    {}  {} → {}\n", f.name, hash(f.a), hash(f.b));
        }
    }
    print!("{out}");
    Ok(ExitCode::SUCCESS)
}

fn rerun_commit(archive: &Archive, commit: &str, experiment: Option<&str>, json: bool) -> anyhow::Result<ExitCode> {
    let entries = entries(archive, commit, experiment)?;
    let repo = Repo::containing(Path::new(".")).context("`archive rerun` checks the commit out of the repository of the working directory")?;
    let exe = std::env::current_exe().context("finding this binary to rerun with")?;
    let reruns = entries.iter().map(|e| rerun(&repo, e, &exe)).collect::<anyhow::Result<Vec<_>>>()?;
    let all = reruns.iter().all(|r| r.reproduced());
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "reproduced": all, "reruns": reruns }))?);
    } else {
        let mut out = String::new();
        for r in &reruns {
            out += &format!("{} at {} rerun with {}\n", r.experiment, short(&r.commit.hash), r.binary);
            if let Some(note) = &r.note {
                out += &format!("  note: {note}\n");
            }
            for s in &r.stages {
                let what = match s.verdict {
                    Verdict::Reproduced => "reproduced: same key, same bytes".to_string(),
                    Verdict::KeyReproduced => "same key (its outputs hold measured times, not compared)".to_string(),
                    Verdict::Failed => format!(
                        "REPRODUCIBILITY FAILURE: same key, different output ({})",
                        s.differing.keys().cloned().collect::<Vec<_>>().join(", ")
                    ),
                    Verdict::KeyChanged => "key differs: its parameters, inputs or the code changed since".to_string(),
                    Verdict::Missing => "only one of the two runs has this stage".to_string(),
                };
                out += &format!("  {}  {what}\n", s.label);
            }
            let failures = r.failures().count();
            out += &match (r.reproduced(), failures) {
                (true, _) => "  every stage key and output hash matches the archive\n".to_string(),
                (false, 0) => "  not reproduced: some keys differ (see above)\n".to_string(),
                (false, n) => format!("  not reproduced: {n} reproducibility failures\n"),
            };
        }
        print!("{out}");
    }
    Ok(if all { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}
