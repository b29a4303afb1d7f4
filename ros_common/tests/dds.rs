//! Nodes talking over DDS within one process.
//!
//! These open DDS sockets, so they only run inside the loopback-only network
//! namespace of `scripts/netns` (which sets `MULTIROTOR_NETNS=1`); elsewhere
//! they pass without doing anything, saying so on stderr.

use std::time::Duration;

use multirotor_msgs::msg::{FaultSet, FlightState};
use multirotor_ros::{
    env::DiscoveryRange, qos, topics, NodeBuilder, ParamError, ParamSpec, ParamValues,
    ParameterValue, Parameters, RosArgs, RosEnv,
};

const TIMEOUT: Duration = Duration::from_secs(10);

/// Whether DDS may be opened here: inside scripts/netns, with loopback only.
fn in_private_netns() -> bool {
    let marked = std::env::var("MULTIROTOR_NETNS").is_ok_and(|v| v == "1");
    // /proc/net/dev lists the interfaces of the reader's own namespace.
    let only_lo = std::fs::read_to_string("/proc/net/dev")
        .map(|t| {
            t.lines()
                .skip(2)
                .filter_map(|l| l.split(':').next())
                .all(|i| i.trim() == "lo")
        })
        .unwrap_or(false);
    if !(marked && only_lo) {
        eprintln!("skipped: DDS tests run only under scripts/netns");
    }
    marked && only_lo
}

fn env(domain_id: u16) -> RosEnv {
    RosEnv {
        domain_id,
        discovery_range: DiscoveryRange::Localhost,
        security: Default::default(),
        enclave: None,
    }
}

