//! The Zenoh rows: the message's bytes put on a key and received by a
//! subscriber in the other process, over a loopback TCP link; with
//! Zenoh's shared-memory transport on (`zenoh-shm`), payloads of 3 KB and
//! more travel in shared memory and the TCP link carries only their
//! descriptors. Pong listens on a free loopback port and prints it with
//! `ready`; ping connects there.

use super::{EndpointArgs, Link, PEER_TIMEOUT, Role, Transport, await_peer, ready};
use crate::clock::now_ns;
use crate::payload::Payload;
use anyhow::Context as _;
use zenoh::Wait as _;
use zenoh::qos::CongestionControl;

pub(super) struct ZenohLink<P: Payload> {
    _session: zenoh::Session,
    publisher: zenoh::pubsub::Publisher<'static>,
    subscriber:
        zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    proto: Box<P>,
}

impl<P: Payload> ZenohLink<P> {
    pub(super) fn open(args: &EndpointArgs) -> anyhow::Result<Self> {
        let z = |e: zenoh::Error| anyhow::anyhow!("{e}");
        let mut config = zenoh::Config::default();
        let mut set = |k: &str, v: String| config.insert_json5(k, &v).map_err(z);
        set("scouting/multicast/enabled", "false".into())?;
        set(
            "transport/shared_memory/enabled",
            (args.transport == Transport::ZenohShm).to_string(),
        )?;
        let port = match args.role {
            Role::Pong => {
                let port = std::net::TcpListener::bind("127.0.0.1:0")
                    .and_then(|l| l.local_addr())
                    .context("finding a free loopback port")?
                    .port();
                set("listen/endpoints", format!("[\"tcp/127.0.0.1:{port}\"]"))?;
                port.to_string()
            }
            Role::Ping => {
                let port = args
                    .addr
                    .clone()
                    .context("--addr (pong's TCP port) is required")?;
                set("connect/endpoints", format!("[\"tcp/127.0.0.1:{port}\"]"))?;
                port
            }
        };
        let session = zenoh::open(config).wait().map_err(z)?;
        let (out, inp) = super::my_services(args);
        // A publisher drops a message by default when its transmission
        // queue stays full for a moment (a 1 MiB message is sixteen 64 KB
        // fragments), which a loaded machine can cause; one lost message
        // stalls a ping-pong for good. A request-reply benchmark waits
        // instead, as the socket rows do.
        let publisher = session
            .declare_publisher(out)
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(z)?;
        let subscriber = session.declare_subscriber(inp).wait().map_err(z)?;
        ready(if args.role == Role::Pong { &port } else { "" });
        Ok(Self {
            _session: session,
            publisher,
            subscriber,
            proto: crate::payload::boxed_prototype::<P>(),
        })
    }
}

impl<P: Payload> Link for ZenohLink<P> {
    fn connect(&mut self) -> anyhow::Result<()> {
        let publisher = &self.publisher;
        await_peer("zenoh subscriber", || {
            publisher
                .matching_status()
                .wait()
                .is_ok_and(|s| s.matching())
        })
    }
    fn send_fresh(&mut self) -> anyhow::Result<()> {
        self.proto.fill_data();
        self.send()
    }
    fn send(&mut self) -> anyhow::Result<()> {
        self.proto.header_mut().stamp_ns = now_ns();
        self.publisher
            .put(self.proto.as_bytes().to_vec())
            .wait()
            .map_err(|e| anyhow::anyhow!("zenoh put: {e}"))
    }
    fn recv(&mut self) -> anyhow::Result<(u64, u64)> {
        let sample = self
            .subscriber
            .recv_timeout(PEER_TIMEOUT)
            .map_err(|e| anyhow::anyhow!("zenoh receive: {e}"))?
            .context("no message from the peer within the timeout")?;
        // An owned copy, as the socket rows decode one.
        let bytes = sample.payload().to_bytes();
        let m = P::from_bytes(&bytes).context("a message of another size")?;
        Ok((m.header().stamp_ns, now_ns()))
    }
}
