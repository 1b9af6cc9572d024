//! The real-robot backend (`[controller] backend = "fci"`): a Panda over the Franka Control
//! Interface, protocol version 5 (system 4.2.1 or later, what libfranka 0.9 speaks), through
//! the `franka-rs` client.
//!
//! - [`run_fci_control_thread`]: franka-rs's torque callback runs the same control step as the
//!   shared-memory backend; reflexes become the state machine's faults by name
//!   ([`robot_errors`]); `Recover` becomes the robot's automatic error recovery.
//! - [`FciGripper`]: the Franka Hand's own protocol on threads of its own; its state reaches
//!   the callback through atomics ([`HandShared`]).
//!
//! What franka-rs's loop itself does each cycle, around the callback (read in its sources): a
//! `poll` and a peeking `recv` on the command socket, a draining `recvfrom` and one `sendto` on
//! the state socket, and three or four uncontended mutexes (its state, the UDP peer, its
//! logger, kept at size 0 here). It allocates nothing in steady state (counted, with the
//! callback: `tests/tests/allocation.rs`).
//!
//! Where franka-rs falls short, and what the controller does about it:
//! - its UDP read waits 1 s for a state (fixed, `network/udp.rs`), so a robot that vanishes is
//!   noticed after 1 s, not after `arm_lost_timeout_ms` (the robot itself brakes after 20 ms);
//! - its TCP commands wait for their reply without a deadline (`network/tcp.rs`), so a robot or
//!   hand that accepts a command and never answers holds that thread (after a UDP time-out it
//!   shuts the command socket down, so a lost robot does not);
//! - connecting raises the calling thread to SCHED_FIFO 99 even with real-time ignored
//!   (`robot_impl/mod.rs`): the configured scheduling is put back after every connect.

mod callback_link;
pub mod connection_cut;
mod control;
mod gripper;
pub mod recovery;
pub mod robot_errors;
mod setup;
mod state_bridge;

pub use callback_link::CallbackLink;
pub use control::{
    CallbackStep, END_EFFECTOR_TOLERANCE_KG, FciError, LOAD_ECHO_TOLERANCE_KG, audit_realtime,
    check_end_effector, refuse_test_settings, run_fci_control_thread,
};
pub use gripper::{FciGripper, HandShared};
pub use setup::{RobotLoad, connect, send_load, set_up};
pub use state_bridge::{HandReading, arm_state_of};