fn args(list: &[&str]) -> RosArgs {
    let mut v = vec!["test".to_string(), "--ros-args".to_string()];
    v.extend(list.iter().map(|s| s.to_string()));
    RosArgs::split(v).unwrap().1
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn latched_topic_reaches_a_late_joiner_once() {
    if !in_private_netns() {
        return;
    }
    let (mut a, _) = NodeBuilder::new("talker")
        .env(env(71))
        .build::<()>()
        .unwrap();
    let faults = a.advertise(topics::FAULT_SET).unwrap();
    faults
        .publish(FaultSet {
            failed_motors: vec![2],
            ..Default::default()
        })
        .unwrap();

    // Joins after the message was published.
    let (mut b, _) = NodeBuilder::new("listener")
        .env(env(71))
        .build::<()>()
        .unwrap();
    let mut sub = b.subscribe(topics::FAULT_SET).unwrap();
    let first = tokio::time::timeout(TIMEOUT, sub.recv()).await.unwrap();
    assert_eq!(first.unwrap().failed_motors, vec![2]);

    // Both of the subscription's readers match the latched writer; the next
    // message still arrives once.
    b.wait_for_publishers(&sub, 1, TIMEOUT).await.unwrap();
    a.wait_for_subscriptions(&faults, 2, TIMEOUT).await.unwrap();
    faults
        .publish(FaultSet {
            failed_motors: vec![1, 3],
            ..Default::default()
        })
        .unwrap();
    let second = tokio::time::timeout(TIMEOUT, sub.recv()).await.unwrap();
    assert_eq!(second.unwrap().failed_motors, vec![1, 3]);
    tokio::time::sleep(Duration::from_millis(500)).await;
    assert_eq!(sub.try_recv(), None, "a duplicate was delivered");
    b.shutdown().await;
    a.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn volatile_topic_with_namespace_and_remap() {
    if !in_private_netns() {
        return;
    }
    let (mut a, _) = NodeBuilder::new("talker")
        .env(env(72))
        .args(args(&["-r", "__ns:=/uav1", "-r", "flight_state:=cmd"]))
        .build::<()>()
        .unwrap();
    assert_eq!(a.fully_qualified_name(), "/uav1/talker");
    let p = a
        .publisher::<FlightState>("flight_state", qos::default())
        .unwrap();
    assert_eq!(p.topic(), "/uav1/cmd");

    let (mut b, _) = NodeBuilder::new("listener")
        .env(env(72))
        .build::<()>()
        .unwrap();
    let mut s = b
        .subscription::<FlightState>("/uav1/cmd", qos::default())
        .unwrap();
    a.wait_for_subscriptions(&p, 1, TIMEOUT).await.unwrap();
    b.wait_for_publishers(&s, 1, TIMEOUT).await.unwrap();
    // Let the remote side finish matching too.
    tokio::time::sleep(Duration::from_millis(200)).await;
    for i in 0..5 {
        p.publish(FlightState {
            theta: f64::from(i),
            ..Default::default()
        })
        .unwrap();
    }
    for i in 0..5 {
        let m = tokio::time::timeout(TIMEOUT, s.recv())
            .await
            .unwrap()
            .unwrap();
        assert_eq!(m.theta, f64::from(i));
    }
    a.shutdown().await;
    b.shutdown().await;
}

#[derive(Clone, Debug, PartialEq)]
struct Gains {
    rate: f64,
    poles: Vec<f64>,
}

impl Parameters for Gains {
    fn declare() -> Vec<ParamSpec> {
        vec![
            ParamSpec::double("rate", 100.0),
            ParamSpec::double_array("poles", vec![-300.0, -150.0]),
        ]
    }
    fn from_values(v: &ParamValues) -> Result<Self, ParamError> {
        let rate = v.f64("rate")?;
        if rate <= 0.0 {
            return Err(ParamError::invalid("rate", "must be positive"));
        }
        Ok(Gains {
            rate,
            poles: v.f64_array("poles")?,
        })
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn parameters_from_args_and_changes() {
    if !in_private_netns() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("multirotor_ros_test_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("params.yaml");
    std::fs::write(
        &file,
        "/**:\n  ros__parameters:\n    rate: 50\n    poles: [-1.0, -2.0]\n",
    )
    .unwrap();
    let file_arg = file.to_str().unwrap().to_string();

    let (node, mut params) = NodeBuilder::new("stab")
        .env(env(73))
        .args(args(&["--params-file", &file_arg, "-p", "rate:=250"]))
        .build::<Gains>()
        .unwrap();
    // The file, then -p (an integer widened to the declared double).
    assert_eq!(
        params.get(),
        Gains {
            rate: 250.0,
            poles: vec![-1.0, -2.0]
        }
    );
    assert_eq!(
        node.get_parameter("rate"),
        Some(ParameterValue::Double(250.0))
    );

    let e = node
        .set_parameter("rate", ParameterValue::Double(-1.0))
        .unwrap_err();
    assert!(e.to_string().contains("must be positive"), "{e}");
    node.set_parameter("poles", ParameterValue::DoubleArray(vec![-5.0, -6.0]))
        .unwrap();
    let changed = tokio::time::timeout(TIMEOUT, params.changed())
        .await
        .unwrap()
        .unwrap();
    assert_eq!(changed.poles, vec![-5.0, -6.0]);
    node.shutdown().await;

    // A bad start-up value is refused with the parameter's name.
    let e = NodeBuilder::new("stab")
        .env(env(73))
        .args(args(&["-p", "rate:=fast"]))
        .build::<Gains>()
        .err()
        .unwrap();
    assert_eq!(
        e.to_string(),
        "parameter `rate`: expected double, got string (from -p)"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The vendored ros2-client opens its spinner's `/clock` reader only while
/// `use_sim_time` is true (third_party/README.md): a wall-clock node adds no
/// reader to `/clock`, a sim-time node follows it, and a local change of the
/// parameter opens or drops the reader.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn clock_reader_only_with_use_sim_time() {
    if !in_private_netns() {
        return;
    }
    let (mut src, _) = NodeBuilder::new("clock_src")
        .env(env(74))
        .build::<()>()
        .unwrap();
    let clock = src.advertise(topics::CLOCK).unwrap();
    let (wall, _) = NodeBuilder::new("wall").env(env(74)).build::<()>().unwrap();
    let (sim, _) = NodeBuilder::new("sim")
        .env(env(74))
        .args(args(&["-p", "use_sim_time:=true"]))
        .build::<()>()
        .unwrap();
    let publish_until = |node: &multirotor_ros::RosNode, sec: i32| {
        let deadline = std::time::Instant::now() + TIMEOUT;
        while std::time::Instant::now() < deadline {
            clock
                .publish(multirotor_msgs::rosgraph_msgs::Clock {
                    clock: multirotor_msgs::builtin_interfaces::Time { sec, nanosec: 0 },
                })
                .unwrap();
            if node.now().sec == sec {
                return true;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        false
    };

    // Only the sim-time node's spinner reads /clock (upstream: all three).
    src.wait_for_subscriptions(&clock, 1, TIMEOUT)
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(1000)).await;
    assert_eq!(src.matched_subscriptions(&clock), 1);
    assert!(
        publish_until(&sim, 42),
        "the sim-time node did not follow /clock"
    );
    assert!(
        wall.now().sec > 1_000_000_000,
        "the wall-clock node left the wall clock"
    );

    // use_sim_time on the wall node: it opens a reader and follows /clock.
    wall.set_parameter("use_sim_time", ParameterValue::Boolean(true))
        .unwrap();
    src.wait_for_subscriptions(&clock, 2, TIMEOUT)
        .await
        .unwrap();
    assert!(
        publish_until(&wall, 43),
        "use_sim_time set: /clock not followed"
    );

    // use_sim_time off on the sim node: its reader goes, its clock is the wall's.
    sim.set_parameter("use_sim_time", ParameterValue::Boolean(false))
        .unwrap();
    let deadline = std::time::Instant::now() + TIMEOUT;
    while src.matched_subscriptions(&clock) != 1 && std::time::Instant::now() < deadline {
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert_eq!(
        src.matched_subscriptions(&clock),
        1,
        "the reader was not dropped"
    );
    assert!(sim.now().sec > 1_000_000_000);
    sim.shutdown().await;
    wall.shutdown().await;
    src.shutdown().await;
}

/// Samples written 2 ms apart, received through `subscriber`'s context:
/// checked complete and in order; returns the bunches they arrived in (an
/// arrival more than 1 ms after the one before starts a bunch) and the time
/// from the first arrival to the last.
async fn arrival_bunches(domain: u16, min_poll_interval: Option<Duration>) -> (usize, Duration) {
    const N: usize = 50;
    let (mut a, _) = NodeBuilder::new("talker")
        .env(env(domain))
        .build::<()>()
        .unwrap();
    let p = a
        .publisher::<FlightState>("flight_state", qos::default())
        .unwrap();
    let (mut b, _) = NodeBuilder::new("listener")
        .context(env(domain).context_polled(min_poll_interval).unwrap())
        .build::<()>()
        .unwrap();
    let mut s = b
        .subscription::<FlightState>("flight_state", qos::default())
        .unwrap();
    a.wait_for_subscriptions(&p, 1, TIMEOUT).await.unwrap();
    b.wait_for_publishers(&s, 1, TIMEOUT).await.unwrap();
    tokio::time::sleep(Duration::from_millis(200)).await;
    let writer = tokio::spawn(async move {
        for i in 0..N {
            p.publish(FlightState {
                theta: i as f64,
                ..Default::default()
            })
            .unwrap();
            tokio::time::sleep(Duration::from_millis(2)).await;
        }
        p
    });
    let mut arrivals = Vec::with_capacity(N);
    for i in 0..N {
        let m = tokio::time::timeout(TIMEOUT, s.recv())
            .await
            .unwrap()
            .unwrap();
        assert_eq!(m.theta, i as f64, "out of order or lost");
        arrivals.push(std::time::Instant::now());
    }
    drop(writer.await.unwrap());
    let bunches = 1 + arrivals
        .windows(2)
        .filter(|w| w[1] - w[0] > Duration::from_millis(1))
        .count();
    a.shutdown().await;
    b.shutdown().await;
    (bunches, arrivals[N - 1] - arrivals[0])
}

/// A participant built with `RosEnv::context_polled` (the vendored RustDDS's
/// `min_poll_interval`, third_party/README.md) takes what has arrived at most
/// once per interval: a steady stream reaches it whole and in order, in
/// bunches, one per interval at most; without it, sample by sample.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn polled_participant_takes_samples_in_bunches() {
    if !in_private_netns() {
        return;
    }
    let interval = Duration::from_millis(40);
    let (polled, span) = arrival_bunches(75, Some(interval)).await;
    // one wake-up per interval at most, plus 2 for the receiving task being
    // held up in the middle of a bunch on a busy machine
    let most = (span.as_secs_f64() / interval.as_secs_f64()).floor() as usize + 1 + 2;
    assert!(
        polled <= most,
        "{polled} bunches over {span:?}: more than one poll per {interval:?}"
    );
    let (unpolled, _) = arrival_bunches(76, None).await;
    eprintln!("polled every {interval:?}: {polled} bunches over {span:?}; not polled: {unpolled}");
    assert!(
        unpolled >= 15,
        "without a poll interval 50 samples 2 ms apart came in {unpolled} bunches"
    );
}
