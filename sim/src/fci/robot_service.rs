//! The Panda's command service (TCP) and state stream (UDP), protocol version 5, as a client
//! like libfranka 0.9 or franka-rs sees them: Connect with its version check, Move for
//! external torque control answered twice (motion started, then how it ended), StopMove, the
//! setters and the automatic error recovery. One client at a time; a new connection replaces
//! the old one, as a restarted controller's does.

use super::framing::{FramingError, Layout, Request, Session};
use super::settings::RobotSettings;
use super::wire_state::{DecodedCommand, Modes, RobotMode, decode_command};
use std::net::{TcpListener, UdpSocket};

/// The protocol version served.
pub const VERSION: u16 = 5;

/// v5 command codes (libfranka-common `service_types.h`).
mod command {
    pub const CONNECT: u32 = 0;
    pub const MOVE: u32 = 1;
    pub const STOP_MOVE: u32 = 2;
    pub const GET_CARTESIAN_LIMIT: u32 = 3;
    pub const SET_COLLISION_BEHAVIOR: u32 = 4;
    pub const SET_JOINT_IMPEDANCE: u32 = 5;
    pub const SET_CARTESIAN_IMPEDANCE: u32 = 6;
    pub const SET_GUIDING_MODE: u32 = 7;
    pub const SET_EE_TO_K: u32 = 8;
    pub const SET_NE_TO_EE: u32 = 9;
    pub const SET_LOAD: u32 = 10;
    pub const SET_FILTERS: u32 = 11;
    pub const AUTOMATIC_ERROR_RECOVERY: u32 = 12;
    pub const LOAD_MODEL_LIBRARY: u32 = 13;
}

/// v5 Move statuses.
mod move_status {
    pub const SUCCESS: u8 = 0;
    pub const MOTION_STARTED: u8 = 1;
    pub const PREEMPTED: u8 = 2;
    pub const NOT_POSSIBLE: u8 = 3;
    pub const REFLEX_ABORTED: u8 = 6;
    pub const EMERGENCY_ABORTED: u8 = 7;
}

/// Where a hanging server stops answering ([`RobotService::stop_answering_at`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotHang {
    /// At the client's Connect.
    Connect,
    /// At a Move (the motion never starts).
    Move,
    /// When a motion finishes (its Move is never answered its end).
    FinishMotion,
    /// At a StopMove.
    StopMove,
    /// At set_collision_behavior.
    SetCollisionBehavior,
    /// At set_joint_impedance.
    SetJointImpedance,
    /// At set_load.
    SetLoad,
    /// At an automatic error recovery.
    AutomaticErrorRecovery,
}

impl RobotHang {
    /// The hang named `name` (as the controller names the calls: "set_load").
    pub fn named(name: &str) -> Option<Self> {
        Some(match name {
            "connect" => Self::Connect,
            "move" => Self::Move,
            "finish_motion" => Self::FinishMotion,
            "stop_move" => Self::StopMove,
            "set_collision_behavior" => Self::SetCollisionBehavior,
            "set_joint_impedance" => Self::SetJointImpedance,
            "set_load" => Self::SetLoad,
            "automatic_error_recovery" => Self::AutomaticErrorRecovery,
            _ => return None,
        })
    }

    /// The request that hangs the server, if it is a request.
    fn command(self) -> Option<u32> {
        Some(match self {
            Self::Connect => command::CONNECT,
            Self::Move => command::MOVE,
            Self::FinishMotion => return None,
            Self::StopMove => command::STOP_MOVE,
            Self::SetCollisionBehavior => command::SET_COLLISION_BEHAVIOR,
            Self::SetJointImpedance => command::SET_JOINT_IMPEDANCE,
            Self::SetLoad => command::SET_LOAD,
            Self::AutomaticErrorRecovery => command::AUTOMATIC_ERROR_RECOVERY,
        })
    }
}

/// The setters' (and GetCartesianLimit's) v5 status: the command is not possible now.
const SETTER_NOT_POSSIBLE: u8 = 1;

/// The payload size of each request, bytes (a request of any other size is refused).
fn payload_len(command: u32) -> Option<usize> {
    Some(match command {
        command::CONNECT => 4,
        command::MOVE => 56,
        command::STOP_MOVE | command::AUTOMATIC_ERROR_RECOVERY => 0,
        command::GET_CARTESIAN_LIMIT => 4,
        command::SET_COLLISION_BEHAVIOR => 416,
        command::SET_JOINT_IMPEDANCE => 56,
        command::SET_CARTESIAN_IMPEDANCE => 48,
        command::SET_GUIDING_MODE => 7,
        command::SET_EE_TO_K | command::SET_NE_TO_EE => 128,
        command::SET_LOAD => 104,
        command::SET_FILTERS => 40,
        command::LOAD_MODEL_LIBRARY => 2,
        _ => return None,
    })
}

