//! The node: DDS topics → Foxglove channels, client messages → DDS, the
//! `land` service, behind the subprotocol front ([`crate::shim`]).

use std::{
    collections::{HashMap, HashSet},
    net::SocketAddr,
    process::ExitCode,
    sync::{
        atomic::{AtomicU64, Ordering},
        Arc, Mutex, OnceLock,
    },
    task::Poll,
    time::{Duration, Instant, SystemTime, UNIX_EPOCH},
};

use foxglove::{
    websocket::{
        service::{Handler, Request, Responder, Service, ServiceSchema},
        Capability, ChannelView, Client, ClientChannel, ServerListener, Status,
    },
    ChannelId, Context, PartialMetadata, RawChannel, Schema, WebSocketServerHandle,
};
use futures::StreamExt;
use multirotor_bag::{
    dds::{self, RawReader},
    reader::absolute,
    record::{system_topics, TimeBase},
    schema::OfferedQos,
};
use multirotor_msgs::{to_cdr_bytes, type_info};
use multirotor_ros::{
    qos,
    service::{TriggerClient, TriggerRequest, TriggerResponse},
    topics, BoxError, NodeBuilder, Publisher, RosArgs, Shutdown, StatusLog,
};
use ros2_client::qos::History;

use crate::{
    params::BridgeParams,
    publish::{Incoming, Target},
    shim::{Bound, Front},
};

/// The node's name.
pub const NODE: &str = "multirotor_foxglove";

/// After taking what a topic's readers hold, a forwarding task waits this
/// long before it looks again (as `bag record` does): a 1 kHz topic wakes it
/// about once per pause for a batch instead of once per message.
const BATCH_PAUSE: Duration = Duration::from_millis(2);
/// Most messages taken in one batch.
const MAX_BATCH: usize = 256;
/// How often new topics are looked for in the DDS discovery.
const DISCOVERY_PERIOD: Duration = Duration::from_secs(1);
/// How long a `land` call through the bridge may take.
const LAND_TIMEOUT: Duration = Duration::from_secs(5);
/// tf2's latched topic of static transforms.
pub const TF_STATIC: &str = "/tf_static";
/// Reader history per topic.
const DEPTH: usize = 100;

/// The schema texts of `std_srvs/srv/Trigger`, in the `ros2msg` encoding.
const TRIGGER_REQUEST: &str = "";
const TRIGGER_RESPONSE: &str = "bool success\nstring message\n";

/// One forwarded topic.
struct Forwarded {
    name: String,
    type_name: String,
    latched: bool,
    is_clock: bool,
    channel: Arc<RawChannel>,
    /// The last sequence number per writer (a latched topic has two readers).
    seen: Mutex<HashMap<rustdds::GUID, i64>>,
    /// A latched topic's last message, for clients that subscribe later.
    last: Mutex<Option<Vec<u8>>>,
    /// When the next message may go (with `max_rate`).
    next_at: Mutex<Option<Instant>>,
}

/// What the forwarding tasks share.
struct Shared {
    time: TimeBase,
    sim_time: bool,
    min_interval: Option<Duration>,
    server: OnceLock<WebSocketServerHandle>,
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

impl Forwarded {
    /// A new message from a reader: duplicate dropped, throttled, then logged
    /// with its time; `/clock` also sets the server's time.
    fn take(&self, writer: rustdds::GUID, seq: i64, bytes: Vec<u8>, shared: &Shared) {
        if self.latched {
            let mut seen = self.seen.lock().unwrap_or_else(|p| p.into_inner());
            match seen.get(&writer) {
                Some(&last) if seq <= last => return,
                _ => {
                    seen.insert(writer, seq);
                }
            }
        }
        let log_time = if shared.sim_time {
            let stamp = dds::stamp_ns(&self.type_name, &bytes);
            shared.time.times(self.is_clock, stamp, None).0
        } else {
            now_ns()
        };
        if self.is_clock && shared.sim_time {
            if let Some(s) = shared.server.get() {
                s.broadcast_time(log_time);
            }
        }
        if let (Some(dt), false) = (shared.min_interval, self.latched || self.is_clock) {
            let now = Instant::now();
            let mut next = self.next_at.lock().unwrap_or_else(|p| p.into_inner());
            if next.is_some_and(|n| now < n) {
                return;
            }
            *next = Some(now + dt);
        }
        self.channel
            .log_with_meta(&bytes, PartialMetadata::with_log_time(log_time));
        if self.latched {
            *self.last.lock().unwrap_or_else(|p| p.into_inner()) = Some(bytes);
        }
    }
}

/// What clients ask of the node's loop.
enum FromClient {
    Publish(Incoming),
    Land(Responder),
}

/// The server's callbacks.
struct Listener {
    tx: tokio::sync::mpsc::UnboundedSender<FromClient>,
    topics: Arc<Mutex<HashMap<ChannelId, Arc<Forwarded>>>>,
    /// Client messages refused so far.
    refused: AtomicU64,
    /// What clients may do here (under security: [`ClientRights::secured`]).
    rights: ClientRights,
}

/// What WebSocket clients may make the bridge do on DDS.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct ClientRights {
    /// Publish `goal_pose` and call `land`.
    goal_and_land: bool,
    /// Publish `fault_set` (never under security: the bridge's grant has no
    /// `fault_set`, docs/security.md).
    fault_set: bool,
}

