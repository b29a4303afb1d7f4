//! SROS2's environment: whether a participant joins a secured domain
//! (DDS-Security 1.1 through RustDDS's built-in plugins), and with which
//! enclave of which keystore (docs/security.md).
//!
//! The variables are the ones rcl reads (`rcl/src/rcl/security.c`), with its
//! meanings:
//! - `ROS_SECURITY_ENABLE`: security is on only when it is exactly `true`;
//! - `ROS_SECURITY_STRATEGY`: `Enforce` refuses to start without a complete
//!   enclave, anything else (the default, `Permissive`) runs unsecured with
//!   a warning;
//! - `ROS_SECURITY_KEYSTORE`: the keystore, whose enclave `/a/b` is the
//!   directory `enclaves/a/b`;
//! - the enclave: `ROS_SECURITY_ENCLAVE_OVERRIDE` if set, else the node's
//!   `--ros-args --enclave /NAME`, else our default, the participant's own
//!   name (`/plant_node`; rcl's default is the root `/`).
//!
//! An enclave is complete when it holds the six files SROS2 writes (and
//! ros2-client's `with_ros_default_names` reads): [`ENCLAVE_FILES`]. Whether
//! they are valid (signatures, the CAs) is RustDDS's check when the
//! participant is created; a failure there is an error under either
//! strategy.

use std::path::{Path, PathBuf};

/// The files of an enclave, in SROS2's names.
pub const ENCLAVE_FILES: [&str; 6] = [
    "cert.pem",
    "key.pem",
    "identity_ca.cert.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
];

/// `ROS_SECURITY_STRATEGY`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Strategy {
    /// `Enforce`: no complete enclave, no participant.
    Enforce,
    /// Anything else: no complete enclave, an unsecured participant and a
    /// warning.
    #[default]
    Permissive,
}

/// The `ROS_SECURITY_*` variables.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SecurityEnv {
    /// `ROS_SECURITY_ENABLE=true`.
    pub enabled: bool,
    /// `ROS_SECURITY_STRATEGY`.
    pub strategy: Strategy,
    /// `ROS_SECURITY_KEYSTORE` (unset or empty: none).
    pub keystore: Option<PathBuf>,
    /// `ROS_SECURITY_ENCLAVE_OVERRIDE` (unset or empty: none).
    pub enclave_override: Option<String>,
}

/// Why a participant cannot be secured.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SecurityError {
    /// An enclave name that is not `/` followed by names of letters, digits
    /// and `_` separated by `/`.
    #[error("bad security enclave `{0}`: expected an absolute name such as /plant_node (letters, digits, _ and /)")]
    BadEnclave(String),
    /// `ROS_SECURITY_KEYSTORE` not set.
    #[error("ROS_SECURITY_ENABLE=true but ROS_SECURITY_KEYSTORE is not set")]
    NoKeystore,
    /// A file of the enclave missing.
    #[error("security enclave `{enclave}` is incomplete: {} is missing (make it with `multirotor_launch security create-enclave KEYSTORE {enclave}`)", .missing.display())]
    Missing {
        /// The enclave.
        enclave: String,
        /// The first missing file (or the enclave's directory).
        missing: PathBuf,
    },
}

/// What a participant does with the security environment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Decision {
    /// Security is not enabled: an ordinary participant.
    Off,
    /// Secured with the enclave in `dir`.
    Secure {
        /// The enclave's name (`/plant_node`).
        enclave: String,
        /// Its directory in the keystore.
        dir: PathBuf,
    },
    /// `Permissive` without a complete enclave: unsecured, and this warning.
    Unsecured {
        /// What to tell the user.
        warning: String,
    },
}

impl SecurityEnv {
    /// Read the process environment.
    pub fn from_env() -> SecurityEnv {
        Self::from_vars(|k| std::env::var(k).ok())
    }

