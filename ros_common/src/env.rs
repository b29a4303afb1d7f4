//! The ROS 2 environment variables that decide where a node talks, and the
//! DDS context built from them.

use std::{net::Ipv4Addr, time::Duration};

use ros2_client::{
    dds::rustdds::{DomainParticipantBuilder, DomainParticipantSecurityConfigFiles},
    Context,
};

use crate::{
    error::RosError,
    security::{Decision, SecurityEnv},
};

/// The longest poll interval a command-line option may ask for (ms).
pub const MAX_POLL_INTERVAL_MS: f64 = 100.0;

/// A poll interval given in milliseconds on a command line (`flag` names it
/// in the error): 0 ..= [`MAX_POLL_INTERVAL_MS`], 0 meaning none, as
/// [`RosEnv::context_polled`] takes it.
pub fn poll_interval_ms(flag: &str, ms: f64) -> Result<Option<Duration>, String> {
    if !(ms.is_finite() && (0.0..=MAX_POLL_INTERVAL_MS).contains(&ms)) {
        return Err(format!("{flag} must be 0..={MAX_POLL_INTERVAL_MS} (ms)"));
    }
    Ok(Some(Duration::from_secs_f64(ms / 1e3)).filter(|d| !d.is_zero()))
}

/// Largest domain id whose RTPS ports (7400 + 250 · id + offsets) still fit
/// in 16 bits; the ROS 2 RMWs use the same limit.
pub const MAX_DOMAIN_ID: u16 = 232;

/// `ROS_AUTOMATIC_DISCOVERY_RANGE`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// `SUBNET` (the default): discovery over every interface.
    Subnet,
    /// `LOCALHOST`: only processes on this host, over loopback.
    Localhost,
    /// `OFF`: no discovery of other processes. RustDDS cannot switch it off
    /// entirely, so this is treated as `LOCALHOST`.
    Off,
    /// `SYSTEM_DEFAULT`: the middleware's default (for RustDDS: every
    /// interface).
    SystemDefault,
}

/// A bad ROS environment variable.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum EnvError {
    /// `ROS_DOMAIN_ID` is not a number in range.
    #[error("ROS_DOMAIN_ID={value:?} is invalid: {reason}")]
    DomainId {
        /// The variable's value.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE` is not one of the known values.
    #[error(
        "ROS_AUTOMATIC_DISCOVERY_RANGE={0:?} is invalid: expected SUBNET, LOCALHOST, OFF or SYSTEM_DEFAULT"
    )]
    DiscoveryRange(String),
}

