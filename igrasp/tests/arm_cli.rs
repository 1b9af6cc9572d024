//! `igrasp arm status|point|home|stop|recover --json` against a running controller and fake arm:
//! the JSON fields, the exit codes, and what happens to the arm. The arm runs in lockstep: these
//! tests time nothing, and this project's VM has descheduled the controller for 100 ms about
//! once a second, which on the real-time clock is a state gap of 99 (the robot's rule is 20).
//! An attempt that a starved host faulted all the same (one that lost time causes) is run again,
//! eight attempts at most.

use igrasp_tests::harness;
use igrasp_tests::harness::{
    STARVED_ATTEMPTS, Spawned, retry_when_starved, shared_machine_config, starved, unique_prefix,
    workspace_bin,
};
use serde_json::Value;
use shm_types::FaultCode;
use shm_types::wire_code::WireCode;
use std::process::Command;
use std::time::Duration;

struct System {
    prefix: String,
    config: String,
    _arm: Spawned,
    _controller: Spawned,
}

fn system(tag: &str) -> System {
    let prefix = unique_prefix(tag);
    let config = shared_machine_config().to_str().unwrap().to_owned();
    let mut arm = Spawned::start(
        &workspace_bin("sim"),
        &["arm", "--lockstep", "--config", &config],
        &prefix,
    );
    arm.wait_ready();
    let mut controller = Spawned::start(
        &workspace_bin("controller"),
        &["--config", &config],
        &prefix,
    );
    controller.wait_ready();
    System {
        prefix,
        config,
        _arm: arm,
        _controller: controller,
    }
}

/// Runs `igrasp arm <args> --json`: exit code and the JSON of the last line. An answer that
/// failed or reports a fault ends the attempt [`starved`] when the controller's fault is one that
/// lost time causes: this test causes none.
fn arm(s: &System, args: &[&str]) -> (i32, Value) {
    let (code, json) = arm_once(s, args);
    let faulted = |j: &Value| j["state"] == "fault" || j["controller"] == "fault";
    if code != 0 || faulted(&json) {
        let status = if args == ["status"] {
            json.clone()
        } else {
            arm_once(s, &["status"]).1
        };
        if lost_time_fault(&status) {
            starved(format!("igrasp arm {args:?}: {json}; status: {status}"));
        }
    }
    (code, json)
}

/// Whether `status` (of `igrasp arm status --json`) is a fault that a starved host causes
/// ([`harness::lost_time_fault`], by the fault's name).
fn lost_time_fault(status: &Value) -> bool {
    let fault = FaultCode::ALL.iter().find(|f| status["fault"] == f.name());
    let flags = status["arm_error_flags"].as_u64().unwrap_or(0) as u32;
    fault.is_some_and(|&f| harness::lost_time_fault(f, flags))
}

