//! The Panda model against Pinocchio on 200 random configurations inside the limits: FK
//! position 1e-9 m and rotation 1e-9, Jacobian, gravity, RNEA, Coriolis and mass matrix 1e-8
//! relative. The fixture comes from tools/make_panda_fixtures.py and records the URDF's SHA-256.

use robot_model::{ArmDynamics, DOF, PANDA};
use serde_json::Value;
use sha2::{Digest, Sha256};

const FIXTURE: &str = include_str!("fixtures/panda_pinocchio.json");

fn numbers(v: &Value, key: &str) -> Vec<f64> {
    v[key]
        .as_array()
        .unwrap_or_else(|| panic!("{key}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn array7(v: &[f64]) -> [f64; DOF] {
    v.try_into().unwrap()
}

/// |a - b| <= tol * max(1, |b|) element-wise.
fn assert_close(what: &str, case: usize, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= tol * w.abs().max(1.0),
            "case {case} {what}[{k}]: {g} vs {w}"
        );
    }
}

fn sha256_hex(data: &[u8]) -> String {
    Sha256::digest(data)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[test]
fn the_fixture_was_made_from_this_urdf() {
    let fixture: Value = serde_json::from_str(FIXTURE).unwrap();
    assert_eq!(
        fixture["urdf_sha256"].as_str().unwrap(),
        sha256_hex(PANDA.urdf.as_bytes()),
        "rerun tools/make_panda_fixtures.sh"
    );
}

#[test]
fn kinematics_and_dynamics_match_pinocchio() {
    let fixture: Value = serde_json::from_str(FIXTURE).unwrap();
    let dynamics = ArmDynamics::new(PANDA.chain().unwrap());
    let chain = dynamics.chain();
    let cases = fixture["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 200);
    for (c, case) in cases.iter().enumerate() {
        let q = array7(&numbers(case, "q"));
        let dq = array7(&numbers(case, "dq"));
        let ddq = array7(&numbers(case, "ddq"));
        assert!(chain.limit_violation(&q).is_none());
        let frames = chain.forward(&q);
        let tcp = frames.tcp.to_homogeneous();
        let tcp_rows: Vec<f64> = (0..4)
            .flat_map(|r| (0..4).map(move |k| (r, k)))
            .map(|(r, k)| tcp[(r, k)])
            .collect();
        let want = numbers(case, "tcp");
        for r in 0..3 {
            assert_close(
                "tcp position",
                c,
                &[tcp_rows[4 * r + 3]],
                &[want[4 * r + 3]],
                1e-9,
            );
            assert_close(
                "tcp rotation",
                c,
                &tcp_rows[4 * r..4 * r + 3],
                &want[4 * r..4 * r + 3],
                1e-9,
            );
        }
        let jac = chain.jacobian(&frames);
        let jac_rows: Vec<f64> = (0..6)
            .flat_map(|r| (0..DOF).map(move |k| (r, k)))
            .map(|(r, k)| jac[(r, k)])
            .collect();
        assert_close("jacobian", c, &jac_rows, &numbers(case, "jacobian"), 1e-8);
        assert_close(
            "gravity",
            c,
            &dynamics.gravity(&q),
            &numbers(case, "gravity"),
            1e-8,
        );
        assert_close(
            "rnea",
            c,
            &dynamics.rnea(&q, &dq, &ddq, true),
            &numbers(case, "rnea"),
            1e-8,
        );
        assert_close(
            "coriolis",
            c,
            &dynamics.coriolis(&q, &dq),
            &numbers(case, "coriolis"),
            1e-8,
        );
        let m = dynamics.mass_matrix(&q);
        let m_rows: Vec<f64> = (0..DOF)
            .flat_map(|r| (0..DOF).map(move |k| (r, k)))
            .map(|(r, k)| m[(r, k)])
            .collect();
        assert_close(
            "mass matrix",
            c,
            &m_rows,
            &numbers(case, "mass_matrix"),
            1e-8,
        );
    }
}
