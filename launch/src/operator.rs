//! `multirotor_launch pub` and `multirotor_launch echo`: `ros2 topic pub` and
//! `ros2 topic echo` for the node set's messages, secured or not (rclpy
//! here has no security plugins, docs/security.md).
//!
//! Both are one ROS node called `operator` whose enclave is `/operator`
//! unless `--enclave /NAME` says otherwise (the node is then called `NAME`,
//! the enclave's last part, so that the enclave's own parameter-service
//! grant fits it; `ROS_SECURITY_ENCLAVE_OVERRIDE` still wins, as
//! everywhere). `pub` waits until every matched subscription has
//! acknowledged its last message (at most `--ack-timeout`). Without the SROS2 environment they run
//! unsecured, like any of our nodes. A topic of the node set
//! (`ros_common::topics`) gets its own QoS (a latched topic is published
//! transient-local, and read so that its last message reaches a late
//! echo); any other topic the default QoS, its type given.

use std::time::{Duration, Instant};

use clap::Parser;
use multirotor_msgs::{type_info, visit_type, RosMessage, TypeVisitor};
use multirotor_ros::{
    qos, topics, BoxError, NodeBuilder, Publisher, RosArgs, RosNode, Shutdown, TopicSpec,
};

use crate::message_yaml;

/// `multirotor_launch pub`: publish a message given as YAML.
#[derive(Parser, Debug, Clone)]
#[command(
    name = "multirotor_launch pub",
    about = "Publish a message given as YAML on a topic, as `ros2 topic pub` does, secured under an enclave when ROS_SECURITY_* say so (run inside scripts/netns)"
)]
pub struct PubArgs {
    /// The enclave (default /operator).
    #[arg(long, short = 'e', value_name = "/NAME")]
    pub enclave: Option<String>,
    /// Publish one message, stay --keep-alive seconds, exit.
    #[arg(long, short = '1')]
    pub once: bool,
    /// Publish this many messages, then exit (0: until interrupted).
    #[arg(long, short = 't', default_value_t = 0)]
    pub times: u64,
    /// Messages a second.
    #[arg(long, short = 'r', default_value_t = 1.0)]
    pub rate: f64,
    /// Before the first message, wait until this many subscriptions have
    /// matched (at most --wait-timeout seconds).
    #[arg(long, short = 'w', default_value_t = 0)]
    pub wait_matching_subscriptions: usize,
    /// Longest wait for -w (s).
    #[arg(long, default_value_t = 30.0)]
    pub wait_timeout: f64,
    /// How long to stay after the last message (s), after it has been
    /// acknowledged.
    #[arg(long, default_value_t = 0.1)]
    pub keep_alive: f64,
    /// Longest wait for every matched subscription to acknowledge the last
    /// message (s; under security a new match needs its key exchange first,
    /// and some acknowledgments are never reported: docs/security.md).
    #[arg(long, default_value_t = 2.0)]
    pub ack_timeout: f64,
    /// The topic, e.g. fault_set.
    pub topic: String,
    /// The message type, e.g. multirotor_msgs/msg/FaultSet.
    pub type_name: String,
    /// The message in YAML, e.g. "{failed_motors: [1]}" (default: the default message).
    #[arg(default_value = "")]
    pub values: String,
}

/// `multirotor_launch echo`: print what arrives on a topic.
#[derive(Parser, Debug, Clone)]
#[command(
    name = "multirotor_launch echo",
    about = "Print the messages on a topic, as `ros2 topic echo` does (YAML, or one JSON object a line), secured under an enclave when ROS_SECURITY_* say so (run inside scripts/netns)"
)]
pub struct EchoArgs {
    /// The enclave (default /operator).
    #[arg(long, short = 'e', value_name = "/NAME")]
    pub enclave: Option<String>,
    /// Print the first message and exit.
    #[arg(long)]
    pub once: bool,
    /// Print this many messages and exit.
    #[arg(long)]
    pub count: Option<u64>,
    /// One JSON object a line (NaN and infinities print as null) instead of YAML.
    #[arg(long)]
    pub json: bool,
    /// Exit with status 2 when nothing arrived within this many seconds.
    #[arg(long)]
    pub timeout: Option<f64>,
    /// The topic, e.g. state.
    pub topic: String,
    /// The message type; needed only for a topic outside the node set.
    pub type_name: Option<String>,
}

