//! The executor: computes every stage's key, decides what is up to date, and runs the rest
//! in parallel, each stage in a work directory whose outputs move into the cache.
//!
//! Parallelism: stages run as tasks of one rayon pool of `jobs` threads, the same pool the
//! stages' own `par_iter`s run in (rayon uses the pool of the thread it is called from), so
//! stages and the renderer's pixel loops together never use more than `jobs` threads.
//!
//! Failure isolation: a stage that fails (an error or a panic) stops its dependents; stages
//! that do not depend on it still run. Its error goes to a log file in the cache.
//!
//! Each input artifact a stage sees carries, besides the metadata its stage recorded,
//! `photomatch.key` (the input's key) and `photomatch.seconds` (the wall time of its run).

use std::collections::BTreeMap;
use std::panic::AssertUnwindSafe;
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use tracing_indicatif::span_ext::IndicatifSpanExt as _;

use super::key::stage_key;
use super::plan::Node;
use super::status::stale_reason;
use crate::cache::{Cache, FileHash, Fingerprint, Hash, Record, StatCache};
use crate::stage::{Artifact, StageContext};

/// Metadata key the executor adds to every input artifact: the input's stage key (hex).
pub const META_KEY: &str = "photomatch.key";
/// Metadata key the executor adds to every input artifact: wall time of the input's run, s.
pub const META_SECONDS: &str = "photomatch.seconds";

/// What to rerun regardless of the cache.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub enum Force {
    /// Nothing: reuse every finished stage.
    #[default]
    Nothing,
    /// Every stage.
    All,
    /// Every stage of this kind.
    Kind(String),
}

/// How to run a plan.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Stages (and rayon threads) at once.
    pub jobs: usize,
    /// What to rerun anyway.
    pub force: Force,
    /// Only say what would run.
    pub dry_run: bool,
}

/// What happened to one stage.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "state", content = "detail")]
pub enum State {
    /// A finished record existed; nothing ran.
    Cached,
    /// It ran and finished now.
    Ran,
    /// `--dry-run`: it would run, for this reason.
    WouldRun(String),
    /// It failed; the message and the log file.
    Failed {
        /// The error.
        error: String,
        /// Where the full log is.
        log: Option<PathBuf>,
    },
    /// It did not run because an input failed.
    Skipped {
        /// The label of the failed stage upstream.
        because: String,
    },
}

/// One stage's outcome.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Outcome {
    /// The node's label.
    pub label: String,
    /// The stage kind.
    pub kind: String,
    /// The stage key (hex), when it could be computed.
    pub key: Option<Hash>,
    /// What happened.
    #[serde(flatten)]
    pub state: State,
    /// Wall time of the run now, or of the run that made the cached record.
    pub seconds: f64,
}

/// A node's key and the fingerprints of its files, computed before anything runs.
#[derive(Debug, Clone)]
pub struct Keyed {
    /// The stage key.
    pub key: Hash,
    /// Each file with its hash and stat fingerprint (to check it did not change).
    pub files: Vec<(PathBuf, Hash, Fingerprint)>,
    /// `(role, key)` of each input.
    pub inputs: Vec<(String, Hash)>,
}

/// Computes every node's key in plan order (inputs before their dependents). A node whose
/// files cannot be read, or whose input has no key, gets the error instead.
pub fn keys(nodes: &[Node], stat: &mut StatCache) -> Vec<Result<Keyed, String>> {
    let mut out: Vec<Result<Keyed, String>> = Vec::with_capacity(nodes.len());
    for node in nodes {
        let keyed = (|| {
            let mut inputs = Vec::with_capacity(node.deps.len());
            for (role, id) in &node.deps {
                match &out[id.0] {
                    Ok(k) => inputs.push((role.clone(), k.key)),
                    Err(_) => return Err(format!("input `{role}` ({}) has no key", nodes[id.0].label)),
                }
            }
            let mut files = Vec::new();
            for path in node.stage.files() {
                let (hash, stat) = stat.hash(&path).map_err(|e| format!("{e:#}"))?;
                files.push((path, hash, stat));
            }
            let hashes: Vec<Hash> = files.iter().map(|f| f.1).collect();
            let key = stage_key(node.stage.kind(), node.stage.version(), &node.stage.params(), &hashes, &inputs);
            Ok(Keyed { key, files, inputs })
        })();
        out.push(keyed);
    }
    out
}

