//! The command service with a client that leaves mid-motion: the motion is orphaned, not
//! waited for, and its end is answered to no one (a client connected since gets only its own
//! replies).

use super::*;
use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;
use std::time::Duration;

/// A test's side of the command service's TCP connection.
struct Client(TcpStream);

impl Client {
    /// Connects to `robot` (protocol version 5) and checks the reply.
    fn connect(robot: &mut RobotService) -> Self {
        let stream = TcpStream::connect(robot.listener.local_addr().unwrap()).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_millis(1)))
            .unwrap();
        let mut client = Client(stream);
        let mut connect = VERSION.to_le_bytes().to_vec();
        connect.extend_from_slice(&40_000u16.to_le_bytes());
        let (_, payload) = client.ask(robot, command::CONNECT, 1, &connect);
        assert_eq!(payload, [0, 5, 0], "connected, version 5");
        client
    }

    /// Sends a request, serves `robot` until a reply arrives: its id and payload.
    fn ask(
        &mut self,
        robot: &mut RobotService,
        command: u32,
        id: u32,
        payload: &[u8],
    ) -> (u32, Vec<u8>) {
        let mut bytes = Vec::new();
        Layout::Robot.encode(command, id, payload.len(), &mut bytes);
        bytes.extend_from_slice(payload);
        self.0.write_all(&bytes).unwrap();
        for _ in 0..5000 {
            robot.serve();
            if let Some(reply) = self.reply() {
                assert_eq!(reply.0, command, "a reply to the command asked");
                return (reply.1, reply.2);
            }
        }
        panic!("no reply to command {command}");
    }

    /// The next reply waiting (command, id, payload), if one is.
    fn reply(&mut self) -> Option<(u32, u32, Vec<u8>)> {
        let mut header = [0u8; 12];
        match self.0.read_exact(&mut header) {
            Ok(()) => {}
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                return None;
            }
            Err(e) => panic!("reading a reply: {e}"),
        }
        let u32_at = |i: usize| u32::from_le_bytes(header[i..i + 4].try_into().unwrap());
        let mut payload = vec![0u8; u32_at(8) as usize - header.len()];
        self.0.read_exact(&mut payload).unwrap();
        Some((u32_at(0), u32_at(4), payload))
    }

    /// Starts a torque-controlled motion: the Move's first reply.
    fn start_torque_control(&mut self, robot: &mut RobotService, id: u32) -> Vec<u8> {
        let mut r#move = vec![0u8; 56];
        r#move[..4].copy_from_slice(&2u32.to_le_bytes());
        r#move[4..8].copy_from_slice(&1u32.to_le_bytes());
        let (answered, status) = self.ask(robot, command::MOVE, id, &r#move);
        assert_eq!(answered, id);
        status
    }
}

fn robot() -> RobotService {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let udp = UdpSocket::bind("127.0.0.1:0").unwrap();
    RobotService::new(listener, udp).unwrap()
}

const COMMUNICATION: u32 = shm_types::error_flags::COMMUNICATION_CONSTRAINTS;

#[test]
fn a_motion_whose_client_left_is_not_waited_for_and_its_end_is_answered_to_no_one() {
    let mut robot = robot();
    let mut first = Client::connect(&mut robot);
    assert_eq!(
        first.start_torque_control(&mut robot, 2),
        [move_status::MOTION_STARTED]
    );
    assert!(robot.awaits_commands());

    drop(first);
    for _ in 0..5000 {
        robot.serve();
        if !robot.awaits_commands() {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(!robot.awaits_commands(), "the client's leaving was seen");
    // The motion runs on, without commands, until the reflex ends it.
    assert!(robot.torque_control());
    assert_eq!(robot.modes().robot, RobotMode::Move);

    // A new client did not start it, and is not waited for either.
    let mut second = Client::connect(&mut robot);
    assert!(!robot.awaits_commands());
    robot.on_reflex(COMMUNICATION);
    assert_eq!(robot.modes().robot, RobotMode::Reflex);
    // Its first reply is its own recovery's, not the orphaned Move's end.
    assert_eq!(
        second.ask(&mut robot, command::AUTOMATIC_ERROR_RECOVERY, 3, &[]),
        (3, vec![0])
    );
    assert_eq!(robot.modes().robot, RobotMode::Idle);

    // Its own motion is waited for, and its end answered.
    assert_eq!(
        second.start_torque_control(&mut robot, 4),
        [move_status::MOTION_STARTED]
    );
    assert!(robot.awaits_commands());
    robot.on_reflex(COMMUNICATION);
    let end = second.reply().expect("the Move's end");
    assert_eq!(end, (command::MOVE, 4, vec![move_status::REFLEX_ABORTED]));
}
