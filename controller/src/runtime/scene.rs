//! What the controller knows of the world around the arm when it plans: the objects of the
//! latest grounding, how old they are, and the object in the hand. A scene older than the
//! configured `max_scene_age_s` plans nothing (`stale_scene`: a person may have stepped in
//! since); before any grounding has come (no perception runs: an operator's `igrasp arm`, the
//! hardware-in-the-loop driver's first request) only the table and the arm are known; after a
//! grounding refused (placed with another camera pose) nothing is planned until a good one
//! comes. An object is held from the end of the grasp that closed on it (its box, from
//! perception's extent, where it was in the hand then) until the hand is seen open and empty;
//! a grasp that ended otherwise after its fingers began to close (cut short, or not reached)
//! holds it once the hand reports an object grasped.

use crate::collision::{HeldObject, Obstacle};
use crate::planning::PlanWorld;
use crate::state_machine::{Outcome, Snapshot};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use robot_model::PANDA;
use shm_types::{GroundingResult, MotionKind, MotionRequest, Pose, Stage};

/// The hand counts as having let go once it reports nothing held with its fingers this much
/// wider than the object they closed on, m.
pub const RELEASE_WIDTH_M: f64 = 0.005;

/// Grasps whose objects are remembered until they end (more are never under way at once).
const GRASPS_REMEMBERED: usize = 4;

/// A grasp planned and not ended.
#[derive(Debug, Clone, Copy)]
struct PlannedGrasp {
    request_id: u64,
    /// The object it closes on, in the hand.
    object: HeldObject,
    /// The object's width across the fingers, m.
    width_m: f64,
    /// Whether its fingers began to close.
    closing: bool,
}

/// The scene a plan is made in.
#[derive(Debug, Clone)]
pub struct Scene {
    obstacles: Vec<Obstacle>,
    /// When the objects were seen, CLOCK_MONOTONIC ns (None: no grounding yet).
    seen_ns: Option<u64>,
    max_age_ns: u64,
    /// Grasps planned and not ended.
    grasps: heapless::Vec<PlannedGrasp, GRASPS_REMEMBERED>,
    /// The object in the hand and the width it was grasped at, m.
    held: Option<(HeldObject, f64)>,
    /// A grasp that ended after its fingers began to close, without holding for sure: its
    /// object and width, m, held if the hand reports an object grasped before it is seen open.
    unsure: Option<(HeldObject, f64)>,
    /// Why the latest grounding was refused, until a good one comes.
    refused: Option<String>,
}

impl Default for Scene {
    /// The default configuration's 2 s.
    fn default() -> Self {
        Self::new(2.0)
    }
}

/// Why no motion is planned in the scene known now.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StaleScene {
    /// The latest grounding was refused, for this reason.
    #[error("the latest grounding was refused ({0}): waiting for one this host can place")]
    Refused(String),
    /// The objects known are older than allowed.
    #[error(
        "the objects known are {age_s:.1} s old ([controller] max_scene_age_s = {max_age_s} s): \
         waiting for a fresh grounding"
    )]
    TooOld {
        /// Their age, s.
        age_s: f64,
        /// `[controller] max_scene_age_s`, s.
        max_age_s: f64,
    },
}

impl Scene {
    /// No objects yet; plans refused once the objects are older than `max_age_s`.
    pub fn new(max_age_s: f64) -> Self {
        Self {
            obstacles: Vec::new(),
            seen_ns: None,
            max_age_ns: (max_age_s * 1e9) as u64,
            grasps: heapless::Vec::new(),
            held: None,
            unsure: None,
            refused: None,
        }
    }

    /// A grounding's objects, seen at `seen_ns` (CLOCK_MONOTONIC ns).
    pub fn see(&mut self, obstacles: Vec<Obstacle>, seen_ns: u64) {
        self.obstacles = obstacles;
        self.seen_ns = Some(seen_ns);
        self.refused = None;
    }

    /// The latest grounding was refused, `why`: plans fail, naming it, until one is seen.
    pub fn refuse(&mut self, why: String) {
        self.refused = Some(why);
    }

    /// The object in the hand, if any.
    pub fn held(&self) -> Option<&HeldObject> {
        self.held.as_ref().map(|(h, _)| h)
    }

