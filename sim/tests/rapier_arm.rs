//! The controller's dynamics model against an engine nobody here wrote: the torques our model
//! says produce an acceleration produce it in rapier3d, and a link mass 20 % off in the model's
//! URDF shows.

use controller::JointImpedance;
use controller::model::{ArmChain, ArmDynamics, DEFAULT_TCP_LINK, PANDA_URDF, READY_Q};
use sim::rapier_arm::{RapierArm, STEP_S};

const DDQ: [f64; 7] = [1.0, -0.6, 0.8, 1.2, -1.0, 0.7, 1.5];

/// Largest error allowed, relative to the asked acceleration's norm.
const TOLERANCE: f64 = 0.005;

/// Largest relative error, over the joints, between the acceleration rapier gives for the
/// torques of `model` and the one asked for.
fn worst_error(model: &ArmDynamics, q: &[f64; 7]) -> f64 {
    let tau = model.mass_matrix(q) * nalgebra::SVector::<f64, 7>::from(DDQ);
    let mut arm = RapierArm::new(PANDA_URDF, q).unwrap();
    arm.step(&tau.into());
    let dq = arm.dq();
    let norm = DDQ.iter().map(|a| a * a).sum::<f64>().sqrt();
    (0..7)
        .map(|j| (dq[j] / f64::from(STEP_S) - DDQ[j]).abs() / norm)
        .fold(0.0, f64::max)
}

#[test]
fn zero_torque_holds_the_arm_where_it_is() {
    let mut arm = RapierArm::new(PANDA_URDF, &READY_Q).unwrap();
    for _ in 0..500 {
        arm.step(&[0.0; 7]);
    }
    let q = arm.q();
    for j in 0..7 {
        assert!(
            (q[j] - READY_Q[j]).abs() < 1e-4,
            "joint {j}: {} vs {}",
            q[j],
            READY_Q[j]
        );
    }
}

#[test]
fn the_models_mass_matrix_moves_the_engines_arm_as_predicted() {
    let model = ArmDynamics::new(ArmChain::from_urdf_str(PANDA_URDF, DEFAULT_TCP_LINK).unwrap());
    let mut q = READY_Q;
    q[0] += 0.3;
    q[2] -= 0.4;
    q[4] += 0.5;
    let ours = worst_error(&model, &q);
    println!("our model: worst relative acceleration error {ours:.4}");
    // Agreement to 1e-4 of the acceleration's size here; the tolerance leaves room for f32.
    assert!(ours < TOLERANCE, "{ours}");
    // The same check with link 4's mass 20 % heavier in the model's URDF fails it.
    let heavier = PANDA_URDF.replacen(
        r#"<mass value="3.587895"/>"#,
        r#"<mass value="4.305474"/>"#,
        1,
    );
    assert_ne!(heavier, PANDA_URDF, "link 4's mass is in the URDF");
    let wrong = ArmDynamics::new(ArmChain::from_urdf_str(&heavier, DEFAULT_TCP_LINK).unwrap());
    let off = worst_error(&wrong, &q);
    println!("link 4 20 % heavier: {off:.4}");
    assert!(off > TOLERANCE, "{off}");
}

