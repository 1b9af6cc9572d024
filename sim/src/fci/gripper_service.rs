//! The Franka Hand's service, protocol version 3: Connect with its version check, Homing,
//! Move, Grasp (with its inner and outer tolerances) and Stop, each answered when the fingers
//! have stopped (Stop at once, and the command it interrupts as aborted), and the hand's state
//! over UDP every [`STATE_EVERY`] cycles.

use super::framing::{FramingError, Layout, Request, Session};
use crate::hand::FrankaHand;
use robot_model::PANDA;
use shm_types::{GripperAction, GripperCommand};
use std::net::{TcpListener, UdpSocket};

/// The protocol version served.
pub const VERSION: u16 = 3;
/// Cycles between two hand states (about 60 Hz, as the hand sends them).
pub const STATE_EVERY: u64 = 16;

mod command {
    pub const CONNECT: u32 = 0;
    pub const HOMING: u32 = 1;
    pub const GRASP: u32 = 2;
    pub const MOVE: u32 = 3;
    pub const STOP: u32 = 4;
}

mod status {
    pub const SUCCESS: u16 = 0;
    pub const UNSUCCESSFUL: u16 = 2;
    pub const ABORTED: u16 = 3;
}

/// The hand's service.
pub struct GripperService {
    listener: TcpListener,
    udp: UdpSocket,
    session: Option<Session>,
    /// The command the fingers carry out: (code, id) to answer when they stop.
    pending: Option<(u32, u32)>,
    next_state_id: u32,
    /// Requests refused for their size or code.
    pub refused_messages: u64,
    /// The request (by its code) from which the service answers nothing any more.
    hang_at: Option<u32>,
    /// The service hangs: it reads requests and answers none (its state stream goes on).
    hung: bool,
}

/// The hand's request named `name` ("homing", "grasp", "gripper_move", "gripper_stop",
/// "gripper_connect": as the controller names the calls), by its code.
pub fn hand_request_named(name: &str) -> Option<u32> {
    Some(match name {
        "gripper_connect" => command::CONNECT,
        "homing" => command::HOMING,
        "grasp" => command::GRASP,
        "gripper_move" => command::MOVE,
        "gripper_stop" => command::STOP,
        _ => return None,
    })
}

impl GripperService {
    /// Listens on `listener` and streams from `udp`.
    pub fn new(listener: TcpListener, udp: UdpSocket) -> std::io::Result<Self> {
        listener.set_nonblocking(true)?;
        udp.set_nonblocking(true)?;
        Ok(Self {
            listener,
            udp,
            session: None,
            pending: None,
            next_state_id: 1,
            refused_messages: 0,
            hang_at: None,
            hung: false,
        })
    }

    /// From the request coded `code` on (see [`hand_request_named`]), the service answers no
    /// request while the hand's states go on.
    pub fn stop_answering_at(&mut self, code: Option<u32>) {
        self.hang_at = code;
    }

