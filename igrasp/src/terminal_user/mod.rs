//! A person at the terminal is the user: they type what they want, read (and with `--speak`
//! hear, through espeak-ng) the robot's questions, and type their answers in their own words.
//! The planner parses them; nothing here interprets what is typed. The screen shows only the
//! dialogue and one status line ([`Screen`]); the processes' logs go to files. In simulation,
//! where the person cannot see the arm, a pointing question says what the arm points at.

mod screen;
mod voice;

pub use screen::{Screen, pointed_description};
pub use voice::{Voice, espeak_available, speak};

use crossbeam_channel::{Receiver, unbounded};
use igrasp_config::Config;
use node::ipc::{Ipc, IpcError};
use shm_types::{
    ControllerState, DialogueAnswer, DialogueEvent, DialogueEventKind, DialogueQuestion,
    MotionKind, MotionRequest, PinholeCamera, Query, QuestionKind, SceneTruth, Stage, Text,
};
use std::io::BufRead;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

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

/// Runs the terminal user on `ipc` (with `config`'s camera) until `stop` is set or the dialogue
/// ends; `speak_out` says the robot's words aloud too. The person is asked for a request once `ready` is set (every
/// process up): a request typed before the planner listens would be lost. A dialogue that ends
/// on an operator's stop does not end the session: what the person types next ("resume") is a
/// new request, and once the robot resumes it asks for one again.
pub fn run(
    ipc: &Ipc,
    config: &Config,
    stop: &AtomicBool,
    ready: &AtomicBool,
    speak_out: bool,
) -> Result<(), IpcError> {
    let queries = ipc.publisher::<Query>()?;
    let answers = ipc.publisher::<DialogueAnswer>()?;
    let mut questions = ipc.subscriber::<DialogueQuestion>()?;
    let mut events = ipc.subscriber::<DialogueEvent>()?;
    let mut states = ipc.subscriber::<ControllerState>()?;
    let mut motions = ipc.subscriber::<MotionRequest>()?;
    let mut truths = ipc.subscriber::<SceneTruth>()?;
    let camera = PinholeCamera::of(&sim::frame_header(&config.camera));
    let image_px = (config.camera.width_px, config.camera.height_px);
    let (mut truth, mut pointed_at) = (None::<SceneTruth>, None::<[f64; 3]>);
    let screen = std::cell::RefCell::new(Screen::new());
    let lines = typed_lines();
    let voice = speak_out.then(Voice::start);
    let say = |text: &str| {
        screen.borrow_mut().line(&format!("robot: {text}"));
        if let Some(v) = &voice {
            v.say(text);
        }
    };
    let note = |text: &str| screen.borrow_mut().line(text);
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
                note("(the robot is not asking anything just now; answer its next question)");
            }
        }
        if let Some(t) = truths.receive_latest()? {
            truth = Some(t);
        }
        while let Some(m) = motions.receive()? {
            if m.kind == MotionKind::PointAt as u8 {
                pointed_at = Some(m.target_in_base.translation_m);
            }
        }
        if let Some(s) = states.receive_latest()? {
            screen.borrow_mut().arm(&s);
        }
        while let Some(q) = questions.receive()? {
            let pointed = (q.kind() == Ok(QuestionKind::AskPoint))
                .then(|| pointed_description(truth.as_ref()?, pointed_at?, &camera, image_px))
                .flatten();
            match pointed {
                Some(what) => say(&format!("{} (the arm points at {what})", q.text.as_str())),
                None => say(q.text.as_str()),
            }
            if q.kind() != Ok(QuestionKind::Inform) {
                screen.borrow_mut().asked();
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
                note("(the arm is stopped: type resume to go on, or press Ctrl-C to end)");
            } else if e.kind().is_ok_and(|k| k.ends()) {
                note(&format!("(the dialogue is over: {:?})", e.kind()));
                screen.borrow_mut().close();
                return Ok(());
            }
        }
    }
    screen.borrow_mut().close();
    Ok(())
}
