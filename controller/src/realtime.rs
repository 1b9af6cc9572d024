//! Real-time set-up of the control thread: SCHED_FIFO priority, CPU pinning, locked memory.
//! Each is opt-in (config `[controller]`), and a request the OS refuses is an error, not a
//! warning: a controller that believes it is real-time and is not would miss deadlines silently.

use igrasp_config::ControllerConfig;

/// What could not be applied.
#[derive(Debug, thiserror::Error)]
#[error("controller.{setting}: {what}: {source}")]
pub struct RealtimeError {
    /// The configuration key.
    pub setting: &'static str,
    /// What was attempted.
    pub what: String,
    /// The OS error.
    pub source: std::io::Error,
}

fn os_check(ok: bool, setting: &'static str, what: String) -> Result<(), RealtimeError> {
    if ok {
        return Ok(());
    }
    Err(RealtimeError {
        setting,
        what,
        source: std::io::Error::last_os_error(),
    })
}

/// Applies the configured settings to the calling thread (and, for memory, the process).
/// Returns a description of what was applied.
pub fn apply(config: &ControllerConfig) -> Result<Vec<String>, RealtimeError> {
    let mut applied = Vec::new();
    if config.lock_memory {
        // SAFETY: mlockall has no memory-safety preconditions.
        let ok = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0;
        os_check(ok, "lock_memory", "mlockall".into())?;
        applied.push("memory locked".to_owned());
    }
    if config.cpu >= 0 {
        // SAFETY: cpu_set_t is plain data; CPU_SET writes within it for cpu < CPU_SETSIZE (the
        // configuration caps cpu at 1023).
        let ok = unsafe {
            let mut set: libc::cpu_set_t = core::mem::zeroed();
            libc::CPU_SET(config.cpu as usize, &mut set);
            libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set) == 0
        };
        os_check(ok, "cpu", format!("pin to CPU {}", config.cpu))?;
        applied.push(format!("pinned to CPU {}", config.cpu));
    }
    if config.realtime_priority > 0 {
        let param = libc::sched_param {
            sched_priority: config.realtime_priority as i32,
        };
        // SAFETY: `param` is a valid sched_param; pid 0 is the calling thread.
        let ok = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0;
        os_check(
            ok,
            "realtime_priority",
            format!("SCHED_FIFO priority {}", config.realtime_priority),
        )?;
        applied.push(format!("SCHED_FIFO {}", config.realtime_priority));
    }
    Ok(applied)
}

#[cfg(test)]
mod tests {
    use super::*;
    use igrasp_config::Config;

    #[test]
    fn defaults_change_nothing() {
        assert!(
            apply(&Config::defaults().unwrap().controller)
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn pinning_to_a_cpu_that_does_not_exist_is_an_error_naming_the_key() {
        let mut c = Config::defaults().unwrap().controller;
        c.cpu = 1023;
        let e = apply(&c).unwrap_err();
        assert_eq!(e.setting, "cpu");
        assert!(
            e.to_string().starts_with("controller.cpu: pin to CPU 1023"),
            "{e}"
        );
    }
}
