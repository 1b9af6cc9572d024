//! Hardware-in-the-loop runs on the real-time clock, alone in their test binary so nothing of
//! the suite competes with them: 30 s against the fake arm over iceoryx2, then 10 s against the
//! same world behind the Franka Control Interface. Each arm reports a command success rate of at
//! least 0.99 and raises no reflex; the FCI run's robot counted one client and no refusal.

use igrasp_tests::harness::{run_json, shared_machine_config};
use serde_json::Value;
use std::time::Duration;

/// `igrasp hil --json` on the real-time clock for `seconds` over `backend`, checked.
fn run(backend: &str, seconds: u64) -> Value {
    // The controller's arm-lost time-out raised for a shared machine (it may deschedule the
    // arm for longer than a real robot is ever silent); the arm's own rules are the robot's.
    let config = shared_machine_config();
    let seconds_arg = seconds.to_string();
    let args = [
        "hil",
        "--json",
        "--seconds",
        &seconds_arg,
        "--grasps",
        "1",
        "--seed",
        "2",
        "--backend",
        backend,
        "--config",
        config.to_str().unwrap(),
    ];
    let (code, r, log) = run_json("igrasp", &args, Duration::from_secs(300));
    assert_eq!(code, Some(0), "{r}\n{log}");
    assert_eq!(
        (&r["clock"], &r["backend"]),
        (&"realtime".into(), &backend.into())
    );
    assert!(r["cycles"].as_u64().unwrap() >= seconds * 1000, "{r}");
    let rate = r["success_rate"].as_f64().unwrap();
    assert!(rate >= 0.99, "success rate {rate}: {r}");
    assert_eq!(
        (r["reflexes"].as_u64(), r["arm_flags"].as_u64()),
        (Some(0), Some(0)),
        "{r}"
    );
    assert_eq!(r["point_failures"].as_array().unwrap().len(), 0, "{r}");
    assert!(r["points"].as_u64().unwrap() >= seconds / 6, "{r}");
    assert_eq!(r["grasp_ok"], true, "{r}");
    r
}

#[test]
fn real_time_runs_over_both_backends_keep_their_commands_and_raise_no_reflex() {
    let shm = run("shm", 30);
    assert!(shm["fci"].is_null(), "{shm}");
    let fci = run("fci", 10);
    let session = &fci["fci"];
    assert_eq!(
        (&session["connects"], &session["refused_messages"]),
        (&1.into(), &0.into()),
        "{fci}"
    );
}
