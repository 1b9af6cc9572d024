//! The model and the motion samplers allocate nothing per call (counts, not times).

use controller::motion::{CartesianLimits, JointLimits, TaskPlanner, pointing_down};
use igrasp_config::Config;
use igrasp_tests::counting_allocator::{CountingAllocator, allocations};
use nalgebra::Vector3;
use robot_model::{ArmDynamics, DOF, IkConfig, PANDA};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn model_calls_and_trajectory_samples_allocate_nothing() {
    let config = Config::defaults().unwrap();
    let dynamics = ArmDynamics::new(PANDA.chain().unwrap());
    let chain = dynamics.chain().clone();
    let planner = TaskPlanner {
        chain: &chain,
        joints: JointLimits::from_config(&config.robot, 0.5),
        cartesian: CartesianLimits::panda(0.5),
        home: config.robot.home_q_rad,
        dt_s: 1e-3,
        ik: IkConfig::default(),
    };
    let grasp = pointing_down(Vector3::new(0.5, 0.1, 0.03));
    let task = planner
        .grasp(&config.robot.home_q_rad, &grasp, 0.05, 60.0)
        .unwrap();
    let q: [f64; DOF] = [0.1, -0.6, 0.2, -2.1, 0.1, 1.6, 0.7];
    let dq: [f64; DOF] = [0.2, -0.1, 0.3, 0.1, -0.2, 0.4, 0.1];
    let target = chain.forward(&q).tcp;

    let before = allocations();
    let mut checksum = 0.0;
    for k in 0..1000 {
        let frames = chain.forward(&q);
        checksum += chain.jacobian(&frames)[(0, 0)];
        checksum += dynamics.gravity(&q)[1]
            + dynamics.coriolis(&q, &dq)[2]
            + dynamics.mass_matrix(&q)[(3, 3)];
        checksum += dynamics.rnea(&q, &dq, &dq, true)[0];
        checksum += task.sample(f64::from(k) * 0.01).joints.q[0];
    }
    let solved = chain.inverse(
        &target,
        &config.robot.home_q_rad,
        &config.robot.home_q_rad,
        &IkConfig::default(),
    );
    assert_eq!(allocations() - before, 0);
    assert!(checksum.is_finite() && solved.is_ok());
}