impl ClientRights {
    /// Unsecured every client may do everything; secured, nothing unless
    /// `secured_client_publish`, and never `fault_set`.
    fn of(secured: bool, secured_client_publish: bool) -> ClientRights {
        ClientRights {
            goal_and_land: !secured || secured_client_publish,
            fault_set: !secured,
        }
    }

    /// Why a client may not publish `m` here, if it may not.
    fn refusal(&self, m: &Incoming) -> Option<&'static str> {
        match m {
            Incoming::Goal(_) if !self.goal_and_land => Some(
                "goal_pose from clients is off under security (a WebSocket client has no certificate; parameter secured_client_publish)",
            ),
            Incoming::Faults(_) if !self.fault_set => Some(
                "fault_set from clients is never published under security (the bridge's enclave may not)",
            ),
            _ => None,
        }
    }
}

/// Refusals logged one by one; after them, every [`LOG_EVERY`]-th (a client
/// sending garbage at 1 kHz must not flood the log and `/rosout`).
const LOG_FIRST: u64 = 20;
const LOG_EVERY: u64 = 1000;

impl Listener {
    /// Say why to the client (a warning status), and to the log.
    fn refuse(&self, client: &Client, why: String) {
        let n = self.refused.fetch_add(1, Ordering::Relaxed) + 1;
        if n <= LOG_FIRST || n.is_multiple_of(LOG_EVERY) {
            log::warn!(
                "client {}: {why} ({n} client message(s) refused so far)",
                u32::from(client.id())
            );
        }
        client.send_status(Status::warning(why));
    }
}

impl ServerListener for Listener {
    fn on_client_advertise(&self, client: Client, ch: &ClientChannel) {
        match Target::of_channel(&ch.topic, &ch.encoding, &ch.schema_name) {
            Ok(t) => log::info!(
                "client {} publishes {} ({}) on {}",
                u32::from(client.id()),
                t.type_name(),
                ch.encoding,
                t.topic()
            ),
            Err(why) => self.refuse(&client, format!("refusing its channel: {why}")),
        }
    }

    fn on_message_data(&self, client: Client, ch: &ClientChannel, payload: &[u8]) {
        let decoded = Target::of_channel(&ch.topic, &ch.encoding, &ch.schema_name)
            .and_then(|t| t.decode(&ch.encoding, payload));
        match decoded {
            Ok(m) => match self.rights.refusal(&m) {
                None => {
                    let _ = self.tx.send(FromClient::Publish(m));
                }
                Some(why) => self.refuse(
                    &client,
                    format!("refusing a message on {}: {why}", ch.topic),
                ),
            },
            Err(why) => self.refuse(
                &client,
                format!("refusing a message on {}: {why}", ch.topic),
            ),
        }
    }

    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        // a latched topic's last message, to the new subscriber only
        let t = self
            .topics
            .lock()
            .ok()
            .and_then(|m| m.get(&channel.id()).cloned());
        if let Some(t) = t.filter(|t| t.latched) {
            let last = t.last.lock().ok().and_then(|l| l.clone());
            if let Some(bytes) = last {
                t.channel.log_to_sink(&bytes, client.sink_id());
            }
        }
    }
}

