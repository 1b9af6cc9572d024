//! A 30 s hardware-in-the-loop run on the real-time clock, alone in its test binary so nothing
//! of the suite competes with it: the arm reports a command success rate of at least 0.99 and
//! raises no reflex, and no joint leaves its limits.

use igrasp_tests::harness::{run_json, shared_machine_config};
use std::time::Duration;

#[test]
fn a_30_s_run_keeps_its_commands_and_raises_no_reflex() {
    // The controller's arm-lost time-out raised for a shared machine (it may deschedule the
    // arm for longer than a real robot is ever silent); the arm's own rules are the robot's.
    let config = shared_machine_config();
    let config = config.to_str().unwrap();
    let args = [
        "hil",
        "--json",
        "--seconds",
        "30",
        "--grasps",
        "1",
        "--seed",
        "2",
        "--config",
        config,
    ];
    let (code, r, log) = run_json("igrasp", &args, Duration::from_secs(300));
    assert_eq!(code, Some(0), "{r}\n{log}");
    assert_eq!(r["clock"], "realtime");
    assert!(r["cycles"].as_u64().unwrap() >= 30_000, "{r}");
    let rate = r["success_rate"].as_f64().unwrap();
    assert!(rate >= 0.99, "success rate {rate}: {r}");
    assert_eq!(
        (r["reflexes"].as_u64(), r["arm_flags"].as_u64()),
        (Some(0), Some(0)),
        "{r}"
    );
    assert_eq!(r["point_failures"].as_array().unwrap().len(), 0, "{r}");
    assert!(r["points"].as_u64().unwrap() >= 5, "{r}");
    assert_eq!(r["grasp_ok"], true, "{r}");
}
