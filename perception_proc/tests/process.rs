//! The perception binary starts, runs until SIGTERM or SIGINT, exits 0, and refuses a bad config.

#[test]
fn perception_process_lifecycle() {
    igrasp_tests::harness::check_process_binary(
        env!("CARGO_BIN_EXE_perception_proc").as_ref(),
        &[],
    );
}

/// Without ONNX Runtime, or with a model folder that is not a backend, the process exits 1 and
/// says what is wrong and what to run, before it opens its services' loop.
#[test]
fn a_missing_runtime_or_backend_is_named_at_start() {
    use igrasp_tests::harness::{Spawned, temp_file, unique_prefix};
    use std::time::Duration;
    let program = env!("CARGO_BIN_EXE_perception_proc");
    for (name, text, needles) in [
        (
            "no_runtime.toml",
            "[perception]\nonnxruntime_library = \"/nonexistent/libonnxruntime.so\"\n",
            &[
                "ONNX Runtime 1.31 not found",
                "/nonexistent/libonnxruntime.so",
                "tools/setup.sh",
            ][..],
        ),
        (
            "no_models.toml",
            "[perception]\nmodels_dir = \"/nonexistent/models\"\n",
            &["/nonexistent/models/manifest.toml", "cannot read"][..],
        ),
    ] {
        let file = temp_file(name, text);
        let file = file.to_str().unwrap();
        let mut p = Spawned::start(program.as_ref(), &["--config", file], &unique_prefix("ort"));
        let status = p.wait_exit(Duration::from_secs(20));
        let log = p.log_text();
        assert_eq!(status.code(), Some(1), "{log}");
        for needle in needles {
            assert!(log.contains(needle), "must say {needle:?}:\n{log}");
        }
        assert!(!log.contains("panicked"), "{log}");
    }
}
