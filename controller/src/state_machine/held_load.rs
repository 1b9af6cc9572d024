//! The object in the hand, as a load on the arm.
//!
//! Nobody knows an object's mass beforehand (perception measures shapes), so it is identified:
//! after a grasp's lift the arm holds still, and the joint torques that hold it there, averaged,
//! are the object's weight through the arm's Jacobian. From then on the weight is part of the
//! model: the external-torque estimate no longer counts it as a push, and an arm that
//! compensates loads itself (a Panda, told through FCI's `set_load`) is given it, the plan
//! waiting at a rest point until the arm has taken it. Opening the fingers drops it.
//!
//! Convention: a load is a point mass at the TCP origin (the object's centre between the
//! fingers), [`Payload::com_in_tcp`] zero; its gravity torques are the ones that hold it
//! ([`ArmDynamics::payload_gravity`]).

use crate::model::{ArmDynamics, DOF, Payload};
use nalgebra::Vector3;

/// Lighter than this, kg, an estimate is noise (sensor offsets, friction), not a load.
pub const MIN_LOAD_KG: f64 = 0.02;
/// The Panda's rated payload, kg: a heavier estimate is not taken as a load (and is logged).
pub const MAX_LOAD_KG: f64 = 3.0;
/// How long a plan waits for the arm to take a new load before it gives up, s.
pub const LOAD_TAKE_TIMEOUT_S: f64 = 2.0;

/// A load the arm has not taken yet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadChange {
    /// Counts the changes since start; [`HeldLoad::taken`] names the one taken.
    pub generation: u64,
    /// The load now held (None: nothing).
    pub load: Option<Payload>,
}

/// What the hand holds, and whether the arm has been told.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldLoad {
    held: Option<Payload>,
    generation: u64,
    taken: u64,
    arm_takes_loads: bool,
}

impl HeldLoad {
    /// Nothing held. `arm_takes_loads`: the arm compensates loads itself and must be told of
    /// each (otherwise a change is taken the moment it is made).
    pub fn new(arm_takes_loads: bool) -> Self {
        Self {
            held: None,
            generation: 0,
            taken: 0,
            arm_takes_loads,
        }
    }

    /// The load held now.
    pub fn held(&self) -> Option<Payload> {
        self.held
    }

    /// Whether the arm must be told of each load.
    pub fn arm_takes_loads(&self) -> bool {
        self.arm_takes_loads
    }

    /// The change the arm has yet to take, if any.
    pub fn pending(&self) -> Option<LoadChange> {
        (self.taken != self.generation).then_some(LoadChange {
            generation: self.generation,
            load: self.held,
        })
    }

    /// The arm has taken the change counted `generation` (an older one changes nothing).
    pub fn taken(&mut self, generation: u64) {
        if generation <= self.generation {
            self.taken = self.taken.max(generation);
        }
    }

    /// Holds `load` from now on.
    pub(crate) fn set(&mut self, load: Option<Payload>) {
        if self.held == load {
            return;
        }
        self.held = load;
        self.generation += 1;
        if !self.arm_takes_loads {
            self.taken = self.generation;
        }
    }

    /// The torques (Nm) that hold the load at `q` (rad); zero when nothing is held.
    pub fn gravity(&self, model: &ArmDynamics, q: &[f64; DOF]) -> [f64; DOF] {
        self.held
            .map_or([0.0; DOF], |p| model.payload_gravity(q, &p))
    }
}

/// A load identified from holding torques.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadEstimate {
    /// Mass, kg (least squares; may be negative when something pushes the hand up).
    pub mass_kg: f64,
    /// Largest joint torque the point mass does not explain, Nm: large when the hand touches
    /// something or the object hangs far off the TCP.
    pub residual_nm: f64,
}

impl LoadEstimate {
    /// The load to hold, if the estimate is one: at least [`MIN_LOAD_KG`], at most
    /// [`MAX_LOAD_KG`].
    pub fn load(&self) -> Option<Payload> {
        (MIN_LOAD_KG..=MAX_LOAD_KG)
            .contains(&self.mass_kg)
            .then_some(Payload {
                mass: self.mass_kg,
                com_in_tcp: Vector3::zeros(),
            })
    }
}

/// The mean of the joint torques over the identification window.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct LoadIdentification {
    sum: [f64; DOF],
    samples: u32,
}

impl LoadIdentification {
    /// Adds one state's measured joint torques (Nm, gravity of the arm excluded).
    pub(crate) fn add(&mut self, tau_nm: &[f64; DOF]) {
        for (s, t) in self.sum.iter_mut().zip(tau_nm) {
            *s += t;
        }
        self.samples += 1;
    }