#[test]
fn the_table_carries_no_load_at_rest_and_pushes_back_on_a_hand_driven_into_it() {
    let mut arm =
        RapierArm::new(PANDA_URDF, &READY_Q)
            .unwrap()
            .with_table(0.0, [0.25, -0.45], [0.85, 0.45]);
    // The base links stand on the table top: they must not count as touching it.
    for _ in 0..20 {
        arm.step(&[0.0; 7]);
        assert_eq!(arm.table_contact_force_n(), 0.0);
    }
    // Shoulder forward: the hand comes down onto the table, which stops it.
    let mut peak: f64 = 0.0;
    for _ in 0..3000 {
        arm.step(&[0.0, 12.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        peak = peak.max(arm.table_contact_force_n());
    }
    println!("peak table force {peak:.1} N");
    assert!(peak > 5.0, "{peak}");
}

#[test]
fn the_fingers_close_on_a_box_by_contact_or_on_nothing() {
    let tcp = controller::model::panda()
        .unwrap()
        .forward(&READY_Q)
        .tcp
        .translation
        .vector;
    for (object, want) in [(Some(0.05), 0.05), (None, 0.0)] {
        let mut arm = RapierArm::new(PANDA_URDF, &READY_Q).unwrap();
        // Open first, then place the box between the finger pads, below the hand body.
        for _ in 0..600 {
            arm.command_fingers(0.08, 0.2, 70.0);
            arm.step(&[0.0; 7]);
        }
        assert!(
            (arm.finger_width_m() - 0.08).abs() < 1e-3,
            "{}",
            arm.finger_width_m()
        );
        let body =
            object.map(|w| arm.add_box([tcp.x, tcp.y, tcp.z - 0.01], [w, w, 0.04], 0.2, true));
        for _ in 0..800 {
            arm.command_fingers(0.0, 0.1, 40.0);
            arm.step(&[0.0; 7]);
        }
        // Stopped by the box's sides (within a millimetre), not by the command.
        let width = arm.finger_width_m();
        assert!((width - want).abs() < 0.001, "{width} vs {want}");
        if let Some(b) = body {
            let p = arm.body_position_m(b).unwrap();
            assert!(
                (p[1] - tcp.y).abs() < 0.002,
                "the squeeze pushed the box away: {p:?}"
            );
        }
    }
}

/// The controller's joint-impedance law (low-pass and rate limit included) holding `arm` at
/// `q_d` for one step.
fn impedance_step(
    law: &mut JointImpedance,
    arm: &mut RapierArm,
    q_d: &[f64; 7],
    last: &mut [f64; 7],
) {
    let tau = law
        .process(q_d, &arm.q(), &arm.dq(), &[0.0; 7], last, 1_000_000)
        .unwrap();
    *last = tau;
    arm.step(&tau);
}

#[test]
fn a_box_on_the_table_lifts_with_the_hand_by_friction() {
    let chain = controller::model::panda().unwrap();
    let tcp = chain.forward(&READY_Q).tcp;
    let t = tcp.translation.vector;
    // The table 3 cm below the TCP; a 5 cm wide, 4 cm tall box standing on it between the
    // open fingers, its top below the hand's body.
    let table_z = t.z - 0.03;
    let mut arm =
        RapierArm::new(PANDA_URDF, &READY_Q)
            .unwrap()
            .with_table(table_z, [0.2, -0.5], [0.9, 0.5]);
    for _ in 0..600 {
        arm.command_fingers(0.08, 0.2, 70.0);
        arm.step(&[0.0; 7]);
    }
    let body = arm.add_box([t.x, t.y, table_z + 0.02], [0.05, 0.05, 0.04], 0.3, false);
    let mut law = JointImpedance::new(&igrasp_config::Config::defaults().unwrap());
    let mut last = [0.0; 7];
    for _ in 0..200 {
        impedance_step(&mut law, &mut arm, &READY_Q, &mut last);
    }
    let rest = arm.body_position_m(body).unwrap();
    for _ in 0..800 {
        arm.command_fingers(0.0, 0.1, 40.0);
        impedance_step(&mut law, &mut arm, &READY_Q, &mut last);
    }
    let width = arm.finger_width_m();
    assert!((width - 0.05).abs() < 0.002, "{width}");
    // Lift 0.15 m straight up over 1.5 s, then hold 0.5 s.
    let config = controller::model::IkConfig::default();
    let mut q_d = READY_Q;
    for k in 0..2000 {
        let s = (f64::from(k) / 1500.0).min(1.0);
        let mut goal = tcp;
        goal.translation.vector.z += 0.15 * s * s * (3.0 - 2.0 * s);
        if k % 10 == 0 {
            q_d = chain.inverse(&goal, &q_d, &READY_Q, &config).unwrap().q;
        }
        arm.command_fingers(0.0, 0.1, 40.0);
        impedance_step(&mut law, &mut arm, &q_d, &mut last);
    }
    let p = arm.body_position_m(body).unwrap();
    let hand = chain.forward(&arm.q()).tcp.translation.vector;
    println!(
        "box rose {:.4} m, the TCP {:.4} m, width {:.4}",
        p[2] - rest[2],
        hand.z - t.z,
        arm.finger_width_m()
    );
    assert!(p[2] - rest[2] > 0.14, "{p:?} from {rest:?}");
}
