//! The physics under the fake arm: rapier3d by default, the controller's own model as a named
//! option (`[sim] arm_engine = "model"`).

use crate::hand::FingerDrive;
use crate::model_arm::ModelArm;
use crate::rapier_arm::RapierArm;
use crate::rapier_scene::ObjectPose;
use shm_types::N_JOINTS;

/// One of the two engines.
pub enum ArmEngine {
    /// rapier3d with the URDF, the table and the scene's objects as rigid bodies.
    Rapier(Box<RapierArm>),
    /// The controller's rigid-body model with kinematic fingers; objects do not move.
    Model(Box<ModelArm>),
}

impl core::fmt::Debug for ArmEngine {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

impl ArmEngine {
    /// "rapier" or "model".
    pub fn name(&self) -> &'static str {
        match self {
            ArmEngine::Rapier(_) => "rapier",
            ArmEngine::Model(_) => "model",
        }
    }

    /// Joint positions, rad.
    pub fn q(&self) -> [f64; N_JOINTS] {
        match self {
            ArmEngine::Rapier(a) => a.q(),
            ArmEngine::Model(a) => a.q(),
        }
    }

    /// Joint velocities, rad/s.
    pub fn dq(&self) -> [f64; N_JOINTS] {
        match self {
            ArmEngine::Rapier(a) => a.dq(),
            ArmEngine::Model(a) => a.dq(),
        }
    }

    /// One step of `dt_s` (the rapier engine's is fixed at 1 ms) under the joint torques `tau`
    /// (Nm, gravity excluded; friction is the engine's). False when the model engine's mass
    /// matrix failed.
    pub fn step(&mut self, tau: &[f64; N_JOINTS], dt_s: f64) -> bool {
        match self {
            ArmEngine::Rapier(a) => {
                a.step(tau);
                true
            }
            ArmEngine::Model(a) => a.step(tau, dt_s),
        }
    }

    /// One step with the brakes on: the joints do not move.
    pub fn step_braked(&mut self) {
        match self {
            ArmEngine::Rapier(a) => a.step_braked(),
            ArmEngine::Model(a) => a.brake(),
        }
    }

    /// Stops the joints where they are, without stepping (the brakes engage).
    pub fn halt(&mut self) {
        match self {
            ArmEngine::Rapier(a) => a.halt(),
            ArmEngine::Model(a) => a.brake(),
        }
    }

    /// Clamps a model-engine joint that passed its limit back onto it (rapier's joints have
    /// their limits built in).
    pub fn clamp_q(&mut self, min: &[f64; N_JOINTS], max: &[f64; N_JOINTS]) {
        if let ArmEngine::Model(a) = self {
            let q = a.q();
            a.set_q(core::array::from_fn(|i| q[i].clamp(min[i], max[i])));
        }
    }

    /// External force on the arm during the last step, N: what the collision reflex watches
    /// (arm on table, links on objects, and with `fingers` the objects' net push on the
    /// fingers; a hand closing on an object feels its reaction, which is no collision).
    pub fn collision_force_n(&self, fingers: bool) -> f64 {
        match self {
            ArmEngine::Rapier(a) => {
                let f = a.contact_forces();
                f.collision_n + if fingers { f.fingers_net_n } else { 0.0 }
            }
            ArmEngine::Model(a) => a.table_force_n(),
        }
    }

    /// The scene objects' masses, ground-truth id and kg (none in the model engine, whose
    /// objects are obstacles without mass).
    pub fn object_masses_kg(&self) -> Vec<(u32, f64)> {
        match self {
            ArmEngine::Rapier(a) => a.object_masses_kg().collect(),
            ArmEngine::Model(_) => Vec::new(),
        }
    }

    /// The scene objects' poses (none in the model engine, whose objects never move).
    pub fn object_poses(&self, out: &mut Vec<ObjectPose>) {
        out.clear();
        if let ArmEngine::Rapier(a) = self {
            out.extend(a.object_poses());
        }
    }
}

impl FingerDrive for ArmEngine {
    fn drive_fingers(&mut self, width_m: f64, speed_m_per_s: f64, force_n: f64) {
        match self {
            ArmEngine::Rapier(a) => a.command_fingers(width_m, speed_m_per_s, force_n),
            ArmEngine::Model(a) => a.drive_fingers(width_m, speed_m_per_s, force_n),
        }
    }

    fn finger_width_m(&self) -> f64 {
        match self {
            ArmEngine::Rapier(a) => a.finger_width_m(),
            ArmEngine::Model(a) => a.finger_width_m(),
        }
    }
}
