//! `servocell run --live`: the run streamed to the Foxglove app while it goes, through
//! the Foxglove SDK's WebSocket server (protocol `foxglove.sdk.v1`). The channels
//! are `run.mcap`'s, with the same schemas and JSON messages: an
//! [`McapRecorder`](super::McapRecorder) made by
//! [`McapRecorder::live`](super::McapRecorder::live) writes into a [`LiveServer`]
//! instead of a file.
//!
//! The first message waits until a client has subscribed to a channel (what is sent
//! before would reach nobody); from then on the messages go out paced at real time
//! (message time = simulated time since the first message), or as fast as the run goes
//! ([`Pacing::AsFastAsItRuns`]). The message log times are the simulated times, as in
//! `run.mcap`.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use ::foxglove::websocket::{ChannelView, Client, ServerListener};
use ::foxglove::{
    ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer,
    WebSocketServerHandle,
};

use crate::interrupt::Interrupt;

/// The address `--live` listens on when none is given (Foxglove's default port, on the
/// loopback only).
pub const DEFAULT_LIVE_ADDR: &str = "127.0.0.1:8765";

/// How the messages are spaced in wall time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    /// A message at simulated time t leaves t after the first one.
    RealTime,
    /// Every message as soon as the run makes it.
    AsFastAsItRuns,
}

/// The WebSocket server could not start.
#[derive(Debug, thiserror::Error)]
#[error("--live ws://{addr}: cannot listen: {reason}")]
pub struct LiveError {
    pub addr: SocketAddr,
    pub reason: String,
}

/// Sets a flag at the first subscription.
struct FirstSubscription(Arc<AtomicBool>);

impl ServerListener for FirstSubscription {
    fn on_subscribe(&self, _client: Client, _channel: ChannelView) {
        self.0.store(true, Ordering::SeqCst);
    }
}

/// A running Foxglove WebSocket server and the channels advertised on it.
pub struct LiveServer {
    addr: SocketAddr,
    pacing: Pacing,
    context: Arc<Context>,
    server: Option<WebSocketServerHandle>,
    channels: Vec<Arc<RawChannel>>,
    subscribed: Arc<AtomicBool>,
    /// Wall time of simulated time 0 (set when the first message may go).
    epoch: Option<Instant>,
    interrupt: Option<&'static Interrupt>,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer")
            .field("addr", &self.addr)
            .field("pacing", &self.pacing)
            .field("channels", &self.channels.len())
            .finish()
    }
}

impl LiveServer {
    /// Listen on `addr` (port 0: any free port). `interrupt`, when set, ends the wait
    /// for a first client.
    pub fn start(
        addr: SocketAddr,
        pacing: Pacing,
        interrupt: Option<&'static Interrupt>,
    ) -> Result<Self, LiveError> {
        let context = Context::new();
        let subscribed = Arc::new(AtomicBool::new(false));
        let server = WebSocketServer::new()
            .name(concat!("servocell ", env!("CARGO_PKG_VERSION")))
            .context(&context)
            .bind(addr.ip().to_string(), addr.port())
            .listener(Arc::new(FirstSubscription(Arc::clone(&subscribed))))
            .start_blocking()
            .map_err(|e| LiveError {
                addr,
                reason: match e {
                    ::foxglove::FoxgloveError::Bind(io) => io.to_string(),
                    other => other.to_string(),
                },
            })?;
        let addr = SocketAddr::new(addr.ip(), server.port());
        Ok(Self {
            addr,
            pacing,
            context,
            server: Some(server),
            channels: Vec::new(),
            subscribed,
            epoch: None,
            interrupt,
        })
    }

    /// The address listened on (with the port chosen when 0 was asked for).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// `ws://address`, what the Foxglove app opens.
    pub fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }

    /// Advertise a channel with its schema (JSON or protobuf, its messages in the same
    /// encoding); its id for [`Self::log`].
    pub(crate) fn add_channel(
        &mut self,
        topic: &str,
        schema: &crate::foxglove::ChannelSchema,
    ) -> Result<u16, String> {
        let id = u16::try_from(self.channels.len()).map_err(|_| "too many channels".to_owned())?;
        let channel = ChannelBuilder::new(topic)
            .context(&self.context)
            .message_encoding(schema.encoding.name())
            .schema(Schema::new(
                schema.name,
                schema.encoding.schema_encoding(),
                schema.data.to_vec(),
            ))
            .build_raw()
            .map_err(|e| e.to_string())?;
        self.channels.push(channel);
        Ok(id)
    }

    /// Send a message of channel `id` at simulated time `ns`, once a client listens
    /// and, in real time, when its time has come.
    pub(crate) fn log(&mut self, id: u16, ns: u64, data: &[u8]) {
        let epoch = *self.epoch.get_or_insert_with(|| {
            while !self.subscribed.load(Ordering::SeqCst)
                && self.interrupt.is_none_or(|i| i.requested().is_none())
            {
                std::thread::sleep(Duration::from_millis(20));
            }
            Instant::now()
        });
        if self.pacing == Pacing::RealTime {
            let due = epoch + Duration::from_nanos(ns);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
        if let Some(channel) = self.channels.get(usize::from(id)) {
            channel.log_with_meta(data, PartialMetadata { log_time: Some(ns) });
        }
    }

    /// Close the channels and stop the server (idempotent).
    pub(crate) fn stop(&mut self) {
        for c in self.channels.drain(..) {
            c.close();
        }
        if let Some(server) = self.server.take() {
            server.stop().wait_blocking();
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.stop();
    }
}
