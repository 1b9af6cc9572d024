//! What a libfranka user expects checked before a Panda is driven: a PREEMPT_RT kernel, a
//! SCHED_FIFO control thread and locked memory. A missing one is named with what to change;
//! `[controller.fci] strict_realtime` turns the warning into a refusal to start.

use igrasp_config::ControllerConfig;

/// What the control thread has of a real-time deployment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RealtimeAudit {
    /// The kernel is PREEMPT_RT.
    pub preempt_rt: bool,
    /// The control thread runs under SCHED_FIFO.
    pub fifo: bool,
    /// The process's memory is locked.
    pub memory_locked: bool,
}

impl RealtimeAudit {
    /// This machine's kernel with `config`'s settings (which [`crate::realtime::apply`] has
    /// applied or refused with an error).
    pub fn of(config: &ControllerConfig) -> Self {
        Self {
            preempt_rt: kernel_is_preempt_rt(),
            fifo: config.realtime_priority > 0,
            memory_locked: config.lock_memory,
        }
    }

    /// What is missing, each with what to change.
    pub fn shortfalls(&self) -> Vec<&'static str> {
        let mut missing = Vec::new();
        if !self.preempt_rt {
            missing.push(
                "the kernel is not PREEMPT_RT (/sys/kernel/realtime is not 1): boot a real-time \
                 kernel, or the robot will drop commands under load",
            );
        }
        if !self.fifo {
            missing.push(
                "the control thread is not SCHED_FIFO: set [controller] realtime_priority (e.g. \
                 80) and give the user an rtprio limit (/etc/security/limits.conf)",
            );
        }
        if !self.memory_locked {
            missing.push(
                "memory is not locked: set [controller] lock_memory = true and a memlock limit",
            );
        }
        missing
    }
}

/// Whether the running kernel is PREEMPT_RT.
pub fn kernel_is_preempt_rt() -> bool {
    let flag = std::fs::read_to_string("/sys/kernel/realtime").is_ok_and(|s| s.trim() == "1");
    let version =
        std::fs::read_to_string("/proc/sys/kernel/version").is_ok_and(|v| v.contains("PREEMPT_RT"));
    flag || version
}

/// Puts the calling thread back on the ordinary scheduler (franka-rs raises the thread that
/// connects to SCHED_FIFO 99 even when asked to ignore real-time; the configured priority, or
/// none, is the controller's decision).
pub fn set_ordinary_scheduler() -> std::io::Result<()> {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: `param` is a valid sched_param; pid 0 is the calling thread.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_OTHER, &param) } == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_shortfall_says_what_to_change() {
        let none = RealtimeAudit {
            preempt_rt: false,
            fifo: false,
            memory_locked: false,
        };
        let s = none.shortfalls();
        assert_eq!(s.len(), 3);
        assert!(s[0].contains("PREEMPT_RT") && s[1].contains("realtime_priority"));
        assert!(s[2].contains("lock_memory"));
        let all = RealtimeAudit {
            preempt_rt: true,
            fifo: true,
            memory_locked: true,
        };
        assert!(all.shortfalls().is_empty());
    }
}