/// The DDS-relevant ROS 2 environment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RosEnv {
    /// `ROS_DOMAIN_ID` (default 0).
    pub domain_id: u16,
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE` (or the older `ROS_LOCALHOST_ONLY=1`).
    pub discovery_range: DiscoveryRange,
    /// The `ROS_SECURITY_*` variables (default: security off).
    pub security: SecurityEnv,
    /// The participant's security enclave before
    /// `ROS_SECURITY_ENCLAVE_OVERRIDE` (its `--enclave`, or its name:
    /// [`RosEnv::enclave`]); `None`: `/`.
    pub enclave: Option<String>,
}

impl RosEnv {
    /// Read the process environment.
    pub fn from_env() -> Result<RosEnv, EnvError> {
        Self::from_vars(|k| std::env::var(k).ok())
    }

    /// Read the variables through `var` (for tests).
    pub fn from_vars(var: impl Fn(&str) -> Option<String>) -> Result<RosEnv, EnvError> {
        let domain_id = match var("ROS_DOMAIN_ID") {
            None => 0,
            Some(v) if v.trim().is_empty() => 0,
            Some(v) => {
                let n: u64 = v.trim().parse().map_err(|_| EnvError::DomainId {
                    value: v.clone(),
                    reason: "not a non-negative integer".into(),
                })?;
                if n > u64::from(MAX_DOMAIN_ID) {
                    return Err(EnvError::DomainId {
                        value: v,
                        reason: format!("must be at most {MAX_DOMAIN_ID}"),
                    });
                }
                n as u16
            }
        };
        let discovery_range = match var("ROS_AUTOMATIC_DISCOVERY_RANGE") {
            Some(v) if !v.trim().is_empty() => match v.trim().to_ascii_uppercase().as_str() {
                "SUBNET" => DiscoveryRange::Subnet,
                "LOCALHOST" => DiscoveryRange::Localhost,
                "OFF" => DiscoveryRange::Off,
                "SYSTEM_DEFAULT" => DiscoveryRange::SystemDefault,
                _ => return Err(EnvError::DiscoveryRange(v)),
            },
            _ => {
                if var("ROS_LOCALHOST_ONLY").is_some_and(|v| v.trim() == "1") {
                    DiscoveryRange::Localhost
                } else {
                    DiscoveryRange::Subnet
                }
            }
        };
        Ok(RosEnv {
            domain_id,
            discovery_range,
            security: SecurityEnv::from_vars(&var),
            enclave: None,
        })
    }

    /// This environment for a participant whose enclave is `enclave`
    /// (`/plant_node`; `ROS_SECURITY_ENCLAVE_OVERRIDE` still wins).
    pub fn enclave(mut self, enclave: &str) -> RosEnv {
        self.enclave = Some(enclave.to_string());
        self
    }

    /// What the participant does about security ([`SecurityEnv::decide`]
    /// against the file system).
    pub fn security_decision(&self) -> Result<Decision, RosError> {
        Ok(self
            .security
            .decide(self.enclave.as_deref().unwrap_or("/"), |p| p.is_file())?)
    }

    /// Whether DDS must stay on the loopback interface.
    pub fn localhost_only(&self) -> bool {
        matches!(
            self.discovery_range,
            DiscoveryRange::Localhost | DiscoveryRange::Off
        )
    }

    /// A ros2-client [`Context`] (one DDS DomainParticipant) for this
    /// environment: domain `domain_id`, only the loopback interface when
    /// [`RosEnv::localhost_only`], and secured with the enclave when the
    /// `ROS_SECURITY_*` variables say so ([`crate::security`]: under
    /// `Enforce` an incomplete enclave is an error, under `Permissive` a
    /// warning on stderr and an unsecured participant).
    pub fn context(&self) -> Result<Context, RosError> {
        self.context_polled(None)
    }

    /// [`RosEnv::context`] whose participant takes what arrived at most once
    /// per `min_poll_interval` instead of waking for every datagram (the
    /// vendored RustDDS's `min_poll_interval`, third_party/README.md): for
    /// participants that need no low latency, such as a recorder, so that
    /// the writers do not pay a wake-up of its thread per sample. Replies and
    /// deliveries may wait that long. `None` or zero: as [`RosEnv::context`].
    pub fn context_polled(&self, min_poll_interval: Option<Duration>) -> Result<Context, RosError> {
        let mut builder = DomainParticipantBuilder::new(self.domain_id);
        if self.localhost_only() {
            builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
        }
        if let Some(interval) = min_poll_interval {
            builder = builder.min_poll_interval(interval);
        }
        match self.security_decision()? {
            Decision::Off => {}
            Decision::Unsecured { warning } => eprintln!("[WARN] {warning}"),
            Decision::Secure { enclave, dir } => {
                log::debug!("security enclave {enclave}: {}", dir.display());
                // SROS2's keys are not encrypted: no password
                builder = builder.builtin_security(
                    DomainParticipantSecurityConfigFiles::with_ros_default_names(
                        dir,
                        String::new(),
                    ),
                );
            }
        }
        let participant = builder.build().map_err(|e| RosError::Participant {
            domain: self.domain_id,
            reason: e.to_string(),
        })?;
        Context::from_domain_participant(participant).map_err(|e| RosError::Participant {
            domain: self.domain_id,
            reason: e.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poll_intervals_in_ms() {
        assert_eq!(poll_interval_ms("--x", 0.0), Ok(None));
        assert_eq!(
            poll_interval_ms("--x", 1.0),
            Ok(Some(Duration::from_millis(1)))
        );
        for bad in [-1.0, 100.5, f64::NAN, f64::INFINITY] {
            assert_eq!(
                poll_interval_ms("--x", bad),
                Err("--x must be 0..=100 (ms)".to_string())
            );
        }
    }

    fn env(pairs: &[(&str, &str)]) -> Result<RosEnv, EnvError> {
        let pairs: Vec<(String, String)> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        RosEnv::from_vars(|k| pairs.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone()))
    }

    #[test]
    fn defaults() {
        let e = env(&[]).unwrap();
        assert_eq!(e.domain_id, 0);
        assert_eq!(e.security, SecurityEnv::default());
        assert_eq!(e.discovery_range, DiscoveryRange::Subnet);
        assert!(!e.localhost_only());
        assert_eq!(env(&[("ROS_DOMAIN_ID", " ")]).unwrap().domain_id, 0);
    }

    #[test]
    fn domain_id() {
        assert_eq!(env(&[("ROS_DOMAIN_ID", "42")]).unwrap().domain_id, 42);
        assert_eq!(env(&[("ROS_DOMAIN_ID", "232")]).unwrap().domain_id, 232);
        let e = env(&[("ROS_DOMAIN_ID", "233")]).unwrap_err();
        assert!(e.to_string().contains("at most 232"), "{e}");
        let e = env(&[("ROS_DOMAIN_ID", "-1")]).unwrap_err();
        assert!(e.to_string().contains("ROS_DOMAIN_ID=\"-1\""), "{e}");
        assert!(env(&[("ROS_DOMAIN_ID", "seven")]).is_err());
    }

    #[test]
    fn discovery_range() {
        let l = env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")]).unwrap();
        assert!(l.localhost_only());
        assert!(env(&[("ROS_LOCALHOST_ONLY", "1")])
            .unwrap()
            .localhost_only());
        // The newer variable wins over the deprecated one.
        assert!(!env(&[
            ("ROS_LOCALHOST_ONLY", "1"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
        ])
        .unwrap()
        .localhost_only());
        assert_eq!(
            env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LAN")]).unwrap_err(),
            EnvError::DiscoveryRange("LAN".into())
        );
    }
}
