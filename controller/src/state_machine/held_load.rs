//! The object in the hand, as a load on the arm.
//!
//! Nobody knows an object's mass beforehand (perception measures shapes), so it is weighed: the
//! arm holds still with the hand empty at the pre-grasp (the tare: what the arm's model of
//! itself leaves over there, a real Panda's gravity model being off by a newton-metre or two),
//! and again after the lift; the torques beyond the tare, averaged, are the object's weight
//! through the arm's Jacobian. A weighing that is not clean (the arm moved, the torques are not
//! a weight at the TCP, more than the rated payload, an upward pull) ends the motion rather than
//! hand the arm a wrong load.
//!
//! From then on the weight is part of the model: the external-torque estimate no longer counts
//! it as a push, the impedance law carries it as feedforward until the arm carries it itself, and
//! an arm that compensates loads (a Panda, told through FCI's `set_load`) is given it at the next
//! rest point, the plan waiting there until the arm has taken it. The load is dropped when the
//! hand reports that it holds nothing any more (opened, or the object slipped out).
//!
//! Convention: a load is a point mass at the TCP origin (the object's centre between the
//! fingers), [`Payload::com_in_tcp`] zero; its gravity torques are the ones that hold it
//! ([`ArmDynamics::payload_gravity`]).

use nalgebra::Vector3;
use robot_model::{ArmDynamics, DOF, Payload};

/// Lighter than this, kg, an estimate is no load (sensor noise, friction): nothing changes.
pub const MIN_LOAD_KG: f64 = 0.02;
/// The Panda's rated payload, kg.
pub const MAX_LOAD_KG: f64 = 3.0;
/// Largest joint torque a clean weighing leaves unexplained, Nm: more is a hand touching
/// something or an object hanging far off the TCP.
pub const MAX_RESIDUAL_NM: f64 = 1.0;
/// Fastest any joint may move during a weighing window, rad/s: a can swinging between the
/// fingers keeps the wrist moving at up to 0.1 rad/s without changing what the mean torques
/// say (its inertial torques are hundredths of a newton-metre and average out); an arm pushed
/// or guided moves faster.
pub const MAX_WEIGHING_VELOCITY_RAD_PER_S: f64 = 0.2;
/// How far the fingers must have moved from where they held the object, m, with the hand
/// saying it holds nothing, for the object to count as let go (a soft object squeezed out of
/// the grasp window, still between the fingers, is not).
pub const RELEASE_WIDTH_CHANGE_M: f64 = 0.005;
/// States in a row that must say so (a single state that drops the grasp bit is no release;
/// a hand that is not heard never releases).
pub const RELEASE_STATES: u32 = 20;
/// How long a plan waits for the arm to take a new load before it gives up, s (the time the
/// plan is polled; a blocking `set_load` is not counted, see the FCI backend).
pub const LOAD_TAKE_TIMEOUT_S: f64 = 2.0;

/// A load the arm has not taken yet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadChange {
    /// Counts the changes since start.
    pub generation: u64,
    /// The load now held (None: nothing).
    pub load: Option<Payload>,
}

/// What the hand holds, and what the arm has been told.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldLoad {
    held: Option<Payload>,
    /// The finger distance when the load was weighed, m.
    width_m: f64,
    /// States in a row that said the hand let go.
    letting_go: u32,
    generation: u64,
    taken: u64,
    /// The load the arm compensates itself (only an arm that takes loads).
    carried_by_arm: Option<Payload>,
    arm_takes_loads: bool,
}

impl HeldLoad {
    /// Nothing held. `arm_takes_loads`: the arm compensates loads itself and must be told of
    /// each (otherwise a change is taken the moment it is made, and the controller carries the
    /// load alone).
    pub fn new(arm_takes_loads: bool) -> Self {
        Self {
            held: None,
            width_m: 0.0,
            letting_go: 0,
            generation: 0,
            taken: 0,
            carried_by_arm: None,
            arm_takes_loads,
        }
    }

    /// The load held now.
    pub fn held(&self) -> Option<Payload> {
        self.held
    }

    /// The change the arm has yet to take, if any.
    pub fn pending(&self) -> Option<LoadChange> {
        (self.taken != self.generation).then_some(LoadChange {
            generation: self.generation,
            load: self.held,
        })
    }

    /// The arm has taken `change` (one older than the newest leaves that one pending).
    pub fn taken(&mut self, change: LoadChange) {
        if change.generation <= self.generation && change.generation >= self.taken {
            self.taken = change.generation;
            self.carried_by_arm = change.load;
        }
    }

    /// Holds `load` from now on, between fingers `width_m` apart (m).
    pub(crate) fn hold(&mut self, load: Option<Payload>, width_m: f64) {
        self.width_m = width_m;
        self.letting_go = 0;
        self.set(load);
    }

