//! The command line: `validate`, `run`, `status`, `gc`, `verify`, `color`, `brdf`, `compare`, `ies`,
//! `archive`.
//!
//! Exit codes: 0 success; 1 a manifest is invalid, a stage failed or a file cannot be read;
//! 2 bad usage: whatever clap rejects, and the [`UsageError`]s found after parsing. A closed
//! pipe ends the program quietly (see [`main`]).

mod archive;
mod brdf;
mod color;
mod compare;
mod ies;
mod logging;
mod summary;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context as _;
use clap::{Args, CommandFactory as _, FromArgMatches as _, Parser, Subcommand};

use photomatch::cache::{CACHE_ENV, Cache, Hash};
use photomatch::dag::{Force, Invocation, LoggedExperiment, Node, NodeId, Outcome, PlanBuilder, PlanLog, Published, RunOptions, StageStatus, State, StatusState};
use photomatch::manifest::{self, Experiment};
use photomatch::report::SWEEP_CSV;

/// Reruns a physically based photo-matching study end to end, reproducibly.
#[derive(Parser, Debug)]
#[command(name = "photomatch", version, about)]
struct Cli {
    /// More log output (-v: stage starts and ends, -vv: debug). RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    /// Only errors; no progress bars.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// The cache directory [default: $PHOTOMATCH_CACHE, else ./cache].
    #[arg(long, global = true, value_name = "DIR")]
    cache: Option<PathBuf>,
    /// When stderr is not a terminal: seconds between two progress lines of a stage in the
    /// log (0: at every step). On a terminal, progress bars show instead.
    #[arg(long, global = true, value_name = "SECONDS", default_value = "5", value_parser = parse_seconds)]
    progress_every: Duration,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Check manifests (schema, files, names, sweeps) without running anything.
    Validate {
        /// Manifests (`experiments/*.yaml`).
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Run the stages that are not up to date, then write each experiment's report.
    Run(RunArgs),
    /// Show every stage as up to date, stale (with the first reason) or never run.
    Status {
        /// Manifests.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Where `run` writes reports (to list them in the JSON).
        #[arg(long, value_name = "DIR", default_value = "reports")]
        reports: PathBuf,
    },
    /// Remove cached objects no record references, records whose objects are missing, and
    /// leftovers of interrupted runs.
    Gc {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Check the whole cache: every record parses, every object hashes to its name, has the
    /// recorded size and is read-only. Exit 1 when anything is wrong (and not repaired).
    Verify {
        /// Remove damaged records and objects (so the next run recomputes them) and make
        /// writable objects read-only.
        #[arg(long)]
        repair: bool,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Colour of reflectance samples under an illuminant: XYZ, xy, Lab, sRGB, and the error
    /// of an N-bin spectral representation.
    Color(color::ColorArgs),
    /// What a material does: albedo and adjoint albedo over 0°–89.9°, reciprocity error,
    /// χ² p-value of its sampler, invalid samples.
    Brdf(brdf::BrdfArgs),
    /// A render EXR against a photo: exposure, metrics, and whether the difference is more
    /// than the render's Monte Carlo noise; `--out DIR` writes the figures.
    Compare(compare::CompareArgs),
    /// What an IES LM-63 luminaire file says: its grid, symmetry and factors, the flux its
    /// candela table integrates to against the lumens it states, and its peak intensity.
    Ies(ies::IesArgs),
    /// Run manifests and archive each experiment's results against the git commit holding
    /// it; `archive list | show | diff | rerun | history` read the archive.
    Archive(archive::ArchiveArgs),
}

#[derive(Args, Debug)]
struct RunArgs {
    /// Manifests.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Stages at once, and threads inside them [default: all cores].
    #[arg(short, long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    jobs: Option<u16>,
    /// Rerun every stage, or with a KIND (`--force=render`) every stage of that kind.
    #[arg(long, value_name = "KIND", num_args = 0..=1, require_equals = true, default_missing_value = "")]
    force: Option<String>,
    /// Print what would run and why; run nothing.
    #[arg(long)]
    dry_run: bool,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
    /// Where reports are written: DIR/<experiment>/report.html.
    #[arg(long, value_name = "DIR", default_value = "reports")]
    reports: PathBuf,
    /// After a successful run, archive each experiment's results against its git commit
    /// (as `photomatch archive` does).
    #[arg(long)]
    archive: bool,
    /// With --archive: archive even though the work tree has uncommitted changes (the
    /// entry records the diff's hash and the changed files).
    #[arg(long, requires = "archive")]
    allow_dirty: bool,
    /// With --archive: the archive directory.
    #[arg(long, value_name = "DIR", default_value = photomatch::archive::DEFAULT_DIR)]
    archive_dir: PathBuf,
}

/// A mistake on the command line that only shows once the command runs (a `--force` kind
/// no stage of the plan has, bins `--bin-range` cannot hold): exit code 2, as for the
/// mistakes clap finds while parsing.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Parses the command line, runs the command, and turns errors into messages and exit codes.
pub fn main() -> ExitCode {
    default_sigpipe();
    let matches = Cli::command().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    logging::init(cli.verbose, cli.quiet, cli.progress_every);
    match dispatch(&cli) {
        Ok(code) => code,
        Err(e) => match e.downcast_ref::<UsageError>() {
            Some(usage) => {
                let mut cmd = Cli::command();
                cmd.build();
                let sub = matches.subcommand_name().and_then(|name| cmd.find_subcommand_mut(name)).expect("a command ran, so one was given");
                sub.error(clap::error::ErrorKind::ValueValidation, usage).exit()
            }
            None => {
                eprintln!("error: {e:#}");
                ExitCode::FAILURE
            }
        },
    }
}

/// A number of seconds, zero or more.
fn parse_seconds(s: &str) -> Result<Duration, String> {
    s.parse::<f64>().ok().and_then(|t| Duration::try_from_secs_f64(t).ok()).ok_or_else(|| format!("{s:?} is not a number of seconds (0 or more)"))
}

/// Gives SIGPIPE its default action back. Rust ignores it, which turns a write to a closed
/// pipe (`photomatch status | head -1`) into an error, and `println!` panics on that error;
/// with the default action the program ends at that write, quietly, as any Unix tool does.
/// Nothing is lost: a run's cache is safe against being killed at any moment.
fn default_sigpipe() {
    // SAFETY: called first in `main`, before any other thread exists; it only changes what
    // the process does on SIGPIPE.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn dispatch(cli: &Cli) -> anyhow::Result<ExitCode> {
    match &cli.command {
        Command::Validate { files } => validate(cli, files),
        Command::Run(args) => run(cli, args),
        Command::Status { files, json, reports } => status(cli, files, *json, reports),
        Command::Gc { json } => {
            let stats = open_cache(cli)?.gc()?;
            if *json {
                println!("{}", serde_json::to_string_pretty(&stats)?);
            } else {
                println!(
                    "removed {} records whose objects are missing, {} unreferenced objects ({} bytes) and {} leftovers of interrupted runs",
                    stats.records, stats.objects, stats.bytes, stats.leftovers
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Verify { repair, json } => verify(cli, *repair, *json),
        Command::Color(args) => color::run(args).map(|()| ExitCode::SUCCESS),
        Command::Brdf(args) => brdf::run(args).map(|()| ExitCode::SUCCESS),
        Command::Compare(args) => compare::run(args).map(|()| ExitCode::SUCCESS),
        Command::Ies(args) => ies::run(args).map(|()| ExitCode::SUCCESS),
        Command::Archive(args) => archive::run(cli, args),
    }
}

fn verify(cli: &Cli, repair: bool, json: bool) -> anyhow::Result<ExitCode> {
    let found = open_cache(cli)?.verify(repair)?;
    if json {
        let problems: Vec<serde_json::Value> = found.problems.iter().map(|p| serde_json::json!({ "message": p.to_string(), "problem": p })).collect();
        let json = serde_json::json!({ "records": found.records, "objects": found.objects, "bytes": found.bytes, "problems": problems, "repaired": found.repaired });
        println!("{}", serde_json::to_string_pretty(&json)?);
    } else {
        for p in &found.problems {
            println!("{p}");
        }
        let checked = format!("{} records, {} objects ({} bytes)", found.records, found.objects, found.bytes);
        match (found.problems.len(), found.repaired) {
            (0, _) => println!("checked {checked}: all intact"),
            (n, false) => println!("checked {checked}: {n} problems; `photomatch verify --repair` removes what is damaged, and the next run recomputes it"),
            (n, true) => println!("checked {checked}: {n} problems, repaired; the next run recomputes what was removed"),
        }
    }
    Ok(if found.problems.is_empty() || found.repaired { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

/// The cache directory this invocation uses (not created).
fn cache_root(cli: &Cli) -> PathBuf {
    cli.cache.clone().or_else(|| std::env::var_os(CACHE_ENV).map(PathBuf::from)).unwrap_or_else(|| PathBuf::from("cache"))
}

fn open_cache(cli: &Cli) -> anyhow::Result<Cache> {
    Cache::open(cache_root(cli))
}

/// The loaded experiments and their plan, or every problem found (already printed).
struct Planned {
    experiments: Vec<Experiment>,
    nodes: Vec<Node>,
    reports: Vec<NodeId>,
    /// What planning read or looked at, besides what loading did (`Experiment::reads`).
    plan_reads: Vec<PathBuf>,
}

impl Planned {
    /// Every file and directory loading, checking and planning depended on, and every file
    /// a stage hashes, sorted, each once; not the manifests themselves, which the plan log
    /// compares by content (rewriting one with the same bytes changes nothing).
    fn watched(&self) -> Vec<PathBuf> {
        let loaded = self.experiments.iter().flat_map(|e| e.reads.iter().cloned());
        let hashed = self.nodes.iter().flat_map(|n| n.stage.files());
        let mut all: std::collections::BTreeSet<PathBuf> = loaded.chain(self.plan_reads.iter().cloned()).chain(hashed).collect();
        for e in &self.experiments {
            all.remove(&e.source.file);
        }
        all.into_iter().collect()
    }

    /// The experiments as the plan log remembers them.
    fn logged_experiments(&self) -> Vec<LoggedExperiment> {
        self.experiments.iter().zip(&self.reports).map(|(e, r)| LoggedExperiment { file: e.source.file.clone(), name: e.name.clone(), variants: e.variants.len(), report: r.0 }).collect()
    }

    /// The plan log of this plan with these keys (one per node; `None` where a stage's key
    /// could not be computed), reusing what the previous log of `invocation` still holds.
    fn log(&self, invocation: &Invocation, keys: impl IntoIterator<Item = Option<Hash>>, cache: &Cache) -> PlanLog {
        let nodes = self.nodes.iter().zip(keys).map(|(n, k)| (n.label.clone(), n.stage.kind().to_string(), k)).collect();
        let previous = PlanLog::logged(cache.root(), invocation);
        PlanLog::new(invocation, &self.watched(), self.logged_experiments(), nodes, cache, previous.as_ref())
    }
}

/// Loads, checks and plans every manifest; prints every problem of every file.
fn load_and_plan(files: &[PathBuf]) -> Option<Planned> {
    let mut experiments = Vec::new();
    let mut errors = 0;
    for file in files {
        match manifest::load(file) {
            Ok(e) => experiments.push(e),
            Err(d) => {
                eprintln!("{d}");
                errors += d.0.len();
            }
        }
    }
    let mut names: Vec<&str> = experiments.iter().map(|e| e.name.as_str()).collect();
    names.sort();
    if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
        eprintln!("error: two manifests are named `{}`; experiment names (file stems) must be unique", w[0]);
        return None;
    }
    let mut builder = PlanBuilder::default();
    let mut reports = Vec::new();
    let mut plan_reads = Vec::new();
    for e in &experiments {
        match photomatch::stages::plan_experiment(e, &mut builder) {
            Ok(planned) => {
                reports.push(planned.report);
                plan_reads.extend(planned.reads);
            }
            Err(err) => {
                match err.downcast_ref::<photomatch::stages::LocatedError>() {
                    Some(at) => eprintln!("{}", e.source.at_location(&at.location, &at.message)),
                    None => eprintln!("{}: error: {err:#}", e.source.file.display()),
                }
                errors += 1;
            }
        }
    }
    (errors == 0).then(|| Planned { nodes: builder.into_nodes(), experiments, reports, plan_reads })
}

fn validate(cli: &Cli, files: &[PathBuf]) -> anyhow::Result<ExitCode> {
    // A plan log that is still fresh proves these manifests were loaded, checked and planned
    // without a problem by this binary, with every file they depend on as it is now.
    let invocation = Invocation::current(files)?;
    let (experiments, stages) = match PlanLog::fresh(&cache_root(cli), &invocation) {
        Some(log) => {
            tracing::info!("nothing changed since the plan log of these manifests was written: they were valid");
            (log.experiments, log.nodes.len())
        }
        None => {
            let Some(planned) = load_and_plan(files) else { return Ok(ExitCode::FAILURE) };
            (planned.logged_experiments(), planned.nodes.len())
        }
    };
    for e in &experiments {
        println!("{}: ok ({} variant{})", e.file.display(), e.variants, if e.variants == 1 { "" } else { "s" });
    }
    println!("{stages} stages planned");
    Ok(ExitCode::SUCCESS)
}

/// The plan log of `invocation` when it is fresh and every stage's result in it is whole in
/// the cache: the no-op case, answered without loading or planning anything.
fn up_to_date_log(cache: &Cache, invocation: &Invocation) -> Option<PlanLog> {
    let log = PlanLog::fresh(cache.root(), invocation).filter(|log| log.results(cache).is_some())?;
    tracing::info!("nothing changed since the plan log of these manifests was written: {} stages up to date", log.nodes.len());
    Some(log)
}

fn run(cli: &Cli, args: &RunArgs) -> anyhow::Result<ExitCode> {
    let started = std::time::Instant::now();
    if args.archive {
        archive::check(&args.files, args.allow_dirty)?;
    }
    let cache = open_cache(cli)?;
    let invocation = Invocation::current(&args.files)?;
    let (outcomes, mut log, replanned) = match up_to_date_log(&cache, &invocation).filter(|_| args.force.is_none()) {
        Some(log) => {
            let outcomes = log.nodes.iter().map(|n| Outcome { label: n.label.clone(), kind: n.kind.clone(), key: n.key, state: State::Cached, seconds: 0.0 }).collect();
            (outcomes, log, false)
        }
        None => {
            let Some(planned) = load_and_plan(&args.files) else { return Ok(ExitCode::FAILURE) };
            let force = force(&planned, args.force.as_deref())?;
            let jobs = args.jobs.map(usize::from).unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            let outcomes = photomatch::dag::run(&planned.nodes, &cache, &RunOptions { jobs, force, dry_run: args.dry_run })?;
            let log = planned.log(&invocation, outcomes.iter().map(|o| o.key), &cache);
            (outcomes, log, true)
        }
    };
    let before = log.published.clone();
    let reports = if args.dry_run {
        Vec::new()
    } else {
        let partial = outcomes.iter().any(|o| matches!(o.state, State::Failed { .. } | State::Skipped { .. }));
        publish_reports(&cache, &mut log, &args.reports, partial)?
    };
    // A no-op leaves the log as it was: nothing to write.
    if replanned || log.published != before {
        log.save(&cache, &invocation)?;
    }
    let results: std::collections::HashMap<&str, _> = log.nodes.iter().filter_map(|n| Some((n.label.as_str(), n.result.as_ref()?))).collect();
    let outputs = |label: &str| -> BTreeMap<String, PathBuf> {
        results
            .get(label)
            .into_iter()
            .flat_map(|r| &r.outputs)
            .map(|(name, object)| {
                (
                    name.clone(),
                    std::path::absolute(cache.object_path(object)).unwrap_or_else(|_| cache.object_path(object)),
                )
            })
            .collect()
    };
    let summary = summary::Summary::new(&outcomes, &outputs, reports, started.elapsed().as_secs_f64());
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    }
    if !cli.quiet || summary.failed > 0 {
        eprint!("{}", summary.screen(&outcomes));
    }
    if args.archive && summary.failed == 0 && !args.dry_run {
        archive::archive_run(cli, &args.files, &outcomes, &cache, &args.archive_dir, args.allow_dirty)?;
    }
    Ok(if summary.failed > 0 { ExitCode::FAILURE } else { ExitCode::SUCCESS })
}

/// What `--force[=KIND]` asks for, checked against the plan.
fn force(planned: &Planned, arg: Option<&str>) -> anyhow::Result<Force> {
    Ok(match arg {
        None => Force::Nothing,
        Some("") => Force::All,
        Some(kind) => {
            let mut kinds: Vec<&str> = planned.nodes.iter().map(|n| n.stage.kind()).collect();
            kinds.sort();
            kinds.dedup();
            if !kinds.contains(&kind) {
                return Err(UsageError(format!("--force={kind}: no stage of that kind is planned (planned kinds: {})", kinds.join(", "))).into());
            }
            Force::Kind(kind.to_string())
        }
    })
}

/// Copies every output of each experiment's finished report stage (`report.html`,
/// `summary.json` and a sweep's `sweep.csv`) to `DIR/<experiment>/`, each by an atomic
/// rename, and returns where they are. A file that is still the copy this plan published
/// before (by its fingerprint, in the plan log) is not read, nor is one whose content is
/// already the same, so a no-op run reads and writes no report. `partial`: some stage failed, so a report may be partial (its summary says).
fn publish_reports(cache: &Cache, log: &mut PlanLog, dir: &Path, partial: bool) -> anyhow::Result<Vec<summary::ReportPaths>> {
    let mut out = Vec::new();
    let mut published = Vec::new();
    for e in &log.experiments {
        let Some(result) = &log.nodes[e.report].result else { continue };
        let target = dir.join(&e.name);
        if result.output(SWEEP_CSV).is_none() {
            // No sweep: a sweep.csv left by an earlier run of the experiment is not its table.
            let stale = target.join(SWEEP_CSV);
            match std::fs::remove_file(&stale) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e).with_context(|| format!("removing {}", stale.display())),
                _ => {}
            }
        }
        for (name, object) in &result.outputs {
            let dst = target.join(name);
            if let Some(p) = log.published.iter().find(|p| p.path == dst).filter(|p| p.holds(object)) {
                published.push(p.clone());
                continue;
            }
            let src = cache.object_path(object);
            let new = std::fs::read(&src).with_context(|| format!("reading {}", src.display()))?;
            if std::fs::read(&dst).ok().as_deref() != Some(&new[..]) {
                let parent = dst.parent().expect("a report file has a directory");
                std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
                // Replaced whole, never rewritten in place: a reader, or a crash, never
                // sees half a report.
                photomatch::cache::atomic::write(&dst, &new)?;
            }
            published.extend(Published::now(dst, *object));
        }
        let incomplete = match result.output("summary.json") {
            Some(h) if partial => {
                let path = cache.object_path(&h);
                let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?).with_context(|| format!("parsing {}", path.display()))?;
                summary["incomplete"].as_str().map(str::to_string)
            }
            _ => None,
        };
        out.push(summary::ReportPaths { experiment: e.name.clone(), html: target.join("report.html"), summary: target.join("summary.json"), incomplete });
    }
    log.published = published;
    Ok(out)
}

fn status(cli: &Cli, files: &[PathBuf], json: bool, reports_dir: &Path) -> anyhow::Result<ExitCode> {
    let cache = open_cache(cli)?;
    let invocation = Invocation::current(files)?;
    let (lines, log) = match up_to_date_log(&cache, &invocation) {
        Some(log) => {
            let lines = log.nodes.iter().map(|n| StageStatus { label: n.label.clone(), kind: n.kind.clone(), key: n.key, state: StatusState::UpToDate, stale: None }).collect();
            (lines, log)
        }
        None => {
            let Some(planned) = load_and_plan(files) else { return Ok(ExitCode::FAILURE) };
            let lines: Vec<StageStatus> = photomatch::dag::status(&planned.nodes, &cache);
            let log = planned.log(&invocation, lines.iter().map(|l| l.key), &cache);
            log.save(&cache, &invocation)?;
            (lines, log)
        }
    };
    if json {
        let stages: Vec<serde_json::Value> = lines
            .iter()
            .zip(&log.nodes)
            .map(|(l, n)| {
                let seconds = n.result.as_ref().filter(|_| l.stale.is_none()).map(|r| r.seconds);
                serde_json::json!({ "label": l.label, "kind": l.kind, "key": l.key, "state": l.state, "reason": l.stale, "seconds": seconds })
            })
            .collect();
        let reports: Vec<PathBuf> = log.experiments.iter().map(|e| reports_dir.join(&e.name).join("report.html")).filter(|p| p.is_file()).collect();
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "stages": stages, "reports": reports }))?);
        return Ok(ExitCode::SUCCESS);
    }
    let width = lines.iter().map(|l| l.label.len()).max().unwrap_or(0);
    let mut out = String::new();
    for l in &lines {
        let key = l.key.map_or_else(|| "-".repeat(12), |k| k.short());
        let state = match (l.state, &l.stale) {
            (StatusState::Stale, Some(why)) => format!("stale: {why}"),
            (StatusState::NeverRun, _) => "never run".to_string(),
            _ => "up to date".to_string(),
        };
        out += &format!("{:width$}  {key}  {state}\n", l.label);
    }
    let stale = lines.iter().filter(|l| l.stale.is_some()).count();
    out += &format!("{} stages, {} up to date, {stale} to run\n", lines.len(), lines.len() - stale);
    print!("{out}");
    Ok(ExitCode::SUCCESS)
}