/// The `land` service: handed to the node's loop, which calls the
/// stabilizer's.
struct LandHandler(tokio::sync::mpsc::UnboundedSender<FromClient>);

impl Handler for LandHandler {
    fn call(&self, request: Request, responder: Responder) {
        log::info!(
            "land requested by client {} ({} bytes, {})",
            u32::from(request.client_id()),
            request.payload().len(),
            request.encoding()
        );
        if let Err(e) = self.0.send(FromClient::Land(responder)) {
            if let FromClient::Land(r) = e.0 {
                r.respond_err("the bridge is stopping".into());
            }
        }
    }
}

fn land_service(tx: tokio::sync::mpsc::UnboundedSender<FromClient>) -> Service {
    let schema = ServiceSchema::new("std_srvs/srv/Trigger")
        .with_request(
            "cdr",
            Schema::new(
                "std_srvs/srv/Trigger_Request",
                "ros2msg",
                TRIGGER_REQUEST.as_bytes(),
            ),
        )
        .with_response(
            "cdr",
            Schema::new(
                "std_srvs/srv/Trigger_Response",
                "ros2msg",
                TRIGGER_RESPONSE.as_bytes(),
            ),
        );
    Service::builder(absolute(topics::LAND_SERVICE), schema).handler(LandHandler(tx))
}

/// Call the stabilizer's `land` and answer the client.
async fn land(client: Arc<TriggerClient>, responder: Responder) {
    let call = client.async_call_service(TriggerRequest::default());
    let answer = match tokio::time::timeout(LAND_TIMEOUT, call).await {
        Ok(Ok(r)) => r,
        Ok(Err(e)) => {
            responder.respond_err(format!("land: {e:?}"));
            return;
        }
        Err(_) => {
            responder.respond_err(format!(
                "land: no answer within {} s (is stabilizer_node running?)",
                LAND_TIMEOUT.as_secs()
            ));
            return;
        }
    };
    log::info!("land: {} ({})", answer.success, answer.message);
    match to_cdr_bytes::<TriggerResponse>(&answer) {
        Ok(b) => responder.respond_ok(b),
        Err(e) => responder.respond_err(format!("land: cannot encode the answer: {e}")),
    }
}

fn reader_qos(latched: bool) -> ros2_client::QosProfile {
    let base = if latched {
        qos::latched()
    } else {
        qos::default()
    };
    base.history(History::KeepLast { depth: DEPTH })
}

/// The topics forwarded, and how they are read.
struct Topics {
    dp: rustdds::DomainParticipant,
    sub: rustdds::Subscriber,
    ctx: Arc<Context>,
    shared: Arc<Shared>,
    by_channel: Arc<Mutex<HashMap<ChannelId, Arc<Forwarded>>>>,
    /// Names forwarded or skipped.
    known: HashSet<String>,
}

impl Topics {
    /// Forward `name` of type `type_name`: a Foxglove channel (`cdr`, the
    /// `ros2msg` schema the recorder writes) and its DDS readers.
    fn forward(&mut self, name: &str, type_name: &str, latched: bool) -> Result<(), BoxError> {
        self.known.insert(name.to_string());
        let Some(info) = type_info(type_name) else {
            log::info!("not forwarding {name}: type {type_name} is not known to the bridge");
            return Ok(());
        };
        let channel = self
            .ctx
            .channel_builder(name)
            .message_encoding("cdr")
            .schema(Schema::new(
                info.type_name,
                "ros2msg",
                info.full_definition.as_bytes(),
            ))
            .build_raw()?;
        let mut readers: Vec<RawReader> = vec![dds::reader(
            &self.dp,
            &self.sub,
            name,
            type_name,
            &reader_qos(false),
        )?];
        if latched {
            readers.push(dds::reader(
                &self.dp,
                &self.sub,
                name,
                type_name,
                &reader_qos(true),
            )?);
        }
        let t = Arc::new(Forwarded {
            name: name.to_string(),
            type_name: type_name.to_string(),
            latched,
            is_clock: name == absolute(topics::CLOCK.name),
            channel: Arc::clone(&channel),
            seen: Mutex::new(HashMap::new()),
            last: Mutex::new(None),
            next_at: Mutex::new(None),
        });
        if let Ok(mut m) = self.by_channel.lock() {
            m.insert(channel.id(), Arc::clone(&t));
        }
        for r in readers {
            tokio::spawn(pump(r, Arc::clone(&t), Arc::clone(&self.shared)));
        }
        log::info!(
            "forwarding {name} [{type_name}]{}",
            if latched { " (latched)" } else { "" }
        );
        Ok(())
    }

