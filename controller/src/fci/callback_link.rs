//! The [`ArmLink`] inside franka-rs's torque callback: the robot hands over one state, the
//! control step answers it, and the answer goes back as the callback's return value. States are
//! validated here, once, as every state from outside the process is.

use crate::runtime::ArmLink;
use shm_types::validate::Validate;
use shm_types::{ArmState, Rejection, TorqueCommand};

/// One state in, at most one command out. Allocation-free.
#[derive(Debug, Default)]
pub struct CallbackLink {
    offered: Option<ArmState>,
    sent: Option<TorqueCommand>,
    rejected: u64,
    last_rejection: Option<Rejection>,
}

impl CallbackLink {
    /// Offers the robot's newest state to the next poll; an invalid one is counted instead.
    pub fn offer(&mut self, state: ArmState) {
        match state.validate() {
            Ok(()) => self.offered = Some(state),
            Err(why) => {
                self.rejected += 1;
                self.last_rejection = Some(why);
            }
        }
    }

    /// The command the last poll sent, if any.
    pub fn take_command(&mut self) -> Option<TorqueCommand> {
        self.sent.take()
    }
}

impl ArmLink for CallbackLink {
    type Error = core::convert::Infallible;

    fn latest(&mut self) -> Result<Option<ArmState>, Self::Error> {
        Ok(self.offered.take())
    }

    fn rejected(&self) -> (u64, Option<Rejection>) {
        (self.rejected, self.last_rejection)
    }

    fn skipped(&self) -> u64 {
        // franka-rs keeps only the newest state of those queued; it does not say how many.
        0
    }

    fn send(&mut self, command: TorqueCommand) -> Result<(), Self::Error> {
        self.sent = Some(command);
        Ok(())
    }
}
