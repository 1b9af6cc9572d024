//! Starts the processes of a profile, prefixes their log lines with their name, and stops them
//! all: on request (Ctrl-C, SIGTERM, or the run's duration), or as soon as one of them dies.

use crate::process_profile::ProcessSpec;
use crossbeam_channel::{Receiver, Sender, unbounded};
use std::io::{BufRead, BufReader, Read, Write};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The log line a process prints once its services are open (see `node::process`).
pub const READY_MARKER: &str = ": ready process=";

/// How a run is supervised.
#[derive(Debug, Clone)]
pub struct SupervisorConfig {
    /// Where the process binaries are.
    pub bin_dir: PathBuf,
    /// `--config FILE` handed to every process.
    pub config_file: Option<PathBuf>,
    /// How long a process may take to report ready.
    pub ready_timeout: Duration,
    /// How long processes get to exit after SIGTERM before SIGKILL.
    pub stop_grace: Duration,
    /// Stop after this long (None: until a signal or a death).
    pub duration: Option<Duration>,
    /// Arguments for named processes, after their profile's.
    pub extra_args: Vec<(&'static str, Vec<String>)>,
    /// Environment variables set for every process.
    pub env: Vec<(&'static str, String)>,
    /// Write each process's log to `<dir>/<name>.log` and the supervisor's to
    /// `<dir>/igrasp.log` instead of the launcher's stderr (None: stderr, prefixed).
    pub log_dir: Option<PathBuf>,
    /// Set once every process has reported ready (for what must wait for them, such as a
    /// person's first words).
    pub all_ready: Arc<std::sync::atomic::AtomicBool>,
}

impl SupervisorConfig {
    /// Binaries in `bin_dir`, 20 s to become ready, 5 s to stop, no time limit.
    pub fn new(bin_dir: PathBuf, config_file: Option<PathBuf>) -> Self {
        Self {
            bin_dir,
            config_file,
            ready_timeout: Duration::from_secs(20),
            stop_grace: Duration::from_secs(5),
            duration: None,
            extra_args: Vec::new(),
            env: Vec::new(),
            log_dir: None,
            all_ready: Arc::default(),
        }
    }

    /// Where the log of `name` goes: its file in `log_dir`, or None for stderr.
    fn log_file(&self, name: &str) -> Option<Arc<Mutex<std::fs::File>>> {
        let dir = self.log_dir.as_ref()?;
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(dir.join(format!("{name}.log")))
            .ok()?;
        Some(Arc::new(Mutex::new(file)))
    }

    /// Logs one line of the supervisor's own.
    fn log(&self, line: &str) {
        match self.log_file("igrasp") {
            Some(file) => {
                if let Ok(mut f) = file.lock() {
                    let _ = writeln!(f, "[igrasp] {line}");
                }
            }
            None => log(line),
        }
    }
}

/// Why a run could not start.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// A binary is not where it should be.
    #[error("process {name}: no executable at {}; build the workspace first (cargo build --workspace)", path.display())]
    MissingBinary {
        /// Process name.
        name: &'static str,
        /// Where it was looked for.
        path: PathBuf,
    },
    /// The OS refused to start it.
    #[error("process {name}: cannot start: {source}")]
    Spawn {
        /// Process name.
        name: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
}

/// How one process ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProcessExit {
    /// Process name.
    pub name: &'static str,
    /// "exit code 0", "killed by signal 9", ...
    pub status: String,
    /// Whether that counts as a clean exit.
    pub clean: bool,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunReport {
    /// The first process that died or failed to become ready, which stopped the run.
    pub failure: Option<ProcessExit>,
    /// Every process's exit, in start order.
    pub exits: Vec<ProcessExit>,
}

impl RunReport {
    /// Whether every process ran and exited cleanly on request.
    pub fn success(&self) -> bool {
        self.failure.is_none() && self.exits.iter().all(|e| e.clean)
    }
}

enum Event {
    Ready(usize),
    Exited(usize, ExitStatus),
}

struct Running {
    spec: ProcessSpec,
    pid: libc::pid_t,
    exit: Option<ExitStatus>,
}

fn describe(status: ExitStatus) -> (String, bool) {
    match (status.code(), status.signal()) {
        (Some(code), _) => (format!("exit code {code}"), code == 0),
        (None, Some(signal)) => (format!("killed by signal {signal}"), false),
        _ => (status.to_string(), false),
    }
}

fn log(line: &str) {
    let _ = writeln!(std::io::stderr().lock(), "[igrasp] {line}");
}

fn forward(
    name: &'static str,
    index: usize,
    pipe: impl Read + Send + 'static,
    events: Sender<Event>,
    file: Option<Arc<Mutex<std::fs::File>>>,
) {
    std::thread::spawn(move || {
        for line in BufReader::new(pipe).lines().map_while(Result::ok) {
            if line.contains(READY_MARKER) {
                let _ = events.send(Event::Ready(index));
            }
            match &file {
                Some(f) => {
                    if let Ok(mut f) = f.lock() {
                        let _ = writeln!(f, "[{name}] {line}");
                    }
                }
                None => {
                    let _ = writeln!(std::io::stderr().lock(), "[{name}] {line}");
                }
            }
        }
    });
}

fn spawn(
    index: usize,
    spec: ProcessSpec,
    config: &SupervisorConfig,
    events: &Sender<Event>,
) -> Result<Running, LaunchError> {
    let path = config.bin_dir.join(spec.binary);
    if !path.is_file() {
        return Err(LaunchError::MissingBinary {
            name: spec.name,
            path,
        });
    }
    let mut command = Command::new(&path);
    command
        .args(spec.args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    for (name, args) in &config.extra_args {
        if *name == spec.name {
            command.args(args);
        }
    }
    if let Some(file) = &config.config_file {
        command.arg("--config").arg(file);
    }
    command.envs(config.env.iter().map(|(k, v)| (k, v)));
    let nice = spec.nice;
    // SAFETY: prctl and setpriority are async-signal-safe system calls. The first makes the
    // child get SIGTERM if the launcher dies, so no process outlives a killed launcher; the
    // second lowers the child's priority (a failure leaves it at normal priority).
    unsafe {
        command.pre_exec(move || {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            if nice != 0 {
                libc::setpriority(libc::PRIO_PROCESS, 0, nice);
            }
            Ok(())
        });
    }
    let mut child: Child = command.spawn().map_err(|source| LaunchError::Spawn {
        name: spec.name,
        source,
    })?;
    let pid = child.id() as libc::pid_t;
    config.log(&format!("started {} (pid {pid})", spec.name));
    let file = config.log_file(spec.name);
    if let Some(out) = child.stdout.take() {
        forward(spec.name, index, out, events.clone(), file.clone());
    }
    if let Some(err) = child.stderr.take() {
        forward(spec.name, index, err, events.clone(), file);
    }
    let exited = events.clone();
    std::thread::spawn(move || {
        if let Ok(status) = child.wait() {
            let _ = exited.send(Event::Exited(index, status));
        }
    });
    Ok(Running {
        spec,
        pid,
        exit: None,
    })
}

/// Runs `processes` until `stop` is set, `config.duration` passes, or one of them dies.
pub fn run(
    processes: &[ProcessSpec],
    config: &SupervisorConfig,
    stop: &AtomicBool,
) -> Result<RunReport, LaunchError> {
    let (tx, rx) = unbounded();
    let mut running: Vec<Running> = Vec::with_capacity(processes.len());
    let mut failure = None;
    let poll = Duration::from_millis(20);

    'start: for (index, &spec) in processes.iter().enumerate() {
        match spawn(index, spec, config, &tx) {
            Ok(r) => running.push(r),
            Err(e) => {
                stop_all(&mut running, &rx, config);
                return Err(e);
            }
        }
        let deadline = Instant::now() + config.ready_timeout;
        loop {
            if stop.load(Ordering::Relaxed) {
                break 'start;
            }
            match rx.recv_timeout(poll) {
                Ok(Event::Ready(i)) if i == index => break,
                Ok(Event::Ready(_)) => {}
                Ok(Event::Exited(i, status)) => {
                    running[i].exit = Some(status);
                    failure = Some(i);
                    break 'start;
                }
                Err(_) if Instant::now() > deadline => {
                    config.log(&format!(
                        "{} did not report ready within {:?}",
                        spec.name, config.ready_timeout
                    ));
                    failure = Some(index);
                    break 'start;
                }
                Err(_) => {}
            }
        }
    }

    if failure.is_none() && !stop.load(Ordering::Relaxed) {
        config.log(&format!("all {} processes ready", running.len()));
        config.all_ready.store(true, Ordering::Relaxed);
        let end = config.duration.map(|d| Instant::now() + d);
        while !stop.load(Ordering::Relaxed) && end.is_none_or(|e| Instant::now() < e) {
            if let Ok(Event::Exited(i, status)) = rx.recv_timeout(poll) {
                running[i].exit = Some(status);
                failure = Some(i);
                break;
            }
        }
    }
    if let Some(i) = failure {
        let status = running[i]
            .exit
            .map(describe)
            .map_or_else(|| "not ready".to_owned(), |(s, _)| s);
        config.log(&format!(
            "{} stopped the run ({status}); stopping the others",
            running[i].spec.name
        ));
    }
    stop_all(&mut running, &rx, config);

    let exits: Vec<ProcessExit> = running
        .iter()
        .map(|r| {
            let (status, clean) = r.exit.map_or(("unknown".to_owned(), false), describe);
            ProcessExit {
                name: r.spec.name,
                status,
                clean,
            }
        })
        .collect();
    // A process that ended the run counts as failed even if it exited 0: it was not asked to.
    let failure = failure.map(|i| ProcessExit {
        clean: false,
        ..exits[i].clone()
    });
    Ok(RunReport { failure, exits })
}

/// Stops the live processes one at a time in reverse start order (consumers before what they
/// consume; the process started first stops last): SIGTERM, then SIGKILL if it is still alive
/// after `grace`, and waits for it before the next.
fn stop_all(running: &mut [Running], events: &Receiver<Event>, config: &SupervisorConfig) {
    let grace = config.stop_grace;
    for k in (0..running.len()).rev() {
        if running[k].exit.is_some() {
            continue;
        }
        // SAFETY: kill(2) on a pid we spawned and have not reaped.
        unsafe { libc::kill(running[k].pid, libc::SIGTERM) };
        let deadline = Instant::now() + grace;
        let mut killed = false;
        while running[k].exit.is_none() {
            if !killed && Instant::now() > deadline {
                config.log(&format!(
                    "{} ignored SIGTERM for {grace:?}; sending SIGKILL",
                    running[k].spec.name
                ));
                // SAFETY: as above.
                unsafe { libc::kill(running[k].pid, libc::SIGKILL) };
                killed = true;
            }
            if let Ok(Event::Exited(i, status)) = events.recv_timeout(Duration::from_millis(20)) {
                running[i].exit = Some(status);
            }
        }
    }
}

/// The report of a supervisor run on a scoped thread, a panic of that thread as a launch error.
pub fn joined(
    run: std::thread::ScopedJoinHandle<'_, Result<RunReport, LaunchError>>,
) -> Result<RunReport, LaunchError> {
    run.join().unwrap_or_else(|_| {
        Err(LaunchError::Spawn {
            name: "supervisor",
            source: std::io::Error::other("the supervisor thread panicked"),
        })
    })
}

/// The directory holding the launcher's own executable (where cargo puts the sibling binaries).
pub fn own_bin_dir() -> Option<PathBuf> {
    std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf))
}
