//! The Franka Hand's command set on top of any pair of finger drives: `move`, `grasp`, `stop`
//! and `homing`, with the real grasp rule (the fingers stop within
//! (width - eps_inner, width + eps_outer)) and `is_grasped` held only while that stays true.

use robot_model::PANDA;
use shm_types::{GripperAction, GripperCommand};

/// Two fingers that can be driven: the engine's servos, or a kinematic stand-in.
pub trait FingerDrive {
    /// Drives the fingers towards a distance of `width_m` (m) at `speed_m_per_s` (m/s, the
    /// rate of the distance) with at most `force_n` (N) of squeeze.
    fn drive_fingers(&mut self, width_m: f64, speed_m_per_s: f64, force_n: f64);
    /// Distance between the fingers, m.
    fn finger_width_m(&self) -> f64;
}

/// Force with which `move` and `homing` drive the fingers and an idle hand holds them, N (they
/// are not force-controlled; this only lets them stall on an obstacle instead of crushing it).
const MOVE_FORCE_N: f64 = 70.0;
/// The fingers count as stopped when their distance changes less than this over
/// [`STALL_S`], m.
const STALL_M: f64 = 5e-5;
/// See [`STALL_M`], s.
const STALL_S: f64 = 0.05;
/// A `move` has arrived within this of its goal, m.
const ARRIVED_M: f64 = 5e-4;
/// Default speed when a command's is not positive, m/s.
const DEFAULT_SPEED_M_PER_S: f64 = 0.1;
/// The hand's speed and force limits, m/s and N.
const MAX_SPEED_M_PER_S: f64 = 0.2;
const MAX_FORCE_N: f64 = 140.0;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Task {
    /// Holding the distance it stopped at.
    Idle { width_m: f64 },
    /// `move` or `homing`.
    Moving { goal_m: f64, speed_m_per_s: f64 },
    /// Closing on an object.
    Grasping {
        width_m: f64,
        epsilon_inner_m: f64,
        epsilon_outer_m: f64,
        speed_m_per_s: f64,
        force_n: f64,
    },
    /// Squeezing what it grasped; `is_grasped` while the distance stays in the bounds.
    Holding {
        min_m: f64,
        max_m: f64,
        force_n: f64,
    },
}

/// The hand's state machine; [`FrankaHand::step`] runs once a control cycle.
#[derive(Debug, Clone)]
pub struct FrankaHand {
    task: Task,
    /// Distance when [`Self::stall_timer_s`] started counting, m.
    stall_from_m: f64,
    stall_timer_s: f64,
    grasped: bool,
    /// Result of the last finished command: true for success.
    last_ok: Option<bool>,
}

impl FrankaHand {
    /// A hand holding its fingers at `width_m`.
    pub fn new(width_m: f64) -> Self {
        Self {
            task: Task::Idle { width_m },
            stall_from_m: width_m,
            stall_timer_s: 0.0,
            grasped: false,
            last_ok: None,
        }
    }

    /// Starts a command (it replaces any running one). An unknown action is ignored.
    pub fn command(&mut self, c: &GripperCommand, width_now_m: f64) {
        let speed = if c.speed_m_per_s > 0.0 && c.speed_m_per_s.is_finite() {
            c.speed_m_per_s.min(MAX_SPEED_M_PER_S)
        } else {
            DEFAULT_SPEED_M_PER_S
        };
        let width = if c.width_m.is_finite() {
            c.width_m.clamp(0.0, PANDA.hand.max_width_m)
        } else {
            width_now_m
        };
        let eps = |e: f64| if e.is_finite() { e.max(0.0) } else { 0.0 };
        let task = match c.action() {
            Ok(GripperAction::Move) => Task::Moving {
                goal_m: width,
                speed_m_per_s: speed,
            },
            Ok(GripperAction::Homing) => Task::Moving {
                goal_m: PANDA.hand.max_width_m,
                speed_m_per_s: DEFAULT_SPEED_M_PER_S,
            },
            Ok(GripperAction::Grasp) => Task::Grasping {
                width_m: width,
                epsilon_inner_m: eps(c.epsilon_inner_m),
                epsilon_outer_m: eps(c.epsilon_outer_m),
                speed_m_per_s: speed,
                force_n: if c.force_n.is_finite() {
                    c.force_n.clamp(0.0, MAX_FORCE_N)
                } else {
                    0.0
                },
            },
            Ok(GripperAction::Stop) => Task::Idle {
                width_m: width_now_m,
            },
            Err(_) => return,
        };
        self.task = task;
        self.grasped = false;
        self.last_ok = None;
        self.stall_from_m = width_now_m;
        self.stall_timer_s = 0.0;
    }

    /// One cycle of `dt_s`: drives the fingers and judges what they did.
    pub fn step(&mut self, fingers: &mut impl FingerDrive, dt_s: f64) {
        let w = fingers.finger_width_m();
        let stalled = self.stalled(w, dt_s);
        match self.task {
            // Held where they stopped, as the Hand's drives do: free fingers would slide.
            Task::Idle { width_m } => {
                fingers.drive_fingers(width_m, DEFAULT_SPEED_M_PER_S, MOVE_FORCE_N)
            }
            Task::Moving {
                goal_m,
                speed_m_per_s,
            } => {
                fingers.drive_fingers(goal_m, speed_m_per_s, MOVE_FORCE_N);
                let arrived = (w - goal_m).abs() < ARRIVED_M;
                if arrived || stalled {
                    self.last_ok = Some(arrived);
                    self.task = Task::Idle { width_m: w };
                }
            }
            Task::Grasping {
                width_m,
                epsilon_inner_m,
                epsilon_outer_m,
                speed_m_per_s,
                force_n,
            } => {
                fingers.drive_fingers(0.0, speed_m_per_s, force_n);
                if stalled {
                    let (min_m, max_m) = (width_m - epsilon_inner_m, width_m + epsilon_outer_m);
                    let ok = w > min_m && w < max_m;
                    self.last_ok = Some(ok);
                    self.grasped = ok;
                    self.task = if ok {
                        Task::Holding {
                            min_m,
                            max_m,
                            force_n,
                        }
                    } else {
                        Task::Idle { width_m: w }
                    };
                }
            }
            Task::Holding {
                min_m,
                max_m,
                force_n,
            } => {
                fingers.drive_fingers(0.0, DEFAULT_SPEED_M_PER_S, force_n);
                self.grasped = w > min_m && w < max_m;
            }
        }
    }

