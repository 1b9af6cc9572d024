//! Pointing and grasping tasks on the Panda: where the TCP goes, and that every sample stays
//! within the joint limits.

use controller::motion::{
    CartesianLimits, GripperMove, JointLimits, LIFT_M, POINT_HEIGHT_M, PRE_GRASP_M, Segment, Task,
    TaskPlanner, WeighedHand, pointing_down,
};
use igrasp_config::Config;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use robot_model::{DOF, IkConfig, PANDA};

fn planner(chain: &robot_model::ArmChain, fraction: f64) -> TaskPlanner<'_> {
    let robot = Config::defaults().unwrap().robot;
    TaskPlanner {
        chain,
        joints: JointLimits::from_config(&robot, fraction),
        cartesian: CartesianLimits::panda(fraction),
        home: robot.home_q_rad,
        dt_s: 1e-3,
        ik: IkConfig::default(),
    }
}

/// Samples the whole task every 1 ms and checks position, and by differences velocity,
/// acceleration and jerk, against the limits (5 % allowance for differencing).
fn within_limits(task: &Task, limits: &JointLimits) {
    let dt = 1e-3;
    let steps = (task.duration_s() / dt).ceil() as usize + 3;
    let q: Vec<[f64; DOF]> = (0..steps)
        .map(|k| task.sample(k as f64 * dt).joints.q)
        .collect();
    for k in 0..steps {
        let at = |d: usize| q[k.saturating_sub(d)];
        for i in 0..DOF {
            assert!(
                q[k][i] >= limits.q[i].0 - 1e-9 && q[k][i] <= limits.q[i].1 + 1e-9,
                "q{} at step {k}",
                i + 1
            );
            let v = (at(0)[i] - at(1)[i]) / dt;
            let a = (at(0)[i] - 2.0 * at(1)[i] + at(2)[i]) / (dt * dt);
            let j = (at(0)[i] - 3.0 * at(1)[i] + 3.0 * at(2)[i] - at(3)[i]) / (dt * dt * dt);
            assert!(
                v.abs() <= limits.dq[i] * 1.05,
                "dq{} = {v} at step {k}",
                i + 1
            );
            assert!(
                a.abs() <= limits.ddq[i] * 1.05,
                "ddq{} = {a} at step {k}",
                i + 1
            );
            assert!(
                j.abs() <= limits.jerk[i] * 1.05,
                "jerk{} = {j} at step {k}",
                i + 1
            );
        }
    }
    assert!(task.sample(task.duration_s() + 1.0).done);
}

#[test]
fn point_at_holds_the_tcp_above_the_object_pointing_down() {
    let chain = PANDA.chain().unwrap();
    let p = planner(&chain, 0.3);
    let home = p.home;
    let centre = Vector3::new(0.55, 0.15, 0.035);
    let task = p.point_at(&home, centre).unwrap();
    let end = chain.forward(&task.sample(task.duration_s()).joints.q).tcp;
    let want = pointing_down(centre + Vector3::z() * POINT_HEIGHT_M);
    assert!((end.translation.vector - want.translation.vector).norm() < 1e-4);
    assert!(end.rotation.angle_to(&want.rotation) < 1e-4);
    within_limits(&task, &p.joints);
}

