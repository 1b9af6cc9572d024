//! The controller's dynamics model against an engine nobody here wrote: the torques our model
//! says produce an acceleration produce it in rapier3d, and a link mass 20 % off in the model's
//! URDF shows.

use controller::JointImpedance;
use robot_model::{ArmChain, ArmDynamics, PANDA};
use sim::rapier_arm::{RapierArm, STEP_S};

const DDQ: [f64; 7] = [1.0, -0.6, 0.8, 1.2, -1.0, 0.7, 1.5];

/// Largest error allowed, relative to the asked acceleration's norm.
const TOLERANCE: f64 = 0.005;

/// Largest relative error, over the joints, between the acceleration rapier gives for the
/// torques of `model` and the one asked for.
fn worst_error(model: &ArmDynamics, q: &[f64; 7]) -> f64 {
    let tau = model.mass_matrix(q) * nalgebra::SVector::<f64, 7>::from(DDQ);
    let mut arm = RapierArm::new(PANDA.urdf, q).unwrap();
    arm.step(&tau.into());
    let dq = arm.dq();
    let norm = DDQ.iter().map(|a| a * a).sum::<f64>().sqrt();
    (0..7)
        .map(|j| (dq[j] / f64::from(STEP_S) - DDQ[j]).abs() / norm)
        .fold(0.0, f64::max)
}

#[test]
fn zero_torque_holds_the_arm_where_it_is() {
    let mut arm = RapierArm::new(PANDA.urdf, &PANDA.ready_q_rad).unwrap();
    for _ in 0..500 {
        arm.step(&[0.0; 7]);
    }
    let q = arm.q();
    for j in 0..7 {
        assert!(
            (q[j] - PANDA.ready_q_rad[j]).abs() < 1e-4,
            "joint {j}: {} vs {}",
            q[j],
            PANDA.ready_q_rad[j]
        );
    }
}

#[test]
fn the_models_mass_matrix_moves_the_engines_arm_as_predicted() {
    let model = ArmDynamics::new(ArmChain::from_urdf_str(PANDA.urdf, PANDA.tcp_link).unwrap());
    let mut q = PANDA.ready_q_rad;
    q[0] += 0.3;
    q[2] -= 0.4;
    q[4] += 0.5;
    let ours = worst_error(&model, &q);
    println!("our model: worst relative acceleration error {ours:.4}");
    // Agreement to 1e-4 of the acceleration's size here; the tolerance leaves room for f32.
    assert!(ours < TOLERANCE, "{ours}");
    // The same check with link 4's mass 20 % heavier in the model's URDF fails it.
    let heavier = PANDA.urdf.replacen(
        r#"<mass value="3.587895"/>"#,
        r#"<mass value="4.305474"/>"#,
        1,
    );
    assert_ne!(heavier, PANDA.urdf, "link 4's mass is in the URDF");
    let wrong = ArmDynamics::new(ArmChain::from_urdf_str(&heavier, PANDA.tcp_link).unwrap());
    let off = worst_error(&wrong, &q);
    println!("link 4 20 % heavier: {off:.4}");
    assert!(off > TOLERANCE, "{off}");
}

