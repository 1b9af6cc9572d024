//! Faults of the dialogue with the whole system running as real processes: a user who never
//! answers, perception dying mid-dialogue, garbage on the answer stream, and an operator's stop.
//! The robot must say what happened and end with the arm at home, carry on past the garbage, or
//! leave the arm where the stop brought it.

use igrasp_config::Config;
use igrasp_tests::harness::{
    SHARED_MACHINE_CONTROLLER, Spawned, eventually, temp_file, unique_prefix, workspace_bin,
};
use node::ipc::{Ipc, Publisher, Subscriber};
use shm_types::{
    ControllerMode, ControllerState, DialogueAnswer, DialogueEvent, DialogueEventKind, MotionKind,
    MotionRequest, StopRequest, Text,
};
use std::time::Duration;

/// Where the arm must end, rad.
const HOME_TOLERANCE_RAD: f64 = 0.02;

struct System {
    processes: Vec<(&'static str, Spawned)>,
    ipc: Ipc,
    config: Config,
    events: Subscriber<DialogueEvent>,
    states: Subscriber<ControllerState>,
    motions: Subscriber<MotionRequest>,
    answers: Publisher<DialogueAnswer>,
    stops: Publisher<StopRequest>,
    seen: Vec<DialogueEvent>,
}

impl System {
    /// The demo's six processes on the default scene, the planner started with `planner_args`,
    /// the user with `user_args`.
    fn start(tag: &str, planner_args: &[&str], user_args: &[&str]) -> Self {
        Self::start_on(tag, None, planner_args, user_args)
    }

    /// [`System::start`] on the scene of file `scene` (the default one if None).
    fn start_on(tag: &str, scene: Option<&str>, planner_args: &[&str], user_args: &[&str]) -> Self {
        let prefix = unique_prefix(tag);
        let file = temp_file(
            "dialogue_faults.toml",
            &format!(
                "{SHARED_MACHINE_CONTROLLER}\
                 [planner]\nanswer_timeout_s = 1.5\nperception_timeout_s = 1.0\n"
            ),
        );
        let mut config = Config::load(&file).unwrap();
        config.ipc.prefix = prefix.clone();
        let ipc = Ipc::open("dialogue_faults_test", &config.ipc).unwrap();
        let events = ipc.subscriber().unwrap();
        let states = ipc.subscriber().unwrap();
        let motions = ipc.subscriber().unwrap();
        let answers = ipc.publisher().unwrap();
        let stops = ipc.publisher().unwrap();
        let file = file.display().to_string();
        let mut processes = Vec::new();
        let mut user = vec!["user"];
        user.extend_from_slice(user_args);
        let planner = planner_args.to_vec();
        for (name, binary, args) in [
            ("arm", "sim", vec!["arm", "--lockstep"]),
            ("controller", "controller", vec![]),
            ("camera", "sim", vec!["camera"]),
            ("perception", "perception_proc", vec![]),
            ("planner", "planner_proc", planner),
            ("user", "sim", user),
        ] {
            let mut args = args;
            args.extend(["--config", &file]);
            if let (Some(scene), "arm" | "camera") = (scene, name) {
                args.extend(["--scene", scene]);
            }
            let mut p = Spawned::start(&workspace_bin(binary), &args, &prefix);
            p.wait_ready();
            processes.push((name, p));
        }
        Self {
            processes,
            ipc,
            config,
            events,
            states,
            motions,
            answers,
            stops,
            seen: Vec::new(),
        }
    }

    fn process(&mut self, name: &str) -> &mut Spawned {
        &mut self
            .processes
            .iter_mut()
            .find(|(n, _)| *n == name)
            .expect("a process of the system")
            .1
    }

    /// Waits for the next dialogue event of `kind` (the ones before it are kept in `seen`).
    fn event(&mut self, kind: DialogueEventKind) -> DialogueEvent {
        let (events, seen) = (&mut self.events, &mut self.seen);
        eventually(&self.ipc, &format!("a {kind:?} event"), || {
            while let Some(e) = events.receive().unwrap() {
                seen.push(e);
                if e.kind() == Ok(kind) {
                    return Some(e);
                }
            }
            None
        })
    }

    /// Waits for the planner's request of `kind`.
    fn requested(&mut self, kind: MotionKind) -> MotionRequest {
        let motions = &mut self.motions;
        eventually(&self.ipc, &format!("a {kind:?} request"), || {
            std::iter::from_fn(|| motions.receive().unwrap()).find(|m| m.kind == kind as u8)
        })
    }