    /// Takes in the hand's state (`grasped` as in [`shm_types::ArmState::grasped`], the finger
    /// distance in m): the load dropped, once the hand has said it holds nothing, with the
    /// fingers moved from where they held it, for [`RELEASE_STATES`] states in a row.
    pub(crate) fn note_hand(&mut self, grasped: u8, width_m: f64) -> Option<Payload> {
        let held = self.held?;
        let let_go = grasped == 0 && (width_m - self.width_m).abs() > RELEASE_WIDTH_CHANGE_M;
        self.letting_go = if let_go { self.letting_go + 1 } else { 0 };
        if self.letting_go < RELEASE_STATES {
            return None;
        }
        self.hold(None, width_m);
        Some(held)
    }

    /// Holds `load` from now on.
    fn set(&mut self, load: Option<Payload>) {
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
        gravity_of(model, self.held.as_ref(), q)
    }

    /// The torques (Nm) the controller adds to carry the load at `q` (rad): its weight less
    /// what the arm carries itself.
    pub fn feedforward(&self, model: &ArmDynamics, q: &[f64; DOF]) -> [f64; DOF] {
        let held = self.gravity(model, q);
        let by_arm = gravity_of(model, self.carried_by_arm.as_ref(), q);
        core::array::from_fn(|i| held[i] - by_arm[i])
    }
}

fn gravity_of(model: &ArmDynamics, load: Option<&Payload>, q: &[f64; DOF]) -> [f64; DOF] {
    load.map_or([0.0; DOF], |p| model.payload_gravity(q, p))
}

/// A load identified from holding torques.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadEstimate {
    /// Mass, kg (least squares; negative when something pulls the hand up).
    pub mass_kg: f64,
    /// Largest joint torque the point mass does not explain, Nm: large when the hand touches
    /// something or the object hangs far off the TCP.
    pub residual_nm: f64,
}

/// What a weighing of the object says.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Weighing {
    /// A clean weighing: hold `Some` load from now on (None: lighter than [`MIN_LOAD_KG`]).
    Load(Option<Payload>),
    /// Not a weight at the TCP the arm may carry: the arm moved, the residual exceeds
    /// [`MAX_RESIDUAL_NM`], or the mass is beyond the rated payload or pulls up.
    Unclear,
}

impl LoadEstimate {
    /// What the estimate says, the arm having been `still` through the window.
    pub fn weighing(&self, still: bool) -> Weighing {
        let m = self.mass_kg;
        if !still
            || self.residual_nm > MAX_RESIDUAL_NM
            || !(-MIN_LOAD_KG..=MAX_LOAD_KG).contains(&m)
        {
            return Weighing::Unclear;
        }
        Weighing::Load((m >= MIN_LOAD_KG).then_some(Payload {
            mass: m,
            com_in_tcp: Vector3::zeros(),
        }))
    }
}

/// The means over a weighing window: joint torques and positions, and the fastest joint.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct WeighingWindow {
    tau_sum: [f64; DOF],
    q_sum: [f64; DOF],
    fastest_rad_per_s: f64,
    samples: u32,
}

impl WeighingWindow {
    /// Adds one state's measured joint torques (Nm, gravity of the arm excluded), positions
    /// (rad) and velocities (rad/s).
    pub(crate) fn add(&mut self, tau_nm: &[f64; DOF], q: &[f64; DOF], dq: &[f64; DOF]) {
        for i in 0..DOF {
            self.tau_sum[i] += tau_nm[i];
            self.q_sum[i] += q[i];
            self.fastest_rad_per_s = self.fastest_rad_per_s.max(dq[i].abs());
        }
        self.samples += 1;
    }

    /// Whether no joint moved faster than [`MAX_WEIGHING_VELOCITY_RAD_PER_S`], and some
    /// state was seen.
    pub(crate) fn still(&self) -> bool {
        self.samples > 0 && self.fastest_rad_per_s <= MAX_WEIGHING_VELOCITY_RAD_PER_S
    }

    /// The fastest joint velocity seen in the window, rad/s.
    pub(crate) fn fastest_rad_per_s(&self) -> f64 {
        self.fastest_rad_per_s
    }

    /// The mean joint torques, Nm; None without samples.
    pub(crate) fn mean_tau(&self) -> Option<[f64; DOF]> {
        let n = f64::from(self.samples);
        (self.samples > 0).then(|| core::array::from_fn(|i| self.tau_sum[i] / n))
    }

    /// The load whose weight best explains the mean torque beyond `tare_nm`, at the mean
    /// measured configuration; None without samples.
    pub(crate) fn estimate(
        &self,
        model: &ArmDynamics,
        tare_nm: &[f64; DOF],
    ) -> Option<LoadEstimate> {
        let tau = self.mean_tau()?;
        let n = f64::from(self.samples);
        let q: [f64; DOF] = core::array::from_fn(|i| self.q_sum[i] / n);
        let holding: [f64; DOF] = core::array::from_fn(|i| tau[i] - tare_nm[i]);
        Some(identify(model, &q, &holding))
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
mod tests;