    /// The world to plan `request` in at `now_ns` (CLOCK_MONOTONIC ns), or why not (the objects are too old, or
    /// the latest grounding was refused). A grasp's object is remembered, to be held if the
    /// grasp closes on it.
    pub fn world_for(
        &mut self,
        request: &MotionRequest,
        now_ns: u64,
    ) -> Result<PlanWorld, StaleScene> {
        if let Some(why) = &self.refused {
            return Err(StaleScene::Refused(why.clone()));
        }
        if let Some(seen) = self.seen_ns {
            let age_ns = now_ns.saturating_sub(seen);
            if age_ns > self.max_age_ns {
                return Err(StaleScene::TooOld {
                    age_s: age_ns as f64 * 1e-9,
                    max_age_s: self.max_age_ns as f64 * 1e-9,
                });
            }
        }
        if request.kind() == Ok(MotionKind::Grasp)
            && let Some(object) = self.obstacles.iter().find(|o| o.id == request.object_id)
        {
            // A new grasp opens the hand first: what an earlier one may have held is let go.
            self.unsure = None;
            if self.grasps.is_full() {
                self.grasps.remove(0);
            }
            let _ = self.grasps.push(PlannedGrasp {
                request_id: request.request_id,
                object: HeldObject::grasped(object, &isometry(&request.target_in_base)),
                width_m: request.gripper_width_m,
                closing: false,
            });
        }
        Ok(PlanWorld {
            obstacles: self.obstacles.clone(),
            held: self.held().copied(),
        })
    }

    /// The fingers of grasp `request_id` begin to close.
    pub fn closing(&mut self, request_id: u64) {
        if let Some(g) = self.grasps.iter_mut().find(|g| g.request_id == request_id) {
            g.closing = true;
        }
    }

    /// A motion ended with `outcome`, the hand reporting an object grasped or not
    /// (`hand_grasped`): a grasp whose fingers closed on its object (done, or holding where the
    /// weighing or the load stopped it) holds it from now on; one that missed holds nothing.
    pub fn finished(&mut self, request_id: u64, outcome: &Outcome, hand_grasped: bool) {
        let Some(g) = self.take(request_id) else {
            return;
        };
        match outcome {
            Outcome::Done | Outcome::LoadUnclear { .. } | Outcome::LoadNotTaken { .. } => {
                self.held = Some((g.object, g.width_m));
            }
            Outcome::GraspMissed { .. } => {}
            _ => self.ended_unsure(g, hand_grasped),
        }
    }

    /// A motion was cut short (preempted, stopped, faulted), the hand reporting an object
    /// grasped or not (`hand_grasped`): a grasp whose fingers began to close holds its object
    /// if the hand reports one grasped, now or before it is seen open.
    pub fn cut_short(&mut self, request_id: u64, hand_grasped: bool) {
        if let Some(g) = self.take(request_id) {
            self.ended_unsure(g, hand_grasped);
        }
    }

    fn take(&mut self, request_id: u64) -> Option<PlannedGrasp> {
        let k = self
            .grasps
            .iter()
            .position(|g| g.request_id == request_id)?;
        Some(self.grasps.remove(k))
    }

    fn ended_unsure(&mut self, g: PlannedGrasp, hand_grasped: bool) {
        if !g.closing {
            return;
        }
        if hand_grasped {
            self.held = Some((g.object, g.width_m));
        } else {
            self.unsure = Some((g.object, g.width_m));
        }
    }

    /// What the control thread shows: a hand open wider than the object and holding nothing
    /// has let go of it; after a grasp that ended unsure, a hand that reports an object
    /// grasped holds it.
    pub fn watch_hand(&mut self, snapshot: &Snapshot) {
        // Wider than the object by RELEASE_WIDTH_M, or as wide as the hand opens.
        let open = |width: f64| {
            let let_go =
                (width + RELEASE_WIDTH_M).min(PANDA.hand.max_width_m - 0.5 * RELEASE_WIDTH_M);
            !snapshot.grasped && snapshot.gripper_width_m > let_go
        };
        if self.held.is_some_and(|(_, width)| open(width)) {
            self.held = None;
        }
        if let Some((object, width)) = self.unsure {
            if snapshot.grasped {
                self.held = Some((object, width));
                self.unsure = None;
            } else if open(width) {
                self.unsure = None;
            }
        }
    }
}

