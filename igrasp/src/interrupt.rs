//! SIGINT and SIGTERM for the launcher's long runs (`eval`, `profile`, `hil`): each sets a
//! flag the run checks between its steps (and its watch loops every few milliseconds), so the
//! trial under way is ended, what completed is reported, and the process exits 130 or 143, as a
//! shell expects of a command stopped by that signal. The runs' own iceoryx2 nodes leave the
//! signals to this (`Ipc::open_unsignalled`): iceoryx2's handler would take them otherwise.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The signals a long run has received.
#[derive(Debug, Clone)]
pub struct Interrupt {
    sigint: Arc<AtomicBool>,
    sigterm: Arc<AtomicBool>,
    any: Arc<AtomicBool>,
}

impl Interrupt {
    /// Handles SIGINT and SIGTERM from now on.
    pub fn register() -> std::io::Result<Self> {
        let this = Self::unregistered();
        for (signal, flag) in [
            (signal_hook::consts::SIGINT, &this.sigint),
            (signal_hook::consts::SIGTERM, &this.sigterm),
        ] {
            signal_hook::flag::register(signal, Arc::clone(flag))?;
            signal_hook::flag::register(signal, Arc::clone(&this.any))?;
        }
        Ok(this)
    }

    /// Flags no signal sets (a run that cannot be interrupted; tests set [`Interrupt::raise`]).
    pub fn unregistered() -> Self {
        Self {
            sigint: Arc::default(),
            sigterm: Arc::default(),
            any: Arc::default(),
        }
    }

    /// Acts as if `signal` (SIGINT or SIGTERM) had come.
    pub fn raise(&self, signal: i32) {
        if signal == signal_hook::consts::SIGTERM {
            self.sigterm.store(true, Ordering::Relaxed);
        } else {
            self.sigint.store(true, Ordering::Relaxed);
        }
        self.any.store(true, Ordering::Relaxed);
    }

    /// Whether a signal has come: the run is to stop.
    pub fn requested(&self) -> bool {
        self.any.load(Ordering::Relaxed)
    }

    /// The flag a signal sets, for loops that take an `AtomicBool`.
    pub fn flag(&self) -> &AtomicBool {
        &self.any
    }

    /// The signal's name, if one came ("SIGTERM" when both did).
    pub fn name(&self) -> Option<&'static str> {
        if self.sigterm.load(Ordering::Relaxed) {
            Some("SIGTERM")
        } else if self.sigint.load(Ordering::Relaxed) {
            Some("SIGINT")
        } else {
            None
        }
    }

    /// The exit code of a run it stopped: 128 + the signal's number (130, 143).
    pub fn exit_code(&self) -> Option<u8> {
        self.name().map(|n| if n == "SIGTERM" { 143 } else { 130 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_signal_names_itself_and_its_exit_code() {
        let i = Interrupt::unregistered();
        assert!(!i.requested());
        assert_eq!((i.name(), i.exit_code()), (None, None));
        i.raise(signal_hook::consts::SIGINT);
        assert!(i.requested() && i.flag().load(Ordering::Relaxed));
        assert_eq!((i.name(), i.exit_code()), (Some("SIGINT"), Some(130)));
        i.raise(signal_hook::consts::SIGTERM);
        assert_eq!((i.name(), i.exit_code()), (Some("SIGTERM"), Some(143)));
    }
}
