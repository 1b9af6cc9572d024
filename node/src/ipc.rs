//! A thin layer over iceoryx2: one node per process, services opened with the QoS of the
//! configuration, and subscribers that copy every sample out of shared memory and hand out
//! validated copies only.
//!
//! Image publishers are pre-sized for the configured frame with a static allocation strategy, so
//! nothing is remapped at run time.

use core::time::Duration;
use iceoryx2::node::NodeWaitFailure;
use iceoryx2::port::publisher::Publisher as IoxPublisher;
use iceoryx2::port::subscriber::Subscriber as IoxSubscriber;
use iceoryx2::port::{BackpressureAction, BackpressureInfo};
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as IoxPortFactory;
use igrasp_config::{ICEORYX2_TOML, IpcConfig, QosTable, ServiceQos};
use shm_types::CameraFrameHeader;
use shm_types::{Gate, Rejection};
use shm_types::{Message, Topic};

/// The iceoryx2 service flavour: inter-process, single-threaded ports.
pub type Service = ipc::Service;

/// How long a send on a lossless service ([`Topic::is_lossless`]) waits for a full subscriber
/// buffer before it fails.
pub const LOSSLESS_SEND_TIMEOUT: Duration = Duration::from_millis(100);

/// Why opening or using a service failed.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// The embedded or configured iceoryx2 settings are invalid.
    #[error("iceoryx2 configuration: {0}")]
    Config(String),
    /// The node could not be created.
    #[error("node {node}: {what}")]
    Node {
        /// Node name.
        node: String,
        /// The iceoryx2 error.
        what: String,
    },
    /// A service or port could not be opened, or a send or receive failed.
    #[error("service {service}: {what}")]
    Service {
        /// Service name.
        service: &'static str,
        /// The iceoryx2 error.
        what: String,
    },
}

fn service_error(topic: Topic, e: impl core::fmt::Debug) -> IpcError {
    IpcError::Service {
        service: topic.service_name(),
        what: format!("{e:?}"),
    }
}

/// The process's iceoryx2 node.
pub struct Ipc {
    node: Node<Service>,
    qos: QosTable,
    dead_nodes_cleaned: u64,
}

impl core::fmt::Debug for Ipc {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Ipc")
            .field("node", self.node.name())
            .field("dead_nodes_cleaned", &self.dead_nodes_cleaned)
            .finish()
    }
}

/// The iceoryx2 settings of `config`: the embedded `config/iceoryx2.toml` with the prefix set.
pub fn iceoryx2_config(config: &IpcConfig) -> Result<Config, IpcError> {
    let mut iox: Config =
        toml::from_str(ICEORYX2_TOML).map_err(|e| IpcError::Config(e.to_string()))?;
    iox.global.prefix = FileName::new(config.prefix.as_bytes())
        .map_err(|e| IpcError::Config(format!("ipc.prefix {:?}: {e:?}", config.prefix)))?;
    Ok(iox)
}

impl Ipc {
    /// Creates the node `name`. Handles SIGINT and SIGTERM (see [`Ipc::wait`]) and, if
    /// configured, first removes what dead nodes (killed processes) left behind.
    pub fn open(name: &str, config: &IpcConfig) -> Result<Self, IpcError> {
        Self::open_with(name, config, true)
    }

    /// A node that leaves SIGINT and SIGTERM to the process's own handling (a launcher's long
    /// run stops between its trials, not with its first node): [`Ipc::wait`] then never
    /// reports a termination request. Removes what dead nodes left behind, if configured.
    pub fn open_unsignalled(name: &str, config: &IpcConfig) -> Result<Self, IpcError> {
        Self::open_with(name, config, false)
    }

    /// A second node of the process, for a thread of its own (iceoryx2's ports cannot move
    /// between threads): no signal handling (the process's first node has it) and no clean-up.
    pub fn open_for_thread(name: &str, config: &IpcConfig) -> Result<Self, IpcError> {
        let mut config = config.clone();
        config.cleanup_dead_nodes_on_start = false;
        Self::open_with(name, &config, false)
    }

