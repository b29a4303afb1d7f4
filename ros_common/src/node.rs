//! The node: creation from the environment and ROS arguments, publishers,
//! subscriptions as async streams, matching, parameters, shutdown.

use std::{
    collections::HashMap,
    pin::Pin,
    sync::{Arc, Mutex},
    task::{Context as TaskContext, Poll},
    time::{Duration, Instant},
};

use futures::Stream;
use multirotor_msgs::{builtin_interfaces, RosMessage};
use ros2_client::{
    Context, Gid, MessageInfo, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue,
    QosProfile,
};
use tokio::sync::watch;

use crate::{
    args::RosArgs,
    env::RosEnv,
    error::RosError,
    logging::{self, LogConfig, StatusLog},
    params::{ParamState, Parameters, Params},
    qos,
    resolve::{resolve, Resolved},
    topics::TopicSpec,
};

/// Creates a [`RosNode`]: name and namespace from `-r __node:=` /
/// `-r __ns:=`, parameters from their defaults, `--params-file` and `-p`,
/// DDS domain and interfaces from `ROS_DOMAIN_ID` and
/// `ROS_AUTOMATIC_DISCOVERY_RANGE`, security from `ROS_SECURITY_*` with the
/// enclave of `--enclave`, else `/` and the node's name
/// ([`crate::security`]).
pub struct NodeBuilder {
    default_name: String,
    args: RosArgs,
    env: Option<RosEnv>,
    context: Option<Context>,
    install_logger: bool,
}

impl NodeBuilder {
    /// A builder for the node normally called `default_name` (e.g.
    /// `plant_node`).
    pub fn new(default_name: &str) -> NodeBuilder {
        NodeBuilder {
            default_name: default_name.to_string(),
            args: RosArgs::default(),
            env: None,
            context: None,
            install_logger: true,
        }
    }

    /// The ROS arguments (from [`RosArgs::from_env`]).
    pub fn args(mut self, args: RosArgs) -> NodeBuilder {
        self.args = args;
        self
    }

    /// Use this environment instead of reading the process's.
    pub fn env(mut self, env: RosEnv) -> NodeBuilder {
        self.env = Some(env);
        self
    }

    /// Share an existing context (one DDS participant for several nodes).
    pub fn context(mut self, context: Context) -> NodeBuilder {
        self.context = Some(context);
        self
    }

    /// Do not install the stderr + `/rosout` logger (it is installed by
    /// default).
    pub fn without_logger(mut self) -> NodeBuilder {
        self.install_logger = false;
        self
    }

    /// Create the node with the typed parameter set `P` (use `()` for none),
    /// and start its background spinner (parameter services, discovery).
    pub fn build<P: Parameters>(self) -> Result<(RosNode, Params<P>), RosError> {
        let args = self.args;
        let original = self.default_name;
        // name, namespace and parameters: no DDS yet
        let Resolved {
            name,
            namespace,
            fqn,
            values,
            params: initial,
            use_sim_time,
            unknown,
        } = resolve::<P>(&args, &original)?;

        if self.install_logger {
            let level = args.log_level_for(&name).unwrap_or(log::LevelFilter::Info);
            // The ROS logger name: namespace and name joined by dots.
            let logger_name = fqn.trim_start_matches('/').replace('/', ".");
            logging::init(&LogConfig {
                node_name: logger_name,
                level,
                external_level: if args.external_lib_logs {
                    level
                } else {
                    log::LevelFilter::Off
                },
                stderr: args.stdout_logs,
            });
        }
        let specs = P::declare();
        for name in unknown {
            let known: Vec<&str> = specs.iter().map(|s| s.name.as_str()).collect();
            log::warn!(
                "ignoring parameter `{name}`: {fqn} has no such parameter (it has: {})",
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                }
            );
        }

