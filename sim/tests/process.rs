//! Each sim role starts, runs until SIGTERM or SIGINT, exits 0, and refuses a bad config.

#[test]
fn sim_processes_lifecycle() {
    for role in ["arm", "camera", "user"] {
        igrasp_tests::harness::check_process_binary(env!("CARGO_BIN_EXE_sim").as_ref(), &[role]);
    }
}
