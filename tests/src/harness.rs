//! Starting real processes for tests: an isolated iceoryx2 prefix per test, log lines captured,
//! readiness awaited, signals sent, and every child killed when its handle is dropped.
//!
//! The time limits here bound how long a broken test hangs; they are not performance claims.

use igrasp_config::IPC_PREFIX_ENV;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

/// The log line every process prints once its services are open.
pub const READY: &str = ": ready process=";

/// Generous bound on process start-up in a debug build on a loaded 2-core machine.
pub const START_TIMEOUT: Duration = Duration::from_secs(30);

/// Robot cycles from the state that the last applied command answered to the first state that
/// shows a communication reflex: what a robot counts before braking for lost commands (21 on a
/// Panda: more than 20 in a row). `states` are consecutive arm states around the reflex,
/// `commands` what the arm received; the command applied last is the one whose torques the
/// state before the reflex still carries (a lost command reuses them).
pub fn cycles_to_communication_reflex(
    states: &[shm_types::ArmState],
    commands: &[shm_types::TorqueCommand],
) -> u64 {
    let k = states
        .iter()
        .position(|s| s.error_flags & shm_types::error_flags::COMMUNICATION_CONSTRAINTS != 0)
        .filter(|&k| k > 0)
        .expect("a braked state after an unbraked one");
    let (before, braked) = (&states[k - 1], &states[k]);
    assert_eq!(before.seq + 1, braked.seq, "consecutive states");
    let last = commands
        .iter()
        .rev()
        .find(|c| c.tau == before.tau_commanded)
        .expect("the last applied command was seen");
    braked.seq - last.state_seq
}

/// A loopback TCP port nothing listens on now (for a fake FCI robot's services).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free loopback port")
        .port()
}

/// An iceoryx2 prefix unique within this test binary. Deliberately the same names on every run
/// (no pid): a run killed half-way leaves resources that the next run's dead-node clean-up
/// removes, instead of one more set of shared-memory files per run.
pub fn unique_prefix(tag: &str) -> String {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let exe = std::env::current_exe().ok();
    let stem = exe
        .as_deref()
        .and_then(Path::file_stem)
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    // Cargo names test binaries `<target>-<hash>`: keep the target, bounded.
    let binary: String = stem
        .split('-')
        .next()
        .unwrap_or_default()
        .chars()
        .take(12)
        .collect();
    format!("t_{binary}_{tag}_{}", NEXT.fetch_add(1, Ordering::Relaxed))
}

/// Polls `f` every millisecond (waiting on `ipc`) until it gives a value; panics naming `what`
/// after 30 s.
pub fn eventually<T>(ipc: &shm_types::ipc::Ipc, what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(Instant::now() < deadline, "no {what} within 30 s");
        ipc.wait(Duration::from_millis(1));
    }
}

/// Path of a workspace binary (cargo puts them beside the `deps` folder of the test binary).
pub fn workspace_bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test binary path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target directory");
    let path = dir.join(name);
    assert!(
        path.is_file(),
        "{} is missing: run the suite with `cargo test --workspace`",
        path.display()
    );
    path
}

/// A running child process with its stderr and stdout lines captured.
pub struct Spawned {
    child: Child,
    lines: Receiver<String>,
    /// Every line read so far.
    pub log: Vec<String>,
}

impl Spawned {
    /// Starts `program args` with `IGRASP_IPC_PREFIX=prefix`.
    pub fn start(program: &Path, args: &[&str], prefix: &str) -> Self {
        Self::spawn(program, args, prefix, Stdio::null())
    }

    /// [`Spawned::start`] with a standard input to type into ([`Spawned::type_line`]).
    pub fn start_typed(program: &Path, args: &[&str], prefix: &str) -> Self {
        Self::spawn(program, args, prefix, Stdio::piped())
    }

    /// Types `line` and Enter into the standard input of a [`Spawned::start_typed`] process.
    pub fn type_line(&mut self, line: &str) {
        use std::io::Write;
        let stdin = self.child.stdin.as_mut().expect("started with start_typed");
        writeln!(stdin, "{line}").expect("typing into the process");
        stdin.flush().expect("typing into the process");
    }

    fn spawn(program: &Path, args: &[&str], prefix: &str, stdin: Stdio) -> Self {
        let mut child = Command::new(program)
            .args(args)
            .env(IPC_PREFIX_ENV, prefix)
            .stdin(stdin)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", program.display()));
        let (tx, rx) = channel();
        let out = child.stdout.take().expect("stdout");
        let err = child.stderr.take().expect("stderr");
        let tx2 = tx.clone();
        std::thread::spawn(move || {
            BufReader::new(out)
                .lines()
                .map_while(Result::ok)
                .for_each(|l| drop(tx.send(l)))
        });
        std::thread::spawn(move || {
            BufReader::new(err)
                .lines()
                .map_while(Result::ok)
                .for_each(|l| drop(tx2.send(l)))
        });
        Self {
            child,
            lines: rx,
            log: Vec::new(),
        }
    }

    /// The process id.
    pub fn pid(&self) -> i32 {
        self.child.id() as i32
    }

