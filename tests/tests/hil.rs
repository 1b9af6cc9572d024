//! The hardware-in-the-loop suite through `igrasp hil`: the real controller process against the
//! fake arm process on rapier3d physics, with the arm in lockstep (the same code and physics as
//! the real-time clock, faster). Every assertion is on what the arm and the world measured.
//! One suite, two backends: over iceoryx2 (`sim arm`) and over the Franka Control Interface
//! (`sim fci-robot`, the controller's `fci` backend).

use igrasp_tests::harness::run_json;
use serde_json::Value;
use std::path::Path;
use std::time::Duration;

/// Runs `igrasp hil --json args`: its exit code, last-line JSON and log.
fn hil(args: &[&str]) -> (Option<i32>, Value, String) {
    let _one = igrasp_tests::harness::one_system_at_a_time();
    let mut all = vec!["hil", "--json"];
    all.extend_from_slice(args);
    run_json("igrasp", &all, Duration::from_secs(600))
}

fn fixture(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(name)
        .display()
        .to_string()
}

#[test]
fn twenty_pointing_poses_are_held_within_5_mm() {
    pointing("shm");
}

#[test]
fn over_fci_twenty_pointing_poses_are_held_within_5_mm() {
    pointing("fci");
}

/// Over FCI, what the fake robot's command service counted: one client of the right version,
/// its set-up taken, every motion a Move of its own, nothing refused. Null over shm.
fn assert_fci_session(r: &Value, backend: &str) {
    let fci = &r["fci"];
    if backend == "shm" {
        assert!(fci.is_null(), "{r}");
        return;
    }
    assert_eq!(fci["connects"], 1, "{r}");
    assert_eq!(fci["refused_versions"], 0, "{r}");
    assert_eq!(fci["refused_messages"], 0, "{r}");
    assert!(fci["motions"].as_u64().unwrap() >= 1, "{r}");
    assert_eq!(fci["reflex_aborts"], 0, "{r}");
    // The controller's set-up from [controller.fci] reached the robot.
    let defaults = igrasp_config::Config::defaults().unwrap().controller.fci;
    assert_eq!(
        fci["reflex_torque_nm"],
        serde_json::json!(defaults.reflex_torque_nm),
        "{r}"
    );
}

fn pointing(backend: &str) {
    let (code, r, log) = hil(&[
        "--points",
        "20",
        "--grasps",
        "0",
        "--seed",
        "3",
        "--lockstep",
        "--backend",
        backend,
    ]);
    assert_eq!(r["backend"], backend, "{r}");
    assert_eq!(code, Some(0), "{r}\n{log}");
    assert_fci_session(&r, backend);
    assert_eq!(r["points"], 20, "{r}");
    assert_eq!(r["point_failures"].as_array().unwrap().len(), 0, "{r}");
    let error = r["point_error_mm_max"].as_f64().unwrap();
    assert!(error < 5.0, "worst pointing error {error} mm");
    // "Done" means there and still, not swinging through.
    let at_done = r["point_error_at_done_mm_max"].as_f64().unwrap();
    assert!(at_done < 5.0, "worst pointing error when done {at_done} mm");
    assert!(r["grasp_ok"].is_null(), "{r}");
    assert_eq!(
        (r["reflexes"].as_u64(), r["arm_flags"].as_u64()),
        (Some(0), Some(0))
    );
    assert_eq!(r["engine"], "rapier");
}

#[test]
fn five_objects_of_different_widths_rise_with_the_hand() {
    grasping("shm");
}

#[test]
fn over_fci_five_objects_of_different_widths_rise_with_the_hand() {
    grasping("fci");
}

