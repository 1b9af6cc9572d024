//! The FCI's TCP framing, for the robot's command service (header `{u32 command, u32 id,
//! u32 size}`, 12 bytes) and the Franka Hand's (`{u16 command, u32 id, u32 size}`, 10 bytes);
//! `size` counts the header. A non-blocking connection that yields whole requests, so one
//! thread can serve it between 1 kHz cycles.

use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;

/// Largest request accepted, bytes (the biggest FCI request, SetCollisionBehavior, is 428).
pub const MAX_REQUEST_BYTES: usize = 4096;

/// Which header the service uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// The robot's command service.
    Robot,
    /// The Franka Hand's service.
    Gripper,
}

impl Layout {
    /// Header length, bytes.
    pub fn header_len(self) -> usize {
        match self {
            Layout::Robot => 12,
            Layout::Gripper => 10,
        }
    }

    fn decode(self, b: &[u8]) -> (u32, u32, u32) {
        let u32_at = |i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        match self {
            Layout::Robot => (u32_at(0), u32_at(4), u32_at(8)),
            Layout::Gripper => (
                u32::from(u16::from_le_bytes([b[0], b[1]])),
                u32_at(2),
                u32_at(6),
            ),
        }
    }

    /// The header of a message with `payload_len` bytes after it.
    pub fn encode(self, command: u32, id: u32, payload_len: usize, out: &mut Vec<u8>) {
        let size = (self.header_len() + payload_len) as u32;
        match self {
            Layout::Robot => out.extend_from_slice(&command.to_le_bytes()),
            Layout::Gripper => out.extend_from_slice(&(command as u16).to_le_bytes()),
        }
        out.extend_from_slice(&id.to_le_bytes());
        out.extend_from_slice(&size.to_le_bytes());
    }
}

/// One request.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Request {
    /// The command code.
    pub command: u32,
    /// The client's id for it, echoed in the reply.
    pub id: u32,
    /// What follows the header.
    pub payload: Vec<u8>,
}

/// Why a connection ended.
#[derive(Debug, thiserror::Error)]
pub enum FramingError {
    /// The client closed it.
    #[error("the client closed the connection")]
    Closed,
    /// A header announced an impossible size.
    #[error(
        "a request header announces {size} bytes (header {header}, at most {MAX_REQUEST_BYTES})"
    )]
    BadSize {
        /// The announced size.
        size: u32,
        /// The header's own length.
        header: usize,
    },
    /// The socket failed.
    #[error("socket: {0}")]
    Io(#[from] std::io::Error),
}

/// A client of a service: its connection, and where its UDP stream goes once it has
/// connected (its address with the port it announced).
#[derive(Debug)]
pub struct Session {
    /// The connection.
    pub connection: Connection,
    /// The client's UDP address, once known.
    pub udp_target: Option<std::net::SocketAddr>,
}

impl Session {
    /// A client on `stream`, its UDP address not known yet.
    pub fn new(stream: TcpStream, layout: Layout) -> std::io::Result<Self> {
        Ok(Self {
            connection: Connection::new(stream, layout)?,
            udp_target: None,
        })
    }

    /// Learns the client's UDP address: its own address with `port`.
    pub fn announce_udp_port(&mut self, port: u16) -> std::io::Result<std::net::SocketAddr> {
        let target = std::net::SocketAddr::new(self.connection.peer()?.ip(), port);
        self.udp_target = Some(target);
        Ok(target)
    }
}

/// A client's connection.
#[derive(Debug)]
pub struct Connection {
    stream: TcpStream,
    layout: Layout,
    buffer: Vec<u8>,
    out: Vec<u8>,
}

impl Connection {
    /// Serves `stream` (made non-blocking, without Nagle's delay).
    pub fn new(stream: TcpStream, layout: Layout) -> std::io::Result<Self> {
        stream.set_nonblocking(true)?;
        stream.set_nodelay(true)?;
        Ok(Self {
            stream,
            layout,
            buffer: Vec::with_capacity(MAX_REQUEST_BYTES),
            out: Vec::with_capacity(256),
        })
    }

    /// The client's address.
    pub fn peer(&self) -> std::io::Result<std::net::SocketAddr> {
        self.stream.peer_addr()
    }