        let shared_values = Arc::new(Mutex::new(values.clone()));
        let (tx, rx) = watch::channel(initial);
        let state = Arc::new(ParamState::<P> {
            specs: specs.clone(),
            values: Arc::clone(&shared_values),
            tx,
        });
        let mut options = NodeOptions::new().enable_rosout(args.rosout_logs);
        for spec in &specs {
            let v = values
                .0
                .get(&spec.name)
                .cloned()
                .unwrap_or_else(|| spec.default.clone());
            options = options.declare_parameter(&spec.name, v);
        }
        if let Some(b) = use_sim_time {
            options = options.declare_parameter("use_sim_time", ParameterValue::Boolean(b));
        }
        let (s1, s2) = (Arc::clone(&state), Arc::clone(&state));
        options = options
            .parameter_validator(Box::new(move |n, v| s1.validate(n, v)))
            .parameter_set_action(Box::new(move |n, v| s2.apply(n, v)));

        let mut secured = false;
        let context = match self.context {
            Some(c) => c,
            None => {
                let env = match self.env {
                    Some(env) => env,
                    None => RosEnv::from_env()?,
                };
                // the enclave: `--enclave`, else the environment's, else
                // the node's name (ROS_SECURITY_ENCLAVE_OVERRIDE wins over all)
                let env = match (&args.enclave, &env.enclave) {
                    (Some(e), _) => env.clone().enclave(e),
                    (None, Some(_)) => env,
                    (None, None) => env.clone().enclave(&format!("/{name}")),
                };
                secured = matches!(
                    env.security_decision(),
                    Ok(crate::security::Decision::Secure { .. })
                );
                env.context()?
            }
        };
        let node_name = NodeName::new(&namespace, &name).map_err(|e| RosError::Node {
            name: fqn.clone(),
            reason: e.to_string(),
        })?;
        let mut node = context
            .new_node(node_name, options)
            .map_err(|e| RosError::Node {
                name: fqn.clone(),
                reason: e.to_string(),
            })?;
        let spinner = node.spinner().map_err(|e| RosError::Node {
            name: fqn.clone(),
            reason: format!("cannot create spinner: {e}"),
        })?;
        // The spinner serves the parameter services and tracks discovery. It
        // runs on a thread of its own so that it neither needs nor blocks the
        // node's tokio runtime.
        let spin_name = fqn.clone();
        let spinner = std::thread::Builder::new()
            .name(format!("spin {name}"))
            .spawn(move || {
                if let Err(e) = futures::executor::block_on(spinner.spin()) {
                    log::error!("spinner of {spin_name} stopped: {e}");
                }
            })
            .map_err(|e| RosError::Node {
                name: fqn.clone(),
                reason: format!("cannot start spinner thread: {e}"),
            })?;
        if self.install_logger && args.rosout_logs {
            logging::attach_rosout(Some(node.logging_handle()));
        }
        let node = RosNode {
            node,
            context,
            name,
            namespace,
            original_name: original,
            args,
            secured,
            spinner: Some(spinner),
        };
        Ok((node, Params::new(rx, shared_values)))
    }
}

/// A running ROS 2 node.
///
/// Create it with [`NodeBuilder`]; create publishers and subscriptions with
/// [`RosNode::advertise`] / [`RosNode::subscribe`] (typed [`TopicSpec`]s
/// from [`crate::topics`]) or [`RosNode::publisher`] /
/// [`RosNode::subscription`] (any name and QoS); end it with
/// [`RosNode::shutdown`].
pub struct RosNode {
    // Dropped in this order: the node before its context.
    node: Node,
    context: Context,
    name: String,
    namespace: String,
    original_name: String,
    args: RosArgs,
    secured: bool,
    spinner: Option<std::thread::JoinHandle<()>>,
}

impl RosNode {
    /// The node name (after `-r __node:=`).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The namespace (after `-r __ns:=`), `/` by default.
    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// `/namespace/name`.
    pub fn fully_qualified_name(&self) -> String {
        self.node.fully_qualified_name()
    }

    /// Whether the node's participant joined a secured domain (SROS2, its
    /// enclave loaded; docs/security.md). False for a shared context.
    pub fn secured(&self) -> bool {
        self.secured
    }

    /// The DDS domain id.
    pub fn domain_id(&self) -> u16 {
        self.context.domain_id()
    }

