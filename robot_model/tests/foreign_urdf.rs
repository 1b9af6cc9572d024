//! A Panda URDF that others wrote: franka_description-style `panda.urdf` from the PyPI package
//! example-robot-data, with meshes and `package://` paths that the model never opens. The test
//! helper fetches the wheel from the package index once (cached under the target directory) and
//! extracts only the URDF.

use robot_model::{ArmChain, ArmDynamics, DOF, PANDA};
use std::path::PathBuf;
use std::process::Command;

const PACKAGE: &str = "example-robot-data==6.0.0";
const MEMBER: &str = "robots/panda_description/urdf/panda.urdf";

fn example_robot_data_panda() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("example-robot-data-6.0.0");
    let urdf = dir.join("panda.urdf");
    if urdf.is_file() {
        return urdf;
    }
    std::fs::create_dir_all(&dir).unwrap();
    let download = Command::new("python3")
        .args(["-m", "pip", "download", "--no-deps", "--quiet", "--dest"])
        .arg(&dir)
        .arg(PACKAGE)
        .status()
        .expect("python3 runs");
    assert!(download.success(), "pip download {PACKAGE} failed");
    let extract = format!(
        "import glob, zipfile, sys\nwheel = glob.glob(sys.argv[1] + '/example_robot_data-*.whl')[0]\nz = zipfile.ZipFile(wheel)\nname = next(n for n in z.namelist() if n.endswith('{MEMBER}'))\nopen(sys.argv[1] + '/panda.urdf', 'wb').write(z.read(name))\n"
    );
    let status = Command::new("python3")
        .args(["-c", &extract])
        .arg(&dir)
        .status()
        .expect("python3 runs");
    assert!(
        status.success() && urdf.is_file(),
        "could not extract {MEMBER}"
    );
    urdf
}

#[test]
fn loads_example_robot_data_panda_and_agrees_with_our_urdf() {
    let theirs = ArmChain::from_urdf_file(&example_robot_data_panda(), "panda_hand_tcp")
        .expect("loads with meshes ignored");
    let ours = PANDA.chain().unwrap();
    let names: Vec<&str> = theirs.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        (1..=7)
            .map(|i| format!("panda_joint{i}"))
            .collect::<Vec<_>>()
    );
    for q in [[0.0; DOF], [0.3, -0.5, 0.2, -2.0, 0.4, 1.8, -0.6]] {
        let (a, b) = (theirs.forward(&q).tcp, ours.forward(&q).tcp);
        assert!(
            (a.translation.vector - b.translation.vector).norm() < 1e-9,
            "{a} vs {b}"
        );
        assert!(a.rotation.angle_to(&b.rotation) < 1e-9);
        // Same Gaz et al. inertials for the arm; the hand and fingers may differ slightly.
        let (ga, gb) = (
            ArmDynamics::new(theirs.clone()).gravity(&q),
            ArmDynamics::new(ours.clone()).gravity(&q),
        );
        for i in 0..DOF {
            assert!(
                (ga[i] - gb[i]).abs() < 0.5,
                "joint {i}: {} vs {}",
                ga[i],
                gb[i]
            );
        }
    }
}