/// What the service counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ServiceCounters {
    /// Connections accepted with the right version.
    pub connects: u64,
    /// Connects refused for their version.
    pub refused_versions: u64,
    /// Requests or datagrams refused for their size or code.
    pub refused_messages: u64,
    /// Motions started.
    pub motions: u64,
    /// Motions aborted by a reflex.
    pub reflex_aborts: u64,
}

/// What the arm must do after the requests of a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ArmActions {
    /// Clear the latched reflexes.
    pub recover: bool,
    /// Stop applying torques (the motion ended).
    pub release: bool,
    /// A motion started: the arm expects a command every cycle from the next one.
    pub start: bool,
}

/// The command service and the state stream.
pub struct RobotService {
    listener: TcpListener,
    udp: UdpSocket,
    session: Option<Session>,
    /// The id of the running Move, if one runs.
    motion: Option<u32>,
    /// The client that started the running motion is gone.
    orphaned: bool,
    reflex: bool,
    /// The user stop is pressed.
    user_stopped: bool,
    /// Flags of the last reflex (the state's `reflex_reason`).
    reflex_flags: u32,
    settings: RobotSettings,
    loads_kg: Vec<f64>,
    /// Refuse every set_load after the first.
    refuse_loads: bool,
    /// Where the server hangs, if it is to.
    hang_at: Option<RobotHang>,
    /// The server hangs: it reads requests and answers none (its state stream goes on).
    hung: bool,
    counters: ServiceCounters,
    datagram: [u8; 512],
}

impl RobotService {
    /// Listens on `listener` (TCP) and streams from `udp`.
    pub fn new(listener: TcpListener, udp: UdpSocket) -> std::io::Result<Self> {
        listener.set_nonblocking(true)?;
        udp.set_nonblocking(true)?;
        Ok(Self {
            listener,
            udp,
            session: None,
            motion: None,
            orphaned: false,
            reflex: false,
            user_stopped: false,
            reflex_flags: 0,
            settings: RobotSettings::default(),
            loads_kg: Vec::new(),
            refuse_loads: false,
            hang_at: None,
            hung: false,
            counters: ServiceCounters::default(),
            datagram: [0; 512],
        })
    }

    /// The modes the next state reports.
    pub fn modes(&self) -> Modes {
        Modes {
            robot: if self.user_stopped {
                RobotMode::UserStopped
            } else if self.reflex {
                RobotMode::Reflex
            } else if self.motion.is_some() {
                RobotMode::Move
            } else {
                RobotMode::Idle
            },
            torque_control: self.motion.is_some(),
        }
    }

    /// Flags of the last reflex.
    pub fn reflex_flags(&self) -> u32 {
        self.reflex_flags
    }

    /// Whether torques are applied (a Move runs).
    pub fn torque_control(&self) -> bool {
        self.motion.is_some()
    }

    /// Whether a motion runs whose client is still connected: the one motion a lockstep robot
    /// waits for commands in. A motion whose client is gone has no one to answer it; it goes on
    /// without commands until the robot's communication reflex ends it 21 cycles later, as a
    /// Panda's does (a client connected since did not start it, and does not command it).
    pub fn awaits_commands(&self) -> bool {
        self.motion.is_some() && !self.orphaned
    }

    /// Forgets the client; a motion it started runs on, orphaned.
    fn drop_client(&mut self) {
        self.session = None;
        self.orphaned |= self.motion.is_some();
    }

    /// What the client set.
    pub fn settings(&self) -> RobotSettings {
        self.settings
    }

    /// From now on every set_load after the first is refused, as by a robot that is not idle.
    pub fn refuse_loads_after_first(&mut self, refuse: bool) {
        self.refuse_loads = refuse;
    }

    /// From `hang` on, the server answers no request (of this client or any later one) while its
    /// state stream goes on: a robot whose kernel keeps the connections but whose server hangs.
    pub fn stop_answering_at(&mut self, hang: Option<RobotHang>) {
        self.hang_at = hang;
    }

    /// Whether the server has hung.
    pub fn hung(&self) -> bool {
        self.hung
    }

    /// Every load mass set since start, in order, kg.
    pub fn loads_kg(&self) -> &[f64] {
        &self.loads_kg
    }

    /// What the service counted.
    pub fn counters(&self) -> ServiceCounters {
        self.counters
    }