/// What a topic is: the node set's entry, or the user's type with the
/// default QoS.
fn topic_info(topic: &str, type_name: Option<&str>) -> Result<topics::TopicInfo, BoxError> {
    let known = topics::lookup(topic);
    let name: &'static str = Box::leak(topic.to_string().into_boxed_str());
    match (known, type_name) {
        (Some(k), Some(t)) => {
            let canonical = type_info(t).map(|i| i.type_name);
            if canonical != Some(k.type_name) {
                return Err(format!("{topic} carries {}, not {t}", k.type_name).into());
            }
            Ok(topics::TopicInfo { name, ..k })
        }
        (Some(k), None) => Ok(topics::TopicInfo { name, ..k }),
        (None, Some(t)) => {
            let info = type_info(t).ok_or_else(|| {
                format!("unknown message type {t} (the types of multirotor_msgs and the standard ones it carries)")
            })?;
            Ok(topics::TopicInfo {
                name,
                type_name: info.type_name,
                latched: false,
            })
        }
        (None, None) => {
            Err(format!("{topic} is not a topic of the node set: give its message type").into())
        }
    }
}

/// The node: `operator`, or named after the enclave's last part (so that
/// the enclave's grant for its own parameter services fits it: `/plant_node`
/// serves `plant_node/*`).
fn node(enclave: &Option<String>) -> Result<RosNode, BoxError> {
    let name = enclave
        .as_deref()
        .and_then(|e| e.rsplit('/').next())
        .filter(|n| !n.is_empty())
        .unwrap_or("operator");
    let args = RosArgs {
        enclave: enclave.clone(),
        // the operator's lines go to stderr only
        rosout_logs: false,
        ..RosArgs::default()
    };
    let (node, _) = NodeBuilder::new(name).args(args).build::<()>()?;
    Ok(node)
}

struct Pub(PubArgs);

impl TypeVisitor for Pub {
    type Output = Result<(), BoxError>;
    fn visit<M: RosMessage>(self) -> Result<(), BoxError> {
        let a = self.0;
        let msg: M = message_yaml::message(&a.values)?;
        let info = topic_info(&a.topic, Some(&a.type_name))?;
        if !(a.rate.is_finite() && a.rate > 0.0) {
            return Err(format!("--rate must be positive, not {}", a.rate).into());
        }
        for (flag, v) in [
            ("--keep-alive", a.keep_alive),
            ("--wait-timeout", a.wait_timeout),
            ("--ack-timeout", a.ack_timeout),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(
                    format!("{flag} must be a non-negative number of seconds, not {v}").into(),
                );
            }
        }
        let rt = multirotor_ros::runtime::build(2)?;
        rt.block_on(async move {
            let mut shutdown = Shutdown::new()?;
            let mut node = node(&a.enclave)?;
            let qos = if info.latched {
                qos::latched()
            } else {
                qos::default()
            };
            let publisher: Publisher<M> = node.publisher(info.name, qos)?;
            let started = Instant::now();
            while node.matched_subscriptions(&publisher) < a.wait_matching_subscriptions {
                if started.elapsed().as_secs_f64() > a.wait_timeout {
                    let n = node.matched_subscriptions(&publisher);
                    node.shutdown().await;
                    return Err(format!(
                        "{}: {n} subscription(s) matched after {} s, {} wanted",
                        publisher.topic(),
                        a.wait_timeout,
                        a.wait_matching_subscriptions
                    )
                    .into());
                }
                tokio::select! {
                    _ = shutdown.recv() => { node.shutdown().await; return Ok(()); }
                    _ = tokio::time::sleep(Duration::from_millis(20)) => {}
                }
            }
            let times = if a.once { 1 } else { a.times };
            let period = Duration::from_secs_f64(1.0 / a.rate);
            let mut sent = 0u64;
            let mut tick = tokio::time::interval(period);
            let result = loop {
                tokio::select! {
                    _ = shutdown.recv() => break Ok(()),
                    _ = tick.tick() => {}
                }
                if let Err(e) = publisher.publish(msg.clone()) {
                    break Err(e.into());
                }
                sent += 1;
                eprintln!("publishing #{sent}: {}", publisher.topic());
                if times != 0 && sent >= times {
                    let acked = tokio::time::timeout(
                        Duration::from_secs_f64(a.ack_timeout),
                        publisher.inner().async_wait_for_acknowledgments(),
                    );
                    tokio::select! {
                        _ = shutdown.recv() => break Ok(()),
                        done = acked => if !matches!(done, Ok(Ok(true))) {
                            eprintln!(
                                "{}: not acknowledged by every matched subscription within {} s",
                                publisher.topic(),
                                a.ack_timeout
                            );
                        }
                    }
                    tokio::select! {
                        _ = shutdown.recv() => {}
                        _ = tokio::time::sleep(Duration::from_secs_f64(a.keep_alive)) => {}
                    }
                    break Ok(());
                }
            };
            node.shutdown().await;
            result
        })
    }
}