    /// Waits until the controller holds the arm at the home pose.
    fn arm_at_home(&mut self) -> ControllerState {
        let home = self.config.robot.home_q_rad;
        let states = &mut self.states;
        eventually(&self.ipc, "the arm at home", || {
            let s = states.receive_latest().unwrap()?;
            let there = s
                .q_rad
                .iter()
                .zip(&home)
                .all(|(q, h)| (q - h).abs() < HOME_TOLERANCE_RAD);
            (there && s.mode() == Ok(ControllerMode::Holding)).then_some(s)
        })
    }

    /// Once the planner's pointing moves the arm, an operator's stop: the dialogue's GaveUp.
    fn stop_while_pointing(&mut self) -> DialogueEvent {
        let point = self.requested(MotionKind::PointAt);
        self.controller("the arm pointing", |s| {
            s.request_id == point.request_id && s.mode() == Ok(ControllerMode::Moving)
        });
        self.stops
            .send(StopRequest {
                request_id: 1 << 40,
                ..Default::default()
            })
            .unwrap();
        self.event(DialogueEventKind::GaveUp)
    }

    /// From half a second after the arm came to rest under a stop, for `robot_ms` of robot
    /// time: it moves less than 1 mrad, stays stopped, and the planner asks for no motion.
    fn stays_stopped(&mut self, robot_ms: u64) {
        let at_rest = self.controller("the arm stopped", |s| {
            s.mode() == Ok(ControllerMode::Stopped)
        });
        let from = self.controller("half a second later", |s| s.arm_seq > at_rest.arm_seq + 500);
        let mut last = from;
        while last.arm_seq < from.arm_seq + robot_ms {
            last = self.controller("robot time going on", |s| s.arm_seq > last.arm_seq);
            let moved = (0..7)
                .map(|i| (last.q_rad[i] - from.q_rad[i]).abs())
                .fold(0.0, f64::max);
            assert!(moved < 1e-3, "the arm moved {moved} rad after the stop");
            assert_eq!(last.mode(), Ok(ControllerMode::Stopped), "{last:?}");
        }
        let sent: Vec<_> = std::iter::from_fn(|| self.motions.receive().unwrap()).collect();
        assert!(
            sent.is_empty(),
            "the planner moved the arm after the stop: {sent:?}"
        );
    }

    /// Waits for the newest controller state that `done` accepts.
    fn controller(
        &mut self,
        what: &str,
        done: impl Fn(&ControllerState) -> bool,
    ) -> ControllerState {
        let states = &mut self.states;
        eventually(&self.ipc, what, || {
            std::iter::from_fn(|| states.receive().unwrap()).find(|s| done(s))
        })
    }

    /// Stops every process still running in reverse start order; each must exit 0.
    fn stop(mut self) -> Vec<(&'static str, String)> {
        let mut logs = Vec::new();
        while let Some((name, mut p)) = self.processes.pop() {
            p.signal(libc::SIGTERM);
            let status = p.wait_exit(Duration::from_secs(20));
            let log = p.log_text();
            assert!(status.success(), "{name} exited with {status}:\n{log}");
            logs.push((name, log));
        }
        logs
    }