    /// Accepts a new client and serves the requests that have arrived.
    pub fn serve(&mut self) -> ArmActions {
        let mut actions = ArmActions::default();
        if let Ok((stream, peer)) = self.listener.accept() {
            match Session::new(stream, Layout::Robot) {
                Ok(session) => {
                    if self.session.is_some() {
                        tracing::info!(%peer, "a new client replaces the old one");
                        self.end_motion(None);
                        actions.release = true;
                    }
                    self.session = Some(session);
                }
                Err(e) => tracing::warn!(%peer, "cannot serve the client: {e}"),
            }
        }
        while let Some(session) = &mut self.session {
            match session.connection.next_request() {
                Ok(Some(request)) => {
                    let hangs = self.hang_at.and_then(RobotHang::command) == Some(request.command);
                    if hangs && !self.hung {
                        tracing::warn!(command = request.command, "the server hangs");
                        self.hung = true;
                    }
                    if !self.hung {
                        self.handle(request, &mut actions);
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    match e {
                        FramingError::Closed => tracing::info!("the client disconnected"),
                        e => {
                            self.counters.refused_messages += 1;
                            tracing::warn!("dropping the client: {e}");
                        }
                    }
                    self.drop_client();
                }
            }
        }
        actions
    }

    fn reply(&mut self, request: &Request, payload: &[u8]) {
        if let Some(s) = &mut self.session
            && let Err(e) = s.connection.reply(request.command, request.id, payload)
        {
            tracing::warn!("cannot reply: {e}");
            self.drop_client();
        }
    }

    fn handle(&mut self, request: Request, actions: &mut ArmActions) {
        let Some(expected) = payload_len(request.command) else {
            self.counters.refused_messages += 1;
            tracing::warn!(
                command = request.command,
                "unknown command; dropping the client"
            );
            self.drop_client();
            return;
        };
        if request.payload.len() != expected {
            self.counters.refused_messages += 1;
            tracing::warn!(
                command = request.command,
                bytes = request.payload.len(),
                expected,
                "a request of the wrong size; dropping the client"
            );
            self.drop_client();
            return;
        }
        let p = &request.payload;
        let f64_at = |i: usize| f64::from_le_bytes(p[i..i + 8].try_into().unwrap_or([0; 8]));
        let f64s = |start: usize, out: &mut [f64]| {
            for (k, o) in out.iter_mut().enumerate() {
                *o = f64_at(start + 8 * k);
            }
        };
        match request.command {
            command::CONNECT => self.connect(&request),
            command::MOVE => actions.start |= self.start_motion(&request),
            command::STOP_MOVE => {
                if self.motion.is_some() {
                    self.end_motion(Some(move_status::PREEMPTED));
                    actions.release = true;
                }
                self.reply(&request, &[0]);
            }
            command::AUTOMATIC_ERROR_RECOVERY => {
                let status = if self.motion.is_some() || self.user_stopped {
                    1
                } else {
                    0
                };
                if status == 0 && self.reflex {
                    self.reflex = false;
                    actions.recover = true;
                    tracing::info!("automatic error recovery");
                }
                self.reply(&request, &[status]);
            }
            command::GET_CARTESIAN_LIMIT => {
                let mut limit = [0u8; 154];
                limit[0] = 0;
                self.reply(&request, &limit);
            }
            command::LOAD_MODEL_LIBRARY => {
                // No model library to hand out: the client uses its own model.
                self.reply(&request, &[1]);
            }
            // A Panda takes its settings only while idle.
            setter
                if self.reflex
                    || self.user_stopped
                    || self.motion.is_some()
                    || (setter == command::SET_LOAD
                        && self.refuse_loads
                        && !self.loads_kg.is_empty()) =>
            {
                tracing::warn!(
                    command = request.command,
                    "a setter refused: the robot is not idle"
                );
                self.reply(&request, &[SETTER_NOT_POSSIBLE]);
            }
            setter => {
                match setter {
                    command::SET_COLLISION_BEHAVIOR => {
                        // Lower and upper, while accelerating and nominal: the upper nominal.
                        f64s(3 * 56, &mut self.settings.reflex_torque_nm);
                        f64s(4 * 56 + 3 * 48, &mut self.settings.reflex_wrench);
                    }
                    command::SET_JOINT_IMPEDANCE => {
                        f64s(0, &mut self.settings.joint_stiffness_nm_per_rad)
                    }
                    command::SET_LOAD => {
                        self.settings.load_mass_kg = f64_at(0);
                        f64s(8, &mut self.settings.load_com_in_flange_m);
                        self.loads_kg.push(self.settings.load_mass_kg);
                    }
                    _ => {}
                }
                self.reply(&request, &[0]);
            }
        }
    }

    fn connect(&mut self, request: &Request) {
        let p = &request.payload;
        let version = u16::from_le_bytes([p[0], p[1]]);
        let udp_port = u16::from_le_bytes([p[2], p[3]]);
        let mut reply = [0u8; 3];
        reply[1..].copy_from_slice(&VERSION.to_le_bytes());
        if version != VERSION {
            self.counters.refused_versions += 1;
            tracing::warn!(
                version,
                "a client of another protocol version: IncompatibleLibraryVersion"
            );
            reply[0] = 1;
            self.reply(request, &reply);
            return;
        }
        let target = self.session.as_mut().map(|s| s.announce_udp_port(udp_port));
        let Some(Ok(target)) = target else {
            tracing::warn!("the client's address is unknown: dropping it");
            self.drop_client();
            return;
        };
        self.counters.connects += 1;
        tracing::info!(%target, "client connected (version 5)");
        self.reply(request, &reply);
    }

    /// Whether the motion started.
    fn start_motion(&mut self, request: &Request) -> bool {
        let p = &request.payload;
        let controller_mode = u32::from_le_bytes([p[0], p[1], p[2], p[3]]);
        let generator_mode = u32::from_le_bytes([p[4], p[5], p[6], p[7]]);
        // External controller (2) with the zero joint-velocity generator (1): torque control,
        // the one kind of motion this robot simulates.
        let torque = controller_mode == 2 && generator_mode == 1;
        if self.reflex || self.user_stopped || self.motion.is_some() || !torque {
            tracing::warn!(
                controller_mode,
                generator_mode,
                reflex = self.reflex,
                "Move refused"
            );
            self.reply(request, &[move_status::NOT_POSSIBLE]);
            return false;
        }
        self.counters.motions += 1;
        self.motion = Some(request.id);
        self.reply(request, &[move_status::MOTION_STARTED]);
        true
    }

    /// Ends the running motion, answering its Move with `status` (None: no one to answer). An
    /// orphaned motion's Move was its gone client's: a client connected since never sent it,
    /// and is not answered it.
    fn end_motion(&mut self, status: Option<u8>) {
        let orphaned = core::mem::take(&mut self.orphaned);
        let Some(id) = self.motion.take() else { return };
        if let Some(status) = status.filter(|_| !orphaned) {
            let request = Request {
                command: command::MOVE,
                id,
                payload: Vec::new(),
            };
            self.reply(&request, &[status]);
        }
    }

    /// Sends `state` (an encoded v5 `RobotState`) to the client, if it has connected.
    pub fn send_state(&mut self, state: &[u8]) {
        if let Some(target) = self.session.as_ref().and_then(|s| s.udp_target)
            && let Err(e) = self.udp.send_to(state, target)
        {
            tracing::debug!("state not sent: {e}");
        }
    }

    /// The next command datagram that has arrived, if any (wrong sizes are counted and
    /// dropped).
    pub fn receive(&mut self) -> Option<DecodedCommand> {
        loop {
            let n = match self.udp.recv_from(&mut self.datagram) {
                Ok((n, _)) => n,
                Err(_) => return None,
            };
            match decode_command(&self.datagram[..n]) {
                Some(c) => return Some(c),
                None => self.counters.refused_messages += 1,
            }
        }
    }

    /// The client ended its motion: answer the Move with success (a hung server answers
    /// nothing).
    pub fn finish_motion(&mut self) {
        if self.hang_at == Some(RobotHang::FinishMotion) && !self.hung {
            tracing::warn!("the server hangs at the end of a motion");
            self.hung = true;
        }
        let status = (!self.hung).then_some(move_status::SUCCESS);
        self.end_motion(status);
    }

    /// The user stop is pressed (true) or released: a running motion is aborted, and the
    /// robot is unavailable until it is released. True when the arm must be released.
    pub fn set_user_stop(&mut self, pressed: bool) -> bool {
        self.user_stopped = pressed;
        tracing::warn!(pressed, "user stop");
        let moving = self.motion.is_some();
        if pressed {
            self.end_motion(Some(move_status::EMERGENCY_ABORTED));
        }
        pressed && moving
    }

    /// Whether the user stop is pressed.
    pub fn user_stopped(&self) -> bool {
        self.user_stopped
    }

    /// The arm braked with `flags`: a running motion is aborted by the reflex.
    pub fn on_reflex(&mut self, flags: u32) {
        if self.reflex {
            return;
        }
        self.reflex = true;
        self.reflex_flags = flags;
        if self.motion.is_some() {
            self.counters.reflex_aborts += 1;
            self.end_motion(Some(move_status::REFLEX_ABORTED));
        }
    }
}

#[cfg(test)]
mod tests;