    /// The fully qualified name `topic` resolves to for this node
    /// (namespace, `~`, and `-r from:=to` remaps applied).
    pub fn resolve_topic(&self, topic: &str) -> Result<String, RosError> {
        Ok(self
            .args
            .resolve_topic(topic, &self.namespace, &self.name, &self.original_name)?)
    }

    fn dds_topic<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: &QosProfile,
        what: &'static str,
    ) -> Result<(String, ros2_client::dds::rustdds::Topic), RosError> {
        let full = self.resolve_topic(topic)?;
        let name = Name::parse(&full).map_err(|e| RosError::TopicName {
            name: full.clone(),
            reason: e.to_string(),
        })?;
        let t = self
            .node
            .create_topic(&name, MessageTypeName::new(M::PACKAGE, M::NAME), qos)
            .map_err(|e| RosError::Create {
                what,
                topic: full.clone(),
                reason: e.to_string(),
            })?;
        Ok((full, t))
    }

    /// A publisher of `M` on `topic` (relative names go under the namespace)
    /// with the given QoS (see [`crate::qos`]).
    pub fn publisher<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<Publisher<M>, RosError> {
        let (full, t) = self.dds_topic::<M>(topic, &qos, "publisher")?;
        let inner = self
            .node
            .create_publisher::<M>(&t, Some(qos))
            .map_err(|e| RosError::Create {
                what: "publisher",
                topic: full.clone(),
                reason: e.to_string(),
            })?;
        Ok(Publisher { inner, topic: full })
    }

    /// A publisher for a project topic, with its QoS (latched topics are
    /// published transient-local).
    pub fn advertise<M: RosMessage>(
        &mut self,
        spec: TopicSpec<M>,
    ) -> Result<Publisher<M>, RosError> {
        self.publisher(spec.name, spec.publisher_qos())
    }

    fn reader<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<(String, ros2_client::Subscription<M>), RosError> {
        let (full, t) = self.dds_topic::<M>(topic, &qos, "subscription")?;
        let sub = self
            .node
            .create_subscription::<M>(&t, Some(qos))
            .map_err(|e| RosError::Create {
                what: "subscription",
                topic: full.clone(),
                reason: e.to_string(),
            })?;
        Ok((full, sub))
    }

    /// A subscription to `M` on `topic` with the given QoS, as an async
    /// stream.
    pub fn subscription<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<Subscription<M>, RosError> {
        let (full, reader) = self.reader::<M>(topic, qos)?;
        Ok(Subscription::new(full, vec![reader], false))
    }

    /// A subscription to a project topic.
    ///
    /// A volatile topic gets one reliable, volatile reader. A latched topic
    /// gets two readers merged into one stream: a volatile one, which
    /// matches every publisher (rclpy's default ones included), and a
    /// transient-local one, which also receives the last message a latched
    /// publisher sent before we joined. A message that arrives through both
    /// is delivered once, and an older message from a publisher is never
    /// delivered after a newer one.
    pub fn subscribe<M: RosMessage>(
        &mut self,
        spec: TopicSpec<M>,
    ) -> Result<Subscription<M>, RosError> {
        if !spec.latched {
            return self.subscription(spec.name, qos::default());
        }
        let (full, volatile) = self.reader::<M>(spec.name, qos::default())?;
        let (_, latched) = self.reader::<M>(spec.name, qos::latched())?;
        Ok(Subscription::new(full, vec![volatile, latched], true))
    }

    /// How many subscriptions `publisher` is matched with now.
    pub fn matched_subscriptions<M: RosMessage>(&self, publisher: &Publisher<M>) -> usize {
        publisher.inner.get_subscription_count(&self.node)
    }

    /// How many publishers `subscription` is matched with now.
    pub fn matched_publishers<M: RosMessage>(&self, subscription: &Subscription<M>) -> usize {
        subscription
            .readers
            .iter()
            .map(|r| r.get_publisher_count(&self.node))
            .max()
            .unwrap_or(0)
    }

    /// How many transient-local publishers a latched `subscription` is
    /// matched with now (those serve their last message to a reader that
    /// joins later); 0 for a volatile subscription.
    pub fn matched_latched_publishers<M: RosMessage>(
        &self,
        subscription: &Subscription<M>,
    ) -> usize {
        match subscription.readers.as_slice() {
            [_, latched] => latched.get_publisher_count(&self.node),
            _ => 0,
        }
    }

    async fn wait_count(
        &self,
        what: String,
        n: usize,
        timeout: Duration,
        count: impl Fn() -> usize,
    ) -> Result<usize, RosError> {
        let start = Instant::now();
        loop {
            let c = count();
            if c >= n {
                return Ok(c);
            }
            if start.elapsed() >= timeout {
                return Err(RosError::Timeout {
                    what: format!("{what} (have {c})"),
                    waited: timeout,
                });
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }

    /// Wait until `publisher` is matched with at least `n` subscriptions
    /// (a message published before a subscription matched does not reach it,
    /// unless the topic is latched). Returns the count.
    pub async fn wait_for_subscriptions<M: RosMessage>(
        &self,
        publisher: &Publisher<M>,
        n: usize,
        timeout: Duration,
    ) -> Result<usize, RosError> {
        self.wait_count(
            format!("{n} subscription(s) on {}", publisher.topic),
            n,
            timeout,
            || self.matched_subscriptions(publisher),
        )
        .await
    }

    /// Wait until `subscription` is matched with at least `n` publishers.
    pub async fn wait_for_publishers<M: RosMessage>(
        &self,
        subscription: &Subscription<M>,
        n: usize,
        timeout: Duration,
    ) -> Result<usize, RosError> {
        self.wait_count(
            format!("{n} publisher(s) on {}", subscription.topic),
            n,
            timeout,
            || self.matched_publishers(subscription),
        )
        .await
    }

    /// Set one of the node's parameters locally (validated like a remote
    /// `set_parameters`, and announced to [`Params::changed`]).
    pub fn set_parameter(&self, name: &str, value: ParameterValue) -> Result<(), RosError> {
        self.node
            .set_parameter(name, value)
            .map_err(|reason| RosError::SetParameter {
                name: name.to_string(),
                reason,
            })
    }

    /// A parameter's current value.
    pub fn get_parameter(&self, name: &str) -> Option<ParameterValue> {
        self.node.get_parameter(name)
    }

    /// The node's clock (simulated when `use_sim_time` is true and `/clock`
    /// is published by a RustDDS node, see the crate docs).
    pub fn now(&self) -> builtin_interfaces::Time {
        builtin_interfaces::Time::from_nanos(self.node.time_now().to_nanos())
    }

    /// The ros2-client node, for what this crate does not wrap.
    pub fn ros2_node(&mut self) -> &mut Node {
        &mut self.node
    }

    /// The ros2-client context (one DDS DomainParticipant).
    pub fn context(&self) -> &Context {
        &self.context
    }

    /// Stop the spinner, wait (up to 2 s) for it to finish, and drop the
    /// node and its DDS participant so that peers see it leave.
    pub async fn shutdown(mut self) {
        log::info!("shutting down");
        logging::attach_rosout(None);
        self.node.stop_spinner();
        if let Some(handle) = self.spinner.take() {
            let joined = tokio::task::spawn_blocking(move || handle.join());
            if tokio::time::timeout(Duration::from_secs(2), joined)
                .await
                .is_err()
            {
                log::warn!("the spinner did not stop within 2 s");
            }
        }
    }
}

/// A typed publisher.
pub struct Publisher<M: RosMessage> {
    inner: ros2_client::Publisher<M>,
    topic: String,
}

impl<M: RosMessage> Publisher<M> {
    /// Publish `msg` (does not block beyond the reliable writer's short
    /// wait when its history is full).
    pub fn publish(&self, msg: M) -> Result<(), RosError> {
        self.inner.publish(msg).map_err(|e| RosError::Publish {
            topic: self.topic.clone(),
            reason: e.to_string(),
        })
    }

    /// Publish `msg`; a failure is reported (warning, rate-limited by
    /// `errors`) instead of returned: a node goes on when one message could
    /// not be written. False if it failed.
    pub fn publish_or_report(&self, msg: M, errors: &mut StatusLog) -> bool {
        match self.publish(msg) {
            Ok(()) => true,
            Err(e) => {
                errors.report(log::Level::Warn, e.to_string());
                false
            }
        }
    }

    /// Publish, waiting asynchronously instead of blocking when the writer's
    /// history is full.
    pub async fn publish_async(&self, msg: M) -> Result<(), RosError> {
        self.inner
            .async_publish(msg)
            .await
            .map_err(|e| RosError::Publish {
                topic: self.topic.clone(),
                reason: e.to_string(),
            })
    }

    /// The resolved topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// The ros2-client publisher.
    pub fn inner(&self) -> &ros2_client::Publisher<M> {
        &self.inner
    }
}

/// A typed subscription: an async [`Stream`] of messages (cancel-safe
/// [`Subscription::recv`] for `tokio::select!`). Messages that fail to
/// deserialize (malformed CDR) are dropped, counted ([`Subscription::dropped`])
/// and logged with the running count.
///
/// Receiving polls the DDS readers directly from the task that awaits
/// `recv`: RustDDS's reader thread wakes that task itself, with no
/// forwarding task or channel in between (one thread wake-up less per
/// message, which is most of a lockstep step's cost; see `loop_bench`).
/// Messages wait in the readers' histories (the QoS depth) until taken.
pub struct Subscription<M: RosMessage> {
    readers: Vec<ros2_client::Subscription<M>>,
    /// The reader polled first next time (round robin, so that one busy
    /// reader cannot starve the other).
    next: usize,
    /// Malformed messages dropped so far, per reader.
    dropped: Vec<u64>,
    /// Last sequence number seen per publisher, when deduplicating.
    last_seq: Option<HashMap<Gid, i64>>,
    /// Messages a publisher announced and left without delivering
    /// ([`crate::lost`]), and when the readers' statuses were last looked at.
    lost: u64,
    status_checked: Instant,
    topic: String,
}

/// Most samples taken in one poll before yielding (bad or duplicate
/// samples are skipped in a loop; this keeps one poll bounded).
const MAX_TAKES_PER_POLL: usize = 64;

impl<M: RosMessage> Subscription<M> {
    fn new(topic: String, readers: Vec<ros2_client::Subscription<M>>, dedup: bool) -> Self {
        Subscription {
            dropped: vec![0; readers.len()],
            readers,
            next: 0,
            last_seq: dedup.then(HashMap::new),
            lost: 0,
            status_checked: Instant::now(),
            topic,
        }
    }

    /// Drain the readers' DDS statuses; count and report the messages lost
    /// ([`crate::lost`]).
    fn check_status(&mut self) {
        self.status_checked = Instant::now();
        for reader in &self.readers {
            while let Some(status) = reader.try_recv_status() {
                let ros2_client::dds::rustdds::DataReaderStatus::SampleLost {
                    count,
                    writer,
                    last_lost,
                } = status
                else {
                    continue;
                };
                let gid = Gid::from(writer);
                let last_lost = i64::from(last_lost);
                let delivered = self.last_seq.as_ref().and_then(|s| s.get(&gid).copied());
                if !crate::lost::missed(delivered, last_lost) {
                    log::debug!(
                        "{}: publisher {gid:?} left with message #{last_lost} undelivered to one reader; a newer one (#{delivered:?}) came",
                        self.topic
                    );
                    continue;
                }
                let n = u64::try_from(count.count_change()).unwrap_or(0);
                self.lost += n;
                log::warn!(
                    "lost {n} message(s) on {}: publisher {gid:?} announced them (the newest #{last_lost}) and left before they arrived ({} lost so far); publish again and keep the publisher alive longer (ros2 topic pub --keep-alive 1)",
                    self.topic,
                    self.lost
                );
            }
        }
    }

    /// Messages lost so far: announced by a latched publisher that left
    /// before they reached this subscription ([`crate::lost`]; counted on
    /// transient-local readers only, so 0 for a volatile topic).
    pub fn lost(&mut self) -> u64 {
        self.check_status();
        self.lost
    }

    fn accept(&mut self, info: &MessageInfo) -> bool {
        let Some(seen) = self.last_seq.as_mut() else {
            return true;
        };
        let seq = info.sequence_number();
        match seen.get(&info.publisher_gid()) {
            Some(&last) if seq <= last => false,
            _ => {
                seen.insert(info.publisher_gid(), seq);
                true
            }
        }
    }

    /// One sample from the first reader that has one, starting at `next`;
    /// `Pending` (with the waker left in every reader) if none has.
    fn poll_take(
        &mut self,
        cx: &mut TaskContext<'_>,
    ) -> Poll<(usize, ros2_client::ReadResult<(M, MessageInfo)>)> {
        let n = self.readers.len();
        for i in 0..n {
            let idx = (self.next + i) % n;
            // A fresh stream per poll: it only borrows the reader, and the
            // waker it registers is kept by the reader itself.
            let mut stream = std::pin::pin!(self.readers[idx].async_stream());
            if let Poll::Ready(Some(item)) = stream.as_mut().poll_next(cx) {
                self.next = (idx + 1) % n;
                return Poll::Ready((idx, item));
            }
        }
        Poll::Pending
    }

    fn poll_recv_with_info(&mut self, cx: &mut TaskContext<'_>) -> Poll<Option<(M, MessageInfo)>> {
        for _ in 0..MAX_TAKES_PER_POLL {
            match self.poll_take(cx) {
                Poll::Ready((_, Ok((m, info)))) => {
                    if self.accept(&info) {
                        return Poll::Ready(Some((m, info)));
                    }
                }
                Poll::Ready((reader, Err(e))) => {
                    // a latched topic's two readers may both get the same
                    // sample: count per reader, report the larger count
                    self.dropped[reader] += 1;
                    log::warn!(
                        "dropping a malformed message on {} ({} so far): {e}",
                        self.topic,
                        self.dropped()
                    );
                }
                Poll::Pending => {
                    // the statuses when every reader is empty: a sample one
                    // reader lost but the other has is taken first
                    if self.status_checked.elapsed() >= crate::lost::STATUS_PERIOD {
                        self.check_status();
                    }
                    return Poll::Pending;
                }
            }
        }
        // more to skip: let other tasks run first
        cx.waker().wake_by_ref();
        Poll::Pending
    }

    /// The next message; `None` only if the subscription ended. Cancel-safe:
    /// a message is taken from DDS only in the poll that returns it.
    pub async fn recv(&mut self) -> Option<M> {
        self.recv_with_info().await.map(|(m, _)| m)
    }

    /// The next message with its DDS metadata (publisher, sequence number,
    /// source timestamp).
    pub async fn recv_with_info(&mut self) -> Option<(M, MessageInfo)> {
        futures::future::poll_fn(|cx| self.poll_recv_with_info(cx)).await
    }

    /// A message if one is waiting.
    pub fn try_recv(&mut self) -> Option<M> {
        self.try_recv_with_info().map(|(m, _)| m)
    }

    /// A message with its DDS metadata if one is waiting.
    pub fn try_recv_with_info(&mut self) -> Option<(M, MessageInfo)> {
        let mut cx = TaskContext::from_waker(futures::task::noop_waker_ref());
        match self.poll_recv_with_info(&mut cx) {
            Poll::Ready(Some(m)) => Some(m),
            _ => None,
        }
    }

    /// The resolved topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// How many malformed messages (that did not deserialize) were dropped.
    /// (A latched topic has two readers that may both see a sample: the
    /// larger of their counts.)
    pub fn dropped(&self) -> u64 {
        self.dropped.iter().copied().max().unwrap_or(0)
    }
}

// Nothing in a subscription is pinned (streams are made afresh per poll).
impl<M: RosMessage> Unpin for Subscription<M> {}

impl<M: RosMessage> Stream for Subscription<M> {
    type Item = M;
    fn poll_next(self: Pin<&mut Self>, cx: &mut TaskContext<'_>) -> Poll<Option<M>> {
        self.get_mut()
            .poll_recv_with_info(cx)
            .map(|o| o.map(|(m, _)| m))
    }
}
