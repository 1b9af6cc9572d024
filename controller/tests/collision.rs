//! Planned motions that would run the arm into itself or the table are refused before they
//! run, naming the links; the URDF's shapes are the ones checked.

use controller::collision::{CollisionChecker, Contact};
use controller::planning::MotionPlanner;
use igrasp_config::Config;
use rand::{RngExt, SeedableRng};
use robot_model::{DOF, PANDA};
use shm_types::{FailureReason, MotionKind, MotionRequest};

/// A configuration within the joint limits where two links of the arm overlap, the first of a
/// fixed pseudo-random sequence (the same on every run).
fn self_colliding(checker: &CollisionChecker) -> ([f64; DOF], Contact) {
    let chain = PANDA.chain().unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for _ in 0..20_000 {
        let q: [f64; DOF] = core::array::from_fn(|i| {
            let j = &chain.joints[i];
            rng.random_range(j.lower..j.upper)
        });
        if let Err(c @ Contact::SelfCollision { .. }) = checker.check(&q, &[]) {
            return (q, c);
        }
    }
    panic!("no self-colliding configuration in 20 000 samples");
}

#[test]
fn a_motion_out_of_a_self_collision_is_refused_naming_the_links() {
    let config = Config::defaults().unwrap();
    let checker =
        CollisionChecker::new(&PANDA.chain().unwrap(), PANDA.urdf, &config.workspace).unwrap();
    let (q, contact) = self_colliding(&checker);
    let Contact::SelfCollision { a, b } = &contact else {
        unreachable!()
    };
    assert_ne!(a, b);
    let planner = MotionPlanner::new(&config).unwrap();
    let home = MotionRequest {
        request_id: 1,
        kind: MotionKind::GoHome as u8,
        ..Default::default()
    };
    let refused = planner.plan(&home, &q, &[]).unwrap_err();
    assert_eq!(refused.reason, FailureReason::Collision, "{refused:?}");
    assert!(
        refused.detail.contains("collides with"),
        "{}",
        refused.detail
    );
    // From the ready pose the same request is fine.
    assert!(planner.plan(&home, &PANDA.ready_q_rad, &[]).is_ok());
}

#[test]
fn every_link_shape_of_the_urdf_is_checked() {
    let chain = PANDA.chain().unwrap();
    let shapes = controller::collision::link_shapes(PANDA.urdf, &chain).unwrap();
    let links: Vec<_> = shapes.iter().map(|s| s.link.as_str()).collect();
    for link in [
        "panda_link0",
        "panda_link1",
        "panda_link4",
        "panda_link7",
        "panda_hand",
        "panda_leftfinger",
        "panda_rightfinger",
    ] {
        assert!(links.contains(&link), "{link} missing from {links:?}");
    }
    // The fingers ride on the last body, open.
    let hand = shapes.iter().find(|s| s.link == "panda_hand").unwrap();
    let finger = shapes
        .iter()
        .find(|s| s.link == "panda_leftfinger")
        .unwrap();
    assert_eq!((hand.body, finger.body), (7, 7));
    let apart = (finger.in_body.translation.vector - hand.in_body.translation.vector).norm();
    assert!(
        apart > 0.06,
        "the open finger sits beside the palm: {apart} m"
    );
}

#[test]
fn only_what_lies_in_the_held_box_is_taken_for_the_object_in_the_hand() {
    use controller::collision::{HeldObject, Obstacle};
    use controller::planning::PlanWorld;
    let config = Config::defaults().unwrap();
    let planner = MotionPlanner::new(&config).unwrap();
    let tcp = PANDA.chain().unwrap().forward(&PANDA.ready_q_rad).tcp;
    // A box 0.1 m tall held 36 mm down the TCP's z axis (which points down).
    let held = HeldObject {
        id: 9,
        in_tcp: nalgebra::Isometry3::translation(0.0, 0.0, 0.036),
        extent_m: [0.05, 0.05, 0.1],
    };
    let centre = (tcp * held.in_tcp).translation.vector;
    let seen = |id: u64, dx: f64| Obstacle {
        id,
        centre_in_base_m: [centre.x + dx, centre.y, centre.z],
        extent_m: [0.1, 0.1, 0.1],
        yaw_rad: 0.0,
    };
    let home = MotionRequest {
        request_id: 1,
        kind: MotionKind::GoHome as u8,
        ..Default::default()
    };
    let plan = |obstacles: Vec<Obstacle>| {
        let world = PlanWorld {
            obstacles,
            held: Some(held),
        };
        planner.plan_in(&home, &PANDA.ready_q_rad, &world)
    };
    // Perception's view of the object in the hand, under another id: no obstacle.
    assert!(plan(vec![seen(12, 0.0)]).is_ok());
    // Another object 7 cm beside it, against its side, is one.
    let refused = plan(vec![seen(13, 0.07)]).unwrap_err();
    assert_eq!(refused.reason, FailureReason::Collision, "{refused:?}");
    assert!(refused.detail.contains("object 13"), "{}", refused.detail);
}
