//! What every igrasp process does before its loop: parse the common flags, start logging, load
//! the configuration and open the node. A `main` reads: `let p = Process::start("name", &args)?;`,
//! open services, loop on `p.ipc.wait(..)`, return.

use crate::ipc::{Ipc, IpcError};
use crate::log_queue::{LOG_QUEUE_LINES, LogQueue};
use igrasp_config::{Config, ConfigError};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Flags every process binary takes.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct CommonArgs {
    /// TOML file overriding any subset of the defaults in config/igrasp.toml.
    #[arg(long, value_name = "FILE", global = true)]
    pub config: Option<PathBuf>,
}

/// `--report FILE`, for the processes that measure something worth keeping (the controller, the
/// fake arm).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ReportArg {
    /// Write what the process measured (counters, latency percentiles) as one JSON object to
    /// this file when it stops.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
}

impl ReportArg {
    /// Writes `report` to the `--report` file, if one was asked for.
    pub fn write(&self, report: &serde_json::Value) -> Result<(), ProcessError> {
        let Some(path) = &self.report else {
            return Ok(());
        };
        std::fs::write(path, format!("{report}\n")).map_err(|e| {
            ProcessError::Other(format!("{}: cannot write the report: {e}", path.display()))
        })
    }
}

/// Why a process could not start or had to stop.
#[derive(Debug, thiserror::Error)]
pub enum ProcessError {
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// IPC failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// Anything else the process reports.
    #[error("{0}")]
    Other(String),
}

impl ProcessError {
    /// Exit code: 2 for a bad configuration (the operator's to fix), 1 otherwise.
    pub fn exit_code(&self) -> ExitCode {
        match self {
            ProcessError::Config(_) => ExitCode::from(2),
            _ => ExitCode::FAILURE,
        }
    }
}

/// A started process: its configuration and its node.
#[derive(Debug)]
pub struct Process {
    /// The process name (also the node name).
    pub name: &'static str,
    /// The loaded configuration.
    pub config: Config,
    /// The process's node.
    pub ipc: Ipc,
}

impl Process {
    /// Starts logging, loads the configuration and opens the node `name`.
    pub fn start(name: &'static str, args: &CommonArgs) -> Result<Self, ProcessError> {
        init_logging();
        let config = Config::load_for_process(args.config.as_deref())?;
        let ipc = Ipc::open(name, &config.ipc)?;
        Ok(Self { name, config, ipc })
    }

    /// Logs that the services are open; the launcher and the tests wait for this line.
    pub fn ready(&self) {
        tracing::info!(process = self.name, prefix = %self.config.ipc.prefix, "ready");
    }
}

/// The process's log queue, once logging has started.
static LOG: std::sync::OnceLock<LogQueue> = std::sync::OnceLock::new();

/// How long an ending process waits for its log lines to be written.
pub const LOG_FLUSH_TIMEOUT: Duration = Duration::from_millis(200);

/// Logs to stderr at the level of `RUST_LOG` (default `info`), without colours when not a
/// terminal, through a bounded queue and a logger thread ([`LogQueue`]): no thread that logs
/// ever waits on stderr.
pub fn init_logging() {
    use std::io::IsTerminal;
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let queue = LOG.get_or_init(|| LogQueue::spawn(std::io::stderr(), LOG_QUEUE_LINES));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(queue.clone())
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
}

/// Writes out the log lines still queued (waiting at most [`LOG_FLUSH_TIMEOUT`]): call before
/// the process exits. Returns the lines dropped because the queue was full.
pub fn flush_logs() -> u64 {
    LOG.get().map_or(0, |q| {
        q.flush(LOG_FLUSH_TIMEOUT);
        q.dropped()
    })
}

/// Runs `body` and turns its outcome into an exit code, logging the error.
pub fn exit_with(result: Result<(), ProcessError>) -> ExitCode {
    let code = match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            init_logging();
            tracing::error!("{e}");
            e.exit_code()
        }
    };
    flush_logs();
    code
}
