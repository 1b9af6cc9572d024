//! The planner binary starts, runs until SIGTERM or SIGINT, exits 0, and refuses a bad config.

#[test]
fn planner_process_lifecycle() {
    igrasp_tests::harness::check_process_binary(env!("CARGO_BIN_EXE_planner_proc").as_ref(), &[]);
}

/// The planner that goes on the robot links nothing of the simulation: no crate it depends on
/// (following path dependencies through their manifests) is `sim`.
#[test]
fn the_deployed_planner_does_not_depend_on_the_simulation() {
    fn path_dependencies(manifest_dir: &std::path::Path, seen: &mut Vec<String>) {
        let text = std::fs::read_to_string(manifest_dir.join("Cargo.toml")).unwrap();
        let manifest: toml::Table = text.parse().unwrap();
        let Some(deps) = manifest.get("dependencies").and_then(|d| d.as_table()) else {
            return;
        };
        let workspace: toml::Table = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../Cargo.toml"),
        )
        .unwrap()
        .parse()
        .unwrap();
        let shared = &workspace["workspace"]["dependencies"];
        for (name, spec) in deps {
            let path = spec
                .get("path")
                .or_else(|| {
                    spec.get("workspace")
                        .and_then(|_| shared.get(name)?.get("path"))
                })
                .and_then(|p| p.as_str());
            let Some(path) = path else { continue };
            if seen.contains(name) {
                continue;
            }
            seen.push(name.clone());
            let base = if spec.get("workspace").is_some() {
                std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
            } else {
                manifest_dir.to_path_buf()
            };
            path_dependencies(&base.join(path), seen);
        }
    }
    let mut seen = Vec::new();
    path_dependencies(std::path::Path::new(env!("CARGO_MANIFEST_DIR")), &mut seen);
    assert!(seen.contains(&"shm_types".to_owned()), "{seen:?}");
    assert!(
        !seen.iter().any(|d| d == "sim"),
        "planner_proc reaches sim through {seen:?}"
    );
}