#[test]
fn the_table_carries_no_load_at_rest_and_pushes_back_on_a_hand_driven_into_it() {
    let mut arm = RapierArm::new(PANDA.urdf, &PANDA.ready_q_rad)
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
    let tcp = robot_model::PANDA
        .chain()
        .unwrap()
        .forward(&PANDA.ready_q_rad)
        .tcp
        .translation
        .vector;
    for (object, want) in [(Some(0.05), 0.05), (None, 0.0)] {
        let mut arm = RapierArm::new(PANDA.urdf, &PANDA.ready_q_rad).unwrap();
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
        // A squeeze: large contact forces that cancel, so no collision for the reflex.
        let f = arm.contact_forces();
        if object.is_some() {
            assert!(f.grasp_n > 40.0, "{f:?}");
        }
        assert!(f.fingers_net_n < 2.0 && f.collision_n < 2.0, "{f:?}");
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
    let chain = robot_model::PANDA.chain().unwrap();
    let tcp = chain.forward(&PANDA.ready_q_rad).tcp;
    let t = tcp.translation.vector;
    // The table 3 cm below the TCP; a 5 cm wide, 4 cm tall box standing on it between the
    // open fingers, its top below the hand's body.
    let table_z = t.z - 0.03;
    let mut arm = RapierArm::new(PANDA.urdf, &PANDA.ready_q_rad)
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
        impedance_step(&mut law, &mut arm, &PANDA.ready_q_rad, &mut last);
    }
    let rest = arm.body_position_m(body).unwrap();
    for _ in 0..800 {
        arm.command_fingers(0.0, 0.1, 40.0);
        impedance_step(&mut law, &mut arm, &PANDA.ready_q_rad, &mut last);
    }
    let width = arm.finger_width_m();
    assert!((width - 0.05).abs() < 0.002, "{width}");
    // Lift 0.15 m straight up over 1.5 s, then hold 0.5 s.
    let config = robot_model::IkConfig::default();
    let mut q_d = PANDA.ready_q_rad;
    for k in 0..2000 {
        let s = (f64::from(k) / 1500.0).min(1.0);
        let mut goal = tcp;
        goal.translation.vector.z += 0.15 * s * s * (3.0 - 2.0 * s);
        if k % 10 == 0 {
            q_d = chain
                .inverse(&goal, &q_d, &PANDA.ready_q_rad, &config)
                .unwrap()
                .q;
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

#[test]
fn the_open_hand_at_a_truth_grasp_touches_nothing_but_what_it_will_close_on() {
    let chain = robot_model::PANDA.chain().unwrap();
    let catalog = sim::Catalog::builtin().unwrap();
    let config = robot_model::IkConfig::default();
    let mut checked = 0;
    for seed in 0..4 {
        let scene = sim::Scene::generate(&catalog, &sim::SceneLayout::default(), seed);
        for o in &scene.objects {
            let Some(g) = sim::truth_grasp::truth_grasp(o, 0.0, 0.01) else {
                continue;
            };
            let [x, y, z, w] = g.tcp_in_base.rotation_xyzw;
            let pose = nalgebra::Isometry3::from_parts(
                nalgebra::Translation3::from(nalgebra::Vector3::from(g.tcp_in_base.translation_m)),
                nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)),
            );
            // Yaws the wrist cannot reach are the controller's to refuse.
            let Ok(solution) =
                chain.inverse(&pose, &PANDA.ready_q_rad, &PANDA.ready_q_rad, &config)
            else {
                continue;
            };
            let q = solution.q;
            let mut arm = RapierArm::new(PANDA.urdf, &q).unwrap().with_scene(&scene);
            arm.step_braked();
            let f = arm.contact_forces();
            println!("seed {seed} {}: {}", o.entry.name, arm.describe_contacts());
            assert!(
                f.collision_n < 1.0 && f.grasp_n < 1.0,
                "seed {seed} {}: {}",
                o.entry.name,
                arm.describe_contacts()
            );
            checked += 1;
        }
    }
    assert!(checked > 5, "{checked}");
}

#[test]
fn seeded_scenes_stand_still_on_the_table() {
    let catalog = sim::Catalog::builtin().unwrap();
    for seed in 0..12 {
        let scene = sim::Scene::generate(&catalog, &sim::SceneLayout::default(), seed);
        let mut arm = RapierArm::new(PANDA.urdf, &PANDA.ready_q_rad)
            .unwrap()
            .with_scene(&scene);
        let start: Vec<_> = arm.object_poses().collect();
        for _ in 0..3000 {
            arm.step_braked();
        }
        for (a, b) in start.iter().zip(arm.object_poses()) {
            let d = (0..3)
                .map(|k| (a.position_m[k] - b.position_m[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            let o = scene.objects.iter().find(|o| o.id == a.id).unwrap();
            assert!(
                d < 0.005,
                "seed {seed}: {} moved {d:.4} m to {:?}",
                o.entry.name,
                b.position_m
            );
        }
    }
}

/// Over a scripted motion (every joint swinging 0.3 rad at 0.8 Hz, tracked by the controller's
/// joint impedance in the engine), the RMS difference between what `model`'s RNEA says the
/// measured motion needs (q, dq, and ddq from the engine's velocities) and what the engine was
/// given (torque minus the joints' friction), relative to the RMS torque.
fn rnea_mismatch(model: &ArmDynamics) -> f64 {
    let mut arm = RapierArm::new(PANDA.urdf, &PANDA.ready_q_rad).unwrap();
    let mut law = JointImpedance::new(&igrasp_config::Config::defaults().unwrap());
    let mut last = [0.0; 7];
    let dt = f64::from(STEP_S);
    let (mut err2, mut tau2) = (0.0, 0.0);
    for k in 0..2000 {
        let t = f64::from(k) * dt;
        let q_d: [f64; 7] = core::array::from_fn(|i| {
            PANDA.ready_q_rad[i]
                + 0.3 * (std::f64::consts::TAU * 0.8 * t + i as f64).sin() * (t / 0.5).min(1.0)
        });
        let (q, dq) = (arm.q(), arm.dq());
        let tau = law
            .process(&q_d, &q, &dq, &[0.0; 7], &last, 1_000_000)
            .unwrap();
        last = tau;
        arm.step(&tau);
        let ddq: [f64; 7] = core::array::from_fn(|i| (arm.dq()[i] - dq[i]) / dt);
        if k < 500 {
            continue; // the start-up ramp
        }
        let predicted = model.rnea(&q, &dq, &ddq, false);
        let f = robot_model::friction::torques(&dq);
        for i in 0..7 {
            let applied = tau[i] - f[i];
            err2 += (predicted[i] - applied).powi(2);
            tau2 += applied.powi(2);
        }
    }
    (err2 / tau2).sqrt()
}

#[test]
fn the_models_inverse_dynamics_explain_what_the_engine_needed() {
    let model = ArmDynamics::new(ArmChain::from_urdf_str(PANDA.urdf, PANDA.tcp_link).unwrap());
    let ours = rnea_mismatch(&model);
    let heavier = PANDA.urdf.replacen(
        r#"<mass value="3.587895"/>"#,
        r#"<mass value="4.305474"/>"#,
        1,
    );
    let wrong = ArmDynamics::new(ArmChain::from_urdf_str(&heavier, PANDA.tcp_link).unwrap());
    let off = rnea_mismatch(&wrong);
    println!("RNEA vs engine, RMS relative: our model {ours:.4}, link 4 20 % heavier {off:.4}");
    assert!(ours < RNEA_TOLERANCE, "{ours}");
    assert!(off > RNEA_TOLERANCE, "{off}");
}

/// Largest RMS mismatch, relative to the RMS torque, between the model's inverse dynamics and
/// the engine (f32 and a finite-difference acceleration account for most of it).
const RNEA_TOLERANCE: f64 = 0.01;
