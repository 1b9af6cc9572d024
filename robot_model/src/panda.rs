//! The Franka Emika Panda (FER) with the Franka Hand, as Franka documents them (REFERENCE.md
//! sections 2-5).

use crate::spec::{ArmLimits, ControlInterface, HandSpec, RobotSpec};
use core::f64::consts::{FRAC_PI_2, FRAC_PI_4};

/// The Panda.
pub const PANDA: RobotSpec = RobotSpec {
    name: "panda",
    limits: ArmLimits {
        q_min_rad: [
            -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
        ],
        q_max_rad: [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973],
        dq_max_rad_per_s: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61],
        ddq_max_rad_per_s2: [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0],
        jerk_max_rad_per_s3: [7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0],
        tau_max_nm: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0],
        torque_rate_max_nm_per_s: 1000.0,
    },
    interface: ControlInterface {
        control_period_ns: 1_000_000,
        max_lost_commands: 20,
        command_success_window: 100,
        max_arm_lost_timeout_ms: 1000,
    },
    hand: HandSpec {
        // 0.73 kg and 0.015 kg a finger (REFERENCE.md section 4).
        mass_kg: 0.73 + 2.0 * 0.015,
        max_width_m: 0.08,
        // Its peak, 140 N, only for 2 s at most.
        continuous_force_n: 70.0,
        finger_speed_m_per_s: 0.1,
        // The Franka Hand's F_T_EE: 0.1034 m along the flange's z axis, turned -45 degrees.
        tcp_in_flange_m: [0.0, 0.0, 0.1034],
        tcp_yaw_in_flange_rad: -FRAC_PI_4,
    },
    urdf: include_str!("../../config/panda.urdf"),
    tcp_link: "panda_hand_tcp",
    ready_q_rad: [
        0.0,
        -FRAC_PI_4,
        0.0,
        -3.0 * FRAC_PI_4,
        0.0,
        FRAC_PI_2,
        FRAC_PI_4,
    ],
};

#[cfg(test)]
mod tests {
    use super::*;
    use shm_types::ARM_ENVELOPE;

    #[test]
    fn the_wire_accepts_every_state_the_panda_can_be_in() {
        let (l, e) = (&PANDA.limits, &ARM_ENVELOPE);
        for i in 0..crate::DOF {
            assert!(e.q_min_rad[i] <= l.q_min_rad[i] && l.q_max_rad[i] <= e.q_max_rad[i]);
            assert!(l.dq_max_rad_per_s[i] <= e.dq_max_rad_per_s[i]);
            assert!(l.tau_max_nm[i] <= e.tau_max_nm[i]);
        }
    }

    #[test]
    fn the_ready_pose_lies_within_the_limits_and_the_chain_loads() {
        let l = &PANDA.limits;
        for (i, q) in PANDA.ready_q_rad.iter().enumerate() {
            assert!(
                l.q_min_rad[i] < *q && *q < l.q_max_rad[i],
                "joint {}",
                i + 1
            );
        }
        PANDA.chain().unwrap();
    }

    #[test]
    fn the_hand_spec_is_the_urdfs_hand() {
        // The flange is panda_link8: the URDF's TCP seen from it is the spec's F_T_EE.
        let flange = crate::ArmChain::from_urdf_str(PANDA.urdf, "panda_link8").unwrap();
        let tcp = PANDA.chain().unwrap();
        let in_flange = flange.tcp.inverse() * tcp.tcp;
        let spec = PANDA.hand.tcp_in_flange();
        assert!((in_flange.translation.vector - spec.translation.vector).norm() < 1e-12);
        assert!(in_flange.rotation.angle_to(&spec.rotation) < 1e-12);
        // The hand's x axis is the flange's turned -45 degrees: a flange x point lies at
        // (+h, +h) in the TCP frame.
        let p = PANDA.hand.flange_to_tcp([0.1, 0.0, 0.1034]);
        let h = 0.1 * core::f64::consts::FRAC_1_SQRT_2;
        assert!(
            (p - nalgebra::Vector3::new(h, h, 0.0)).norm() < 1e-12,
            "{p}"
        );
    }

    #[test]
    fn flange_and_tcp_points_convert_both_ways() {
        let hand = &PANDA.hand;
        let p = [0.01, -0.02, 0.15];
        let back = hand.tcp_to_flange(&hand.flange_to_tcp(p));
        for k in 0..3 {
            assert!((back[k] - p[k]).abs() < 1e-12);
        }
        // The TCP origin is the flange point 0.1034 m along z.
        assert!(hand.flange_to_tcp([0.0, 0.0, 0.1034]).norm() < 1e-12);
        assert!(hand.flange_load(0.0, p).is_none());
        // F_T_EE maps a TCP point to the flange frame as tcp_to_flange does.
        let in_tcp = nalgebra::Point3::new(0.01, 0.02, 0.03);
        let mapped = hand.tcp_in_flange() * in_tcp;
        let expected = hand.tcp_to_flange(&in_tcp.coords);
        for k in 0..3 {
            assert!((mapped[k] - expected[k]).abs() < 1e-12);
        }
    }
}
