//! Starting real processes for tests: an isolated iceoryx2 prefix per test, log lines captured,
//! readiness awaited, signals sent, and every child killed when its handle is dropped.
//!
//! The time limits here bound how long a broken test hangs; they are not performance claims.

use igrasp_config::IPC_PREFIX_ENV;
use shm_types::{ControllerState, FaultCode};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

/// The log line every process prints once its services are open.
pub const READY: &str = ": ready process=";

/// Generous bound on process start-up in a debug build on a loaded machine.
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

/// `N` distinct loopback TCP ports nothing listens on now (for a fake FCI robot's services),
/// as strings for a command line. Each is held until all are picked: a port released at once
/// may be the kernel's next pick too, and a robot given one port twice fails to bind its hand.
pub fn free_ports<const N: usize>() -> [String; N] {
    let held =
        [(); N].map(|()| std::net::TcpListener::bind("127.0.0.1:0").expect("a free loopback port"));
    held.map(|l| l.local_addr().expect("a bound port").port().to_string())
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
pub fn eventually<T>(ipc: &node::ipc::Ipc, what: &str, f: impl FnMut() -> Option<T>) -> T {
    poll_for(ipc, f).unwrap_or_else(|| panic!("no {what} within 30 s"))
}

/// Polls `f` every millisecond (waiting on `ipc`) until it gives a value, for at most 30 s:
/// [`eventually`] for a caller that explains a time-out itself.
pub fn poll_for<T>(ipc: &node::ipc::Ipc, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        if let Some(v) = f() {
            return Some(v);
        }
        if Instant::now() >= deadline {
            return None;
        }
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
        Self::spawn(program, args, prefix, Stdio::null(), &[])
    }

    /// [`Spawned::start`] with `env` set for the process (and its children).
    pub fn start_with_env(
        program: &Path,
        args: &[&str],
        prefix: &str,
        env: &[(&str, &str)],
    ) -> Self {
        Self::spawn(program, args, prefix, Stdio::null(), env)
    }

    /// [`Spawned::start`] with a standard input to type into ([`Spawned::type_line`]).
    pub fn start_typed(program: &Path, args: &[&str], prefix: &str) -> Self {
        Self::spawn(program, args, prefix, Stdio::piped(), &[])
    }

    /// Types `line` and Enter into the standard input of a [`Spawned::start_typed`] process.
    pub fn type_line(&mut self, line: &str) {
        use std::io::Write;
        let stdin = self.child.stdin.as_mut().expect("started with start_typed");
        writeln!(stdin, "{line}").expect("typing into the process");
        stdin.flush().expect("typing into the process");
    }

    fn spawn(
        program: &Path,
        args: &[&str],
        prefix: &str,
        stdin: Stdio,
        env: &[(&str, &str)],
    ) -> Self {
        let mut child = Command::new(program)
            .args(args)
            .env(IPC_PREFIX_ENV, prefix)
            .envs(env.iter().copied())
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

/// Serializes the tests of one binary that start 1 kHz processes (cargo runs a binary's tests
/// on parallel threads): on two cores two such systems starve each other's control loops past
/// the robot's 20 lost commands. Hold the guard for the whole test.
pub fn one_system_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    static ONE: std::sync::Mutex<()> = std::sync::Mutex::new(());
    // A test that failed while holding it poisons it; the next one still runs alone.
    ONE.lock().unwrap_or_else(|e| e.into_inner())
}

/// A configuration for process tests on a shared, non-real-time machine running the whole suite
/// in parallel (docs/testing.md): the fake arm can be descheduled for longer than a real robot
/// is ever silent, so the arm-lost time-out is raised from 10 ms to 500 ms (the tests of that
/// fault set their own); and such a machine starves the controller below the robot PC's minimum
/// command success rate in runs the arm survives, so that check is off (it is tested in
/// lockstep, `hil.rs`, where no scheduler decides).
pub fn shared_machine_config() -> PathBuf {
    temp_file("shared_machine.toml", SHARED_MACHINE_CONTROLLER)
}

/// [`shared_machine_config`] with the fake arm in lockstep (`[sim] arm_clock`), for launcher
/// runs that time nothing: on the real-time clock a host that deschedules the controller for
/// 100 ms is a state gap of 99, beyond the robot's 20.
pub fn shared_machine_lockstep_config() -> PathBuf {
    let text = format!("{SHARED_MACHINE_CONTROLLER}[sim]\narm_clock = \"lockstep\"\n");
    temp_file("shared_machine_lockstep.toml", &text)
}

/// The `[controller]` table of [`shared_machine_config`], for tests that add their own keys.
pub const SHARED_MACHINE_CONTROLLER: &str = "[controller]\narm_lost_timeout_ms = 500\nmin_command_success_rate = 0.0\n\
     control_stall_timeout_ms = 500\n";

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

/// The panic payload of a real-time test attempt that the host starved ([`starved`]): the test
/// saw the evidence (a fault that lost time causes where the test caused none, [`lost_time`],
/// or an arm that ran too few cycles to test anything).
#[derive(Debug)]
pub struct Starved(pub String);

/// Ends a test attempt as starved by the host, saying why: [`retry_when_starved`] runs it again;
/// outside it, a plain failure with the reason.
pub fn starved(why: String) -> ! {
    if RETRYING.get() {
        std::panic::panic_any(Starved(why))
    }
    panic!("starved by the host: {why}")
}

std::thread_local! {
    /// Whether this thread runs an attempt of [`retry_when_starved`].
    static RETRYING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether `state` is a fault that the controller latches when it itself lost time: the arm's
/// states ran ahead of it (`state_gap`) or the robot received too few of its commands
/// (`command_loss`).
pub fn controller_lost_time(state: &ControllerState) -> bool {
    state.fault().is_ok_and(controller_lost_time_fault)
}

/// The faults of [`controller_lost_time`], by code.
fn controller_lost_time_fault(fault: FaultCode) -> bool {
    matches!(
        fault,
        FaultCode::StateGap | FaultCode::CommandLoss | FaultCode::ControlThreadStalled
    )
}

/// Whether `state` is a fault that lost time on either side causes ([`lost_time_fault`]).
pub fn lost_time(state: &ControllerState) -> bool {
    state
        .fault()
        .is_ok_and(|f| lost_time_fault(f, state.arm_error_flags))
}

/// Whether `fault`, with the arm's `arm_error_flags`, is one that lost time on either side
/// causes: those of [`controller_lost_time`], the arm silent past the time-out (`arm_lost`), or
/// the arm's communication reflex and no other flag.
pub fn lost_time_fault(fault: FaultCode, arm_error_flags: u32) -> bool {
    controller_lost_time_fault(fault)
        || fault == FaultCode::ArmLost
        || (fault == FaultCode::ArmReflex
            && arm_error_flags == shm_types::error_flags::COMMUNICATION_CONSTRAINTS)
}

/// Ends the attempt [`starved`] when `state` is a fault that lost time causes ([`lost_time`]);
/// `when` says where the test was, for the reason.
pub fn starved_if_lost_time(when: &str, state: &ControllerState) {
    if lost_time(state) {
        starved(format!("{when}: {}", describe(state)));
    }
}

/// A controller state's mode, fault and detail, for a message.
pub fn describe(state: &ControllerState) -> String {
    format!(
        "{:?} {:?}: {}",
        state.mode(),
        state.fault(),
        state.detail.as_str()
    )
}

/// Attempts a real-time process test gets ([`retry_when_starved`]): room to spare for a loaded
/// host that takes the CPU away from the test's processes now and then (docs/testing.md).
pub const STARVED_ATTEMPTS: u32 = 8;

/// Runs `scenario`, a real-time test on the host's clock, up to `attempts` (at least 1) times:
/// an attempt that ends [`starved`] is run again; any other panic fails the test at once, and
/// so does the last attempt's starvation, with every reason. Each attempt run again is written
/// to the process's stderr past the test harness's capture, so a run that passed on a later
/// attempt still shows it in the log.
pub fn retry_when_starved(attempts: u32, mut scenario: impl FnMut()) {
    let mut reasons = Vec::new();
    for attempt in 1..=attempts.max(1) {
        RETRYING.set(true);
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(&mut scenario));
        RETRYING.set(false);
        let Err(panic) = outcome else {
            return;
        };
        let why = match panic.downcast::<Starved>() {
            Ok(s) => s.0,
            Err(other) => std::panic::resume_unwind(other),
        };
        let test = std::thread::current().name().unwrap_or("a test").to_owned();
        let line =
            format!("{test}: attempt {attempt} starved by the host ({why}); running it again\n");
        reasons.push(why);
        if attempt >= attempts {
            panic!("all {attempt} attempts starved by the host: {reasons:#?}");
        }
        // Past libtest's capture, which holds only print! and eprint! output.
        let _ = std::io::Write::write_all(&mut std::io::stderr(), line.as_bytes());
    }
}
