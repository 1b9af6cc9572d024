//! `igrasp model`: JSON of TCP pose, Jacobian, gravity and mass matrix, and named errors.

use serde_json::Value;
use std::process::Command;

const IGRASP: &str = env!("CARGO_BIN_EXE_igrasp");
const READY: &str =
    "0,-0.7853981633974483,0,-2.356194490192345,0,1.5707963267948966,0.7853981633974483";

fn run(args: &[&str]) -> std::process::Output {
    Command::new(IGRASP)
        .args(args)
        .output()
        .expect("igrasp runs")
}

#[test]
fn prints_the_model_at_the_ready_pose() {
    let out = run(&["model", "--q", READY, "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let v: Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    let get = |k: &str| {
        v[k].as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect::<Vec<_>>()
    };
    let tcp = get("tcp");
    assert_eq!(tcp.len(), 16);
    let expected = [
        1.0, 0.0, 0.0, 0.306891, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.486882, 0.0, 0.0, 0.0, 1.0,
    ];
    assert!(
        tcp.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-6),
        "{tcp:?}"
    );
    assert_eq!(get("jacobian").len(), 42);
    let g = get("gravity");
    assert!((g[3] - 22.0210).abs() < 1e-3, "{g:?}");
    let m = get("mass_matrix");
    assert_eq!(m.len(), 49);
    assert!(
        (0..7).all(|i| m[i * 8] > 0.0)
            && (0..7).all(|i| (0..7).all(|k| (m[i * 7 + k] - m[k * 7 + i]).abs() < 1e-12))
    );
}

#[test]
fn bad_input_is_named() {
    let out = run(&["model", "--q", "0,0,0,0,0,0,0", "--json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("q4 = 0 is outside the limits [-3.0718, -0.0698] of joint panda_joint4")
    );
    let out = run(&["model", "--q", "0,1", "--json"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("needs 7 comma-separated angles, got 2"));
    let file = std::env::temp_dir().join(format!("igrasp_six_{}.urdf", std::process::id()));
    let six = robot_model::PANDA
        .urdf
        .replacen("type=\"revolute\"", "type=\"fixed\"", 1);
    std::fs::write(&file, six).unwrap();
    let out = run(&[
        "model",
        "--urdf",
        file.to_str().unwrap(),
        "--q",
        READY,
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("found 6 revolute joints") && stderr.contains(file.to_str().unwrap()),
        "{stderr}"
    );
    let out = run(&["model", "--q", READY, "--tcp-link", "tool0", "--json"]);
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("link tool0 (the TCP link) does not exist")
    );
}