struct Echo(EchoArgs, topics::TopicInfo);

impl TypeVisitor for Echo {
    type Output = Result<bool, BoxError>;
    fn visit<M: RosMessage>(self) -> Result<bool, BoxError> {
        let (a, info) = (self.0, self.1);
        if let Some(t) = a.timeout {
            if !(t.is_finite() && t > 0.0) {
                return Err(
                    format!("--timeout must be a positive number of seconds, not {t}").into(),
                );
            }
        }
        let rt = multirotor_ros::runtime::build(2)?;
        rt.block_on(async move {
            let mut shutdown = Shutdown::new()?;
            let mut node = node(&a.enclave)?;
            let spec = if info.latched {
                TopicSpec::<M>::latched(info.name)
            } else {
                TopicSpec::<M>::volatile(info.name)
            };
            let mut sub = node.subscribe(spec)?;
            let deadline = a.timeout.map(Duration::from_secs_f64);
            let mut got = false;
            let mut printed = 0u64;
            let wanted = if a.once { Some(1) } else { a.count };
            let result = loop {
                let next = async {
                    match (deadline, got) {
                        (Some(d), false) => {
                            tokio::time::timeout(d, sub.recv()).await.ok().flatten()
                        }
                        _ => sub.recv().await,
                    }
                };
                let m = tokio::select! {
                    _ = shutdown.recv() => break Ok(got),
                    m = next => m,
                };
                let Some(m) = m else {
                    if !got {
                        eprintln!(
                            "nothing on {} within {} s",
                            sub.topic(),
                            a.timeout.unwrap_or_default()
                        );
                    }
                    break Ok(got);
                };
                got = true;
                let line = if a.json {
                    serde_json::to_string(&m).map_err(|e| e.to_string())
                } else {
                    message_yaml::to_yaml(&m)
                        .map(|y| format!("{y}---"))
                        .map_err(|e| e.to_string())
                };
                match line {
                    Ok(l) => println!("{l}"),
                    Err(e) => break Err(e.into()),
                }
                printed += 1;
                if wanted.is_some_and(|n| printed >= n) {
                    break Ok(true);
                }
            };
            node.shutdown().await;
            result
        })
    }
}

/// `pub`: Ok when every message went out.
pub fn publish(args: PubArgs) -> Result<(), BoxError> {
    let t = args.type_name.clone();
    visit_type(&t, Pub(args)).unwrap_or_else(|| {
        Err(format!(
            "unknown message type {t} (the types of multirotor_msgs and the standard ones it carries)"
        )
        .into())
    })
}

/// `echo`: Ok(true) when something arrived.
pub fn echo(args: EchoArgs) -> Result<bool, BoxError> {
    let info = topic_info(&args.topic, args.type_name.as_deref())?;
    visit_type(info.type_name, Echo(args, info))
        .unwrap_or_else(|| Err(format!("unknown message type {}", info.type_name).into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_node_set_topic_has_its_type_and_qos_and_a_wrong_type_is_refused() {
        let t = topic_info("/fault_set", None).expect("known");
        assert_eq!(
            (t.type_name, t.latched),
            ("multirotor_msgs/msg/FaultSet", true)
        );
        let t = topic_info("state", Some("multirotor_msgs/MultirotorState")).expect("known");
        assert!(!t.latched);
        let e =
            topic_info("fault_set", Some("multirotor_msgs/msg/FlightState")).expect_err("wrong");
        assert!(
            e.to_string()
                .contains("carries multirotor_msgs/msg/FaultSet"),
            "{e}"
        );
        let e = topic_info("mine", None).expect_err("no type");
        assert!(e.to_string().contains("give its message type"), "{e}");
        let t = topic_info("mine", Some("geometry_msgs/msg/PoseStamped")).expect("typed");
        assert!(!t.latched && t.name == "mine");
        assert!(topic_info("mine", Some("nope/msg/X")).is_err());
    }
}
