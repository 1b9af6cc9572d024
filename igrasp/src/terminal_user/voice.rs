//! The robot's voice through espeak-ng.

use crossbeam_channel::unbounded;
use std::process::{Command, Stdio};

/// Says `text` through espeak-ng and waits until it has been said; false if espeak-ng cannot
/// be started or fails.
pub fn speak(text: &str) -> bool {
    Command::new("espeak-ng")
        .arg(text)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// The robot's voice: a thread of its own says each line in turn, so the dialogue never waits
/// on speech, one question never talks over the last, and every espeak-ng it starts is waited
/// for (no zombies). Lines still queued when the process exits are not said.
pub struct Voice {
    lines: crossbeam_channel::Sender<String>,
}

impl Voice {
    /// Starts the voice's thread.
    pub fn start() -> Self {
        let (lines, said) = unbounded::<String>();
        std::thread::spawn(move || {
            for text in said {
                speak(&text);
            }
        });
        Self { lines }
    }

    /// Queues `text` to be said.
    pub fn say(&self, text: &str) {
        let _ = self.lines.send(text.to_owned());
    }
}

/// Whether espeak-ng is installed.
pub fn espeak_available() -> bool {
    Command::new("espeak-ng")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}