#[test]
fn grasp_approaches_in_a_straight_line_closes_lifts_and_goes_home() {
    let chain = PANDA.chain().unwrap();
    let p = planner(&chain, 0.3);
    let home = p.home;
    let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.4);
    let grasp = Isometry3::from_parts(
        Vector3::new(0.5, -0.2, 0.03).into(),
        yaw * pointing_down(Vector3::zeros()).rotation,
    );
    let task = p.grasp(&home, &grasp, 0.05, 60.0).unwrap();
    let segments = task.segments();
    // Open, to the pre-grasp, wait for the fingers, weigh the empty hand, approach, close, check,
    // lift, weigh the object, home.
    assert_eq!(segments.len(), 10);
    assert!(matches!(
        segments[0],
        Segment::Gripper {
            command: GripperMove::Open,
            ..
        }
    ));
    assert!(
        matches!(segments[2], Segment::AwaitOpen { min_width_m, .. } if (min_width_m - 0.06).abs() < 1e-12)
    );
    let fk = |q: &[f64; DOF]| chain.forward(q).tcp;
    // Pre-grasp: 0.10 m back along the approach (TCP z) axis.
    assert!(matches!(
        segments[3],
        Segment::Weigh { q, hand: WeighedHand::Empty, .. } if q == segments[2].goal()
    ));
    let Segment::Line(approach) = &segments[4] else {
        panic!("approach is a line")
    };
    let start = fk(&approach.sample(0.0).q);
    let expected_pre = grasp.translation.vector - grasp.rotation * Vector3::z() * PRE_GRASP_M;
    assert!((start.translation.vector - expected_pre).norm() < 1e-4);
    // Every approach sample lies on the segment from the pre-grasp to the grasp.
    let mut t = 0.0;
    while t <= approach.duration_s() {
        let p_t = fk(&approach.sample(t).q).translation.vector;
        let along = (p_t - expected_pre).dot(&(grasp.rotation * Vector3::z()));
        let off = (p_t - expected_pre - grasp.rotation * Vector3::z() * along).norm();
        assert!(off < 2e-4, "{off} m off the line at {t}");
        t += 0.01;
    }
    let at_grasp = fk(&approach.goal());
    assert!((at_grasp.translation.vector - grasp.translation.vector).norm() < 1e-4);
    assert!(matches!(
        segments[5],
        Segment::Gripper { command: GripperMove::Grasp { width_m, .. }, .. } if width_m == 0.05
    ));
    assert!(matches!(segments[6], Segment::CheckGrasp { width_m, .. } if width_m == 0.05));
    let Segment::Line(lift) = &segments[7] else {
        panic!("lift is a line")
    };
    assert!(
        (fk(&lift.goal()).translation.vector - (grasp.translation.vector + Vector3::z() * LIFT_M))
            .norm()
            < 1e-4
    );
    assert!(matches!(
        segments[8],
        Segment::Weigh { q, settle_s, window_s, hand: WeighedHand::Holding }
            if q == lift.goal() && settle_s > 0.0 && window_s > 0.0
    ));
    let end = task.sample(task.duration_s() + 0.1);
    assert!(
        end.done
            && end
                .joints
                .q
                .iter()
                .zip(home)
                .all(|(a, b)| (a - b).abs() < 1e-9),
        "ends at home"
    );
    within_limits(&task, &p.joints);
}

#[test]
fn an_unreachable_grasp_is_refused() {
    let chain = PANDA.chain().unwrap();
    let p = planner(&chain, 0.3);
    let far = pointing_down(Vector3::new(1.6, 0.0, 0.1));
    assert!(
        p.grasp(&p.home, &far, 0.05, 60.0)
            .unwrap_err()
            .to_string()
            .starts_with("unreachable")
    );
}

#[test]
fn a_grasp_force_above_the_configured_cap_is_refused_by_name_not_clamped() {
    let mut config = igrasp_config::Config::defaults().unwrap();
    config.controller.max_grasp_force_n = 50.0;
    let planner = controller::planning::MotionPlanner::new(&config).unwrap();
    let grasp = |force_n| shm_types::MotionRequest {
        request_id: 3,
        kind: shm_types::MotionKind::Grasp as u8,
        target_in_base: shm_types::Pose {
            translation_m: [0.5, 0.0, 0.05],
            rotation_xyzw: [1.0, 0.0, 0.0, 0.0],
        },
        gripper_width_m: 0.05,
        grasp_force_n: force_n,
        ..Default::default()
    };
    let home = config.robot.home_q_rad;
    let refused = planner.plan(&grasp(50.5), &home, &[]).unwrap_err();
    assert_eq!(refused.reason, shm_types::FailureReason::Rejected);
    assert!(
        refused.detail.contains("max_grasp_force_n = 50 N"),
        "{}",
        refused.detail
    );
    assert!(planner.plan(&grasp(50.0), &home, &[]).is_ok());
}
