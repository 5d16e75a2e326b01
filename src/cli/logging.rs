//! Logs and progress bars: tracing to stderr through the indicatif layer's writer, so bars
//! never garble log lines; bars only when stderr is a terminal (indicatif hides them
//! otherwise) and not with `-q`.

use tracing_indicatif::IndicatifLayer;
use tracing_subscriber::filter::{EnvFilter, Targets};
use tracing_subscriber::layer::SubscriberExt as _;
use tracing_subscriber::util::SubscriberInitExt as _;
use tracing_subscriber::{Layer as _, fmt};

/// Installs the global subscriber. `RUST_LOG`, when set, decides what is logged.
pub fn init(verbose: u8, quiet: bool) {
    let level = match (quiet, verbose) {
        (true, _) => "error",
        (false, 0) => "warn",
        (false, 1) => "info",
        (false, _) => "debug",
    };
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(level));
    let bars = IndicatifLayer::new().with_max_progress_bars(8, None);
    let log = fmt::layer().with_writer(bars.get_stderr_writer()).with_target(false).with_filter(filter);
    // Stage spans are info-level; the bars see them whatever the log level.
    let bars = (!quiet).then(|| bars.with_filter(Targets::new().with_target("photomatch", tracing::Level::INFO)));
    tracing_subscriber::registry().with(log).with(bars).init();
}
