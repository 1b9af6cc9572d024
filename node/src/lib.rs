//! # node: how an igrasp process lives
//!
//! Everything a process of the system does around its stages, so that the wire contract
//! ([`shm_types`]) stays a crate of types alone: [`ipc`] opens the services of
//! [`Topic`](shm_types::Topic) with the QoS of the configuration ([`qos`]), [`process`] parses the
//! common command line, loads the configuration, starts the log queue and writes the exit report,
//! [`pacer`] paces a loop on the monotonic clock, [`latency_report`] summarises latency series,
//! [`log_queue`] keeps logging off the real-time path, and [`realtime`] applies SCHED_FIFO
//! priority, CPU pinning and locked memory.

pub mod ipc;
pub mod latency_report;
pub mod log_queue;
pub mod pacer;
pub mod process;
pub mod qos;
pub mod realtime;

pub use latency_report::LatencyReport;