    fn open_with(name: &str, config: &IpcConfig, signals: bool) -> Result<Self, IpcError> {
        let iox = iceoryx2_config(config)?;
        let node_error = |what: String| IpcError::Node {
            node: name.to_owned(),
            what,
        };
        let node_name = NodeName::new(name).map_err(|e| node_error(format!("{e:?}")))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&iox)
            .signal_handling_mode(if signals {
                SignalHandlingMode::HandleTerminationRequests
            } else {
                SignalHandlingMode::Disabled
            })
            .create::<Service>()
            .map_err(|e| node_error(format!("{e:?}")))?;
        // iceoryx2 installs its SIGINT/SIGTERM handlers on the first wait, not at node creation:
        // wait once now, so a signal that arrives before the main loop's first wait is handled,
        // not fatal. A request caught here stays pending for that first wait.
        let _ = node.wait(Duration::ZERO);
        let mut dead_nodes_cleaned = 0;
        if config.cleanup_dead_nodes_on_start {
            let state = node.try_cleanup_dead_nodes();
            dead_nodes_cleaned = state.cleanups;
            if state.cleanups > 0 || state.failed_cleanups > 0 {
                tracing::info!(
                    cleaned = state.cleanups,
                    failed = state.failed_cleanups,
                    "removed resources of dead nodes"
                );
            }
        }
        Ok(Self {
            node,
            qos: config.qos.clone(),
            dead_nodes_cleaned,
        })
    }

    /// Dead nodes whose resources were removed on open.
    pub fn dead_nodes_cleaned(&self) -> u64 {
        self.dead_nodes_cleaned
    }

    /// The iceoryx2 node.
    pub fn node(&self) -> &Node<Service> {
        &self.node
    }

    /// Sleeps `cycle`; `false` once SIGINT or SIGTERM has been received.
    pub fn wait(&self, cycle: Duration) -> bool {
        match self.node.wait(cycle) {
            Ok(()) => true,
            // Any signal cuts the sleep short (SIGCONT after a SIGSTOP, SIGCHLD, ...): only a
            // termination request, which iceoryx2 records, ends the loop.
            Err(NodeWaitFailure::Interrupt) => self.node.wait(Duration::ZERO).is_ok(),
            Err(NodeWaitFailure::TerminationRequest) => false,
        }
    }

    fn qos(&self, topic: Topic) -> ServiceQos {
        *crate::qos::qos_of(topic, &self.qos)
    }

    fn service_name(topic: Topic) -> Result<ServiceName, IpcError> {
        ServiceName::new(topic.service_name()).map_err(|e| service_error(topic, e))
    }

    fn service<M: Message>(&self) -> Result<IoxPortFactory<Service, M, ()>, IpcError> {
        let q = self.qos(M::TOPIC);
        self.node
            .service_builder(&Self::service_name(M::TOPIC)?)
            .publish_subscribe::<M>()
            .subscriber_max_buffer_size(q.buffer)
            .history_size(q.history)
            .max_publishers(q.max_publishers)
            .max_subscribers(q.max_subscribers)
            .enable_safe_overflow(!M::TOPIC.is_lossless())
            .open_or_create()
            .map_err(|e| service_error(M::TOPIC, e))
    }

    /// A publisher of `M` on its topic.
    pub fn publisher<M: Message>(&self) -> Result<Publisher<M>, IpcError> {
        let q = self.qos(M::TOPIC);
        let service = self.service::<M>()?;
        let builder = service.publisher_builder().max_loaned_samples(q.max_loans);
        let builder = if M::TOPIC.is_lossless() {
            // Wait for a full subscriber buffer, but not forever: a send that cannot be delivered
            // in LOSSLESS_SEND_TIMEOUT fails, so the sender knows (a stop is never lost silently).
            builder.set_backpressure_handler(|info: &BackpressureInfo| {
                if info.elapsed_time < LOSSLESS_SEND_TIMEOUT {
                    BackpressureAction::Retry
                } else {
                    BackpressureAction::DiscardDataAndFail
                }
            })
        } else {
            builder
        };
        let port = builder.create().map_err(|e| service_error(M::TOPIC, e))?;
        Ok(Publisher { port })
    }

    /// A subscriber of `M` that yields validated samples only.
    pub fn subscriber<M: Message>(&self) -> Result<Subscriber<M>, IpcError> {
        let q = self.qos(M::TOPIC);
        let port = self
            .service::<M>()?
            .subscriber_builder()
            .buffer_size(q.buffer)
            .create()
            .map_err(|e| service_error(M::TOPIC, e))?;
        Ok(Subscriber {
            port,
            gate: Gate::new(M::TOPIC.service_name()),
            superseded: 0,
        })
    }

    fn frame_service(&self) -> Result<IoxPortFactory<Service, [u8], CameraFrameHeader>, IpcError> {
        let topic = Topic::CameraFrames;
        let q = self.qos(topic);
        self.node
            .service_builder(&Self::service_name(topic)?)
            .publish_subscribe::<[u8]>()
            .user_header::<CameraFrameHeader>()
            .subscriber_max_buffer_size(q.buffer)
            .history_size(q.history)
            .max_publishers(q.max_publishers)
            .max_subscribers(q.max_subscribers)
            .open_or_create()
            .map_err(|e| service_error(topic, e))
    }

    /// A frame publisher whose shared memory holds frames of up to `max_payload_len` bytes,
    /// allocated once: a larger frame is refused, never remapped.
    pub fn frame_publisher(&self, max_payload_len: usize) -> Result<FramePublisher, IpcError> {
        let topic = Topic::CameraFrames;
        let port = self
            .frame_service()?
            .publisher_builder()
            .initial_max_slice_len(max_payload_len)
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(self.qos(topic).max_loans)
            .create()
            .map_err(|e| service_error(topic, e))?;
        Ok(FramePublisher { port })
    }

    /// A frame subscriber that yields frames whose header matches their payload only, and
    /// refuses any payload longer than `max_payload_len` bytes (the configured frame).
    pub fn frame_subscriber(&self, max_payload_len: usize) -> Result<FrameSubscriber, IpcError> {
        let topic = Topic::CameraFrames;
        let port = self
            .frame_service()?
            .subscriber_builder()
            .buffer_size(self.qos(topic).buffer)
            .create()
            .map_err(|e| service_error(topic, e))?;
        Ok(FrameSubscriber {
            port,
            gate: Gate::new(topic.service_name()),
            max_payload_len,
        })
    }
}

