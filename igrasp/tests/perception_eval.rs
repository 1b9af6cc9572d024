//! `igrasp perception-eval` on held-out seeds (the models were trained on scenes seeded from
//! 2^40, which evaluation never uses): the thresholds, and Table I's split into
//! unambiguous and ambiguous queries.

use std::process::Command;

fn eval(args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_igrasp"))
        .arg("perception-eval")
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn held_out_scenes_meet_the_perception_thresholds() {
    for seed in ["4242", "77"] {
        let (code, stdout, stderr) = eval(&["--scenes", "25", "--seed", seed, "--json"]);
        assert_eq!(code, Some(0), "{stderr}");
        let last = stdout.lines().last().unwrap();
        let v: serde_json::Value = serde_json::from_str(last).unwrap();
        let f = |k: &str| {
            v[k].as_f64()
                .unwrap_or_else(|| panic!("{k} missing: {last}"))
        };
        assert_eq!(f("scenes"), 25.0);
        assert!(f("objectness_recall") >= 0.95, "{last}");
        assert!(f("objectness_precision") >= 0.95, "{last}");
        assert!(f("color_top1") >= 0.9, "{last}");
        assert!(f("grounding_top1_unambiguous") >= 0.85, "{last}");
        // Ambiguous queries leave several candidates: grounding alone picks one of them, as
        // MAttNet's 27 % on RefCOCO; that is what the dialogue is for.
        let ambiguous = f("grounding_top1_ambiguous");
        assert!(ambiguous > 0.0 && ambiguous < 0.8, "{last}");
        assert!(
            f("unambiguous_queries") >= 100.0 && f("ambiguous_queries") >= 100.0,
            "{last}"
        );
        assert!(f("latency_ms_p50") > 0.0 && f("latency_ms_p99") >= f("latency_ms_p50"));
    }
}

#[test]
fn missing_models_are_a_named_error() {
    let dir = std::env::temp_dir().join(format!("igrasp_eval_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("c.toml");
    std::fs::write(
        &config,
        format!("[perception]\nmodels_dir = \"{}\"\n", dir.display()),
    )
    .unwrap();
    let (code, _, stderr) = eval(&["--scenes", "1", "--config", config.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("manifest.toml") && stderr.contains("cannot read"),
        "{stderr}"
    );
}
