//! A process killed with SIGKILL is restarted and reopens its services without a stale-resource
//! error.

use igrasp_config::Config;
use igrasp_tests::harness::{Spawned, eventually, unique_prefix, workspace_bin};
use node::ipc::{Ipc, Subscriber};
use shm_types::ArmState;
use std::time::Duration;

/// Receives arm states until one with `seq < below` arrives (from a freshly started arm).
fn fresh_state(ipc: &Ipc, sub: &mut Subscriber<ArmState>, below: u64) -> ArmState {
    eventually(ipc, "fresh arm state", || {
        sub.receive().unwrap().filter(|s| s.seq < below)
    })
}

#[test]
fn a_process_killed_with_sigkill_restarts_and_reopens_its_services() {
    let prefix = unique_prefix("kill");
    let mut config = Config::defaults().unwrap();
    config.ipc.prefix = prefix.clone();
    let observer = Ipc::open("observer", &config.ipc).unwrap();
    let mut states = observer.subscriber::<ArmState>().unwrap();

    let arm = workspace_bin("sim");
    let mut first = Spawned::start(&arm, &["arm"], &prefix);
    first.wait_ready();
    fresh_state(&observer, &mut states, u64::MAX);
    first.signal(libc::SIGKILL);
    assert_eq!(
        first.wait_exit(Duration::from_secs(10)).code(),
        None,
        "killed, not exited"
    );

    // arm_state admits one publisher: the dead one's port must be reclaimed for this to start.
    assert_eq!(config.ipc.qos.arm_state.max_publishers, 1);
    let mut second = Spawned::start(&arm, &["arm"], &prefix);
    second.wait_ready();
    let state = fresh_state(&observer, &mut states, 1000);
    assert!(state.seq < 1000);
    let log = second.log_text();
    assert!(
        !log.contains("ERROR") && !log.to_lowercase().contains("stale"),
        "restart logged a problem:\n{log}"
    );
    second.signal(libc::SIGTERM);
    assert_eq!(
        second.wait_exit(Duration::from_secs(10)).code(),
        Some(0),
        "{}",
        second.log_text()
    );
}
