//! The hardware-in-the-loop suite through `igrasp hil`: the real controller process against the
//! fake arm process on rapier3d physics, with the arm in lockstep (the same code and physics as
//! the real-time clock, faster). Every assertion is on what the arm and the world measured.
//! One suite, two backends: over iceoryx2 (`sim arm`) and over the Franka Control Interface
//! (`sim fci-robot`, the controller's `fci` backend).

use igrasp_tests::harness::run_json;
use serde_json::Value;
use std::path::Path;
use std::time::Duration;

/// One run at a time: each is two processes stepping as fast as the other answers, and the
/// machine has two cores (run together they starve each other past the robot's 20 lost
/// commands).
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Runs `igrasp hil --json args`: its exit code, last-line JSON and log.
fn hil(args: &[&str]) -> (Option<i32>, Value, String) {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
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