    /// The load whose weight best explains the mean torque at `q` (rad); None without samples.
    pub(crate) fn estimate(&self, model: &ArmDynamics, q: &[f64; DOF]) -> Option<LoadEstimate> {
        if self.samples == 0 {
            return None;
        }
        let n = f64::from(self.samples);
        let mean: [f64; DOF] = core::array::from_fn(|i| self.sum[i] / n);
        Some(identify(model, q, &mean))
    }
}

/// The point mass at the TCP whose holding torques at `q` (rad) are nearest (least squares)
/// to `holding_nm`, the joint torques (gravity of the arm excluded) that hold the arm still.
pub fn identify(model: &ArmDynamics, q: &[f64; DOF], holding_nm: &[f64; DOF]) -> LoadEstimate {
    let unit = Payload {
        mass: 1.0,
        com_in_tcp: Vector3::zeros(),
    };
    let per_kg = model.payload_gravity(q, &unit);
    let norm: f64 = per_kg.iter().map(|g| g * g).sum();
    let mass_kg = if norm > 0.0 {
        per_kg
            .iter()
            .zip(holding_nm)
            .map(|(g, t)| g * t)
            .sum::<f64>()
            / norm
    } else {
        0.0
    };
    let residual_nm = (0..DOF)
        .map(|i| (holding_nm[i] - mass_kg * per_kg[i]).abs())
        .fold(0.0, f64::max);
    LoadEstimate {
        mass_kg,
        residual_nm,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{READY_Q, panda};

    fn model() -> ArmDynamics {
        ArmDynamics::new(panda().unwrap())
    }

    #[test]
    fn the_weight_of_a_held_mass_is_identified_from_its_holding_torques() {
        let m = model();
        let q = [0.3, 0.1, -0.2, -1.8, 0.1, 1.9, 0.6];
        let load = Payload {
            mass: 0.42,
            com_in_tcp: Vector3::zeros(),
        };
        let mut window = LoadIdentification::default();
        assert_eq!(window.estimate(&m, &q), None);
        let holding = m.payload_gravity(&q, &load);
        for k in 0..250 {
            // Zero-mean sensor noise of 0.05 Nm.
            let noise = if k % 2 == 0 { 0.05 } else { -0.05 };
            window.add(&core::array::from_fn(|i| holding[i] + noise));
        }
        let e = window.estimate(&m, &q).unwrap();
        assert!((e.mass_kg - 0.42).abs() < 1e-9, "{e:?}");
        assert!(e.residual_nm < 1e-9, "{e:?}");
        assert_eq!(e.load().unwrap().mass, e.mass_kg);
    }

    #[test]
    fn noise_a_push_up_and_more_than_the_rated_payload_are_no_load() {
        let m = model();
        let per_kg = m.payload_gravity(
            &READY_Q,
            &Payload {
                mass: 1.0,
                com_in_tcp: Vector3::zeros(),
            },
        );
        for (mass, load) in [(0.01, false), (-0.3, false), (3.5, false), (2.9, true)] {
            let holding: [f64; DOF] = core::array::from_fn(|i| mass * per_kg[i]);
            let e = identify(&m, &READY_Q, &holding);
            assert!((e.mass_kg - mass).abs() < 1e-9);
            assert_eq!(e.load().is_some(), load, "{mass} kg");
        }
        // A torque no weight at the TCP explains (joint 7 turns the hand about the vertical).
        let mut twist = [0.0; DOF];
        twist[6] = 1.0;
        let e = identify(&m, &READY_Q, &twist);
        assert!(
            e.mass_kg.abs() < 0.01 && (e.residual_nm - 1.0).abs() < 0.01,
            "{e:?}"
        );
    }

    #[test]
    fn an_arm_that_takes_loads_has_each_change_pending_until_it_takes_it() {
        let payload = Payload {
            mass: 0.3,
            com_in_tcp: Vector3::zeros(),
        };
        let load = Some(payload);
        let mut told = HeldLoad::new(true);
        assert_eq!(told.pending(), None);
        told.set(load);
        let change = told.pending().unwrap();
        assert_eq!(change.load, load);
        told.set(load);
        assert_eq!(told.pending(), Some(change), "the same load is no change");
        told.taken(change.generation + 1);
        assert_eq!(
            told.pending(),
            Some(change),
            "a generation not made is not taken"
        );
        told.taken(change.generation);
        assert_eq!(told.pending(), None);
        told.set(None);
        let dropped = told.pending().unwrap();
        told.taken(change.generation);
        assert_eq!(
            told.pending(),
            Some(dropped),
            "an older change taken is not the new one"
        );

        let mut untold = HeldLoad::new(false);
        untold.set(load);
        assert_eq!(untold.pending(), None);
        assert_eq!(untold.held(), load);
        let q = READY_Q;
        assert_eq!(
            untold.gravity(&model(), &q),
            model().payload_gravity(&q, &payload)
        );
        assert_eq!(HeldLoad::new(false).gravity(&model(), &q), [0.0; DOF]);
    }
}