    /// The next whole request that has arrived, if any.
    pub fn next_request(&mut self) -> Result<Option<Request>, FramingError> {
        loop {
            if let Some(r) = self.split_request()? {
                return Ok(Some(r));
            }
            let mut chunk = [0u8; 1024];
            match self.stream.read(&mut chunk) {
                Ok(0) => return Err(FramingError::Closed),
                Ok(n) => self.buffer.extend_from_slice(&chunk[..n]),
                Err(e) if e.kind() == ErrorKind::WouldBlock => return Ok(None),
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(e.into()),
            }
        }
    }

    fn split_request(&mut self) -> Result<Option<Request>, FramingError> {
        let header = self.layout.header_len();
        if self.buffer.len() < header {
            return Ok(None);
        }
        let (command, id, size) = self.layout.decode(&self.buffer);
        if (size as usize) < header || size as usize > MAX_REQUEST_BYTES {
            return Err(FramingError::BadSize { size, header });
        }
        if self.buffer.len() < size as usize {
            return Ok(None);
        }
        let payload = self.buffer[header..size as usize].to_vec();
        self.buffer.drain(..size as usize);
        Ok(Some(Request {
            command,
            id,
            payload,
        }))
    }

    /// Sends the reply to `command` number `id`.
    pub fn reply(&mut self, command: u32, id: u32, payload: &[u8]) -> std::io::Result<()> {
        self.out.clear();
        self.layout
            .encode(command, id, payload.len(), &mut self.out);
        self.out.extend_from_slice(payload);
        // A client that stops reading must not stall the robot's clock: give up after a while.
        let deadline = std::time::Instant::now() + std::time::Duration::from_millis(100);
        let mut sent = 0;
        while sent < self.out.len() {
            match self.stream.write(&self.out[sent..]) {
                Ok(n) => sent += n,
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::Interrupted) => {
                    if std::time::Instant::now() > deadline {
                        return Err(std::io::Error::new(
                            ErrorKind::TimedOut,
                            "the client does not read its replies",
                        ));
                    }
                    std::thread::yield_now();
                }
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::TcpListener;

    fn pair(layout: Layout) -> (TcpStream, Connection) {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let client = TcpStream::connect(listener.local_addr().unwrap()).unwrap();
        let (server, _) = listener.accept().unwrap();
        (client, Connection::new(server, layout).unwrap())
    }

    fn wait_request(c: &mut Connection) -> Result<Request, FramingError> {
        loop {
            if let Some(r) = c.next_request()? {
                return Ok(r);
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }

    #[test]
    fn requests_split_across_writes_and_joined_in_one_come_out_whole() {
        for layout in [Layout::Robot, Layout::Gripper] {
            let (mut client, mut server) = pair(layout);
            let mut bytes = Vec::new();
            layout.encode(5, 7, 3, &mut bytes);
            bytes.extend_from_slice(&[1, 2, 3]);
            layout.encode(2, 8, 0, &mut bytes);
            client.write_all(&bytes[..4]).unwrap();
            client.flush().unwrap();
            std::thread::sleep(std::time::Duration::from_millis(5));
            assert!(server.next_request().unwrap().is_none());
            client.write_all(&bytes[4..]).unwrap();
            let first = wait_request(&mut server).unwrap();
            assert_eq!(
                (first.command, first.id, first.payload),
                (5, 7, vec![1, 2, 3])
            );
            let second = wait_request(&mut server).unwrap();
            assert_eq!((second.command, second.id, second.payload.len()), (2, 8, 0));
        }
    }

    #[test]
    fn an_impossible_size_and_a_closed_client_end_the_connection_by_name() {
        let (mut client, mut server) = pair(Layout::Robot);
        client
            .write_all(&[0, 0, 0, 0, 1, 0, 0, 0, 4, 0, 0, 0])
            .unwrap();
        let e = wait_request(&mut server).unwrap_err();
        assert!(
            matches!(
                e,
                FramingError::BadSize {
                    size: 4,
                    header: 12
                }
            ),
            "{e}"
        );
        let (client, mut server) = pair(Layout::Gripper);
        drop(client);
        assert!(matches!(
            wait_request(&mut server),
            Err(FramingError::Closed)
        ));
    }
}
