//! `igrasp eval` and `igrasp profile`: the versioned configurations are the generator's, five of
//! them run through the whole system (real processes, physics, simulated user) lift their
//! targets, every method makes its row of the table, a profile has every stage and its raw
//! trail, and a bad configurations file is refused naming what is wrong.

use igrasp::eval::configurations::{EvalConfigurations, generate};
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

/// `igrasp <command> --seed 1 <args> --json` on the shared machine's configuration, one run at
/// a time: the exit code, the last line's JSON and the log.
fn whole_system_json(
    command: &str,
    args: &[&str],
    timeout: Duration,
) -> (Option<i32>, serde_json::Value, String) {
    let _one = igrasp_tests::harness::one_system_at_a_time();
    let config = shared_machine_config();
    let mut all = vec![command, "--seed", "1", "--config", config.to_str().unwrap()];
    all.extend_from_slice(args);
    all.push("--json");
    run_json("igrasp", &all, timeout)
}

/// `igrasp eval --seed 1 <args> --json`.
fn eval_json(args: &[&str], timeout: Duration) -> (Option<i32>, serde_json::Value, String) {
    whole_system_json("eval", args, timeout)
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
fn every_method_through_the_whole_system_makes_its_row_of_the_table() {
    let (code, json, log) = eval_json(&["--all", "--configs", "1"], Duration::from_secs(900));
    assert_eq!(code, Some(0), "{log}");
    let methods: Vec<&str> = json["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["method"].as_str().unwrap())
        .collect();
    assert_eq!(
        methods,
        ["randask", "reg", "fetch", "ingress", "attr"],
        "{json}"
    );
    let trials = json["trial_outcomes"].as_array().unwrap();
    assert_eq!(trials.len(), 5, "{json}");
    // The table: a header, the grounding-only row, a row per method with its own figures.
    let table: Vec<&str> = log.lines().filter(|l| l.starts_with("| ")).collect();
    assert_eq!(table.len(), 7, "{log}");
    assert!(table[1].starts_with("| grounding only |"), "{log}");
    for (m, t) in json["methods"].as_array().unwrap().iter().zip(trials) {
        assert_eq!(m["trials"], 1, "{m}");
        let successes = u64::from(t["success"].as_bool().unwrap());
        assert_eq!(m["successes"], successes, "{m} {t}");
        assert_eq!(
            m["mean_questions"].as_f64(),
            t["questions"].as_f64(),
            "{m} {t}"
        );
        let row = table
            .iter()
            .find(|l| l.starts_with(&format!("| {} |", m["method"].as_str().unwrap())))
            .unwrap_or_else(|| panic!("no row for {m}\n{log}"));
        assert!(row.contains(&format!("| {successes} / 1 |")), "{row}");
    }
}

#[test]
fn a_profile_of_one_episode_has_every_stage_and_its_raw_trail() {
    let csv = std::env::temp_dir().join(format!("igrasp_{}_profile.csv", std::process::id()));
    // In lockstep: on the real-time clock (the default) the 2-core VM's host starved the
    // controller into the robot's communication reflex mid-episode in two runs of the suite,
    // and what is checked here is the collection, the same on either clock.
    let (code, json, log) = whole_system_json(
        "profile",
        &[
            "--episodes",
            "1",
            "--lockstep",
            "--csv",
            csv.to_str().unwrap(),
        ],
        Duration::from_secs(600),
    );
    assert_eq!(code, Some(0), "{log}");
    assert_eq!(
        (&json["episodes"], &json["successes"], &json["clock"]),
        (&1.into(), &1.into(), &"lockstep".into()),
        "{json}"
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let _ = std::fs::remove_file(&csv);
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("episode,stage,latency_ns"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // Attr-POMDP may grasp without asking; then no answer has a latency.
    let asked = !log.contains("; 0 question(s)");
    for stage in igrasp::latency_profile::STAGES {
        let s = &json["stages"][stage];
        let n = s["samples"].as_u64().unwrap();
        if !asked && matches!(stage, "question->answer" | "answer->decision") {
            continue;
        }
        assert!(n > 0, "{stage}: no samples\n{json}");
        let (p50, p99, max) = (
            s["p50_us"].as_f64().unwrap(),
            s["p99_us"].as_f64().unwrap(),
            s["max_us"].as_f64().unwrap(),
        );
        assert!(0.0 <= p50 && p50 <= p99 && p99 <= max, "{stage}: {s}");
        // The raw trail holds every sample the table summarises, in ns.
        let raw: Vec<u64> = rows
            .iter()
            .filter(|r| r[1] == stage)
            .map(|r| r[2].parse().unwrap())
            .collect();
        assert_eq!(raw.len() as u64, n, "{stage}");
        assert_eq!(
            raw.iter().max().map(|&m| m as f64 / 1e3),
            Some(max),
            "{stage}"
        );
    }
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

#[test]
fn a_signalled_eval_ends_its_trial_reports_what_completed_and_resumes_from_its_record() {
    let _one = igrasp_tests::harness::one_system_at_a_time();
    let config = shared_machine_config();
    let out = temp_file("trials.jsonl", "");
    let (out_s, config_s) = (out.to_str().unwrap(), config.to_str().unwrap());
    let args = [
        "eval",
        "--configs",
        "3",
        "--method",
        "attr",
        "--seed",
        "1",
        "--config",
        config_s,
        "--out",
        out_s,
        "--json",
    ];
    let lines = || {
        std::fs::read_to_string(&out)
            .unwrap_or_default()
            .lines()
            .count()
    };
    let mut run = igrasp_tests::harness::Spawned::start(
        &igrasp_tests::harness::workspace_bin("igrasp"),
        &args,
        "unused_",
    );
    // Once the first trial is on record, SIGTERM: the one under way ends, uncounted.
    let deadline = std::time::Instant::now() + Duration::from_secs(300);
    while lines() == 0 && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(lines(), 1, "{}", run.log_text());
    run.signal(libc::SIGTERM);
    let status = run.wait_exit(Duration::from_secs(120));
    let log = run.log_text();
    assert_eq!(status.code(), Some(143), "{log}");
    let json: serde_json::Value =
        serde_json::from_str(log.lines().rev().find(|l| l.starts_with('{')).unwrap()).unwrap();
    assert_eq!(json["interrupted"], "SIGTERM", "{json}");
    let recorded = lines();
    assert!(
        (1..3).contains(&recorded),
        "{recorded} trials recorded\n{log}"
    );
    assert_eq!(
        json["trials"], recorded,
        "the summary is of the trials on record: {json}"
    );
    // Progress lines only for the trials on record (one under way was ended, uncounted).
    assert_eq!(
        log.matches("[eval] attr ").count() - log.matches("not counted").count(),
        recorded,
        "{log}"
    );
    // Resumed, only the trials not on record run; the summary counts all three.
    let mut resumed = args.to_vec();
    resumed.extend(["--resume", out_s]);
    let (code, json, log) =
        igrasp_tests::harness::run_json("igrasp", &resumed, Duration::from_secs(600));
    assert_eq!(code, Some(0), "{log}");
    assert_eq!(json["trials"], 3, "{json}");
    assert!(json["interrupted"].is_null(), "{json}");
    assert_eq!(log.matches("[eval] attr ").count(), 3 - recorded, "{log}");
    assert_eq!(lines(), 3);
}