    /// Read the variables through `var` (for tests).
    pub fn from_vars(var: impl Fn(&str) -> Option<String>) -> SecurityEnv {
        let nonempty = |k: &str| var(k).filter(|v| !v.is_empty());
        SecurityEnv {
            enabled: var("ROS_SECURITY_ENABLE").as_deref() == Some("true"),
            strategy: if var("ROS_SECURITY_STRATEGY").as_deref() == Some("Enforce") {
                Strategy::Enforce
            } else {
                Strategy::Permissive
            },
            keystore: nonempty("ROS_SECURITY_KEYSTORE").map(PathBuf::from),
            enclave_override: nonempty("ROS_SECURITY_ENCLAVE_OVERRIDE"),
        }
    }

    /// The enclave a participant uses: the override, else `enclave` (its
    /// `--enclave` or default name).
    pub fn enclave<'a>(&'a self, enclave: &'a str) -> &'a str {
        self.enclave_override.as_deref().unwrap_or(enclave)
    }

    /// The decision for a participant whose enclave is `enclave` (before the
    /// override), `is_file` telling which files exist.
    pub fn decide(
        &self,
        enclave: &str,
        is_file: impl Fn(&Path) -> bool,
    ) -> Result<Decision, SecurityError> {
        if !self.enabled {
            return Ok(Decision::Off);
        }
        let enclave = self.enclave(enclave);
        check_enclave_name(enclave)?;
        let refuse = |e: SecurityError| match self.strategy {
            Strategy::Enforce => Err(e),
            Strategy::Permissive => Ok(Decision::Unsecured {
                warning: format!("{e}; ROS_SECURITY_STRATEGY is not Enforce: running UNSECURED"),
            }),
        };
        let Some(keystore) = &self.keystore else {
            return refuse(SecurityError::NoKeystore);
        };
        let dir = enclave_dir(keystore, enclave);
        for f in ENCLAVE_FILES {
            let path = dir.join(f);
            if !is_file(&path) {
                return refuse(SecurityError::Missing {
                    enclave: enclave.to_string(),
                    missing: path,
                });
            }
        }
        Ok(Decision::Secure {
            enclave: enclave.to_string(),
            dir,
        })
    }
}

/// The directory of enclave `/a/b` in `keystore`: `keystore/enclaves/a/b`
/// (SROS2's layout).
pub fn enclave_dir(keystore: &Path, enclave: &str) -> PathBuf {
    let mut dir = keystore.join("enclaves");
    for part in enclave.split('/').filter(|p| !p.is_empty()) {
        dir.push(part);
    }
    dir
}