    /// Topics discovered since the last look, of a known type: forwarded,
    /// latched when a writer offers transient-local.
    fn discover(&mut self, context: &ros2_client::Context) {
        let writers = self.dp.discovered_writers();
        for d in context.discovered_topics() {
            let (Some(name), Some(ty)) = (
                dds::ros_topic_name(&d.name),
                dds::ros_type_name(&d.type_name),
            ) else {
                continue;
            };
            if self.known.contains(&name) {
                continue;
            }
            let latched = writers
                .iter()
                .filter(|w| w.publication_topic_data.topic_name == d.name)
                .any(|w| OfferedQos::from_discovered(w).transient_local);
            if let Err(e) = self.forward(&name, &ty, latched) {
                log::warn!("cannot forward {name}: {e}");
            }
        }
    }
}

/// Take a reader's messages in batches until the node stops.
async fn pump(r: RawReader, t: Arc<Forwarded>, shared: Arc<Shared>) {
    let take = |item: rustdds::dds::ReadResult<
        rustdds::no_key::DeserializedCacheChange<dds::RawSample>,
    >| match item {
        Ok(d) => {
            let seq = i64::from(d.sequence_number);
            t.take(d.writer_guid, seq, d.sample.bytes, &shared)
        }
        Err(e) => log::warn!("read error on {}: {e}", t.name),
    };
    let mut stream = std::pin::pin!(r.as_async_stream());
    // the first message: no CPU while the topic is quiet ...
    while let Some(item) = stream.next().await {
        take(item);
        // ... then whatever else has arrived
        for _ in 1..MAX_BATCH {
            match futures::poll!(stream.next()) {
                Poll::Ready(Some(item)) => take(item),
                _ => break,
            }
        }
        tokio::time::sleep(BATCH_PAUSE).await;
    }
}

