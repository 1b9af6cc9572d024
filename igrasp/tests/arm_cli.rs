//! `igrasp arm status|point|home|stop|recover --json` against a running controller and fake arm:
//! the JSON fields, the exit codes, and what happens to the arm.

use igrasp_tests::harness::{Spawned, shared_machine_config, unique_prefix, workspace_bin};
use serde_json::Value;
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
        &["arm", "--config", &config],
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

/// Runs `igrasp arm <args> --json`: exit code and the JSON of the last line.
fn arm(s: &System, args: &[&str]) -> (i32, Value) {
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

    // A stop mid-motion: at rest, with the time it took.
    let (code, sent) = arm(&s, &["point", "--at", "0.5,-0.3,0.05", "--no-wait"]);
    assert_eq!(
        (code, sent["state"].as_str()),
        (0, Some("running")),
        "{sent}"
    );
    std::thread::sleep(Duration::from_millis(300));
    let (code, stop) = arm(&s, &["stop"]);
    assert_eq!(code, 0, "{stop}");
    assert_eq!(stop["state"], "holding");
    assert_eq!(stop["at_rest"], true, "{stop}");
    assert!(stop["stop_ms"].as_f64().unwrap() > 0.0);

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
}
