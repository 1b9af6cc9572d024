//! The launcher starts a profile, stops everything cleanly on Ctrl-C, and when one process dies
//! stops the rest and exits non-zero naming it. It runs the sibling binaries that
//! `cargo test --workspace` builds for the other crates' own process tests. The demo runs with
//! the fake arm in lockstep (`harness::shared_machine_lockstep_config`): these tests time
//! nothing, and the real-time clock is the hardware-in-the-loop suites' (`hil_run`, `hil_faults`).

use igrasp_tests::harness::{
    START_TIMEOUT, Spawned, one_system_at_a_time, shared_machine_lockstep_config, unique_prefix,
};
use std::time::Duration;

fn launcher(args: &[&str]) -> Spawned {
    Spawned::start(
        env!("CARGO_BIN_EXE_igrasp").as_ref(),
        args,
        &unique_prefix("launch"),
    )
}

fn pid_of(log_line: &str) -> i32 {
    let start = log_line.find("(pid ").expect("pid in line") + 5;
    log_line[start..]
        .trim_end_matches(')')
        .parse()
        .expect("pid")
}

#[test]
fn ctrl_c_stops_every_process_cleanly() {
    let _one = one_system_at_a_time();
    let mut l = launcher(&["run", "--profile", "hil"]);
    l.wait_for("all 2 processes ready", START_TIMEOUT);
    l.signal(libc::SIGINT);
    let status = l.wait_exit(Duration::from_secs(30));
    let log = l.log_text();
    assert_eq!(status.code(), Some(0), "{log}");
    assert!(
        log.contains("[igrasp] arm: exit code 0")
            && log.contains("[igrasp] controller: exit code 0"),
        "{log}"
    );
    assert!(
        log.contains("[arm] ") && log.contains("[controller] "),
        "log lines are prefixed:\n{log}"
    );
}

#[test]
fn a_dead_process_stops_the_rest_and_is_named() {
    let _one = one_system_at_a_time();
    let mut l = launcher(&["run", "--profile", "hil"]);
    let started = l.wait_for("started controller (pid", START_TIMEOUT);
    l.wait_for("all 2 processes ready", START_TIMEOUT);
    // SAFETY: kill(2) on the controller the launcher started.
    unsafe { libc::kill(pid_of(&started), libc::SIGKILL) };
    let status = l.wait_exit(Duration::from_secs(30));
    let log = l.log_text();
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(
        log.contains("process controller ended the run with killed by signal 9"),
        "{log}"
    );
    assert!(
        log.contains("[igrasp] arm: exit code 0"),
        "the arm was stopped cleanly:\n{log}"
    );
}

#[test]
fn the_demo_profile_runs_the_pipeline_end_to_end() {
    let _one = one_system_at_a_time();
    let pictures =
        std::env::temp_dir().join(format!("igrasp_demo_pictures_{}", std::process::id()));
    let config = shared_machine_lockstep_config();
    let config = config.to_str().unwrap();
    let mut l = launcher(&[
        "run",
        "--profile",
        "demo",
        "--duration",
        "30",
        "--config",
        config,
        "--pictures",
        pictures.to_str().unwrap(),
    ]);
    let status = l.wait_exit(Duration::from_secs(90));
    let log = l.log_text();
    assert_eq!(status.code(), Some(0), "{log}");
    for name in [
        "arm",
        "controller",
        "camera",
        "perception",
        "planner",
        "user",
    ] {
        assert!(
            log.contains(&format!("[igrasp] {name}: exit code 0")),
            "{name}:\n{log}"
        );
    }
    // Perception found the six objects of the default scene and the planner saw them.
    assert!(log.contains("objects=6"), "{log}");
    assert!(log.contains("green at middle-right"), "{log}");
    // "give me the apple" leaves the two apples: one colour question offering only their
    // colours, answered in words with "green", then the grasp, which the controller executes
    // to the end, and the verdict.
    assert!(
        log.contains("says: what is the color of your target, red or green?")
            || log.contains("says: what is the color of your target, green or red?"),
        "{log}"
    );
    assert!(
        log.lines()
            .any(|l| l.starts_with("[planner]") && l.contains("heard: ") && l.contains("green")),
        "{log}"
    );
    assert!(log.contains("decided: grasp object"), "{log}");
    assert!(
        log.contains("grasped the green apple, the target"),
        "the verdict line:\n{log}"
    );
    assert!(log.contains("[igrasp] pictures in "), "{log}");
    for file in ["camera.svg", "belief.svg", "joints.svg", "verdict.txt"] {
        let bytes = std::fs::metadata(pictures.join(file)).map_or(0, |m| m.len());
        assert!(bytes > 100, "{file}: {bytes} bytes");
    }
    let _ = std::fs::remove_dir_all(&pictures);
    let grasp_done = log.lines().any(|l| {
        l.starts_with("[controller]") && l.contains("state=Done") && l.contains("request=1")
    });
    assert!(grasp_done, "the grasp (request 1) finished:\n{log}");
}

#[test]
fn a_person_at_the_terminal_asks_answers_in_their_own_words_and_is_given_the_object() {
    let _one = one_system_at_a_time();
    let pictures =
        std::env::temp_dir().join(format!("igrasp_terminal_pictures_{}", std::process::id()));
    let config = shared_machine_lockstep_config();
    let mut l = Spawned::start_typed(
        env!("CARGO_BIN_EXE_igrasp").as_ref(),
        &[
            "run",
            "--profile",
            "demo",
            "--user",
            "terminal",
            "--config",
            config.to_str().unwrap(),
            "--pictures",
            pictures.to_str().unwrap(),
        ],
        &unique_prefix("terminal"),
    );
    l.wait_for("robot: what would you like?", START_TIMEOUT);
    l.type_line("could you hand me the apple please");
    let question = l.wait_for(
        "robot: what is the color of your target",
        Duration::from_secs(60),
    );
    assert!(
        question.contains("green") && question.contains("red"),
        "{question}"
    );
    l.type_line("hmm, it's the greenish one I think");
    l.wait_for(
        "(the dialogue is over: Ok(Grasped))",
        Duration::from_secs(60),
    );
    let status = l.wait_exit(Duration::from_secs(60));
    let log = l.log_text();
    assert_eq!(status.code(), Some(0), "{log}");
    // The verdict is about what the person asked and what was grasped, not the scene's target.
    assert!(
        log.contains(
            "verdict: asked for \"could you hand me the apple please\": grasped the green apple, which rose"
        ),
        "{log}"
    );
    assert!(
        !log.contains("[igrasp] user:"),
        "no simulated user runs: {log}"
    );
    // The screen holds the dialogue; the processes' logs went to files named at the start.
    let logs = pictures.join("logs");
    assert!(
        log.contains(&format!("the processes' logs go to {}/", logs.display())),
        "{log}"
    );
    for process in ["controller", "planner", "perception", "arm"] {
        assert!(
            !log.contains(&format!("[{process}]")),
            "{process} on screen: {log}"
        );
    }
    let controller = std::fs::read_to_string(logs.join("controller.log")).unwrap_or_default();
    assert!(controller.contains("motion status"), "{controller}");
    let _ = std::fs::remove_dir_all(&pictures);
}