fn arm_once(s: &System, args: &[&str]) -> (i32, Value) {
    let out = Command::new(env!("CARGO_BIN_EXE_igrasp"))
        .arg("arm")
        .args(args)
        .args(["--json", "--config", &s.config])
        .env(igrasp_config::IPC_PREFIX_ENV, &s.prefix)
        .output()
        .expect("igrasp runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let last = stdout.lines().last().unwrap_or_default();
    let json = serde_json::from_str(last).unwrap_or_else(|e| {
        panic!(
            "igrasp arm {args:?}: {e}\nstdout: {stdout}\nstderr: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (out.status.code().unwrap_or(-1), json)
}

#[test]
fn status_point_stop_home_and_recover_report_what_they_did() {
    retry_when_starved(STARVED_ATTEMPTS, status_point_stop_home_and_recover);
}

fn status_point_stop_home_and_recover() {
    let s = system("armcli");
    let (code, status) = arm(&s, &["status"]);
    assert_eq!(code, 0, "{status}");
    assert_eq!(status["state"], "holding");
    assert!(status["fault"].is_null());
    assert_eq!(status["q"].as_array().unwrap().len(), 7);
    let tcp = status["tcp_in_base"].as_array().unwrap();
    assert!(
        (tcp[0].as_f64().unwrap() - 0.306891).abs() < 1e-3,
        "{status}"
    );
    assert!((status["gripper_width_m"].as_f64().unwrap() - 0.08).abs() < 1e-6);

    let (code, point) = arm(&s, &["point", "--at", "0.5,0.15,0.05"]);
    assert_eq!(code, 0, "{point}");
    assert_eq!(point["state"], "done");
    assert!(point["request_id"].as_u64().unwrap() > 0);
    assert!(point["tcp_error_mm"].as_f64().unwrap() < 5.0, "{point}");

    // A stop mid-motion: at rest, with the time it took. Slow, so that the lockstep arm (some
    // times faster than real time) is still on its way when the stop comes.
    let (code, sent) = arm(
        &s,
        &[
            "point",
            "--at",
            "0.5,-0.3,0.05",
            "--no-wait",
            "--speed",
            "0.02",
        ],
    );
    assert_eq!(
        (code, sent["state"].as_str()),
        (0, Some("running")),
        "{sent}"
    );
    std::thread::sleep(Duration::from_millis(300));
    let (code, stop) = arm(&s, &["stop"]);
    assert_eq!(code, 0, "{stop}");
    assert_eq!(stop["state"], "stopped");
    assert_eq!(stop["at_rest"], true, "{stop}");
    assert!(stop["stop_ms"].as_f64().unwrap() > 0.0);

    // The stop stays in force: a motion is refused by name until a resume.
    let (code, refused) = arm(&s, &["home"]);
    assert_eq!(
        (code, refused["reason"].as_str()),
        (1, Some("stopped")),
        "{refused}"
    );
    let (code, status) = arm(&s, &["status"]);
    assert_eq!(code, 0, "{status}");
    assert_eq!(
        (status["state"].as_str(), status["stopped"].as_bool()),
        (Some("stopped"), Some(true))
    );
    assert!(
        status["control_age_ms"].as_f64().unwrap() >= 0.0,
        "{status}"
    );
    let (code, resumed) = arm(&s, &["resume"]);
    assert_eq!(code, 0, "{resumed}");
    assert_eq!(
        (resumed["state"].as_str(), resumed["stopped"].as_bool()),
        (Some("holding"), Some(false)),
        "{resumed}"
    );

    let (code, home) = arm(&s, &["home"]);
    assert_eq!(code, 0, "{home}");
    assert!(home["tcp_error_mm"].as_f64().unwrap() < 5.0, "{home}");

    // Refused: out of the workspace; exit 1 with the reason.
    let (code, refused) = arm(&s, &["point", "--at", "0.5,0,-0.5"]);
    assert_eq!(
        (code, refused["state"].as_str()),
        (1, Some("failed")),
        "{refused}"
    );
    assert_eq!(refused["reason"], "workspace");

    let (code, recovered) = arm(&s, &["recover"]);
    assert_eq!(code, 0, "{recovered}");
    assert_eq!(recovered["state"], "holding");
    assert!(recovered["fault"].is_null());
}

#[test]
fn usage_and_config_errors_exit_2_and_a_missing_controller_exits_1() {
    let bad = Command::new(env!("CARGO_BIN_EXE_igrasp"))
        .args(["arm", "point", "--at", "0.5,nope,0", "--json"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--at"));
    let file = igrasp_tests::harness::temp_file("arm.toml", "[planner]\ndepth = 12\n");
    let config = Command::new(env!("CARGO_BIN_EXE_igrasp"))
        .args(["arm", "status", "--config", file.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(config.status.code(), Some(2));
    let nobody = Command::new(env!("CARGO_BIN_EXE_igrasp"))
        .args(["arm", "status", "--json"])
        .env(igrasp_config::IPC_PREFIX_ENV, unique_prefix("nobody"))
        .output()
        .unwrap();
    assert_eq!(nobody.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&nobody.stderr).contains("no controller state"));
    // A stop is sent whatever the controller's state shows, and says when nobody received it.
    let unheard = Command::new(env!("CARGO_BIN_EXE_igrasp"))
        .args(["arm", "stop", "--json"])
        .env(igrasp_config::IPC_PREFIX_ENV, unique_prefix("nobody"))
        .output()
        .unwrap();
    assert_eq!(unheard.status.code(), Some(1));
    let said = String::from_utf8_lossy(&unheard.stderr);
    assert!(said.contains("no controller received it"), "{said}");
}
