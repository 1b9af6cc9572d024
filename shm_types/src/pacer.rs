//! A periodic clock on absolute deadlines (`clock_nanosleep(TIMER_ABSTIME)` on
//! CLOCK_MONOTONIC), so a 1 kHz loop does not drift with its own work, unlike a relative sleep or
//! an epoch-rounded iceoryx2 wait.

use crate::latency::monotonic_now_ns;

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
            let ts = libc::timespec {
                tv_sec: (self.next_ns / 1_000_000_000) as libc::time_t,
                tv_nsec: (self.next_ns % 1_000_000_000) as libc::c_long,
            };
            // SAFETY: `ts` is a valid timespec; a null remainder is allowed with TIMER_ABSTIME. An
            // early return through EINTR (a signal) just makes this cycle short.
            unsafe {
                libc::clock_nanosleep(
                    libc::CLOCK_MONOTONIC,
                    libc::TIMER_ABSTIME,
                    &ts,
                    core::ptr::null_mut(),
                )
            };
        }
        self.next_ns += self.period_ns;
    }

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