    /// Reads lines until one contains `needle`; returns it, or panics with the log after `timeout`.
    pub fn wait_for(&mut self, needle: &str, timeout: Duration) -> String {
        let deadline = Instant::now() + timeout;
        if let Some(line) = self.log.iter().find(|l| l.contains(needle)) {
            return line.clone();
        }
        while Instant::now() < deadline {
            if let Ok(line) = self.lines.recv_timeout(Duration::from_millis(20)) {
                self.log.push(line.clone());
                if line.contains(needle) {
                    return line;
                }
            }
        }
        panic!(
            "no line containing {needle:?} within {timeout:?}; log:\n{}",
            self.log.join("\n")
        );
    }

    /// Waits for the ready line.
    pub fn wait_ready(&mut self) {
        self.wait_for(READY, START_TIMEOUT);
    }

    /// Sends `signal`.
    pub fn signal(&self, signal: i32) {
        // SAFETY: kill(2) on our own, not yet reaped child.
        unsafe { libc::kill(self.pid(), signal) };
    }

    /// Waits for the exit, draining the log; panics after `timeout`.
    pub fn wait_exit(&mut self, timeout: Duration) -> ExitStatus {
        let deadline = Instant::now() + timeout;
        loop {
            self.drain();
            if let Some(status) = self.child.try_wait().expect("wait") {
                std::thread::sleep(Duration::from_millis(50));
                self.drain();
                return status;
            }
            assert!(
                Instant::now() < deadline,
                "process did not exit within {timeout:?}; log:\n{}",
                self.log.join("\n")
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    fn drain(&mut self) {
        while let Ok(line) = self.lines.try_recv() {
            self.log.push(line);
        }
    }

    /// The whole log so far, one string.
    pub fn log_text(&mut self) -> String {
        self.drain();
        self.log.join("\n")
    }
}

impl Drop for Spawned {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Starts `program args`, waits for ready, sends SIGTERM, then again with SIGINT: each run must
/// exit 0 without logging an error.
pub fn exits_0_on_sigterm_and_sigint(program: &Path, args: &[&str]) {
    let prefix = unique_prefix("life");
    for signal in [libc::SIGTERM, libc::SIGINT] {
        let mut p = Spawned::start(program, args, &prefix);
        p.wait_ready();
        p.signal(signal);
        let status = p.wait_exit(Duration::from_secs(20));
        let log = p.log_text();
        assert_eq!(
            status.code(),
            Some(0),
            "{} {args:?} after signal {signal}:\n{log}",
            program.display()
        );
        assert!(
            !log.contains("ERROR"),
            "{} logged an error:\n{log}",
            program.display()
        );
    }
}

/// A configuration for process tests on a shared, non-real-time machine running the whole suite
/// in parallel: the fake arm can be descheduled for longer than a real robot ever is silent, so
/// the arm-lost time-out is raised from 10 ms (the tests of that fault set their own).
pub fn shared_machine_config() -> PathBuf {
    temp_file(
        "shared_machine.toml",
        "[controller]\narm_lost_timeout_ms = 100\n",
    )
}

/// Writes `text` to a fresh temporary file named after `name`.
pub fn temp_file(name: &str, text: &str) -> PathBuf {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let path = std::env::temp_dir().join(format!(
        "igrasp_{}_{}_{name}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::write(&path, text).expect("write temporary file");
    path
}

/// Runs `program args --config file`: it must exit 2, name the file and print every needle.
pub fn fails_on_config(program: &Path, args: &[&str], file: &Path, needles: &[&str]) {
    let file_arg = file.to_str().expect("UTF-8 path");
    let mut full: Vec<&str> = args.to_vec();
    full.extend(["--config", file_arg]);
    let mut p = Spawned::start(program, &full, &unique_prefix("cfg"));
    let status = p.wait_exit(Duration::from_secs(20));
    let log = p.log_text();
    assert_eq!(status.code(), Some(2), "{}: {log}", program.display());
    assert!(
        log.contains(file_arg),
        "{} must name the file:\n{log}",
        program.display()
    );
    for needle in needles {
        assert!(
            log.contains(needle),
            "{} must say {needle:?}:\n{log}",
            program.display()
        );
    }
    assert!(!log.contains("panicked"), "{log}");
}

/// The checks every process binary passes: clean exit on SIGTERM and SIGINT, and exit 2 naming
/// file, key and range for an out-of-range value.
pub fn check_process_binary(program: &Path, args: &[&str]) {
    exits_0_on_sigterm_and_sigint(program, args);
    let file = temp_file("depth.toml", "[planner]\ndepth = 12\n");
    fails_on_config(program, args, &file, &["`planner.depth` = 12", "[1, 6]"]);
}

/// Runs the workspace binary `name` with `args` to its end (at most `timeout`): its exit code,
/// the JSON object of its last `{` line, and its whole log.
pub fn run_json(
    name: &str,
    args: &[&str],
    timeout: Duration,
) -> (Option<i32>, serde_json::Value, String) {
    let mut p = Spawned::start(&workspace_bin(name), args, "unused_");
    let status = p.wait_exit(timeout);
    let log = p.log_text();
    let last = log
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .unwrap_or_else(|| panic!("{name} printed no JSON line:\n{log}"));
    let json = serde_json::from_str(last).unwrap_or_else(|e| panic!("{e}: {last}"));
    (status.code(), json, log)
}
