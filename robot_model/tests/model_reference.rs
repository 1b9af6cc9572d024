//! The Panda model against the published reference values of REFERENCE.md sections 2 and 4.

use nalgebra::{Matrix3, Translation3, Vector3};
use robot_model::{ArmChain, ArmDynamics, DOF, ModelError, PANDA, Payload};

fn flange(chain: &ArmChain, q: &[f64; DOF]) -> Vector3<f64> {
    (chain.forward(q).links[6] * Translation3::new(0.0, 0.0, 0.107))
        .translation
        .vector
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

#[test]
fn forward_kinematics_matches_the_reference_poses() {
    let chain = PANDA.chain().unwrap();
    assert!(close(
        flange(&chain, &[0.0; DOF]).as_slice(),
        &[0.088, 0.0, 0.926],
        1e-12
    ));
    assert!(close(
        flange(&chain, &PANDA.ready_q_rad).as_slice(),
        &[0.306891, 0.0, 0.590282],
        1e-6
    ));
    let tcp = chain.forward(&PANDA.ready_q_rad).tcp;
    assert!(
        close(
            tcp.translation.vector.as_slice(),
            &[0.306891, 0.0, 0.486882],
            1e-6
        ),
        "{tcp}"
    );
    let r = tcp.rotation.to_rotation_matrix();
    let expected = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    assert!((r.matrix() - expected).abs().max() < 1e-12, "{r}");
}

#[test]
fn gravity_torques_match_the_reference_with_and_without_the_hand() {
    let dynamics = ArmDynamics::new(PANDA.chain().unwrap());
    let g0 = dynamics.gravity(&[0.0; DOF]);
    assert!(
        close(&g0, &[0.0, -4.0399, 0.0, -3.2669, 0.0, 2.2997, 0.0], 1e-3),
        "{g0:?}"
    );
    let g = dynamics.gravity(&PANDA.ready_q_rad);
    assert!(
        close(
            &g,
            &[0.0, -3.9878, -0.644, 22.0210, 0.6338, 2.2782, 0.0],
            1e-3
        ),
        "{g:?}"
    );

    let start = PANDA.urdf.find("<!-- Flange").unwrap();
    let arm_only = format!(
        "{}<joint name=\"panda_joint8\" type=\"fixed\"><origin xyz=\"0 0 0.107\"/><parent link=\"panda_link7\"/><child link=\"panda_link8\"/></joint><link name=\"panda_link8\"/></robot>",
        &PANDA.urdf[..start]
    );
    let arm = ArmDynamics::new(ArmChain::from_urdf_str(&arm_only, "panda_link8").unwrap());
    let g0 = arm.gravity(&[0.0; DOF]);
    assert!(
        close(&g0, &[0.0, -3.4344, 0.0, -3.2572, 0.0, 1.6942, 0.0], 1e-3),
        "{g0:?}"
    );
    let g = arm.gravity(&PANDA.ready_q_rad);
    assert!(
        close(
            &g,
            &[0.0, -1.7714, -0.644, 18.5736, 0.6338, 1.6937, 0.0],
            1e-3
        ),
        "{g:?}"
    );
}

#[test]
fn a_payload_adds_its_weight() {
    let mut d = ArmDynamics::new(PANDA.chain().unwrap());
    let before = d.gravity(&PANDA.ready_q_rad);
    d.set_payload(Some(Payload {
        mass: 0.5,
        com_in_tcp: Vector3::zeros(),
    }));
    let after = d.gravity(&PANDA.ready_q_rad);
    // The TCP is 0.306891 m in front of joint 2's axis at the ready pose and below it, so the
    // extra torque about joint 2 (pitch axis) is the weight times that horizontal lever.
    let lever_2 = d.chain().forward(&PANDA.ready_q_rad).tcp.translation.x;
    assert!(
        ((after[1] - before[1]).abs() - 0.5 * 9.81 * lever_2).abs() < 1e-9,
        "{before:?} {after:?}"
    );
    d.set_payload(None);
    assert_eq!(d.gravity(&PANDA.ready_q_rad), before);
}

#[test]
fn payload_gravity_is_what_the_payload_adds_to_the_gravity_torques() {
    let mut d = ArmDynamics::new(PANDA.chain().unwrap());
    let payload = Payload {
        mass: 0.37,
        com_in_tcp: Vector3::new(0.01, -0.02, 0.03),
    };
    for q in [PANDA.ready_q_rad, [0.4, -0.2, 0.3, -1.9, 0.2, 2.1, 0.1]] {
        let alone = d.payload_gravity(&q, &payload);
        let before = d.gravity(&q);
        d.set_payload(Some(payload));
        let after = d.gravity(&q);
        d.set_payload(None);
        for i in 0..7 {
            assert!(
                (after[i] - before[i] - alone[i]).abs() < 1e-9,
                "{i}: {alone:?}"
            );
        }
    }
}

#[test]
fn unsupported_urdfs_are_named() {
    let e = ArmChain::from_urdf_str(PANDA.urdf, "panda_link5").unwrap_err();
    assert!(matches!(e, ModelError::JointCount { found: 5, .. }), "{e}");
    let continuous = PANDA.urdf.replacen(
        "name=\"panda_joint3\" type=\"revolute\"",
        "name=\"panda_joint3\" type=\"continuous\"",
        1,
    );
    assert_eq!(
        ArmChain::from_urdf_str(&continuous, "panda_hand_tcp").unwrap_err(),
        ModelError::Continuous("panda_joint3".into())
    );
    let missing = PANDA.urdf.replacen(
        "<child link=\"panda_link4\"/>",
        "<child link=\"panda_link44\"/>",
        1,
    );
    assert_eq!(
        ArmChain::from_urdf_str(&missing, "panda_hand_tcp").unwrap_err(),
        ModelError::MissingLink {
            joint: "panda_joint4".into(),
            link: "panda_link44".into()
        }
    );
    let looped = PANDA.urdf.replacen(
        "<parent link=\"panda_link0\"/>",
        "<parent link=\"panda_link7\"/>",
        1,
    );
    assert!(matches!(
        ArmChain::from_urdf_str(&looped, "panda_hand_tcp").unwrap_err(),
        ModelError::Roots { .. } | ModelError::Loop { .. }
    ));
    let no_tcp = ArmChain::from_urdf_str(PANDA.urdf, "tool0").unwrap_err();
    assert_eq!(
        no_tcp.to_string(),
        "link tool0 (the TCP link) does not exist"
    );
    assert!(matches!(
        ArmChain::from_urdf_str("<robot", "x").unwrap_err(),
        ModelError::Parse(_)
    ));
}

#[test]
fn crba_and_unit_acceleration_rnea_agree_on_the_mass_matrix() {
    let mut d = ArmDynamics::new(PANDA.chain().unwrap());
    d.set_payload(Some(Payload {
        mass: 0.3,
        com_in_tcp: Vector3::new(0.01, -0.02, 0.03),
    }));
    for q in [
        PANDA.ready_q_rad,
        [0.3, -0.2, 0.5, -1.9, -0.4, 2.1, 0.1],
        [-1.0, 1.0, -2.0, -0.5, 2.0, 0.5, -2.0],
    ] {
        let (a, b) = (d.mass_matrix(&q), d.mass_matrix_by_rnea(&q));
        assert!((a - b).abs().max() < 1e-12 * b.abs().max(), "{a} vs {b}");
    }
}