/// Runs the plan: reuses finished stages, runs the rest (or, with `dry_run`, says why they
/// would run). Returns every stage's outcome in plan order; the stat cache is saved.
pub fn run(nodes: &[Node], cache: &Cache, opts: &RunOptions) -> anyhow::Result<Vec<Outcome>> {
    let _shared = cache.shared()?;
    let mut stat = StatCache::load(&cache.stat_cache_path());
    let keyed = keys(nodes, &mut stat);
    stat.save(&cache.stat_cache_path())?;
    let forced = |node: &Node| match &opts.force {
        Force::Nothing => false,
        Force::All => true,
        Force::Kind(k) => node.stage.kind() == k,
    };
    let mut outcomes: Vec<Outcome> = nodes
        .iter()
        .zip(&keyed)
        .map(|(node, k)| {
            let (key, state) = match k {
                Err(e) => (None, State::Failed { error: e.clone(), log: None }),
                Ok(k) if !forced(node) && cache.has_record(&k.key) => (Some(k.key), State::Cached),
                Ok(k) => (Some(k.key), State::WouldRun(String::new())),
            };
            Outcome { label: node.label.clone(), kind: node.stage.kind().to_string(), key, state, seconds: 0.0 }
        })
        .collect();
    // Failures known before running stop their dependents.
    for i in 0..nodes.len() {
        if let Some(because) = failed_input(nodes, &outcomes, i) {
            outcomes[i].state = State::Skipped { because };
        }
    }
    if opts.dry_run {
        for (i, o) in outcomes.iter_mut().enumerate() {
            if let (State::WouldRun(why), Ok(k)) = (&mut o.state, &keyed[i]) {
                *why = if forced(&nodes[i]) { "forced".to_string() } else { stale_reason(cache, &nodes[i], k).to_string() };
            }
        }
        return Ok(outcomes);
    }
    for (o, k) in outcomes.iter_mut().zip(&keyed) {
        if let (State::Cached, Ok(k)) = (&o.state, k) {
            o.seconds = cache.record(&k.key).ok().flatten().map_or(0.0, |r| r.seconds);
        }
    }
    execute(nodes, cache, opts, &keyed, &mut outcomes)?;
    Ok(outcomes)
}

/// The label of the first input of node `i` that failed or was skipped.
fn failed_input(nodes: &[Node], outcomes: &[Outcome], i: usize) -> Option<String> {
    nodes[i].deps.iter().find_map(|(_, id)| match &outcomes[id.0].state {
        State::Failed { .. } => Some(outcomes[id.0].label.clone()),
        State::Skipped { because } => Some(because.clone()),
        _ => None,
    })
}

