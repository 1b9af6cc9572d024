//! The controller process's two halves: the 1 kHz [`ControlThread`] that does nothing but
//! control, and the [`Dispatcher`] that turns requests into plans and events into statuses on a
//! thread that may block, log and allocate. They meet only in preallocated lock-free queues
//! ([`Queues`]).

mod arm_side;
mod control_thread;
mod dispatcher;
pub mod event_handover;
mod io_side;
pub mod liveness;
mod report;
pub mod scene;
mod shm_link;

pub use arm_side::ArmSide;
pub use control_thread::{
    ArmLink, COMMAND_QUEUE, ControlCounters, ControlThread, EVENT_QUEUE, IoEnds, PAD_COMPUTE_ENV,
    Queues, RETIRED_QUEUE, RtEnds, SNAPSHOT_PERIOD_NS, SNAPSHOT_QUEUE,
};
pub use dispatcher::{Dispatcher, IdentifiedLoad, Output, TRAIL_CAPACITY, describe};
pub use event_handover::{EventHandover, VITAL_BACKLOG, VITAL_EVENT_SLOTS};
pub use io_side::{
    EXIT_CUT_GRACE, EXIT_HUNG_CALL, EXIT_STOP_ID, EXIT_STOP_TIMEOUT, EXIT_TIMEOUT, IoSide,
    IoSideError, STATE_PERIOD_NS,
};
pub use liveness::{Alarm, CallSlot, Line, Liveness, Overdue, RobotCall, Verdict, Watchdog};
pub use report::{controller_state, log_event};
pub use shm_link::{ControlReport, ControlThreadError, ShmArm, run_control_thread};
