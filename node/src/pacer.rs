//! A periodic clock on absolute deadlines (`clock_nanosleep(TIMER_ABSTIME)` on
//! CLOCK_MONOTONIC), so a 1 kHz loop does not drift with its own work, unlike a relative sleep or
//! an epoch-rounded iceoryx2 wait.

use shm_types::monotonic_now_ns;

/// Wakes every `period_ns`.
#[derive(Debug, Clone)]
pub struct Pacer {
    period_ns: u64,
    next_ns: u64,
    overruns: u64,
}

impl Pacer {
    /// A pacer whose first deadline is one period from now.
    pub fn new(period_ns: u64) -> Self {
        Self {
            period_ns,
            next_ns: monotonic_now_ns() + period_ns,
            overruns: 0,
        }
    }

    /// Sleeps until the next deadline. A deadline already missed by more than a period is
    /// counted as an overrun and the schedule restarts from now (no burst of catch-up cycles).
    pub fn wait(&mut self) {
        let now = monotonic_now_ns();
        if now > self.next_ns + self.period_ns {
            self.overruns += 1;
            self.next_ns = now;
        } else {
            sleep_until_ns(self.next_ns);
        }
        self.next_ns += self.period_ns;
    }

    /// The next deadline, CLOCK_MONOTONIC ns.
    pub fn next_ns(&self) -> u64 {
        self.next_ns
    }

    /// Starts the schedule again: the next deadline is one period from now.
    pub fn restart(&mut self) {
        self.next_ns = monotonic_now_ns() + self.period_ns;
    }
}

/// Sleeps until `deadline_ns` (CLOCK_MONOTONIC); returns at once if it has passed. An early
/// return through EINTR (a signal) just makes the sleep short.
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: `ts` is a valid timespec; a null remainder is allowed with TIMER_ABSTIME.
    unsafe {
        libc::clock_nanosleep(
            libc::CLOCK_MONOTONIC,
            libc::TIMER_ABSTIME,
            &ts,
            core::ptr::null_mut(),
        )
    };
}

/// Asks the kernel to wake this thread's sleeps within `slack_ns` of their deadline (Linux's
/// default timer slack is 50 us, more than a 1 kHz loop can spare). Best effort.
pub fn set_timer_slack_ns(slack_ns: u64) {
    // SAFETY: PR_SET_TIMERSLACK takes a plain integer and touches no memory of ours.
    unsafe {
        libc::prctl(libc::PR_SET_TIMERSLACK, slack_ns as libc::c_ulong, 0, 0, 0);
    }
}

impl Pacer {
    /// Deadlines missed by more than a period so far.
    pub fn overruns(&self) -> u64 {
        self.overruns
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn never_wakes_before_its_deadline() {
        let start = monotonic_now_ns();
        let mut pacer = Pacer::new(200_000);
        for _ in 0..10 {
            pacer.wait();
        }
        assert!(monotonic_now_ns() - start >= 10 * 200_000 - 200_000);
    }
}
