//! `igrasp eval`: the versioned configurations are the generator's, five of them run through
//! the whole system (real processes, physics, simulated user) lift their targets, and a bad
//! configurations file is refused naming what is wrong.

use igrasp::eval_configurations::{EvalConfigurations, generate};
use igrasp_tests::harness::{run_json, shared_machine_config, temp_file};
use std::path::Path;
use std::time::Duration;

const VERSIONED: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../config/eval_configurations.toml"
);

#[test]
fn the_versioned_configurations_are_what_the_generator_makes() {
    let catalog = sim::Catalog::builtin().unwrap();
    let file = EvalConfigurations::load(Path::new(VERSIONED), &catalog).unwrap();
    let config = igrasp_config::Config::defaults().unwrap();
    let header = sim::frame_header(&config.camera);
    let camera = shm_types::PinholeCamera::of(&header);
    let fresh = generate(
        &catalog,
        &camera,
        [header.width, header.height],
        file.configuration.len(),
        file.seed,
    );
    assert_eq!(file.configuration.len(), 70);
    assert_eq!(
        fresh, file.configuration,
        "regenerate with tools/make_eval_configurations.sh"
    );
    // Every query is ambiguous: the robot has something to ask.
    assert!(file.configuration.iter().all(|c| c.kind != "unambiguous"));
}

/// One whole-system run at a time: each is six processes, and the machine has two cores.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// `igrasp eval --seed 1 <args> --json` on the shared machine's configuration, one run at a
/// time: the exit code, the last line's JSON and the log.
fn eval_json(args: &[&str], timeout: Duration) -> (Option<i32>, serde_json::Value, String) {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let config = shared_machine_config();
    let mut all = vec!["eval", "--seed", "1", "--config", config.to_str().unwrap()];
    all.extend_from_slice(args);
    all.push("--json");
    run_json("igrasp", &all, timeout)
}

#[test]
fn five_configurations_through_the_whole_system_lift_their_targets() {
    let (code, json, log) = eval_json(
        &["--configs", "5", "--method", "attr"],
        Duration::from_secs(900),
    );
    assert_eq!(code, Some(0), "{log}");
    assert_eq!(json["trials"], 5, "{json}");
    let cap = igrasp_config::Config::defaults()
        .unwrap()
        .planner
        .question_cap;
    for t in json["trial_outcomes"].as_array().unwrap() {
        assert_eq!(t["success"], true, "{t}\n{log}");
        assert_eq!(t["correct"], true, "{t}");
        assert_eq!(t["clean_exits"], true, "{t}");
        assert!(t["questions"].as_u64().unwrap() <= u64::from(cap), "{t}");
    }
    assert_eq!(json["successes"], 5);
    // Progress lines, one per configuration, as the run goes.
    assert_eq!(log.matches("[eval] attr ").count(), 5, "{log}");
}

#[test]
fn over_fci_two_configurations_through_the_whole_system_lift_their_targets() {
    let (code, json, log) = eval_json(
        &["--configs", "2", "--backend", "fci"],
        Duration::from_secs(600),
    );
    assert_eq!(code, Some(0), "{log}");
    assert_eq!(
        (&json["trials"], &json["backend"]),
        (&2.into(), &"fci".into()),
        "{json}"
    );
    for t in json["trial_outcomes"].as_array().unwrap() {
        assert_eq!(t["success"], true, "{t}\n{log}");
        assert_eq!(t["clean_exits"], true, "{t}");
    }
}

#[test]
fn a_bad_configurations_file_is_refused_naming_the_entry() {
    let file = temp_file(
        "bad_eval.toml",
        "seed = 1\n[[configuration]]\nscene_seed = 5\ntarget = 40\nquery = \"x\"\n\
         kind = \"super category\"\ntarget_name = \"x\"\n",
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_igrasp"))
        .args(["eval", "--configurations", file.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("configuration[0] (scene seed 5)") && err.contains("target 40"),
        "{err}"
    );
}