/// The node until SIGINT/SIGTERM, on the caller's tokio runtime.
pub async fn run(ros: RosArgs) -> Result<(), BoxError> {
    let mut shutdown = Shutdown::new()?;
    let (mut node, params) = NodeBuilder::new(NODE).args(ros).build::<BridgeParams>()?;
    let p = params.get();
    let rights = ClientRights::of(node.secured(), p.secured_client_publish);
    // only the writers and the client the clients may use: under security
    // the bridge's grant has no fault_set (docs/security.md)
    let goals: Option<Publisher<_>> = if rights.goal_and_land {
        Some(node.advertise(topics::GOAL_POSE)?)
    } else {
        None
    };
    let faults: Option<Publisher<_>> = if rights.fault_set {
        Some(node.advertise(topics::FAULT_SET)?)
    } else {
        None
    };
    let land_client = if rights.goal_and_land {
        Some(Arc::new(node.trigger_client(topics::LAND_SERVICE)?))
    } else {
        None
    };
    if node.secured() {
        log::info!(
            "secured: WebSocket clients {} (secured_client_publish:={}), never fault_set",
            if rights.goal_and_land {
                "may publish goal_pose and call land"
            } else {
                "may only watch: no goal_pose, no land"
            },
            p.secured_client_publish
        );
    }

    // fronts first: a port in use fails before anything else starts
    let mut fronts = vec![Bound::bind(&Front::Tcp(SocketAddr::new(p.address, p.port))).await?];
    if let Some(path) = &p.unix_socket {
        fronts.push(Bound::bind(&Front::Unix(path.clone())).await?);
    }

    let ctx = Context::new();
    let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
    let by_channel = Arc::new(Mutex::new(HashMap::new()));
    let mut capabilities = Vec::new();
    if rights.goal_and_land || rights.fault_set {
        capabilities.push(Capability::ClientPublish);
    }
    if rights.goal_and_land {
        capabilities.push(Capability::Services);
    }
    if p.sim_time {
        capabilities.push(Capability::Time);
    }
    let server = ctx
        .websocket_server()
        .name(NODE)
        .bind("127.0.0.1", 0)
        .capabilities(capabilities)
        .supported_encodings(crate::publish::ENCODINGS)
        .message_backlog_size(p.backlog)
        .listener(Arc::new(Listener {
            tx: tx.clone(),
            topics: Arc::clone(&by_channel),
            refused: AtomicU64::new(0),
            rights,
        }))
        .services(land_client.is_some().then(|| land_service(tx)))
        .start()
        .await?;
    let backend = SocketAddr::from(([127, 0, 0, 1], server.port()));
    log::info!("the SDK's server, behind the front: {backend}");
    for f in fronts {
        log::info!("listening on {} (subprotocols foxglove.websocket.v1, foxglove.sdk.v1, foxglove.sdk.v1.1)", f.describe());
        if let Some(port) = f.port() {
            // the one line tests and scripts read
            eprintln!("{NODE}: port {port}");
        }
        tokio::spawn(f.serve(backend));
    }
    let shared = Arc::new(Shared {
        time: TimeBase::new(p.sim_time),
        sim_time: p.sim_time,
        // clamped: a tiny max_rate cannot overflow a Duration
        min_interval: (p.max_rate > 0.0).then(|| multirotor_ros::runtime::secs(1.0 / p.max_rate)),
        server: OnceLock::new(),
    });
    let _ = shared.server.set(server);

    let dp = node.context().domain_participant().clone();
    let sub = dp
        .create_subscriber(&rustdds::QosPolicyBuilder::new().build())
        .map_err(|e| format!("subscriber: {e}"))?;
    let mut topics = Topics {
        dp,
        sub,
        ctx: Arc::clone(&ctx),
        shared: Arc::clone(&shared),
        by_channel,
        known: HashSet::new(),
    };
    // the system's topics at once (docs/interfaces.md: what the recorder
    // records), then whatever else the discovery finds
    for t in system_topics() {
        topics.forward(&t.name, t.type_name, t.latched)?;
    }
    // tf2's static transforms (the plant's rotor frames are among the
    // system's topics; any other publisher's too)
    if !topics.known.contains(TF_STATIC) {
        topics.forward(TF_STATIC, topics::TF.type_name(), true)?;
    }
    let mut errors = StatusLog::new();
    let mut look = tokio::time::interval(DISCOVERY_PERIOD);
    look.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tokio::select! {
            signal = shutdown.recv() => {
                log::info!("{signal:?}: stopping");
                break;
            }
            Some(m) = rx.recv() => match m {
                FromClient::Publish(Incoming::Goal(g)) => if let Some(goals) = &goals {
                    log::info!("goal_pose from a client: ({:.3}, {:.3}, {:.3}) in {}", g.pose.position.x, g.pose.position.y, g.pose.position.z, g.header.frame_id);
                    goals.publish_or_report(g, &mut errors);
                }
                FromClient::Publish(Incoming::Faults(f)) => if let Some(faults) = &faults {
                    log::info!("fault_set from a client: {:?}", f.failed_motors);
                    faults.publish_or_report(f, &mut errors);
                }
                FromClient::Land(responder) => match &land_client {
                    Some(c) => {
                        tokio::spawn(land(Arc::clone(c), responder));
                    }
                    None => responder.respond_err("land from clients is off under security (parameter secured_client_publish)".into()),
                },
            },
            _ = look.tick() => topics.discover(node.context()),
        }
    }
    node.shutdown().await;
    Ok(())
}

/// Run the node until SIGINT/SIGTERM.
pub fn main(ros: RosArgs) -> ExitCode {
    multirotor_ros::runtime::run_node(NODE, run(ros))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clients_rights_unsecured_secured_and_with_the_parameter() {
        let goal = Incoming::Goal(Default::default());
        let faults = Incoming::Faults(Default::default());
        let open = ClientRights::of(false, false);
        assert_eq!(open, ClientRights::of(false, true));
        assert!(open.refusal(&goal).is_none() && open.refusal(&faults).is_none());
        let shut = ClientRights::of(true, false);
        assert!(shut
            .refusal(&goal)
            .is_some_and(|w| w.contains("secured_client_publish")));
        assert!(shut.refusal(&faults).is_some());
        let allowed = ClientRights::of(true, true);
        assert!(allowed.refusal(&goal).is_none());
        assert!(allowed
            .refusal(&faults)
            .is_some_and(|w| w.contains("never")));
    }
}
