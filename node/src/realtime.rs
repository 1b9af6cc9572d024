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
        pin_to_cpu(config.cpu as usize).map_err(|source| RealtimeError {
            setting: "cpu",
            what: format!("pin to CPU {}", config.cpu),
            source,
        })?;
        applied.push(format!("pinned to CPU {}", config.cpu));
    }
    if config.realtime_priority > 0 && config.poll_period_us == 0 {
        refuse_throttled_busy_poll(read_rt_runtime_us())?;
    }
    if config.realtime_priority > 0 {
        set_fifo_priority(config.realtime_priority).map_err(|source| RealtimeError {
            setting: "realtime_priority",
            what: format!("SCHED_FIFO priority {}", config.realtime_priority),
            source,
        })?;
        applied.push(format!("SCHED_FIFO {}", config.realtime_priority));
    }
    Ok(applied)
}

/// Pins the calling thread to `cpu`.
pub fn pin_to_cpu(cpu: usize) -> std::io::Result<()> {
    if cpu >= libc::CPU_SETSIZE as usize {
        return Err(std::io::Error::other("no such CPU"));
    }
    // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET stays within it (checked above);
    // sched_setaffinity only reads the set.
    let ok = unsafe {
        let mut set: libc::cpu_set_t = core::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set) == 0
    };
    if ok {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// Puts the calling thread under SCHED_FIFO at `priority` (1..99).
pub fn set_fifo_priority(priority: u32) -> std::io::Result<()> {
    let param = libc::sched_param {
        sched_priority: priority as i32,
    };
    // SAFETY: `param` is a valid sched_param; pid 0 is the calling thread.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// `kernel.sched_rt_runtime_us`, if it can be read.
fn read_rt_runtime_us() -> Option<i64> {
    std::fs::read_to_string("/proc/sys/kernel/sched_rt_runtime_us")
        .ok()
        .and_then(|s| s.trim().parse().ok())
}

/// A SCHED_FIFO thread that busy-polls is stopped by the kernel's real-time throttling for the
/// rest of each period once it has used `sched_rt_runtime_us` of it (by default 50 ms of every
/// second): 50 lost states, a fault. Refused unless throttling is off (-1).
fn refuse_throttled_busy_poll(runtime_us: Option<i64>) -> Result<(), RealtimeError> {
    match runtime_us {
        Some(-1) | None => Ok(()),
        Some(us) => Err(RealtimeError {
            setting: "poll_period_us",
            what: "busy-polling (0) under SCHED_FIFO".into(),
            source: std::io::Error::other(format!(
                "kernel.sched_rt_runtime_us = {us}: the kernel would stop the thread for the rest \
                 of every period once it has run {us} us of it; set it to -1 \
                 (sysctl kernel.sched_rt_runtime_us=-1) or poll_period_us above 0"
            )),
        }),
    }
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
    fn busy_polling_under_sched_fifo_with_throttling_on_is_refused() {
        let e = refuse_throttled_busy_poll(Some(950_000)).unwrap_err();
        assert_eq!(e.setting, "poll_period_us");
        assert!(
            e.to_string().contains("sched_rt_runtime_us = 950000"),
            "{e}"
        );
        assert!(refuse_throttled_busy_poll(Some(-1)).is_ok());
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
