//! Hardware-in-the-loop runs on the real-time clock, alone in their test binary so nothing of
//! the suite competes with them: 30 s against the fake arm over iceoryx2, then 10 s against the
//! same world behind the Franka Control Interface; the FCI run's robot counted one client and no
//! refusal.
//!
//! What a real-time run shows on a shared, non-real-time VM is mostly its scheduler: on this
//! project's 2-core VM the same run kept 0.9996 of its commands when the host was quiet and
//! 0.80 to 0.92 when it stole about 15 % of the CPU time. A controller it starves for 20 ms trips
//! the robot's communication reflex (once in CI over FCI); one it starves again and again leaves
//! the arm on stale torques until a joint passes its velocity limit (once in CI over FCI, in a
//! run whose lowest 100-command window kept 0.43; the controller's command-loss check, which
//! would fault first, is off on a shared machine). So the test asserts what holds on any
//! machine: every commanded cycle is counted received or lost; a run that passed moved every
//! pointing motion home and lifted its object; a run that failed was starved (at least 10 of
//! some 100 commands lost), had only the reflexes starvation causes, and the controller latched
//! a fault for it. The figures are measured in the README's
//! performance table; the same motions, and a link that loses commands on purpose, are checked
//! exactly on the lockstep clock (`hil.rs`).

use igrasp_tests::harness::{run_json, shared_machine_config};
use serde_json::Value;
use shm_types::error_flags::{COMMUNICATION_CONSTRAINTS, JOINT_VELOCITY_LIMIT};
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
    assert_eq!(
        (&r["clock"], &r["backend"]),
        (&"realtime".into(), &backend.into()),
        "{r}\n{log}"
    );
    // Every cycle the arm was commanded either applied its answer or counted it lost.
    let rate = r["success_rate"].as_f64().unwrap();
    let lost = r["lost_commands"].as_f64().unwrap();
    let received = r["received"].as_f64().unwrap();
    assert!(received > 0.0, "{r}");
    assert!((rate - received / (received + lost)).abs() < 1e-9, "{r}");
    let flags = r["arm_flags"].as_u64().unwrap() as u32;
    if code == Some(0) {
        assert_eq!((flags, r["reflexes"].as_u64()), (0, Some(0)), "{r}");
        assert!(r["cycles"].as_u64().unwrap() >= seconds * 1000, "{r}");
        assert_eq!(r["point_failures"].as_array().unwrap().len(), 0, "{r}");
        assert!(r["points"].as_u64().unwrap() >= seconds / 6, "{r}");
        assert_eq!(r["grasp_ok"], true, "{r}");
    } else {
        assert_failed_starved(&r, &log);
    }
    r
}

/// A run that failed: the machine starved its controller, and the system failed safe.
fn assert_failed_starved(r: &Value, log: &str) {
    // A controller that computes in microseconds loses 10 commands of 100 only when the machine
    // does not run it.
    let worst = r["min_window_success_rate"].as_f64().unwrap();
    assert!(
        worst < 0.9,
        "a run failed with its controller on time: {r}\n{log}"
    );
    let flags = r["arm_flags"].as_u64().unwrap() as u32;
    assert_eq!(
        flags & !(COMMUNICATION_CONSTRAINTS | JOINT_VELOCITY_LIMIT),
        0,
        "a reflex starvation does not cause: {r}\n{log}"
    );
    if flags & JOINT_VELOCITY_LIMIT != 0 {
        // Stale torques, not commanded ones: the arm was losing commands when it braked.
        let at = r["first_reflex"]["window_success_rate"].as_f64().unwrap();
        assert!(at < 0.9, "a velocity reflex while commanded: {r}");
    }
    if flags != 0 {
        assert_eq!(r["reflexes"].as_u64(), Some(1), "{r}");
    }
    // The controller latched a fault for it: the arm's reflex, or, over shared memory, its own
    // count of 21 states lost in a row when that comes first (then the arm may not reflex), or
    // no state at all for its arm-lost time-out when the host stopped the arm itself (CI's did,
    // for 100 ms: `arm_lost`, then the arm's communication reflex).
    let latched = |code: &str| {
        log.lines().any(|l| {
            l.contains("ERROR controller::runtime::report: fault:")
                && l.contains(&format!("code=\"{code}\""))
        })
    };
    assert!(
        latched("state_gap") || latched("arm_lost") || (flags != 0 && latched("arm_reflex")),
        "a starved run failed without the fault starvation latches: {r}\n{log}"
    );
    eprintln!("the machine starved the controller: {r}");
}

#[test]
fn real_time_runs_over_both_backends_count_every_command_and_stay_safe() {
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
