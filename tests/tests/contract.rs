//! Two real processes exchange every message type, field-exact.

use igrasp_tests::harness::{Spawned, unique_prefix};
use std::path::Path;
use std::time::Duration;

const PEER: &str = env!("CARGO_BIN_EXE_contract_peer");

#[test]
fn every_message_type_crosses_processes_field_exact() {
    let prefix = unique_prefix("contract");
    let mut receiver = Spawned::start(Path::new(PEER), &["expect"], &prefix);
    receiver.wait_ready();
    let mut sender = Spawned::start(Path::new(PEER), &["send"], &prefix);
    sender.wait_ready();
    let status = receiver.wait_exit(Duration::from_secs(60));
    let log = receiver.log_text();
    assert!(status.success(), "receiver failed ({status}):\n{log}");
    for topic in shm_types::Topic::ALL {
        assert!(
            log.contains(&format!("match {}", topic.service_name())),
            "{} not matched:\n{log}",
            topic.service_name()
        );
    }
    sender.signal(libc::SIGTERM);
    assert!(sender.wait_exit(Duration::from_secs(10)).success());
}