/// Publishes `M`.
pub struct Publisher<M: Message> {
    port: IoxPublisher<Service, M, ()>,
}

impl<M: Message> Publisher<M> {
    /// Writes `value` into a loaned sample and sends it; returns the subscribers reached.
    pub fn send(&self, value: M) -> Result<usize, IpcError> {
        let sample = self
            .port
            .loan_uninit()
            .map_err(|e| service_error(M::TOPIC, e))?;
        sample
            .write_payload(value)
            .send()
            .map_err(|e| service_error(M::TOPIC, e))
    }

    /// Loans a default-initialised sample, lets `fill` write it in place (no copy of large
    /// payloads), then sends it.
    pub fn send_with(&self, fill: impl FnOnce(&mut M)) -> Result<usize, IpcError> {
        let mut sample = self.port.loan().map_err(|e| service_error(M::TOPIC, e))?;
        fill(sample.payload_mut());
        sample.send().map_err(|e| service_error(M::TOPIC, e))
    }
}

/// Copies a value out of shared memory with one volatile read: the writer may change the memory
/// at any time, so what is checked and used is this copy, never the shared bytes.
fn copy_out<T: Copy>(shared: &T) -> T {
    // SAFETY: `shared` is a valid, aligned reference for the read; every wire type is plain
    // data for which any bit pattern is a value (validation decides what it means).
    unsafe { core::ptr::read_volatile(shared) }
}

/// A sample copied out of shared memory, with the gate's verdict on it.
pub type Judged<M> = (M, Result<(), Rejection>);

/// Receives `M`: each sample is copied out of shared memory, the copy validated, and only
/// valid copies handed out; rejected ones are counted (and logged unless [`Subscriber::quiet`]).
pub struct Subscriber<M: Message> {
    port: IoxSubscriber<Service, M, ()>,
    gate: Gate,
    superseded: u64,
}

impl<M: Message> Subscriber<M> {
    /// A subscriber whose gate counts rejections without logging them (for the 1 kHz thread,
    /// which must not log; report [`Subscriber::gate`] elsewhere).
    pub fn quiet(mut self) -> Self {
        self.gate.set_logging(false);
        self
    }

    /// The next valid sample, if any.
    pub fn receive(&mut self) -> Result<Option<M>, IpcError> {
        while let Some(sample) = self
            .port
            .receive()
            .map_err(|e| service_error(M::TOPIC, e))?
        {
            let copy = copy_out(sample.payload());
            drop(sample);
            if self.gate.admit(&copy).is_some() {
                return Ok(Some(copy));
            }
        }
        Ok(None)
    }

    /// The next sample whatever its validity, with the gate's verdict on it (counted as
    /// [`Subscriber::receive`] counts it): for monitors and tests that must see what the gate
    /// refuses, never for a consumer that acts on the sample.
    pub fn receive_judged(&mut self) -> Result<Option<Judged<M>>, IpcError> {
        let Some(sample) = self
            .port
            .receive()
            .map_err(|e| service_error(M::TOPIC, e))?
        else {
            return Ok(None);
        };
        let copy = copy_out(sample.payload());
        drop(sample);
        let verdict = copy.validate();
        self.gate.check(verdict);
        Ok(Some((copy, verdict)))
    }

