//! The `disambig` command line: generate, benchmark, Q-values, bad input, and an attribute added
//! by configuration and data alone.

use igrasp_config::Config;
use planner_proc::episode::parse_episodes;
use planner_proc::{AttrPomdp, PreparedEpisode};
use serde_json::Value;
use std::process::{Command, Output};

const DISAMBIG: &str = env!("CARGO_BIN_EXE_disambig");

fn temp(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("disambig_{}_{name}", std::process::id()))
}

fn run(args: &[&str]) -> Output {
    Command::new(DISAMBIG)
        .args(args)
        .output()
        .expect("disambig runs")
}

fn last_json(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(stdout.lines().last().expect("output")).expect("last line is JSON")
}

#[test]
fn gen_then_bench_every_method() {
    let file = temp("episodes.jsonl");
    let f = file.to_str().unwrap();
    let out = run(&[
        "gen",
        "--episodes",
        "40",
        "--seed",
        "3",
        "--out",
        f,
        "--objects",
        "8..10",
        "--ambiguity",
        "category",
    ]);
    assert!(out.status.success());
    let text = std::fs::read_to_string(&file).unwrap();
    let episodes =
        parse_episodes(f, &text, &Config::defaults().unwrap().planner.attributes).unwrap();
    assert_eq!(episodes.len(), 40);
    for method in ["attr", "fetch", "ingress", "randask", "reg"] {
        let report = last_json(&run(&[
            "bench",
            "--episodes",
            f,
            "--method",
            method,
            "--seed",
            "1",
            "--json",
        ]));
        assert_eq!(report["method"], method);
        assert_eq!(report["episodes"], 40);
        let accuracy = report["accuracy"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&accuracy));
        let questions = report["mean_questions"].as_f64().unwrap();
        assert!(
            (0.0..=10.0).contains(&questions),
            "{method}: at most the cap of 10 questions"
        );
        for key in ["decision_us_p50", "decision_us_p99", "decision_us_max"] {
            assert!(report[key].as_f64().unwrap() >= 0.0);
        }
    }
    // A perfectly reliable user and Attr-POMDP: the same seed gives the same run.
    let a = last_json(&run(&[
        "bench",
        "--episodes",
        f,
        "--method",
        "attr",
        "--user-noise",
        "0",
        "--json",
    ]));
    let b = last_json(&run(&[
        "bench",
        "--episodes",
        f,
        "--method",
        "attr",
        "--user-noise",
        "0",
        "--json",
    ]));
    assert_eq!(
        (a["accuracy"].clone(), a["mean_questions"].clone()),
        (b["accuracy"].clone(), b["mean_questions"].clone())
    );
}

#[test]
fn qvalues_print_the_planner_q_values_of_the_first_episode() {
    let file = temp("q.jsonl");
    let f = file.to_str().unwrap();
    assert!(
        run(&[
            "gen",
            "--episodes",
            "3",
            "--seed",
            "8",
            "--out",
            f,
            "--ambiguity",
            "full"
        ])
        .status
        .success()
    );
    let out = last_json(&run(&[
        "qvalues",
        "--episodes",
        f,
        "--depth",
        "2",
        "--json",
    ]));
    let config = Config::defaults().unwrap();
    let episodes = parse_episodes(
        f,
        &std::fs::read_to_string(&file).unwrap(),
        &config.planner.attributes,
    )
    .unwrap();
    let prepared = PreparedEpisode::new(&episodes[0], &config.planner).unwrap();
    let q = AttrPomdp::new(&config.planner).with_depth(2).q_values(
        &prepared.model,
        &prepared.initial_belief,
        0,
    );
    let belief: Vec<f64> = out["belief"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(belief, prepared.initial_belief.probabilities());
    let actions = out["actions"].as_array().unwrap();
    let names: Vec<&str> = actions
        .iter()
        .map(|a| a["action"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["grasp", "ask_color", "ask_location", "ask_point"]);
    assert_eq!(actions[0]["object"], q.grasp.0);
    assert_eq!(actions[3]["object"], q.ask_point.0);
    let values: Vec<f64> = actions.iter().map(|a| a["q"].as_f64().unwrap()).collect();
    let expected = [
        q.grasp.1,
        q.ask_attribute[0].unwrap(),
        q.ask_attribute[1].unwrap(),
        q.ask_point.1,
    ];
    for (got, want) in values.iter().zip(expected) {
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    }
}

#[test]
fn malformed_episodes_exit_2_naming_line_and_field() {
    let file = temp("bad.jsonl");
    let good = r#"{"id": "a", "target": 0, "objects": [{"score": 1, "color": [1,0,0,0,0,0,0,0,0,0], "center": [0.5, 0.5], "true_color": "white"}]}"#;
    let bad = good.replace("\"target\": 0", "\"target\": 4");
    std::fs::write(&file, format!("{good}\n{bad}\n")).unwrap();
    let out = run(&[
        "bench",
        "--episodes",
        file.to_str().unwrap(),
        "--method",
        "attr",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!(
            "{}:2: target: 4 is out of range for 1 objects",
            file.display()
        )),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"));
}

#[test]
fn a_size_attribute_is_added_by_config_and_data_alone() {
    // Every object has the same colour and place; only their size tells them apart.
    let config_file = temp("size.toml");
    let mut attributes = String::new();
    for a in &Config::defaults().unwrap().planner.attributes {
        attributes.push_str(&format!(
            "[[planner.attributes]]\nname = {:?}\nvalues = {:?}\n\n",
            a.name, a.values
        ));
    }
    attributes.push_str(
        "[[planner.attributes]]\nname = \"size\"\nvalues = [\"small\", \"medium\", \"large\"]\n",
    );
    std::fs::write(&config_file, attributes).unwrap();
    let object = |size: &str, row: &str| {
        format!(
            r#"{{"score": 1, "color": [0,0,1,0,0,0,0,0,0,0], "center": [0.5, 0.5], "true_color": "red", "attributes": {{"size": {row}}}, "true_attributes": {{"size": "{size}"}}}}"#
        )
    };
    let episode = format!(
        r#"{{"id": "sizes", "target": 2, "objects": [{}, {}, {}]}}"#,
        object("small", "[0.9, 0.1, 0.0]"),
        object("medium", "[0.1, 0.8, 0.1]"),
        object("large", "[0.0, 0.1, 0.9]")
    );
    let episodes = temp("sizes.jsonl");
    std::fs::write(&episodes, format!("{episode}\n")).unwrap();
    let (c, e) = (config_file.to_str().unwrap(), episodes.to_str().unwrap());
    let q = last_json(&run(&["--config", c, "qvalues", "--episodes", e, "--json"]));
    let actions = q["actions"].as_array().unwrap();
    let best = actions
        .iter()
        .max_by(|a, b| {
            a["q"]
                .as_f64()
                .unwrap()
                .total_cmp(&b["q"].as_f64().unwrap())
        })
        .unwrap();
    assert_eq!(best["action"], "ask_size", "{q}");
    let report = last_json(&run(&[
        "--config",
        c,
        "bench",
        "--episodes",
        e,
        "--method",
        "attr",
        "--user-noise",
        "0",
        "--json",
    ]));
    assert_eq!(
        (
            report["accuracy"].as_f64(),
            report["mean_questions"].as_f64()
        ),
        (Some(1.0), Some(1.0)),
        "{report}"
    );
}
