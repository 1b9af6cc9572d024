//! A person at the terminal is the user: they type what they want, read (and with `--speak`
//! hear, through espeak-ng) the robot's questions, and type their answers in their own words.
//! The planner parses them; nothing here interprets what is typed.

use crossbeam_channel::{Receiver, unbounded};
use node::ipc::{Ipc, IpcError};
use shm_types::{
    DialogueAnswer, DialogueEvent, DialogueEventKind, DialogueQuestion, Query, QuestionKind, Stage,
    Text,
};
use std::io::{BufRead, Write};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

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

/// Lines typed at the terminal, read on their own thread so the dialogue never blocks on them.
fn typed_lines() -> Receiver<String> {
    let (tx, rx) = unbounded();
    std::thread::spawn(move || {
        for line in std::io::stdin().lock().lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

/// Runs the terminal user on `ipc` until `stop` is set or the dialogue ends; `speak_out` says
/// the robot's words aloud too. The person is asked for a request once `ready` is set (every
/// process up): a request typed before the planner listens would be lost. A dialogue that ends
/// on an operator's stop does not end the session: what the person types next ("resume") is a
/// new request, and once the robot resumes it asks for one again.
pub fn run(
    ipc: &Ipc,
    stop: &AtomicBool,
    ready: &AtomicBool,
    speak_out: bool,
) -> Result<(), IpcError> {
    let queries = ipc.publisher::<Query>()?;
    let answers = ipc.publisher::<DialogueAnswer>()?;
    let mut questions = ipc.subscriber::<DialogueQuestion>()?;
    let mut events = ipc.subscriber::<DialogueEvent>()?;
    let lines = typed_lines();
    let voice = speak_out.then(Voice::start);
    let say = |text: &str| {
        let _ = writeln!(std::io::stdout().lock(), "robot: {text}");
        if let Some(v) = &voice {
            v.say(text);
        }
    };
    while !ready.load(Ordering::Relaxed) {
        if stop.load(Ordering::Relaxed) || !ipc.wait(Duration::from_millis(10)) {
            return Ok(());
        }
    }
    say("what would you like?");
    let mut pending: Option<DialogueQuestion> = None;
    let mut asked_for_query = true;
    let mut query_id = 1;
    while !stop.load(Ordering::Relaxed) && ipc.wait(Duration::from_millis(10)) {
        if let Ok(line) = lines.try_recv() {
            let line = line.trim();
            if asked_for_query {
                if line.is_empty() {
                    continue;
                }
                let mut query = Query {
                    query_id,
                    text: Text::new(line),
                    ..Default::default()
                };
                query.trail.stamp(Stage::Captured);
                queries.send(query)?;
                asked_for_query = false;
            } else if let Some(q) = pending.take() {
                let mut answer = DialogueAnswer {
                    query_id: q.query_id,
                    question_id: q.question_id,
                    trail: q.trail,
                    text: Text::new(line),
                    ..Default::default()
                };
                answer.trail.stamp(Stage::Asked);
                answers.send(answer)?;
            } else if !line.is_empty() {
                // Typed while the robot looks or moves: said so, not kept for a later question.
                let _ = writeln!(
                    std::io::stdout().lock(),
                    "(the robot is not asking anything just now; answer its next question)"
                );
            }
        }
        while let Some(q) = questions.receive()? {
            say(q.text.as_str());
            if q.kind() != Ok(QuestionKind::Inform) {
                pending = Some(q);
            } else if q.text.as_str() == planner_proc::dialogue_speech::RESUMING {
                query_id += 1;
                asked_for_query = true;
                say("what would you like?");
            }
        }
        while let Some(e) = events.receive()? {
            let stopped = e
                .text
                .as_str()
                .contains(planner_proc::dialogue_speech::SAY_RESUME);
            if e.kind() == Ok(DialogueEventKind::GaveUp) && stopped {
                // The arm waits for a resume: the next line typed is a request of its own.
                query_id += 1;
                asked_for_query = true;
                pending = None;
                let _ = writeln!(
                    std::io::stdout().lock(),
                    "(the arm is stopped: type resume to go on, or press Ctrl-C to end)"
                );
            } else if e.kind().is_ok_and(|k| k.ends()) {
                let _ = writeln!(
                    std::io::stdout().lock(),
                    "(the dialogue is over: {:?})",
                    e.kind()
                );
                return Ok(());
            }
        }
    }
    Ok(())
}