/// Runs every `WouldRun` node once its inputs are done.
fn execute(nodes: &[Node], cache: &Cache, opts: &RunOptions, keyed: &[Result<Keyed, String>], outcomes: &mut [Outcome]) -> anyhow::Result<()> {
    let pending = |o: &Outcome| matches!(o.state, State::WouldRun(_));
    let mut waiting: Vec<usize> = nodes.iter().map(|n| n.deps.iter().filter(|(_, id)| pending(&outcomes[id.0])).count()).collect();
    let mut dependents: Vec<Vec<usize>> = vec![Vec::new(); nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        for (_, id) in &n.deps {
            dependents[id.0].push(i);
        }
    }
    let mut left = outcomes.iter().filter(|o| pending(o)).count();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(opts.jobs.max(1)).thread_name(|i| format!("stage-{i}")).build().context("starting the worker threads")?;
    let (done_tx, done_rx) = mpsc::channel::<(usize, Result<(State, f64), String>)>();
    let mut running: BTreeMap<usize, (tracing::Span, indicatif::ProgressBar)> = BTreeMap::new();
    pool.in_place_scope(|scope| {
        let start = |i: usize, running: &mut BTreeMap<usize, (tracing::Span, indicatif::ProgressBar)>| {
            let node = &nodes[i];
            let Ok(k) = &keyed[i] else { unreachable!("only keyed nodes are pending") };
            let span = tracing::info_span!("stage", label = %node.label, key = %k.key.short());
            let bar = indicatif::ProgressBar::hidden();
            running.insert(i, (span.clone(), bar.clone()));
            let tx = done_tx.clone();
            let force = opts.force != Force::Nothing;
            scope.spawn(move |_| {
                let result = span.in_scope(|| run_one(node, nodes, k, keyed, cache, bar, force));
                tx.send((i, result)).ok();
            });
        };
        for i in 0..nodes.len() {
            if pending(&outcomes[i]) && waiting[i] == 0 {
                start(i, &mut running);
            }
        }
        while left > 0 {
            let (i, result) = match done_rx.recv_timeout(Duration::from_millis(100)) {
                Ok(done) => done,
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    for (span, bar) in running.values() {
                        if let Some(len) = bar.length() {
                            span.pb_set_length(len);
                            span.pb_set_position(bar.position());
                        }
                    }
                    continue;
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            };
            running.remove(&i);
            left -= 1;
            match result {
                Ok((state, seconds)) => {
                    outcomes[i].state = state;
                    outcomes[i].seconds = seconds;
                    for &d in &dependents[i] {
                        waiting[d] -= 1;
                        if waiting[d] == 0 && pending(&outcomes[d]) {
                            start(d, &mut running);
                        }
                    }
                }
                Err(error) => {
                    let log = keyed[i].as_ref().ok().and_then(|k| cache.write_log(&k.key, &failure_log(&nodes[i], k, &error)).ok());
                    tracing::error!("{} failed: {error}", nodes[i].label);
                    outcomes[i].state = State::Failed { error, log };
                    // Everything downstream is skipped (and no longer waited for).
                    let mut stack = dependents[i].clone();
                    while let Some(d) = stack.pop() {
                        if pending(&outcomes[d]) {
                            outcomes[d].state = State::Skipped { because: nodes[i].label.clone() };
                            left -= 1;
                            stack.extend(&dependents[d]);
                        }
                    }
                }
            }
        }
    });
    Ok(())
}

/// What a failed stage's log file says: which stage, with what, and the error.
fn failure_log(node: &Node, k: &Keyed, error: &str) -> String {
    let params = serde_json::to_string_pretty(&node.stage.params()).unwrap_or_default();
    let files: String = k.files.iter().map(|(p, h, _)| format!("  {} {}\n", h.short(), p.display())).collect();
    let inputs: String = k.inputs.iter().map(|(role, key)| format!("  {role}: {}\n", key.short())).collect();
    format!(
        "stage:   {}\nkind:    {} (version {})\nkey:     {}\nfiles:\n{files}inputs:\n{inputs}params:  {params}\n\nerror: {error}\n",
        node.label,
        node.stage.kind(),
        node.stage.version(),
        k.key
    )
}