/// The objects of `g` and when they were seen (when the camera captured them, if on this
/// host's clock, else `now_ns`), or why `g` is refused: its objects were placed with another
/// camera pose than `camera_in_base`, this host's configured one.
pub fn objects_of(
    g: &GroundingResult,
    camera_in_base: &Pose,
    now_ns: u64,
) -> Result<(Vec<Obstacle>, u64), String> {
    if let Some(why) = Pose::extrinsics_mismatch(&g.camera_in_base, camera_in_base) {
        return Err(format!("grounding of frame {}: {why}", g.frame_seq));
    }
    const SAME_HOST_NS: u64 = 60_000_000_000;
    let captured = g
        .trail
        .at(Stage::Captured)
        .filter(|&c| c <= now_ns && now_ns - c < SAME_HOST_NS);
    let obstacles = g
        .objects()
        .iter()
        .map(|o| Obstacle {
            id: o.id,
            centre_in_base_m: o.centroid_in_base_m,
            extent_m: o.extent_m,
            yaw_rad: o.yaw_rad,
        })
        .collect();
    Ok((obstacles, captured.unwrap_or(now_ns)))
}

/// A wire pose as an isometry.
fn isometry(p: &Pose) -> Isometry3<f64> {
    let [x, y, z, w] = p.rotation_xyzw;
    Isometry3::from_parts(
        Translation3::from(Vector3::from(p.translation_m)),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    /// A coke can standing on the table, base frame (id 7).
    pub(crate) const CAN: Obstacle = Obstacle {
        id: 7,
        centre_in_base_m: [0.5, 0.0, 0.06],
        extent_m: [0.066, 0.066, 0.12],
        yaw_rad: 0.0,
    };

    fn can() -> Obstacle {
        CAN
    }

    fn grasp(request_id: u64) -> MotionRequest {
        MotionRequest {
            request_id,
            object_id: 7,
            kind: MotionKind::Grasp as u8,
            target_in_base: Pose {
                translation_m: [0.5, 0.0, 0.106],
                rotation_xyzw: [1.0, 0.0, 0.0, 0.0],
            },
            gripper_width_m: 0.066,
            ..Default::default()
        }
    }

    fn home() -> MotionRequest {
        MotionRequest {
            kind: MotionKind::GoHome as u8,
            ..Default::default()
        }
    }

    /// A scene that saw the can and planned grasp `request_id` of it.
    fn grasping(request_id: u64) -> Scene {
        let mut scene = Scene::new(2.0);
        scene.see(vec![can()], 0);
        scene.world_for(&grasp(request_id), 0).unwrap();
        scene
    }

    /// What the hand shows: an object grasped or not, the fingers `width_m` apart.
    fn hand(grasped: bool, width_m: f64) -> Snapshot {
        let mut s = Snapshot::unheard();
        (s.grasped, s.gripper_width_m) = (grasped, width_m);
        s
    }

    #[test]
    fn a_grounding_placed_with_another_camera_pose_is_refused_by_name() {
        let camera = Pose {
            translation_m: [1.0, 0.0, 0.8],
            rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
        };
        let mut g = GroundingResult {
            camera_in_base: camera,
            n_objects: 1,
            ..Default::default()
        };
        g.objects[0].id = 7;
        let (objects, seen) = objects_of(&g, &camera, 5 * S).unwrap();
        assert_eq!((objects.len(), objects[0].id, seen), (1, 7, 5 * S));
        g.trail.stamps_ns[Stage::Captured as usize] = 4 * S;
        assert_eq!(
            objects_of(&g, &camera, 5 * S).unwrap().1,
            4 * S,
            "seen when captured"
        );
        g.camera_in_base.translation_m[2] += 0.005;
        let why = objects_of(&g, &camera, 5 * S).unwrap_err();
        assert!(
            why.contains("5.0 mm") && why.contains("camera_in_base"),
            "{why}"
        );
    }

    #[test]
    fn objects_older_than_the_limit_plan_nothing_and_none_yet_plan_without_them() {
        let mut scene = Scene::new(2.0);
        let home = home();
        assert_eq!(scene.world_for(&home, 100 * S).unwrap().obstacles, []);
        scene.see(vec![can()], 100 * S);
        assert_eq!(scene.world_for(&home, 102 * S).unwrap().obstacles, [can()]);
        let why = scene.world_for(&home, 102 * S + 1).unwrap_err().to_string();
        assert!(why.contains("max_scene_age_s = 2 s"), "{why}");
    }

    #[test]
    fn a_grasp_that_closed_holds_its_object_until_the_hand_is_seen_open() {
        let mut scene = grasping(3);
        scene.closing(3);
        scene.finished(3, &Outcome::Done, true);
        let held = *scene.held().unwrap();
        assert_eq!(held.id, 7);
        // The can's centre 4.6 cm below the TCP, which points down: +z of the TCP frame.
        let centre = held.in_tcp.translation.vector;
        assert!(
            (centre - Vector3::new(0.0, 0.0, 0.046)).norm() < 1e-9,
            "{centre}"
        );
        scene.watch_hand(&hand(true, 0.066));
        assert!(scene.held().is_some(), "still holding");
        scene.watch_hand(&hand(false, 0.08));
        assert!(scene.held().is_none(), "let go");
        // A grasp that missed holds nothing.
        scene.world_for(&grasp(4), 0).unwrap();
        let missed = Outcome::GraspMissed {
            width_m: 0.0,
            expected_m: 0.066,
            grasped: false,
        };
        scene.closing(4);
        scene.finished(4, &missed, true);
        assert!(scene.held().is_none());
    }

    #[test]
    fn a_grasp_cut_short_holds_its_object_once_the_hand_reports_it_grasped() {
        let mut scene = grasping(3);
        scene.closing(3);
        scene.cut_short(3, false);
        scene.watch_hand(&hand(false, 0.07));
        assert!(scene.held().is_none(), "still closing");
        scene.watch_hand(&hand(true, 0.066));
        assert_eq!(
            scene.held().map(|h| h.id),
            Some(7),
            "closed on it after the stop"
        );
        // Reported grasped when it was cut short: held for the very next plan.
        let mut scene = grasping(5);
        scene.closing(5);
        scene.cut_short(5, true);
        assert_eq!(scene.held().map(|h| h.id), Some(7));
        // One cut short with the hand opening holds nothing, even if a later grasp closes.
        let mut scene = grasping(4);
        scene.closing(4);
        scene.cut_short(4, false);
        scene.watch_hand(&hand(false, 0.08));
        scene.watch_hand(&hand(true, 0.08));
        assert!(scene.held().is_none());
        // One cut short before its fingers began to close holds nothing, whatever the hand
        // (perhaps still holding something else) reports.
        let mut scene = grasping(6);
        scene.cut_short(6, true);
        scene.watch_hand(&hand(true, 0.05));
        assert!(scene.held().is_none());
    }

    #[test]
    fn a_hand_open_as_wide_as_it_goes_has_let_go_of_an_object_nearly_as_wide() {
        let mut scene = Scene::new(2.0);
        let mut wide = can();
        wide.extent_m[0] = 0.078;
        scene.see(vec![wide], 0);
        let mut request = grasp(3);
        request.gripper_width_m = 0.078;
        scene.world_for(&request, 0).unwrap();
        scene.closing(3);
        scene.finished(3, &Outcome::Done, true);
        scene.watch_hand(&hand(false, 0.0795));
        assert!(scene.held().is_none());
    }

    #[test]
    fn after_a_refused_grounding_nothing_is_planned_until_a_good_one() {
        let mut scene = Scene::new(2.0);
        let home = home();
        scene.see(vec![can()], 0);
        scene.refuse("grounding of frame 8: its camera_in_base is 5.0 mm off".into());
        let why = scene.world_for(&home, 0).unwrap_err().to_string();
        assert!(why.contains("refused") && why.contains("frame 8"), "{why}");
        scene.see(vec![can()], S);
        assert_eq!(scene.world_for(&home, S).unwrap().obstacles, [can()]);
    }
}