    /// The newest valid sample, dropping older ones (for state streams where only the latest
    /// matters); the dropped ones are counted in [`Subscriber::superseded`].
    pub fn receive_latest(&mut self) -> Result<Option<M>, IpcError> {
        let mut latest = None;
        while let Some(sample) = self.receive()? {
            if latest.replace(sample).is_some() {
                self.superseded += 1;
            }
        }
        Ok(latest)
    }

    /// Valid samples that [`Subscriber::receive_latest`] dropped for a newer one.
    pub fn superseded(&self) -> u64 {
        self.superseded
    }

    /// Counts of accepted and rejected samples.
    pub fn gate(&self) -> &Gate {
        &self.gate
    }
}

/// Publishes camera frames.
pub struct FramePublisher {
    port: IoxPublisher<Service, [u8], CameraFrameHeader>,
}

impl FramePublisher {
    /// Loans a frame of `header.payload_len()` bytes, lets `fill` write the pixels in place, and
    /// sends it with `header`.
    pub fn send_with(
        &self,
        header: CameraFrameHeader,
        fill: impl FnOnce(&mut [u8]),
    ) -> Result<usize, IpcError> {
        let topic = Topic::CameraFrames;
        let mut sample = self
            .port
            .loan_slice(header.payload_len())
            .map_err(|e| service_error(topic, e))?;
        *sample.user_header_mut() = header;
        fill(sample.payload_mut());
        sample.send().map_err(|e| service_error(topic, e))
    }

    /// Largest payload the pre-sized memory holds, bytes.
    pub fn max_payload_len(&self) -> usize {
        self.port.initial_max_slice_len()
    }
}

/// A camera frame whose header was copied out of shared memory and checked against the payload.
/// The pixels stay in shared memory (any byte is a valid pixel); every bound comes from the copy.
pub struct ReceivedFrame {
    sample: Sample<Service, [u8], CameraFrameHeader>,
    header: CameraFrameHeader,
}

impl ReceivedFrame {
    /// The header (the validated copy).
    pub fn header(&self) -> &CameraFrameHeader {
        &self.header
    }

    /// The payload (RGB rows, then depth rows), in shared memory.
    pub fn payload(&self) -> &[u8] {
        self.sample.payload()
    }

    /// Typed pixel access; `None` only if the payload no longer matches the checked header.
    pub fn view(&self) -> Option<shm_types::FrameView<'_>> {
        shm_types::FrameView::new(&self.header, self.payload()).ok()
    }
}

/// Receives camera frames, dropping (and counting) inconsistent ones.
pub struct FrameSubscriber {
    port: IoxSubscriber<Service, [u8], CameraFrameHeader>,
    gate: Gate,
    max_payload_len: usize,
}

impl FrameSubscriber {
    /// The next valid frame, if any.
    pub fn receive(&mut self) -> Result<Option<ReceivedFrame>, IpcError> {
        while let Some(sample) = self
            .port
            .receive()
            .map_err(|e| service_error(Topic::CameraFrames, e))?
        {
            let header = copy_out(sample.user_header());
            // iceoryx2 takes the slice length from the chunk header, which the writer controls:
            // bound it by the frame this system is configured for before anything reads pixels.
            let len = sample.payload().len();
            let outcome = if len > self.max_payload_len {
                Err(Rejection::PayloadLength {
                    expected: self.max_payload_len as u64,
                    actual: len as u64,
                })
            } else {
                header.check_with_payload(sample.payload())
            };
            if self.gate.check(outcome) {
                return Ok(Some(ReceivedFrame { sample, header }));
            }
        }
        Ok(None)
    }

    /// Counts of accepted and rejected frames.
    pub fn gate(&self) -> &Gate {
        &self.gate
    }
}

/// Paces a polling loop: sleeps `period` between polls, or with a zero period busy-polls and
/// checks for SIGINT/SIGTERM only every 4096 polls (a check is a system call).
#[derive(Debug, Clone)]
pub struct Poller {
    period: Duration,
    polls: u32,
}

impl Poller {
    /// A poller with the given period (zero: busy-poll).
    pub fn new(period: Duration) -> Self {
        Self { period, polls: 0 }
    }

    /// Waits for the next poll; `false` once termination was requested.
    pub fn next(&mut self, ipc: &Ipc) -> bool {
        if !self.period.is_zero() {
            return ipc.wait(self.period);
        }
        self.polls = self.polls.wrapping_add(1);
        if self.polls.is_multiple_of(4096) {
            return ipc.wait(Duration::ZERO);
        }
        core::hint::spin_loop();
        true
    }
}
