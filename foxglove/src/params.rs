//! The bridge's parameters (`ros2 param` names), validated.

use std::{net::IpAddr, path::PathBuf};

use multirotor_ros::{ParamError, ParamSpec, ParamValues, Parameters};

/// The bridge's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeParams {
    /// The TCP port clients connect to (0: any free one, logged).
    pub port: u16,
    /// The address it listens on (127.0.0.1 by default: docs/foxglove.md).
    pub address: IpAddr,
    /// Also listen on this Unix socket (none when empty): what
    /// `scripts/main_job.sh --foxglove` relays to from outside scripts/netns.
    pub unix_socket: Option<PathBuf>,
    /// Most messages a second forwarded per topic (0: all, at the nodes' rates).
    pub max_rate: f64,
    /// Advertise the `time` capability driven by `/clock` and give every
    /// message its simulated time (the plant stamps with simulated time in
    /// lockstep and in real time); false: the wall clock on receipt.
    pub sim_time: bool,
    /// Messages queued per client before the oldest are dropped.
    pub backlog: usize,
    /// Under SROS2 security, let WebSocket clients publish `goal_pose` and
    /// call `land` all the same (off by default: a client has no
    /// certificate, docs/security.md). Unsecured they always may.
    pub secured_client_publish: bool,
}

impl Parameters for BridgeParams {
    fn declare() -> Vec<ParamSpec> {
        vec![
            ParamSpec::integer("port", 8765)
                .read_only()
                .description("TCP port of the WebSocket server (0: any free port, logged)"),
            ParamSpec::string("address", "127.0.0.1").read_only().description(
                "address to listen on; 0.0.0.0 makes the vehicle steerable from the network (docs/foxglove.md)",
            ),
            ParamSpec::string("unix_socket", "")
                .read_only()
                .description("also listen on this Unix socket (empty: not)"),
            ParamSpec::double("max_rate", 0.0)
                .read_only()
                .description("most messages per second forwarded per topic (0: every message)"),
            ParamSpec::bool("sim_time", true)
                .read_only()
                .description("time capability and message times from /clock (false: wall clock)"),
            ParamSpec::integer("backlog", 4096)
                .read_only()
                .description("messages queued per client before the oldest are dropped"),
            ParamSpec::bool("secured_client_publish", false).read_only().description(
                "under SROS2 security, clients may still publish goal_pose and call land (a WebSocket client has no certificate)",
            ),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, ParamError> {
        let port = v.i64("port")?;
        let port = u16::try_from(port)
            .map_err(|_| ParamError::invalid("port", format!("must be 0..=65535, got {port}")))?;
        let address = v.str("address")?;
        let address: IpAddr = address.parse().map_err(|_| {
            ParamError::invalid("address", format!("not an IP address: `{address}`"))
        })?;
        let unix = v.str("unix_socket")?;
        let max_rate = v.f64("max_rate")?;
        if !(max_rate.is_finite() && max_rate >= 0.0) {
            return Err(ParamError::invalid(
                "max_rate",
                format!("must be ≥ 0, got {max_rate}"),
            ));
        }
        let backlog = v.i64("backlog")?;
        let backlog = usize::try_from(backlog)
            .ok()
            .filter(|&b| b > 0)
            .ok_or_else(|| ParamError::invalid("backlog", format!("must be ≥ 1, got {backlog}")))?;
        Ok(BridgeParams {
            port,
            address,
            unix_socket: (!unix.is_empty()).then(|| PathBuf::from(unix)),
            max_rate,
            sim_time: v.bool("sim_time")?,
            backlog,
            secured_client_publish: v.bool("secured_client_publish")?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_ros::ParameterValue;

    fn with(name: &str, value: ParameterValue) -> Result<BridgeParams, ParamError> {
        let mut v = ParamValues::defaults::<BridgeParams>();
        v.0.insert(name.into(), value);
        BridgeParams::from_values(&v)
    }

    #[test]
    fn defaults_listen_on_localhost_8765() {
        let p = BridgeParams::from_values(&ParamValues::defaults::<BridgeParams>()).unwrap();
        assert_eq!(p.port, 8765);
        assert_eq!(p.address.to_string(), "127.0.0.1");
        assert_eq!(p.unix_socket, None);
        assert!(p.sim_time);
        assert!(!p.secured_client_publish);
    }

    #[test]
    fn bad_values_name_the_parameter() {
        for (name, value) in [
            ("port", ParameterValue::Integer(70000)),
            ("port", ParameterValue::Integer(-1)),
            ("address", ParameterValue::String("localhost:80".into())),
            ("max_rate", ParameterValue::Double(-1.0)),
            ("max_rate", ParameterValue::Double(f64::NAN)),
            ("backlog", ParameterValue::Integer(0)),
        ] {
            let e = with(name, value).unwrap_err().to_string();
            assert!(e.contains(name), "{name}: {e}");
        }
        let p = with("unix_socket", ParameterValue::String("/tmp/x.sock".into())).unwrap();
        assert_eq!(p.unix_socket, Some(PathBuf::from("/tmp/x.sock")));
    }
}
