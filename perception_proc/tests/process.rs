//! The perception binary starts, runs until SIGTERM or SIGINT, exits 0, and refuses a bad config.

#[test]
fn perception_process_lifecycle() {
    igrasp_tests::harness::check_process_binary(
        env!("CARGO_BIN_EXE_perception_proc").as_ref(),
        &[],
    );
}
