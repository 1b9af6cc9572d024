//! # igrasp_tests
//!
//! Integration tests that start the real process binaries, and the process-to-process IPC
//! benchmark. [`fixtures`] holds one deterministic, valid sample of every wire type;
//! [`harness`] starts processes in an isolated iceoryx2 prefix and reads their logs;
//! [`pingpong`] is the iceoryx2 side of the benchmark; [`counting_allocator`] proves
//! allocation-free paths.

pub mod counting_allocator;
pub mod fixtures;
pub mod harness;
pub mod pingpong;