fn grasping(backend: &str) {
    let scene = fixture("hil_grasps.toml");
    let (code, r, log) = hil(&[
        "--points",
        "0",
        "--grasps",
        "5",
        "--scene",
        &scene,
        "--lockstep",
        "--backend",
        backend,
    ]);
    assert_eq!(r["backend"], backend, "{r}");
    assert_eq!(code, Some(0), "{r}\n{log}");
    assert_fci_session(&r, backend);
    let grasps = r["grasps"].as_array().unwrap();
    assert_eq!(grasps.len(), 5, "{r}");
    let mut widths: Vec<f64> = grasps
        .iter()
        .map(|g| g["width_m"].as_f64().unwrap())
        .collect();
    widths.sort_by(f64::total_cmp);
    assert!(widths.windows(2).all(|w| w[1] - w[0] > 0.002), "{widths:?}");
    for g in grasps {
        // The gripper reported the grasp (done, not missed), and the world says the object rose.
        assert_eq!(g["grasped"], true, "{g}");
        let lift = g["lifted_m"].as_f64().unwrap();
        assert!(lift >= 0.10, "{g}");
        // The controller weighed it in the hand (the world knows its mass; the controller
        // does not).
        let (mass, identified) = (
            g["mass_kg"].as_f64().unwrap(),
            g["identified_kg"].as_f64().unwrap(),
        );
        assert!((identified - mass).abs() <= 0.1 * mass, "{g}");
    }
    if backend == "fci" {
        // Each load reached the robot, and each opening of the hand took it back: the set-up's
        // configured load, then every object's load and its release in turn.
        let configured = igrasp_config::Config::defaults()
            .unwrap()
            .controller
            .fci
            .load_mass_kg;
        let mut expected = vec![configured];
        for (k, g) in grasps.iter().enumerate() {
            if k > 0 {
                expected.push(configured);
            }
            expected.push(configured + g["identified_kg"].as_f64().unwrap());
        }
        let loads: Vec<f64> = r["fci"]["loads_kg"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(loads.len(), expected.len(), "{r}");
        for (got, want) in loads.iter().zip(&expected) {
            assert!((got - want).abs() < 1e-9, "{loads:?} against {expected:?}");
        }
    }
    assert_eq!(r["grasp_ok"], true);
    assert_eq!(r["reflexes"], 0, "{r}");
}

#[test]
fn a_link_losing_19_commands_in_every_100_or_4_in_10_still_points_and_lifts() {
    // 4 in 10 keeps the configured minimum success rate, 0.6, exactly: no command-loss fault.
    let links = [
        ("shm", 19, 100),
        ("fci", 19, 100),
        ("shm", 4, 10),
        ("fci", 4, 10),
    ];
    for (backend, run, every) in links {
        let (code, r, log) = lossy_link(backend, run, every, &["--points", "3"]);
        assert_eq!(code, Some(0), "{r}\n{log}");
        assert_eq!(
            (&r["reflexes"], &r["arm_flags"]),
            (&0.into(), &0.into()),
            "{r}"
        );
        let kept = 1.0 - run as f64 / every as f64;
        let rate = r["success_rate"].as_f64().unwrap();
        assert!((rate - kept).abs() <= 0.01, "{r}");
        assert_eq!(r["min_window_success_rate"].as_f64(), Some(kept), "{r}");
        assert_eq!(
            (&r["points"], &r["point_failure_count"]),
            (&3.into(), &0.into()),
            "{r}"
        );
        assert_eq!(r["grasp_ok"], true, "{r}");
    }
}

#[test]
fn a_controller_losing_half_its_commands_faults_and_leaves_the_arm_to_the_robot() {
    for backend in ["shm", "fci"] {
        // A second of robot time: the arm's clock goes on past the fault.
        let (code, r, log) = lossy_link(backend, 5, 10, &["--seconds", "1"]);
        assert_ne!(code, Some(0), "{r}\n{log}");
        let fault = log
            .lines()
            .find(|l| l.contains("ERROR controller::runtime::report: fault:"))
            .unwrap_or_else(|| panic!("no fault: {log}"));
        assert!(fault.contains("code=\"command_loss\""), "{fault}");
        assert!(fault.contains("(minimum 0.6)"), "{fault}");
        assert_eq!(r["point_failure_count"], r["points"], "{r}");
        assert_eq!(r["grasp_ok"], false, "{r}");
        // The stale torques of the lost commands never drove a joint past its velocity limit
        // (they did, before the fault existed).
        match backend {
            // The robot took the arm at once: one motion, no reflex.
            "fci" => {
                assert_eq!(r["arm_flags"], 0, "{r}");
                assert_eq!(r["fci"]["motions"], 1, "{r}");
            }
            // A fake arm over shared memory has no hand-over: it brakes on its communication
            // reflex once the controller's commands stop.
            _ => {
                let flags = r["arm_flags"].as_u64().unwrap() as u32;
                assert_eq!(
                    flags,
                    shm_types::error_flags::COMMUNICATION_CONSTRAINTS,
                    "{r}"
                );
                assert_eq!(r["reflexes"], 1, "{r}");
            }
        }
    }
}

/// Pointing motions (`length`: how many, or for how long) and a grasp in lockstep over
/// `backend`, the arm dropping `run` commands of every `every`.
fn lossy_link(
    backend: &str,
    run: u64,
    every: u64,
    length: &[&str],
) -> (Option<i32>, Value, String) {
    let (run_arg, every_arg) = (run.to_string(), every.to_string());
    let mut args = length.to_vec();
    args.extend_from_slice(&[
        "--grasps",
        "1",
        "--seed",
        "2",
        "--lockstep",
        "--drop-commands",
        &run_arg,
        "--drop-every",
        &every_arg,
        "--backend",
        backend,
    ]);
    let (code, r, log) = hil(&args);
    assert_eq!(
        (&r["backend"], &r["drop_commands"]),
        (&backend.into(), &run.into()),
        "{r}"
    );
    (code, r, log)
}

#[test]
fn a_hil_run_stopped_by_sigint_reports_the_motions_it_completed_and_exits_130() {
    let _one = igrasp_tests::harness::one_system_at_a_time();
    let mut run = igrasp_tests::harness::Spawned::start(
        &igrasp_tests::harness::workspace_bin("igrasp"),
        &["hil", "--json", "--points", "100000"],
        "unused_",
    );
    run.wait_for("[hil] 2 points", Duration::from_secs(120));
    run.signal(libc::SIGINT);
    let status = run.wait_exit(Duration::from_secs(60));
    let log = run.log_text();
    assert_eq!(status.code(), Some(130), "{log}");
    let last = log
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .expect("a JSON line");
    let json: Value = serde_json::from_str(last).unwrap();
    assert_eq!(json["interrupted"], "SIGINT", "{json}");
    let points = json["points"].as_u64().unwrap();
    assert!((2..100_000).contains(&points), "{points} points\n{log}");
}
