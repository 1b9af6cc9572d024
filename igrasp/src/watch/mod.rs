//! Watches a running system from outside, as a person beside the robot would: what the user
//! asked for (the world's truth), what the robot saw (a camera frame and the first grounding),
//! what it asked and believed after every answer (the dialogue's events), how the arm moved
//! (the controller's joint angles), and where the objects ended up. From that: the verdict of
//! the run, the evaluation's outcome, and the pictures ([`pictures`]).

pub mod pictures;
#[cfg(feature = "rerun")]
pub mod recording;
pub mod seen;

pub use seen::{JointSample, Seen, describe};

use node::ipc::{FrameSubscriber, Ipc, IpcError, Subscriber};
use shm_types::{
    ControllerState, DialogueEvent, DialogueEventKind, GroundingResult, MotionRequest, ObjectPoses,
    Query, SceneTruth,
};
use std::time::{Duration, Instant};

/// After the dialogue's end, how long the world's poses are still read.
const SETTLE_AFTER_END: Duration = Duration::from_millis(200);

/// The subscriptions of a watch.
pub struct RunWatch {
    events: Subscriber<DialogueEvent>,
    poses: Subscriber<ObjectPoses>,
    truths: Subscriber<SceneTruth>,
    groundings: Subscriber<GroundingResult>,
    states: Subscriber<ControllerState>,
    motions: Subscriber<MotionRequest>,
    queries: Subscriber<Query>,
    frames: FrameSubscriber,
    /// What has been seen so far.
    pub seen: Seen,
    ended: Option<Instant>,
}

impl RunWatch {
    /// Subscribes on `ipc` (frames of `frame_payload_len` bytes).
    pub fn open(ipc: &Ipc, frame_payload_len: usize) -> Result<Self, IpcError> {
        Ok(Self {
            events: ipc.subscriber()?,
            poses: ipc.subscriber()?,
            truths: ipc.subscriber()?,
            groundings: ipc.subscriber()?,
            states: ipc.subscriber()?,
            motions: ipc.subscriber()?,
            queries: ipc.subscriber()?,
            frames: ipc.frame_subscriber(frame_payload_len)?,
            seen: Seen::default(),
            ended: None,
        })
    }

    /// Reads what arrived; true once the dialogue has ended and the world had a moment to show
    /// where things are.
    pub fn poll(&mut self) -> Result<bool, IpcError> {
        let s = &mut self.seen;
        let started = s
            .events
            .iter()
            .any(|e| e.kind() == Ok(DialogueEventKind::Started));
        while let Some(frame) = self.frames.receive()? {
            if !started {
                // One buffer, refilled at the frame rate until the dialogue starts.
                let (header, payload) = s.frame.get_or_insert_with(Default::default);
                *header = *frame.header();
                payload.clear();
                payload.extend_from_slice(frame.payload());
            }
        }
        if let Some(t) = self.truths.receive_latest()?
            && s.truth.is_none()
        {
            s.truth = Some(t);
        }
        while let Some(g) = self.groundings.receive()? {
            if s.grounding.is_none() && g.n_objects > 0 && g.query_id != 0 {
                s.grounding = Some(Box::new(g));
            }
        }
        while let Some(c) = self.states.receive()? {
            s.joints.push(JointSample {
                arm_seq: c.arm_seq,
                stamp_ns: c.stamp_ns,
                q_rad: c.q_rad,
            });
        }
        while let Some(m) = self.motions.receive()? {
            s.motions.push(m);
        }
        while let Some(q) = self.queries.receive()? {
            if s.asked.is_none() && q.revision == 0 && !q.text.as_str().is_empty() {
                s.asked = Some(q.text.as_str().to_owned());
            }
        }
        if let Some(p) = self.poses.receive_latest()? {
            s.poses = Some(p);
        }
        while let Some(e) = self.events.receive()? {
            if e.kind().is_ok_and(DialogueEventKind::ends) && self.ended.is_none() {
                self.ended = Some(Instant::now());
            }
            s.events.push(e);
        }
        Ok(self.ended.is_some_and(|t| t.elapsed() > SETTLE_AFTER_END))
    }

    /// Polls until the dialogue ends, `timeout` passes, or `keep_going` says stop; `also` runs
    /// every turn (another collector on the same services).
    pub fn follow(
        &mut self,
        ipc: &Ipc,
        timeout: Duration,
        keep_going: impl Fn() -> bool,
        mut also: impl FnMut() -> Result<(), IpcError>,
    ) -> Result<(), IpcError> {
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline && keep_going() && ipc.wait(Duration::from_millis(1)) {
            also()?;
            if self.poll()? {
                break;
            }
        }
        Ok(())
    }
}

/// Why a demo run could not be watched to its end.
#[derive(Debug, thiserror::Error)]
pub enum WatchError {
    /// A service of the run could not be read.
    #[error("reading the run: {0}")]
    Ipc(#[from] IpcError),
    /// The pictures could not be written.
    #[error(transparent)]
    Pictures(#[from] pictures::PictureError),
}

/// Watches a demo run on `ipc` until its dialogue ends or `stop` is set, then writes its
/// pictures into `pictures` and returns the verdict line; `person`: a person asks, not the
/// simulated user.
pub fn watch_demo(
    ipc: &Ipc,
    config: &igrasp_config::Config,
    stop: &std::sync::atomic::AtomicBool,
    pictures: &std::path::Path,
    person: bool,
) -> Result<String, WatchError> {
    let payload_len = sim::frame_header(&config.camera).payload_len();
    let mut watch = RunWatch::open(ipc, payload_len)?;
    watch.seen.person = person;
    watch.follow(
        ipc,
        Duration::from_secs(365 * 86_400),
        || !stop.load(std::sync::atomic::Ordering::Relaxed),
        || Ok(()),
    )?;
    pictures::write(pictures, &watch.seen, config)?;
    Ok(watch.seen.verdict())
}