    fn texts(&self) -> Vec<String> {
        self.seen
            .iter()
            .map(|e| format!("{:?}: {}", e.kind(), e.text.as_str()))
            .collect()
    }
}

#[test]
fn a_user_who_never_answers_is_asked_again_then_the_robot_gives_up_at_home() {
    let _one = igrasp_tests::harness::one_system_at_a_time();
    // FETCH points first: the arm is away from home when the robot gives up.
    let mut system = System::start("mute", &["--method", "fetch"], &["--mute"]);
    system.requested(MotionKind::PointAt);
    let first = system.event(DialogueEventKind::Asked);
    let again = system.event(DialogueEventKind::Asked);
    assert!(
        again.text.as_str().starts_with("Sorry, I didn't hear you.")
            && again.text.as_str().ends_with(first.text.as_str()),
        "{:?}",
        system.texts()
    );
    let gave_up = system.event(DialogueEventKind::GaveUp);
    assert!(
        gave_up.text.as_str().contains("didn't hear an answer"),
        "{}",
        gave_up.text.as_str()
    );
    system.requested(MotionKind::GoHome);
    system.arm_at_home();
    system.stop();
}

#[test]
fn perception_dying_mid_dialogue_is_said_and_the_arm_goes_home() {
    let _one = igrasp_tests::harness::one_system_at_a_time();
    let mut system = System::start("blind", &["--method", "fetch"], &["--answer-delay-s", "3"]);
    system.requested(MotionKind::PointAt);
    system.event(DialogueEventKind::Asked);
    let perception = system.process("perception");
    perception.signal(libc::SIGKILL);
    perception.wait_exit(Duration::from_secs(10));
    system.processes.retain(|(n, _)| *n != "perception");
    let gave_up = system.event(DialogueEventKind::GaveUp);
    assert!(
        gave_up.text.as_str().contains("perception stopped"),
        "{:?}",
        system.texts()
    );
    system.requested(MotionKind::GoHome);
    system.arm_at_home();
    system.stop();
}

#[test]
fn garbage_on_the_answer_stream_is_rejected_and_the_dialogue_goes_on_to_the_grasp() {
    let _one = igrasp_tests::harness::one_system_at_a_time();
    let mut system = System::start("garbage", &[], &["--answer-delay-s", "0.5"]);
    let asked = system.event(DialogueEventKind::Asked);
    let mut bad_utf8 = DialogueAnswer {
        query_id: asked.query_id,
        question_id: u64::from(asked.questions),
        text: Text::new("green"),
        ..Default::default()
    };
    bad_utf8.text.bytes[1] = 0xff;
    let unknown_kind = DialogueAnswer {
        kind: 99,
        text: Text::new("green"),
        ..bad_utf8
    };
    let bad_length = DialogueAnswer {
        text: Text {
            len: 4000,
            ..Text::new("green")
        },
        ..unknown_kind
    };
    for garbage in [bad_utf8, unknown_kind, bad_length] {
        system.answers.send(garbage).unwrap();
    }
    // Words that mean nothing, for the question asked: asked again, then the user's answer.
    let noise = DialogueAnswer {
        kind: shm_types::AnswerKind::Unparsed as u8,
        text: Text::new("%%% ### !!!"),
        ..bad_utf8
    };
    system.answers.send(noise).unwrap();
    let grasped = system.event(DialogueEventKind::Grasped);
    assert!(grasped.object().is_some());
    assert!(
        system
            .seen
            .iter()
            .any(|e| e.text.as_str().starts_with("Sorry, I didn't understand.")),
        "{:?}",
        system.texts()
    );
    let logs = system.stop();
    let planner = &logs.iter().find(|(n, _)| *n == "planner").unwrap().1;
    assert!(
        planner.contains("3 rejected"),
        "the planner counts the three invalid answers:\n{planner}"
    );
}

#[test]
fn a_stop_while_the_robot_points_ends_the_dialogue_and_the_arm_stays_until_a_resume() {
    let _one = igrasp_tests::harness::one_system_at_a_time();
    // FETCH points first; the user would answer its question at once.
    let mut system = System::start(
        "stopped",
        &["--method", "fetch"],
        &["--answer-delay-s", "0.2"],
    );
    let gave_up = system.stop_while_pointing();
    assert!(
        gave_up
            .text
            .as_str()
            .contains("someone pressed stop. Say resume, or use igrasp arm resume"),
        "{:?}",
        system.texts()
    );
    // The arm stays where it is, and the planner asks for no motion.
    system.stays_stopped(3000);
    // The person says resume: the planner leaves the stop, and starts no dialogue for the word.
    let queries = system.ipc.publisher::<shm_types::Query>().unwrap();
    queries
        .send(shm_types::Query {
            query_id: 99,
            text: Text::new("resume"),
            ..Default::default()
        })
        .unwrap();
    system.requested(MotionKind::Resume);
    let held = system.controller("holding after the resume", |s| {
        s.mode() == Ok(ControllerMode::Holding)
    });
    assert_eq!(held.stopped, 0);
    assert!(
        !std::iter::from_fn(|| system.events.receive().unwrap())
            .any(|e| e.kind() == Ok(DialogueEventKind::Started)),
        "a dialogue started for the word resume"
    );
    system.stop();
}

#[test]
fn a_stop_during_the_farewell_pointing_leaves_the_arm_there_and_sends_it_nowhere() {
    let _one = igrasp_tests::harness::one_system_at_a_time();
    // A bowl wider than the gripper opens: the robot points at it, says so, then would go home.
    let scene = temp_file(
        "farewell_bowl.toml",
        "query = \"give me the bowl\"\ntarget = 0\n\n\
         [table]\nmin_m = [0.25, -0.45]\nmax_m = [0.85, 0.45]\ntop_z_m = 0.0\n\
         rgb = [150, 111, 80]\n\n\
         [[objects]]\nkind = \"bowl\"\nposition_m = [0.55, 0.1]\n",
    );
    let scene = scene.display().to_string();
    let mut system = System::start_on("farewell", Some(&scene), &[], &[]);
    system.event(DialogueEventKind::Declined);
    let gave_up = system.stop_while_pointing();
    assert!(
        gave_up.text.as_str().contains("someone pressed stop"),
        "{:?}",
        system.texts()
    );
    // The arm stays where it is, and the planner sends it nowhere (no home).
    system.stays_stopped(5000);
    system.stop();
}
