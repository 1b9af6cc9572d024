//! Process-to-process ping-pong over iceoryx2, for the IPC benchmark. A 64 B ping is a fixed-size
//! type (like the 1 kHz arm messages); a larger ping is a `[u8]` slice (like camera frames) that
//! the ping side copies into shared memory. The pong side answers each with a fixed 64 B pong
//! carrying the ping's first byte. Both sides busy-poll, as iceoryx2's own latency figures do.

use core::time::Duration;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use igrasp_config::Config;
use node::ipc::{Ipc, Service};
use std::time::Instant;

/// Size of a pong and of a small ping, bytes.
pub const PONG_BYTES: usize = 64;
type Small = [u8; PONG_BYTES];
type Error = Box<dyn std::error::Error>;

/// Which end of the ping-pong.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Sends pings, times round trips.
    Ping,
    /// Answers pings.
    Pong,
}

enum PingTx {
    Small(Publisher<Service, Small, ()>),
    Slice(Publisher<Service, [u8], ()>),
}

enum PingRx {
    Small(Subscriber<Service, Small, ()>),
    Slice(Subscriber<Service, [u8], ()>),
}

/// One end of the iceoryx2 ping-pong.
pub struct IoxEnd {
    ipc: Ipc,
    ping_tx: Option<PingTx>,
    ping_rx: Option<PingRx>,
    pong_tx: Option<Publisher<Service, Small, ()>>,
    pong_rx: Option<Subscriber<Service, Small, ()>>,
}

/// Opens (or creates) a bench service for payload type `$t` (sized or a slice).
macro_rules! service {
    ($ipc:expr, $name:expr, $t:ty) => {
        $ipc.node()
            .service_builder(&ServiceName::new($name)?)
            .publish_subscribe::<$t>()
            .subscriber_max_buffer_size(2)
            .history_size(0)
            .open_or_create()
    };
}

impl IoxEnd {
    /// Opens the services for pings of `bytes` bytes.
    pub fn open(node: &str, bytes: usize, side: Side) -> Result<Self, Error> {
        let config = Config::load_for_process(None)?;
        let ipc = Ipc::open(node, &config.ipc)?;
        let pong = service!(ipc, "igrasp/bench/pong", Small)?;
        let (mut ping_tx, mut ping_rx, mut pong_tx, mut pong_rx) = (None, None, None, None);
        if bytes == PONG_BYTES {
            let ping = service!(ipc, "igrasp/bench/ping_small", Small)?;
            match side {
                Side::Ping => ping_tx = Some(PingTx::Small(ping.publisher_builder().create()?)),
                Side::Pong => ping_rx = Some(PingRx::Small(ping.subscriber_builder().create()?)),
            }
        } else {
            let ping = service!(ipc, "igrasp/bench/ping_slice", [u8])?;
            match side {
                Side::Ping => {
                    let port = ping
                        .publisher_builder()
                        .initial_max_slice_len(bytes)
                        .allocation_strategy(AllocationStrategy::Static)
                        .create()?;
                    ping_tx = Some(PingTx::Slice(port));
                }
                Side::Pong => ping_rx = Some(PingRx::Slice(ping.subscriber_builder().create()?)),
            }
        }
        match side {
            Side::Ping => pong_rx = Some(pong.subscriber_builder().create()?),
            Side::Pong => pong_tx = Some(pong.publisher_builder().create()?),
        }
        Ok(Self {
            ipc,
            ping_tx,
            ping_rx,
            pong_tx,
            pong_rx,
        })
    }

    /// Pong: answers pings until SIGTERM or SIGINT.
    pub fn serve(&mut self) -> Result<(), Error> {
        let (Some(rx), Some(tx)) = (&self.ping_rx, &self.pong_tx) else {
            return Err("not the pong side".into());
        };
        let mut polls = 0u32;
        loop {
            let tag = match rx {
                PingRx::Small(s) => s.receive()?.map(|p| p.payload()[0]),
                PingRx::Slice(s) => s
                    .receive()?
                    .map(|p| p.payload().first().copied().unwrap_or(0)),
            };
            if let Some(tag) = tag {
                let mut pong = [0u8; PONG_BYTES];
                pong[0] = tag;
                tx.send_copy(pong)?;
            }
            polls = polls.wrapping_add(1);
            if polls.is_multiple_of(65_536) && !self.ipc.wait(Duration::ZERO) {
                return Ok(());
            }
        }
    }

    fn send(&self, message: &[u8], tag: u8) -> Result<(), Error> {
        match &self.ping_tx {
            Some(PingTx::Small(p)) => {
                let mut m = [0u8; PONG_BYTES];
                m.copy_from_slice(&message[..PONG_BYTES]);
                m[0] = tag;
                p.send_copy(m)?;
            }
            Some(PingTx::Slice(p)) => {
                let mut sample = p
                    .loan_slice_uninit(message.len())?
                    .write_from_slice(message);
                sample.payload_mut()[0] = tag;
                sample.send()?;
            }
            None => return Err("not the ping side".into()),
        }
        Ok(())
    }

    fn poll_pong(&self, tag: u8) -> Result<bool, Error> {
        let Some(rx) = &self.pong_rx else {
            return Err("not the ping side".into());
        };
        while let Some(pong) = rx.receive()? {
            if pong.payload()[0] == tag {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// Ping: resends until the pong side answers (connections are set up lazily).
    pub fn connect(&self, message: &[u8], timeout: Duration) -> Result<(), Error> {
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            self.send(message, 255)?;
            let resend = Instant::now() + Duration::from_millis(20);
            while Instant::now() < resend {
                if self.poll_pong(255)? {
                    return Ok(());
                }
            }
        }
        Err("pong side never answered".into())
    }

    /// Ping: one round trip, ns.
    pub fn round_trip(&self, message: &[u8], tag: u8) -> Result<u64, Error> {
        let start = Instant::now();
        self.send(message, tag)?;
        while !self.poll_pong(tag)? {}
        Ok(start.elapsed().as_nanos() as u64)
    }
}

/// `read_exact` that also works on a non-blocking stream by retrying on `WouldBlock` (busy poll).
pub fn read_exact_polling(
    stream: &mut impl std::io::Read,
    mut buf: &mut [u8],
) -> std::io::Result<()> {
    while !buf.is_empty() {
        match stream.read(buf) {
            Ok(0) => return Err(std::io::ErrorKind::UnexpectedEof.into()),
            Ok(n) => buf = &mut buf[n..],
            Err(e)
                if e.kind() == std::io::ErrorKind::WouldBlock
                    || e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// `write_all` that also works on a non-blocking stream by retrying on `WouldBlock` (busy poll).
pub fn write_all_polling(stream: &mut impl std::io::Write, mut buf: &[u8]) -> std::io::Result<()> {
    while !buf.is_empty() {
        match stream.write(buf) {
            Ok(n) => buf = &buf[n..],
            Err(e)
                if e.kind() == std::io::ErrorKind::WouldBlock
                    || e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}