    /// Whether the distance has stopped changing (for [`STALL_S`]).
    fn stalled(&mut self, w: f64, dt_s: f64) -> bool {
        if (w - self.stall_from_m).abs() > STALL_M {
            self.stall_from_m = w;
            self.stall_timer_s = 0.0;
            return false;
        }
        self.stall_timer_s += dt_s;
        self.stall_timer_s >= STALL_S
    }

    /// Whether the hand holds an object by the grasp rule.
    pub fn is_grasped(&self) -> bool {
        self.grasped
    }

    /// Whether the fingers are closing on an object or holding one (a grasp, running or
    /// succeeded): what pushes back on them then is the object they squeeze.
    pub fn is_closing_on_something(&self) -> bool {
        matches!(self.task, Task::Grasping { .. } | Task::Holding { .. })
    }

    /// Whether a command is still running.
    pub fn is_busy(&self) -> bool {
        matches!(self.task, Task::Moving { .. } | Task::Grasping { .. })
    }

    /// The last finished command's result (true: success), None while one runs.
    pub fn last_result(&self) -> Option<bool> {
        self.last_ok
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fingers that move at the commanded speed and stop on an object `object_m` wide.
    struct Ideal {
        width_m: f64,
        object_m: Option<f64>,
    }

    impl FingerDrive for Ideal {
        fn drive_fingers(&mut self, width_m: f64, speed_m_per_s: f64, _force_n: f64) {
            let step = speed_m_per_s * 1e-3;
            let mut w = self.width_m + (width_m - self.width_m).clamp(-step, step);
            if let Some(o) = self.object_m
                && self.width_m >= o
            {
                w = w.max(o);
            }
            self.width_m = w;
        }
        fn finger_width_m(&self) -> f64 {
            self.width_m
        }
    }

    fn run(hand: &mut FrankaHand, fingers: &mut Ideal, cycles: usize) {
        for _ in 0..cycles {
            hand.step(fingers, 1e-3);
        }
    }

    fn grasp(width_m: f64) -> GripperCommand {
        GripperCommand {
            action: GripperAction::Grasp as u8,
            width_m,
            ..Default::default()
        }
    }

    #[test]
    fn a_grasp_succeeds_only_within_the_tolerances() {
        for (object, asked, ok) in [
            (Some(0.05), 0.05, true),
            (Some(0.05), 0.054, true),
            (Some(0.05), 0.056, false),
            (Some(0.05), 0.044, false),
            (None, 0.05, false),
        ] {
            let mut f = Ideal {
                width_m: 0.08,
                object_m: object,
            };
            let mut hand = FrankaHand::new(0.08);
            hand.command(&grasp(asked), f.width_m);
            assert!(hand.is_busy());
            run(&mut hand, &mut f, 1000);
            assert!(!hand.is_busy());
            assert_eq!(hand.last_result(), Some(ok), "{object:?} asked {asked}");
            assert_eq!(hand.is_grasped(), ok);
        }
    }

    #[test]
    fn an_object_that_slips_out_is_no_longer_grasped() {
        let mut f = Ideal {
            width_m: 0.08,
            object_m: Some(0.05),
        };
        let mut hand = FrankaHand::new(0.08);
        hand.command(&grasp(0.05), f.width_m);
        run(&mut hand, &mut f, 600);
        assert!(hand.is_grasped());
        f.object_m = None;
        run(&mut hand, &mut f, 200);
        assert!(!hand.is_grasped());
    }

    #[test]
    fn move_homing_and_stop() {
        let mut f = Ideal {
            width_m: 0.0,
            object_m: None,
        };
        let mut hand = FrankaHand::new(0.0);
        let move_to = GripperCommand {
            action: GripperAction::Move as u8,
            width_m: 0.03,
            speed_m_per_s: 0.05,
            ..Default::default()
        };
        hand.command(&move_to, f.width_m);
        run(&mut hand, &mut f, 300);
        // 0.05 m/s for 0.3 s: 1.5 cm of the 3.
        assert!((f.width_m - 0.015).abs() < 1e-3, "{}", f.width_m);
        hand.command(
            &GripperCommand {
                action: GripperAction::Stop as u8,
                ..Default::default()
            },
            f.width_m,
        );
        let stopped = f.width_m;
        run(&mut hand, &mut f, 300);
        assert!((f.width_m - stopped).abs() < 1e-9);
        assert!(!hand.is_busy());
        hand.command(
            &GripperCommand {
                action: GripperAction::Homing as u8,
                ..Default::default()
            },
            f.width_m,
        );
        run(&mut hand, &mut f, 1000);
        assert!((f.width_m - PANDA.hand.max_width_m).abs() < ARRIVED_M);
        assert_eq!(hand.last_result(), Some(true));
    }
}