    /// Serves what arrived; returns the commands for the hand, in order (at most a few).
    pub fn serve(&mut self, hand: &FrankaHand, out: &mut Vec<GripperCommand>) {
        if let Ok((stream, _)) = self.listener.accept()
            && let Ok(session) = Session::new(stream, Layout::Gripper)
        {
            self.session = Some(session);
        }
        // A command finished since the last cycle is answered.
        if let Some((code, id)) = self.pending
            && !hand.is_busy()
            && !self.hung
        {
            self.pending = None;
            let ok = hand.last_result().unwrap_or(true);
            self.reply(
                code,
                id,
                if ok {
                    status::SUCCESS
                } else {
                    status::UNSUCCESSFUL
                },
            );
        }
        while let Some(s) = &mut self.session {
            match s.connection.next_request() {
                Ok(Some(r)) => {
                    if self.hang_at == Some(r.command) && !self.hung {
                        tracing::warn!(command = r.command, "the hand's server hangs");
                        self.hung = true;
                    }
                    if !self.hung {
                        self.handle(r, out);
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    if matches!(e, FramingError::Closed) {
                        tracing::info!("the hand's client disconnected");
                    } else {
                        self.refused_messages += 1;
                        tracing::warn!("dropping the gripper client: {e}");
                    }
                    self.session = None;
                    self.pending = None;
                }
            }
        }
    }

    fn reply(&mut self, code: u32, id: u32, status: u16) {
        self.reply_bytes(code, id, &status.to_le_bytes());
    }

    fn reply_bytes(&mut self, code: u32, id: u32, payload: &[u8]) {
        if let Some(s) = &mut self.session
            && s.connection.reply(code, id, payload).is_err()
        {
            self.session = None;
        }
    }

    fn handle(&mut self, r: Request, out: &mut Vec<GripperCommand>) {
        let expected = match r.command {
            command::CONNECT => 4,
            command::HOMING | command::STOP => 0,
            command::MOVE => 16,
            command::GRASP => 40,
            _ => usize::MAX,
        };
        if r.payload.len() != expected {
            self.refused_messages += 1;
            tracing::warn!(
                command = r.command,
                bytes = r.payload.len(),
                "gripper request refused; dropping the client"
            );
            self.session = None;
            return;
        }
        let f =
            |i: usize| f64::from_le_bytes(r.payload[8 * i..8 * i + 8].try_into().unwrap_or([0; 8]));
        let command = |action: GripperAction| GripperCommand {
            action: action as u8,
            ..Default::default()
        };
        let c = match r.command {
            command::CONNECT => {
                let version = u16::from_le_bytes([r.payload[0], r.payload[1]]);
                let port = u16::from_le_bytes([r.payload[2], r.payload[3]]);
                let ok = version == VERSION;
                let mut reply = [0u8; 4];
                reply[..2].copy_from_slice(&u16::from(!ok).to_le_bytes());
                reply[2..].copy_from_slice(&VERSION.to_le_bytes());
                self.reply_bytes(r.command, r.id, &reply);
                if ok && let Some(s) = &mut self.session {
                    let _ = s.announce_udp_port(port);
                }
                return;
            }
            command::STOP => {
                if let Some((code, id)) = self.pending.take() {
                    self.reply(code, id, status::ABORTED);
                }
                self.reply(r.command, r.id, status::SUCCESS);
                out.push(command(GripperAction::Stop));
                return;
            }
            command::HOMING => command(GripperAction::Homing),
            command::MOVE => GripperCommand {
                width_m: f(0),
                speed_m_per_s: f(1),
                ..command(GripperAction::Move)
            },
            // On the wire: width, eps_inner, eps_outer, speed, force.
            _ => GripperCommand {
                width_m: f(0),
                epsilon_inner_m: f(1),
                epsilon_outer_m: f(2),
                speed_m_per_s: f(3),
                force_n: f(4),
                ..command(GripperAction::Grasp)
            },
        };
        if let Some((code, id)) = self.pending.replace((r.command, r.id)) {
            self.reply(code, id, status::ABORTED);
        }
        out.push(c);
    }

    /// Sends the hand's state every [`STATE_EVERY`] cycles.
    pub fn send_state(&mut self, cycle: u64, width_m: f64, grasped: bool) {
        if !cycle.is_multiple_of(STATE_EVERY) {
            return;
        }
        let Some(target) = self.session.as_ref().and_then(|s| s.udp_target) else {
            return;
        };
        let mut b = [0u8; 23];
        b[..4].copy_from_slice(&self.next_state_id.to_le_bytes());
        b[4..12].copy_from_slice(&width_m.to_le_bytes());
        b[12..20].copy_from_slice(&PANDA.hand.max_width_m.to_le_bytes());
        b[20] = u8::from(grasped);
        b[21..23].copy_from_slice(&30u16.to_le_bytes());
        self.next_state_id = self.next_state_id.wrapping_add(1);
        let _ = self.udp.send_to(&b, target);
    }
}