/// An enclave name: `/`, or `/` then names of ASCII letters, digits and `_`
/// joined by `/` (a ROS namespace, so never `..`).
pub fn check_enclave_name(enclave: &str) -> Result<(), SecurityError> {
    let bad = || SecurityError::BadEnclave(enclave.to_string());
    let rest = enclave.strip_prefix('/').ok_or_else(bad)?;
    if rest.is_empty() {
        return Ok(());
    }
    for part in rest.split('/') {
        if part.is_empty() || !part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(bad());
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &[(&str, &str)]) -> SecurityEnv {
        let pairs: Vec<(String, String)> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        SecurityEnv::from_vars(|k| pairs.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone()))
    }

    const ON: (&str, &str) = ("ROS_SECURITY_ENABLE", "true");
    const KS: (&str, &str) = ("ROS_SECURITY_KEYSTORE", "/ks");
    const ENFORCE: (&str, &str) = ("ROS_SECURITY_STRATEGY", "Enforce");

    fn all(_: &Path) -> bool {
        true
    }

    #[test]
    fn off_unless_exactly_true() {
        for v in ["1", "True", "yes", ""] {
            let e = env(&[("ROS_SECURITY_ENABLE", v), KS, ENFORCE]);
            assert!(!e.enabled, "{v}");
            assert_eq!(e.decide("/plant_node", |_| false), Ok(Decision::Off));
        }
        assert_eq!(env(&[]), SecurityEnv::default());
        assert_eq!(env(&[]).decide("/x", |_| false), Ok(Decision::Off));
    }

    #[test]
    fn strategy() {
        assert_eq!(env(&[ENFORCE]).strategy, Strategy::Enforce);
        for v in ["Permissive", "enforce", "ENFORCE", ""] {
            assert_eq!(
                env(&[("ROS_SECURITY_STRATEGY", v)]).strategy,
                Strategy::Permissive,
                "{v}"
            );
        }
    }

    #[test]
    fn secure_with_a_complete_enclave() {
        let d = env(&[ON, KS, ENFORCE]).decide("/plant_node", all);
        assert_eq!(
            d,
            Ok(Decision::Secure {
                enclave: "/plant_node".into(),
                dir: PathBuf::from("/ks/enclaves/plant_node"),
            })
        );
        let d = env(&[ON, KS]).decide("/a/b_1", all).unwrap();
        assert_eq!(
            d,
            Decision::Secure {
                enclave: "/a/b_1".into(),
                dir: PathBuf::from("/ks/enclaves/a/b_1"),
            }
        );
    }

    #[test]
    fn the_override_wins() {
        let e = env(&[ON, KS, ("ROS_SECURITY_ENCLAVE_OVERRIDE", "/operator")]);
        assert_eq!(e.enclave("/plant_node"), "/operator");
        assert!(matches!(
            e.decide("/plant_node", all),
            Ok(Decision::Secure { enclave, .. }) if enclave == "/operator"
        ));
        let e = env(&[ON, KS, ("ROS_SECURITY_ENCLAVE_OVERRIDE", "")]);
        assert_eq!(e.enclave("/plant_node"), "/plant_node");
    }

    #[test]
    fn enforce_names_the_missing_file() {
        let missing = |name: &str| {
            let name = name.to_string();
            move |p: &Path| !p.ends_with(&name)
        };
        for f in ENCLAVE_FILES {
            let e = env(&[ON, KS, ENFORCE])
                .decide("/plant_node", missing(f))
                .unwrap_err();
            assert_eq!(
                e,
                SecurityError::Missing {
                    enclave: "/plant_node".into(),
                    missing: PathBuf::from("/ks/enclaves/plant_node").join(f),
                }
            );
            let msg = e.to_string();
            assert!(
                msg.contains(&format!("/ks/enclaves/plant_node/{f} is missing")),
                "{msg}"
            );
        }
        assert_eq!(
            env(&[ON, ENFORCE]).decide("/plant_node", all),
            Err(SecurityError::NoKeystore)
        );
    }

    #[test]
    fn permissive_runs_unsecured_with_a_warning() {
        let d = env(&[ON, KS]).decide("/plant_node", |p| !p.ends_with("permissions.p7s"));
        match d {
            Ok(Decision::Unsecured { warning }) => {
                assert!(warning.contains("permissions.p7s is missing"), "{warning}");
                assert!(warning.contains("UNSECURED"), "{warning}");
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            env(&[ON]).decide("/plant_node", all),
            Ok(Decision::Unsecured { warning }) if warning.contains("ROS_SECURITY_KEYSTORE")
        ));
    }

    #[test]
    fn enclave_names() {
        for good in ["/", "/plant_node", "/a/b", "/A9_"] {
            assert_eq!(check_enclave_name(good), Ok(()), "{good}");
        }
        for bad in [
            "",
            "plant_node",
            "/a/../b",
            "/a//b",
            "/a/",
            "/a b",
            "/a-b",
            "/ä",
        ] {
            assert_eq!(
                check_enclave_name(bad),
                Err(SecurityError::BadEnclave(bad.into())),
                "{bad}"
            );
            // a bad name is an error under either strategy
            assert!(env(&[ON, KS]).decide(bad, all).is_err(), "{bad}");
        }
        assert_eq!(
            enclave_dir(Path::new("/ks"), "/"),
            PathBuf::from("/ks/enclaves")
        );
    }
}
