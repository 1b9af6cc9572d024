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
//! some 100 commands lost) while its controller computed on time (median under 100 us: a slow
//! controller is no starved one, and a run whose commands are padded 1.5 ms is judged so), had
//! only the reflexes starvation causes, and the controller latched a fault for it. The figures are measured in
//! docs/performance.md ("Hardware-in-the-loop latency"); the same motions, and a link that loses
//! commands on purpose, are checked exactly on the lockstep clock (`hil.rs`).

use igrasp_tests::harness::{Spawned, shared_machine_config, workspace_bin};
use serde_json::Value;
use shm_types::error_flags::{COMMUNICATION_CONSTRAINTS, JOINT_VELOCITY_LIMIT};
use std::time::Duration;

/// What a real-time run came to.
#[derive(Debug, PartialEq)]
enum Judged {
    /// Every motion done, no reflex.
    Passed,
    /// The machine starved an on-time controller, and the system failed safe.
    Starved,
}

/// `igrasp hil --json` on the real-time clock for `seconds` over `backend` (with `env` set for
/// its processes): its report, log and verdict ([`judge`]).
fn run_judged(
    backend: &str,
    seconds: u64,
    env: &[(&str, &str)],
) -> (Value, String, Result<Judged, String>) {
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
    let mut p = Spawned::start_with_env(&workspace_bin("igrasp"), &args, "unused_", env);
    let code = p.wait_exit(Duration::from_secs(300)).code();
    let log = p.log_text();
    let last = log.lines().rev().find(|l| l.starts_with('{'));
    let r: Value = serde_json::from_str(last.unwrap_or_else(|| panic!("no JSON:\n{log}"))).unwrap();
    assert_eq!(
        (&r["clock"], &r["backend"]),
        (&"realtime".into(), &backend.into()),
        "{r}\n{log}"
    );
    let verdict = judge(code, &r, &log, seconds);
    (r, log, verdict)
}

/// The run checked: what holds on any machine, and a failure only when the machine starved a
/// controller that was on time.
fn run(backend: &str, seconds: u64) -> Value {
    let (r, log, verdict) = run_judged(backend, seconds, &[]);
    if let Err(why) = verdict {
        panic!("{why}: {r}\n{log}");
    }
    r
}

/// Passed or starved, or why neither.
fn judge(code: Option<i32>, r: &Value, log: &str, seconds: u64) -> Result<Judged, String> {
    // Every cycle the arm was commanded either applied its answer or counted it lost.
    let rate = r["success_rate"].as_f64().unwrap();
    let lost = r["lost_commands"].as_f64().unwrap();
    let received = r["received"].as_f64().unwrap();
    if received == 0.0 || (rate - received / (received + lost)).abs() > 1e-9 {
        return Err("commands not all counted".into());
    }
    let flags = r["arm_flags"].as_u64().unwrap() as u32;
    if code == Some(0) {
        let ok = (flags, r["reflexes"].as_u64()) == (0, Some(0))
            && r["cycles"].as_u64().unwrap() >= seconds * 1000
            && r["point_failures"].as_array().unwrap().is_empty()
            && r["points"].as_u64().unwrap() >= seconds / 6
            && r["grasp_ok"] == true;
        return if ok {
            Ok(Judged::Passed)
        } else {
            Err("a run passed short".into())
        };
    }
    failed_starved(r, log).map(|()| Judged::Starved)
}

/// A run that failed: the machine starved its controller (which computed on time), and the
/// system failed safe; or why not.
fn failed_starved(r: &Value, log: &str) -> Result<(), String> {
    // A controller that computes in microseconds loses 10 commands of 100 only when the machine
    // does not run it; one whose median cycle takes a tenth of the period is slow itself.
    let median_us = r["compute_us_p50"].as_f64().unwrap();
    if median_us > 100.0 {
        return Err(format!(
            "a slow controller, not a starved one: its median compute took {median_us} us"
        ));
    }
    let worst = r["min_window_success_rate"].as_f64().unwrap();
    if worst >= 0.9 {
        return Err("a run failed with its controller on time".into());
    }
    let flags = r["arm_flags"].as_u64().unwrap() as u32;
    if flags & !(COMMUNICATION_CONSTRAINTS | JOINT_VELOCITY_LIMIT) != 0 {
        return Err("a reflex starvation does not cause".into());
    }
    if flags & JOINT_VELOCITY_LIMIT != 0 {
        // Stale torques, not commanded ones: the arm was losing commands when it braked.
        let at = r["first_reflex"]["window_success_rate"].as_f64().unwrap();
        if at >= 0.9 {
            return Err("a velocity reflex while commanded".into());
        }
    }
    if flags != 0 && r["reflexes"].as_u64() != Some(1) {
        return Err("more than one reflex".into());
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
    if !(latched("state_gap") || latched("arm_lost") || (flags != 0 && latched("arm_reflex"))) {
        return Err("a starved run failed without the fault starvation latches".into());
    }
    eprintln!("the machine starved the controller: {r}");
    Ok(())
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

#[test]
fn a_slow_controller_fails_the_judgement_that_excuses_a_starved_one() {
    // Every command sent 1.5 ms after its state: lost on the robot's clock, whatever the host.
    let pad = [(controller::runtime::PAD_COMPUTE_ENV, "1500")];
    let (r, log, verdict) = run_judged("shm", 3, &pad);
    let why = verdict.expect_err("a slow controller judged passed or starved");
    assert!(why.contains("a slow controller"), "{why}: {r}\n{log}");
}