/// Runs one stage under its key's lock: inputs from the cache, outputs into it.
fn run_one(node: &Node, nodes: &[Node], k: &Keyed, keyed: &[Result<Keyed, String>], cache: &Cache, bar: indicatif::ProgressBar, force: bool) -> Result<(State, f64), String> {
    let started = Instant::now();
    let _lock = cache.lock(&k.key).map_err(|e| format!("{e:#}"))?;
    // Another process may have finished the same key while this one waited for the lock.
    if !force && let Ok(Some(r)) = cache.record(&k.key) {
        return Ok((State::Cached, r.seconds));
    }
    let mut inputs = BTreeMap::new();
    for (role, id) in &node.deps {
        let Ok(up) = &keyed[id.0] else { unreachable!("a keyed node's inputs are keyed") };
        let record = cache.record(&up.key).map_err(|e| format!("{e:#}"))?.ok_or_else(|| format!("input `{role}` ({}) has no record in the cache", nodes[id.0].label))?;
        let files = record.outputs.iter().map(|(name, h)| (name.clone(), cache.object_path(h))).collect();
        let mut meta = record.meta;
        meta.insert(META_KEY.into(), record.key.to_hex().into());
        meta.insert(META_SECONDS.into(), record.seconds.into());
        inputs.insert(role.clone(), Artifact { files, meta });
    }
    let work = cache.work_dir().map_err(|e| format!("{e:#}"))?;
    let mut ctx = StageContext::new(inputs, work.path().to_path_buf(), bar);
    tracing::info!("running");
    match std::panic::catch_unwind(AssertUnwindSafe(|| node.stage.run(&mut ctx))) {
        Ok(Ok(())) => {}
        Ok(Err(e)) => return Err(format!("{e:#}")),
        Err(panic) => {
            let msg = panic.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| panic.downcast_ref::<String>().cloned()).unwrap_or_default();
            return Err(format!("the stage panicked (a bug in photomatch; please report it): {msg}"));
        }
    }
    for (path, _, stat) in &k.files {
        if Fingerprint::of(path).ok().as_ref() != Some(stat) {
            return Err(format!("{} changed while the stage ran; its result is not kept (run again)", path.display()));
        }
    }
    let mut outputs = BTreeMap::new();
    for entry in walkdir::WalkDir::new(work.path()).sort_by_file_name() {
        let entry = entry.map_err(|e| e.to_string())?;
        if entry.file_type().is_file() {
            let name = entry.path().strip_prefix(work.path()).expect("walkdir stays inside").to_string_lossy().replace('\\', "/");
            let hash = cache.put_object(entry.path()).map_err(|e| format!("{e:#}"))?;
            outputs.insert(name, hash);
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    let record = Record {
        key: k.key,
        kind: node.stage.kind().to_string(),
        version: node.stage.version(),
        label: node.label.clone(),
        params: node.stage.params(),
        files: k.files.iter().map(|(p, h, _)| FileHash { path: p.to_string_lossy().into_owned(), hash: *h }).collect(),
        inputs: k.inputs.clone(),
        outputs,
        meta: ctx.meta().clone(),
        seconds,
    };
    cache.put_record(&record).map_err(|e| format!("{e:#}"))?;
    tracing::info!(seconds, "finished");
    Ok((State::Ran, seconds))
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicUsize, Ordering};

    use super::*;
    use crate::dag::{PlanBuilder, status};

    /// Writes `out.txt` = its text + its files' contents + its inputs' `out.txt`, in order;
    /// counts its runs; fails when the text is "fail".
    struct Concat {
        text: String,
        files: Vec<PathBuf>,
        runs: Arc<AtomicUsize>,
    }

    impl crate::stage::Stage for Concat {
        fn kind(&self) -> &'static str {
            "concat"
        }
        fn version(&self) -> u32 {
            1
        }
        fn params(&self) -> serde_json::Value {
            serde_json::json!({ "text": self.text })
        }
        fn files(&self) -> Vec<PathBuf> {
            self.files.clone()
        }
        fn run(&self, ctx: &mut StageContext) -> anyhow::Result<()> {
            self.runs.fetch_add(1, Ordering::SeqCst);
            anyhow::ensure!(self.text != "fail", "asked to fail");
            let mut out = self.text.clone();
            for f in &self.files {
                out += &std::fs::read_to_string(f)?;
            }
            for a in ctx.inputs().values() {
                out += &std::fs::read_to_string(a.file("out.txt")?)?;
            }
            std::fs::write(ctx.out_dir().join("out.txt"), out)?;
            ctx.set_meta("length", ctx.inputs().len());
            Ok(())
        }
    }

    struct Fixture {
        _dir: tempfile::TempDir,
        cache: Cache,
        input: PathBuf,
        runs: Arc<AtomicUsize>,
    }

    fn fixture() -> Fixture {
        let dir = tempfile::tempdir().unwrap();
        let cache = Cache::open(dir.path().join("cache")).unwrap();
        let input = dir.path().join("input.txt");
        std::fs::write(&input, "data").unwrap();
        Fixture { _dir: dir, cache, input, runs: Arc::default() }
    }

    impl Fixture {
        fn stage(&self, text: &str, files: bool) -> Box<dyn crate::stage::Stage> {
            Box::new(Concat { text: text.into(), files: if files { vec![self.input.clone()] } else { vec![] }, runs: self.runs.clone() })
        }

        /// a(file) → b, a → c(text `c`); d independent.
        fn plan(&self, c: &str) -> Vec<Node> {
            let mut p = PlanBuilder::default();
            let a = p.add("e/a", self.stage("a", true), vec![]);
            p.add("e/b", self.stage("b", false), vec![("a", a)]);
            p.add("e/c", self.stage(c, false), vec![("a", a)]);
            p.add("e/d", self.stage("d", false), vec![]);
            p.into_nodes()
        }

        fn run(&self, nodes: &[Node], force: Force) -> Vec<Outcome> {
            run(nodes, &self.cache, &RunOptions { jobs: 2, force, dry_run: false }).unwrap()
        }

        fn runs(&self) -> usize {
            self.runs.swap(0, Ordering::SeqCst)
        }
    }

    fn states(o: &[Outcome]) -> Vec<&str> {
        o.iter()
            .map(|o| match o.state {
                State::Cached => "cached",
                State::Ran => "ran",
                State::WouldRun(_) => "would",
                State::Failed { .. } => "failed",
                State::Skipped { .. } => "skipped",
            })
            .collect()
    }

    #[test]
    fn second_run_reuses_everything_and_outputs_flow_downstream() {
        let f = fixture();
        let nodes = f.plan("c");
        assert_eq!(states(&f.run(&nodes, Force::Nothing)), ["ran"; 4]);
        assert_eq!(f.runs(), 4);
        let o = f.run(&nodes, Force::Nothing);
        assert_eq!(states(&o), ["cached"; 4]);
        assert_eq!(f.runs(), 0);
        let rec = f.cache.record(&o[1].key.unwrap()).unwrap().unwrap();
        assert_eq!(std::fs::read_to_string(f.cache.object_path(&rec.outputs["out.txt"])).unwrap(), "badata");
    }

    #[test]
    fn a_changed_parameter_reruns_only_its_branch() {
        let f = fixture();
        f.run(&f.plan("c"), Force::Nothing);
        f.runs();
        let nodes = f.plan("c2");
        let st = status(&nodes, &f.cache);
        assert_eq!(st[2].stale.as_deref(), Some("parameter `text` changed: \"c\" → \"c2\""));
        assert!(st[0].stale.is_none() && st[1].stale.is_none());
        assert_eq!(states(&f.run(&nodes, Force::Nothing)), ["cached", "cached", "ran", "cached"]);
        assert_eq!(f.runs(), 1);
    }

    #[test]
    fn a_changed_file_is_the_stale_reason_and_reruns_dependents() {
        let f = fixture();
        f.run(&f.plan("c"), Force::Nothing);
        std::fs::write(&f.input, "other").unwrap();
        let nodes = f.plan("c");
        let st = status(&nodes, &f.cache);
        assert_eq!(st[0].stale.as_deref(), Some(format!("file {} changed", f.input.display()).as_str()));
        assert_eq!(st[1].stale.as_deref(), Some("input `a` changed"));
        assert!(st[3].stale.is_none());
        assert_eq!(states(&f.run(&nodes, Force::Nothing)), ["ran", "ran", "ran", "cached"]);
    }

    #[test]
    fn a_failure_stops_dependents_only_and_leaves_a_log() {
        let f = fixture();
        let mut p = PlanBuilder::default();
        let bad = p.add("e/bad", f.stage("fail", false), vec![]);
        let after = p.add("e/after", f.stage("x", false), vec![("bad", bad)]);
        p.add("e/after2", f.stage("y", false), vec![("after", after)]);
        p.add("e/free", f.stage("z", false), vec![]);
        let o = f.run(&p.into_nodes(), Force::Nothing);
        assert_eq!(states(&o), ["failed", "skipped", "skipped", "ran"]);
        let State::Failed { error, log } = &o[0].state else { unreachable!() };
        assert!(error.contains("asked to fail"));
        assert!(std::fs::read_to_string(log.as_ref().unwrap()).unwrap().contains("asked to fail"));
        assert_eq!(o[2].state, State::Skipped { because: "e/bad".into() });
        assert!(!f.cache.has_record(&o[0].key.unwrap()), "a failed stage leaves no record");
    }

    #[test]
    fn a_missing_file_fails_that_stage_before_anything_runs() {
        let f = fixture();
        std::fs::remove_file(&f.input).unwrap();
        let o = f.run(&f.plan("c"), Force::Nothing);
        assert_eq!(states(&o), ["failed", "skipped", "skipped", "ran"]);
    }

    #[test]
    fn force_kind_and_dry_run() {
        let f = fixture();
        let nodes = f.plan("c");
        let dry = run(&nodes, &f.cache, &RunOptions { jobs: 1, force: Force::Nothing, dry_run: true }).unwrap();
        assert_eq!(dry[0].state, State::WouldRun("never run".into()));
        assert_eq!(f.runs(), 0, "a dry run runs nothing");
        f.run(&nodes, Force::Nothing);
        f.runs();
        assert_eq!(states(&f.run(&nodes, Force::Kind("concat".into()))), ["ran"; 4]);
        assert_eq!(states(&f.run(&nodes, Force::Kind("render".into()))), ["cached"; 4]);
    }

    #[test]
    fn identical_stages_are_planned_once() {
        let f = fixture();
        let mut p = PlanBuilder::default();
        let a1 = p.add("e[x=1]/a", f.stage("a", true), vec![]);
        let a2 = p.add("e[x=2]/a", f.stage("a", true), vec![]);
        let b1 = p.add("e[x=1]/b", f.stage("1", false), vec![("a", a1)]);
        let b2 = p.add("e[x=2]/b", f.stage("2", false), vec![("a", a2)]);
        assert_eq!(a1, a2);
        assert_ne!(b1, b2);
        assert_eq!(p.nodes()[a1.0].label, "e/a");
        assert_eq!(p.nodes()[b2.0].label, "e[x=2]/b");
        assert_eq!(p.nodes().len(), 3);
    }

    #[test]
    fn gc_keeps_referenced_objects_and_removes_the_rest() {
        let f = fixture();
        let o = f.run(&f.plan("c"), Force::Nothing);
        let stray = f.cache.root().join("objects/00/stray");
        std::fs::create_dir_all(stray.parent().unwrap()).unwrap();
        std::fs::write(&stray, "x").unwrap();
        std::fs::create_dir_all(f.cache.root().join("tmp/run-dead")).unwrap();
        let stats = f.cache.gc().unwrap();
        assert_eq!((stats.objects, stats.leftovers), (1, 1));
        assert_eq!(states(&f.run(&f.plan("c"), Force::Nothing)), ["cached"; 4]);
        let rec = f.cache.record(&o[3].key.unwrap()).unwrap().unwrap();
        assert!(f.cache.object_path(&rec.outputs["out.txt"]).is_file());
    }
}
