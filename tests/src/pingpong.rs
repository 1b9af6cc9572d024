//! Process-to-process ping-pong over iceoryx2, for the IPC benchmark: the ping side copies a
//! message of `bytes` bytes into shared memory and sends it; the pong side answers each with a
//! 64-byte pong carrying the ping's first byte. Both sides busy-poll, as iceoryx2's own latency
//! figures do.

use core::time::Duration;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use igrasp_config::Config;
use shm_types::ipc::{Ipc, Service};
use std::time::Instant;

/// Size of a pong, bytes.
pub const PONG_BYTES: usize = 64;
const PING: &str = "igrasp/bench/ping";
const PONG: &str = "igrasp/bench/pong";

type Error = Box<dyn std::error::Error>;

/// Which end of the ping-pong.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Sends pings, times round trips.
    Ping,
    /// Answers pings.
    Pong,
}

/// One end of the iceoryx2 ping-pong.
pub struct IoxEnd {
    ipc: Ipc,
    publisher: Publisher<Service, [u8], ()>,
    subscriber: Subscriber<Service, [u8], ()>,
}

fn open_slice_service(
    ipc: &Ipc,
    name: &str,
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<Service, [u8], ()>, Error>
{
    Ok(ipc
        .node()
        .service_builder(&ServiceName::new(name)?)
        .publish_subscribe::<[u8]>()
        .subscriber_max_buffer_size(2)
        .history_size(0)
        .open_or_create()?)
}

impl IoxEnd {
    /// Opens both services; pings carry `bytes` bytes.
    pub fn open(node: &str, bytes: usize, side: Side) -> Result<Self, Error> {
        let config = Config::load_for_process(None)?;
        let ipc = Ipc::open(node, &config.ipc)?;
        let ping = open_slice_service(&ipc, PING)?;
        let pong = open_slice_service(&ipc, PONG)?;
        let (out, out_len, inp) = match side {
            Side::Ping => (ping, bytes, pong),
            Side::Pong => (pong, PONG_BYTES, ping),
        };
        let publisher = out
            .publisher_builder()
            .initial_max_slice_len(out_len)
            .allocation_strategy(AllocationStrategy::Static)
            .create()?;
        let subscriber = inp.subscriber_builder().create()?;
        Ok(Self {
            ipc,
            publisher,
            subscriber,
        })
    }

    /// Pong: answers pings until SIGTERM or SIGINT.
    pub fn serve(&mut self) -> Result<(), Error> {
        let mut polls = 0u32;
        loop {
            if let Some(ping) = self.subscriber.receive()? {
                let tag = ping.payload().first().copied().unwrap_or(0);
                drop(ping);
                let mut pong = self.publisher.loan_slice(PONG_BYTES)?;
                pong.payload_mut()[0] = tag;
                pong.send()?;
            }
            polls = polls.wrapping_add(1);
            if polls.is_multiple_of(65_536) && !self.ipc.wait(Duration::ZERO) {
                return Ok(());
            }
        }
    }

    fn send(&self, message: &[u8], tag: u8) -> Result<(), Error> {
        let sample = self.publisher.loan_slice_uninit(message.len())?;
        let mut sample = sample.write_from_slice(message);
        sample.payload_mut()[0] = tag;
        sample.send()?;
        Ok(())
    }

    fn poll_pong(&self, tag: u8) -> Result<bool, Error> {
        while let Some(pong) = self.subscriber.receive()? {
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
